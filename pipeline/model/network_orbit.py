"""The semi-discrete periodic solution of a network's zeroth order, at any times, without
time steps (``[numerics] periodic_solution = "semi-discrete"``).

The network's zeroth order discretised in space (each vessel's staggered grid, the shared
radial basis in modes, the junctions, the end conditions) is a linear system of ordinary
differential–algebraic equations M u' = K u + F(t). For periodic data F its periodic solution
is, harmonic by harmonic of the data (ω_k = 2πk/T), û_k = (iω_k M − K)⁻¹ F̂_k: exact in time.
The Crank–Nicolson step of :class:`~pipeline.model.network_operator.NetworkOperator` is the
trapezoidal rule of every one of these equations (the modes' heat step, the wall law, the
mass balance at the pressure unknowns, the Windkessels' capacitors; every datum enters as
the mean of two levels), so its harmonic system at z solves the semi-discrete one at
s = (2/Δt)(z − 1)/(z + 1) (the bilinear map): with

    z_k = (1 + iω_k Δt/2)/(1 − iω_k Δt/2),    mid-step data (1 + z_k)/2 · F̂_k,

:meth:`~pipeline.model.network_operator.NetworkOperator.harmonic_systems` gives the
semi-discrete harmonic k for any Δt (the operator's; ``tests/test_network_orbit.py``
checks that the result does not depend on it). The modes enter in their semi-discrete form
without z, ρ w_i' = −ν_i w_i − m̂_i G (ν_i = μλ_i/R², :func:`modal_rates`): the cells' modal sums
σ (:func:`modal_sums`) and the modal velocities (:meth:`NetworkOrbit.modes`,
:meth:`NetworkOrbit.modes_at`) in real arithmetic through 1/(ν² + ρ²ω²), the same numbers as
the step's −b/(z − a) without its cancellation at low harmonics. The discrete orbit of N = T/Δt steps
(:mod:`~pipeline.model.network_periodic`) instead takes z = e^{2πik/N}: the two differ by
the time scheme's error, O(Δt²) (the test measures the order).

The data are taken as their Fourier series, from :data:`SAMPLES` samples per period, up to
the harmonic K beyond which the series' remaining amplitude, Σ_{k>K} |F̂_k| (a bound on the
dropped part of the datum at any time), is at most :data:`TAIL` of the datum's largest
harmonic, for every datum (a Fourier forcing: its own harmonics; a table: its interpolant's
slowly decaying tail, several hundred harmonics for openBF's ADAN56 inflow). The cost is K
tree solves over all vessels and inverse FFTs to the output times, against N/2 solves and
N × (cycles) steps for the stepped run.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import ParameterError, SimulationError
from .network_operator import NetworkOperator
from .resolution import TARGET

__all__ = ["NetworkOrbit", "SAMPLES", "TAIL", "modal_rates", "modal_sums"]

#: samples per period of every datum for its Fourier coefficients (the interpolant of a
#: table is C¹: its coefficients fall as k⁻³, so aliasing from beyond this is ~1e-12)
SAMPLES = 2**14
#: the largest remaining amplitude of a datum's dropped harmonics, relative to its largest
#: harmonic: the accuracy target of the default resolution (:data:`resolution.TARGET`)
TAIL = TARGET
#: the most harmonics the solution takes (a quarter of the samples)
MAX_HARMONICS = SAMPLES // 4
#: the values (harmonics × modes) of the per-cell modal work held at once (2 MB of doubles:
#: a chunk stays in cache between its making and its product; 16 MB took 1.4 times as long)
CHUNK_VALUES = 2**18


def level_offsets(op: NetworkOperator, t_s: np.ndarray, ends=None) -> np.ndarray:
    """The flux ends' data d at the levels ``t_s`` (L, len(ends)) [m³/s] (``ends``: indices
    into ``op.flux_ends``, all by default): every end's offset over a step is the θ-mean of
    level values or a constant, so its offset over a step of zero length is its level value."""
    ends = range(len(op.flux_ends)) if ends is None else ends
    t = np.repeat(np.asarray(t_s, dtype=float), 2)
    out = np.zeros((t.size // 2, len(ends)))
    for j, i in enumerate(ends):
        out[:, j] = op.flux_ends[i][2].offsets(t)[::2]
    return out


def _flux_coefficients(op: NetworkOperator, t: np.ndarray) -> np.ndarray:
    """The one-sided Fourier coefficients (rfft/M) of the flux ends' data sampled at ``t``
    (M samples of one period): the forced ends' from their samples, the others' a constant
    (their mean alone)."""
    M = t.size
    out = np.zeros((M // 2 + 1, len(op.flux_ends)), dtype=complex)
    forced = [i for i, (_, _, b) in enumerate(op.flux_ends) if b.end.forced]
    if forced:
        out[:, forced] = np.fft.rfft(level_offsets(op, t, forced), axis=0) / M
    rest = [i for i in range(len(op.flux_ends)) if i not in set(forced)]
    if rest:
        out[0, rest] = level_offsets(op, t[:1], rest)[0]
    return out


def kept_harmonics(coefs: list[np.ndarray], tail: float | None = None) -> int:
    """The highest harmonic K to keep of the data's one-sided coefficients ``coefs``
    (each (n_k, columns), rfft/M): the smallest K with Σ_{k>K} 2|ĉ_k| ≤ ``tail`` times the
    column's largest oscillating harmonic 2|ĉ_k|, over every column (module docstring)."""
    tail = TAIL if tail is None else tail
    K = 0
    for c in coefs:
        if c.size == 0:
            continue
        amp = 2.0 * np.abs(c[1:])  # (n_k − 1, columns)
        top = amp.max(axis=0)
        for j in np.nonzero(top > 0)[0]:
            rest = np.cumsum(amp[::-1, j])[::-1]  # rest[k − 1] = Σ_{k' ≥ k} amp
            over = np.nonzero(rest > tail * top[j])[0]
            K = max(K, int(over[-1]) + 1 if over.size else 0)
    return K


