"""Recordings and report figures drawn beside the simulations, in one worker process
(``pipeline run``).

A recording and an experiment's report figure need only the finished run folder, and the
machine has more than one core: so ``pipeline run`` hands each folder to a worker and goes on
with the next experiment (and, at the end, with the report's on-the-spot verification) while
the worker writes ``recording.rrd``, ``recording.mcap`` and the report's figures (``figure.png``,
``judged.png``, ``network-<label>.png``). The worker starts,
and imports the Rerun SDK and matplotlib, as soon as the run starts, so that this too overlaps
the first simulation. What the worker still adds to the job is the time the caller waits for
it in :meth:`BackgroundRecorder.finish`, measured per folder.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import time
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from .children import worker_init
from .errors import PipelineError

__all__ = ["BackgroundRecorder"]


def _record(folder: str) -> dict:
    from .recording.record import record_run

    timing = record_run(folder)
    timing.pop("mcap_counts", None)
    return timing


def _figure(folder: str) -> dict:
    from .report.network_figure import network_figures_for_run
    from .report.plots import figure_for_run
    from .runfolder import load_run

    t0 = time.perf_counter()
    content = load_run(Path(folder))
    figure_for_run(folder, content)
    network_figures_for_run(
        Path(folder),
        content.simulations,
        bool(content.metrics.get("transient")),
        content.metrics.get("configurations") or {},
    )
    return {"figure_s": time.perf_counter() - t0}


def _import_what_all_three_read() -> None:
    """Import, before the workers fork, what this process and both workers read with: the
    tables' Parquet reader (pyarrow) and the fields' netCDF reader (SciPy's io). This process
    needs both anyway (it writes the tables and reads every run for the report), later; forked
    after them, the workers inherit them instead of each importing them again."""
    import pyarrow.parquet  # noqa: F401
    import scipy.io  # noqa: F401


def _warm_up_recordings() -> None:
    from .recording import record  # noqa: F401  (the Rerun SDK's import, once)


def _warm_up_figures() -> None:
    from .report import plots  # noqa: F401  (matplotlib's import, once)


class BackgroundRecorder:
    """Record run folders and draw their report figures in two worker processes (one for
    the recordings, which imports the Rerun SDK, one for the figures, which imports
    matplotlib's figures), in the order the folders are submitted. With the main process's
    simulations this keeps two cores busy. The recording worker draws no figure: one would
    make it import matplotlib's figures too (its field maps are drawn without them), which
    cost more than the figures it took over (measured on the user's two small experiments as
    a process, 4 interleaved pairs: 6.79 -> 5.53 s of processor time, wall 10.5 -> 8.5 s).

    Use as a context manager; leaving it waits for the workers (an error or an interrupt
    cancels the work not yet started; each file is written atomically, so nothing
    half-written is left behind).
    """

    def __init__(self) -> None:
        # fork: the workers start with this process's imports (NumPy, SciPy) already done and
        # only add their own; where there is no fork (Windows), a fresh interpreter
        method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
        if method == "fork":
            _import_what_all_three_read()
        ctx = multiprocessing.get_context(method)
        me = (os.getpid(),)
        self._pools = {
            "record": ProcessPoolExecutor(max_workers=1, mp_context=ctx, initializer=worker_init, initargs=me),
            "figure": ProcessPoolExecutor(max_workers=1, mp_context=ctx, initializer=worker_init, initargs=me),
        }
        self._pools["record"].submit(_warm_up_recordings)
        self._pools["figure"].submit(_warm_up_figures)
        self._jobs: list[tuple[Path, Future, Future]] = []

    def submit(self, folder: str | Path) -> None:
        """Queue the recordings and the figure of a finished run folder."""
        f = str(folder)
        jobs = self._pools["record"].submit(_record, f), self._pools["figure"].submit(_figure, f)
        self._jobs.append((Path(folder), *jobs))

    def finish(self) -> list[tuple[Path, dict, float]]:
        """Wait for every queued folder.

        Returns
        -------
        list of (folder, timings of :func:`record_run` and of the figure [s], time waited [s])
        """
        out = []
        for folder, rec, fig in self._jobs:
            t0 = time.perf_counter()
            try:
                timing = {**rec.result(), **fig.result()}
            except BrokenProcessPool:
                raise PipelineError(
                    f"{folder}: a recording process stopped unexpectedly; "
                    f"run `pipeline record {folder}` to write the recordings"
                ) from None
            out.append((folder, timing, time.perf_counter() - t0))
        self._jobs = []
        return out

    def __enter__(self) -> BackgroundRecorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        for pool in self._pools.values():
            if exc_type is not None:  # interrupted or failed: stop the workers, do not wait for them
                for proc in list(getattr(pool, "_processes", {}).values()):
                    with contextlib.suppress(OSError):
                        proc.terminate()
            pool.shutdown(wait=True, cancel_futures=exc_type is not None)
