"""Validation pipeline for the reduced viscoelastic arterial FSI model of Čanić et al. (2006).

The physics lives in :mod:`pipeline.model` (numpy/scipy only); :func:`simulate` runs a
configuration and returns its arrays (SI units).
"""

__version__ = "0.1.0"


def _quiet_interrupt_while_starting() -> None:
    """A Ctrl-C or SIGTERM while the command line is still importing (numpy, pandas: about half
    a second) ends it with one line, not an import traceback; :func:`pipeline.cli.main`
    installs its own handling as it starts. Only for the ``pipeline`` command itself, never
    for a program that imports the package."""
    import os
    import signal
    import sys

    if os.path.basename(sys.argv[0] if sys.argv else "") not in ("pipeline", "-m"):
        return

    def stop(signum, frame):  # pragma: no cover - exercised in a subprocess
        os.write(2, b"pipeline: interrupted while starting; nothing was written\n")
        os._exit(128 + signum)

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)


_quiet_interrupt_while_starting()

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
