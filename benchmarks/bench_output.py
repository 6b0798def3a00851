"""The cost of writing a run's outputs as it goes (not a test).

The latex tube of ``latex-200-cycles.toml`` (zeroth order, from rest) run by
``pipeline simulate`` as a whole process, at the default output interval (every step,
5 ms) and with output every 0.1 s, the time step fixed at the default 5 ms in both so that
they step the same (the default time step otherwise follows the output interval, and the
comparison would measure that choice, not the output). Wall time and peak RSS of each
process (wall and processor time), their ratios over interleaved repeats (median and
largest); the run folder's size. Goals (issue 21): time ratio at most 1.3,
peak RSS under 120 MB at any duration.

Run: ``python benchmarks/bench_output.py [CYCLES ...]`` (default 1000; e.g. ``200 1000``
shows memory flat in the duration).
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

from process import measure  # noqa: E402

PIPELINE = Path(sys.executable).parent / "pipeline"


def run(config: Path, out: Path) -> tuple[float, float, float]:
    """(wall time [s], processor time [s], peak RSS [MB]) of one ``pipeline simulate``."""
    return measure([str(PIPELINE), "simulate", str(config), "--out", str(out), "--quiet"])


def main(cycles: list[int], repeats: int = 3) -> None:
    base = (ROOT / "benchmarks" / "latex-200-cycles.toml").read_text()
    for n in cycles:
        with tempfile.TemporaryDirectory() as tmp:
            runs: dict[str, list[tuple[float, float, float, float]]] = {}
            for rep in range(repeats):  # the two interleaved, so that both see the same load
                for label, extra in (
                    ("default output (5 ms)", ""),
                    ("output every 0.1 s", "output_interval_s = 0.1\n"),
                ):
                    text = base.replace("duration_s = 200.0", f"duration_s = {n:.1f}\ntime_step_s = 0.005\n{extra}")
                    cfg = Path(tmp) / "c.toml"
                    cfg.write_text(text)
                    out = Path(tmp) / f"out-{len(runs)}-{rep}"
                    wall, cpu, rss = run(cfg, out)
                    size = sum(p.stat().st_size for p in out.iterdir()) / 1e6
                    shutil.rmtree(out)
                    runs.setdefault(label, []).append((wall, cpu, rss, size))
                    print(
                        f"{n} cycles, {label:22s}: {wall:6.2f} s wall, {cpu:6.2f} s processor, peak RSS {rss:5.0f} MB,"
                        f" folder {size:6.1f} MB"
                    )
            (a, b) = (np.array(v) for v in runs.values())
            wall_r, cpu_r = a[:, 0] / b[:, 0], a[:, 1] / b[:, 1]
            print(
                f"{n} cycles (load average {os.getloadavg()[0]:.1f}): time ratio wall median {np.median(wall_r):.2f}"
                f" (max {wall_r.max():.2f}), processor median {np.median(cpu_r):.2f} (max {cpu_r.max():.2f})"
                " (goal <= 1.3);"
                f" peak RSS {a[:, 2].max():.0f} MB (goal < 120 MB)"
            )


if __name__ == "__main__":
    main([int(x) for x in sys.argv[1:]] or [1000])
