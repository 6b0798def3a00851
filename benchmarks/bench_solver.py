"""Speed against accuracy of the solver, and the memory of a long run (not a test).

1. The latex tube of Table 4.1 driven by a 1 Hz pressure (4 kPa sin at the inlet, 2 kPa at
   the outlet), started from the exact periodic state and run for ten cycles: CPU time per
   cardiac cycle (one core) against the error in eta at mid-tube over the last cycle,
   relative to its amplitude; zeroth order, and with both corrections.
2. Peak memory of the shipped latex-tube simulation run for 120 s at default numerics (in a
   fresh process, so the figure is that run's own).
3. End conditions: a flow inlet and a Windkessel outlet (the end nodes join the pressure
   system, the capacitor pressure steps with it) against pressure ends, same grid, time per
   cycle; the goal is at most 10 % more.

Run: ``python benchmarks/bench_solver.py`` (``make bench``).
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from helpers import exact_for, fluid, sine, start_from_exact, vessel  # noqa: E402

from pipeline.model import ModelOptions, Numerics, Problem, Simulation  # noqa: E402

CYCLES = 10


def one(nz: int, nr: int, steps_per_cycle: int, corrections=(), out_every: int = 1):
    pr = Problem(vessel(), fluid(), sine(4000.0), sine(2000.0))
    ex = exact_for(pr)
    dt = 1.0 / steps_per_cycle
    num = Numerics(float(CYCLES), nz, nr, dt, dt * out_every, float(CYCLES), float(CYCLES))
    sim = Simulation(pr, num, ModelOptions(tuple(corrections)))
    start_from_exact(sim, ex)
    t0 = time.process_time()
    res = sim.run()
    cpu = time.process_time() - t0
    sel = res.time_s >= CYCLES - 1 - 1e-9
    e = ex.at(0.17, res.time_s[sel])["eta_m"]
    err = np.abs(res.probes["eta00_mid_m"][sel] - e).max() / np.abs(e).max()
    return cpu / CYCLES, err


def speed_table() -> None:
    print("latex tube, 1 Hz; CPU time per cardiac cycle vs relative error of eta at mid-tube")
    print(
        f"{'axial':>6} {'radial':>6} {'steps/cycle':>11} {'ms/cycle (0th)':>15} {'error (0th)':>12}"
        f" {'ms/cycle (+delta+eps)':>22} {'added/zeroth':>12}"
    )
    # output: 50 probe rows per cycle (every 20 ms), enough to measure the error of eta
    for nz, nr, spc in [
        (8, 9, 50),
        (8, 17, 100),
        (8, 25, 125),
        (8, 33, 125),
        (16, 33, 200),
        (16, 33, 400),
        (32, 65, 800),
    ]:
        # best of three: the figures are CPU times of a few milliseconds
        t0, e0 = min(one(nz, nr, spc, out_every=max(1, spc // 50)) for _ in range(3))
        t1, _ = min(one(nz, nr, spc, ("delta", "epsilon"), out_every=max(1, spc // 50)) for _ in range(3))
        print(f"{nz:6d} {nr:6d} {spc:11d} {1e3 * t0:15.2f} {e0:12.2e} {1e3 * t1:22.2f} {(t1 - t0) / t0:12.2f}")


def step_cost_scaling() -> None:
    """Time per step against the number of unknowns: the cost must grow linearly."""
    print("cost of one step (no output) against axial x radial unknowns")
    pr = Problem(vessel(), fluid(), sine(4000.0), sine(2000.0))
    for corrections in ((), ("delta", "epsilon")):
        print(f" corrections: {list(corrections)}")
        for nz, nr in [(64, 33), (128, 65), (256, 129), (512, 257)]:
            num = Numerics(0.256, nz, nr, 1e-3, 0.256, 0.256, 0.256)
            sim = Simulation(pr, num, ModelOptions(corrections))
            t0 = time.process_time()
            for _ in sim.advance(256):
                pass
            us = 1e6 * (time.process_time() - t0) / 256
            print(
                f"  {nz:4d} x {nr:4d} = {nz * (nr - 1):7d} unknowns: {us:8.1f} us/step,"
                f" {1e3 * us / (nz * (nr - 1)):.1f} ns/unknown"
            )


def end_condition_cost() -> None:
    """Time per cycle with flow inlet + Windkessel outlet against pressure ends."""
    from test_ends import _flow_windkessel

    print("end conditions: CPU time per cycle, flow inlet + Windkessel outlet against pressure ends")
    head = ("axial", 6), ("radial", 6), ("steps/cycle", 11), ("corrections", 14), ("pressure", 9), ("flow+WK", 9)
    print(" ".join(f"{h:>{w}}" for h, w in head) + f" {'ratio':>6}")
    flux = _flow_windkessel()
    press = Problem(flux.vessel, flux.fluid, sine(4000.0), sine(2000.0))
    for nz, nr, spc in [(8, 25, 125), (16, 33, 200), (16, 76, 200)]:
        for corrections in ((), ("delta", "epsilon")):
            times = []
            for pr in (press, flux):
                num = Numerics(float(CYCLES), nz, nr, 1.0 / spc, max(1, spc // 50) / spc, float(CYCLES), float(CYCLES))
                best = []
                for _ in range(5):
                    sim = Simulation(pr, num, ModelOptions(corrections))
                    t0 = time.process_time()
                    sim.run()
                    best.append((time.process_time() - t0) / CYCLES)
                times.append(min(best))
            label = "+delta+eps" if corrections else "zeroth"
            print(
                f"{nz:6d} {nr:6d} {spc:11d} {label:>14} {1e3 * times[0]:8.2f}ms {1e3 * times[1]:8.2f}ms"
                f" {times[1] / times[0]:6.2f}"
            )


def memory_120s() -> None:
    code = (
        "import resource, pipeline\n"
        "from pipeline.config import load_config\n"
        "import dataclasses\n"
        f"cfg = load_config({str(ROOT / 'experiments/simulations/texas-heart-latex-tube.toml')!r})\n"
        "from pipeline.model.resolution import default_numerics\n"
        "num = default_numerics(cfg.problem, 120.0)\n"
        "cfg = dataclasses.replace(cfg, numerics=num)\n"
        "import time; t = time.perf_counter(); res = pipeline.simulate(cfg); el = time.perf_counter() - t\n"
        "print(res.steps, num.axial_cells, num.radial_nodes, num.time_step_s, el,"
        " resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT).stdout
    steps, nz, nr, dt, el, mb = out.split()
    print(
        f"120 s latex-tube run (both corrections, defaults {nz} x {nr}, dt = {float(dt):.3g} s, {steps} steps): "
        f"{float(el):.1f} s wall, peak RSS {float(mb):.0f} MB"
    )


if __name__ == "__main__":
    # memory first: a child forked from a process that has grown reports that process's peak
    memory_120s()
    speed_table()
    end_condition_cost()
    step_cost_scaling()
