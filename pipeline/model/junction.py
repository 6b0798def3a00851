"""The laws where vessels meet: at a junction a parent's outlet node and its daughters' inlet
nodes share one pressure unknown and one mass balance.

* **Flow conserved**: the junction's control volume is the union of the members' half end
  volumes, so Σ_k 2πR_k V_k ∂η_k/∂t = (flow in from the parent's last cell) − Σ (flow out
  into the daughters' first cells): nothing is lost or made at the junction, in the scheme
  to round-off (``tests/test_network.py``).
* **Pressure continuous** (``junction = "pressure"``, the default): one pressure p_J for all
  members, each member's wall following its own law p_J = C_k η_k + D_k ∂η_k/∂t, so the
  members' displacements differ when their walls do.

``"total-pressure"`` (p + ρu²/2 continuous) belongs to the order that carries convective
inertia. The expansion's zeroth order and δ-correction carry none (their momentum equation
is linear: their pressure is continuous either way); the consistent ε-correction carries it
at O(ε), where the law is p¹⁰_k + ρ⟨v⁰⁰_k²⟩/2 = p¹⁰_J for every member k: the junction's
unknown is the total p¹⁰_J and each member's static pressure lies ρ⟨v⁰⁰_k²⟩/2 below it, an
offset of the member's wall law and of its end cell's gradient given by the zeroth order
(:func:`~pipeline.model.network_corrections.junction_dynamic_offsets`). So a network takes it
only with the ε-correction.

The same relations hold for a vessel end with a flux condition (one member and an outflow
Y0 p − b0): :func:`level_relation` serves both when observing a time level.
"""

from __future__ import annotations

import numpy as np

__all__ = ["JUNCTION_LAWS", "level_relation"]

#: the junction laws a configuration may name
JUNCTION_LAWS = ("pressure", "total-pressure")


def level_relation(
    weight: np.ndarray,
    stiffness: np.ndarray,
    damping: np.ndarray,
    eta: np.ndarray,
    inflow: np.ndarray,
    y0: float = 0.0,
    b0: np.ndarray | float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Pressure and the members' ∂η/∂t at a merged node at L time levels.

    The unknowns are p and ∂η_k/∂t of the m members, from the m wall laws
    p = C_k η_k + D_k ∂η_k/∂t and the mass balance Σ_k W_k ∂η_k/∂t = F − (Y0 p − b0)
    (W_k = 2πR_k V_k [m²], F the net inflow of the cells [m³/s]). Viscoelastic members
    (D_k > 0) give ∂η_k/∂t = (p − C_k η_k)/D_k and p follows from the balance. An elastic
    member (D_k = 0) makes p = C_k η_k a constraint that the levels of the scheme meet only
    to its truncation error when several members are elastic; p is then the compliance-weighted
    mean Σ W_k η_k / Σ W_k/C_k over the elastic members (exactly C η for one), the
    viscoelastic members follow their law and the elastic ones share the rest of the balance
    as ∂η_k/∂t = ṗ/C_k. Either way Σ_k W_k ∂η_k/∂t = F − (Y0 p − b0) holds exactly, which is
    what makes the flows at the members' ends conserve mass at every level.

    Parameters
    ----------
    weight, stiffness, damping : ndarray (m,) or (L, m)
        W_k [m²], C_k [Pa/m], D_k [Pa·s/m] (per level where they vary with it).
    eta : ndarray (L, m)
        The members' η at the node [m].
    inflow : ndarray (L,)
        F [m³/s].
    y0 : float
        Level admittance of a flux condition at the node [m³/(s·Pa)] (0 at a junction).
    b0 : ndarray (L,) or float
        Its level offset [m³/s].

    Returns
    -------
    p : ndarray (L,) [Pa]
    deta : ndarray (L, m) [m/s]
    """
    W, C, D = (np.asarray(a, dtype=float) for a in (weight, stiffness, damping))
    eta = np.asarray(eta, dtype=float)
    F = np.asarray(inflow, dtype=float) + b0
    # the members' coefficients may vary with the level ((L, m): the free boundary's W_k =
    # 2π(R_k + η_k)V_k and its law's 1 + η_k/R_k); which members are elastic may not
    W, C, D = (np.broadcast_to(a, eta.shape) for a in (W, C, D))
    elastic = D[0] == 0.0
    visc = ~elastic
    deta = np.zeros_like(eta)
    if not elastic.any():
        g = W / D
        p = (F + np.sum(eta * g * C, axis=-1)) / (g.sum(axis=-1) + y0)
        deta = (p[:, None] - C * eta) / D
        return p, deta
    comp = (W / C)[:, elastic].sum(axis=-1)
    p = np.sum(eta[:, elastic] * W[:, elastic], axis=-1) / comp
    if visc.any():
        deta[:, visc] = (p[:, None] - C[:, visc] * eta[:, visc]) / D[:, visc]
    rest = F - y0 * p - np.sum(deta[:, visc] * W[:, visc], axis=-1)
    pdot = rest / comp
    deta[:, elastic] = pdot[:, None] / C[:, elastic]
    return p, deta
