"""How a simulation's steps are scheduled: one step at a time, or Crank–Nicolson in blocks.

Both yield :class:`~pipeline.model.observe.Level` objects at the kept steps and leave the
simulation's states at the last level. The schedule is a matter of speed, not of the scheme:
``tests/test_stacked.py`` shows the two equal to round-off.

* :func:`advance_per_step` — every system one step at a time through
  :func:`~pipeline.model.stepping.step`, the δ data computed at every level from the current
  zeroth-order state (Douglas–Rachford, and the reference of the blocked path).
* :func:`advance_blocks` — Crank–Nicolson in blocks of up to ``sim.block_steps`` steps, the
  corrections one block behind the zeroth order and stacked with it in the same solves
  (:mod:`pipeline.model.stepping`); their data are computed for a whole block at once from
  the zeroth-order levels of that block.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .corrections import convective_loads, delta_inputs, delta_sources
from .coupled import CoupledState, StepSources
from .observe import Level, Observed
from .stepping import BlockData, coupled_data, pressure_end_displacement, step_block
from .stepping import step as step_once

__all__ = [
    "advance_per_step",
    "advance_blocks",
    "zeroth_block",
    "corrections_block",
    "CorrectionsData",
    "step_systems",
    "Scheduled",
]


class Scheduled(Observed, Protocol):
    """What a schedule needs of a simulation: its states, its end data by step and the
    corrections' data at the current level (:class:`~pipeline.model.simulation.Simulation`)."""

    n: int
    delta: bool
    epsilon: bool
    block_steps: int
    eps_coupled: bool
    state0: CoupledState
    state1: CoupledState
    state10: CoupledState
    v10: np.ndarray

    def boundary(self, k) -> np.ndarray:
        """Pressures of Dirichlet ends at the step indices ``k`` [Pa] (len(k), 2)."""
        ...

    def step_offsets(self, k, correction: bool) -> np.ndarray:
        """Data part d of the flux ends' outflow offsets between the levels ``k`` [m³/s]."""
        ...

    def state_forcing(self, correction: bool) -> np.ndarray:
        """e of the state recurrences of both ends [Pa] (2,)."""
        ...

    def level_end_pressures(self, ks, eta: np.ndarray, vel2d: np.ndarray, states: np.ndarray, given) -> np.ndarray:
        """Zeroth-order pressures at the end nodes at the levels ``ks`` [Pa] (L, 2)."""
        ...

    def delta_gq(self) -> tuple[np.ndarray, np.ndarray]:
        """(g, q) of the δ-correction at the current level."""
        ...

    def convective_load(self) -> np.ndarray:
        """The load of (5.6) at the current level."""
        ...

    def current(self) -> Level:
        """The solution at the current level."""
        ...

    def forget_current(self, ends_now: np.ndarray | None) -> None:
        """Drop what was cached about the current level."""
        ...

    def remember_delta(self, g: np.ndarray, q: np.ndarray) -> None:
        """Cache the δ data of the current level."""
        ...


