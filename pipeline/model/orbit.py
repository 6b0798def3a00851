"""The discrete periodic orbit of the expansion at any level, without time steps.

For periodic forcing every system of the expansion (the zeroth order, the δ-correction and
either ε-correction) has a discrete periodic orbit that :mod:`pipeline.model.periodic` solves
harmonic by harmonic. ``start = "periodic"`` takes its state at level 0 and steps from it;
stepping returns to the orbit to round-off (``tests/test_periodic.py``), so what a run from
the periodic start outputs at level k is the orbit at phase k mod N. :func:`orbit_levels`
gives those levels directly from the harmonics (an inverse real FFT per system), at the cost
of the periodic solves alone: what a sweep needs of a point (its probes over the last cycle),
not a run's output (that is still stepped: its periodicity, mass balance and fields are
measured on the steps).

The chain is that of :meth:`Simulation.start_periodic
<pipeline.model.simulation.Simulation.start_periodic>`: the zeroth order from its forcing,
its orbit over one period gives the corrections' data
(:func:`~pipeline.model.schedules.corrections_block`), their orbits follow the same way.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .errors import SimulationError
from .observe import LevelStack, observe_probe_rows
from .periodic import Orbit, periodic_heat_state, periodic_states
from .periodic import batch_key as periodic_batch_key
from .schedules import corrections_block, zeroth_block

__all__ = ["orbit_levels", "orbit_levels_many", "orbit_probe_rows", "batch_key"]


def orbit_levels(sim, ks) -> LevelStack:
    """The solution of every system on the periodic orbit at the levels ``ks``.

    Parameters
    ----------
    sim : Simulation
        The expansion, second-order scheme, periodic forcing (as ``start = "periodic"``
        asks), at rest (its states are not used or changed).
    ks : array_like of int
        Step indices (any, beyond one period too: the phase k mod N is taken).

    Returns
    -------
    LevelStack
        The levels ``ks`` (``k`` the indices themselves, the Dirichlet pressures at t = k Δt).
    """
    return orbit_levels_many([sim], ks)[0]


def batch_key(sim) -> tuple:
    """What simulations whose orbits :func:`orbit_levels_many` solves together share: the
    operator's :func:`~pipeline.model.periodic.batch_key`, the period's steps and which
    corrections they carry, with their options."""
    o = sim.options
    return (
        periodic_batch_key(sim.system),
        sim.period_steps(),
        sim.delta,
        sim.epsilon,
        sim.eps_coupled,
        o.delta_boundary,
        o.pressure_law,
        o.epsilon_boundary,
    )


def orbit_levels_many(sims, ks) -> list[LevelStack]:
    """:func:`orbit_levels` of several simulations sharing :func:`batch_key` (a sweep's
    points on one grid), each system's periodic solve done for all of them at once
    (:func:`~pipeline.model.periodic.periodic_states`); the corrections' data are still
    taken point by point from each zeroth-order orbit.

    Returns
    -------
    list of LevelStack, one per simulation, in order.
    """
    sims = list(sims)
    first = sims[0]
    if first.options.formulation != "expansion":
        raise SimulationError("the periodic orbit without steps is the expansion's")
    key = batch_key(first)
    if any(batch_key(s) != key for s in sims[1:]):
        raise ValueError("orbits solved together need one grid, time step, period and set of corrections")
    n_period = first.period_steps()
    ks = np.asarray(ks, dtype=int)
    one = np.arange(n_period + 1)
    systems = [s.system for s in sims]
    with np.errstate(all="ignore"):  # a non-finite orbit is reported below
        zb = [zeroth_block(s, one, stepped=False) for s in sims]
        zeroth = _solve(systems, [d for d, _, _ in zb], [e for _, _, e in zb])
        n = len(sims)
        delta: list[Orbit | None] = [None] * n
        eps: list[Orbit | None] = [None] * n
        gq: list[tuple] = [(None, None)] * n
        if first.delta or first.epsilon:
            cds = [
                corrections_block(s, one, b, z.closed(), stepped=False)
                for s, (_, b, _), z in zip(sims, zb, zeroth, strict=True)
            ]
            gq = [(cd.g, cd.q) for cd in cds]
            if cds[0].delta is not None:
                delta = list(_solve(systems, [cd.delta for cd in cds], [cd.end_eta_delta for cd in cds]))
            if cds[0].epsilon is not None:
                eps = list(_solve(systems, [cd.epsilon for cd in cds], [cd.end_eta_epsilon for cd in cds]))
            elif first.epsilon:
                heat = np.concatenate([cd.data.heat for cd in cds], axis=-1)
                o = periodic_heat_state(first.system, heat, orbit=True)
                nz = first.axial.n_cells
                eps = [Orbit(None, o.vel[:, :, j * nz : (j + 1) * nz], None, o.finite) for j in range(n)]
    ph = ks % n_period

    def at(a: np.ndarray | None, axis: int = 0) -> np.ndarray | None:
        return None if a is None else np.take(a, ph, axis=axis)

    out = []
    for sim, z, d, e, (g, q) in zip(sims, zeroth, delta, eps, gq, strict=True):
        for o in (z, d, e):
            if o is not None and not o.finite:
                raise SimulationError(
                    "the periodic state is not finite (the forcing is too large for the model); "
                    "check the end conditions' values"
                )
        assert z.eta is not None
        out.append(
            LevelStack(
                ks,
                sim.boundary(ks),
                z.eta[ph],
                z.vel[:, ph],
                None if d is None else at(d.eta),
                None if d is None else d.vel[:, ph],
                None if e is None else e.vel[:, ph],
                at(g),
                at(q),
                at(z.ends),
                None if d is None else at(d.ends),
                eta10=None if e is None else at(e.eta),
                x10=None if e is None else at(e.ends),
            )
        )
    return out


def _solve(systems, datas, end_etas) -> list[Orbit]:
    """The orbits of one system of every simulation (their data stacked as columns)."""
    kind = end_etas[0][0]
    assert all(k == kind for k, _ in end_etas)
    # the heat-only load the δ data carry beside them (the paper's ε) is solved on its own
    datas = [d if d.heat is None else dataclasses.replace(d, heat=None) for d in datas]
    data = datas[0].stacked_with(*datas[1:])
    values = np.stack([v for _, v in end_etas], axis=-1)
    sols = periodic_states(systems, data, (kind, values), orbit=True)
    return [s.orbit for s in sols]  # type: ignore[misc]


def orbit_probe_rows(sim, ks) -> np.ndarray:
    """The probe rows (columns ``sim.probe_columns``) of the periodic orbit at the levels
    ``ks`` (L, n_columns): :func:`orbit_levels` observed as a run observes its levels."""
    rows, _, _ = observe_probe_rows(sim, orbit_levels(sim, ks))
    return rows
