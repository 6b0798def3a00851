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

import numpy as np

from .errors import SimulationError
from .observe import LevelStack, observe_probe_rows
from .periodic import Orbit, periodic_heat_state, periodic_state
from .schedules import corrections_block, zeroth_block

__all__ = ["orbit_levels", "orbit_probe_rows"]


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
    if sim.options.formulation != "expansion":
        raise SimulationError("the periodic orbit without steps is the expansion's")
    n_period = sim.period_steps()
    ks = np.asarray(ks, dtype=int)
    one = np.arange(n_period + 1)
    with np.errstate(all="ignore"):  # a non-finite orbit is reported below
        data, b_one, end_eta = zeroth_block(sim, one)
        zeroth = periodic_state(sim.system, data, end_eta, orbit=True).orbit
        assert zeroth is not None
        delta: Orbit | None = None
        eps: Orbit | None = None
        g = q = None
        if sim.delta or sim.epsilon:
            cd = corrections_block(sim, one, b_one, zeroth.closed())
            g, q = cd.g, cd.q
            if cd.delta is not None:
                delta = periodic_state(sim.system, cd.delta, cd.end_eta_delta, orbit=True).orbit
            if cd.epsilon is not None:
                eps = periodic_state(sim.system, cd.epsilon, cd.end_eta_epsilon, orbit=True).orbit
            elif sim.epsilon:
                assert cd.data.heat is not None
                eps = periodic_heat_state(sim.system, cd.data.heat, orbit=True)
    for o in (zeroth, delta, eps):
        if o is not None and not all(a is None or np.all(np.isfinite(a)) for a in (o.eta, o.vel, o.ends)):
            raise SimulationError(
                "the periodic state is not finite (the forcing is too large for the model); "
                "check the end conditions' values"
            )
    ph = ks % n_period

    def at(a: np.ndarray | None, axis: int = 0) -> np.ndarray | None:
        return None if a is None else np.take(a, ph, axis=axis)

    assert zeroth.eta is not None
    return LevelStack(
        ks,
        sim.boundary(ks),
        zeroth.eta[ph],
        zeroth.vel[:, ph],
        None if delta is None else at(delta.eta),
        None if delta is None else delta.vel[:, ph],
        None if eps is None else eps.vel[:, ph],
        at(g),
        at(q),
        at(zeroth.ends),
        None if delta is None else at(delta.ends),
        eta10=None if eps is None else at(eps.eta),
        x10=None if eps is None else at(eps.ends),
    )


def orbit_probe_rows(sim, ks) -> np.ndarray:
    """The probe rows (columns ``sim.probe_columns``) of the periodic orbit at the levels
    ``ks`` (L, n_columns): :func:`orbit_levels` observed as a run observes its levels."""
    rows, _, _ = observe_probe_rows(sim, orbit_levels(sim, ks))
    return rows
