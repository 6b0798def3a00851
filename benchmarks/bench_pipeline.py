"""Time of the main job (every shipped experiment with recordings and the report) per stage,
and the recording overhead of each experiment against its simulation time (not a test).

Run: ``python benchmarks/bench_pipeline.py`` from a warm install.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pipeline import cli  # noqa: E402


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        runs = Path(tmp) / "runs"
        t0 = time.perf_counter()
        assert cli.main(["run", "--runs", str(runs), "--quiet"]) == 0
        total = time.perf_counter() - t0
        stages = {"load_s": 0.0, "simulate_s": 0.0, "compare_s": 0.0, "record_s": 0.0}
        print(f"{'experiment':28s} {'simulate [s]':>12s} {'record [s]':>10s} {'record/simulate':>15s}")
        for folder in sorted(p for p in runs.iterdir() if (p / "timing.json").exists()):
            t = json.loads((folder / "timing.json").read_text())
            for k in stages:
                stages[k] += t.get(k, 0.0)
            print(
                f"{folder.name:28s} {t['simulate_s']:12.2f} {t['record_s']:10.2f}"
                f" {t['record_s'] / t['simulate_s']:15.2f}"
            )
        report = total - sum(stages.values())
        print(
            "main job per stage [s]: "
            + ", ".join(f"{k[:-2]} {v:.2f}" for k, v in stages.items())
            + f", report {report:.2f}"
        )
        print(f"main job total: {total:.1f} s")


if __name__ == "__main__":
    main()
