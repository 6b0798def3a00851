"""The periodic start (pipeline.model.periodic): the frequency-domain state is the fixed point
of one time-stepped period of the scheme, for every system and every kind of end."""

import numpy as np
import pytest
from helpers import fluid, quiet_start, sine, vessel
from test_ends import _flow_windkessel

from pipeline.model import FourierPressure, ModelOptions, Numerics, ParameterError, Problem, Simulation

CORRECTIONS = [(), ("delta",), ("delta", "epsilon"), ("delta", "epsilon-paper")]


def _problems():
    return {
        "pressure-elastic": Problem(vessel(), fluid(), sine(4000.0), quiet_start(2000.0)),
        "pressure-viscoelastic": Problem(vessel(wall_viscosity_pa_s=1e3), fluid(), sine(4000.0), quiet_start(2000.0)),
        "flow-windkessel-elastic": _flow_windkessel(),
        "flow-windkessel-viscoelastic": _flow_windkessel(wall=1e3),
    }


def _rel(a, b):
    scale = float(np.abs(b).max())
    return float(np.abs(a - b).max()) / (scale if scale > 0 else 1.0)


@pytest.mark.parametrize("corrections", CORRECTIONS)
@pytest.mark.parametrize("name", list(_problems()))
def test_periodic_state_is_a_fixed_point_of_one_period(name, corrections):
    pr = _problems()[name]
    # 100 steps per period (even: the Nyquist harmonic is present), and 101 (odd)
    for dt in (1e-2, 1.0 / 101):
        num = Numerics(2.0 if dt == 1e-2 else 1.0, 16, 17, dt, dt, 1.0, 0.0, start="periodic")
        sim = Simulation(pr, num, ModelOptions(corrections))
        start = sim.state0.copy(), sim.state1.copy(), sim.v10.copy(), sim.state10.copy()
        list(sim.advance(round(1.0 / dt)))
        # the elastic wall's Nyquist mode makes the fixed-point problem ill-conditioned
        # (cond(I - Phi) ~ 3e7 on this grid): round-off there is ~1e-10 relative
        assert _rel(sim.state0.eta, start[0].eta) < 1e-9, name
        assert _rel(sim.state0.vel, start[0].vel) < 1e-12
        assert _rel(sim.state0.ends, start[0].ends) < 1e-9
        if "delta" in corrections:
            assert np.abs(start[1].eta).max() > 0
            assert _rel(sim.state1.eta, start[1].eta) < 1e-9
            assert _rel(sim.state1.vel, start[1].vel) < 1e-9
        if "epsilon-paper" in corrections:
            assert np.abs(start[2]).max() > 0
            assert _rel(sim.v10, start[2]) < 1e-12
        if "epsilon" in corrections:  # the consistent one: a coupled system like the delta-correction's
            assert np.abs(start[3].eta).max() > 0
            assert _rel(sim.state10.eta, start[3].eta) < 1e-9
            assert _rel(sim.state10.vel, start[3].vel) < 1e-9
            assert _rel(sim.state10.ends, start[3].ends) < 1e-9


@pytest.mark.parametrize("name", list(_problems()))
def test_cycle_to_cycle_change_after_one_cycle_is_below_1e_8(name):
    pr = _problems()[name]
    res = Simulation(pr, Numerics(2.0, 16, 17, 5e-3, 5e-3, 1.0, 1.0, start="periodic"), ModelOptions()).run()
    assert res.periodicity["change"]["max"] < 1e-8, res.periodicity


def test_periodic_tolerance_stops_at_the_first_periodic_cycle_and_warns_when_not_met():
    pr = Problem(vessel(), fluid(viscosity_pa_s=3.5e-2), sine(4000.0), sine(2000.0))
    num = Numerics(60.0, 16, 17, 1e-2, 1e-2, 0.25, 0.0, periodic_tolerance=1e-4)
    res = Simulation(pr, num, ModelOptions(())).run()
    per = res.periodicity
    assert per["met"] and per["change"]["max"] < 1e-4
    assert 2 <= per["cycles"] < 60 and res.time_s[-1] == pytest.approx(per["cycles"])
    assert not res.warnings
    # the fields are those of the last cycle
    assert res.field_time_s[0] == pytest.approx(res.time_s[-1] - 1.0) and res.field_time_s[-1] == res.time_s[-1]
    short = Simulation(pr, Numerics(3.0, 16, 17, 1e-2, 1e-2, 0.25, 0.0, periodic_tolerance=1e-8), ModelOptions(()))
    res = short.run()
    assert res.periodicity["met"] is False and res.time_s[-1] == pytest.approx(3.0)
    assert "periodic_tolerance 1e-08 not met" in res.warnings[0]


