"""The coupled wave–heat system shared by the zeroth-order problem (5.1)–(5.2) and the
δ-correction (5.3)–(5.4), and its two time integrators.

Both problems have the form, on the fixed domain (0, R) × (0, L),

    ∂η/∂t + (1/(2πR)) ∂Q/∂z = s(z, t),                  Q = 2π∫₀ᴿ r v dr
    ρ ∂v/∂t − μ (1/r) ∂_r(r ∂_r v) = −∂p/∂z − e(z, t),   v(R) = 0 (after lifting)
    p = C η + D ∂η/∂t + q(z, t),

with p (or η) given at z = 0, L; (5.1) has s = e = q = 0. The δ-correction brings the
sources of (5.3)–(5.4) and a uniform lifting of its wall value (see ``corrections``).

Space: :class:`~pipeline.model.radial.RadialMesh` × :class:`~pipeline.model.axial.AxialGrid`.

Time, two schemes (``docs/model.md`` gives the derivations):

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
from dataclasses import dataclass

import numpy as np

from .axial import AxialGrid
from .radial import RadialMesh, SymTridiagonal, TridiagonalSPD

__all__ = ["CoupledState", "StepSources", "CoupledSystem", "SCHEMES"]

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
    """

    eta: np.ndarray
    vel: np.ndarray
    p_last: np.ndarray

    def copy(self) -> CoupledState:
        return CoupledState(self.eta.copy(), np.asfortranarray(self.vel.copy()), self.p_last.copy())


@dataclass
class StepSources:
    """Data of one step n → n+1. Arrays may be None (zero).

    For Crank–Nicolson the ``*_mid`` values are at t^{n+1/2}; Douglas–Rachford uses the
    ``*_new`` values (t^{n+1}) for everything.

    Attributes
    ----------
    end_new, end_mid : ndarray (2,)
        Boundary data at z = 0 and z = L: pressures [Pa] if ``end_kind == "pressure"``,
        displacements [m] if ``"displacement"``.
    end_kind : str
    q_new, q_mid : ndarray (N_z+1,)
        Pressure-law offset q [Pa].
    s_mid : ndarray (N_z+1,)
        Mass source s [m/s] (a difference quotient over the step).
    e_mid : ndarray (N_z,)
        Extra cell forcing e [Pa/m] added to the pressure gradient.
    flux_mid : ndarray (N_z,)
        Extra flow rate [m³/s] from the lifted wall value (π R² g).
    """

    end_new: np.ndarray
    end_mid: np.ndarray
    end_kind: str = "pressure"
    q_new: np.ndarray | None = None
    q_mid: np.ndarray | None = None
    s_mid: np.ndarray | None = None
    e_mid: np.ndarray | None = None
    flux_mid: np.ndarray | None = None


@dataclass
class StepReport:
    """What one Crank–Nicolson step computed at t^{n+1/2} (for energy balances)."""

    p_mid: np.ndarray
    q_mid_cells: np.ndarray


