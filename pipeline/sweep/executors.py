"""Executors behind one interface (``concurrent.futures.Executor``): a local process pool
(spawn, one worker per core by default) and Dask ``distributed`` (an address, a
LocalCluster, or a dask-jobqueue SLURMCluster).

SLURM: ``--scheduler slurm`` starts ``dask_jobqueue.SLURMCluster`` with the settings of
``SLURM_DEFAULTS`` (one core and 2 GB per worker, 1 h walltime), overridable through dask's
configuration (``jobqueue.slurm.*`` in ``~/.config/dask/jobqueue.yaml`` or environment
variables such as ``DASK_JOBQUEUE__SLURM__QUEUE``), and scales to ``--workers`` jobs.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
from collections.abc import Iterator
from concurrent.futures import Executor, ProcessPoolExecutor

from ..children import worker_init
from ..errors import PipelineError

__all__ = ["executor", "check_options", "probe_scheduler", "SLURM_DEFAULTS", "CONNECT_TIMEOUT_S"]

SLURM_DEFAULTS: dict = {"cores": 1, "processes": 1, "memory": "2GB", "walltime": "01:00:00"}
CONNECT_TIMEOUT_S = 10


_NO_DASK = "the Dask scheduler needs the optional extra: pip install 'arterial-fsi-pipeline[dask]'"


def _dask():
    try:
        import distributed
    except ImportError:
        raise PipelineError(_NO_DASK) from None
    return distributed


def _dask_installed() -> None:
    """Refuse at once when Dask's distributed is not installed, without importing it (about a
    second of processor time: the probe's child imports it, and this process only once a
    scheduler has answered)."""
    import importlib.util

    if importlib.util.find_spec("distributed") is None:
        raise PipelineError(_NO_DASK)


def check_options(scheduler: str | None, workers: int | None) -> None:
    """Refuse a bad ``--workers`` or ``--scheduler`` before anything is created."""
    if workers is not None and not (isinstance(workers, int) and 1 <= workers <= 4096):
        raise PipelineError(f"--workers {workers}: expected a number of workers in [1, 4096]")
    if scheduler is None or scheduler in ("local", "slurm"):
        return
    from urllib.parse import urlsplit

    parts = urlsplit(scheduler)
    try:
        port = parts.port
    except ValueError:
        port = None
    if parts.scheme != "tcp" or not parts.hostname or port is None:
        raise PipelineError(f"--scheduler {scheduler!r}: expected 'local', 'slurm' or tcp://HOST:PORT")


#: the longest a scheduler probe may take, and the memory it may use [s], [bytes]
PROBE_TIMEOUT_S = 20
PROBE_MEMORY_BYTES = 1 << 30

_PROBE = """
import sys, distributed
c = distributed.Client(sys.argv[1], timeout="{t}s")
print(c.scheduler_info().get("type", "?"))
c.close()
"""


def probe_scheduler(address: str) -> None:
    """Check that a Dask scheduler answers at ``address`` before anything is created: the
    connection is tried in a child process bounded in time and memory, so a peer that accepts
    and never answers, or a service that is not Dask (whose bytes a Dask client may read as a
    frame of exabytes), costs at most :data:`PROBE_TIMEOUT_S` and one clear line."""
    import subprocess
    import sys

    _dask_installed()

    def limit() -> None:  # pragma: no cover - runs in the child
        import resource

        from ..children import die_with_parent

        die_with_parent()  # a killed command leaves no probe behind
        resource.setrlimit(resource.RLIMIT_AS, (PROBE_MEMORY_BYTES, PROBE_MEMORY_BYTES))

    try:
        proc = subprocess.run(
            [sys.executable, "-c", _PROBE.format(t=CONNECT_TIMEOUT_S), address],
            capture_output=True,
            text=True,
            timeout=PROBE_TIMEOUT_S,
            preexec_fn=limit if os.name == "posix" else None,
        )
    except subprocess.TimeoutExpired:
        raise PipelineError(
            f"--scheduler {address}: no Dask scheduler answered within {PROBE_TIMEOUT_S} s (the peer accepts but "
            "does not speak Dask, or is too slow)"
        ) from None
    if proc.returncode != 0 or proc.stdout.strip() != "Scheduler":
        last = (proc.stderr.strip().splitlines() or ["no answer"])[-1][:160]
        raise PipelineError(f"--scheduler {address}: no Dask scheduler answered within {CONNECT_TIMEOUT_S} s ({last})")


@contextlib.contextmanager
def executor(scheduler: str | None, workers: int | None) -> Iterator[tuple[Executor, str]]:
    """Yield (executor, description) for a scheduler spec: None (local pool), "local"
    (a Dask LocalCluster), "slurm", or "tcp://HOST:PORT"."""
    check_options(scheduler, workers)
    n = workers or os.cpu_count() or 1
    if scheduler is None:
        ex = ProcessPoolExecutor(
            max_workers=n,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=worker_init,
            initargs=(os.getpid(),),
        )
        try:
            yield ex, f"local process pool ({n} workers)"
        except BaseException:
            # interrupted or failed: the running points are not waited for (each is stored
            # atomically when it finishes, so a resumed sweep repeats only those)
            for proc in list(getattr(ex, "_processes", {}).values()):
                with contextlib.suppress(OSError):
                    proc.terminate()
            ex.shutdown(wait=True, cancel_futures=True)
            raise
        ex.shutdown(wait=True)
        return
    distributed = _dask()
    if scheduler == "local":
        cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
        with cluster, distributed.Client(cluster) as client:
            yield client.get_executor(), f"Dask LocalCluster ({n} workers)"
        return
    if scheduler == "slurm":
        try:
            from dask_jobqueue import SLURMCluster
        except ImportError:
            raise PipelineError(
                "--scheduler slurm needs dask-jobqueue: pip install 'arterial-fsi-pipeline[dask]'"
            ) from None
        cluster = SLURMCluster(**SLURM_DEFAULTS)
        cluster.scale(jobs=n)
        with cluster, distributed.Client(cluster) as client:
            yield client.get_executor(), f"Dask SLURMCluster ({n} jobs)"
        return
    if not scheduler.startswith("tcp://"):
        raise PipelineError(f"--scheduler {scheduler!r}: expected 'local', 'slurm' or tcp://HOST:PORT")
    try:
        client = distributed.Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s")
    except (OSError, TimeoutError) as exc:
        raise PipelineError(
            f"--scheduler {scheduler}: no Dask scheduler answered within {CONNECT_TIMEOUT_S} s ({type(exc).__name__})"
        ) from None
    with client:
        yield client.get_executor(), f"Dask scheduler at {scheduler}"
