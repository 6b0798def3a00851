"""The physics of the reduced viscoelastic FSI model (Čanić et al. 2006); numpy/scipy only."""

import importlib
from typing import TYPE_CHECKING

from .boundary import FourierPressure, TablePressure, Waveform
from .ends import END_CONDITIONS, EndCondition, FlowEnd, PressureEnd, ResistanceEnd, WindkesselEnd
from .errors import ModelError, ParameterError, SimulationError
from .exact import NetworkPeriodicSolution, PeriodicSolution
from .formulation import make_simulation
from .observe import Level
from .parameters import Fluid, Vessel
from .problem import ModelOptions, Numerics, Problem
from .simulation import Simulation, SimulationResult

if TYPE_CHECKING:
    from .free_boundary import FreeBoundary
    from .network import NetworkProblem, Segment
    from .network_formulation import make_network_simulation
    from .network_simulation import NetworkResult, NetworkSimulation, VesselResult

#: names imported on first use: a single vessel's run does not import the network's modules;
#: the expansion's run (of one vessel or a network) does not import the free boundary (and its
#: shooting, and for a network SciPy's sparse solvers)
_LAZY = {
    "FreeBoundary": "free_boundary",
    "NetworkProblem": "network",
    "Segment": "network",
    "NetworkResult": "network_simulation",
    "NetworkSimulation": "network_simulation",
    "VesselResult": "network_simulation",
    "make_network_simulation": "network_formulation",
}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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
    "make_network_simulation",
]