def modal_rates(op: NetworkOperator) -> np.ndarray:
    """ν = μ λ_i / R_c² of every mode and cell (n_free, N_c) [Pa s/m²]: the modes' semi-discrete
    law ρ w_i' = −ν_i w_i − m̂_i G of the cell's radial problem in its eigenbasis (the
    Crank–Nicolson heat step of :class:`~pipeline.model.network_operator.NetworkOperator`, a, b,
    is its trapezoidal rule). Beyond a cell's own modes (a vessel with fewer radial nodes) the
    cell's first mode's rate: any rate > 0 keeps 1/(ν² + ρ²ω²) finite at ω = 0, and those
    modes carry no flow (m̂ = 0)."""
    nu = op.mu * op.lam_cell / op.R_cell[None, :] ** 2
    return nu if op.uniform else np.where(op.has, nu, nu[:1])


def _cell_chunks(n_cells: int, per_cell: int):
    """Slices of the cells, each of at most :data:`CHUNK_VALUES` values, ``per_cell`` a cell."""
    step = max(1, CHUNK_VALUES // max(1, per_cell))
    return [slice(i, min(i + step, n_cells)) for i in range(0, n_cells, step)]


def _reciprocal_squares(nu: np.ndarray, rw: np.ndarray) -> np.ndarray:
    """r = 1/(ν² + (ρω)²) (c, K + 1, n) of the rates ``nu`` (c, n) and ``rw`` = ρω (K + 1,)."""
    r = (nu * nu)[:, None, :] + (rw * rw)[None, :, None]
    return np.reciprocal(r, out=r)


def modal_sums(op: NetworkOperator, nu: np.ndarray, rw: np.ndarray) -> np.ndarray:
    """σ_k of every cell (K + 1, N_c) [m⁴ s/kg]: Q̂ = −σ Ĝ_mid, the modes' flow answer to the
    mid-step gradient, σ = Σ_i q_i m̂_i/(ν_i + iρω_k) (q_i = 2πR² m̂_i the flow of mode i), the
    Crank–Nicolson form Σ_i ½ q_i b_i (1 + z)/(z − a_i) of
    :meth:`~pipeline.model.network_operator.NetworkOperator.harmonic_systems` without z: in real
    arithmetic and without its cancellation (z − a of a slow mode at a low harmonic is a small
    difference of numbers near 1). ``nu``: :func:`modal_rates`; ``rw``: ρω_k [kg/(m³ s)]."""
    out = np.empty((op.num.n_cells, rw.size), dtype=complex)  # the cells first (a (K + 1, N_c) view)
    for grp in op.groups:  # each group's cells over their own modes only
        n = grp.n_free
        g = (op.q_row[:n] * op.mhat_cell[:n]).T  # (N_c, n)
        cells = np.arange(op.num.n_cells)[grp.cells]
        for part in _cell_chunks(cells.size, rw.size * n):
            idx = part if isinstance(grp.cells, slice) else cells[part]
            nut, gc = nu[:n, idx].T, g[idx]
            both = np.stack([gc * nut, gc], axis=2)  # (c, n, 2)
            S = _reciprocal_squares(nut, rw) @ both  # (c, K + 1, 2)
            out[idx] = S[:, :, 0] - 1j * rw[None, :] * S[:, :, 1]
    return out.T


class NetworkOrbit:
    """The semi-discrete periodic solution of a network's zeroth order (module docstring):
    its harmonics, evaluated at any times.

    Parameters
    ----------
    op : NetworkOperator
        The discretised network (its Δt only picks the bilinear image z of each ω).
    period_s : float
        The data's common period T [s].

    Attributes
    ----------
    K : int
        The highest harmonic kept.
    tail : float
        The remaining amplitude allowed beyond it (:data:`TAIL`).
    eta, q, x, grad : ndarray (K + 1, …) complex
        One-sided harmonics (the value at t is Re Σ_k w_k ĉ_k e^{iω_k t}, w_0 = 1, w_k = 2):
        η of every node [m], the level flow Q = Σ q_row w of every cell [m³/s], the stateful
        ends' states [Pa], and the mid-step pressure gradient of every cell [Pa/m] (the modal
        velocities follow from it, :meth:`modes`).
    """

    def __init__(self, op: NetworkOperator, period_s: float) -> None:
        self.op, self.T = op, float(period_s)
        M = SAMPLES
        t = np.arange(M) * (self.T / M)
        p_c = np.fft.rfft(op.dirichlet_pressures(t), axis=0) / M
        d_c = _flux_coefficients(op, t)
        self.tail = TAIL
        K = kept_harmonics([p_c, d_c], self.tail)
        if K > MAX_HARMONICS:
            raise ParameterError(
                "numerics.periodic_solution",
                "semi-discrete",
                f'"stepped" for this forcing (its harmonics fall too slowly: more than {MAX_HARMONICS} for a '
                f"remaining amplitude of {TAIL:g})",
            )
        self.K = K
        ks = np.arange(K + 1)
        self.omega = 2.0 * math.pi * ks / self.T
        self.z = (1.0 + 0.5j * self.omega * op.dt) / (1.0 - 0.5j * self.omega * op.dt)
        num = op.num
        na, nd = num.n_active, num.n_dirichlet
        A, B, e, c = op.state_coefficients()
        st_nodes = op.flux_nodes[op.stateful] if op.stateful else np.zeros(0, dtype=int)
        st_rows = op.flux_rows[op.stateful] if op.stateful else np.zeros(0, dtype=int)
        self.p_dir = p_c[: K + 1]
        # the cells' modal sums σ without z (:func:`modal_sums`), then the systems of all the
        # harmonics at once with the unknowns as the first axis (one tree elimination along it:
        # its cost is a Python loop over the tree's depth), so every array below is (unknowns,
        # K + 1); the attributes are their (K + 1, unknowns) views
        self.nu = modal_rates(op)
        sigma = modal_sums(op, self.nu, op.rho * self.omega).T  # (N_c, K + 1)
        half = 0.5 * (1.0 + self.z)  # a level datum's mid-step share
        e_hat = np.where((ks == 0)[:, None], e[None, :], 0.0)
        p_mid = (half[:, None] * p_c[: K + 1]).T  # (N_d, K + 1)
        diag, off, vals, a_z, _ = op.harmonic_rows(self.z, sigma)
        rhs = np.zeros((na, K + 1), dtype=complex)
        rhs -= op.coupling_rows(vals, p_mid)
        rhs[op.flux_rows] += (half[:, None] * d_c[: K + 1]).T
        if op.stateful:
            rhs[st_rows] += (c * e_hat / (self.z[:, None] - A)).T
        p = np.empty((na + nd, K + 1), dtype=complex)
        p[:na] = op.tree.solve_rows(diag, off, rhs) if op.tree is not None else rhs
        p[na:] = p_mid
        pn = p[num.pid]
        grad = (pn[num.right] - pn[num.left]) / op.dz[:, None]
        self.grad = grad.T
        self.eta = (pn / a_z).T
        # Q at the level: Q^{n+1/2} = −σ G is its mid-step mean, (1 + z)/2 of it
        self.q = (-sigma * grad / half).T
        self.g_level = (grad / half).T  # the level's gradient: the modes' semi-discrete forcing
        self.x = (B * pn[st_nodes].T + e_hat) / (self.z[:, None] - A) if op.stateful else np.zeros((K + 1, 0))
        if not all(np.all(np.isfinite(a)) for a in (self.eta, self.q, self.x)):
            raise SimulationError("the periodic state is not finite; check the end conditions' values")

    # -- harmonics to values --------------------------------------------------------------------
    def modes(self, cells, ks=slice(None)) -> np.ndarray:
        """The modal velocities' harmonics ``ks`` (all: K + 1) at the cells ``cells``
        (len(ks), n_free, len(cells)) [m/s]: the modes' semi-discrete law
        ρ w' = −ν w − m̂ G (:func:`modal_rates`) at iω, ŵ = −m̂ Ĝ/(ν + iρω), with Ĝ the level's
        gradient (the Crank–Nicolson heat step's harmonic at z, −b Ĝ_mid/(z − a), is the same)."""
        op, cells = self.op, np.asarray(cells)
        nu = self.nu[:, cells]
        den = nu[None] + 1j * op.rho * self.omega[ks][:, None, None]
        return -op.mhat_cell[:, cells][None] * self.g_level[ks][:, None, cells] / den

    def modes_at(self, t_s, cells=None) -> np.ndarray:
        """The modal velocities at the few times ``t_s`` (L,) and the cells ``cells`` (all:
        None) (L, n_free, N) [m/s], a chunk of cells at a time (never all K × n_free × cells
        harmonics at once), in real arithmetic: with H_k = w_k e^{iω_k t} Ĝ_k (w_0 = 1, w_k = 2)
        and r_k = 1/(ν² + ρ²ω_k²), w_i(t) = −m̂_i (ν_i Σ_k Re H_k r_k + Σ_k ρω_k Im H_k r_k),
        two real matrix products per cell (:meth:`modes`); each radial group's cells over their
        own modes only (zero beyond them)."""
        op = self.op
        cells = np.arange(op.num.n_cells) if cells is None else np.asarray(cells)
        t = np.asarray(t_s, dtype=float)
        L = t.size
        weight = np.where(np.arange(self.K + 1) == 0, 1.0, 2.0)
        E = np.exp(1j * np.outer(t, self.omega)) * weight[None]  # (L, K + 1)
        rw = op.rho * self.omega
        out = np.zeros((L, op.a.shape[0], cells.size))
        for gi, grp in enumerate(op.groups):
            n = grp.n_free
            pos = np.arange(cells.size) if op.uniform else np.nonzero(op.cell_group[cells] == gi)[0]
            for part in _cell_chunks(pos.size, (self.K + 1) * max(n, 2 * L)):
                at = pos[part]
                cs = cells[at]
                H = E[None] * self.g_level[:, cs].T[:, None, :]  # (c, L, K + 1)
                A = np.concatenate([H.real, H.imag * rw[None, None]], axis=1)  # (c, 2L, K + 1)
                nu = self.nu[:n, cs].T  # (c, n)
                Y = A @ _reciprocal_squares(nu, rw)  # (c, 2L, n)
                mh = op.mhat_cell[:n, cs].T  # (c, n)
                out[:, :n, at] = np.moveaxis(-mh[:, None] * (nu[:, None] * Y[:, :L] + Y[:, L:]), 0, 2)
        return out

    def at(self, hat: np.ndarray, t_s, step: float | None = None) -> np.ndarray:
        """The values at the times ``t_s`` (L,) of the harmonics ``hat`` (K + 1, …) → (L, …).
        Times on a grid of a whole number N of points per period (their own spacing, else
        ``step`` [s] when given: a run's output times are whole steps) go through one inverse
        FFT of N points: at t_j = jT/N, e^{iω_k t_j} depends on k mod N only, so the weighted
        harmonics are first summed by k mod N (exact: at the grid's own points the harmonics
        above N/2 alias onto the lower ones, not as an error; an FFT of more than 2K points
        needs no sum but is ten times the work for ADAN56's outputs, 100 a period against 493
        harmonics); other times through the sums."""
        t = np.asarray(t_s, dtype=float)
        flat = hat.reshape(hat.shape[0], -1)
        grid = self._grid(t)  # the coarsest grid first: the times' own spacing
        if grid is None and step is not None:
            grid = self._grid(t, step)
        if grid is not None:
            n_per, idx = grid
            n_k, cols = flat.shape
            blocks = math.ceil(n_k / n_per)
            if flat.flags.f_contiguous and not flat.flags.c_contiguous:  # the harmonics along the last axis
                folded = np.zeros((cols, blocks * n_per), dtype=complex)
                folded[:, :n_k] = flat.T
                folded[:, 1:n_k] *= 2.0  # the one-sided weights w_k = 2 (k > 0)
                folded = folded.reshape(cols, blocks, n_per).sum(axis=1)
                vals = np.fft.ifft(folded, axis=1, norm="forward").real[:, idx % n_per].T
            else:
                folded = np.zeros((blocks * n_per, cols), dtype=complex)
                folded[:n_k] = flat
                folded[1:n_k] *= 2.0
                folded = folded.reshape(blocks, n_per, cols).sum(axis=0)
                vals = np.fft.ifft(folded, axis=0, norm="forward").real[idx % n_per]  # Σ_m C_m e^{2πi mj/N}
        else:
            w = np.where(np.arange(self.K + 1) == 0, 1.0, 2.0)
            E = np.exp(1j * np.outer(t, self.omega)) * w[None]
            vals = (E @ flat).real
        return vals.reshape((t.size,) + hat.shape[1:])

    def _grid(self, t: np.ndarray, step: float | None = None) -> tuple[int, np.ndarray] | None:
        """(points per period, indices) when the times are whole multiples of a spacing (their
        own, or ``step``) that divides the period a whole number of times, else None."""
        if step is None and t.size < 2:
            return None
        h = float(t[1] - t[0]) if step is None else float(step)
        if h <= 0:
            return None
        n_per = self.T / h
        idx = np.rint(t / h)
        if abs(n_per - round(n_per)) > 1e-9 * n_per or np.abs(idx * h - t).max() > 1e-9 * h:
            return None
        return int(round(n_per)), idx.astype(np.int64)
