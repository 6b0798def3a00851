"""Validation pipeline for the reduced viscoelastic arterial FSI model of Čanić et al. (2006).

The physics lives in :mod:`pipeline.model` (numpy/scipy only); :func:`simulate` runs a
configuration and returns its arrays (SI units).
"""

__version__ = "0.1.0"


def _is_the_command() -> bool:
    """Whether this process is the ``pipeline`` command (its script or ``python -m
    pipeline``), not a program that imports the package."""
    import os
    import sys

    return os.path.basename(sys.argv[0] if sys.argv else "") in ("pipeline", "-m")


def _quiet_interrupt_while_starting() -> None:
    """A Ctrl-C or SIGTERM while the command line is still importing (numpy, pandas: about half
    a second) ends it with one line, not an import traceback; :func:`pipeline.cli.main`
    installs its own handling as it starts. Only for the ``pipeline`` command itself, never
    for a program that imports the package."""
    import os
    import signal

    if not _is_the_command():
        return

    def stop(signum, frame):  # pragma: no cover - exercised in a subprocess
        os.write(2, b"pipeline: interrupted while starting; nothing was written\n")
        os._exit(128 + signum)

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)


_quiet_interrupt_while_starting()


#: the variables OpenBLAS reads for its thread count, in its order of precedence
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")


def _one_blas_thread_for_the_command() -> None:
    """The ``pipeline`` command runs NumPy's OpenBLAS on one thread unless the user set one of
    :data:`BLAS_THREAD_VARIABLES` (before NumPy is imported: OpenBLAS reads them once).

    Why: the command already keeps the cores busy with processes of its own (the simulations
    beside two recording workers; a sweep's pool), and the model's matrices are small
    (tridiagonal and banded solves, blocks of a few radial nodes), where OpenBLAS's threads
    mostly wait for one another. Measured on the 2-core development machine under load:
    `pipeline run` of the bifurcation and the carotid at 0.93× the processor time and 0.93×
    the wall time of two threads (medians of three pairs); the carotid's six simulations alone
    14.8 → 11.5 s of processor time; ADAN56's free boundary 14× faster per step
    (docs/model.md). A program that imports the package keeps its own setting."""
    import os

    if not _is_the_command():
        return
    if not any(os.environ.get(v) for v in BLAS_THREAD_VARIABLES):
        os.environ["OPENBLAS_NUM_THREADS"] = "1"


_one_blas_thread_for_the_command()

#: the public names and the modules that hold them, imported on first use (PEP 562): the
#: command line imports only what its command needs (``pipeline simulate`` starts in a few
#: tenths of a second without pandas, matplotlib or the Rerun SDK)
_LAZY = {
    "SimulationConfig": "config",
    "config_from_dict": "config",
    "load_config": "config",
    "simulate": "runs",
    "write_result": "runs",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
