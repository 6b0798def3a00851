"""The axial grid: displacement and pressure at nodes, flow rate and velocity at cells.

This is the P1–P0 mixed discretisation of the mass equation (5.1)₁ with a lumped mass
matrix, i.e. a staggered finite-volume scheme: node j owns the control volume
V_j (Δz inside, Δz/2 at the two ends) and the cells e = 0..N−1 between nodes carry the
flow rate Q_e and the radial velocity profile. The pressure gradient of a cell is
(p_{e+1} − p_e)/Δz, exactly the P0 derivative of the P1 pressure.
"""

from __future__ import annotations

import numpy as np

__all__ = ["AxialGrid"]


class AxialGrid:
    """A uniform grid of ``n_cells`` cells on [0, L].

    Parameters
    ----------
    length_m : float
        L [m].
    n_cells : int
        Number of cells (even, so that z = L/2 is a node).

    Attributes
    ----------
    z : ndarray
        Node positions [m] (n_cells + 1).
    zc : ndarray
        Cell centres [m] (n_cells).
    dz : float
        Cell length [m].
    volume : ndarray
        Lumped nodal lengths V_j [m].
    mid : int
        Index of the node at z = L/2.
    """

    def __init__(self, length_m: float, n_cells: int) -> None:
        if n_cells < 2 or n_cells % 2:
            raise ValueError("the axial grid needs an even number (>= 2) of cells")
        self.L = float(length_m)
        self.n_cells = int(n_cells)
        self.z = np.linspace(0.0, length_m, n_cells + 1)
        self.dz = length_m / n_cells
        self.zc = 0.5 * (self.z[:-1] + self.z[1:])
        v = np.full(n_cells + 1, self.dz)
        v[0] = v[-1] = 0.5 * self.dz
        self.volume = v
        self.mid = n_cells // 2

    def gradient(self, p_nodes: np.ndarray) -> np.ndarray:
        """Cell gradients (p_{e+1} − p_e)/Δz [unit/m] (last axis = nodes)."""
        return np.diff(p_nodes, axis=-1) / self.dz

    def divergence_interior(self, q_cells: np.ndarray) -> np.ndarray:
        """(Q_{j−1} − Q_j) at the interior nodes j = 1..N−1: net inflow of each volume (last
        axis = cells)."""
        return q_cells[..., :-1] - q_cells[..., 1:]

    def cell_derivative(self, u_cells: np.ndarray) -> np.ndarray:
        """∂u/∂z at cell centres (last axis = cells): centred inside, one-sided 3-point at the
        ends."""
        d = np.empty_like(u_cells)
        h = self.dz
        u = u_cells
        d[..., 1:-1] = (u[..., 2:] - u[..., :-2]) / (2 * h)
        if u.shape[-1] >= 3:
            d[..., 0] = (-3 * u[..., 0] + 4 * u[..., 1] - u[..., 2]) / (2 * h)
            d[..., -1] = (3 * u[..., -1] - 4 * u[..., -2] + u[..., -3]) / (2 * h)
        else:
            d[..., 0] = d[..., -1] = (u[..., -1] - u[..., 0]) / h
        return d

    def cells_to_nodes(self, u_cells: np.ndarray) -> np.ndarray:
        """Values at the nodes from cell values (axis −1 = cells): averages inside, linear
        extrapolation at the two ends."""
        shape = u_cells.shape[:-1] + (self.n_cells + 1,)
        out = np.empty(shape)
        out[..., 1:-1] = 0.5 * (u_cells[..., :-1] + u_cells[..., 1:])
        out[..., 0] = 1.5 * u_cells[..., 0] - 0.5 * u_cells[..., 1]
        out[..., -1] = 1.5 * u_cells[..., -1] - 0.5 * u_cells[..., -2]
        return out