def advance_per_step(sim: Scheduled, n_steps: int, keep) -> Iterator[Level]:
    """Every system one step at a time (module docstring)."""
    sysm, dt = sim.system, sim.dt
    R = sim.problem.vessel.radius_m
    rho = sim.problem.fluid.density_kg_m3
    cn = sim.options.scheme == "second-order"
    zeros = np.zeros(2)
    e0, e1 = sim.state_forcing(False), sim.state_forcing(True)
    # boundary values and kept steps are evaluated for chunks of steps at once
    chunk, ends, offs0, offs1, mask, base = 0, np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)), None, 0
    for step in range(n_steps):
        if step == chunk:
            ks = sim.n + np.arange(min(4096, n_steps - step) + 1)
            ends, mask = sim.boundary(ks), None if keep is None else keep(ks[1:])
            offs0, offs1 = sim.step_offsets(ks, False), sim.step_offsets(ks, True)
            chunk, base = step + len(ks) - 1, step
        i = step - base
        b_old, b_new = ends[i], ends[i + 1]
        gq_old = sim.delta_gq() if sim.delta else None
        f_old = sim.convective_load() if sim.epsilon else None
        pe_old = sim.epsilon_end_pressures(sim.state0.vel[:, None])[0] if sim.eps_coupled else None
        eta0_old = sim.state0.eta.copy() if sim.delta else None
        step_once(
            sysm,
            sim.state0,
            StepSources(end_new=b_new, end_mid=0.5 * (b_old + b_new), end_b=offs0[i], state_e=e0),
        )
        sim.n += 1
        sim.forget_current(b_new)
        if sim.delta:
            assert gq_old is not None and eta0_old is not None
            g_new, q_new = sim.delta_gq()
            src = delta_sources(
                np.stack([gq_old[0], g_new]),
                np.stack([gq_old[1], q_new]),
                np.stack([eta0_old, sim.state0.eta]),
                R,
                rho,
                dt,
                midpoint=cn,
            )
            sources = {key: val[0] for key, val in src.items()}
            step_once(
                sysm,
                sim.state1,
                StepSources(
                    end_new=zeros,
                    end_mid=zeros,
                    end_kind=sim.options.delta_boundary,
                    end_b=offs1[i],
                    state_e=e1,
                    **sources,
                ),
            )
        if sim.eps_coupled:
            assert f_old is not None and pe_old is not None
            f_new = sim.convective_load()
            pe_new = sim.epsilon_end_pressures(sim.state0.vel[:, None])[0]
            step_once(
                sysm,
                sim.state10,
                StepSources(
                    end_new=pe_new,
                    end_mid=0.5 * (pe_old + pe_new),
                    end_b=offs1[i],
                    state_e=e1,
                    load_mid=np.asfortranarray(0.5 * (f_old + f_new) if cn else f_new),
                ),
            )
        elif sim.epsilon:
            f_new = sim.convective_load()
            rhs = sysm.heat_rhs.matvec(sim.v10)
            rhs += 0.5 * (f_old + f_new) if cn else f_new
            sim.v10 = sysm.heat.solve(np.asfortranarray(rhs))
        if mask is not None and mask[i]:
            yield sim.current().copy()


def advance_blocks(sim: Scheduled, n_steps: int, keep) -> Iterator[Level]:
    """Crank–Nicolson in blocks, the corrections one block behind (module docstring)."""
    end = sim.n + n_steps
    corrected = sim.delta or sim.epsilon
    pending: _Pending | None = None
    while sim.n < end or pending is not None:
        if sim.n >= end:  # the last block of the corrections, alone
            assert pending is not None
            yield from pending.levels(sim, step_systems(sim, pending.data, False, True, pending.mask))
            pending = None
            continue
        steps = min(sim.block_steps, end - sim.n)
        ks = sim.n + np.arange(steps + 1)
        data, b, _ = zeroth_block(sim, ks)
        mask = None if keep is None else keep(ks[1:])
        if not corrected:
            kept0 = step_systems(sim, data, True, False, mask)
            sim.n += steps
            for i, e, v, x in kept0:
                yield Level(int(ks[i]), b[i], e[:, 0], v, x0=None if x is None else x[:, 0])
            continue
        nz, nf = sim.axial.n_cells, sim.radial.n_free
        trace = (np.empty((steps + 1, nz + 1)), np.empty((nf, steps + 1, nz)), np.empty((steps + 1, 2)))
        trace[0][0], trace[1][:, 0], trace[2][0] = sim.state0.eta, sim.state0.vel, sim.state0.ends
        if pending is None:
            step_systems(sim, data, True, False, trace=trace)
        else:
            # only the last zeroth-order block can be shorter than the pending one
            both = data.stacked_with(pending.data.part(0, steps))
            pmask = pending.mask
            kept = step_systems(sim, both, True, True, None if pmask is None else pmask[:steps], trace)
            if steps < pending.data.steps:
                rest = pending.data.part(steps, pending.data.steps)
                more = step_systems(sim, rest, False, True, None if pmask is None else pmask[steps:])
                kept += [(i + steps, e, v, x) for i, e, v, x in more]
            yield from pending.levels(sim, kept)
        sim.n += steps
        pending = _corrections_data(sim, ks, b, mask, trace)
    sim.forget_current(None)


