"""The periodic state of the free-boundary problem by shooting, against stepping (not a test).

The shipped latex tube (``texas-heart-latex-tube.toml``) with ``formulation =
"free-boundary"`` and the ε-correction at the default resolution, started on the
expansion's periodic orbit: periods stepped until the state changes by less than 1e-8 over
one period (per block, relative to its scale: :mod:`pipeline.model.shooting`), by Anderson
acceleration of the one-period map and by plain stepping. Goal (issue 21): at least 10×
fewer stepped periods.

Run: ``python benchmarks/bench_shooting.py [TOL]``.
"""

from __future__ import annotations

import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pipeline.config import config_from_dict  # noqa: E402
from pipeline.model import make_simulation  # noqa: E402
from pipeline.model.shooting import shoot_periodic, step_periods  # noqa: E402


def main(tol: float) -> None:
    d = tomllib.loads((ROOT / "experiments" / "simulations" / "texas-heart-latex-tube.toml").read_text())
    d["model"] = {"formulation": "free-boundary", "corrections": ["epsilon"]}
    d["numerics"]["periodic_tolerance"] = tol
    cfg = config_from_dict(d)
    rows = {}
    for name, solve in (("Anderson on the period map", shoot_periodic), ("plain stepping", step_periods)):
        sim = make_simulation(cfg.problem, cfg.numerics, cfg.options)
        t0 = time.perf_counter()
        rep = solve(sim, tol, max_periods=400)
        rows[name] = rep.periods
        print(
            f"{name:28s}: {rep.periods:4d} periods, residual {rep.residual:.2e} "
            f"({'converged' if rep.converged else 'NOT converged'}), {time.perf_counter() - t0:.1f} s"
        )
    a, b = rows.values()
    print(f"stepped periods, stepping / shooting: {b / a:.1f} (goal >= 10)")


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 1e-8)
