"""Time of the main job (every shipped experiment with recordings and the report) per stage,
and the recording time of each experiment against its simulation time (not a test).

Two recording figures per experiment: the work of writing its two files (in the recording
worker: reading the run folder, the .rrd, the .mcap) and the time ``pipeline run`` waited
for them — what the recording added to the job, since the worker writes while the next
experiment (or the report) runs.

The main job runs ``REPEATS`` times in one process; each figure is the best of the repeats
(this machine's timings vary by tens of percent from run to run), the total is the median.

Run: ``python benchmarks/bench_pipeline.py`` from a warm install.
"""

from __future__ import annotations

import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pipeline import cli  # noqa: E402

REPEATS = 3
KEYS = (
    "load_s",
    "simulate_s",
    "compare_s",
    "record_s",
    "record_load_s",
    "record_rrd_s",
    "record_mcap_s",
    "record_wait_s",
)


def main() -> None:
    best: dict[str, dict[str, float]] = {}
    totals = []
    for _ in range(REPEATS):
        with tempfile.TemporaryDirectory() as tmp:
            runs = Path(tmp) / "runs"
            t0 = time.perf_counter()
            assert cli.main(["run", "--runs", str(runs), "--quiet"]) == 0
            totals.append(time.perf_counter() - t0)
            for folder in sorted(p for p in runs.iterdir() if (p / "timing.json").exists()):
                t = json.loads((folder / "timing.json").read_text())
                row = best.setdefault(folder.name, {})
                for k in KEYS:
                    row[k] = min(row.get(k, float("inf")), t.get(k, 0.0))
    print(f"best of {REPEATS} runs of the main job")
    print(
        f"{'experiment':28s} {'simulate [s]':>12s} {'record work [s]':>15s} {'(read':>6s} {'rrd':>6s} {'mcap)':>6s}"
        f" {'work/simulate':>13s} {'added [s]':>9s} {'added/simulate':>14s}"
    )
    for name, t in best.items():
        print(
            f"{name:28s} {t['simulate_s']:12.3f} {t['record_s']:15.3f} {t['record_load_s']:6.3f}"
            f" {t['record_rrd_s']:6.3f} {t['record_mcap_s']:6.3f} {t['record_s'] / t['simulate_s']:13.2f}"
            f" {t['record_wait_s']:9.4f} {t['record_wait_s'] / t['simulate_s']:14.4f}"
        )
    stages = {k: sum(t[k] for t in best.values()) for k in ("load_s", "simulate_s", "compare_s", "record_s")}
    print("main job per stage [s] (sum of the best): " + ", ".join(f"{k[:-2]} {v:.2f}" for k, v in stages.items()))
    print(f"main job total: median {statistics.median(totals):.1f} s (of {', '.join(f'{x:.1f}' for x in totals)})")
    alone()


def alone() -> None:
    """Each experiment run by itself (``pipeline run NAME``): nothing runs after it, so the
    wait for its recordings includes the start of the recording worker (the Rerun SDK's
    import), which overlaps only this one simulation."""
    print(f"each experiment alone (best of {REPEATS})")
    print(f"{'experiment':28s} {'simulate [s]':>12s} {'added [s]':>9s} {'added/simulate':>14s}")
    names = sorted(p.stem for p in (ROOT / "experiments").glob("*.toml"))
    for name in names:
        sim, wait = float("inf"), float("inf")
        for _ in range(REPEATS):
            with tempfile.TemporaryDirectory() as tmp:
                assert cli.main(["run", name, "--runs", tmp, "--quiet"]) == 0
                t = json.loads((Path(tmp) / name / "timing.json").read_text())
                sim, wait = min(sim, t["simulate_s"]), min(wait, t["record_wait_s"])
        print(f"{name:28s} {sim:12.3f} {wait:9.3f} {wait / sim:14.2f}")


if __name__ == "__main__":
    main()