def step_systems(sim: Scheduled, data: BlockData, zeroth: bool, corrections: bool, keep=None, trace=None) -> list:
    """:func:`step_block` on the current states of the chosen systems (in the order
    zeroth, δ, ε), writing the results back."""
    nz = sim.axial.n_cells
    coupled = (
        ([sim.state0] if zeroth else [])
        + ([sim.state1] if corrections and sim.delta else [])
        + ([sim.state10] if corrections and sim.eps_coupled else [])
    )
    heat_only = corrections and sim.epsilon and not sim.eps_coupled
    vels = [st.vel for st in coupled] + ([sim.v10] if heat_only else [])
    if coupled:
        eta = np.asfortranarray(np.stack([st.eta for st in coupled], axis=1))
        states = np.stack([st.ends for st in coupled], axis=1)
    else:
        eta = np.empty((nz + 1, 0), order="F")
        states = np.zeros((2, 0))
    vel = vels[0] if len(vels) == 1 else np.asfortranarray(np.hstack(vels))
    vel, kept = step_block(sim.system, eta, vel, data, len(coupled), keep, trace, states)
    for c, st in enumerate(coupled):
        st.eta[:] = eta[:, c]
        st.vel = vel[:, c * nz : (c + 1) * nz]
        st.ends[:] = states[:, c]
    if heat_only:
        sim.v10 = vel[:, -nz:]
    return kept


@dataclass
class CorrectionsData:
    """The data of the corrections for the steps of one block.

    Attributes
    ----------
    data : BlockData
        All corrections stacked, as :func:`step_systems` steps them (δ, then the consistent
        ε, then the heat-only ε of (5.6)).
    delta, epsilon : BlockData or None
        The δ-correction's and the consistent ε-correction's data alone (for the periodic
        solve, which takes one system at a time).
    g, q : ndarray or None
        The δ data at the levels (None without the δ-correction).
    end_eta_delta, end_eta_epsilon : tuple
        How each system's Dirichlet end displacements are given, for
        :func:`pipeline.model.periodic.periodic_state`: ("levels", η at levels 1..K) or
        ("recurrence", the pressures driving the Crank–Nicolson end recurrence).
    """

    data: BlockData
    delta: BlockData | None = None
    epsilon: BlockData | None = None
    g: np.ndarray | None = None
    q: np.ndarray | None = None
    end_eta_delta: tuple = ("levels", None)
    end_eta_epsilon: tuple = ("levels", None)


def corrections_block(sim: Scheduled, ks, b, trace, stepped: bool = True) -> CorrectionsData:
    """The data of the corrections for the steps between the zeroth-order levels ``trace``
    (η, velocity and end states at the levels ``ks``; Dirichlet pressures ``b``);
    ``stepped = False``: for a periodic solve alone (a viscoelastic wall's end displacements
    not stepped, see :func:`~pipeline.model.stepping.pressure_end_displacement`)."""
    sysm = sim.system
    R, rho = sim.problem.vessel.radius_m, sim.problem.fluid.density_kg_m3
    steps = len(ks) - 1
    trace_eta, trace_vel, trace_x = trace
    vel2d = trace_vel.reshape(trace_vel.shape[0], -1)
    out = CorrectionsData(BlockData(steps))
    offs = sim.step_offsets(ks, True) if sysm.has_flux_ends else None
    if sim.delta:
        ends_p = sim.level_end_pressures(ks, trace_eta, vel2d, trace_x, b)
        p, grad, _, _ = sysm.levels_diagnostics(trace_eta, vel2d, ends_p)
        g, q = delta_inputs(sysm, trace_eta, vel2d, p, grad, sim.options.pressure_law)
        src = delta_sources(g, q, trace_eta, R, rho, sim.dt, midpoint=True)
        q_new = src.pop("q_new")
        if sim.options.delta_boundary == "pressure":  # p⁰¹ = 0: C η + D η' = −q at the ends
            p_ends = np.zeros((steps, 2))
            eta_ends = pressure_end_displacement(
                sysm, sim.state1.eta[[0, -1]], -q_new[:, [0, -1]], -src["q_mid"][:, [0, -1]], stepped
            )
            # the shift q/γ of the active rows is here the drive itself: the recurrence is
            # driven by p⁰¹ − q = −q
            end_eta = ("levels", eta_ends) if sysm.D == 0.0 else ("recurrence", -src["q_mid"][:, [0, -1]])
        else:  # η⁰¹ = 0, so p⁰¹ = q there
            p_ends, eta_ends = src["q_mid"][:, [0, -1]], np.zeros((steps, 2))
            end_eta = ("levels", eta_ends)
        out.delta = coupled_data(sysm, p_ends, eta_ends, **src, b_ends=offs, state_e=sim.state_forcing(True))
        out.data, out.g, out.q, out.end_eta_delta = out.delta, g, q, end_eta
    if sim.epsilon:
        load = convective_loads(sim.radial, sim.axial, trace_vel, rho)
        if sim.eps_coupled:
            # p¹⁰ at Dirichlet ends (0, or −ρ⟨v⁰⁰²⟩/2), the end displacements from the law
            p_lv = sim.epsilon_end_pressures(trace_vel)
            p_mid = 0.5 * (p_lv[:-1] + p_lv[1:])
            eta_ends = pressure_end_displacement(sysm, sim.state10.eta[[0, -1]], p_lv[1:], p_mid, stepped)
            out.epsilon = coupled_data(sysm, p_mid, eta_ends, b_ends=offs, state_e=sim.state_forcing(True), load=load)
            out.end_eta_epsilon = ("levels", eta_ends) if sysm.D == 0.0 else ("recurrence", p_mid)
            out.data = out.epsilon if out.delta is None else out.delta.stacked_with(out.epsilon)
        else:
            out.data.heat = load
    return out


