"""The discrete periodic state: the fixed point of one period of the Crank–Nicolson scheme,
solved harmonic by harmonic in the frequency domain on the same grid.

For periodic forcing the step of :func:`~pipeline.model.stepping.step_block` is a linear map
with periodic data, x^{n+1} = M x^n + d_n. Over a period of N steps the data are sums of
harmonics d_n = Σ_k d̂_k z_k^n, z_k = exp(2πik/N), and so is the periodic orbit,
x^n = Σ_k x̂_k z_k^n. Each harmonic solves the step's own equations with x^{n+1} → z x̂:

    heat      (z H₁ − H₀) v̂ = −m (D p̂ + ĝ) + f̂                         (H₁, H₀: the radial CN matrices)
    pressure  P p̂ = (vol/(γΔt)) C η̂ + div(Q̂*)/(2πR) + r̂ + c x̂/(2πR)  (active nodes; Q̂* = q·v̂)
    wall      z η̂ = η̂ + (p̂ − C η̂)/γ − ŝ                                (active nodes)
    ends      z x̂ = A x̂ + B p̂_end + ê                                    (stateful ends)

with r̂, ĝ, ŝ, f̂ the transforms of the block data (:class:`~pipeline.model.stepping.BlockData`)
of one period, as the schedule computes them. Eliminating v̂ (one complex radial solve for
the scalar σ_z = q·(zH₁ − H₀)⁻¹m), η̂ and x̂ leaves one complex tridiagonal system in p̂ per
harmonic. The result is the scheme's periodic solution, so one time-stepped period from it
returns to it to round-off (``tests/test_periodic.py``).

with f̂ the load of a radially varying source (the consistent ε-correction's convective
forcing; its response u = (z H₁ − H₀)⁻¹ f̂ adds q·u to Q̂*).

The zeroth order is solved first; its orbit over one period gives the data of the
δ-correction and of the consistent ε-correction (linear systems of the same form) and the
load of the paper's ε-correction (5.6) (heat only), whose periodic states are solved the same
way. Every system then starts on its orbit.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .coupled import CoupledSystem
from .linalg import thomas
from .stepping import BlockData

__all__ = ["PeriodicSolve", "Orbit", "periodic_state", "periodic_states", "batch_key", "periodic_heat_state"]


def _radial_solve(sysm: CoupledSystem, z: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve (z H₁ − H₀) x = rhs for every z, with z H₁ − H₀ = (z−1)ρ/Δt M + (z+1)μ/2 K."""
    return sysm.radial.complex_solve((z - 1.0) * sysm.rho / sysm.dt, (z + 1.0) * 0.5 * sysm.mu, rhs)


#: w_z = (z H₁ − H₀)⁻¹ m of a radial basis, by (N, ρ, μ, Δt): the same for every system
#: of a simulation and every point of a sweep that shares the basis (read-only arrays)
_LOAD_RESPONSES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _load_response(sysm: CoupledSystem, n_steps: int, z: np.ndarray) -> np.ndarray:
    """w_z = (z H₁ − H₀)⁻¹ m for every z = z_k of N = ``n_steps`` steps, computed once."""
    cache = _LOAD_RESPONSES.setdefault(sysm.radial, {})
    key = (n_steps, float(sysm.rho), float(sysm.mu), float(sysm.dt))
    if key not in cache:
        m = sysm.radial.load
        w_z = _radial_solve(sysm, z, np.broadcast_to(m, (z.size, m.size)).astype(complex))
        w_z.setflags(write=False)
        if len(cache) >= 16:
            cache.clear()
        cache[key] = w_z
    return cache[key]


