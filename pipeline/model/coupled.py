"""The coupled wave–heat system shared by the zeroth-order problem (5.1)–(5.2) and the
δ-correction (5.3)–(5.4): the discrete operator of one vessel for a grid, a time step, a
scheme and its end conditions. Its two time integrators are in
:mod:`~pipeline.model.stepping`.

All three problems have the form, on the fixed domain (0, R) × (0, L),

    ∂η/∂t + (1/(2πR)) ∂Q/∂z = s(z, t),                         Q = 2π∫₀ᴿ r v dr
    ρ ∂v/∂t − μ (1/r) ∂_r(r ∂_r v) = −∂p/∂z − e(z, t) + f(r, z, t),   v(R) = 0 (after lifting)
    p = C η + D ∂η/∂t + q(z, t),

with p (or η) given at z = 0, L; (5.1) has s = e = q = f = 0. The δ-correction brings the
sources of (5.3)–(5.4) and a uniform lifting of its wall value, the consistent ε-correction
the convective forcing f (see ``corrections``).

Space: :class:`~pipeline.model.radial.RadialMesh` × :class:`~pipeline.model.axial.AxialGrid`.

Time, two schemes (in :mod:`~pipeline.model.stepping`; ``docs/model.md`` gives the derivations):

``"second-order"``
    Crank–Nicolson on the whole coupled system. The radial unknowns are eliminated cell by
    cell (the radial matrix is the same in every cell), which leaves one tridiagonal system
    for the interior pressures p^{n+1/2}: every step costs O(N_z·N_r) with matrices factored
    once. It conserves the discrete energy of Prop. 3.4 exactly (see ``energy``).

``"douglas-rachford"``
    The paper's §6 splitting: a heat solve for v with the latest pressure, then an implicit
    wave solve for η (6.1) with the wall friction of that velocity, and the two repeated once
    with the updated values. Backward Euler in both substeps; first order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .axial import AxialGrid
from .ends import BoundEnd
from .radial import RadialMesh, SpectralRadial, TridiagonalSPD

__all__ = ["CoupledState", "StepSources", "StepReport", "CoupledSystem", "SCHEMES", "theta_of"]

SCHEMES = ("second-order", "douglas-rachford")


@dataclass
class CoupledState:
    """State at one time level.

    Attributes
    ----------
    eta : ndarray
        Displacement at the nodes [m], shape (N_z+1,).
    vel : ndarray
        Radial velocity profiles at the free radial nodes of every cell [m/s],
        shape (n_free, N_z), Fortran order.
    p_last : ndarray
        The last pressure computed at the nodes [Pa] (used by Douglas–Rachford).
    ends : ndarray (2,)
        The states of the inlet and outlet conditions (a Windkessel's capacitor pressure
        [Pa]; 0 for a condition without state).
    """

    eta: np.ndarray
    vel: np.ndarray
    p_last: np.ndarray
    ends: np.ndarray = field(default_factory=lambda: np.zeros(2))

    def copy(self) -> CoupledState:
        return CoupledState(self.eta.copy(), np.asfortranarray(self.vel.copy()), self.p_last.copy(), self.ends.copy())


@dataclass
class StepSources:
    """Data of one step n → n+1. Arrays may be None (zero).

    For Crank–Nicolson the ``*_mid`` values are at t^{n+1/2}; Douglas–Rachford uses the
    ``*_new`` values (t^{n+1}) for everything.

    Attributes
    ----------
    end_new, end_mid : ndarray (2,)
        Boundary data of Dirichlet ends at z = 0 and z = L: pressures [Pa] if
        ``end_kind == "pressure"``, displacements [m] if ``"displacement"`` (ignored at flux
        ends).
    end_kind : str
    end_b : ndarray (2,), optional
        Data part d of the outflow offset of flux ends at the step's θ-point [m³/s].
    state_e : ndarray (2,), optional
        Forcing e of the state recurrence of stateful ends [Pa].
    q_new, q_mid : ndarray (N_z+1,)
        Pressure-law offset q [Pa].
    s_mid : ndarray (N_z+1,)
        Mass source s [m/s] (a difference quotient over the step).
    e_mid : ndarray (N_z,)
        Extra cell forcing e [Pa/m] added to the pressure gradient.
    flux_mid : ndarray (N_z,)
        Extra flow rate [m³/s] from the lifted wall value (π R² g).
    load_mid : ndarray (n_free, N_z)
        Load of a radially varying momentum source in every cell [Pa·m] (∫ f φ_i r dr; the
        convective forcing of the ε-correction).
    """

    end_new: np.ndarray
    end_mid: np.ndarray
    end_kind: str = "pressure"
    end_b: np.ndarray | None = None
    state_e: np.ndarray | None = None
    q_new: np.ndarray | None = None
    q_mid: np.ndarray | None = None
    s_mid: np.ndarray | None = None
    e_mid: np.ndarray | None = None
    flux_mid: np.ndarray | None = None
    load_mid: np.ndarray | None = None


@dataclass
class StepReport:
    """What one Crank–Nicolson step computed at t^{n+1/2} (for energy balances)."""

    p_mid: np.ndarray
    q_mid_cells: np.ndarray
    q_out: np.ndarray  # outward flow of the two ends [m³/s] (flux ends; extrapolated otherwise)


class CoupledSystem:
    """The discrete operator of (5.1)/(5.3) for a given grid, time step, scheme and end kinds.

    The pressure unknowns of a step are the *active* nodes: the interior ones and the end
    nodes of flux ends (whose half control volume joins the mass balance with the boundary
    flow Q_out = Y p − b); the end nodes of Dirichlet ends carry their given pressure. The
    operator depends on the ends only through their kind and step admittance Y, so the
    zeroth-order problem and its δ-correction (which sees the same laws without forcing)
    share it.

    Parameters
    ----------
    stiffness_pa_m, damping_pa_s_m : float
        C and D of the pressure law (5.2) [Pa/m], [Pa·s/m].
    radius_m : float
        R [m].
    density_kg_m3, viscosity_pa_s : float
        ρ_F, μ_F.
    axial : AxialGrid
    radial : RadialMesh or SpectralRadial
    dt_s : float
        Time step [s].
    scheme : str
        One of :data:`SCHEMES`.
    ends : (BoundEnd, BoundEnd), optional
        The inlet and outlet conditions bound to this step and scheme (default: both
        Dirichlet, i.e. given pressures).
    """

    def __init__(
        self,
        stiffness_pa_m: float,
        damping_pa_s_m: float,
        radius_m: float,
        density_kg_m3: float,
        viscosity_pa_s: float,
        axial: AxialGrid,
        radial: RadialMesh | SpectralRadial,
        dt_s: float,
        scheme: str,
        ends: tuple[BoundEnd, BoundEnd] | None = None,
    ) -> None:
        if scheme not in SCHEMES:
            raise ValueError(f"unknown scheme {scheme!r}")
        self.C, self.D, self.R = stiffness_pa_m, damping_pa_s_m, radius_m
        self.rho, self.mu = density_kg_m3, viscosity_pa_s
        self.axial, self.radial, self.dt, self.scheme = axial, radial, dt_s, scheme
        self.theta = theta_of(scheme)
        rho, mu, dt, R = self.rho, self.mu, self.dt, self.R
        m = radial.load
        self.m2pi = 2.0 * math.pi * m  # Q = m2pi · v
        nz = axial.n_cells
        # end kinds: Y of a flux end (None: Dirichlet), and the state recurrence (A, B, c)
        self.ends = ends
        self.flux_y: tuple[float | None, float | None] = (None, None) if ends is None else (ends[0].Y, ends[1].Y)
        self.state_coef: tuple[tuple[float, float, float] | None, ...] = tuple(
            (b.A, b.B, b.c) if b is not None and b.stateful else None for b in (ends or (None, None))
        )
        self.lo = 0 if self.flux_y[0] is not None else 1
        self.hi = nz + 1 if self.flux_y[1] is not None else nz
        vol_a = axial.volume[self.lo : self.hi]
        if scheme == "second-order":
            self.heat = radial.operator(rho / dt, 0.5 * mu)
            self.heat_rhs = radial.combination(rho / dt, -0.5 * mu)
            self.w = self.heat.solve(m.copy())
            self.S = math.pi * float(m @ self.w)  # Q^{n+1/2} = Q* − S·G
            # Q* = π m·(v^n + A⁻¹B v^n) = π (m + B A⁻¹ m)·v^n  (A, B symmetric)
            self._qstar_row = math.pi * (m + self.heat_rhs.matvec(self.w))
            self.gamma = 0.5 * self.C + self.D / dt
            cond = self.S
        else:
            self.heat = radial.operator(rho / dt, mu)
            self.heat_rhs = radial.combination(rho / dt, 0.0)
            self.gamma = self.C + self.D / dt
            self.cw = math.pi * R * R * dt / rho  # inviscid conductance of the wave step
            cond = self.cw
        coef = cond / (2.0 * math.pi * R * axial.dz)
        self.coef = coef
        n_act = self.hi - self.lo
        diag = vol_a / (self.gamma * dt) + 2.0 * coef
        if self.lo == 0:
            diag[0] += -coef + self.flux_y[0] / (2.0 * math.pi * R)  # type: ignore[operator]
        if self.hi == nz + 1:
            diag[-1] += -coef + self.flux_y[1] / (2.0 * math.pi * R)  # type: ignore[operator]
        off = np.full(n_act - 1, -coef)
        self.pressure_op = TridiagonalSPD(diag, off)
        # wall shear: μR ∂v/∂r|_R = −μ (Kψ)·v + G (R²/2 − m·ψ), ψ = M⁻¹m (the consistent
        # reaction of the Dirichlet node, exact for Poiseuille flow)
        psi = radial.operator(1.0, 0.0).solve(m.copy())
        self._kpsi = radial.combination(0.0, 1.0).matvec(psi)
        self._shear_g = 0.5 * R * R - float(m @ psi)
        self._nz = nz
        # constants of the hot loop (stepping.step_block)
        self._vol_gdt = vol_a / (self.gamma * dt)
        self._inv_2pir = 1.0 / (2.0 * math.pi * R)
        self._inv_dz = 1.0 / axial.dz

    # -------------------------------------------------------------------------------
    @property
    def has_flux_ends(self) -> bool:
        return self.lo == 0 or self.hi == self._nz + 1

    def divergence_active(self, q_cells: np.ndarray) -> np.ndarray:
        """Net inflow of the cells into every active node (last axis = cells, → active nodes):
        Q_{j−1} − Q_j inside, −Q_0 at a flux inlet node, Q_{N−1} at a flux outlet node."""
        pad = np.zeros(q_cells.shape[:-1] + (self._nz + 2,), dtype=q_cells.dtype)
        pad[..., 1:-1] = q_cells
        return pad[..., self.lo : self.hi] - pad[..., self.lo + 1 : self.hi + 1]

    def rest_state(self) -> CoupledState:
        """Fluid and wall at rest (3.8); end states at their initial values."""
        nz, nf = self._nz, self.radial.n_free
        states = np.array([b.end.initial_state() if b is not None else 0.0 for b in (self.ends or (None, None))])
        return CoupledState(np.zeros(nz + 1), np.zeros((nf, nz), order="F"), np.zeros(nz + 1), states)

    def flow(self, vel: np.ndarray) -> np.ndarray:
        """Q_e = 2π∫ r v dr of every cell [m³/s] (exact for the P1 profile)."""
        return self.m2pi @ vel

    def wall_shear_rate(self, vel: np.ndarray, grad_cells: np.ndarray) -> np.ndarray:
        """∂v/∂r at r = R in every cell [1/s], from the consistent reaction of the wall node.

        Parameters
        ----------
        vel : ndarray
            Free radial values (n_free, N_z) [m/s].
        grad_cells : ndarray
            Cell forcing gradient (∂p/∂z + e) [Pa/m] at the same time level.
        """
        if self.mu == 0:
            return np.zeros_like(grad_cells)
        return (-(self._kpsi @ vel) * self.mu + grad_cells * self._shear_g) / (self.mu * self.R)

    def deta_dt_from_flow(self, q_cells: np.ndarray) -> np.ndarray:
        """∂η/∂t at the interior nodes from cell flow rates by the mass equation [m/s]."""
        return self.axial.divergence_interior(q_cells) / (2.0 * math.pi * self.R * self.axial.volume[1:-1])

    def end_levels(
        self,
        eta_ends: np.ndarray,
        flow: np.ndarray,
        given: np.ndarray,
        level_y: tuple[float, ...],
        level_b: np.ndarray,
        q_ends: np.ndarray | None = None,
        s_ends: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pressure and outward flow at the two end nodes at L time levels.

        A Dirichlet end has its given pressure and an outward flow extrapolated from the two
        nearest cells. A flux end satisfies Q_out = Y0 p − b0 and the mass balance of its
        half control volume together with the pressure law,
        p = C η + D ∂η/∂t + q, ∂η/∂t = (net inflow)/(2πR V_end) + s, solved for p.

        Parameters
        ----------
        eta_ends : ndarray (L, 2)
            η at the end nodes [m].
        flow : ndarray (L, N_z)
            Cell flow rates [m³/s].
        given : ndarray (L, 2)
            Pressures of Dirichlet ends [Pa] (ignored at flux ends).
        level_y : (float, float)
            Y0 of each end [m³/(s·Pa)].
        level_b : ndarray (L, 2)
            b0 of each end [m³/s].
        q_ends, s_ends : ndarray (L, 2), optional
            Pressure-law offset [Pa] and mass source [m/s] at the end nodes.

        Returns
        -------
        p : ndarray (L, 2) [Pa]
        q_out : ndarray (L, 2) [m³/s]
        deta : ndarray (L, 2)
            ∂η/∂t at the end nodes from the mass balance of their half volumes [m/s].
        """
        p = np.array(given, dtype=float, copy=True)
        q_out = np.empty_like(p)
        deta = np.empty_like(p)
        two_pi_r = 2.0 * math.pi * self.R
        vol = self.axial.volume[0]
        for side, (cell, flux) in enumerate(((0, self.flux_y[0]), (-1, self.flux_y[1]))):
            # net inflow from the adjacent cell: −Q_0 at the inlet node, +Q_{N−1} at the outlet
            from_cell = -flow[:, cell] if side == 0 else flow[:, cell]
            if flux is None:
                q_out[:, side] = (
                    -(1.5 * flow[:, 0] - 0.5 * flow[:, 1]) if side == 0 else 1.5 * flow[:, -1] - 0.5 * flow[:, -2]
                )
                deta[:, side] = (from_cell - q_out[:, side]) / (two_pi_r * vol)
                continue
            y0, b0 = level_y[side], level_b[:, side]
            rhs = self.C * eta_ends[:, side] + self.D * (from_cell + b0) / (two_pi_r * vol)
            if q_ends is not None:
                rhs = rhs + q_ends[:, side]
            if s_ends is not None:
                rhs = rhs + self.D * s_ends[:, side]
            p[:, side] = rhs / (1.0 + self.D * y0 / (two_pi_r * vol))
            q_out[:, side] = y0 * p[:, side] - b0
            deta[:, side] = (from_cell - q_out[:, side]) / (two_pi_r * vol)
            if s_ends is not None:
                deta[:, side] += s_ends[:, side]
        return p, q_out, deta

    def levels_diagnostics(
        self, eta: np.ndarray, vel: np.ndarray, ends: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Pressure, its gradient, ∂η/∂t and the flow rate of the problem without sources,
        at L time levels at once.

        Parameters
        ----------
        eta : ndarray (L, N_z+1)
            Displacements [m].
        vel : ndarray (n_free, L·N_z)
            Velocity profiles, level-major columns [m/s].
        ends : ndarray (L, 2)
            Pressures at z = 0, L [Pa] (see :meth:`end_levels`).

        Returns
        -------
        pressure (L, N_z+1) [Pa], gradient (L, N_z) [Pa/m], ∂η/∂t (L, N_z−1) [m/s] at the
        interior nodes, flow rate (L, N_z) [m³/s].
        """
        n_levels = eta.shape[0]
        flow = (self.m2pi @ vel).reshape(n_levels, self._nz)
        deta = self.deta_dt_from_flow(flow)
        p = np.empty_like(eta)
        p[:, 1:-1] = self.C * eta[:, 1:-1] + self.D * deta
        p[:, 0], p[:, -1] = ends[:, 0], ends[:, 1]
        return p, self.axial.gradient(p), deta, flow

    def deta_dt(self, vel: np.ndarray, extra_flux=None, source=None) -> np.ndarray:
        """∂η/∂t at the interior nodes from the semi-discrete mass equation [m/s]."""
        q = self.flow(vel)
        if extra_flux is not None:
            q = q + extra_flux
        r = self.deta_dt_from_flow(q)
        if source is not None:
            r = r + source[1:-1]
        return r

    def boundary_eta(self, eta_old: np.ndarray, src: StepSources) -> np.ndarray:
        """η at the two end nodes at t^{n+1} (used at Dirichlet ends only)."""
        if src.end_kind == "displacement":
            return np.asarray(src.end_new, dtype=float)
        q_new = np.zeros(2) if src.q_new is None else src.q_new[[0, -1]]
        p = np.asarray(src.end_new, dtype=float) - q_new
        if self.D == 0.0:
            return p / self.C
        if self.scheme == "second-order":
            # Crank–Nicolson for D η' + C η = p at the end node
            pm = np.asarray(src.end_mid, dtype=float) - (q_new if src.q_mid is None else src.q_mid[[0, -1]])
            return eta_old + (pm - self.C * eta_old) / self.gamma
        return eta_old + (p - self.C * eta_old) / self.gamma

    def end_pressure(self, eta_old_ends, eta_new_ends, src: StepSources) -> np.ndarray:
        """The pressure at the two end nodes over the step (Dirichlet ends only)."""
        mid = self.scheme == "second-order"
        if src.end_kind == "pressure":
            return np.asarray(src.end_mid if mid else src.end_new, dtype=float)
        q = src.q_mid if mid else src.q_new
        q_ends = np.zeros(2) if q is None else q[[0, -1]]
        if mid:
            return (
                self.C * 0.5 * (eta_old_ends + eta_new_ends) + self.D * (eta_new_ends - eta_old_ends) / self.dt + q_ends
            )
        return self.C * eta_new_ends + self.D * (eta_new_ends - eta_old_ends) / self.dt + q_ends

    def flux_offsets(self, st: CoupledState, src: StepSources) -> np.ndarray:
        """b = c x + d of both ends for this step [m³/s] (zero at Dirichlet ends)."""
        b = np.zeros(2) if src.end_b is None else np.array(src.end_b, dtype=float)
        for side, coef in enumerate(self.state_coef):
            if coef is not None:
                b[side] += coef[2] * st.ends[side]
        return b

    def step_states(self, st: CoupledState, p_ends: np.ndarray, src: StepSources) -> None:
        """x' = A x + B p_end + e for the stateful ends."""
        for side, coef in enumerate(self.state_coef):
            if coef is not None:
                e = 0.0 if src.state_e is None else src.state_e[side]
                st.ends[side] = coef[0] * st.ends[side] + coef[1] * p_ends[side] + e


def theta_of(scheme: str) -> float:
    """The θ at which a scheme evaluates the end relations: 1/2 (Crank–Nicolson), 1
    (the backward-Euler substeps of Douglas–Rachford)."""
    return 0.5 if scheme == "second-order" else 1.0