def _corrections_data(sim: Scheduled, ks, b, mask, trace) -> _Pending:
    """The pending corrections of the block whose zeroth-order levels are ``trace`` (the
    corrections are at the block's first level)."""
    cd = corrections_block(sim, ks, b, trace)
    if cd.g is not None and cd.q is not None:
        sim.remember_delta(cd.g[-1], cd.q[-1])
    return _Pending(ks, b, trace[0], trace[1], trace[2], cd.g, cd.q, cd.data, mask)


def zeroth_block(sim: Scheduled, ks, stepped: bool = True) -> tuple[BlockData, np.ndarray, tuple]:
    """The zeroth order's data for the steps between the levels ``ks`` from its current
    state, the Dirichlet pressures at the levels, and how its Dirichlet end displacements are
    given (see :func:`corrections_block`, also for ``stepped``)."""
    sysm = sim.system
    b = sim.boundary(ks)
    b_mid = 0.5 * (b[:-1] + b[1:])
    eta_ends = pressure_end_displacement(sysm, sim.state0.eta[[0, -1]], b[1:], b_mid, stepped)
    data = coupled_data(
        sysm,
        b_mid,
        eta_ends,
        b_ends=sim.step_offsets(ks, False) if sysm.has_flux_ends else None,
        state_e=sim.state_forcing(False),
    )
    end_eta = ("levels", eta_ends) if sysm.D == 0.0 else ("recurrence", b_mid)
    return data, b, end_eta


@dataclass
class _Pending:
    """A block whose zeroth order is done and whose corrections are still to step."""

    ks: np.ndarray
    ends: np.ndarray
    eta0: np.ndarray
    vel0: np.ndarray
    x0: np.ndarray
    g: np.ndarray | None
    q: np.ndarray | None
    data: BlockData
    mask: np.ndarray | None

    def levels(self, sim: Scheduled, kept: list) -> Iterator[Level]:
        """The kept levels of this block: its zeroth order joined with the corrections."""
        nz = sim.axial.n_cells
        # the coupled columns end with δ, then the consistent ε; the velocities with δ, then ε
        d_col = -1 - int(sim.eps_coupled)
        has_x = sim.delta or sim.eps_coupled
        for i, e, v, x in kept:
            off = v.shape[1] - nz * (int(sim.delta) + int(sim.epsilon))
            with_x = has_x and x is not None and x.shape[1] > 0
            yield Level(
                int(self.ks[i]),
                self.ends[i],
                self.eta0[i],
                self.vel0[:, i],
                e[:, d_col] if sim.delta else None,
                v[:, off : off + nz] if sim.delta else None,
                v[:, -nz:] if sim.epsilon else None,
                None if self.g is None else self.g[i],
                None if self.q is None else self.q[i],
                self.x0[i],
                x[:, d_col] if sim.delta and with_x else None,
                eta10=e[:, -1] if sim.eps_coupled else None,
                x10=x[:, -1] if sim.eps_coupled and with_x else None,
            )