def _load_solve(sysm: CoupledSystem, n_steps: int, z: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """(z H₁ − H₀)⁻¹ rhs for every z = z_k of N = ``n_steps`` steps (rhs (n_k, n_free, cols)).

    On the dense (spectral) basis by the inverses, built once per basis, N, ρ, μ and Δt and
    shared like w_z: one product for every harmonic and column (a sweep's points stacked)
    instead of a factorisation per harmonic at every call; on the P1 mesh its tridiagonal
    solve."""
    if sysm.radial.kind != "spectral":
        return _radial_solve(sysm, z, rhs)
    cache = _LOAD_RESPONSES.setdefault(sysm.radial, {})
    key = ("inverse", n_steps, float(sysm.rho), float(sysm.mu), float(sysm.dt))
    if key not in cache:
        n = sysm.radial.n_free
        inv = _radial_solve(sysm, z, np.broadcast_to(np.eye(n), (z.size, n, n)).astype(complex))
        inv.setflags(write=False)
        if len(cache) >= 16:
            cache.clear()
        cache[key] = inv
    return cache[key] @ rhs


def _harmonics(n_steps: int) -> tuple[np.ndarray, np.ndarray]:
    """k = 0..⌊N/2⌋ and z_k; the weights w_k with which their amplitudes sum to a real
    level-0 value (1 for k = 0 and the Nyquist harmonic, 2·Re for the others)."""
    k = np.arange(n_steps // 2 + 1)
    w = np.full(k.size, 2.0)
    w[0] = 1.0
    if n_steps % 2 == 0:
        w[-1] = 1.0
    return np.exp(2j * np.pi * k / n_steps), w


def _dft(a: np.ndarray | None, n_k: int) -> np.ndarray | None:
    """Amplitudes of a real periodic per-step series (axis 0 = step) at k = 0..n_k−1
    (n_k ≤ ⌊N/2⌋ + 1: the real transform, half the work of the complex one)."""
    if a is None:
        return None
    return np.fft.rfft(a, axis=0)[:n_k] / a.shape[0]


@dataclass
class PeriodicSolve:
    """The level-0 state of a periodic orbit of one coupled system.

    Attributes
    ----------
    eta : ndarray (N_z+1,)  [m]
    vel : ndarray (n_free, N_z)  [m/s]
    ends : ndarray (2,)  end states [Pa]
    orbit : Orbit or None
        The orbit at every level of the period (asked for with ``orbit=True``; the level-0
        state is then the orbit's level 0, the same to round-off).
    """

    eta: np.ndarray
    vel: np.ndarray
    ends: np.ndarray
    orbit: Orbit | None = None


@dataclass
class Orbit:
    """A periodic orbit at the levels 0..N−1 of one period, from its harmonics
    (x^n = Σ_k w_k Re(x̂_k z_k^n), an inverse real FFT), in the layout of a schedule's trace.

    Attributes
    ----------
    eta : ndarray (N, N_z+1) or None  [m]
    vel : ndarray (n_free, N, N_z)  [m/s]
    ends : ndarray (N, 2) or None  end states [Pa]
    """

    eta: np.ndarray | None
    vel: np.ndarray
    ends: np.ndarray | None
    #: whether every value is finite (checked on the arrays of a batch at once)
    finite: bool = True

    def closed(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(η, velocity, end states) at the levels 0..N, level N being level 0 again (the
        trace of one period, as :func:`~pipeline.model.schedules.corrections_block` takes it)."""
        assert self.eta is not None and self.ends is not None
        return (
            np.concatenate([self.eta, self.eta[:1]]),
            np.concatenate([self.vel, self.vel[:, :1]], axis=1),
            np.concatenate([self.ends, self.ends[:1]]),
        )


def _levels(hat: np.ndarray, n_steps: int) -> np.ndarray:
    """Values at the levels 0..N−1 (axis 0) of a real periodic series whose amplitudes at
    k = 0..⌊N/2⌋ are ``hat`` (axis 0)."""
    return np.fft.irfft(hat * n_steps, n=n_steps, axis=0)


def periodic_state(
    sysm: CoupledSystem, data: BlockData, end_eta: tuple[str, np.ndarray], orbit: bool = False
) -> PeriodicSolve:
    """The periodic orbit's state at level 0 of one coupled system driven by one period of
    block data (K = N steps, one system).

    Parameters
    ----------
    sysm : CoupledSystem
        The operator (Crank–Nicolson).
    data : BlockData
        The data of the N steps of one period, as :func:`~pipeline.model.stepping.coupled_data`
        makes them (a periodic series: step N is step 0 again).
    end_eta : ("levels", ndarray (N, 2)) or ("recurrence", ndarray (N, 2))
        How the schedule gives η at Dirichlet end nodes: the values at levels 1..N
        (``eta_ends`` data: an elastic wall, or η⁰¹ = 0), or the pressures that drive the
        Crank–Nicolson recurrence η^{i+1} = η^i + (p_i − C η^i)/γ (a viscoelastic wall).
    orbit : bool
        Also the orbit at every level of the period (:class:`Orbit`), from the same
        harmonics: what stepping from the level-0 state gives, to round-off, without the steps.
    """
    kind, values = end_eta
    return periodic_states([sysm], data, (kind, np.asarray(values)[..., None]), orbit)[0]


def batch_key(sysm: CoupledSystem) -> tuple:
    """What systems solved together by :func:`periodic_states` must share: the grid, the
    radial basis, the fluid, the time step, the end kinds and whether the wall is elastic
    (how Dirichlet end displacements are given); their walls (C, D) and data may differ."""
    return (
        sysm.axial.n_cells,
        float(sysm.axial.dz),
        id(sysm.radial),
        float(sysm.rho),
        float(sysm.mu),
        float(sysm.dt),
        float(sysm.R),
        sysm.lo,
        sysm.hi,
        tuple(c is None for c in sysm.state_coef),
        sysm.D == 0.0,
    )


def periodic_states(
    systems: Sequence[CoupledSystem], data: BlockData, end_eta: tuple[str, np.ndarray], orbit: bool = False
) -> list[PeriodicSolve]:
    """:func:`periodic_state` of m systems at once (a sweep's points on one grid): the
    harmonics of every system solved in the same array operations.

    Parameters
    ----------
    systems : sequence of m CoupledSystem
        Operators sharing :func:`batch_key` (their walls may differ).
    data : BlockData
        The data of the N steps of one period, system c in column c of every array (the
        load's cells: N_z per system, system-major), as
        :meth:`~pipeline.model.stepping.BlockData.stacked_with` stacks them.
    end_eta : (kind, ndarray (N, 2, m))
        As :func:`periodic_state`, one kind for all, the values of system c in column c.
    orbit : bool
        Also each system's :class:`Orbit`.

    Returns
    -------
    list of m PeriodicSolve
    """
    sysm = systems[0]
    if any(batch_key(s) != batch_key(sysm) for s in systems[1:]):
        raise ValueError("systems solved together need one grid, fluid, time step and end kinds")
    m = len(systems)
    nz, nf = sysm.axial.n_cells, sysm.radial.n_free
    N = data.steps
    lo, hi = sysm.lo, sysm.hi
    n_act = hi - lo
    z, weight = _harmonics(N)
    n_k = z.size
    zc = z[:, None]
    two_pi_r = 1.0 / sysm._inv_2pir
    # the walls, one per system (axis 1 of every (harmonic, system, node) array below)
    C = np.array([s.C for s in systems])
    gamma = np.array([s.gamma for s in systems])
    Cn, gn = C[:, None], gamma[:, None]

    def hat(a: np.ndarray | None) -> np.ndarray | None:
        """(N, nodes, m) per-step data -> amplitudes (n_k, m, nodes)."""
        h = _dft(a, n_k)
        return None if h is None else np.swapaxes(h, 1, 2)

    assert data.rhs is not None and data.p_ends is not None
    r_hat = hat(data.rhs)
    p_end_hat = hat(data.p_ends)
    g_hat = hat(data.grad)
    s_hat = hat(data.eta_shift)
    assert r_hat is not None and p_end_hat is not None
    e_state = np.zeros((m, 2)) if data.state_e is None else data.state_e.T
    # the radial elimination: w_z = (z H₁ − H₀)⁻¹ m and σ_z = q·w_z (the same for all)
    w_z = _load_response(sysm, N, z)
    sigma = w_z @ sysm._qstar_row
    # a load's response u = (z H₁ − H₀)⁻¹ f̂, (n_k, n_free, m, N_z)
    f_hat = _dft(None if data.load is None else data.load[:, :, : m * nz], n_k)
    u_hat = None if f_hat is None else _load_solve(sysm, N, z, f_hat).reshape(n_k, nf, m, nz)
    # the wall: η̂ = (p̂ − γ ŝ)/a_z on the active nodes, a_z = C + γ (z − 1)
    a_z = C[None] + gamma[None] * (zc - 1.0)
    singular = np.abs(a_z) < 1e-12 * np.maximum(np.abs(C), np.abs(gamma))[None]  # D = 0 at the Nyquist harmonic
    a_safe = np.where(singular, 1.0, a_z)[:, :, None]
    # the tridiagonal in p̂ (active nodes), per harmonic and system
    vol_gdt = np.stack([s._vol_gdt for s in systems])
    pm_diag = np.stack([s.pressure_op.diag for s in systems])
    pm_off = np.stack([s.pressure_op.off for s in systems])
    coef_s = sigma / (two_pi_r * sysm.axial.dz)  # σ_z/(2πR Δz)
    cs = coef_s[:, None, None]
    lap_diag = np.full(n_act, 2.0)
    if lo == 0:
        lap_diag[0] = 1.0
    if hi == nz + 1:
        lap_diag[-1] = 1.0
    diag = pm_diag[None] - vol_gdt[None] * Cn / a_safe + cs * lap_diag
    off = np.broadcast_to(pm_off[None] - cs, (n_k, m, n_act - 1))
    rhs = r_hat.astype(complex)
    if g_hat is not None:  # −σ_z div(ĝ)/(2πR)
        rhs -= sigma[:, None, None] * sysm.divergence_active(g_hat) / two_pi_r
    if s_hat is not None:
        rhs -= vol_gdt[None] * Cn * gn * s_hat / a_safe
    if u_hat is not None:  # the load's part of Q̂* = q·v̂
        rhs += sysm.divergence_active(np.einsum("r,krcz->kcz", sysm._qstar_row, u_hat)) / two_pi_r
    # Dirichlet ends enter the Laplacian as neighbours
    if lo == 1:
        rhs[:, :, 0] += coef_s[:, None] * p_end_hat[:, :, 0]
    if hi == nz:
        rhs[:, :, -1] += coef_s[:, None] * p_end_hat[:, :, 1]
    # stateful ends: x̂ = (B p̂_end + ê)/(z − A), ê only in the mean (e is constant)
    e_hat = np.zeros((n_k, m, 2), dtype=complex)
    e_hat[0] = e_state
    coefs = [_end_coefs(systems, side) for side in (0, 1)]
    for (side, row), coef in zip(((0, 0), (1, -1)), coefs, strict=True):
        if coef is None:
            continue
        A, B, c = coef
        diag[:, :, row] -= c * B / (two_pi_r * (zc - A))
        rhs[:, :, row] += c * e_hat[:, :, side] / (two_pi_r * (zc - A))
    p_act = thomas(off, diag, off, rhs)
    eta_act = (p_act - (0.0 if s_hat is None else gn * s_hat)) / a_safe
    for k, j in zip(*np.nonzero(singular), strict=True):
        # an elastic wall at the Nyquist harmonic (z = −1): the wall row gives p̂ = γ ŝ and
        # the pressure row then gives η̂
        p_k = np.zeros(n_act, dtype=complex) if s_hat is None else gamma[j] * s_hat[k, j]
        lhs = (pm_diag[j] + coef_s[k] * lap_diag) * p_k
        lhs[1:] += (pm_off[j] - coef_s[k]) * p_k[:-1]
        lhs[:-1] += (pm_off[j] - coef_s[k]) * p_k[1:]
        rest = rhs[k, j].copy()
        if s_hat is not None:  # undo the wall's shift term, which assumed a_z ≠ 0
            rest += vol_gdt[j] * C[j] * gamma[j] * s_hat[k, j]
        for row, coef in zip((0, -1), coefs, strict=True):
            if coef is not None:
                A, B, c = coef
                rest[row] += c[j] * B[j] * p_k[row] / (two_pi_r * (z[k] - A[j]))
        p_act[k, j] = p_k
        eta_act[k, j] = (lhs - rest) / (vol_gdt[j] * C[j])
    # assemble p̂ at all nodes, η̂, x̂ and v̂, and sum the harmonics at level 0
    p_hat = np.empty((n_k, m, nz + 1), dtype=complex)
    p_hat[:, :, lo:hi] = p_act
    if lo == 1:
        p_hat[:, :, 0] = p_end_hat[:, :, 0]
    if hi == nz:
        p_hat[:, :, -1] = p_end_hat[:, :, 1]
    eta_hat = np.empty_like(p_hat)
    eta_hat[:, :, lo:hi] = eta_act
    kind, values = end_eta
    ends_hat = hat(values)
    assert ends_hat is not None
    for side, node, dirichlet in ((0, 0, lo == 1), (1, -1, hi == nz)):
        if not dirichlet:
            continue
        # levels: η at level i+1 is the data of step i, so η̂ = d̂/z; recurrence: η̂ = p̂/a_z
        eta_hat[:, :, node] = ends_hat[:, :, side] / zc if kind == "levels" else ends_hat[:, :, side] / a_z
    x_hat = np.zeros((n_k, m, 2), dtype=complex)
    for side, row in ((0, 0), (1, -1)):
        coef = coefs[side]
        if coef is not None:
            A, B, _ = coef
            x_hat[:, :, side] = (B * p_hat[:, :, row] + e_hat[:, :, side]) / (zc - A)
    grad = np.diff(p_hat, axis=-1) / sysm.axial.dz
    if g_hat is not None:
        grad = grad + g_hat
    orbits: list[Orbit | None] = [None] * m
    if orbit:
        # every level of the orbit by inverse real FFTs, level 0 among them
        v_hat = -w_z[:, :, None, None] * grad[:, None]
        if u_hat is not None:
            v_hat = v_hat + u_hat
        eta_lv, v_lv, x_lv = _levels(eta_hat, N), _levels(v_hat, N), _levels(x_hat, N)
        finite = (
            np.isfinite(eta_lv).all(axis=(0, 2))
            & np.isfinite(v_lv).all(axis=(0, 1, 3))
            & np.isfinite(x_lv).all(axis=(0, 2))
        )
        orbits = [Orbit(eta_lv[:, j], np.moveaxis(v_lv[:, :, j], 0, 1), x_lv[:, j], bool(finite[j])) for j in range(m)]
        eta, vel, ends = eta_lv[0], v_lv[0], x_lv[0]
    else:
        # v̂ = −w_z ⊗ Ĝ, summed over the harmonics with their weights (Re of the conjugate pairs)
        vel = -np.einsum("k,kr,kce->rce", weight, w_z, grad).real
        if u_hat is not None:
            vel += np.einsum("k,krce->rce", weight, u_hat).real
        eta = (weight[:, None, None] * eta_hat).sum(axis=0).real
        ends = (weight[:, None, None] * x_hat).sum(axis=0).real
    return [PeriodicSolve(eta[j], np.asfortranarray(vel[:, j]), ends[j], orbits[j]) for j in range(m)]


def _end_coefs(systems: Sequence[CoupledSystem], side: int) -> tuple[np.ndarray, ...] | None:
    """(A, B, c) of one end's state recurrence, one value per system (None: no stateful end)."""
    coefs = [s.state_coef[side] for s in systems]
    if coefs[0] is None:
        return None
    return tuple(np.array(col) for col in zip(*coefs, strict=True))


def periodic_heat_state(sysm: CoupledSystem, heat: np.ndarray, orbit: bool = False):
    """The level-0 state of the periodic orbit of a heat-only system (the ε-correction (5.6))
    driven by one period of loads ``heat`` (N, n_free, N_z) [Pa·m]: (z H₁ − H₀) v̂ = f̂; with
    ``orbit``, the :class:`Orbit` (velocities only) instead."""
    N = heat.shape[0]
    z, weight = _harmonics(N)
    f_hat = _dft(heat, z.size)
    assert f_hat is not None
    v_hat = _load_solve(sysm, N, z, f_hat)
    if orbit:
        v = np.moveaxis(_levels(v_hat, N), 0, 1)
        return Orbit(None, v, None, bool(np.isfinite(v).all()))
    return np.asfortranarray(np.einsum("k,kre->re", weight, v_hat).real)
