"""The time schemes over the coupled operator (:class:`~pipeline.model.coupled.CoupledSystem`):
Crank–Nicolson over a block of time steps for several systems that share one operator, its
one-step form, and the Douglas–Rachford splitting of §6 (:func:`step`).

Crank–Nicolson blocks.

The zeroth-order problem (5.1), the δ-correction (5.3) and the ε-correction all use the
radial heat operator of :class:`~pipeline.model.coupled.CoupledSystem`, and all but the
paper's ε-correction (5.6) (a heat equation alone) the whole coupled operator; they differ
only in their data (boundary values and sources).
The corrections are driven by the zeroth-order solution and never act back on it, so
:class:`~pipeline.model.simulation.Simulation` runs them one block of K steps behind it:

1. while the zeroth-order problem steps block j (keeping its state at every level,
   ``trace``), the corrections step block j−1 *in the same solves*: the systems are stacked
   side by side, one tridiagonal solve per operator and step for all of them;
2. after block j, the data of both corrections for block j are computed from the kept
   levels at once, with array arithmetic over the whole block
   (:mod:`pipeline.model.corrections`); the last block of the corrections runs alone.

Every step here is the same arithmetic as the one-step :func:`step_sources` (a test compares them to
round-off); what changes is that Python's fixed cost per NumPy call is paid once per block
for the data and once per step for all stacked systems, which is what dominates at the
small grids the model needs (a few hundred unknowns).

Array layout: ``eta`` is (N_z+1, m) in Fortran order (column c = coupled system c) and
``vel`` is (n_free, (m+e)·N_z) in Fortran order: the m coupled systems' cells first, then the
e heat-only systems', each a contiguous block of N_z columns.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .coupled import CoupledState, CoupledSystem, StepReport, StepSources
from .linalg import DenseSPD, DenseSymmetric

__all__ = [
    "BlockData",
    "coupled_data",
    "pressure_end_displacement",
    "end_recurrence",
    "step_block",
    "step_sources",
    "step_douglas_rachford",
    "step",
]


@dataclass
class BlockData:
    """Data of K consecutive Crank–Nicolson steps; index i is the step from level i to i+1.

    The coupled systems' arrays are None when only heat-only systems are stepped.

    Attributes
    ----------
    steps : int
        K.
    p_ends : ndarray (K, 2, m)
        Pressures at z = 0, L at t^{i+1/2} [Pa].
    eta_ends : ndarray (K, 2, m)
        Displacements at z = 0, L at t^{i+1} [m].
    rhs : ndarray (K, N_z−1, m)
        Right-hand side of the interior pressure equation besides the state's own terms
        [m²/s]: the end pressures' coupling and, for the δ-correction, its sources.
    grad : ndarray (K, N_z, m) or None
        Extra cell forcing e added to the pressure gradient [Pa/m].
    eta_shift : ndarray (K, N_z−1, m) or None
        q^{i+1/2}/γ subtracted in the displacement update [m] (pressure-law offset q).
    heat : ndarray (K, n_free, e·N_z) or None
        Load of the heat-only systems at t^{i+1/2} [Pa·m].
    b_ends : ndarray (K, 2, m) or None
        Data part d of the outflow offset of flux ends [m³/s] (already in ``rhs``; kept for
        reports).
    state_e : ndarray (2, m) or None
        Forcing e of the state recurrence of stateful ends, per system [Pa] (constant).
    load : ndarray (K, n_free, m·N_z) or None
        Load of a radially varying momentum source of the coupled systems at t^{i+1/2}
        [Pa·m] (system c in columns c·N_z … (c+1)·N_z − 1; its flow is already in ``rhs``).
    """

    steps: int
    p_ends: np.ndarray | None = None
    eta_ends: np.ndarray | None = None
    rhs: np.ndarray | None = None
    grad: np.ndarray | None = None
    eta_shift: np.ndarray | None = None
    heat: np.ndarray | None = None
    b_ends: np.ndarray | None = None
    state_e: np.ndarray | None = None
    load: np.ndarray | None = None

    _PER_STEP = ("p_ends", "eta_ends", "rhs", "grad", "eta_shift", "heat", "b_ends", "load")

    def part(self, start: int, stop: int) -> BlockData:
        """The data of steps start..stop−1."""

        def cut(a):
            return None if a is None else a[start:stop]

        return BlockData(stop - start, **{a: cut(getattr(self, a)) for a in self._PER_STEP}, state_e=self.state_e)

    def stacked_with(self, *others: BlockData) -> BlockData:
        """The systems of ``self`` followed by those of each of ``others``, for the same steps.

        Coupled systems are concatenated (``self``'s first); at most one of the blocks may
        carry heat-only systems, which stay after all coupled ones.
        """
        blocks = (self, *others)
        heats = [d.heat for d in blocks if d.heat is not None]
        if any(d.steps != self.steps for d in others) or len(heats) > 1:
            raise ValueError("blocks to stack need the same steps and at most one heat-only part")
        parts = [d for d in blocks if d.p_ends is not None]
        # absent optional arrays are zeros shaped like the present ones
        rows_like = {
            name: next(getattr(d, name).shape[1] for d in parts if getattr(d, name) is not None)
            for name in ("grad", "eta_shift", "b_ends")
            if any(getattr(d, name) is not None for d in parts)
        }

        def cat(name: str, optional: bool = False):
            """Concatenate one array over the systems; an absent optional one counts as zeros."""
            arrays = [getattr(d, name) for d in parts]
            if optional and all(a is None for a in arrays):
                return None
            filled = []
            for a, d in zip(arrays, parts, strict=True):
                assert d.rhs is not None
                k, _, m = d.rhs.shape
                filled.append(np.zeros((k, rows_like.get(name, 0), m)) if a is None else a)
            return np.concatenate(filled, axis=-1)

        states = [
            d.state_e if d.state_e is not None else np.zeros((2, d.rhs.shape[-1])) for d in parts if d.rhs is not None
        ]
        load = None
        present = [d.load for d in parts if d.load is not None]
        if present:
            n_free, per = (
                present[0].shape[1],
                present[0].shape[2] // next(d.rhs.shape[-1] for d in parts if d.load is not None and d.rhs is not None),
            )
            load = np.concatenate(
                [
                    d.load if d.load is not None else np.zeros((self.steps, n_free, per * d.rhs.shape[-1]))
                    for d in parts
                    if d.rhs is not None
                ],
                axis=-1,
            )
        return BlockData(
            self.steps,
            p_ends=cat("p_ends"),
            eta_ends=cat("eta_ends"),
            rhs=cat("rhs"),
            grad=cat("grad", optional=True),
            eta_shift=cat("eta_shift", optional=True),
            heat=heats[0] if heats else None,
            b_ends=cat("b_ends", optional=True),
            state_e=np.concatenate(states, axis=-1),
            load=load,
        )


def coupled_data(
    sysm: CoupledSystem,
    p_ends: np.ndarray,
    eta_ends: np.ndarray,
    q_mid: np.ndarray | None = None,
    s_mid: np.ndarray | None = None,
    e_mid: np.ndarray | None = None,
    flux_mid: np.ndarray | None = None,
    b_ends: np.ndarray | None = None,
    state_e: np.ndarray | None = None,
    load: np.ndarray | None = None,
) -> BlockData:
    """The data of one coupled system for K steps, in the form :func:`step_block` uses.

    The arguments are those of :class:`~pipeline.model.coupled.StepSources` for every step
    (first axis = step), at t^{i+1/2}: ``p_ends`` (K, 2) [Pa] and ``eta_ends`` (K, 2) [m] at
    t^{i+1} for Dirichlet ends, and optionally q (K, N_z+1) [Pa], s (K, N_z+1) [m/s],
    e (K, N_z) [Pa/m], the extra flow rate (K, N_z) [m³/s], the data part of the outflow
    offset of flux ends (K, 2) [m³/s], the state forcing of stateful ends (2,) [Pa] and the
    load of a radially varying momentum source (K, n_free, N_z) [Pa·m].

    A load f adds A⁻¹f to v^{n+1} (A = ρM/Δt + μK/2), so the cell flow Q^{n+1/2} =
    π m·(v^n + v^{n+1}) gains π m·A⁻¹f = π w·f (A symmetric, w = A⁻¹m): an extra flow
    of the mass balance, like the uniform forcing e's −S e.
    """
    steps = len(p_ends)
    lo, hi = sysm.lo, sysm.hi
    rhs = np.zeros((steps, hi - lo))
    if lo == 1:
        rhs[:, 0] += sysm.coef * p_ends[:, 0]
    elif b_ends is not None:
        rhs[:, 0] += b_ends[:, 0] * sysm._inv_2pir
    if hi == sysm.axial.n_cells:
        rhs[:, -1] += sysm.coef * p_ends[:, 1]
    elif b_ends is not None:
        rhs[:, -1] += b_ends[:, 1] * sysm._inv_2pir
    extra_flow = None
    if flux_mid is not None:
        extra_flow = flux_mid.copy()
    if e_mid is not None:
        extra_flow = -sysm.S * e_mid if extra_flow is None else extra_flow - sysm.S * e_mid
    if load is not None:
        load_flow = np.pi * np.einsum("r,krz->kz", sysm.w, load)
        extra_flow = load_flow if extra_flow is None else extra_flow + load_flow
    if extra_flow is not None:
        rhs += sysm.divergence_active(extra_flow) * sysm._inv_2pir
    shift = None
    if q_mid is not None:
        rhs += sysm._vol_gdt * q_mid[:, lo:hi]
        shift = (q_mid[:, lo:hi] / sysm.gamma)[..., None]
    if s_mid is not None:
        rhs += sysm.axial.volume[lo:hi] * s_mid[:, lo:hi]
    return BlockData(
        steps,
        p_ends=p_ends[..., None],
        eta_ends=eta_ends[..., None],
        rhs=rhs[..., None],
        grad=None if e_mid is None else e_mid[..., None],
        eta_shift=shift,
        b_ends=None if b_ends is None else b_ends[..., None],
        state_e=None if state_e is None else np.asarray(state_e, dtype=float).reshape(2, 1),
        load=None if load is None else np.ascontiguousarray(load),
    )


def pressure_end_displacement(
    sysm: CoupledSystem, eta_old: np.ndarray, p_new: np.ndarray, p_mid: np.ndarray, stepped: bool = True
) -> np.ndarray:
    """Displacements at the two ends where the pressure (less the offset q) is given [m].

    C η + D ∂η/∂t = p: η = p/C at t^{i+1} for an elastic wall, else the Crank–Nicolson
    recurrence of :func:`end_recurrence` from ``eta_old`` (2,), with p at t^{i+1/2}.
    ``p_new``, ``p_mid`` are (K, 2) [Pa]. ``stepped = False``: a viscoelastic wall's
    recurrence is not run (zeros): the periodic solve takes its drive p, not its levels.
    """
    if sysm.D == 0.0:
        return p_new / sysm.C
    if not stepped:
        return np.zeros_like(p_mid)
    return end_recurrence(eta_old, p_mid, sysm.C, sysm.gamma)


def end_recurrence(eta0: np.ndarray, p_mid: np.ndarray, stiffness: float, gamma: float) -> np.ndarray:
    """End displacements of Crank–Nicolson for D η' + C η = p at the end nodes [m].

    η^{i+1} = a η^i + p^{i+1/2}/γ with a = 1 − C/γ, γ = C/2 + D/Δt: a first-order linear
    recurrence, evaluated for the whole block (a loop over its K steps on (…,) arrays).

    Parameters
    ----------
    eta0 : ndarray (...,)
        Displacements at the block's first level [m].
    p_mid : ndarray (K, ...)
        End pressures at the half steps [Pa].

    Returns
    -------
    ndarray (K, ...)
        η at levels 1..K [m].
    """
    a = 1.0 - stiffness / gamma
    drive = np.asarray(p_mid, dtype=float) / gamma
    # in Python floats, column by column: the same IEEE operations as on arrays, without
    # NumPy's cost per call on a few values at every step
    if drive.shape[0] == 0:
        return drive
    flat = drive.reshape(drive.shape[0], -1)
    cols = []
    for eta, d in zip(np.broadcast_to(eta0, drive.shape[1:]).ravel().tolist(), flat.T.tolist(), strict=True):
        col = []
        for di in d:
            eta = a * eta + di
            col.append(eta)
        cols.append(col)
    return np.array(cols, dtype=float).T.reshape(drive.shape)


def step_block(
    sysm: CoupledSystem,
    eta: np.ndarray,
    vel: np.ndarray,
    data: BlockData,
    n_coupled: int,
    keep: np.ndarray | None = None,
    trace: tuple[np.ndarray, ...] | None = None,
    states: np.ndarray | None = None,
    report: list | None = None,
) -> tuple[np.ndarray, list[tuple[int, np.ndarray, np.ndarray, np.ndarray | None]]]:
    """Advance m coupled and e heat-only systems by K Crank–Nicolson steps.

    Parameters
    ----------
    sysm : CoupledSystem
        The operator (scheme "second-order").
    eta : ndarray (N_z+1, m), Fortran order
        Displacements of the coupled systems [m]; updated in place.
    vel : ndarray (n_free, (m+e)·N_z), Fortran order
        Radial velocity profiles of all systems [m/s].
    data : BlockData
    n_coupled : int
        m (0 when only heat-only systems are stepped).
    keep : ndarray of bool (K,), optional
        Levels i+1 whose state is returned (copies).
    trace : (ndarray (K+1, N_z+1), ndarray (n_free, K+1, N_z)[, ndarray (K+1, 2)]), optional
        Buffers that receive system 0's η, velocity (and end states) at every level 1..K
        (level 0 is the caller's).
    states : ndarray (2, m), optional
        End states of the coupled systems (stateful ends only); updated in place.
    report : list, optional
        Receives per step (p^{n+1/2} (N_z+1, m), cell flows Q^{n+1/2} (N_z, m), outward
        flows of the two ends (2, m)) — for energy and mass balances.

    Returns
    -------
    vel : ndarray
        The velocities at the last level [m/s].
    kept : list of (int, ndarray, ndarray, ndarray or None)
        (level, η copy, velocity copy, end-state copy) for every kept level.
    """
    nz, m = sysm.axial.n_cells, n_coupled
    mnz = m * nz
    heat_op, heat_rhs = sysm.heat, sysm.heat_rhs
    kept: list[tuple[int, np.ndarray, np.ndarray, np.ndarray | None]] = []
    heat, grad_x, shift, load = data.heat, data.grad, data.eta_shift, data.load

    def done(i: int, vel: np.ndarray) -> None:
        if trace is not None:
            trace[0][i + 1] = eta[:, 0]
            trace[1][:, i + 1] = vel[:, :nz]
            if len(trace) > 2 and states is not None:
                trace[2][i + 1] = states[:, 0]
        if keep is not None and keep[i]:
            kept.append((i + 1, eta.copy(order="F"), vel.copy(order="F"), None if states is None else states.copy()))

    if m == 0:  # heat-only systems: (ρ/Δt M + μ/2 K) v^{n+1} = (ρ/Δt M − μ/2 K) v^n + f^{n+1/2}
        assert heat is not None
        for i in range(data.steps):
            hr = heat_rhs.matvec(vel)
            hr += heat[i]
            vel = heat_op.solve(hr)
            done(i, vel)
        return vel, kept
    p_ends, eta_ends, rhs_x = data.p_ends, data.eta_ends, data.rhs
    assert p_ends is not None and eta_ends is not None and rhs_x is not None
    qrow, w, C = sysm._qstar_row, sysm.w, sysm.C
    vol_gdt = sysm._vol_gdt[:, None]
    inv_gamma, inv_2pir, inv_dz = 1.0 / sysm.gamma, sysm._inv_2pir, sysm._inv_dz
    lo, hi = sysm.lo, sysm.hi
    dir_in, dir_out = lo == 1, hi == nz
    # stateful ends: b += c x before the solve, x' = A x + B p_end + e after it
    stateful = [
        (side, row, coef)
        for side, (row, coef) in enumerate(((0, sysm.state_coef[0]), (-1, sysm.state_coef[1])))
        if coef is not None
    ]
    st_e = data.state_e if data.state_e is not None else np.zeros((2, m))
    xs = states if states is not None else np.zeros((2, m))
    # the cells' net inflow into the active rows: node j gains Q*_{j−1} and loses Q*_j
    gain_rows, gain_cells = slice(max(lo, 1) - lo, hi - lo), slice(max(lo, 1) - 1, hi - 1)
    loss_rows, loss_cells = slice(0, min(hi, nz) - lo), slice(lo, min(hi, nz))
    # stateful ends step in Python floats, one per system (cheaper than NumPy calls on
    # one- or two-element arrays, and this runs every step)
    x1 = [[float(xs[side, c]) for c in range(m)] for side, _, _ in stateful]
    cst = [(row, coef[0], coef[1], coef[2] * inv_2pir, [float(v) for v in st_e[side]]) for side, row, coef in stateful]
    sync = trace is not None or keep is not None or report is not None
    p = np.empty((nz + 1, m), order="F")
    act = eta[lo:hi]
    # every step's arrays are kept buffers written with out= (the same operations, in the
    # same order and memory layouts as plain expressions, so the same bits): at a few hundred
    # unknowns a step is some twenty NumPy calls, and their allocations are a good part of it
    rhs, solve_p = sysm.pressure_op.kept_solver(m)
    dense = False
    if isinstance(heat_op, DenseSPD) and isinstance(heat_rhs, DenseSymmetric):
        # the spectral basis: hr = M v^n, v^{n+1} = A⁻¹ hr (products into kept buffers)
        dense, hmat, hinv = True, heat_rhs.matrix, heat_op._inv
        hr = np.empty(vel.shape)
        new = np.empty(vel.shape)
    qflat = np.empty(mnz)
    qs = qflat.reshape(m, nz).T  # Q* of cell j of system c at qs[j, c]
    base = np.empty((hi - lo, m), order="F")
    grad = np.empty((nz, m), order="F")
    gflat = grad.ravel(order="F")  # a view: system c's cells in gflat[c·nz:(c+1)·nz]
    wg = np.empty((w.size, mnz))
    dp = np.empty((hi - lo, m), order="F")
    p_act = p[lo:hi]
    rhs_gain, qs_gain, rhs_loss, qs_loss = rhs[gain_rows], qs[gain_cells], rhs[loss_rows], qs[loss_cells]
    n_heat = vel.shape[1] - mnz
    kept_levels = [False] * data.steps if keep is None else np.asarray(keep, dtype=bool).tolist()
    matmul, multiply, subtract, w_col = np.matmul, np.multiply, np.subtract, w[:, None]
    # the Dirichlet ends' rows: both at once (rows 0 and N_z) where both ends are Dirichlet
    both = dir_in and dir_out
    p_rows, eta_rows = (p[::nz], eta[::nz]) if both else (p[0] if dir_in else p[-1], eta[0] if dir_in else eta[-1])
    end_side = slice(None) if both else (0 if dir_in else 1)
    p_ends_x, eta_ends_x = p_ends[:, end_side], eta_ends[:, end_side]
    any_dir = dir_in or dir_out
    for i in range(data.steps):
        vel_c = vel if n_heat == 0 else vel[:, :mnz]
        if dense:
            matmul(hmat, vel, out=hr)
        else:
            hr = heat_rhs.matvec(vel)
        if heat is not None:
            hr[:, mnz:] += heat[i]
        if load is not None:
            hr[:, :mnz] += load[i]
        # Q* = π(m + B A⁻¹ m)·v^n of every cell (see CoupledSystem), (N_z, m)
        matmul(qrow, vel_c, out=qflat)
        if dense:
            matmul(hinv, hr, out=new)
        else:
            new = heat_op.solve(hr)
        # the active pressures at t^{n+1/2}: one tridiagonal solve for all m systems
        multiply(C, act, out=base)
        multiply(vol_gdt, base, out=rhs)
        qflat *= inv_2pir
        rhs_gain += qs_gain
        rhs_loss -= qs_loss
        rhs += rhs_x[i]
        if cst:
            for xc, (row, _, _, cc, _) in zip(x1, cst, strict=True):
                for c in range(m):
                    rhs[row, c] += cc * xc[c]
        p_act[...] = solve_p()
        if any_dir:
            p_rows[...] = p_ends_x[i]
        subtract(p[1:], p[:-1], out=grad)
        grad *= inv_dz
        if report is not None:
            report.append(_step_report(sysm, qs / inv_2pir, grad, p, data, i, xs, stateful))
        if grad_x is not None:
            grad += grad_x[i]
        new_c = new if n_heat == 0 else new[:, :mnz]
        multiply(w_col, gflat, out=wg)  # w ⊗ ∇p, as np.multiply.outer, cheaper
        subtract(new_c, wg, out=new_c)
        subtract(p_act, base, out=dp)
        dp *= inv_gamma
        act += dp
        if shift is not None:
            act -= shift[i]
        if any_dir:
            eta_rows[...] = eta_ends_x[i]
        if cst:
            for xc, (row, a_, b_, _, e_), (side, _, _) in zip(x1, cst, stateful, strict=True):
                for c in range(m):
                    xc[c] = a_ * xc[c] + b_ * p[row, c] + e_[c]
                    if sync:
                        xs[side, c] = xc[c]
        if dense:  # v^{n+1} into the buffer of v^n (whose last use was above)
            if i == 0:
                vel = np.empty(vel.shape)
            vel, new = new, vel
        else:
            vel = new
        if trace is not None:
            trace[0][i + 1] = eta[:, 0]
            trace[1][:, i + 1] = vel[:, :nz]
            if len(trace) > 2 and states is not None:
                trace[2][i + 1] = states[:, 0]
        if kept_levels[i]:
            kept.append((i + 1, eta.copy(order="F"), vel.copy(order="F"), None if states is None else states.copy()))
    for xc, (side, _, _) in zip(x1, stateful, strict=True):
        xs[side] = xc
    return vel, kept


def _step_report(sysm: CoupledSystem, qs, grad_p, p, data: BlockData, i: int, states, stateful) -> tuple:
    """(p, Q^{n+1/2} of the cells, outward end flows) of one step (before the state update)."""
    q_cells = qs - sysm.S * grad_p
    q_out = np.empty((2, p.shape[1]))
    q_out[0] = -(1.5 * q_cells[0] - 0.5 * q_cells[1])
    q_out[1] = 1.5 * q_cells[-1] - 0.5 * q_cells[-2]
    for side, row in ((0, 0), (1, -1)):
        y = sysm.flux_y[side]
        if y is None:
            continue
        b = np.zeros(p.shape[1]) if data.b_ends is None else data.b_ends[i, side].copy()
        for s_side, _, coef in stateful:
            if s_side == side:
                b += coef[2] * states[side]
        q_out[side] = y * p[row] - b
    return p.copy(), q_cells, q_out


def step_sources(sysm: CoupledSystem, st: CoupledState, src: StepSources) -> StepReport:
    """One Crank–Nicolson step of one system given as :class:`StepSources` (the general,
    step-by-step form of :func:`step_block`; ``st`` is updated in place)."""
    eta_ends_new = sysm.boundary_eta(st.eta[[0, -1]], src)
    p_ends = sysm.end_pressure(st.eta[[0, -1]], eta_ends_new, src)

    def one(a):
        return None if a is None else np.asarray(a)[None]

    data = coupled_data(
        sysm,
        p_ends[None],
        eta_ends_new[None],
        q_mid=one(src.q_mid),
        s_mid=one(src.s_mid),
        e_mid=one(src.e_mid),
        flux_mid=one(src.flux_mid),
        b_ends=one(src.end_b),
        state_e=src.state_e,
        load=one(src.load_mid),
    )
    eta = np.asfortranarray(st.eta[:, None].copy())
    states = st.ends[:, None].copy()
    rep: list = []
    vel, _ = step_block(sysm, eta, np.asfortranarray(st.vel), data, 1, states=states, report=rep)
    st.eta[:] = eta[:, 0]
    st.vel = vel
    st.ends[:] = states[:, 0]
    p, q_cells, q_out = rep[0]
    st.p_last = p[:, 0].copy()
    return StepReport(p_mid=p[:, 0], q_mid_cells=q_cells[:, 0], q_out=q_out[:, 0])


def _solve_pressure(sysm: CoupledSystem, rhs: np.ndarray, p_ends: np.ndarray, b_ends: np.ndarray) -> np.ndarray:
    """Solve the active pressure system: Dirichlet ends couple through ``p_ends``, flux
    ends take their outflow offset ``b_ends`` [m³/s] (data and state)."""
    if sysm.lo == 1:
        rhs[0] += sysm.coef * p_ends[0]
    else:
        rhs[0] += b_ends[0] * sysm._inv_2pir
    if sysm.hi == sysm._nz:
        rhs[-1] += sysm.coef * p_ends[1]
    else:
        rhs[-1] += b_ends[1] * sysm._inv_2pir
    p = np.empty(sysm._nz + 1)
    p[sysm.lo : sysm.hi] = sysm.pressure_op.solve(rhs)
    if sysm.lo == 1:
        p[0] = p_ends[0]
    if sysm.hi == sysm._nz:
        p[-1] = p_ends[1]
    return p


def _dr_pass(sysm: CoupledSystem, st: CoupledState, p_used: np.ndarray, src: StepSources, eta_ends_new, p_ends, b_ends):
    """One heat solve with pressure ``p_used`` followed by one implicit wave solve."""
    ax, dt, C = sysm.axial, sysm.dt, sysm.C
    lo, hi = sysm.lo, sysm.hi
    grad_used = ax.gradient(p_used)
    if src.e_mid is not None:
        grad_used = grad_used + src.e_mid
    rhs_r = sysm.heat_rhs.matvec(st.vel) - np.multiply.outer(sysm.radial.load, grad_used)
    if src.load_mid is not None:
        rhs_r += src.load_mid
    vel_new = sysm.heat.solve(np.asfortranarray(rhs_r))
    # The wave step (6.1) in flux form: ρ(Q_w^{n+1} − Q_u^n)/Δt = −πR² G p^{n+1} + F with
    # the wall friction F of the velocity just computed; by the consistent reaction of the
    # heat step this is Q_w^{n+1} = Q_u^{n+1} − c_w (G p^{n+1} − G p_used).
    qpred = sysm.flow(vel_new) + sysm.cw * ax.gradient(p_used)
    if src.flux_mid is not None:
        qpred += src.flux_mid
    vol = ax.volume[lo:hi]
    base = C * st.eta[lo:hi]
    if src.q_new is not None:
        base = base + src.q_new[lo:hi]
    rhs = vol / (sysm.gamma * dt) * base + sysm.divergence_active(qpred) * sysm._inv_2pir
    if src.s_mid is not None:
        rhs += vol * src.s_mid[lo:hi]
    p = _solve_pressure(sysm, rhs, p_ends, b_ends)
    eta_new = st.eta.copy()
    eta_new[lo:hi] += (p[lo:hi] - base) / sysm.gamma
    if lo == 1:
        eta_new[0] = eta_ends_new[0]
    if hi == sysm._nz:
        eta_new[-1] = eta_ends_new[1]
    return p, vel_new, eta_new


def step_douglas_rachford(sysm: CoupledSystem, st: CoupledState, src: StepSources) -> None:
    """One step of the §6 splitting (two passes of heat solve and implicit wave solve),
    ``st`` updated in place."""
    eta_ends_new = sysm.boundary_eta(st.eta[[0, -1]], src)
    p_ends = sysm.end_pressure(st.eta[[0, -1]], eta_ends_new, src)
    b_ends = sysm.flux_offsets(st, src)
    p1, _, _ = _dr_pass(sysm, st, st.p_last, src, eta_ends_new, p_ends, b_ends)
    p2, vel, eta = _dr_pass(sysm, st, p1, src, eta_ends_new, p_ends, b_ends)
    st.vel, st.eta, st.p_last = vel, eta, p2
    sysm.step_states(st, p2[[0, -1]], src)


def step(sysm: CoupledSystem, st: CoupledState, src: StepSources) -> StepReport | None:
    """Advance ``st`` in place by one time step of the operator's scheme (Crank–Nicolson
    returns what it computed at t^{n+1/2})."""
    if sysm.scheme == "second-order":
        return step_sources(sysm, st, src)
    step_douglas_rachford(sysm, st, src)
    return None
