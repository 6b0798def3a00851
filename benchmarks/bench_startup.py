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


def best(argv: list[str], env: dict[str, str] | None = None) -> tuple[float, float]:
    """The best wall time and the best processor time (user + system of the process) [s]."""
    walls, cpus = [], []
    for _ in range(REPEATS):
        c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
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
        out = Path(tmp) / "o"
        # as an installed package runs: its bytecode compiled once and kept (here in a
        # temporary cache, whatever PYTHONDONTWRITEBYTECODE this shell sets), and as this
        # shell runs (with it set, every module of the checkout is compiled at every start)
        cached = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        cached["PYTHONPYCACHEPREFIX"] = str(Path(tmp) / "pycache")
        shell = "PYTHONDONTWRITEBYTECODE" in os.environ
        commands = {
            "python -c 'import numpy'": [py, "-c", "import numpy"],
            "python + the command's imports": [
                py,
                "-c",
                "import pipeline.cli, pipeline.config, pipeline.runfolder, pipeline.run_writer, pyarrow.parquet",
            ],
            "pipeline simulate, one cycle (whole)": [
                str(BIN / "pipeline"),
                "simulate",
                str(cfg),
                "--out",
                str(out),
                "--quiet",
            ],
        }
        rows = {}
        for name, argv in commands.items():
            rows[name] = (best(argv, cached), best(argv) if shell else None)
        probe = (
            "import sys; from pipeline import cli; "
            f"cli.main(['simulate', {str(cfg)!r}, '--out', {str(Path(tmp) / 'p')!r}, '--quiet']); "
            "print(' '.join(m for m in ('pandas', 'matplotlib', 'rerun', 'xarray', 'scipy', 'dask') "
            "if m in sys.modules))"
        )
        heavy = subprocess.run([py, "-c", probe], check=True, capture_output=True, text=True).stdout.strip()
    load = os.getloadavg()[0]
    print(f"load average {load:.1f}; best of {REPEATS}, wall / processor (user + system) time")
    print(
        "bytecode cached" + (" | every module compiled (PYTHONDONTWRITEBYTECODE, as this shell sets)" if shell else "")
    )
    for name, (c, d) in rows.items():
        extra = f"   | {d[0]:.3f} s / {d[1]:.3f} s" if d else ""
        print(f"{name:38s} {c[0]:.3f} s / {c[1]:.3f} s{extra}")
    whole, bare = rows["pipeline simulate, one cycle (whole)"][0], rows["python -c 'import numpy'"][0]
    print(f"goal < 0.25 s; the command's processor time is {whole[1] / bare[1]:.2f}x that of python + numpy (cached)")
    print(f"heavy modules imported by the command: {heavy or 'none'}")


if __name__ == "__main__":
    main()
