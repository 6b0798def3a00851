"""The periodic state of the free-boundary problem by Newton–Anderson shooting on the
one-period map (:mod:`pipeline.model.shooting`): the state it returns changes by less than
the tolerance over a period stepped from it, plain stepping contracts towards it (the
comparison of costs is benchmarks/bench_shooting.py's), and ``start = "periodic"`` uses it and reports it."""

import tomllib
from pathlib import Path

import numpy as np
import pytest
from helpers import assert_identical

from pipeline.config import config_from_dict
from pipeline.model import ParameterError, make_simulation
from pipeline.model.shooting import _matrix_power, shoot_periodic, step_periods

ROOT = Path(__file__).resolve().parent.parent


def _coarse_latex(corrections, start="rest", tol=1e-8, duration_s=4.0):
    d = tomllib.loads((ROOT / "experiments" / "simulations" / "texas-heart-latex-tube.toml").read_text())
    d["model"] = {"formulation": "free-boundary", "corrections": corrections}
    d["numerics"].update(
        periodic_tolerance=tol, axial_elements=8, radial_nodes=8, time_step_s=0.01, start=start, duration_s=duration_s
    )
    cfg = config_from_dict(d)
    sim = make_simulation(cfg.problem, cfg.numerics, cfg.options)
    if start == "rest":
        sim.start_on_expansion_orbit()
    return sim


def _state(sim) -> np.ndarray:
    parts = [sim.state0.eta / np.abs(sim.state0.eta).max(), sim.state0.vel.ravel() / np.abs(sim.state0.vel).max()]
    if sim.epsilon:
        parts.append(sim.v10.ravel() / np.abs(sim.v10).max())
    return np.concatenate(parts)


def test_shooting_reaches_the_state_plain_stepping_contracts_to():
    tol = 1e-8
    sim = _coarse_latex(["epsilon"])
    shot = shoot_periodic(sim, tol)
    assert shot.converged and shot.residual < tol and shot.periods == len(shot.history)
    assert shot.jacobian_steps > 0 and shot.cost_periods > shot.periods
    shot_state = _state(sim)
    # independent check: one more period stepped from the state returned
    check = step_periods(sim, tol, max_periods=1)
    assert check.history[0] < tol
    # plain stepping from the same start contracts towards the shot state (its distance's
    # ratio a period 0.883 falling to 0.837 over periods 5 to 10): were its limit another
    # state, the ratio would rise towards 1 as the distance nears theirs. The whole stepped
    # run to 1e-8 (83 periods; the states 5.6e-8 apart on the default grid) and the periods'
    # ratio (9.46 shot against 83 stepped) are benchmarks/bench_shooting.py's.
    ref = _coarse_latex(["epsilon"])
    dist = []
    for _ in range(10):
        step_periods(ref, tol, max_periods=1)
        dist.append(float(np.max(np.abs(_state(ref) - shot_state))))
    ratios = [b / a for a, b in zip(dist[3:-1], dist[4:], strict=True)]
    assert max(ratios) < 0.9 and ratios[-1] <= ratios[0], (dist, ratios)


def test_shooting_without_the_epsilon_correction_is_confirmed_by_a_period_stepped():
    tol = 1e-8
    sim = _coarse_latex([])
    shot = shoot_periodic(sim, tol)
    assert shot.converged and shot.periods <= 12
    assert step_periods(sim, tol, max_periods=1).history[0] < tol


def test_periodic_start_of_the_free_boundary_shoots_and_reports_it():
    tol = 1e-8
    sim = _coarse_latex(["epsilon"], start="periodic", tol=tol)
    assert sim.shooting is not None and sim.shooting.converged
    res = sim.run()
    shot = res.periodicity["shooting"]
    assert shot["method"] == "newton-anderson" and shot["residual"] < tol and shot["tolerance"] == tol
    assert shot["periods"] == len(shot["history"]) and shot["cost_periods"] > shot["periods"]
    # the run steps on from it and meets the tolerance on its probes in the two cycles it needs
    assert res.periodicity["met"] and res.periodicity["cycles"] == pytest.approx(2.0)
    assert res.periodicity["change"]["max"] < tol


def test_an_unknown_shooting_method_is_one_clear_error():
    with pytest.raises(ParameterError, match="newton-anderson"):
        shoot_periodic(None, 1e-8, method="dense")


def test_the_matrix_power_is_the_repeated_product():
    # the linearisation's A^N by squaring, without products by the identity or a square past
    # the last bit: equal to the N-fold product to round-off, the identity for N = 0
    a = np.random.default_rng(3).standard_normal((6, 6)) / 3.0
    prod = np.eye(6)
    for n in range(40):
        assert np.allclose(_matrix_power(a, n), prod, rtol=1e-12, atol=1e-14 * np.abs(prod).max())
        prod = prod @ a
    assert np.array_equal(_matrix_power(a, 1), a)


@pytest.mark.parametrize("corrections", [[], ["epsilon"], ["epsilon-paper"]])
def test_the_runs_first_period_replays_the_shootings_last_as_stepping_it_again_would(corrections):
    # the periodic start keeps the levels of the period the shooting stepped last from the
    # state it returns, and the run's first period restores them instead of stepping them
    # again: the same steps from the same level and memory, so every output of the run is the
    # stepped one's exactly ((4.26)'s v_z¹ is set to its periodic state after that period:
    # nothing to replay). The twin that steps it again is a copy of the same simulation with
    # its kept levels dropped (a second shooting would reach the same state and memory; the
    # shooting that keeps none, beyond shooting.REPLAY_BYTES, is the network's test's:
    # tests/test_network_free_boundary.py, the same shooting module)
    import copy

    # a shooting of two or three periods (the first period's levels are not replayed), a run
    # of the replayed period and half a stepped one
    replayed = _coarse_latex(corrections, start="periodic", tol=1e-4, duration_s=1.5)
    assert replayed.shooting is not None and replayed.shooting.periods >= 2
    kept = len(replayed._replay or [])
    assert kept == (0 if corrections == ["epsilon-paper"] else replayed.shooting.steps_per_period)
    if not kept:
        return
    stepped = copy.deepcopy(replayed)
    stepped._replay = None
    assert_identical(replayed.run(), stepped.run())
