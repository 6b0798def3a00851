"""Validation pipeline for the reduced viscoelastic arterial FSI model of Čanić et al. (2006).

The physics lives in :mod:`pipeline.model` (numpy/scipy only); :func:`simulate` runs a
configuration and returns its arrays (SI units).
"""

__version__ = "0.1.0"

from .config import SimulationConfig, config_from_dict, load_config  # noqa: E402
from .runs import simulate, write_result  # noqa: E402

__all__ = ["__version__", "SimulationConfig", "config_from_dict", "load_config", "simulate", "write_result"]
