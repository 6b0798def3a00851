"""Sweep throughput (not a test): 200 latex-tube simulations of two cardiac cycles at the
default resolution, on 1 and 2 local workers and on a 2-worker Dask LocalCluster, and the
scheduler overhead per run (wall time per run minus the mean compute time per run and worker).

Run: ``python benchmarks/bench_sweep.py [N]`` (N runs, default 200).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pipeline.sweep import load_sweep, run_sweep  # noqa: E402


def main(n: int) -> None:
    base = ROOT / "experiments" / "simulations" / "texas-heart-latex-tube.toml"
    moduli = ", ".join(repr(float(e)) for e in np.linspace(0.8e6, 1.3e6, n))
    results = {}
    for label, scheduler, workers in (
        ("local, 1 worker", None, 1),
        ("local, 2 workers", None, 2),
        ("Dask LocalCluster, 2 workers", "local", 2),
    ):
        with tempfile.TemporaryDirectory() as tmp:
            s = Path(tmp) / "s.toml"
            s.write_text(
                f'[sweep]\nbase = "{base}"\n[sweep.grid]\n"vessel.young_modulus_pa" = [{moduli}]\n'
                '"numerics.duration_s" = [2.0]\n'
            )
            spec = load_sweep(s)
            t0 = time.perf_counter()
            table = run_sweep(spec, Path(tmp) / "out", scheduler, workers, quiet=True)
            wall = time.perf_counter() - t0
            compute = float(table["run_time_s"].sum())
            results[label] = (n / wall, wall, compute)
            overhead = (wall * workers - compute) / n
            print(
                f"{label:30s}: {n / wall:6.2f} simulations/s ({wall:.1f} s wall, "
                f"{compute / n * 1e3:.0f} ms compute per run, "
                f"overhead {overhead * 1e3:.0f} ms per run and worker)"
            )
    one, two, dask = (results[k][0] for k in results)
    print(f"speed-up of 2 workers: {two / one:.2f}x; Dask against the local pool: {dask / two:.2f}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 200)
