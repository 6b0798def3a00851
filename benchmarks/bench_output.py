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

``python benchmarks/bench_output.py --run [RUNS]``: the other output, that of ``pipeline run``
(what its two workers write beside the simulations): for every finished experiment folder of
RUNS (default: a fresh ``pipeline run`` of every shipped experiment into a temporary folder), the
processor time of its report figures (``figure.png``, ``judged.png``, ``network-*.png``), of
``recording.rrd`` (and of its field maps, the pictures in it) and of ``recording.mcap`` with its
layout, each drawn again in one process from a copy of the folder, in the order of the names (a
worker draws several experiments: the figures reused from one to the next are part of the cost).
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


def _timed(module, name: str, spent: dict[str, float]) -> None:
    """Wrap ``module.name`` to add its processor time [s] to ``spent[name]``."""
    import time

    inner = getattr(module, name)

    def timed(*args, **kwargs):
        t0 = time.process_time()
        try:
            return inner(*args, **kwargs)
        finally:
            spent[name] = spent.get(name, 0.0) + time.process_time() - t0

    setattr(module, name, timed)


def run_outputs(runs: Path | None) -> None:
    """Processor time [s] of each output of ``pipeline run`` per experiment folder of ``runs``."""
    import subprocess
    import time

    with tempfile.TemporaryDirectory() as tmp:
        if runs is None:
            runs = Path(tmp) / "runs"
            subprocess.run([str(PIPELINE), "run", "--runs", str(runs), "--quiet"], check=True)
        import pipeline.recording.record as record
        import pipeline.recording.rerun_writer as rerun_writer
        from pipeline.report.network_figure import network_figures_for_run
        from pipeline.report.plots import figure_for_run
        from pipeline.runfolder import load_run

        spent: dict[str, float] = {}
        _timed(rerun_writer, "field_map", spent)
        _timed(record, "write_rrd", spent)
        _timed(record, "write_mcap", spent)
        _timed(record, "write_layout", spent)
        # (what is timed, its column's title and width)
        columns = (("figures", 8), ("write_rrd", 6), ("field_map", 7), ("write_mcap", 6), ("write_layout", 7))
        totals = dict.fromkeys((k for k, _ in columns), 0.0)
        titles = ("figures", "rrd", "(maps)", "mcap", "layout")
        print(f"{'experiment':28s} " + " ".join(f"{t:>{w}s}" for t, (_, w) in zip(titles, columns, strict=True)))
        for folder in sorted(p for p in runs.iterdir() if (p / "metrics.json").exists()):
            copy = Path(tmp) / "copy" / folder.name
            shutil.copytree(folder, copy, ignore=shutil.ignore_patterns("*.png", "*.rrd", "*.mcap", "foxglove-*"))
            spent.clear()
            t0 = time.process_time()
            content = load_run(copy)
            figure_for_run(copy, content)
            transient, configurations = bool(content.metrics.get("transient")), content.metrics.get("configurations")
            network_figures_for_run(copy, content.simulations, transient, configurations or {})
            spent["figures"] = time.process_time() - t0
            record.record_run(copy)
            print(f"{folder.name:28s} " + " ".join(f"{spent.get(k, 0.0):{w}.2f}" for k, w in columns))
            for k, _ in columns:
                totals[k] += spent.get(k, 0.0)
        print(
            f"{'all':28s} "
            + " ".join(f"{totals[k]:{w}.2f}" for k, w in columns)
            + f"  [s of processor time; load average {os.getloadavg()[0]:.1f}]"
        )


if __name__ == "__main__":
    if sys.argv[1:2] == ["--run"]:
        run_outputs(Path(sys.argv[2]) if len(sys.argv) > 2 else None)
    else:
        main([int(x) for x in sys.argv[1:]] or [1000])
