"""The free-boundary problem (4.17) solved directly, and its ε-correction on the moving domain,
consistent or (4.26) as printed (``[model] formulation = "free-boundary"``).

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

Time. The midpoint rule (p̄ at t^{n+1/2}, η̄ = (η^n + η^{n+1})/2), with the cells' geometry
(ā, c) taken from a predicted η^{n+1}:

    ρ M (w^{n+1} − w^n)/Δt = ρ c S w̄ − (μ/ā²) K w̄ − ā G(p̄) m,   c = (a_*^{n+1} − a^n)/(Δt ā)
    V_j (A_j^{n+1} − A_j^n)/Δt + (Q̄_j − Q̄_{j−1}) = 0,             Q̄ = 2π ā mᵀ w̄,  ā = (a^n + a_*^{n+1})/2
    p̄_j (1 + η̄_j/R) = C0 η̄_j + D0 (η_j^{n+1} − η_j^n)/Δt,

a_*^{n+1} the radius of the predictor below. The discrete energy balance does not depend on
where ā and c come from: S is skew for any c, the viscous term dissipates for any ā > 0, and
the pressure's work in the cells, −ā G mᵀ w̄, is exactly the −G Q̄ of the mass balance. With
the deformed law p̄ (A^{n+1} − A^n) = 2πR (C0 η̄ Δη + D0 Δη²/Δt) exactly, so the discrete energy
Σ_e Δz π ρ w_eᵀ M w_e + Σ_j V_j π R C0 η_j² balances the work at the ends against the viscous and
wall dissipation, and the volume Σ V_j A_j changes by the end flows, both to the solves'
tolerances (``tests/test_free_boundary.py``): the scheme is stable in that energy for any Δt.
It is second order in time when a_*^{n+1} is third-order accurate (c is then second-order);
η^{n+1} extrapolated from earlier levels would be, but it damps a step's transient far more
slowly than the implicit geometry (the elastic wall's steady test does not settle), so a
predictor solves for it.

A step, all in the coordinates ŵ = Vᵀ M w of the eigenbasis of (K, M), Vᵀ M V = I, Vᵀ K V = Λ
(the cells then differ only by their diagonal ρ/Δt + λ μ/(2ā²) and the scalar c; Ŝ = Vᵀ S V):

1. Predictor: one Newton pass on the nodal relations (below) with the last step's cells — its
   operator applied through its adjoint, since only μ̂ᵀ ŵ^{n+1} (μ̂ = Vᵀ m) enters the flows —
   and ā extrapolated linearly. The flows are then O(Δt²) accurate, η^{n+1} O(Δt³).
2. Cells at the predicted geometry: (D⁻¹ − κ Ŝ) X = rhs, D = (ρ/Δt + λ μ/(2ā²))⁻¹, κ = ρ c/2,
   for the blocks [ŵ^n (and ŵ¹ⁿ of the ε-correction), ā μ̂, μ̂ (the adjoint, with −κ)] at once,
   by the Neumann series X = Σ (D κ Ŝ)ᵏ D rhs summed until its tail is below the tolerance by
   the bound q = max|κ| Δt/ρ ‖Ŝ‖₂ (q ≈ |c| Δt ‖Ŝ‖/2, a few hundredths: 6–8 terms for 10⁻¹²);
   when q ≥ 1/2 the cells are solved directly. Then ŵ^{n+1} = X0 − G X1 and
   Q̄_e = q0_e − cond_e (p̄_{e+1} − p̄_e), linear in p̄.
3. Corrector: Newton's method on p̄ at the active nodes, on the law solved for Δη(p̄) in closed
   form, the area change and those flows: a tridiagonal SPD system. The nonlinearity is nodal,
   so the residual after a pass is bounded by its second derivative times the update squared;
   the iteration stops when that bound (or the update) is below :attr:`FreeBoundary.tolerance`
   relative — usually after one pass. A step that does not converge in
   :attr:`FreeBoundary.max_iterations` passes is an error, as is a wall that collapses
   (R + η ≤ 0) or a pressure beyond which the deformed law has no displacement.
4. When the η^{n+1} the corrector produced differs from the predicted one its cells used by
   more than :attr:`FreeBoundary.geometry_tolerance` of the largest step change of η met, steps
   2–3 are repeated from it (a fixed-point iteration towards the implicit midpoint's geometry).
   The predictor misses only large, fast changes of the radius: never in the benchmark; at
   δ ≈ 0.4–0.7 on an elastic wall, where the predicted geometry alone lets a grid-scale
   oscillation grow until the wall "collapses", one to seven repetitions keep the step on the
   implicit scheme's solution. A geometry that does not settle in
   :attr:`FreeBoundary.max_geometry_passes` is an error naming the time.

Every step therefore costs, as a rule, two tridiagonal Newton passes and one stacked cell
solve, a few hundred operations on short vectors: NumPy's per-call overhead, not arithmetic,
sets its time (``benchmarks/bench_free_boundary.py``).

The ε-correction on the moving domain: v_r from incompressibility with v_r(a) = ∂η/∂t,
r v_r = a a_t + ∫_r^a s ∂_z v ds, the source −ρ (v_r ∂_r v + v ∂_z v), and v_z¹ with v_z¹(a) = 0
stepped with the zeroth order's cells (its block in the same solve), the source at the
midpoint by Adams–Bashforth, 3/2 Sⁿ − 1/2 Sⁿ⁻¹ (explicit: the source at n+1 needs η^{n+1};
second order, and the ε-correction's operator does not depend on it). It does not act back on
the zeroth order. "epsilon-paper" is (4.26): the heat equation alone (p¹ = 0, as in
(4.22)–(4.25)). "epsilon" is consistent: the zeroth order's step linearised about itself
(η¹, p¹, v¹: the same cells and conductances, the linearised midpoint law and area change,
every end's law without forcing), one tridiagonal linear solve a step
(:meth:`FreeBoundary._correction_step`; ``docs/model.md``), so the total meets a flow end and
conserves mass to round-off.

Outputs are those of the expansion: η, p, Q and v_z = v⁰ + v¹ of the free-boundary solution
(in the columns of the zeroth order, "00"; the δ parts "01" are zero; the consistent
correction's η¹ in "10", its p¹ in the total pressure), the profiles on the physical radius
r = ξ (R + η).
"""

from __future__ import annotations

import math
from dataclasses import replace
from operator import attrgetter
from typing import NamedTuple

import numpy as np

from .balance import MovingBalance
from .errors import ParameterError, SimulationError
from .observe import WINDKESSEL_COLUMN, Level, ProbeRow
from .problem import FORMULATIONS, ModelOptions, Numerics, Problem
from .radial import SpectralRadial
from .shooting import SEGMENTS, ShootingReport, shoot_periodic
from .simulation import Simulation

_LAPACK: list = []


def _lapack():
    """SciPy's LAPACK wrappers, imported at the first step (only the free boundary's steps need SciPy)."""
    if not _LAPACK:
        from scipy.linalg import lapack

        _LAPACK.append(lapack)
    return _LAPACK[0]


#: the relative tolerance of a predictor pass's cell solve [-] (``FreeBoundary.step``)
PREDICTOR_TOLERANCE = 1e-8

# the ufuncs' reductions themselves: ndarray.min/max add a Python layer that costs as much as
# the reduction on the short vectors of a step
_min, _max = np.minimum.reduce, np.maximum.reduce

__all__ = ["FreeBoundary", "FORMULATIONS"]


class _Cells(NamedTuple):
    """The cells over one step at one geometry (:meth:`FreeBoundary._cells`)."""

    x: np.ndarray  # the solve's blocks (n_free, B, N_z): ŵ^{n+1} at a zero gradient, (ŵ¹), X1, z
    abar: np.ndarray  # ā [m]
    x1: np.ndarray  # −∂ŵ^{n+1}/∂(∂p̄/∂z) [m³ s/kg]
    q0: np.ndarray  # Q̄ at a zero pressure gradient [m³/s]
    cond: np.ndarray  # −∂Q̄_e/∂p̄_{e+1} [m³/(s Pa)]
    pred: np.ndarray  # μ̂ + (ρ/Δt − lb) z − κ Ŝ z, z of Aᵀ z = μ̂ (A the cells' operator): the predictor's [-]
    s: np.ndarray  # cond / ā² = π μ̂ᵀ A⁻¹ μ̂ / Δz [1/(s Pa m)]
    jac: tuple[np.ndarray, np.ndarray]  # the conductances' part of the Newton matrix


