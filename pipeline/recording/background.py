"""Recordings written beside the simulations, in one worker process (``pipeline run``).

A recording needs only the finished run folder, and the machine has more than one core: so
``pipeline run`` hands each folder to a worker and goes on with the next experiment (and,
at the end, with the report) while the worker writes ``recording.rrd`` and
``recording.mcap``. The worker starts, and imports the Rerun SDK, as soon as the run starts,
so that this too overlaps the first simulation. What the recordings still add to the job is
the time the caller waits for them in :meth:`BackgroundRecorder.finish`, measured per
recording.
"""

from __future__ import annotations

import multiprocessing
import time
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from ..errors import PipelineError

__all__ = ["BackgroundRecorder"]


def _record(folder: str) -> dict:
    from .record import record_run

    timing = record_run(folder)
    timing.pop("mcap_counts", None)
    return timing


def _warm_up() -> None:
    from . import record  # noqa: F401  (the Rerun SDK's import, once per worker)


class BackgroundRecorder:
    """Record run folders in one worker process, in the order they are submitted.

    Use as a context manager; leaving it waits for the worker (an error or an interrupt
    cancels the recordings not yet started; each file is written atomically, so nothing
    half-written is left behind).
    """

    def __init__(self) -> None:
        # fork: the worker starts with this process's imports (NumPy, pandas) already done and
        # only adds the Rerun SDK's; where there is no fork (Windows), a fresh interpreter
        method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
        self._pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context(method))
        self._pool.submit(_warm_up)
        self._jobs: list[tuple[Path, Future]] = []

    def submit(self, folder: str | Path) -> None:
        """Queue the recordings of a finished run folder."""
        self._jobs.append((Path(folder), self._pool.submit(_record, str(folder))))

    def finish(self) -> list[tuple[Path, dict, float]]:
        """Wait for every queued recording.

        Returns
        -------
        list of (folder, timings of :func:`record_run` [s], time waited for it [s])
        """
        out = []
        for folder, fut in self._jobs:
            t0 = time.perf_counter()
            try:
                timing = fut.result()
            except BrokenProcessPool:
                raise PipelineError(
                    f"{folder}: the recording process stopped unexpectedly; "
                    f"run `pipeline record {folder}` to write the recordings"
                ) from None
            out.append((folder, timing, time.perf_counter() - t0))
        self._jobs = []
        return out

    def __enter__(self) -> BackgroundRecorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self._pool.shutdown(wait=True, cancel_futures=exc_type is not None)
