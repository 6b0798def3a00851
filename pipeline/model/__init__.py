"""The physics of the reduced viscoelastic FSI model (Čanić et al. 2006); numpy/scipy only."""

from .boundary import FourierPressure, TablePressure, Waveform
from .errors import ModelError, ParameterError, SimulationError
from .exact import PeriodicSolution
from .parameters import Fluid, Vessel
from .simulation import Level, ModelOptions, Numerics, Problem, Simulation, SimulationResult

__all__ = [
    "FourierPressure",
    "TablePressure",
    "Waveform",
    "ModelError",
    "ParameterError",
    "SimulationError",
    "PeriodicSolution",
    "Fluid",
    "Vessel",
    "Level",
    "ModelOptions",
    "Numerics",
    "Problem",
    "Simulation",
    "SimulationResult",
]
