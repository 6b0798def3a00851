"""The simulation of a network by its formulation: the expansion
(:class:`~pipeline.model.network_simulation.NetworkSimulation`) or the free-boundary problem
(:func:`~pipeline.model.network_free_boundary.free_boundary_network`, imported only when asked
for: the expansion's run does not pay the free boundary's, its shooting's and SciPy's sparse
solvers' import), as :mod:`~pipeline.model.formulation` for one vessel.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .network import NetworkProblem
from .network_simulation import NetworkSimulation
from .problem import ModelOptions, Numerics

if TYPE_CHECKING:
    from .network_free_boundary import NetworkFreeBoundary

__all__ = ["make_network_simulation"]


def make_network_simulation(
    problem: NetworkProblem,
    numerics: Numerics,
    cells: dict[str, int],
    options: ModelOptions | None = None,
    periodic_solution: str = "stepped",
    radial_nodes: dict[str, int] | None = None,
) -> NetworkSimulation | NetworkFreeBoundary:
    """The simulation of a network configuration by ``options.formulation``: the free boundary's
    from its own module (which checks its arguments), else the expansion's."""
    if options is not None and options.formulation == "free-boundary":
        from .network_free_boundary import free_boundary_network

        return free_boundary_network(problem, numerics, cells, options, periodic_solution, radial_nodes)
    return NetworkSimulation(problem, numerics, cells, options, periodic_solution, radial_nodes)
