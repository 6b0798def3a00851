"""The free-boundary problem (4.17) solved directly, and the ε-correction (4.26) on the moving
domain (``[model] formulation = "free-boundary"``).

(4.17), on the moving domain 0 < r < a(z, t) = R + η(z, t):

    ∂A/∂t + ∂Q/∂z = 0,                 A = π a²,  Q = 2π ∫₀ᵃ r v dr
    ρ ∂v/∂t − μ (1/r) ∂_r(r ∂_r v) = −∂p/∂z,      v(a) = 0, v bounded at r = 0
    p (1 + η/R) = C0 η + D0 ∂η/∂t                ("deformed", (3.10); "linear": p = C0 η + D0 ∂η/∂t)

with the same end conditions as the expansion. Nothing is expanded in δ = Ξ/R: this is the
problem that §5 expands, so the expansion can be judged against it.

Space. The radial coordinate is scaled by the moving radius, ξ = r/a, v(r, z, t) = u(ξ, z, t):
∂_t v|_r = ∂_t u|_ξ − ξ (a_t/a) ∂_ξ u and (1/r)∂_r(r ∂_r v) = a⁻² (1/ξ)∂_ξ(ξ ∂_ξ u). With the
spectral basis of :class:`~pipeline.model.radial.SpectralRadial` on ξ ∈ [0, 1] (Galerkin
matrices M, K and load m of the weight ξ dξ; N_ij = ∫ ξ² φ_j' φ_i dξ), and w = a u,

    ρ M ∂w/∂t = ρ (a_t/a) S w − (μ/a²) K w − a (∂p/∂z) m,      S = M + N,

where S is skew-symmetric on the free nodes (N + Nᵀ = −2M there, exactly): the mapping term
does no work, and the kinetic energy per length, π ρ wᵀ M w, changes only by the viscous
dissipation 2πμ uᵀKu and the pressure's work −Q ∂p/∂z, with Q = 2π a mᵀ w. Axially the
staggered grid of the expansion: η, p and A at nodes, w and Q at cells, a cell's radius the
mean of its nodes'.

Time. The midpoint rule on everything (p̄ at t^{n+1/2}, η̄ = (η^n + η^{n+1})/2):

    ρ M (w^{n+1} − w^n)/Δt = ρ c S w̄ − (μ/ā²) K w̄ − ā G(p̄) m,   c = (a^{n+1} − a^n)/(Δt ā)
    V_j (A_j^{n+1} − A_j^n)/Δt + (Q̄_j − Q̄_{j−1}) = 0,             Q̄ = 2π ā mᵀ w̄
    p̄_j (1 + η̄_j/R) = C0 η̄_j + D0 (η_j^{n+1} − η_j^n)/Δt.

With the deformed law p̄ (A^{n+1} − A^n) = 2πR (C0 η̄ Δη + D0 Δη²/Δt) exactly, so the discrete
energy Σ_e Δz π ρ w_eᵀ M w_e + Σ_j V_j π R C0 η_j² balances the work at the ends against the
viscous and wall dissipation, and the volume Σ V_j A_j changes by the end flows, both to the
iteration's tolerance (``tests/test_free_boundary.py``).

The step is nonlinear. It is solved by an iteration whose every pass takes the cell geometry
(ā, c) from the latest iterate of η^{n+1} and the mapping term from the latest w̄ (both change
little within a step), eliminates w^{n+1} cell by cell in the eigenbasis of (K, M) (the cells
differ only by ā, so one eigendecomposition serves them all), and takes one Newton step in p̄
at the active nodes on the nodal relations: the law solved for Δη(p̄) in closed form, the area
change, and the cell flows, a tridiagonal SPD system. It stops when η^{n+1} and p̄ change by
less than :attr:`FreeBoundary.tolerance` relative; a step that does not converge in
:attr:`FreeBoundary.max_iterations` passes is an error, as is a wall that collapses
(R + η ≤ 0) or a pressure beyond which the deformed law has no displacement.

The ε-correction (4.26) on the moving domain: v_r from incompressibility with v_r(a) = ∂η/∂t,
r v_r = a a_t + ∫_r^a s ∂_z v ds, and v_z¹ from the same mapped heat equation with the source
−ρ (v_r ∂_r v + v ∂_z v) and v_z¹(a) = 0; it does not act back (p¹ = 0, as in (4.22)–(4.25)).

Outputs are those of the expansion: η, p, Q and v_z = v⁰ + v¹ of the free-boundary solution
(in the columns of the zeroth order, "00"; the δ parts "01" are zero), the profiles on the
physical radius r = ξ (R + η).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from scipy.linalg import lapack

from .errors import ParameterError, SimulationError
from .observe import WINDKESSEL_COLUMN, Level, ProbeRow
from .problem import FORMULATIONS, ModelOptions, Numerics, Problem
from .radial import SpectralRadial
from .simulation import Simulation

__all__ = ["FreeBoundary", "FORMULATIONS", "make_simulation"]


class FreeBoundary(Simulation):
    """The free-boundary problem (4.17) (+ the ε-correction (4.26)) on one grid; the interface
    of :class:`~pipeline.model.simulation.Simulation` (module docstring).

    Parameters
    ----------
    problem : Problem
    numerics : Numerics
        ``radial_basis`` must be "spectral"; ``start = "periodic"`` starts from the expansion's
        periodic orbit (zeroth order + δ-correction, mapped to the moving domain) and needs a
        ``periodic_tolerance``: the problem is nonlinear, so its periodic state is reached by
        stepping.
    options : ModelOptions
        ``formulation = "free-boundary"``; ``corrections`` () or ("epsilon",).
    """

    #: relative change of p̄ (and w̄) at which a step's iteration stops [-]; an iteration whose
    #: updates stall below 100× this (the rounding of the terms near a singular law) stops too
    tolerance = 1e-12
    #: passes of the iteration before a step is declared failed
    max_iterations = 40
    #: sweeps of the mapping term per pass (see ``_evaluate``)
    mapping_sweeps = 2

    def __init__(self, problem: Problem, numerics: Numerics, options: ModelOptions | None = None) -> None:
        options = options or ModelOptions(corrections=("epsilon",), formulation="free-boundary")
        if options.formulation != "free-boundary":
            raise ParameterError("formulation", options.formulation, '"free-boundary" for this class')
        if options.scheme != "second-order":
            raise ParameterError(
                "scheme", options.scheme, '"second-order" with formulation = "free-boundary" (its own midpoint scheme)'
            )
        if numerics.radial_basis != "spectral":
            raise ParameterError("radial_basis", numerics.radial_basis, '"spectral" with formulation = "free-boundary"')
        if problem.fluid.viscosity_pa_s <= 0:
            raise ParameterError(
                "fluid.viscosity_pa_s",
                problem.fluid.viscosity_pa_s,
                'a viscous fluid (> 0) with formulation = "free-boundary" (no-slip on the moving wall)',
            )
        if numerics.start == "periodic" and numerics.periodic_tolerance is None:
            raise ParameterError(
                "start",
                "periodic",
                "a periodic_tolerance with formulation = free-boundary (the problem is nonlinear: its periodic "
                "state is reached by stepping from the expansion's orbit), or start = rest",
            )
        self._ready = False
        super().__init__(problem, numerics, options)
        v, f = problem.vessel, problem.fluid
        self.R, self.C0, self.D0 = v.radius_m, v.stiffness_pa_m, v.damping_pa_s_m
        self.rho, self.mu = f.density_kg_m3, f.viscosity_pa_s
        self.deformed = options.pressure_law == "deformed"
        self.gam = 0.5 * self.C0 + self.D0 / self.dt
        self.unit = unit = SpectralRadial(1.0, numerics.radial_nodes, True)
        nf = unit.n_free
        self.Mh = unit.mass_full_matrix[:nf, :nf]
        self.Kh = unit.stiff_full_matrix[:nf, :nf]
        self.mh = unit.load.copy()
        self.Sh = self.Mh + unit.transport_full_matrix()[:nf, :nf]
        # K V = M V Λ, Vᵀ M V = I: the cells' matrices ρM/Δt + β K are diagonal in V
        lm = np.linalg.cholesky(self.Mh)
        li = np.linalg.inv(lm)
        lam, q = np.linalg.eigh(li @ self.Kh @ li.T)
        self.V = li.T @ q
        self.VT = np.ascontiguousarray(self.V.T)
        self.lam = lam
        self.mu_hat = self.VT @ self.mh
        self.xi = unit.r.copy()  # ξ_i, 0 .. 1
        self.delta = False
        self.per_step = True
        self.flux = self.system.flux_y
        self.lo, self.hi = self.system.lo, self.system.hi
        self._p_steps: list[np.ndarray] = []  # p̄ of the last two steps [Pa]
        self._w_prev: np.ndarray | None = None  # w at the level before [m²/s]
        #: the largest |p̄| [Pa] and |w̄| [m²/s] met: the scales of the iteration's tolerance
        self._scales = [1e-9 * self.C0 * self.R, 1e-30]
        self._eps_load: np.ndarray | None = None  # a·(source load) of the ε-correction at the current level
        #: the last step's midpoint values (energy and volume balances)
        self.last_step: dict[str, np.ndarray] = {}
        #: the iteration counts of the steps taken
        self.iterations: list[int] = []
        self._ready = True
        if numerics.start == "periodic":
            self.start_periodic()

    # -- geometry and the law --------------------------------------------------------------
    def cell_radius(self, eta: np.ndarray) -> np.ndarray:
        """a at the cells [m]: the mean of the nodes' R + η (last axis = nodes)."""
        return self.R + 0.5 * (eta[..., :-1] + eta[..., 1:])

    def flow(self, eta: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Q = 2π a² mᵀu of every cell [m³/s] at one level (u: free values (n_free, N_z))."""
        a = self.cell_radius(eta)
        return 2.0 * math.pi * a * a * (self.mh @ u)

    def _law_step(self, p: np.ndarray, eta_n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Δη over the step from p̄ by the midpoint law, and dΔη/dp̄ [m], [m/Pa] (nodewise)."""
        if not self.deformed:
            return (p - self.C0 * eta_n) / self.gam, np.full_like(p, 1.0 / self.gam)
        f0 = 1.0 + eta_n / self.R
        den = self.gam - p / (2.0 * self.R)
        if np.any(den <= 0):
            j = int(np.argmin(den))
            raise SimulationError(
                f"the wall law has no displacement for p - p_ref = {p[j]:.6g} Pa at z = {self.axial.z[j]:.4g} m, "
                f"t = {self.t:.6g} s (the deformed law p (1 + eta/R) = C0 eta + D0 deta/dt needs "
                f"p < {2 * self.R * self.gam:.6g} Pa over a step): the wall ruptures; lower the pressures"
            )
        return (p * f0 - self.C0 * eta_n) / den, (f0 * self.gam - self.C0 * eta_n / (2 * self.R)) / den**2

    def _steady_end_eta(self, p: np.ndarray) -> np.ndarray:
        """η at an elastic Dirichlet end from the law at t^{n+1}: p (1 + η/R) = C0 η [m]."""
        if not self.deformed:
            return p / self.C0
        den = self.C0 * self.R - p
        if np.any(den <= 0):
            raise SimulationError(
                f"the end pressure {float(np.max(p)):.6g} Pa reaches C0 R = {self.C0 * self.R:.6g} Pa at "
                f"t = {self.t:.6g} s: the deformed wall law has no displacement there"
            )
        return p * self.R / den

    def level_pressure(self, eta: np.ndarray, eta_t: np.ndarray) -> np.ndarray:
        """p − p_ref from the law at a level [Pa]."""
        p = self.C0 * eta + self.D0 * eta_t
        return p / (1.0 + eta / self.R) if self.deformed else p

    # -- the start ---------------------------------------------------------------------------
    def start_periodic(self) -> None:
        """Start from the expansion's periodic orbit (zeroth order + δ-correction, and the
        ε-correction when on), mapped to the moving domain:
        u(ξ) = v⁰⁰(Rξ) + η ξ ∂_r v⁰⁰(Rξ) + v⁰¹(Rξ), which vanishes at ξ = 1 to O(δ²)."""
        if not getattr(self, "_ready", False):
            return
        corr = ("delta",) + (("epsilon",) if self.epsilon else ())
        lin = Simulation(self.problem, self.numerics, replace(self.options, formulation="expansion", corrections=corr))
        lv = lin.current()
        rad = lin.radial
        v00 = rad.full(lv.vel0)
        dv00 = rad.gradient_nodes(v00)
        eta0_c = 0.5 * (lv.eta0[:-1] + lv.eta0[1:])
        assert lv.vel1 is not None and lv.g is not None and lv.eta1 is not None
        v01 = rad.full(lv.vel1) + lv.g[None, :]
        u = v00 + self.xi[:, None] * eta0_c[None, :] * dv00 + v01
        ends = lv.x0 if lv.x0 is not None else np.zeros(2)
        if lv.x1 is not None:
            ends = ends + lv.x1
        self.set_state(lv.eta0 + lv.eta1, u, ends)
        if self.epsilon and lv.v10 is not None:
            self.v10 = np.asfortranarray(lv.v10.copy())

    def set_state(self, eta_m: np.ndarray, vz_cells_m_s: np.ndarray, end_states=None) -> None:
        """Start from a given state: η at the nodes [m], v_z at all mapped radial nodes
        ξ_i (R + η) of every cell [m/s] (the wall row is ignored), end states."""
        self.state0.eta[:] = eta_m
        nf = self.unit.n_free
        self.state0.vel = np.asfortranarray(np.asarray(vz_cells_m_s, dtype=float)[:nf].copy())
        if end_states is not None:
            self.state0.ends[:] = end_states
        self.forget_current(None)
        self._p_steps = [self._level_pressures([self.current()])[0]]
        self._w_prev = None

    # -- time stepping -----------------------------------------------------------------------
    def current(self) -> Level:
        """The solution at the current level (the solver's arrays)."""
        return Level(
            self.n,
            self._ends(),
            self.state0.eta,
            self.state0.vel,
            v10=self.v10 if self.epsilon else None,
            x0=self.state0.ends,
        )

    def advance(self, n_steps: int, keep=None):
        """Advance by ``n_steps`` steps, yielding copies of the kept levels (one step at a
        time: the step is nonlinear)."""
        done = 0
        while done < n_steps:
            ks = self.n + np.arange(min(4096, n_steps - done) + 1)
            ends = self.boundary(ks)
            offs = self.step_offsets(ks, False)
            mask = None if keep is None else keep(ks[1:])
            for i in range(len(ks) - 1):
                self.step(ends[i], ends[i + 1], offs[i])
                if mask is not None and mask[i]:
                    yield self.current().copy()
            done += len(ks) - 1

    def step(self, p_old: np.ndarray, p_new: np.ndarray, d: np.ndarray) -> None:
        """One step n → n+1 (module docstring): Newton's method on p̄ at the active nodes.

        Parameters
        ----------
        p_old, p_new : ndarray (2,)
            Pressures of Dirichlet ends at t^n and t^{n+1} [Pa].
        d : ndarray (2,)
            Data part of the outflow offsets of flux ends over the step [m³/s].
        """
        dt = self.dt
        st = self.state0
        eta_n = st.eta.copy()
        a_n = self.cell_radius(eta_n)
        w_n = st.vel * a_n[None, :]
        known = _StepData(eta_n, a_n, w_n, self.Mh @ w_n, self.Kh @ w_n, self.mh @ w_n)
        # the outflow offsets b = c x + d of flux ends
        b = np.array(d, dtype=float)
        for side, coef in enumerate(self.system.state_coef):
            if coef is not None:
                b[side] += coef[2] * st.ends[side]
        p_mid_ends = 0.5 * (np.asarray(p_old, dtype=float) + np.asarray(p_new, dtype=float))
        # first iterate: p̄ extrapolated from the last two steps
        ps = self._p_steps
        p = 2.0 * ps[-1] - ps[-2] if len(ps) == 2 else (ps[-1].copy() if ps else np.zeros(self.axial.n_cells + 1))
        known.end_de = np.zeros(2)
        for side, node in ((0, 0), (1, -1)):
            if self.flux[side] is None:
                p[node] = p_mid_ends[side]
                if self.D0 == 0.0:  # η from the law at t^{n+1}: no undamped ±1 mode at the end
                    known.end_de[side] = self._steady_end_eta(np.array([p_new[side]]))[0] - eta_n[node]
                else:
                    known.end_de[side] = self._law_step(np.array([p_mid_ends[side]]), eta_n[[node]])[0][0]
        # w̄ extrapolated from the last step's change
        wbar = w_n if self._w_prev is None else 1.5 * w_n - 0.5 * self._w_prev
        tol, lo, hi = self.tolerance, self.lo, self.hi
        change_p = scale_p = last_p = last_w = math.inf
        for it in range(1, self.max_iterations + 1):  # noqa: B007 (the count is kept after the loop)
            ev = self._evaluate(p, wbar, known, b, jacobian=True)
            dl, dd, du = ev["jacobian"]
            _, _, _, dp, info = lapack.dgtsv(dl[lo : hi - 1], dd[lo:hi], du[lo : hi - 1], -ev["residual"][lo:hi])
            if info != 0:
                raise SimulationError(
                    f"the free-boundary step's Newton matrix is singular at t = {self.t + dt:.6g} s (info {info})"
                )
            p[lo:hi] += dp
            change_p = float(np.max(np.abs(dp))) if dp.size else 0.0
            change_w = float(np.max(np.abs(ev["wbar"] - wbar)))
            wbar = ev["wbar"]
            # relative to the largest values met so far: near p = 0 a relative change of p
            # itself is below the rounding of the terms that make it
            self._scales[0] = scale_p = max(self._scales[0], float(np.max(np.abs(p))))
            self._scales[1] = scale_w = max(self._scales[1], float(np.max(np.abs(wbar))))
            if not math.isfinite(change_p):
                raise SimulationError(f"the free-boundary iteration diverged at t = {self.t + dt:.6g} s")
            if change_p <= tol * scale_p and change_w <= tol * scale_w:
                break
            # Newton converges quadratically: when the next update, predicted from the ratio of
            # the last two, is below the tolerance, this iterate is as good as the next one
            if it >= 2 and last_p < math.inf:
                rate_p, rate_w = change_p / max(last_p, 1e-300), change_w / max(last_w, 1e-300)
                if (
                    rate_p < 0.1
                    and rate_w < 0.1
                    and change_p * rate_p <= tol * scale_p
                    and change_w * rate_w <= tol * scale_w
                ):
                    break
            last_w = change_w
            # near a singular law the updates stall at the rounding of the terms: converged
            if it >= 3 and change_p <= 100 * tol * scale_p and change_p >= 0.5 * last_p:
                break
            last_p = change_p
        else:
            hint = "try a smaller time_step_s"
            if self.deformed and float(np.max(p)) > 0.8 * self.C0 * self.R:
                hint = (
                    f"the pressure {float(np.max(p)):.6g} Pa approaches C0 R = {self.C0 * self.R:.6g} Pa, where the "
                    "deformed law's displacement diverges: lower the pressures"
                )
            raise SimulationError(
                f"the free-boundary iteration did not converge in {self.max_iterations} passes at "
                f"t = {self.t + dt:.6g} s (last relative change of the pressure {change_p / scale_p:.3g}); {hint}"
            )
        self.iterations.append(it)
        ev = self._evaluate(p, wbar, known, b, jacobian=False)
        eta_new, a_new, w_new = ev["eta"], ev["a"], ev["w"]
        self.last_step = {
            "p_mid_pa": p.copy(),
            "flow_mid_m3_s": ev["qbar"],
            "flow_ends_m3_s": ev["q_ends"],  # +z flow into the first and out of the last active volume
            "abar_m": ev["abar"],
            "wbar": ev["wbar"],
            "eta_old_m": eta_n,
            "eta_new_m": eta_new,
        }
        if self.epsilon:
            self._step_epsilon(eta_n, a_n, eta_new, a_new, w_new / a_new[None, :], ev)
        # end states step with the end pressures at the midpoint
        for side, coef in enumerate(self.system.state_coef):
            if coef is not None:
                st.ends[side] = coef[0] * st.ends[side] + coef[1] * p[0 if side == 0 else -1] + self.ends0[side].e
        st.eta = eta_new
        st.vel = np.asfortranarray(w_new / a_new[None, :])
        self._w_prev = w_n
        self._p_steps = [*self._p_steps[-1:], p]
        self.n += 1
        self.forget_current(np.asarray(p_new, dtype=float))

    def _evaluate(self, p: np.ndarray, wbar: np.ndarray, known: _StepData, b: np.ndarray, jacobian: bool) -> dict:
        """Everything of the step at the iterate p̄ (the mapping term at ``wbar``): η^{n+1},
        the cell geometry, w^{n+1}, the flows, the nodal mass residual and (``jacobian``) its
        tridiagonal Jacobian in p̄ (sub-, main, super-diagonal over all nodes)."""
        R, dt, rho, dz, vol = self.R, self.dt, self.rho, self.axial.dz, self.axial.volume
        eta_n, a_n = known.eta_n, known.a_n
        de, dde = self._law_step(p, eta_n)
        for side, node in ((0, 0), (1, -1)):
            if self.flux[side] is None:
                de[node], dde[node] = known.end_de[side], 0.0
        eta = eta_n + de
        a = self.cell_radius(eta)
        if a.min() <= 0:
            j = int(np.argmin(a))
            raise SimulationError(
                f"the wall collapsed (R + eta <= 0) at z = {self.axial.zc[j]:.4g} m, t = {self.t + dt:.6g} s"
            )
        abar = 0.5 * (a_n + a)
        c = (a - a_n) / (dt * abar)
        beta = self.mu / (2.0 * abar * abar)
        dinv = 1.0 / (rho / dt + self.lam[:, None] * beta[None, :])
        grad = np.diff(p) / dz
        base = (rho / dt) * known.mw - beta[None, :] * known.kw
        forcing = (abar * grad)[None, :] * (self.mu_hat[:, None] * dinv)
        # the mapping term ρ c S w̄ is linear in w̄ and small (|c Δt| ~ Δa/a) but S carries a
        # derivative: a few sweeps at this p̄ leave it out of the Newton iteration's way
        for _ in range(self.mapping_sweeps):
            sw = self.Sh @ wbar
            y = self.VT @ (base + (rho * c)[None, :] * sw)
            yd = y * dinv
            w = self.V @ (yd - forcing)
            wbar = 0.5 * (known.w_n + w)
        t1 = known.qw + self.mu_hat @ yd
        mu2 = self.mu_hat**2
        s2 = mu2 @ dinv
        qbar = math.pi * abar * t1 - math.pi * abar * abar * grad * s2
        # the flows into each node's volume: Q_in at a flux inlet, the cells, Q_out at a flux outlet
        y0, y1 = self.flux
        q_ends = np.array([qbar[0], qbar[-1]])
        if y0 is not None:
            q_ends[0] = -(y0 * p[0] - b[0])
        if y1 is not None:
            q_ends[1] = y1 * p[-1] - b[1]
        area = vol * math.pi * (2.0 * R + 2.0 * eta_n + de) * de / dt
        res = area.copy()
        res[:-1] += qbar
        res[1:] -= qbar
        res[0] -= q_ends[0] if y0 is not None else 0.0
        res[-1] += q_ends[1] if y1 is not None else 0.0
        out = {"eta": eta, "a": a, "abar": abar, "w": w, "wbar": wbar, "qbar": qbar}
        out.update(q_ends=q_ends, residual=res, c=c, beta=beta, dinv=dinv)
        if not jacobian:
            return out
        # ∂Q̄_e/∂ā at a fixed gradient: ā enters through β, c (a = 2ā − a_n) and the flow's factor
        ddinv = dinv * dinv * self.lam[:, None] * (self.mu / abar**3)[None, :]
        dy = self.VT @ ((self.mu / abar**3)[None, :] * known.kw + (rho * 2.0 * a_n / (dt * abar * abar))[None, :] * sw)
        dt1 = self.mu_hat @ (ddinv * y + dinv * dy)
        ds2 = mu2 @ ddinv
        dq_da = math.pi * t1 + math.pi * abar * dt1 - math.pi * grad * (2.0 * abar * s2 + abar * abar * ds2)
        cond = math.pi * abar * abar * s2 / dz  # −∂Q̄_e/∂p_{e+1} = ∂Q̄_e/∂p_e at fixed geometry
        darea = vol * math.pi * (2.0 * R + 2.0 * eta_n + 2.0 * de) * dde / dt
        qa = 0.25 * dq_da  # ∂Q̄_e/∂p_j = qa_e dΔη_j/dp_j through ā_e, for j = e, e+1
        dQe_dpe = cond + qa * dde[:-1]
        dQe_dpe1 = -cond + qa * dde[1:]
        main = darea.copy()
        main[:-1] += dQe_dpe
        main[1:] -= dQe_dpe1
        if y0 is not None:
            main[0] += y0
        if y1 is not None:
            main[-1] += y1
        out["jacobian"] = (-dQe_dpe, main, dQe_dpe1)
        return out

    def _step_epsilon(self, eta_n, a_n, eta_new, a_new, u_new, ev: dict) -> None:
        """v_z¹ of (4.26) over the step: the mapped heat equation with the convective source
        at both levels (midpoint), the mapping term iterated."""
        rho, dt = self.rho, self.dt
        c, beta, dinv = ev["c"], ev["beta"], ev["dinv"]
        load_n = (
            self._eps_load
            if self._eps_load is not None
            else a_n[None, :] * self._convective_load(eta_n, self.state0.vel)
        )
        load_new = a_new[None, :] * self._convective_load(eta_new, u_new)
        w1_n = self.v10 * a_n[None, :]
        base = (rho / dt) * (self.Mh @ w1_n) - beta[None, :] * (self.Kh @ w1_n) + 0.5 * (load_n + load_new)
        wbar = w1_n
        for _ in range(self.max_iterations):
            rhs = base + (rho * c)[None, :] * (self.Sh @ wbar)
            w1 = self.V @ ((self.VT @ rhs) * dinv)
            new = 0.5 * (w1_n + w1)
            change = float(np.max(np.abs(new - wbar)))
            wbar = new
            if change <= self.tolerance * (float(np.max(np.abs(w1))) + 1e-30):
                break
        self.v10 = np.asfortranarray(w1 / a_new[None, :])
        self._eps_load = load_new

    def _convective_load(self, eta: np.ndarray, u_free: np.ndarray) -> np.ndarray:
        """∫ ξ f φ_i dξ of f = −ρ (v_r ∂_r v + v ∂_z v) at every cell [Pa] (free rows), v_r from
        the axis, −(1/r)∫₀ʳ s ∂_z v ds, in the mapped coordinate."""
        unit, ax = self.unit, self.axial
        u = unit.full(u_free)
        a = self.cell_radius(eta)
        a_z = np.diff(eta) / ax.dz
        u_xi = unit.gradient_nodes(u)
        dvz = ax.cell_derivative(u) - self.xi[:, None] * (a_z / a)[None, :] * u_xi
        inner = unit.cumulative_r_integral(dvz)
        vr = np.zeros_like(inner)
        vr[1:] = -(a[None, :] * inner[1:]) / self.xi[1:, None]
        f = -self.rho * (vr * u_xi / a[None, :] + u * dvz)
        return unit.full_mass_matvec(f)

    # -- observation ---------------------------------------------------------------------------
    def _ends_at(self, levels: list[Level], q: np.ndarray, eta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """End pressures [Pa] and outward flows [m³/s] at L levels (each (L, 2)): given at
        Dirichlet ends (flow extrapolated), from the law and the half volume's balance at flux
        ends."""
        ks = np.array([lv.k for lv in levels])
        given = np.stack([lv.ends for lv in levels])
        states = np.stack([lv.x0 if lv.x0 is not None else np.zeros(2) for lv in levels])
        b0 = self.level_offsets(ks, states, correction=False)
        p = given.copy()
        q_out = np.empty_like(p)
        vol = self.axial.volume[0]
        for side, (node, cell) in enumerate(((0, 0), (-1, -1))):
            from_cell = -q[:, cell] if side == 0 else q[:, cell]
            if self.flux[side] is None:
                q_out[:, side] = -(1.5 * q[:, 0] - 0.5 * q[:, 1]) if side == 0 else 1.5 * q[:, -1] - 0.5 * q[:, -2]
                continue
            y0 = self.level_y[side]
            e = eta[:, node]
            k = 2.0 * math.pi * (self.R + e) * vol
            lead = (1.0 + e / self.R) if self.deformed else 1.0
            p[:, side] = (self.C0 * e + self.D0 * (from_cell + b0[:, side]) / k) / (lead + self.D0 * y0 / k)
            q_out[:, side] = y0 * p[:, side] - b0[:, side]
        return p, q_out

    def _level_pressures(self, levels: list[Level]) -> np.ndarray:
        """p − p_ref at every node at L levels [Pa] (L, N_z+1)."""
        eta = np.stack([lv.eta0 for lv in levels])
        q = np.stack([self.flow(lv.eta0, lv.vel0) for lv in levels])
        p_ends, _ = self._ends_at(levels, q, eta)
        a = self.R + eta[:, 1:-1]
        eta_t = (q[:, :-1] - q[:, 1:]) / (2.0 * math.pi * a * self.axial.volume[1:-1])
        p = np.empty_like(eta)
        p[:, 1:-1] = self.level_pressure(eta[:, 1:-1], eta_t)
        p[:, 0], p[:, -1] = p_ends[:, 0], p_ends[:, 1]
        return p

    def _radial_velocity(self, eta: np.ndarray, u_full: np.ndarray, q: np.ndarray, nodes: np.ndarray) -> np.ndarray:
        """v_r of (4.26) on the moving domain at the axial nodes ``nodes`` (interior) [m/s],
        (N_r, len(nodes)): r v_r = a ∂η/∂t + a² ∫_ξ^1 s ∂_z v ds, with ∂_z v at fixed r and
        ∂η/∂t from the mass balance of the node's volume; v_r(a) = ∂η/∂t exactly."""
        unit, ax = self.unit, self.axial
        left, right = nodes - 1, nodes
        a_c = self.cell_radius(eta)
        a = self.R + eta[nodes]
        a_z = (a_c[right] - a_c[left]) / ax.dz
        u_z = (u_full[:, right] - u_full[:, left]) / ax.dz
        u_xi = 0.5 * (unit.gradient_nodes(u_full[:, right]) + unit.gradient_nodes(u_full[:, left]))
        dvz = u_z - self.xi[:, None] * (a_z / a)[None, :] * u_xi
        inner = unit.cumulative_r_integral(dvz)
        eta_t = (q[left] - q[right]) / (2.0 * math.pi * a * ax.volume[nodes])
        num = a * eta_t + a * a * (inner[-1] - inner)
        vr = np.zeros_like(num)
        vr[1:] = num[1:] / (a[None, :] * self.xi[1:, None])
        return vr

    def observe(self, level: Level | None = None) -> dict[str, np.ndarray]:
        """The solution at one level on the whole grid: the keys of the expansion's
        :func:`~pipeline.model.observe.observe` (v_z on the mapped nodes ξ_i (R + η))."""
        lv = self.current() if level is None else level
        q0 = self.flow(lv.eta0, lv.vel0)
        u = self.unit.full(lv.vel0)
        interior = np.arange(1, self.axial.n_cells)
        out = {
            "eta00_m": lv.eta0,
            "eta01_m": np.zeros_like(lv.eta0),
            "pressure_pa": self._level_pressures([lv])[0],
            "flow00_m3_s": q0,
            "flow01_m3_s": np.zeros_like(q0),
            "flow10_m3_s": np.zeros_like(q0),
            "vr_m_s": self._radial_velocity(lv.eta0, u, q0, interior),
        }
        if lv.v10 is not None:
            out["flow10_m3_s"] = self.flow(lv.eta0, lv.v10)
            u = u + self.unit.full(lv.v10)
        out["eta_m"] = lv.eta0
        out["flow_m3_s"] = out["flow00_m3_s"] + out["flow10_m3_s"]
        out["vz_m_s"] = u
        return out

    def observe_probes(self, level: Level | None = None) -> ProbeRow:
        """The probe row and the mid-tube profiles at one level (on the physical radius)."""
        lv = self.current() if level is None else level
        rows, vz, vr = self.probe_rows([lv])
        values = dict(zip(self.probe_columns, rows[0].tolist(), strict=True))
        return ProbeRow(values, self.profile_radius(np.array([values["eta_mid_m"]]))[0], vz[0], vr[0])

    def profile_radius(self, eta_mid_m: np.ndarray) -> np.ndarray:
        """The physical radius of the mid-tube profile nodes, ξ_i (R + η_mid) [m] (L, N_r)."""
        return self.xi[None, :] * (self.R + np.asarray(eta_mid_m, dtype=float))[:, None]

    def probe_rows(self, levels: list[Level]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The probe rows and mid-tube profiles v_z(ξ), v_r(ξ) at L levels (see
        :func:`~pipeline.model.observe.observe_probe_rows`)."""
        ax, j = self.axial, self.axial.mid
        eta = np.stack([lv.eta0 for lv in levels])
        q0 = np.stack([self.flow(lv.eta0, lv.vel0) for lv in levels])
        p_ends, q_out = self._ends_at(levels, q0, eta)
        a = self.R + eta[:, j]
        eta_t = (q0[:, j - 1] - q0[:, j]) / (2.0 * math.pi * a * ax.volume[j])
        p_mid = self.level_pressure(eta[:, j], eta_t)
        unit = self.unit
        vz = np.empty((len(levels), unit.n_nodes))
        vr = np.empty_like(vz)
        q1 = np.zeros_like(q0)
        for i, lv in enumerate(levels):
            u = unit.full(lv.vel0[:, j - 1 : j + 1])
            vr[i] = self._radial_velocity(lv.eta0, unit.full(lv.vel0), q0[i], np.array([j]))[:, 0]
            if lv.v10 is not None:
                u = u + unit.full(lv.v10[:, j - 1 : j + 1])
                q1[i] = self.flow(lv.eta0, lv.v10)
            vz[i] = 0.5 * (u[:, 0] + u[:, 1])
        if levels[0].v10 is not None:
            q_out[:, 0] -= 1.5 * q1[:, 0] - 0.5 * q1[:, 1]
            q_out[:, 1] += 1.5 * q1[:, -1] - 0.5 * q1[:, -2]
        flow = q0 + q1
        wk = np.array([lv.x0[1] if lv.x0 is not None else 0.0 for lv in levels])
        cols = {
            "time_s": np.array([lv.k for lv in levels]) * self.dt,
            "eta_mid_m": eta[:, j],
            "diameter_mid_m": 2.0 * (self.R + eta[:, j]),
            "pressure_inlet_pa": p_ends[:, 0],
            "pressure_mid_pa": p_mid,
            "pressure_outlet_pa": p_ends[:, 1],
            "flow_inlet_m3_s": -q_out[:, 0],
            "flow_mid_m3_s": 0.5 * (flow[:, j - 1] + flow[:, j]),
            "flow_outlet_m3_s": q_out[:, 1],
            "vz_axis_mid_m_s": vz[:, 0],
            "eta00_mid_m": eta[:, j],
            "eta01_mid_m": np.zeros(len(levels)),
            "flow00_mid_m3_s": 0.5 * (q0[:, j - 1] + q0[:, j]),
            "flow01_mid_m3_s": np.zeros(len(levels)),
            "flow10_mid_m3_s": 0.5 * (q1[:, j - 1] + q1[:, j]),
            WINDKESSEL_COLUMN: wk,
        }
        rows = np.column_stack([cols[c] for c in self.probe_columns])
        return rows, vz, vr

    # -- balances (tests) ------------------------------------------------------------------------
    def energy(self) -> float:
        """The discrete energy of the current level [J]: Σ_e Δz π ρ wᵀMw + Σ_j V_j π R C0 η_j²
        over the active nodes (the deformed law's stored energy), without an end's state."""
        st = self.state0
        a = self.cell_radius(st.eta)
        w = st.vel * a[None, :]
        kin = math.pi * self.rho * self.axial.dz * float(np.sum(w * (self.Mh @ w)))
        sl = slice(self.lo, self.hi)
        wall = math.pi * self.R * self.C0 * float(np.sum(self.axial.volume[sl] * st.eta[sl] ** 2))
        return kin + wall

    def volume(self) -> float:
        """Σ_j V_j π (R + η_j)² over the active nodes [m³]."""
        sl = slice(self.lo, self.hi)
        return float(np.sum(self.axial.volume[sl] * math.pi * (self.R + self.state0.eta[sl]) ** 2))

    def step_balance(self) -> dict[str, float]:
        """Work at the ends and dissipations over the last step, as rates [W]: ``work`` =
        p̄ Q at the two ends (into the tube), ``viscous`` = Σ Δz 2πμ w̄ᵀKw̄/ā², ``wall`` =
        Σ V_j 2πR D0 (Δη/Δt)² over the active nodes."""
        s = self.last_step
        p, q = s["p_mid_pa"], s["flow_ends_m3_s"]
        wbar, abar = s["wbar"], s["abar_m"]
        visc = (
            2.0 * math.pi * self.mu * self.axial.dz * float(np.sum(np.sum(wbar * (self.Kh @ wbar), axis=0) / abar**2))
        )
        sl = slice(self.lo, self.hi)
        rate = (s["eta_new_m"] - s["eta_old_m"])[sl] / self.dt
        wall = 2.0 * math.pi * self.R * self.D0 * float(np.sum(self.axial.volume[sl] * rate**2))
        return {"work": float(p[0] * q[0] - p[-1] * q[1]), "viscous": visc, "wall": wall}


class _StepData:
    """What a step knows before it iterates: the level n and its products."""

    def __init__(self, eta_n, a_n, w_n, mw, kw, qw) -> None:
        self.eta_n, self.a_n, self.w_n, self.mw, self.kw, self.qw = eta_n, a_n, w_n, mw, kw, qw
        self.end_de = np.zeros(2)


def make_simulation(problem: Problem, numerics: Numerics, options: ModelOptions | None = None) -> Simulation:
    """The simulation of a configuration: the expansion (5.1)–(5.6) or the free-boundary
    problem (4.17), by ``options.formulation``."""
    options = options or ModelOptions()
    if options.formulation == "free-boundary":
        return FreeBoundary(problem, numerics, options)
    return Simulation(problem, numerics, options)
