"""Whole-process time of ``pipeline simulate`` for one cycle of the latex tube (not a test).

The shipped latex tube (periodic start, both corrections) with ``duration_s = 1``: the
process from exec to exit, best of ``REPEATS`` (this machine's timings vary by tens of
percent), beside the bare interpreter with numpy and the interpreter importing what the
command imports, in wall time and in processor time (user + system: on a loaded shared
machine the wall time stretches with the others' work, the processor time much less); and
which heavy modules the command imported. Goal (issue 21): under 0.25 s.

Run: ``python benchmarks/bench_startup.py``.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent
REPEATS = 7


def best(argv: list[str]) -> tuple[float, float]:
    """The best wall time and the best processor time (user + system of the process) [s]."""
    walls, cpus = [], []
    for _ in range(REPEATS):
        c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(argv, check=True, stdout=subprocess.DEVNULL)
        walls.append(time.perf_counter() - t0)
        c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append((c1.ru_utime + c1.ru_stime) - (c0.ru_utime + c0.ru_stime))
    return min(walls), min(cpus)


def main() -> None:
    text = (ROOT / "experiments" / "simulations" / "texas-heart-latex-tube.toml").read_text()
    with tempfile.TemporaryDirectory() as tmp:
        cfg = Path(tmp) / "one-cycle.toml"
        cfg.write_text(text.replace("duration_s = 2.0", "duration_s = 1.0"))
        py = str(BIN / "python")
        bare = best([py, "-c", "import numpy"])
        imports = best([py, "-c", "import pipeline.cli, pipeline.config, pipeline.runfolder, pyarrow.parquet"])
        whole = best([str(BIN / "pipeline"), "simulate", str(cfg), "--out", str(Path(tmp) / "o"), "--quiet"])
        probe = (
            "import sys; from pipeline import cli; "
            f"cli.main(['simulate', {str(cfg)!r}, '--out', {str(Path(tmp) / 'p')!r}, '--quiet']); "
            "print(' '.join(m for m in ('pandas', 'matplotlib', 'rerun', 'xarray', 'scipy', 'dask') "
            "if m in sys.modules))"
        )
        heavy = subprocess.run([py, "-c", probe], check=True, capture_output=True, text=True).stdout.strip()
    load = os.getloadavg()[0]
    print(f"load average {load:.1f}; best of {REPEATS}, wall / processor (user + system) time")
    print(f"python -c 'import numpy':             {bare[0]:.3f} s / {bare[1]:.3f} s")
    print(f"python + the command's imports:       {imports[0]:.3f} s / {imports[1]:.3f} s")
    print(
        f"pipeline simulate, one cycle (whole): {whole[0]:.3f} s / {whole[1]:.3f} s (goal < 0.25 s; "
        f"{whole[1] / bare[1]:.2f}x the processor time of python + numpy)"
    )
    print(f"heavy modules imported by the command: {heavy or 'none'}")


if __name__ == "__main__":
    main()
