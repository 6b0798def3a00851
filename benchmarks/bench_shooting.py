"""The periodic state of the free-boundary problem by shooting, against stepping (not a test).

The shipped latex tube (``texas-heart-latex-tube.toml``) with ``formulation =
"free-boundary"`` at the default resolution, with the consistent ε-correction, with (4.26)
("epsilon-paper", the issue's case when it was filed) and without, started on the expansion's
periodic orbit: periods stepped until the state changes by less than 1e-8 over one period
(per block, relative to its magnitude over the first period: :mod:`pipeline.model.shooting`),
by Newton–Anderson shooting (its cost: the periods stepped plus the linearisation's single
steps as a fraction of a period) and by plain stepping, and how far apart the two states are
(tests/test_shooting.py checks only the contraction towards the shot state). Goal (issue 21): at least 10× fewer
stepped periods.

Run: ``python benchmarks/bench_shooting.py [TOL]``.
"""

from __future__ import annotations

import sys
import time
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pipeline.config import config_from_dict  # noqa: E402
from pipeline.model import make_simulation  # noqa: E402
from pipeline.model.shooting import SEGMENTS, shoot_periodic, step_periods  # noqa: E402


def on_expansion_orbit(corrections: list[str], tol: float):
    d = tomllib.loads((ROOT / "experiments" / "simulations" / "texas-heart-latex-tube.toml").read_text())
    d["model"] = {"formulation": "free-boundary", "corrections": corrections}
    d["numerics"].update(periodic_tolerance=tol, start="rest")
    cfg = config_from_dict(d)
    sim = make_simulation(cfg.problem, cfg.numerics, cfg.options)
    sim.start_on_expansion_orbit()
    return sim


def state_vector(sim) -> np.ndarray:
    """η, v_z (and v_z¹ with an ε-correction), each scaled by its largest absolute value."""
    parts = [sim.state0.eta / np.abs(sim.state0.eta).max(), sim.state0.vel.ravel() / np.abs(sim.state0.vel).max()]
    if sim.epsilon:
        parts.append(sim.v10.ravel() / np.abs(sim.v10).max())
    return np.concatenate(parts)


def main(tol: float) -> None:
    for corrections in (["epsilon"], ["epsilon-paper"], []):
        print(f"latex tube, free boundary, corrections = {corrections}, tolerance {tol:g} per period")
        cost, states = {}, {}
        def shoot(sim, tol, max_periods):  # as a single vessel's periodic start shoots
            return shoot_periodic(sim, tol, max_periods, segments=SEGMENTS)

        for name, solve in (("Newton-Anderson shooting", shoot), ("plain stepping", step_periods)):
            sim = on_expansion_orbit(corrections, tol)
            t0 = time.perf_counter()
            rep = solve(sim, tol, max_periods=400)
            spent = time.perf_counter() - t0
            check = step_periods(sim, tol, max_periods=1).residual  # one more period from the state returned
            cost[name] = rep.cost_periods
            states[name] = state_vector(sim)
            print(
                f"  {name:26s}: {rep.periods:4d} periods + {rep.jacobian_steps:4d} steps of the linearisation "
                f"= {rep.cost_periods:6.2f} periods; residual {rep.residual:.2e} "
                f"({'converged' if rep.converged else 'NOT converged'}), a period stepped from it {check:.2e}; "
                f"{spent:.1f} s"
            )
        a, b = cost.values()
        print(f"  stepped periods, stepping / shooting: {b / a:.1f} (goal >= 10)")
        x, y = states.values()
        diff = np.max(np.abs(x - y))
        print(f"  states, shooting against stepping: largest difference {diff:.2e} (each block scaled)")


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 1e-8)
