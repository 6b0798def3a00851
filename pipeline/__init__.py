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

from .config import SimulationConfig, config_from_dict, load_config  # noqa: E402
from .runs import simulate, write_result  # noqa: E402

__all__ = ["__version__", "SimulationConfig", "config_from_dict", "load_config", "simulate", "write_result"]
