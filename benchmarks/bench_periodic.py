"""The periodic state and the speed against a simple reference solver (not a test).

1. The latex tube of Table 4.1 with the shipped (reconstructed) inputs, zeroth order, at the
   default numerics: the time `pipeline simulate` takes to reach the periodic state — from
   rest, stepping until the cycle-to-cycle change of η, p and Q at mid-tube is below 1e-5
   (``periodic_tolerance``), against starting on the discrete periodic orbit (one cycle) —
   and each run's error against the exact periodic solution.
2. 200 cycles of the same tube from rest: `pipeline simulate` at its defaults and on a grid
   that matches the error of the reference-style solver of ``benchmarks/reference_chebyshev.py``
   (Chebyshev in r, 64 cells, 200 steps per cycle), all whole processes, interleaved: wall and
   processor time, peak memory of each, their ratios to the reference.

Run: ``python benchmarks/bench_periodic.py [--reference]`` (``make bench``; ``--reference``:
part 2 only). Whole-process times on a shared machine vary by 10–30 %: the ratios are the
figures to quote.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from process import measure  # noqa: E402

from pipeline.config import load_config  # noqa: E402
from pipeline.model.exact import PeriodicSolution  # noqa: E402
from pipeline.runs import read_table  # noqa: E402

PIPELINE = [sys.executable, "-m", "pipeline"]
LATEX = ROOT / "experiments" / "simulations" / "texas-heart-latex-tube.toml"


def _config(tmp: Path, name: str, numerics: str, corrections: str = "[]") -> Path:
    text = LATEX.read_text()
    text = re.sub(r"corrections = \[.*\]", f"corrections = {corrections}", text)
    text = re.sub(r"\[numerics\][\s\S]*", "[numerics]\n" + numerics + "\n", text)
    path = tmp / f"{name}.toml"
    path.write_text(text)
    return path


def _errors(cfg_path: Path, out: Path) -> dict[str, float]:
    c = load_config(cfg_path)
    p = read_table(out / "probes.parquet")
    sel = p["time_s"] > p["time_s"][-1] - 1.0 + 1e-9
    ex = PeriodicSolution(
        c.problem.vessel, c.problem.fluid, 1.0, c.problem.inlet.harmonics()[1], c.problem.outlet.harmonics()[1]
    )
    e = ex.at(c.problem.vessel.length_m / 2, p["time_s"][sel])
    pairs = (("eta_mid_m", "eta_m"), ("pressure_mid_pa", "pressure_pa"), ("flow_mid_m3_s", "flow_m3_s"))
    return {a: float(np.abs(p[a][sel] - e[b]).max() / np.ptp(e[b])) for a, b in pairs}


def periodic_state(tmp: Path) -> None:
    """In-process solver time: from rest until η, p and Q at mid-tube stay within 1e-5 (of
    their range) of the scheme's own periodic orbit, against the frequency-domain solve
    and one cycle."""
    import dataclasses

    from pipeline.model import Simulation

    print("1. latex tube, zeroth order, default numerics: to the periodic state (solver time, in-process)")
    cfg = load_config(_config(tmp, "latex", "duration_s = 1.0"))
    num = cfg.numerics
    best = []
    for _ in range(5):
        t0 = time.perf_counter()
        sim = Simulation(cfg.problem, dataclasses.replace(num, start="periodic"), cfg.options)
        t1 = time.perf_counter()
        orbit = sim.run()
        best.append((t1 - t0, time.perf_counter() - t0))
    t_state, t_periodic = min(best)
    cols = ("eta_mid_m", "pressure_mid_pa", "flow_mid_m3_s")
    n_out = orbit.time_s.size - 1  # outputs per cycle
    ref = {c: orbit.probes[c][:n_out] for c in cols}
    err = {c: float(np.abs(ref[c] - _exact(cfg, orbit.time_s[:n_out], c)).max() / np.ptp(ref[c])) for c in cols}
    print(
        f"   periodic start: the state in {1e3 * t_state:.1f} ms (operator and frequency-domain solve), with one"
        f" judged cycle {1e3 * t_periodic:.1f} ms; the orbit against the exact periodic solution: "
        + ", ".join(f"{c} {v:.1e}" for c, v in err.items())
    )
    cycles = 150
    # the default numerics of today, and of the session before the spectral basis (P1, 76 nodes)
    for label, changes in (
        ("today's default", {}),
        ("previous default (P1, 76 radial nodes)", {"radial_basis": "p1", "radial_nodes": 76}),
    ):
        t0 = time.perf_counter()
        rest = Simulation(
            cfg.problem,
            dataclasses.replace(
                num, start="rest", duration_s=float(cycles), field_start_s=float(cycles) - 1.0, **changes
            ),
            cfg.options,
        ).run()
        per_cycle = (time.perf_counter() - t0) / cycles
        orbit_ref = ref
        if changes:  # its own periodic orbit
            o = Simulation(cfg.problem, dataclasses.replace(num, start="periodic", **changes), cfg.options).run()
            orbit_ref = {c: o.probes[c][:n_out] for c in cols}
        needed = None
        for k in range(cycles):
            now = {c: rest.probes[c][k * n_out : (k + 1) * n_out] for c in cols}
            if max(float(np.abs(now[c] - orbit_ref[c]).max() / np.ptp(orbit_ref[c])) for c in cols) < 1e-5:
                needed = k + 1
                break
        assert needed is not None, "not within 1e-5 after 150 cycles"
        t_rest = needed * per_cycle
        print(
            f"   from rest at {label}: {needed} cycles to come within 1e-5 of its periodic orbit, {t_rest:.3f} s:"
            f" {t_rest / t_state:.0f}x the periodic state; with one judged cycle each"
            f" {(t_rest + per_cycle) / t_periodic:.0f}x"
        )


def _exact(cfg, t, column):
    ex = PeriodicSolution(
        cfg.problem.vessel, cfg.problem.fluid, 1.0, cfg.problem.inlet.harmonics()[1], cfg.problem.outlet.harmonics()[1]
    )
    key = {"eta_mid_m": "eta_m", "pressure_mid_pa": "pressure_pa", "flow_mid_m3_s": "flow_m3_s"}[column]
    return ex.at(cfg.problem.vessel.length_m / 2, t)[key]


def reference_solver(tmp: Path, repeats: int = 3) -> None:
    print("2. 200 cycles from rest: pipeline against the reference-style solver (whole processes)")
    ref_cfg = _config(tmp, "ref200", 'start = "rest"\nduration_s = 200.0')
    defaults = _config(tmp, "defaults200", 'start = "rest"\nduration_s = 200.0')
    matched = _config(
        tmp,
        "ours200",
        'start = "rest"\nduration_s = 200.0\naxial_elements = 24\nradial_nodes = 11\n'
        f"time_step_s = {1 / 300!r}\noutput_interval_s = 0.02",
    )
    ref_cmd = [sys.executable, str(ROOT / "benchmarks" / "reference_chebyshev.py"), str(ref_cfg), "200"]
    ref_err = subprocess.run(ref_cmd, check=True, capture_output=True, text=True).stdout.strip()
    cases = {"reference": (ref_cmd, None)}
    for name, cfg in (("pipeline, defaults", defaults), ("pipeline, matched grid", matched)):
        out = tmp / f"out-{cfg.stem}"
        cases[name] = ([*PIPELINE, "simulate", str(cfg), "--out", str(out), "--quiet"], (cfg, out))
    runs: dict[str, list[tuple[float, float, float]]] = {k: [] for k in cases}
    for _ in range(repeats):  # interleaved: every process sees the same load
        for name, (cmd, _where) in cases.items():
            runs[name].append(measure(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT))
    print(f"   reference (Chebyshev, 64 x 21, 200 steps/cycle): error {ref_err}")
    ref = np.array(runs["reference"])
    for name, (_cmd, where) in cases.items():
        a = np.array(runs[name])
        line = f"   {name:24s} wall {np.median(a[:, 0]):6.2f} s, processor {np.median(a[:, 1]):6.2f} s, peak RSS"
        line += f" {a[:, 2].max():4.0f} MB"
        if where is not None:
            err = _errors(*where)
            c = load_config(where[0]).numerics
            line += (
                f"; {c.axial_cells} x {c.radial_nodes}, {round(1 / c.time_step_s)} steps/cycle; error eta"
                f" {err['eta_mid_m']:.2e} pressure {err['pressure_mid_pa']:.2e} flow {err['flow_mid_m3_s']:.2e};"
                f" ratio to the reference: wall {np.median(a[:, 0] / ref[:, 0]):.2f},"
                f" processor {np.median(a[:, 1] / ref[:, 1]):.2f}"
            )
        print(line)
    print(f"   (median of {repeats} interleaved runs each; load average {os.getloadavg()[0]:.1f})")


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as d:
        if "--reference" not in sys.argv:
            periodic_state(Path(d))
        reference_solver(Path(d))
