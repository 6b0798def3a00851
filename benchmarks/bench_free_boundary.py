"""The free-boundary formulation (4.17) against the expansion, per cardiac cycle (not a test).

The latex tube of Table 4.1 from rest, p(0, t) = A (1 − cos 2πt)² with A = 2133 Pa (its peak
is the 64 mmHg of section 7) and the outlet the same wave 44.6 ms later (the transit time of
the shipped latex experiment; no mean pressure drop, so no mean flow builds up), two cycles,
δ ≈ 0.08. For each grid: CPU time per cycle (one core) of the free-boundary
formulation with the ε-correction and of the expansion with both corrections, and the error
each reaches in η, Q and the velocity profile at mid-tube against a fine free-boundary
reference with the ε-correction (64 cells × 16 nodes, Δt = 1.25 ms) over the run
(``pipeline.regime.expansion_error``). The goal of the issue: the free-boundary formulation
within 3× of the expansion per cycle.

Run: ``python benchmarks/bench_free_boundary.py``.
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from helpers import fluid, numerics, quiet_start, vessel  # noqa: E402

from pipeline import regime  # noqa: E402
from pipeline.model import FreeBoundary, ModelOptions, Problem, Simulation  # noqa: E402
from pipeline.model.boundary import DelayedWaveform  # noqa: E402

CYCLES = 2
AMPLITUDE_PA = 8532.6 / 4


def run(kind: str, nz: int, nr: int, dt: float):
    pr = Problem(vessel(), fluid(), quiet_start(AMPLITUDE_PA), DelayedWaveform(quiet_start(AMPLITUDE_PA), 0.0446))
    num = replace(numerics(float(CYCLES), nz, nr, dt, out=5e-3), radial_basis="spectral")
    t0 = time.process_time()
    if kind == "free-boundary":
        sim = FreeBoundary(pr, num, ModelOptions(("epsilon",), formulation="free-boundary"))
    else:
        sim = Simulation(pr, num, ModelOptions(("delta", "epsilon")))
    res = sim.run()
    res.radius_m = pr.vessel.radius_m
    return res, (time.process_time() - t0) / CYCLES, getattr(sim, "iterations", None)


def main() -> None:
    ref, _, _ = run("free-boundary", 64, 16, 1.25e-3)
    print(f"latex tube from rest, delta = {regime.amplitude(ref):.3f}, {CYCLES} cycles;")
    print("errors against the free-boundary reference 64 x 16, dt = 1.25 ms (max over the run, mid-tube)")
    print(
        f"{'grid':>14} {'formulation':>14} {'ms/cycle':>9} {'ratio':>6} {'passes':>6} "
        f"{'err eta':>9} {'err Q':>9} {'err v_z(r)':>10}"
    )
    for nz, nr, dt in ((16, 12, 5e-3), (32, 12, 2.5e-3), (64, 14, 1.25e-3)):
        rows = {}
        for kind in ("expansion", "free-boundary"):
            best = None
            for _ in range(3):
                res, cpu, its = run(kind, nz, nr, dt)
                best = cpu if best is None else min(best, cpu)
            rows[kind] = (res, best, its)
        base = rows["expansion"][1]
        for kind, (res, cpu, its) in rows.items():
            errs = [regime.expansion_error(ref, res, q) for q in ("eta", "flow", "profile")]
            passes = f"{np.mean(its):.1f}" if its else "-"
            print(
                f"{f'{nz} x {nr}, {dt * 1e3:g} ms':>14} {kind:>14} {cpu * 1e3:9.1f} {cpu / base:6.1f} {passes:>6} "
                + " ".join(f"{e:9.2e}" for e in errs[:2])
                + f" {errs[2]:10.2e}"
            )


if __name__ == "__main__":
    main()