class FreeBoundary(Simulation):
    """The free-boundary problem (4.17) (+ the ε-correction (4.26)) on one grid; the interface
    of :class:`~pipeline.model.simulation.Simulation` (module docstring).

    Parameters
    ----------
    problem : Problem
    numerics : Numerics
        ``radial_basis`` must be "spectral"; ``start = "periodic"`` starts on the periodic
        state found by shooting (:func:`~pipeline.model.shooting.shoot_periodic`) from the
        expansion's periodic orbit (zeroth order + δ-correction, mapped to the moving domain)
        to the ``periodic_tolerance`` it needs; :attr:`shooting` reports what that cost.
    options : ModelOptions
        ``formulation = "free-boundary"``; ``corrections`` (), ("epsilon",) (consistent) or
        ("epsilon-paper",) ((4.26)).
    """

    #: relative change of p̄ at which a step's Newton iteration stops, and the bound on the
    #: relative tail of the cells' Neumann series [-]; an iteration whose updates stall below
    #: 100× this (the rounding of the terms near a singular law) stops too
    tolerance = 1e-12
    #: passes of the Newton iteration before a step is declared failed
    max_iterations = 40
    #: the corrector is repeated from the geometry it produced while that differs from the one
    #: its cells used by more than this fraction of the largest change of η over a step met [-]
    geometry_tolerance = 1e-2
    #: corrector passes before a step whose geometry does not settle is declared failed
    max_geometry_passes = 12

    def __init__(self, problem: Problem, numerics: Numerics, options: ModelOptions | None = None) -> None:
        options = options or ModelOptions(corrections=(), formulation="free-boundary")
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
                "state is found by shooting from the expansion's orbit, to that tolerance), or start = rest",
            )
        self._ready = False
        super().__init__(problem, numerics, options)
        v, f = problem.vessel, problem.fluid
        self.R, self.C0, self.D0 = v.radius_m, v.stiffness_pa_m, v.damping_pa_s_m
        self.rho, self.mu = f.density_kg_m3, f.viscosity_pa_s
        self.deformed = options.pressure_law == "deformed"
        self.gam = 0.5 * self.C0 + self.D0 / self.dt
        self.rho_dt = self.rho / self.dt
        self._num_slope = (self.gam - 0.5 * self.C0) / self.R  # of the law's dΔη/dp̄ numerator [Pa/m²]
        assert isinstance(self.radial, SpectralRadial) and self.radial.no_slip
        self.unit = unit = self.radial.rescaled(1.0)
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
        self.VTM = self.VT @ self.Mh  # ŵ = Vᵀ M w: the coordinates in which the cells are diagonal
        self.Shat = self.VT @ self.Sh @ self.V  # the mapping term there (skew)
        self.shat_norm = float(np.linalg.norm(self.Shat, 2))
        self.lam_col, self.mu_col = self.lam[:, None], self.mu_hat[:, None]
        self.xi = unit.r.copy()  # ξ_i, 0 .. 1
        self.xi_col = self.xi[:, None]
        # the convective source's operators (``_convective_load``): ∂_ξ from the free values,
        # (1/ξ)∫₀^ξ (zero on the axis), ρ Vᵀ M
        eye = np.eye(unit.n_nodes)
        self._grad_free = np.ascontiguousarray(unit.gradient_nodes(eye)[:, :nf])
        self._minus_xi_col = -self.xi_col
        cum = unit.cumulative_r_integral(eye)
        cum[1:] /= self.xi[1:, None]
        cum[0] = 0.0
        self._cumulative_over_xi = cum
        self._rho_vtmf = self.rho * (self.VT @ unit.mass_full_matrix[:nf, :])  # of a load at all nodes
        self.delta = False
        #: the consistent ε-correction (η¹, p¹, v¹ on the zeroth order's domain); else (4.26)
        self.consistent = "epsilon" in options.corrections
        self.per_step = True
        self.flux = self.system.flux_y
        self.lo, self.hi = self.system.lo, self.system.hi
        #: the Dirichlet ends as (side, node)
        self._dirichlet = [(side, node) for side, node in ((0, 0), (1, -1)) if self.flux[side] is None]
        self._k_area = self.axial.volume * (math.pi / self.dt)
        n_nodes = self.axial.n_cells + 1
        #: work arrays of the Newton passes (``_newton``)
        self._nodal = tuple(np.empty(n_nodes) for _ in range(6)) + (np.empty(n_nodes - 1),)
        #: the linear law's constants of every level (``_law_constants``): 1 and γ at the nodes
        self._linear_law = (np.ones(n_nodes), np.full(n_nodes, self.gam))
        #: ∂/∂z at the cells as a matrix (u @ D), on grids small enough that one product beats
        #: the stencil's slices
        nc = self.axial.n_cells
        self._dz_cells = self.axial.cell_derivative(np.eye(nc)) if nc <= 128 else None
        self._p_steps: list[np.ndarray] = []  # p̄ of the last two steps [Pa]
        self._a_before: np.ndarray | None = None  # the cells' radius at the level before the current [m]
        #: the coordinates of u (and v_z¹), u, a, η and v_z¹ of the current level as the last step left them
        self._what: tuple = (None, None, None, None, None)
        #: the signs of κ per block of the cells' solve, by the number of state blocks
        self._block_signs = {m: np.array([1.0] * (m + 1) + [-1.0])[:, None] for m in (1, 2)}
        self._prev_cells: _Cells | None = None  # the last step's cells (the predictor's operator)
        self._rest_cells: tuple | None = None  # a start's cells at rest and the radii they are at
        #: the largest |p̄| met [Pa]: the scale of the iteration's tolerance
        self._scale_p = 1e-9 * self.C0 * self.R
        self._den_min = math.inf  # the law's denominator after the last Newton pass [Pa/m]
        self._scale_deta = 1e-12 * self.R  # the largest change of η over a step met [m]
        #: Vᵀ (a · source load) of the ε-correction at the last two levels, and ŵ¹ (with the v10 it is of)
        self._eps_loads: list[np.ndarray] = []
        #: the last step's midpoint values (energy and volume balances)
        self.last_step: dict = {}
        #: the Newton passes of the steps taken (predictor and corrector together)
        self.iterations: list[int] = []
        #: the corrector passes of the steps taken (1 unless the predictor missed the geometry)
        self.corrections: list[int] = []
        #: what the periodic start's shooting cost and reached (``start = "periodic"``)
        self.shooting: ShootingReport | None = None
        #: the levels (:meth:`snapshot`) the next steps of :meth:`advance` take from the
        #: shooting's last period instead of stepping it again (:meth:`replay`), last first
        self._replay: list | None = None
        self._ready = True
        if numerics.start == "periodic":
            self.start_periodic()

    # -- geometry and the law --------------------------------------------------------------
    def cell_radius(self, eta: np.ndarray) -> np.ndarray:
        """a at the cells [m]: the mean of the nodes' R + η (last axis = nodes)."""
        return self.R + 0.5 * (eta[..., :-1] + eta[..., 1:])

    def flow(self, eta: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Q = 2π a² mᵀu of every cell [m³/s] at one level or L (u: free values (n_free, N_z)
        or (L, n_free, N_z), η (N_z+1,) or (L, N_z+1))."""
        a = self.cell_radius(eta)
        return 2.0 * math.pi * a * a * (self.mh @ u)

    def level_pressure(self, eta: np.ndarray, eta_t: np.ndarray) -> np.ndarray:
        """p − p_ref from the law at a level [Pa]."""
        p = self.C0 * eta + self.D0 * eta_t
        return p / (1.0 + eta / self.R) if self.deformed else p

    # -- the start ---------------------------------------------------------------------------
    def start_periodic(self) -> None:
        """Start on the periodic state of (4.17) to ``periodic_tolerance``, found by shooting
        (:func:`~pipeline.model.shooting.shoot_periodic`) from the expansion's periodic orbit
        (:meth:`start_on_expansion_orbit`); :attr:`shooting` reports its cost and residual."""
        if not getattr(self, "_ready", False):
            return
        self.start_on_expansion_orbit()
        tol = self.numerics.periodic_tolerance
        assert tol is not None
        # the run then steps on from it and measures the probes' change (relative to their
        # ranges) itself, stepping further while that is above the tolerance
        # one vessel's few hundred unknowns: the dense linearisation, whichever their number
        # (the matrix-free iteration is the large networks', ``shooting.DENSE_UNKNOWNS``)
        self.shooting = shoot_periodic(self, tol, segments=SEGMENTS, method="newton-anderson")
        self.iterations.clear()
        self.corrections.clear()

    def start_on_expansion_orbit(self) -> None:
        """Put the state on the expansion's periodic orbit at t = 0 (zeroth order +
        δ-correction, and the ε-correction when on), mapped to the moving domain:
        u(ξ) = v⁰⁰(Rξ) + η ξ ∂_r v⁰⁰(Rξ) + v⁰¹(Rξ), which vanishes at ξ = 1 to O(δ²)."""
        # each ε-correction starts from the expansion's of the same kind: (4.26) from (5.6), the
        # consistent one from the expansion's consistent one (v¹⁰ at ξ = r/R, η¹⁰, its ends)
        corr = ("delta",) + ((("epsilon",) if self.consistent else ("epsilon-paper",)) if self.epsilon else ())
        lin = Simulation(
            self.problem,
            replace(self.numerics, start="periodic"),
            replace(self.options, formulation="expansion", corrections=corr),
        )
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
        if self.consistent and lv.eta10 is not None:
            self.state10.eta = lv.eta10.copy()
            if lv.x10 is not None:
                self.state10.ends[:] = lv.x10

    def set_state(self, eta_m: np.ndarray, vz_cells_m_s: np.ndarray, end_states=None, memory=None) -> None:
        """Start from a given state: η at the nodes [m], v_z at all mapped radial nodes
        ξ_i (R + η) of every cell [m/s] (the wall row is ignored), end states; ``memory`` (of
        :meth:`memory`) carries what the steps before a level left (the predictor's last cells
        and radius, the ε-correction's source at the level before), so that a periodic state
        set at t = 0 with the memory of t = T steps on exactly as the run that reached it."""
        self._replay = None
        self.state0.eta = np.array(eta_m, dtype=float)  # a new array: yielded levels share the old
        nf = self.unit.n_free
        self.state0.vel = np.asfortranarray(np.asarray(vz_cells_m_s, dtype=float)[:nf].copy())
        if end_states is not None:
            self.state0.ends[:] = end_states
        self.forget_current(None)
        self._what = (None, None, None, None, None)
        self._eps_loads = []
        if memory is None:  # the first iterate of p̄: the level's pressure
            self._p_steps = [self._level_pressures([self.current()])[0]]
            self._a_before = self._prev_cells = None
        else:
            self._p_steps, self._a_before, self._prev_cells, before = memory
            if self.epsilon and before is not None:  # Adams–Bashforth's source at the level before
                a = self.cell_radius(self.state0.eta)
                self._eps_loads = [before, self._convective_load(self.state0.eta, a, self.state0.vel)]

    def memory(self) -> tuple:
        """What the last steps leave for the next (:meth:`set_state`)."""
        before = self._eps_loads[-2] if len(self._eps_loads) == 2 else None
        return (list(self._p_steps), self._a_before, self._prev_cells, before)

    #: what a step replaces (:meth:`snapshot`): the level's index and ε-correction, the step's
    #: midpoint values, the stepping memory, the running scales of the tolerances, the caches
    #: of the level
    _stepped = (
        "n",
        "v10",
        "last_step",
        "_eps_loads",
        "_what",
        "_a_before",
        "_p_steps",
        "_prev_cells",
        "_scale_p",
        "_scale_deta",
        "_den_min",
        "_ends_now",
        "_gq",
        "_eps_src",
    )

    def snapshot(self) -> tuple:
        """The level a step left and everything the next steps read of it (:meth:`restore`;
        a step replaces these arrays, never writes into them, but for the end states: copied)."""
        st, s10 = self.state0, self.state10
        arrays = (st.eta, st.vel, np.array(st.ends, dtype=float), s10.eta, np.array(s10.ends, dtype=float))
        return (attrgetter(*self._stepped)(self), arrays, self.iterations[-1], self.corrections[-1])

    def restore(self, snap: tuple) -> None:
        """Put the simulation at the level of a :meth:`snapshot`, as the step that made it left it
        (the tolerances' running scales: the larger of theirs and the current ones, as stepping
        that level again would leave them)."""
        values, (eta, vel, ends, eta10, ends10), its, corrections = snap
        for k, v in zip(self._stepped, values, strict=True):
            setattr(self, k, max(getattr(self, k), v) if k in ("_scale_p", "_scale_deta") else v)
        st, s10 = self.state0, self.state10
        st.eta, st.vel, s10.eta = eta, vel, eta10
        st.ends[...] = ends
        s10.ends[...] = ends10
        self.iterations.append(its)
        self.corrections.append(corrections)

    def replay(self, levels: list) -> None:
        """Let the next steps of :meth:`advance` restore the snapshots ``levels`` (of the steps
        from the current level, in order) instead of stepping again what they hold: the
        periodic start's run repeats the period its shooting stepped last from the state it
        returned (:func:`~pipeline.model.shooting.shoot_periodic`), the same steps from the
        same level and memory. Setting a state or taking a step forgets them."""
        self._replay = levels[::-1]

    def _next_level(self, p_old: np.ndarray, p_new: np.ndarray, d: np.ndarray) -> None:
        """:meth:`step`, or the next level of a :meth:`replay`."""
        if self._replay and self._replay[-1][0][0] == self.n + 1:
            self.restore(self._replay.pop())
        else:
            self.step(p_old, p_new, d)

    def level_pressures(self, eta: np.ndarray, vel: np.ndarray, ends: np.ndarray, k: int) -> np.ndarray:
        """p − p_ref at every node [Pa] (L, N_z+1) of L states at the step index k, η (L, N_z+1)
        [m], v_z at the free radial nodes (L, n_free, N_z) [m/s] and end states (L, 2): what
        :meth:`set_state` takes as the first iterate of p̄ without ``memory``, for many states
        at once (the shooting's linearisation)."""
        now = self.boundary([k])[0]
        return self._level_pressures([Level(k, now, e, v, x0=x) for e, v, x in zip(eta, vel, ends, strict=True)])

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
            eta10=self.state10.eta if self.consistent else None,
            x10=self.state10.ends if self.consistent else None,
        )

    def advance(self, n_steps: int, keep=None):
        """Advance by ``n_steps`` steps, yielding the kept levels (one step at a time: the step
        is nonlinear); their arrays are no longer the solver's once it steps on."""
        done = 0
        while done < n_steps:
            ks = self.n + np.arange(min(4096, n_steps - done) + 1)
            ends = self.boundary(ks)
            offs = self.step_offsets(ks, False)
            mask = None if keep is None else keep(ks[1:])
            for i in range(len(ks) - 1):
                self._next_level(ends[i], ends[i + 1], offs[i])
                if mask is not None and mask[i]:
                    # a step replaces η, v_z and v_z¹ by new arrays, never writes into them:
                    # only the end arrays, which it updates in place, are copied
                    lv = self.current()
                    yield Level(
                        lv.k,
                        lv.ends.copy(),
                        lv.eta0,
                        lv.vel0,
                        v10=lv.v10,
                        x0=self.state0.ends.copy(),
                        eta10=lv.eta10,
                        x10=None if lv.x10 is None else lv.x10.copy(),
                    )
            done += len(ks) - 1

    def step(self, p_old: np.ndarray, p_new: np.ndarray, d: np.ndarray) -> None:
        """One step n → n+1 (module docstring): a predictor of η^{n+1} with the last step's
        cells, then the cells' linear solve at the predicted geometry and Newton's method on
        p̄ at the active nodes, repeated from the geometry that produced while the predicted
        one was off it.

        Parameters
        ----------
        p_old, p_new : ndarray (2,)
            Pressures of Dirichlet ends at t^n and t^{n+1} [Pa].
        d : ndarray (2,)
            Data part of the outflow offsets of flux ends over the step [m³/s].
        """
        self._replay = None
        st = self.state0
        eta_n = st.eta
        a_n, hat = self._level_geometry()
        what_n = hat[:, 0]
        law = self._law_constants(eta_n)
        two_a = 2.0 * self.R + 2.0 * eta_n
        # the outflow offsets b = c x + d of flux ends
        b = [float(d[0]), float(d[1])]
        for side, coef in enumerate(self.system.state_coef):
            if coef is not None:
                b[side] += coef[2] * float(st.ends[side])
        # first iterate: p̄ extrapolated from the last two steps
        ps = self._p_steps
        p = 2.0 * ps[-1] - ps[-2] if len(ps) == 2 else (ps[-1].copy() if ps else np.zeros(self.axial.n_cells + 1))
        # at a Dirichlet end p̄ is given and the law gives η^{n+1}
        end_eta = []
        for side, node in self._dirichlet:
            p[node] = pm = 0.5 * (float(p_old[side]) + float(p_new[side]))
            end_eta.append((node, self._end_eta(pm, float(p_new[side]), float(eta_n[node]))))
        # the relative tolerance is on the largest pressure met so far: near p = 0 a relative
        # change of p itself is below the rounding of the terms that make it
        self._scale_p = max(self._scale_p, float(_max(np.abs(p))))
        # the ε-correction's source at the midpoint by Adams–Bashforth (explicit: it needs η^{n+1})
        load = None
        if self.epsilon:
            loads = self._eps_loads
            if not loads:
                loads = [self._convective_load(eta_n, a_n, st.vel)]
            load = 1.5 * loads[-1] - 0.5 * loads[-2] if len(loads) == 2 else loads[-1]
        p, de, eta_new, cells = self._geometry_passes(p, a_n, eta_n, hat, two_a, law, b, end_eta, load)
        # the level n+1
        if self.deformed and self._den_min <= 0.0:
            j = int(np.argmin(self.gam - p / (2.0 * self.R)))
            raise self._no_displacement(float(p[j]), f"at z = {self.axial.z[j]:.4g} m")
        a_new = self.cell_radius(eta_new)
        if _min(a_new) <= 0:
            j = int(np.argmin(a_new))
            raise SimulationError(
                f"the wall collapsed (R + eta <= 0) at z = {self.axial.zc[j]:.4g} m, t = {self.t + self.dt:.6g} s"
            )
        dp = p[1:] - p[:-1]
        hat_new = cells.x[:, : hat.shape[1]].copy()  # X0 and the ε-correction's ŵ¹
        hat_new[:, 0] -= (dp / self.axial.dz) * cells.x1
        self.last_step = {
            "p_mid_pa": p,
            "cells": cells,
            "dp": dp,
            "offsets_m3_s": b,
            "what_old": what_n,
            "what_new": hat_new[:, 0],
            "eta_old_m": eta_n,
            "eta_new_m": eta_new,
        }
        p1 = None
        if self.consistent:  # its pressure and displacement at the zeroth order's cells and law
            p1, eta1_new = self._correction_step(cells, hat, p, eta_n, eta_new, a_new, hat_new[:, 0], p_new)
            hat_new[:, 1] -= ((p1[1:] - p1[:-1]) / self.axial.dz) * cells.x1
        elif self.epsilon:  # (4.26): its midpoint flow, with no storage (the mass balance)
            self.last_step["q1_mid_m3_s"] = (math.pi * cells.abar) * (self.mu_hat @ (hat[:, 1] + hat_new[:, 1]))
        nf, m, nc = hat.shape
        phys = (self.V @ hat_new.reshape(nf, m * nc)).reshape(nf, m, nc)
        phys /= a_new
        u_new = phys[:, 0]
        if self.epsilon:
            self.v10 = phys[:, 1]
            self._eps_loads = [*self._eps_loads[-1:], self._convective_load(eta_new, a_new, u_new)]
        # end states step with the end pressures at the midpoint
        for side, coef in enumerate(self.system.state_coef):
            if coef is not None:
                node = 0 if side == 0 else -1
                st.ends[side] = coef[0] * st.ends[side] + coef[1] * p[node] + self.ends0[side].e
                if p1 is not None:  # the correction's end, unforced
                    ends10 = self.state10.ends
                    ends10[side] = coef[0] * ends10[side] + coef[1] * p1[node] + self.ends1[side].e
        if p1 is not None:
            self.state10.eta = eta1_new
        st.eta = eta_new
        st.vel = u_new
        self._what = (hat_new, u_new, a_new, eta_new, self.v10)
        self._a_before = a_n
        self._p_steps = [*self._p_steps[-1:], p]
        self.n += 1
        self.forget_current(p_new)

    def _correction_step(
        self,
        cells: _Cells,
        hat: np.ndarray,
        p0: np.ndarray,
        eta_n: np.ndarray,
        eta_new: np.ndarray,
        a_new: np.ndarray,
        what_new: np.ndarray,
        p_new: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """p̄¹ [Pa] at the midpoint and η¹ⁿ⁺¹ [m] of the consistent ε-correction over the step
        the zeroth order just took (``docs/model.md``, "The consistent ε-correction on the
        moving domain"): the zeroth order's step linearised in (η¹, p¹, v¹) at its own cells,
        with the convective load already in the cells' block 1, is linear, so one tridiagonal
        solve on the active nodes gives it exactly:

            Δη¹ = (p̄¹ f̄ + η¹ⁿ (p̄⁰/R − C0))/den,      (the midpoint law, linearised)
            k (2 a^{n+1} Δη¹ + 2 η¹ⁿ Δη⁰) + Q̄¹_out − Q̄¹_in = 0,   Q̄¹_e = q¹_e − cond_e Δp̄¹_e,

        f̄ = 1 + η̄⁰/R and den = C0/2 + D0/Δt − p̄⁰/(2R) (the zeroth order's own; 1, γ and no
        p̄⁰ term with the linear law), k = π V_j/Δt. The ends' laws without forcing: a flux
        end's outflow Y p̄¹ − c x¹ (Q¹ = 0 at a flow end), p̄¹ given at a Dirichlet end (0, or
        −ρ⟨v⁰²⟩/2 with ``epsilon_boundary = "total"``)."""
        R, c0 = self.R, self.C0
        k = self._k_area
        e1 = self.state10.eta
        den, fbar, c1, de0, grow = self._linearised_law(p0, eta_n, eta_new)
        q1 = (math.pi * cells.abar) * (self.mu_hat @ (hat[:, 1] + cells.x[:, 1]))
        b1 = [0.0, 0.0]  # the homogeneous ends' data part is zero: only a Windkessel's state
        for side, coef in enumerate(self.system.state_coef):
            if coef is not None:
                b1[side] = coef[2] * float(self.state10.ends[side])
        p1 = np.zeros_like(p0)
        dyn_mid = dyn_new = None
        if self._dirichlet and self.options.epsilon_boundary == "total":
            u_old = self.state0.vel
            u_new = (self.V @ what_new) / a_new
            dyn_old, dyn_new = self._dynamic_end_pressure(u_old), self._dynamic_end_pressure(u_new)
            dyn_mid = 0.5 * (dyn_old + dyn_new)
        for side, node in self._dirichlet:
            p1[node] = 0.0 if dyn_mid is None else dyn_mid[side]
        e1c1 = e1 * c1
        if dyn_mid is None:  # p̄¹ = 0 everywhere: the residual at p̄¹ = 0 without its zero terms
            res = grow * e1c1 / den + 2.0 * k * e1 * de0
            dq = q1
        else:
            res = grow * (p1 * fbar + e1c1) / den + 2.0 * k * e1 * de0
            dq = q1 - cells.cond * (p1[1:] - p1[:-1])
        res[:-1] += dq
        res[1:] -= dq
        y0, y1 = self.flux
        if y0 is not None:
            res[0] += y0 * p1[0] - b1[0]
        if y1 is not None:
            res[-1] += y1 * p1[-1] - b1[1]
        flows, off = cells.jac
        lo, hi = self.lo, self.hi
        diag = (grow * fbar / den + flows)[lo:hi]
        if hi - lo > 1:
            _, _, _, dp, info = _lapack().dgtsv(off, diag, off, -res[lo:hi])
            if info != 0:
                raise SimulationError(
                    f"the epsilon-correction's matrix is singular at t = {self.t + self.dt:.6g} s (info {info})"
                )
        else:
            dp = -res[lo:hi] / diag
        p1[lo:hi] += dp
        eta1 = e1 + (p1 * fbar + e1c1) / den
        for side, node in self._dirichlet:
            if self.D0 == 0.0:  # the law at t^{n+1}, as the zeroth order's end (``_end_eta``)
                p1_new = 0.0 if dyn_new is None else float(dyn_new[side])
                if self.deformed:
                    eta1[node] = p1_new * (1.0 + eta_new[node] / R) / (c0 - float(p_new[side]) / R)
                else:
                    eta1[node] = p1_new / c0
        self.last_step["p1_mid_pa"] = p1
        self.last_step["q1_mid_m3_s"] = q1 - cells.cond * (p1[1:] - p1[:-1])
        self.last_step["offsets1_m3_s"] = b1
        return p1, eta1

    def _linearised_law(self, p0: np.ndarray, eta_n: np.ndarray, eta_new: np.ndarray) -> tuple:
        """The zeroth order's step linearised at every node for the consistent correction
        (:meth:`_correction_step`; the single vessel's and, bound to it, a network's with R, C0,
        D0 per node): den = C0/2 + D0/Δt − p̄⁰/(2R) [Pa/m], f̄ = 1 + η̄⁰/R, the coefficient
        p̄⁰/R − C0 of η¹ⁿ [Pa/m] (γ, 1 and −C0 with the linear law), Δη⁰ [m] and the area
        change's 2k a^{n+1} [m²/s]."""
        R, c0 = self.R, self.C0
        de0 = eta_new - eta_n
        den: np.ndarray | float
        fbar: np.ndarray | float
        c1: np.ndarray | float
        if self.deformed:
            den = self.gam - p0 / (2.0 * R)
            fbar = 1.0 + (eta_n + 0.5 * de0) / R
            c1 = p0 / R - c0
        else:  # γ, 1 and −C0 (scalars, or per node on a network): the values of every node
            den, fbar, c1 = self.gam, 1.0, -c0
        grow = 2.0 * self._k_area * (R + eta_new)  # ∂(area change)/∂Δη¹ = 2k a^{n+1}
        return den, fbar, c1, de0, grow

    def _dynamic_end_pressure(self, u: np.ndarray) -> np.ndarray:
        """−ρ⟨v_z²⟩/2 at the two end nodes [Pa] (2,) of the free values ``u`` (n_free, N_z) of a
        level: ⟨v²⟩ = 2∫₀¹ u² ξ dξ on the mapped section, the profile extrapolated to the end
        node from its two nearest cells (as :func:`~pipeline.model.corrections.dynamic_end_pressure`)."""
        if u.shape[1] > 1:
            ends = np.stack([1.5 * u[:, 0] - 0.5 * u[:, 1], 1.5 * u[:, -1] - 0.5 * u[:, -2]], axis=1)
        else:
            ends = np.stack([u[:, 0], u[:, 0]], axis=1)
        mean_sq = 2.0 * np.sum(ends * (self.Mh @ ends), axis=0)
        return -0.5 * self.rho * mean_sq

    def heat_step_matrix(self) -> np.ndarray:
        """The last step's map of the ε-correction's v_z¹ at the free radial nodes, cell by
        cell, (N_z, n_free, n_free) [-]: v_z¹^{n+1} = T v_z¹^n + (the source's part), with
        T = (aⁿ/a^{n+1}) V (D⁻¹ − κŜ)⁻¹ (D⁻¹ − 2λμ/(2ā²) + κŜ) Vᵀ M (step 2 of the module
        docstring: the cells' operator at the step's geometry, D⁻¹ = ρ/Δt + λμ/(2ā²)). v_z¹
        does not act back on the zeroth order, so over a period v_z¹ is affine in itself
        (:mod:`pipeline.model.shooting`)."""
        s = self.last_step
        abar = s["cells"].abar
        a_n, a_new = self.cell_radius(s["eta_old_m"]), self.cell_radius(s["eta_new_m"])
        kap = self.rho_dt * (abar - a_n) / abar  # ρ c / 2, c = (a_x − aⁿ)/(Δt ā), a_x = 2ā − aⁿ
        lb = self.lam[None, :] * ((0.5 * self.mu) / (abar * abar))[:, None]  # (N_z, n_free)
        eye = np.eye(self.unit.n_free)[None]
        ks = kap[:, None, None] * self.Shat[None]
        t = np.linalg.solve(eye * (self.rho_dt + lb)[:, :, None] - ks, eye * (self.rho_dt - lb)[:, :, None] + ks)
        return (self.V[None] @ t @ self.VTM[None]) * (a_n / a_new)[:, None, None]

    def _level_geometry(self) -> tuple[np.ndarray, np.ndarray]:
        """The cells' radius a [m] and the coordinates Vᵀ M (a u) of u = v_z (and of v_z¹ with
        the ε-correction) of the current level, (n_free, 1 or 2, N_z) [m²/s] (kept from the
        step that made it, unless the state was set since)."""
        hat, vel, a, eta, v10 = self._what
        st = self.state0
        if hat is not None and vel is st.vel and eta is st.eta and v10 is self.v10:
            return a, hat
        a = self.cell_radius(st.eta)
        hat = np.empty((self.unit.n_free, 2 if self.epsilon else 1, self.axial.n_cells))
        hat[:, 0] = self.VTM @ (st.vel * a)
        if self.epsilon:
            hat[:, 1] = self.VTM @ (self.v10 * a)
        return a, hat

    def _geometry_passes(self, p, a_n, eta_n, hat, two_a, law, b, end_eta, load=None):
        """The predictor and the corrector of a step (the single vessel's and, bound to it, a
        network's, :class:`~pipeline.model.network_free_boundary.NetworkFreeBoundary`): from
        the first iterate ``p`` of p̄, the Newton passes at the predicted geometry and again at
        the geometry each produced until it settles. Returns (p̄, Δη, η^{n+1}, the cells)."""
        what_n = hat[:, 0]
        # the predictor: one Newton pass with the last step's cells at ā extrapolated
        # (at a start, the cells at the geometry of the level, c = 0: what the predictor reads
        # of them, pred, s and the conductances, depends on that geometry alone, so it is kept
        # for the next start at the same radii, as the linearisation's velocity columns are)
        prev = self._prev_cells
        if prev is None:
            rest = self._rest_cells
            if rest is None or not np.array_equal(rest[0], a_n):
                rest = self._rest_cells = (a_n.copy(), self._cells(a_n, a_n, hat[:, :1], PREDICTOR_TOLERANCE))
            prev = rest[1]
        abar = a_n if self._a_before is None else 1.5 * a_n - 0.5 * self._a_before
        # μ̂ᵀŵ^{n+1} at a zero gradient through the last step's adjoint: zᵀ((ρ/Δt − lb) ŵⁿ + κ Ŝ ŵⁿ)
        # = yᵀŵⁿ with y = (ρ/Δt − lb) z − κ Ŝ z (Ŝ skew), μ̂ added
        q0 = (math.pi * abar) * np.add.reduce(prev.pred * what_n, 0)
        p, de, its = self._newton(p, two_a, law, q0, abar * abar * prev.s, b, prev.jac, 1)
        eta_x = eta_n + de
        for node, value in end_eta:
            eta_x[node] = value
        # the corrector, again from the geometry it produced while that is off the one it used by
        # more than geometry_tolerance of the largest step change of η met (only in steps whose
        # geometry the predictor misses: large, fast changes of the radius; it then tends to the
        # implicit midpoint's geometry)
        for corrections in range(1, self.max_geometry_passes + 1):  # noqa: B007
            cells = self._cells(a_n, self.cell_radius(eta_x), hat, self.tolerance, load)
            p, de, passes = self._newton(p, two_a, law, cells.q0, cells.cond, b, cells.jac)
            its += passes
            eta_new = eta_n + de
            for node, value in end_eta:
                eta_new[node] = value
            gap = float(_max(np.abs(eta_new - eta_x)))
            if corrections == 1:  # the scale: the largest change of η over a step so far
                self._scale_deta = max(self._scale_deta, float(_max(np.abs(de))))
            if gap <= self.geometry_tolerance * self._scale_deta:
                break
            eta_x = eta_new
        else:
            raise SimulationError(
                f"the free-boundary step's geometry did not settle in {self.max_geometry_passes} corrector passes at "
                f"t = {self.t + self.dt:.6g} s (the radius it produced differs by {gap:.3g} m from the one its cells "
                "used); try a smaller time_step_s"
            )
        self.iterations.append(its)
        self.corrections.append(corrections)
        self._prev_cells = cells
        return p, de, eta_new, cells

    def _end_eta(self, p_mid: float, p_new: float, eta_n: float) -> float:
        """η^{n+1} at a Dirichlet end [m]: from the law at t^{n+1} on an elastic wall (no
        undamped ±1 mode at the end), else the midpoint law at the end pressures [Pa]."""
        R, c0 = self.R, self.C0
        if self.D0 == 0.0:
            if not self.deformed:
                return p_new / c0
            den = c0 * R - p_new
            if den <= 0:
                raise SimulationError(
                    f"the end pressure {p_new:.6g} Pa reaches C0 R = {c0 * R:.6g} Pa at "
                    f"t = {self.t:.6g} s: the deformed wall law has no displacement there"
                )
            return p_new * R / den
        if not self.deformed:
            return eta_n + (p_mid - c0 * eta_n) / self.gam
        den = self.gam - p_mid / (2.0 * R)
        if den <= 0:
            raise self._no_displacement(p_mid, "at an end")
        return eta_n + (p_mid * (1.0 + eta_n / R) - c0 * eta_n) / den

    def _conductances(self, cond: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The flows' part of the Newton matrix: its diagonal over all nodes (with the flux
        ends' y) and its off-diagonal over the active ones [m³/(s Pa)]."""
        y0, y1 = self.flux
        flows = np.zeros(cond.size + 1)
        flows[:-1] = cond
        flows[1:] += cond
        if y0 is not None:
            flows[0] += y0
        if y1 is not None:
            flows[-1] += y1
        return flows, -cond[self.lo : self.hi - 1]

    def _law_constants(self, eta_n: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """What the midpoint law needs of the level n (``_newton``): 1 + η^n/R (deformed) or 1,
        C0 η^n [Pa], the numerator of dΔη/dp̄ [Pa/m] and the s2 of den = γ − s2 p̄ [1/m]: Δη =
        (p̄ f0 − C0 ηⁿ)/den, dΔη/dp̄ = num/den²."""
        c0e = self.C0 * eta_n
        if not self.deformed:  # (read only: the same arrays every level)
            return self._linear_law[0], c0e, self._linear_law[1], 0.0
        # num = γ f0 − C0 ηⁿ/(2R) = γ + ηⁿ (γ − C0/2)/R
        return 1.0 + eta_n / self.R, c0e, self.gam + eta_n * self._num_slope, 0.5 / self.R

    def _no_displacement(self, p_pa: float, where: str) -> SimulationError:
        """The error of a midpoint pressure beyond the deformed law's range over a step."""
        return SimulationError(
            f"the wall law has no displacement for p - p_ref = {p_pa:.6g} Pa {where}, t = {self.t:.6g} s (the "
            f"deformed law p (1 + eta/R) = C0 eta + D0 deta/dt needs p < {2 * self.R * self.gam:.6g} Pa over a "
            "step): the wall ruptures; lower the pressures"
        )

    def _cells(self, a_n: np.ndarray, a_x: np.ndarray, hat: np.ndarray, tol: float, load=None) -> _Cells:
        """The cells over the step at the geometry of a^n and a^{n+1} = ``a_x`` [m]: ā,
        c = (a^{n+1} − a^n)/(Δt ā), and ŵ^{n+1} = X0 − (∂p̄/∂z) X1, so that
        Q̄_e = q0_e − cond_e (p̄_{e+1} − p̄_e) (module docstring). One solve serves the blocks
        [ŵⁿ, (ŵ¹ⁿ of the ε-correction with the source's ``load`` at the midpoint), ā μ̂, μ̂]:
        the last with Aᵀ = D⁻¹ + κ Ŝ (Ŝ is skew), the adjoint of the next step's predictor."""
        rho_dt = self.rho_dt
        abar = 0.5 * (a_n + a_x)
        if _min(abar) <= 0.0:
            j = int(np.argmin(abar))
            raise SimulationError(
                f"the wall collapsed (R + eta <= 0) at z = {self.axial.zc[j]:.4g} m, t = {self.t + self.dt:.6g} s"
            )
        kap = (0.5 * rho_dt) * (a_x - a_n) / abar  # ρ c / 2
        a2 = abar * abar
        lb = self.lam_col * ((0.5 * self.mu) / a2)
        dinv = 1.0 / (rho_dt + lb)
        nf, m, nc = hat.shape
        rhs = np.empty((nf, m + 2, nc))
        em = rho_dt - lb
        sw = (self.Shat @ hat.reshape(nf, m * nc)).reshape(nf, m, nc)
        sw *= kap
        np.multiply(em[:, None, :], hat, out=rhs[:, :m])
        rhs[:, :m] += sw
        if load is not None:
            rhs[:, 1] += load
        np.multiply(self.mu_col, abar, out=rhs[:, m])
        rhs[:, m + 1] = self.mu_col
        x = self._cell_solve(rhs, self._block_signs[m] * kap, dinv, tol)
        x0, x1, z = x[:, 0], x[:, m], x[:, m + 1]
        pi_abar = math.pi * abar
        q0 = pi_abar * (self.mu_hat @ (hat[:, 0] + x0))
        cond = pi_abar * (self.mu_hat @ x1) / self.axial.dz
        pred = em * z - kap * (self.Shat @ z) + self.mu_col
        return _Cells(x, abar, x1, q0, cond, pred, cond / a2, self._conductances(cond))

    def _newton(
        self, p: np.ndarray, two_a: np.ndarray, law, q0: np.ndarray, cond: np.ndarray, b: list, jac, passes=None
    ):
        """p̄ at the active nodes from the nodal relations at the cells' geometry (the law
        solved for Δη(p̄), the area change, the cell flows Q̄ = q0 − cond Δp̄): Newton's method on
        a tridiagonal SPD Jacobian, from the iterate ``p`` [Pa] (updated in place), to the
        tolerance or (``passes``) that many passes; ``two_a`` = 2 (R + ηⁿ) [m]. Returns p̄ [Pa],
        Δη [m] (a work array: Dirichlet end nodes not set, valid until the next call) and the
        passes.

        Δη is the last evaluation's continued linearly by the last update: its error is that
        update squared (below the rounding once converged; a predictor's feeds c at O(Δt²)).
        The arithmetic writes into the work arrays of ``_nodal`` (a pass is a few dozen
        operations on short vectors: their allocation would be a third of its time)."""
        lapack = _lapack()
        y0, y1 = self.flux
        k_area = self._k_area
        f0, c0e, num, s2 = law
        den, de, dde, area, tmp, diag, dq = self._nodal
        flows, off = jac
        lo, hi = self.lo, self.hi
        tol = self.tolerance * self._scale_p
        gam = self.gam
        change_p = last_p = math.inf
        linear = not self.deformed
        if linear:  # den = γ and dΔη/dp̄ fixed over the passes: so is the curvature bound's (s2 = 0)
            den.fill(gam)
            np.divide(num, den, out=dde)
            dde /= den
            curv_max = float(_max((2.0 * k_area * dde * dde)[lo:hi])) if hi > lo else 0.0
        for it in range(1, self.max_iterations + 1):
            # the law, Δη = (p̄ f0 − C0 ηⁿ)/den, den = γ − s2 p̄ (s2 = 1/(2R) deformed, 0 linear)
            if linear:
                np.subtract(p, c0e, out=de)  # f0 = 1
                de /= den
            else:
                np.multiply(p, -s2, out=den)
                den += gam
                np.multiply(p, f0, out=de)
                de -= c0e
                de /= den
                np.divide(num, den, out=dde)
                dde /= den
            # the residual: area change plus the flows out of each node's volume
            np.subtract(p[1:], p[:-1], out=dq)
            dq *= cond
            np.subtract(q0, dq, out=dq)
            np.add(two_a, de, out=area)
            area *= k_area
            res = area * de
            res[:-1] += dq
            res[1:] -= dq
            if y0 is not None:
                res[0] += y0 * p[0] - b[0]
            if y1 is not None:
                res[-1] += y1 * p[-1] - b[1]
            # the Jacobian's diagonal: the area change's derivative plus the conductances
            np.multiply(k_area, de, out=tmp)
            tmp += area
            tmp *= dde  # dA/dp̄ = k (2a + 2Δη) Δη'
            np.add(tmp, flows, out=diag)
            np.negative(res, out=res)
            if hi - lo > 1:
                _, _, _, dp, info = lapack.dgtsv(off, diag[lo:hi], off, res[lo:hi])
            else:  # one active node (two cells between Dirichlet ends): LAPACK refuses n = 1 here
                dp, info = res[lo:hi] / diag[lo:hi], 0
            if info != 0:
                raise SimulationError(
                    f"the free-boundary step's Newton matrix is singular at t = {self.t + self.dt:.6g} s (info {info})"
                )
            p[lo:hi] += dp
            de[lo:hi] += dde[lo:hi] * dp
            if it == passes:  # a predictor's pass: the corrector checks what it leads to
                break
            change_p = float(_max(np.abs(dp))) if dp.size else 0.0
            if not linear:  # den at the updated p̄ is at least this (|Δp̄| ≤ change_p): the step's check of the law
                self._den_min = float(_min(den[lo:hi])) - s2 * change_p if hi > lo else gam
            if not math.isfinite(change_p):
                raise SimulationError(f"the free-boundary iteration diverged at t = {self.t + self.dt:.6g} s")
            if change_p <= tol:
                break
            # the nonlinearity is nodal: the residual left by this update is at most
            # ½ max|r''| |Δp|² (r'' = 2 k Δη'² + (dA/dp̄) Δη''/Δη', Δη''/Δη' = 2 s2/den, the nodes'
            # second derivative, taken twice for its change over the update), and the Jacobian,
            # an M-matrix dominant by the area term, maps it to a pressure error of at most that
            # over min(dA/dp̄)
            if not linear:
                curv_max = float(_max((2.0 * k_area * dde * dde + tmp * (2.0 * s2) / den)[lo:hi]))
            if curv_max * change_p * change_p <= tol * float(_min(tmp[lo:hi])):
                break
            # near a singular law the updates stall at the rounding of the terms: converged
            if it >= 3 and change_p <= 100 * tol and change_p >= 0.5 * last_p:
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
                f"t = {self.t + self.dt:.6g} s (last relative change of the pressure "
                f"{change_p / self._scale_p:.3g}); {hint}"
            )
        return p, de, it

    def _cell_solve(self, rhs: np.ndarray, kap: np.ndarray, dinv: np.ndarray, tol: float) -> np.ndarray:
        """X of (D⁻¹ − κ Ŝ) X = rhs for every block and cell: ``rhs`` (n_free, B, N_z), κ =
        ``kap`` (B, N_z), D = ``dinv`` (n_free, N_z). The Neumann series X = Σ (D κ Ŝ)ᵏ D rhs,
        summed until its tail is below ``tol`` (relative) by the bound q = max|κ| Δt/ρ ‖Ŝ‖₂
        on the 2-norm of D κ Ŝ (D ≤ Δt/ρ); when q ≥ 1/2 the cells are solved directly."""
        q = float(_max(np.abs(kap.ravel()))) * (self.dt / self.rho) * self.shat_norm
        d3 = dinv[:, None, :]
        dr = d3 * rhs
        if q == 0.0:
            return dr
        nf, nb, nc = rhs.shape
        if q < 0.5:
            # the tail after k terms is at most q^(k+1)/(1 − q) of |D rhs|
            sweeps = max(math.ceil(math.log(tol * (1.0 - q)) / math.log(q)) - 1, 1)
            dk = (d3 * kap).reshape(nf, nb * nc)
            dr2 = dr.reshape(nf, nb * nc)
            x = dr2
            shat = self.Shat
            for _ in range(sweeps):
                x = dr2 + dk * (shat @ x)
            return x.reshape(nf, nb, nc)
        diag = np.broadcast_to(1.0 / d3, (nf, nb, nc)).reshape(nf, -1).T  # (B N_z, n_free)
        mats = diag[:, :, None] * np.eye(nf)[None] - kap.reshape(-1)[:, None, None] * self.Shat[None]
        sol = np.linalg.solve(mats, rhs.reshape(nf, -1).T[:, :, None])[:, :, 0]
        return sol.T.reshape(nf, nb, nc)

    def _convective_load(self, eta: np.ndarray, a: np.ndarray, u_free: np.ndarray) -> np.ndarray:
        """Vᵀ of a ∫ ξ f φ_i dξ, f = −ρ (v_r ∂_r v + v ∂_z v), at every cell [Pa m] (free
        rows), v_r from the axis, −(1/r)∫₀ʳ s ∂_z v ds, in the mapped coordinate; ``a`` the
        cells' radius [m]. v vanishes at the wall node, so only the free rows enter products
        with it; ∂_z v at fixed r = ∂_z u − ξ (a_z/a) ∂_ξ u."""
        ratio = eta[1:] - eta[:-1]
        ratio /= a * self.axial.dz  # a_z / a
        u_z = u_free @ self._dz_cells if self._dz_cells is not None else self.axial.cell_derivative(u_free)
        return self._convective_source(a, ratio, u_free, u_z)

    def _convective_source(self, a: np.ndarray, ratio: np.ndarray, u_free: np.ndarray, u_z: np.ndarray) -> np.ndarray:
        """:meth:`_convective_load` from the cells' a_z/a [1/m] and ∂_z u at fixed ξ [1/s]
        (the single vessel's and, bound to it, a network's, whose ∂_z stays within each
        vessel: :class:`~pipeline.model.network_free_boundary.NetworkFreeBoundary`) [Pa m]."""
        nf = u_free.shape[0]
        u_xi = self._grad_free @ u_free
        dvz = self._minus_xi_col * ratio
        dvz *= u_xi
        dvz[:nf] += u_z
        # v_r / a = −(1/ξ) ∫₀^ξ s ∂_z v ds (zero on the axis): the cumulative integral over ξ
        f = (self._cumulative_over_xi @ dvz) * u_xi
        f[:nf] -= u_free * dvz[:nf]
        return a * (self._rho_vtmf @ f)

    # -- observation ---------------------------------------------------------------------------
    def _ends_at(self, levels: list[Level], q: np.ndarray, eta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """End pressures [Pa] and outward flows [m³/s] at L levels (each (L, 2)): given at
        Dirichlet ends (flow extrapolated), from the law and the half volume's balance at flux
        ends."""
        ks = np.array([lv.k for lv in levels])
        given = np.array([lv.ends for lv in levels])
        states = np.array([lv.x0 if lv.x0 is not None else np.zeros(2) for lv in levels])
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

    def _correction_levels(
        self, levels: list[Level], eta: np.ndarray, q0: np.ndarray, p0: np.ndarray, q_out0: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The consistent ε-correction at L levels: η¹ [m] and p¹ [Pa] at the nodes (L, N_z+1),
        its cells' flows Q¹ (L, N_z) and its outward end flows (L, 2) [m³/s]; p¹ from the
        linearised law p¹ f + p⁰ η¹/R = C0 η¹ + D0 ∂η¹/∂t (f = 1 + η⁰/R; f = 1 and no p⁰ term
        with the linear law), ∂η¹/∂t from the linearised mass balance of each node's volume,
        2π (a ∂η¹/∂t + η¹ ∂η⁰/∂t) V = Q¹_in − Q¹_out, the flux ends' own law without forcing
        (as :meth:`_ends_at` for the zeroth order), p¹ given at Dirichlet ends."""
        eta1 = np.array([lv.eta10 for lv in levels])
        q1 = self.flow(eta, np.array([lv.v10 for lv in levels]))
        R, c0, d0 = self.R, self.C0, self.D0
        vol = self.axial.volume
        a = R + eta
        lead = 1.0 + eta / R if self.deformed else np.ones_like(eta)
        static = c0 * eta1 - (p0 * eta1 / R if self.deformed else 0.0)  # the law's part without rates
        p1 = np.empty_like(eta)
        # the interior: ∂η⁰/∂t and ∂η¹/∂t from the nodes' volumes
        k_in = 2.0 * math.pi * a[:, 1:-1] * vol[1:-1]
        rate0 = (q0[:, :-1] - q0[:, 1:]) / k_in
        rate1 = (q1[:, :-1] - q1[:, 1:]) / k_in - eta1[:, 1:-1] * rate0 / a[:, 1:-1]
        p1[:, 1:-1] = (static[:, 1:-1] + d0 * rate1) / lead[:, 1:-1]
        ks = np.array([lv.k for lv in levels])
        states = np.array([lv.x10 if lv.x10 is not None else np.zeros(2) for lv in levels])
        b1 = self.level_offsets(ks, states, correction=True)
        q_out1 = np.empty((len(levels), 2))
        dyn = None
        if self._dirichlet and self.options.epsilon_boundary == "total":
            dyn = np.array([self._dynamic_end_pressure(lv.vel0) for lv in levels])
        for side, (node, cell) in enumerate(((0, 0), (-1, -1))):
            if self.flux[side] is None:
                p1[:, node] = 0.0 if dyn is None else dyn[:, side]
                q_out1[:, side] = -(1.5 * q1[:, 0] - 0.5 * q1[:, 1]) if side == 0 else 1.5 * q1[:, -1] - 0.5 * q1[:, -2]
                continue
            y = self.level_y[side]
            k = 2.0 * math.pi * a[:, node] * vol[node]
            sign = -1.0 if side == 0 else 1.0  # the cell's flow into the end's volume is sign·Q
            rate0 = (sign * q0[:, cell] - q_out0[:, side]) / k
            free = (sign * q1[:, cell] + b1[:, side]) / k - eta1[:, node] * rate0 / a[:, node]
            p1[:, node] = (static[:, node] + d0 * free) / (lead[:, node] + d0 * y / k)
            q_out1[:, side] = y * p1[:, node] - b1[:, side]
        return eta1, p1, q1, q_out1

    def _level_pressures(self, levels: list[Level]) -> np.ndarray:
        """p − p_ref at every node at L levels [Pa] (L, N_z+1)."""
        eta = np.array([lv.eta0 for lv in levels])
        q = self.flow(eta, np.array([lv.vel0 for lv in levels]))
        p_ends, _ = self._ends_at(levels, q, eta)
        a = self.R + eta[:, 1:-1]
        eta_t = (q[:, :-1] - q[:, 1:]) / (2.0 * math.pi * a * self.axial.volume[1:-1])
        p = np.empty_like(eta)
        p[:, 1:-1] = self.level_pressure(eta[:, 1:-1], eta_t)
        p[:, 0], p[:, -1] = p_ends[:, 0], p_ends[:, 1]
        return p

    def _radial_velocity(self, eta: np.ndarray, u_full: np.ndarray, q: np.ndarray, nodes: np.ndarray) -> np.ndarray:
        """v_r of (4.26) on the moving domain at the axial nodes ``nodes`` (interior) [m/s],
        (..., N_r, len(nodes)) for η (..., N_z+1), v_z (..., N_r, N_z), Q (..., N_z) [m, m/s,
        m³/s]: r v_r = a ∂η/∂t + a² ∫_ξ^1 s ∂_z v ds, with ∂_z v at fixed r and ∂η/∂t from the
        mass balance of the node's volume; v_r(a) = ∂η/∂t exactly."""
        unit, ax = self.unit, self.axial
        left, right = nodes - 1, nodes
        a_c = self.cell_radius(eta)
        a = self.R + eta[..., nodes]
        a_z = (a_c[..., right] - a_c[..., left]) / ax.dz
        u_z = (u_full[..., right] - u_full[..., left]) / ax.dz
        u_xi = 0.5 * (unit.gradient_nodes(u_full[..., right]) + unit.gradient_nodes(u_full[..., left]))
        dvz = u_z - self.xi_col * (a_z / a)[..., None, :] * u_xi
        inner = unit.cumulative_r_integral(dvz)
        eta_t = (q[..., left] - q[..., right]) / (2.0 * math.pi * a * ax.volume[nodes])
        num = (a * eta_t)[..., None, :] + (a * a)[..., None, :] * (inner[..., -1:, :] - inner)
        vr = np.zeros_like(num)
        vr[..., 1:, :] = num[..., 1:, :] / (a[..., None, :] * self.xi_col[1:])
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
        out["eta10_m"] = np.zeros_like(lv.eta0)
        if lv.v10 is not None:
            out["flow10_m3_s"] = self.flow(lv.eta0, lv.v10)
            u = u + self.unit.full(lv.v10)
        if lv.eta10 is not None:
            _, q_out0 = self._ends_at([lv], q0[None], lv.eta0[None])
            eta1, p1, _, _ = self._correction_levels([lv], lv.eta0[None], q0[None], out["pressure_pa"][None], q_out0)
            out["eta10_m"] = eta1[0]
            out["pressure_pa"] = out["pressure_pa"] + p1[0]
        out["eta_m"] = lv.eta0 + out["eta10_m"]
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
        eta = np.array([lv.eta0 for lv in levels])
        vel = np.array([lv.vel0 for lv in levels])
        q0 = self.flow(eta, vel)
        p_ends, q_out = self._ends_at(levels, q0, eta)
        a = self.R + eta[:, j]
        eta_t = (q0[:, j - 1] - q0[:, j]) / (2.0 * math.pi * a * ax.volume[j])
        p_mid = self.level_pressure(eta[:, j], eta_t)
        unit = self.unit
        nf = unit.n_free
        u = np.zeros((len(levels), unit.n_nodes, self.axial.n_cells))
        u[:, :nf] = vel
        vr = self._radial_velocity(eta, u, q0, np.array([j]))[:, :, 0]
        q1 = np.zeros_like(q0)
        eta1 = np.zeros_like(eta)
        if levels[0].v10 is not None:
            v1 = np.array([lv.v10 for lv in levels if lv.v10 is not None])
            q1 = 2.0 * math.pi * self.cell_radius(eta) ** 2 * (self.mh @ v1)
            u[:, :nf] += v1
        vz = 0.5 * (u[:, :, j - 1] + u[:, :, j])
        if levels[0].eta10 is not None:  # the consistent correction: its own law and ends
            p0 = self._level_pressures(levels)
            eta1, p1, _, q_out1 = self._correction_levels(levels, eta, q0, p0, q_out)
            p_ends = p_ends + p1[:, [0, -1]]
            p_mid = p_mid + p1[:, j]
            q_out = q_out + q_out1
        elif levels[0].v10 is not None:  # (4.26): its end flows from the cells
            q_out[:, 0] -= 1.5 * q1[:, 0] - 0.5 * q1[:, 1]
            q_out[:, 1] += 1.5 * q1[:, -1] - 0.5 * q1[:, -2]
        flow = q0 + q1
        wk = np.array([lv.x0[1] if lv.x0 is not None else 0.0 for lv in levels])
        cols = {
            "time_s": np.array([lv.k for lv in levels]) * self.dt,
            "eta_mid_m": eta[:, j] + eta1[:, j],
            "diameter_mid_m": 2.0 * (self.R + eta[:, j] + eta1[:, j]),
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
            "eta10_mid_m": eta1[:, j],
            WINDKESSEL_COLUMN: wk,
        }
        rows = np.column_stack([cols[c] for c in self.probe_columns])
        return rows, vz, vr

    # -- balances ------------------------------------------------------------------------------
    def cycle_balance(self) -> MovingBalance:
        """The mass balance on the moving domain (:class:`~pipeline.model.balance.MovingBalance`)."""
        return MovingBalance(self)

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

    def step_mid_flows(self) -> np.ndarray:
        """The cells' flows Q̄ at the midpoint of the last step [m³/s] (N_z,)."""
        s = self.last_step
        return s["cells"].q0 - s["cells"].cond * s["dp"]

    def step_end_flows(self) -> np.ndarray:
        """The +z flows into the first and out of the last active volume over the last step
        [m³/s] (2,)."""
        s = self.last_step
        p, qbar, b = s["p_mid_pa"], self.step_mid_flows(), s["offsets_m3_s"]
        y0, y1 = self.flux
        return np.array(
            [
                qbar[0] if y0 is None else b[0] - y0 * p[0],
                qbar[-1] if y1 is None else y1 * p[-1] - b[1],
            ]
        )

    def step_balance(self) -> dict[str, float]:
        """Work at the ends and dissipations over the last step, as rates [W]: ``work`` =
        p̄ Q at the two ends (into the tube), ``viscous`` = Σ Δz 2πμ w̄ᵀKw̄/ā², ``wall`` =
        Σ V_j 2πR D0 (Δη/Δt)² over the active nodes."""
        s = self.last_step
        p, q = s["p_mid_pa"], self.step_end_flows()
        wbar, abar = 0.5 * (s["what_old"] + s["what_new"]), s["cells"].abar  # ŵ̄: Vᵀ K V = Λ
        visc = 2.0 * math.pi * self.mu * self.axial.dz * float(np.sum((self.lam @ (wbar * wbar)) / abar**2))
        sl = slice(self.lo, self.hi)
        rate = (s["eta_new_m"] - s["eta_old_m"])[sl] / self.dt
        wall = 2.0 * math.pi * self.R * self.D0 * float(np.sum(self.axial.volume[sl] * rate**2))
        return {"work": float(p[0] * q[0] - p[-1] * q[1]), "viscous": visc, "wall": wall}
