"""The cost of writing a run's outputs as it goes (not a test).

The latex tube of ``latex-200-cycles.toml`` (zeroth order, from rest) run by
``pipeline simulate`` as a whole process, at the default output interval (every step,
5 ms) and with output every 0.1 s, the time step fixed at the default 5 ms in both so that
they step the same (the default time step otherwise follows the output interval, and the
comparison would measure that choice, not the output). Wall time and peak RSS of each
process, and their ratio; the run folder's size. Goals (issue 21): time ratio at most 1.3,
peak RSS under 120 MB at any duration.

Run: ``python benchmarks/bench_output.py [CYCLES ...]`` (default 1000; e.g. ``200 1000``
shows memory flat in the duration).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PIPELINE = Path(sys.executable).parent / "pipeline"


def run(config: Path, out: Path) -> tuple[float, float]:
    """(wall time [s], peak RSS [MB]) of one ``pipeline simulate`` process."""
    t0 = time.perf_counter()
    proc = subprocess.Popen([str(PIPELINE), "simulate", str(config), "--out", str(out), "--quiet"])
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode:
        raise SystemExit(f"pipeline simulate failed ({proc.returncode})")
    return wall, usage.ru_maxrss / 1024.0


def main(cycles: list[int]) -> None:
    base = (ROOT / "benchmarks" / "latex-200-cycles.toml").read_text()
    for n in cycles:
        with tempfile.TemporaryDirectory() as tmp:
            rows = {}
            for label, extra in (("default output (5 ms)", ""), ("output every 0.1 s", "output_interval_s = 0.1\n")):
                text = base.replace("duration_s = 200.0", f"duration_s = {n:.1f}\ntime_step_s = 0.005\n{extra}")
                cfg = Path(tmp) / "c.toml"
                cfg.write_text(text)
                out = Path(tmp) / f"out-{len(rows)}"
                wall, rss = run(cfg, out)
                size = sum(p.stat().st_size for p in out.iterdir()) / 1e6
                rows[label] = (wall, rss, size)
                print(f"{n} cycles, {label:22s}: {wall:6.2f} s, peak RSS {rss:5.0f} MB, folder {size:6.1f} MB")
            (a, ra, _), (b, rb, _) = rows.values()
            print(f"{n} cycles: time ratio {a / b:.2f} (goal <= 1.3), peak RSS {ra:.0f} MB (goal < 120 MB)")


if __name__ == "__main__":
    main([int(x) for x in sys.argv[1:]] or [1000])
