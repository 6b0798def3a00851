"""The simulation of one vessel by its formulation: the expansion (5.1)–(5.6)
(:class:`~pipeline.model.simulation.Simulation`) or the free-boundary problem (4.17)
(:class:`~pipeline.model.free_boundary.FreeBoundary`, imported only when asked for: the
expansion's run does not pay the free boundary's and its shooting's import).
"""

from __future__ import annotations

from .problem import ModelOptions, Numerics, Problem
from .simulation import Simulation

__all__ = ["make_simulation"]


def make_simulation(problem: Problem, numerics: Numerics, options: ModelOptions | None = None) -> Simulation:
    """The simulation of a configuration: the expansion (5.1)–(5.6) or the free-boundary
    problem (4.17), by ``options.formulation``."""
    options = options or ModelOptions()
    if options.formulation == "free-boundary":
        from .free_boundary import FreeBoundary

        return FreeBoundary(problem, numerics, options)
    return Simulation(problem, numerics, options)
