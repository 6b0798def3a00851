"""A Sobol sweep of the latex tube at the solver's speed (not a test).

The shipped latex tube (periodic start, both corrections, two cycles) with two wall
parameters sampled by Sobol (E in [0.8, 1.3] MPa, the wall viscosity in [0, 1000] Pa s) on
the local pool of two workers: the wall time of the whole sweep (points in batches, the
results table, the Sobol indices), the time per point against the time of one point's run
in-process (configuration, periodic start, the two cycles) — the per-point overhead of the
sweep is the difference. Goal (issue 21): 10⁴ points in at most 60 s on two cores.

Run: ``python benchmarks/bench_sobol.py [N]`` (default 10000; the figures per point hold for
any N, the time of 10⁴ points is N's scaled).
"""

from __future__ import annotations

import resource
import statistics
import sys
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pipeline.sweep import load_sweep, run_sweep  # noqa: E402
from pipeline.sweep.tasks import run_point  # noqa: E402

BASE = ROOT / "experiments" / "simulations" / "texas-heart-latex-tube.toml"


def main(n: int) -> None:
    data = tomllib.loads(BASE.read_text())
    one = [run_point(str(BASE), "simulation", {"vessel.young_modulus_pa": 1.0e6 + 1e4 * i}, data) for i in range(6)]
    solve = statistics.median(r["run_time_s"] for r in one[1:])
    with tempfile.TemporaryDirectory() as tmp:
        s = Path(tmp) / "s.toml"
        s.write_text(
            f'[sweep]\nbase = "{BASE}"\n[sweep.sample]\nmethod = "sobol"\nn = {n}\nseed = 1\n'
            '[sweep.sample.ranges]\n"vessel.young_modulus_pa" = [0.8e6, 1.3e6]\n'
            '"vessel.wall_viscosity_pa_s" = [0.0, 1000.0]\n'
        )
        t0 = time.perf_counter()
        c0 = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
        spec = load_sweep(s)
        table = run_sweep(spec, Path(tmp) / "out", None, 2, quiet=True)
        wall = time.perf_counter() - t0
        c1 = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    # the processor time of the parent and of the workers (ended with the pool): on a shared
    # machine the wall time stretches with the others' load, these much less
    parent, workers = ((b.ru_utime + b.ru_stime) - (a.ru_utime + a.ru_stime) for a, b in zip(c0, c1, strict=True))
    ok = int((table["status"] == "ok").sum())
    per = wall * 2 / n
    print(f"{n} Sobol points on 2 workers: {wall:.1f} s wall ({ok} ok), {per * 1e3:.1f} ms of a core per point")
    print(f"one point in-process (config, periodic start, two cycles): {solve * 1e3:.1f} ms")
    print(f"per-point overhead of the sweep: {(per - solve) * 1e3:.1f} ms ({(per - solve) / solve:.2f} of the run)")
    print(f"10^4 points at this rate: {wall / n * 1e4:.0f} s (goal <= 60 s)")
    print(
        f"processor time: parent {parent:.1f} s, workers {workers:.1f} s; on two free cores about "
        f"{max(workers / 2, parent):.0f} s for {n} points"
    )


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 10_000)