class CoupledSystem:
    """The discrete operator of (5.1)/(5.3) for a given grid, time step and scheme.

    Parameters
    ----------
    stiffness_pa_m, damping_pa_s_m : float
        C and D of the pressure law (5.2) [Pa/m], [Pa·s/m].
    radius_m : float
        R [m].
    density_kg_m3, viscosity_pa_s : float
        ρ_F, μ_F.
    axial : AxialGrid
    radial : RadialMesh
    dt_s : float
        Time step [s].
    scheme : str
        One of :data:`SCHEMES`.
    """

    def __init__(
        self,
        stiffness_pa_m: float,
        damping_pa_s_m: float,
        radius_m: float,
        density_kg_m3: float,
        viscosity_pa_s: float,
        axial: AxialGrid,
        radial: RadialMesh,
        dt_s: float,
        scheme: str,
    ) -> None:
        if scheme not in SCHEMES:
            raise ValueError(f"unknown scheme {scheme!r}")
        self.C, self.D, self.R = stiffness_pa_m, damping_pa_s_m, radius_m
        self.rho, self.mu = density_kg_m3, viscosity_pa_s
        self.axial, self.radial, self.dt, self.scheme = axial, radial, dt_s, scheme
        rho, mu, dt, R = self.rho, self.mu, self.dt, self.R
        m = radial.load
        self.m2pi = 2.0 * math.pi * m  # Q = m2pi · v
        nz = axial.n_cells
        vol_i = axial.volume[1:-1]
        if scheme == "second-order":
            self.heat = radial.operator(rho / dt, 0.5 * mu)
            md, mo = radial.mass
            kd, ko = radial.stiff
            self.heat_rhs = SymTridiagonal(rho / dt * md - 0.5 * mu * kd, rho / dt * mo - 0.5 * mu * ko)
            self.w = self.heat.solve(m.copy())
            self.S = math.pi * float(m @ self.w)  # Q^{n+1/2} = Q* − S·G
            # Q* = π m·(v^n + A⁻¹B v^n) = π (m + B A⁻¹ m)·v^n  (A, B symmetric)
            self._qstar_row = math.pi * (m + self.heat_rhs.matvec(self.w))
            self.gamma = 0.5 * self.C + self.D / dt
            cond = self.S
        else:
            self.heat = radial.operator(rho / dt, mu)
            md, mo = radial.mass
            self.heat_rhs = SymTridiagonal(rho / dt * md, rho / dt * mo)
            self.gamma = self.C + self.D / dt
            self.cw = math.pi * R * R * dt / rho  # inviscid conductance of the wave step
            cond = self.cw
        coef = cond / (2.0 * math.pi * R * axial.dz)
        self.coef = coef
        diag = vol_i / (self.gamma * dt) + 2.0 * coef
        off = np.full(nz - 2, -coef)
        self.pressure_op = TridiagonalSPD(diag, off)
        # wall shear: μR ∂v/∂r|_R = −μ (Kψ)·v + G (R²/2 − m·ψ), ψ = M⁻¹m (the consistent
        # reaction of the Dirichlet node, exact for Poiseuille flow)
        psi = TridiagonalSPD(*radial.mass).solve(m.copy())
        self._kpsi = SymTridiagonal(*radial.stiff).matvec(psi)
        self._shear_g = 0.5 * R * R - float(m @ psi)
        self._nz = nz
        # constants of the hot loop (stacked.step_block)
        self._vol_gdt = vol_i / (self.gamma * dt)
        self._inv_2pir = 1.0 / (2.0 * math.pi * R)
        self._inv_dz = 1.0 / axial.dz

    # -------------------------------------------------------------------------------
    def rest_state(self) -> CoupledState:
        """Fluid and wall at rest (3.8)."""
        nz, nf = self._nz, self.radial.n_free
        return CoupledState(np.zeros(nz + 1), np.zeros((nf, nz), order="F"), np.zeros(nz + 1))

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
            Pressures at z = 0, L [Pa].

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

    # -------------------------------------------------------------------------------
    def step(self, st: CoupledState, src: StepSources) -> StepReport | None:
        """Advance ``st`` in place by one time step."""
        if self.scheme == "second-order":
            return self._step_cn(st, src)
        self._step_dr(st, src)
        return None

    def _boundary_eta(self, eta_old: np.ndarray, src: StepSources, q_new_ends) -> np.ndarray:
        """η at the two end nodes at t^{n+1}."""
        if src.end_kind == "displacement":
            return np.asarray(src.end_new, dtype=float)
        p = np.asarray(src.end_new, dtype=float) - q_new_ends
        if self.D == 0.0:
            return p / self.C
        if self.scheme == "second-order":
            # Crank–Nicolson for D η' + C η = p at the end node
            pm = np.asarray(src.end_mid, dtype=float) - (q_new_ends if src.q_mid is None else src.q_mid[[0, -1]])
            return eta_old + (pm - self.C * eta_old) / self.gamma
        return eta_old + (p - self.C * eta_old) / self.gamma

    def _end_pressure(self, eta_old_ends, eta_new_ends, q_ends, src: StepSources, mid: bool) -> np.ndarray:
        if src.end_kind == "pressure":
            return np.asarray(src.end_mid if mid else src.end_new, dtype=float)
        if mid:
            return (
                self.C * 0.5 * (eta_old_ends + eta_new_ends) + self.D * (eta_new_ends - eta_old_ends) / self.dt + q_ends
            )
        return self.C * eta_new_ends + self.D * (eta_new_ends - eta_old_ends) / self.dt + q_ends

    def _solve_pressure(self, rhs: np.ndarray, p_ends: np.ndarray) -> np.ndarray:
        rhs[0] += self.coef * p_ends[0]
        rhs[-1] += self.coef * p_ends[1]
        p = np.empty(self._nz + 1)
        p[1:-1] = self.pressure_op.solve(rhs)
        p[0], p[-1] = p_ends
        return p

    def _step_cn(self, st: CoupledState, src: StepSources) -> StepReport:
        qstar = self._qstar_row @ st.vel
        vhat = self.heat.solve(self.heat_rhs.matvec(st.vel))
        e_mid = src.e_mid
        if src.flux_mid is not None:
            qstar += src.flux_mid
        if e_mid is not None:
            qstar -= self.S * e_mid
        q_mid, q_new = src.q_mid, src.q_new
        qn_ends = (q_new[0], q_new[-1]) if q_new is not None else (0.0, 0.0)
        qm_ends = (q_mid[0], q_mid[-1]) if q_mid is not None else (0.0, 0.0)
        eta_old_ends = np.array([st.eta[0], st.eta[-1]])
        eta_ends_new = self._boundary_eta(eta_old_ends, src, np.asarray(qn_ends))
        p_ends = self._end_pressure(eta_old_ends, eta_ends_new, np.asarray(qm_ends), src, mid=True)
        base = self.C * st.eta[1:-1]
        if q_mid is not None:
            base += q_mid[1:-1]
        rhs = self._vol_gdt * base
        rhs += (qstar[:-1] - qstar[1:]) * self._inv_2pir
        if src.s_mid is not None:
            rhs += self.axial.volume[1:-1] * src.s_mid[1:-1]
        p = self._solve_pressure(rhs, p_ends)
        grad_p = (p[1:] - p[:-1]) * self._inv_dz
        q_cells = qstar - self.S * grad_p
        grad = grad_p + e_mid if e_mid is not None else grad_p
        vhat -= np.multiply.outer(self.w, grad)
        st.vel = vhat
        st.eta[1:-1] += (p[1:-1] - base) / self.gamma
        st.eta[0], st.eta[-1] = eta_ends_new
        st.p_last = p
        return StepReport(p_mid=p, q_mid_cells=q_cells)

    def _dr_pass(self, st: CoupledState, p_used: np.ndarray, src: StepSources, eta_ends_new, p_ends):
        """One heat solve with pressure ``p_used`` followed by one implicit wave solve."""
        ax, dt, C = self.axial, self.dt, self.C
        grad_used = ax.gradient(p_used)
        if src.e_mid is not None:
            grad_used = grad_used + src.e_mid
        rhs_r = self.heat_rhs.matvec(st.vel) - np.multiply.outer(self.radial.load, grad_used)
        vel_new = self.heat.solve(np.asfortranarray(rhs_r))
        # The wave step (6.1) in flux form: ρ(Q_w^{n+1} − Q_u^n)/Δt = −πR² G p^{n+1} + F with
        # the wall friction F of the velocity just computed; by the consistent reaction of the
        # heat step this is Q_w^{n+1} = Q_u^{n+1} − c_w (G p^{n+1} − G p_used).
        qpred = self.flow(vel_new) + self.cw * ax.gradient(p_used)
        if src.flux_mid is not None:
            qpred += src.flux_mid
        vol = ax.volume[1:-1]
        base = C * st.eta[1:-1]
        if src.q_new is not None:
            base = base + src.q_new[1:-1]
        rhs = vol / (self.gamma * dt) * base + ax.divergence_interior(qpred) / (2.0 * math.pi * self.R)
        if src.s_mid is not None:
            rhs += vol * src.s_mid[1:-1]
        p = self._solve_pressure(rhs, p_ends)
        eta_new = st.eta.copy()
        eta_new[1:-1] += (p[1:-1] - base) / self.gamma
        eta_new[0], eta_new[-1] = eta_ends_new
        return p, vel_new, eta_new

    def _step_dr(self, st: CoupledState, src: StepSources) -> None:
        qn_ends = np.zeros(2) if src.q_new is None else src.q_new[[0, -1]]
        eta_ends_new = self._boundary_eta(st.eta[[0, -1]], src, qn_ends)
        p_ends = self._end_pressure(st.eta[[0, -1]], eta_ends_new, qn_ends, src, mid=False)
        p1, _, _ = self._dr_pass(st, st.p_last, src, eta_ends_new, p_ends)
        p2, vel, eta = self._dr_pass(st, p1, src, eta_ends_new, p_ends)
        st.vel, st.eta, st.p_last = vel, eta, p2
