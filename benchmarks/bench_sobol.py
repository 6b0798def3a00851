"""A Sobol sweep of the latex tube at the solver's speed (not a test).

The shipped latex tube (periodic start, both corrections, two cycles) with two wall
parameters sampled by Sobol (E in [0.8, 1.3] MPa, the wall viscosity in [0, 1000] Pa s) on
the local pool of two workers: the wall time of the whole sweep (points in batches, the
results table, the Sobol indices) and the processor time of the parent and the workers (on
a shared machine the wall time stretches with the others' load); beside it, a batch of 256
points in-process, split into the orbits' solve and the rest (the per-point overhead).
Goal (issue 21): 10⁴ points in at most 60 s on two cores.

Run: ``python benchmarks/bench_sobol.py [N]`` (default 10000; the figures per point hold for
any N, the time of 10⁴ points is N's scaled).
"""

from __future__ import annotations

import os
import resource
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pipeline.sweep import load_sweep, run_sweep  # noqa: E402
from pipeline.sweep.tasks import run_batch  # noqa: E402

BASE = ROOT / "experiments" / "simulations" / "texas-heart-latex-tube.toml"


def in_process(points: list[dict[str, float]]) -> tuple[float, float]:
    """Processor time per point of ``run_batch`` in this process (warm), and the part of it
    spent in the orbits' solve (``orbit_levels_many``: the periodic solves and the
    corrections' data); the rest is configuration, set-up, observation and metrics."""
    import pipeline.model.orbit as orbit

    solve = orbit.orbit_levels_many
    spent = [0.0]

    def timed(*a, **k):
        t = time.process_time()
        try:
            return solve(*a, **k)
        finally:
            spent[0] += time.process_time() - t

    run_batch(str(BASE), "simulation", points[:8])
    orbit.orbit_levels_many = timed
    try:
        spent[0] = 0.0
        t0 = time.process_time()
        run_batch(str(BASE), "simulation", points)
        whole = time.process_time() - t0
    finally:
        orbit.orbit_levels_many = solve
    return whole / len(points), spent[0] / len(points)


def main(n: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        s = Path(tmp) / "s.toml"
        s.write_text(
            f'[sweep]\nbase = "{BASE}"\n[sweep.sample]\nmethod = "sobol"\nn = {n}\nseed = 1\n'
            '[sweep.sample.ranges]\n"vessel.young_modulus_pa" = [0.8e6, 1.3e6]\n'
            '"vessel.wall_viscosity_pa_s" = [0.0, 1000.0]\n'
        )
        spec = load_sweep(s)
        per, solve = in_process(list(spec.points[:256]))
        t0 = time.perf_counter()
        c0 = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
        table = run_sweep(spec, Path(tmp) / "out", None, 2, quiet=True)
        wall = time.perf_counter() - t0
        c1 = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    # the processor time of the parent and of the workers (ended with the pool): on a shared
    # machine the wall time stretches with the others' load, these much less
    parent, workers = ((b.ru_utime + b.ru_stime) - (a.ru_utime + a.ru_stime) for a, b in zip(c0, c1, strict=True))
    ok = int((table["status"] == "ok").sum())
    load = os.getloadavg()[0]
    print(f"{n} Sobol points on 2 workers: {wall:.1f} s wall ({ok} ok), load average {load:.1f}")
    print(
        f"processor time: parent {parent:.1f} s, workers {workers:.1f} s = {(parent + workers) / n * 1e3:.1f} ms "
        "per point"
    )
    print(
        f"in-process batch of 256 (warm): {per * 1e3:.1f} ms per point, of which the orbits' solve "
        f"{solve * 1e3:.1f} ms and the rest (config, set-up, observation, metrics) {(per - solve) * 1e3:.1f} ms"
    )
    print(
        f"10^4 points on two free cores, from the processor time: about {(parent + workers) / 2 / n * 1e4:.0f} s "
        f"(goal <= 60 s); from the wall time at this load: {wall / n * 1e4:.0f} s"
    )


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 10_000)
