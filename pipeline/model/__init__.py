"""The physics of the reduced viscoelastic FSI model (Čanić et al. 2006); numpy/scipy only."""

from .boundary import FourierPressure, TablePressure, Waveform
from .ends import END_CONDITIONS, EndCondition, FlowEnd, PressureEnd, ResistanceEnd, WindkesselEnd
from .errors import ModelError, ParameterError, SimulationError
from .exact import NetworkPeriodicSolution, PeriodicSolution
from .free_boundary import FreeBoundary, make_simulation  # noqa: E402  (after Simulation)
from .network import NetworkProblem, Segment
from .network_simulation import NetworkResult, NetworkSimulation, VesselResult
from .observe import Level
from .parameters import Fluid, Vessel
from .problem import ModelOptions, Numerics, Problem
from .simulation import Simulation, SimulationResult

__all__ = [
    "FourierPressure",
    "TablePressure",
    "Waveform",
    "END_CONDITIONS",
    "EndCondition",
    "FlowEnd",
    "PressureEnd",
    "ResistanceEnd",
    "WindkesselEnd",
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
    "FreeBoundary",
    "make_simulation",
    "NetworkPeriodicSolution",
    "NetworkProblem",
    "Segment",
    "NetworkSimulation",
    "NetworkResult",
    "VesselResult",
]