@pytest.mark.parametrize(
    "problem,options,match",
    [
        (Problem(vessel(), fluid(), sine(1.0), sine(1.0)), ModelOptions((), "douglas-rachford"), "second-order"),
        (Problem(vessel(), fluid(viscosity_pa_s=0.0), sine(1.0), sine(1.0)), ModelOptions(()), "viscous"),
        (Problem(vessel(), fluid(), sine(1.0, 1.0), sine(1.0, 0.3)), ModelOptions(()), "periodic forcing"),
    ],
)
def test_periodic_start_is_refused_where_it_is_undefined(problem, options, match):
    with pytest.raises(ParameterError, match=match):
        Simulation(problem, Numerics(10.0, 8, 9, 1e-2, 1e-2, 1.0, 0.0, start="periodic"), options)


def test_a_period_that_is_not_a_whole_number_of_steps_is_refused():
    pr = Problem(vessel(), fluid(), FourierPressure(1.3, 0.0, (1.0,)), sine(1.0, 1.3))
    with pytest.raises(ParameterError, match="period"):
        Simulation(pr, Numerics(10.0, 8, 9, 1e-2, 1e-2, 1.0, 0.0, start="periodic"), ModelOptions(()))


@pytest.mark.parametrize("corrections", CORRECTIONS)
@pytest.mark.parametrize("name", list(_problems()))
def test_orbit_without_steps_is_the_stepped_run_from_the_periodic_start(name, corrections):
    """pipeline.model.orbit: the probes of every level of a run from the periodic start (two
    periods, 100 and 101 steps each), from the orbit's harmonics alone, equal the stepped
    run's to round-off (the stepped run drifts from the orbit by its own round-off)."""
    from pipeline.model.orbit import orbit_probe_rows

    pr = _problems()[name]
    for dt in (1e-2, 1.0 / 101):
        num = Numerics(2.0, 16, 17, dt, dt, 1.0, 0.0, start="periodic")
        res = Simulation(pr, num, ModelOptions(corrections)).run()
        at_rest = Simulation(pr, Numerics(2.0, 16, 17, dt, dt, 1.0, 0.0), ModelOptions(corrections))
        rows = orbit_probe_rows(at_rest, np.round(res.time_s / dt).astype(int))
        for i, col in enumerate(at_rest.probe_columns):
            # 1e-9 of the column's size, and of the displacement's or the flow's for a
            # correction's own (small) part
            family = {"eta": "eta_mid_m", "flo": "flow_mid_m3_s"}.get(col[:3], col)
            scale = max(float(np.abs(res.probes[family]).max()), float(np.abs(res.probes[col]).max()))
            assert np.abs(rows[:, i] - res.probes[col]).max() <= 1e-9 * scale, (name, corrections, col)
    split = Simulation(pr, Numerics(2.0, 16, 17, 1e-2, 1e-2, 1.0, 0.0), ModelOptions(scheme="douglas-rachford"))
    with pytest.raises(ParameterError, match="second-order"):
        orbit_probe_rows(split, [0])


@pytest.mark.parametrize("corrections", CORRECTIONS)
@pytest.mark.parametrize("name", list(_problems()))
def test_orbits_solved_together_are_each_orbit_solved_alone(name, corrections):
    """pipeline.model.orbit.orbit_levels_many (a sweep's points on one grid, their walls
    different): every level of every system of each simulation equals its own orbit_levels
    exactly (each harmonic's arithmetic is the same, whatever is stacked beside it); the
    Nyquist harmonic of an elastic wall included (100 steps per period)."""
    import dataclasses

    from pipeline.model.orbit import orbit_levels, orbit_levels_many

    pr = _problems()[name]
    scale = (1.0, 0.8, 1.3) if pr.vessel.wall_viscosity_pa_s == 0 else (1.0, 0.5, 2.0)
    key = "young_modulus_pa" if pr.vessel.wall_viscosity_pa_s == 0 else "wall_viscosity_pa_s"
    sims = [
        Simulation(
            dataclasses.replace(pr, vessel=dataclasses.replace(pr.vessel, **{key: getattr(pr.vessel, key) * s})),
            Numerics(2.0, 16, 17, 1e-2, 1e-2, 1.0, 0.0),
            ModelOptions(corrections),
        )
        for s in scale
    ]
    ks = np.arange(100, 201, 3)
    together = orbit_levels_many(sims, ks)
    for sim, lv in zip(sims, together, strict=True):
        alone = orbit_levels(sim, ks)
        for field in ("eta0", "vel0", "eta1", "vel1", "v10", "g", "q", "x0", "x1", "eta10", "x10"):
            a, b = getattr(lv, field), getattr(alone, field)
            assert (a is None) == (b is None), field
            if a is not None:
                assert np.array_equal(a, b), (name, corrections, field)
    assert not np.array_equal(together[0].eta0, together[1].eta0)  # the walls differ
    mixed = Simulation(pr, Numerics(2.0, 16, 17, 1.0 / 101, 1.0 / 101, 1.0, 0.0), ModelOptions(corrections))
    with pytest.raises(ValueError, match="one grid"):
        orbit_levels_many([sims[0], mixed], ks)
