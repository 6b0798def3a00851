"""The periodic state of the free-boundary problem by Anderson acceleration of the one-period
map: the state it returns changes by less than the tolerance over a period stepped from it,
and it costs fewer stepped periods than stepping."""

import tomllib
from pathlib import Path

from pipeline.config import config_from_dict
from pipeline.model import make_simulation
from pipeline.model.shooting import shoot_periodic, step_periods

ROOT = Path(__file__).resolve().parent.parent


def _coarse_latex_free_boundary():
    d = tomllib.loads((ROOT / "experiments" / "simulations" / "texas-heart-latex-tube.toml").read_text())
    d["model"] = {"formulation": "free-boundary", "corrections": ["epsilon"]}
    d["numerics"].update(periodic_tolerance=1e-8, axial_elements=8, radial_nodes=8, time_step_s=0.01)
    cfg = config_from_dict(d)
    return make_simulation(cfg.problem, cfg.numerics, cfg.options)


def test_shooting_finds_the_periodic_state_in_fewer_periods_than_stepping():
    tol = 1e-8
    sim = _coarse_latex_free_boundary()
    shot = shoot_periodic(sim, tol)
    assert shot.converged and shot.residual < tol and shot.periods == len(shot.history)
    # independent check: one more period stepped from the state returned
    check = step_periods(sim, tol, max_periods=1)
    assert check.history[0] < tol
    plain = step_periods(_coarse_latex_free_boundary(), tol)
    assert plain.converged
    assert shot.periods * 2 <= plain.periods, (shot.periods, plain.periods)  # measured: 35 against 94
