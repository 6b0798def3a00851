"""The δ-correction (5.3)–(5.4) and the consistent ε-correction on a network: their data from
the zeroth order's levels, on the network's numbering (:class:`~pipeline.model.network.Numbering`).

Each correction is the zeroth order's problem with sources and its ends' laws without
forcing (:mod:`pipeline.model.corrections` gives the derivation on one vessel). Every source
is local, so on a network it is the single vessel's, node by node and cell by cell:

    δ   s = −(1/(2R_k)) ∂(η⁰⁰_k)²/∂t,  q = −(η⁰⁰_k/R_k) p⁰⁰ (``pressure_law = "deformed"``),
        v⁰¹(R) = g = −η⁰⁰ ∂v⁰⁰/∂r|_R (lifted: e = ρ ∂g/∂t, the extra flow π R² g);
    ε   f = −ρ (v_r⁰⁰ ∂_r v_z⁰⁰ + v_z⁰⁰ ∂_z v_z⁰⁰), ∂_z v_z⁰⁰ within each vessel (one-sided at
        its two end cells: the velocity is not continuous through a junction, where the
        cross-section changes).

At a junction, the members k of node J keep their own η_k, so their own q_k and s_k; the
correction's pressure is the junction's one unknown and its flow is conserved there:

    p¹ continuous:   p¹_J = C_k η¹_k + D_k ∂η¹_k/∂t + q_k   for every member k,
    flow conserved:  Σ_k W_k (∂η¹_k/∂t − s_k) = (flow in) − (flows out),

the zeroth order's junction law applied to the correction's fields (no forcing: the
junction has no data of its own), exactly as at a vessel's end the corrections obey the
end's law without forcing. The sum of the orders then meets both laws to round-off. With
``junction = "total-pressure"`` the ε-correction's law there is p¹⁰_k + ρ⟨v⁰⁰_k²⟩/2 = p¹⁰_J
(:func:`junction_dynamic_offsets`, :func:`junction_static_gradients`; ``docs/model.md``).

The radial arithmetic is the zeroth order's, in each vessel's unit basis (the vessels of a
:class:`~pipeline.model.network_operator.RadialGroup` share one): for a cell of radius R,
M_R = R² M₁ and m_R = R² m₁, so v_r ∂_r v is R-free on the unit nodes and a load is R² times
its unit load (:meth:`NetworkOperator.modal_load` turns it into modes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .axial import AxialGrid
from .corrections import radial_velocity_cells
from .network_operator import NetworkOperator

__all__ = [
    "NetworkCorrectionData",
    "convective_modal_loads",
    "delta_level_data",
    "delta_step_sources",
    "dynamic_pressures",
    "full_profiles",
    "junction_dynamic_offsets",
]


@dataclass
class NetworkCorrectionData:
    """One correction's data for the K steps between L = K + 1 levels.

    Attributes
    ----------
    src : dict of str -> ndarray
        Per-step sources, first axis = step (:meth:`NetworkOperator.step`'s ``src``).
    p_mid, p_new : ndarray (K, N_d)
        Dirichlet pressures of the correction at t^{n+1/2} and t^{n+1} [Pa].
    p_levels : ndarray (L, N_d)
        The same at the levels [Pa] (for observing them).
    g, q, s : ndarray (L, …) or None
        The δ data at the levels: wall value [m/s] (N_c), pressure offset [Pa] (N_n) (None
        with the linear law) and mass source [m/s] (N_n).
    """

    src: dict
    p_mid: np.ndarray
    p_new: np.ndarray
    p_levels: np.ndarray
    g: np.ndarray | None = None
    q: np.ndarray | None = None
    s: np.ndarray | None = None


def full_profiles(op: NetworkOperator, w: np.ndarray) -> np.ndarray:
    """v_z at all radial nodes of every cell [m/s] from modal velocities (…, n_free, N_c)
    → (…, N_r, N_c) (zero at the wall with no-slip), N_r the most nodes of any vessel: a
    cell's column holds its values at its own vessel's unit nodes, zeros beyond them."""
    if op.uniform:
        v = np.einsum("ri,...ic->...rc", op.phi, w)
        nr = op.basis.n_nodes
        if v.shape[-2] == nr:
            return v
        out = np.zeros(v.shape[:-2] + (nr, v.shape[-1]))
        out[..., : v.shape[-2], :] = v
        return out
    out = np.zeros(w.shape[:-2] + (max(g.n_nodes for g in op.groups), w.shape[-1]))
    for g in op.groups:
        nf, c = g.n_free, g.cells
        out[..., :nf, c] = np.einsum("ri,...ic->...rc", g.phi, w[..., :nf, c])
    return out


def delta_level_data(
    op: NetworkOperator, eta0: np.ndarray, w0: np.ndarray, p0: np.ndarray, deta0: np.ndarray, pressure_law: str
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """The δ data at L levels of the zeroth order (the single vessel's
    :func:`~pipeline.model.corrections.delta_inputs`, node by node and cell by cell).

    Parameters
    ----------
    eta0 : ndarray (L, N_n)  η⁰⁰ [m]
    w0 : ndarray (L, n_free, N_c)  modal v⁰⁰ [m/s]
    p0, deta0 : ndarray (L, N_n)  p⁰⁰ [Pa] and ∂η⁰⁰/∂t [m/s] at every node

    Returns
    -------
    g (L, N_c) [m/s], q (L, N_n) [Pa] or None (``pressure_law = "linear"``), and the level
    form of the mass source, s = −η⁰⁰ ∂η⁰⁰/∂t / R (L, N_n) [m/s].
    """
    num = op.num
    grad = (p0[:, num.right] - p0[:, num.left]) / op.dz
    eta_c = 0.5 * (eta0[:, num.left] + eta0[:, num.right])
    g = -eta_c * op.wall_shear_rate(w0, grad)
    q = -eta0 * p0 / op.R_node if pressure_law == "deformed" else None
    return g, q, -eta0 * deta0 / op.R_node


def delta_step_sources(
    op: NetworkOperator, eta0: np.ndarray, g: np.ndarray, q: np.ndarray | None
) -> dict[str, np.ndarray]:
    """The δ-correction's sources of the K steps between L levels (the single vessel's
    :func:`~pipeline.model.corrections.delta_sources`, Crank–Nicolson midpoints): ``s``
    −Δ(η⁰⁰)²/(2RΔt), ``e`` ρΔg/Δt, ``flux`` πR²g at the midpoint, ``q`` and ``q_new``."""
    out = {
        "s": -(eta0[1:] ** 2 - eta0[:-1] ** 2) / (2.0 * op.R_node * op.dt),
        "e": op.rho * (g[1:] - g[:-1]) / op.dt,
        "flux": math.pi * op.R_cell**2 * 0.5 * (g[:-1] + g[1:]),
    }
    if q is not None:
        out["q"], out["q_new"] = 0.5 * (q[:-1] + q[1:]), q[1:]
    return out


def convective_modal_loads(op: NetworkOperator, axials: list[AxialGrid], w0: np.ndarray) -> np.ndarray:
    """The ε-correction's convective load of the K steps between L levels of v⁰⁰ (L, n_free,
    N_c), as modal increments (K, n_free, N_c) [m/s] (the single vessel's
    :func:`~pipeline.model.corrections.convective_loads`: the mean of the two levels' loads)."""
    num = op.num
    L = w0.shape[0]
    v = np.moveaxis(full_profiles(op, w0), 0, 1)  # (N_r, L, N_c)
    dz = np.empty_like(v)
    for k, ax in enumerate(axials):
        cs = num.vessel_cells(k)
        dz[:, :, cs] = ax.cell_derivative(v[:, :, cs])
    load = np.zeros((op.a.shape[0], L, num.n_cells))
    for g in op.groups:  # each group on its own unit nodes
        basis, c = g.basis, g.cells
        nr = basis.n_nodes
        gv, gdz = v[:nr, :, c], dz[:nr, :, c]
        flat_v, flat_dz = gv.reshape(nr, -1), gdz.reshape(nr, -1)
        # on the unit nodes: v_r/R and R ∂_r, whose product is the physical v_r ∂_r v
        vr = radial_velocity_cells(basis, flat_dz)
        f = -op.rho * (vr * basis.gradient_nodes(flat_v) + flat_v * flat_dz)
        load[: basis.n_free, :, c] = basis.full_mass_matvec(f).reshape(basis.n_free, L, -1) * op.R_cell[c] ** 2
    mid = 0.5 * (load[:, :-1] + load[:, 1:])
    return op.modal_load(np.moveaxis(mid, 1, 0))


def dynamic_pressures(op: NetworkOperator, w0: np.ndarray) -> np.ndarray:
    """−ρ⟨v_z⁰⁰²⟩/2 at every Dirichlet end at L levels [Pa] (L, N_d): the O(ε) part of the
    pressure where (3.5) prescribes p + ρv²/2 (``epsilon_boundary = "total"``; the single
    vessel's :func:`~pipeline.model.corrections.dynamic_end_pressure`, the profile
    extrapolated to the end node from its vessel's two nearest cells)."""
    num = op.num
    out = np.zeros((w0.shape[0], num.n_dirichlet))
    # ⟨v²⟩ = (2/R²)∫v² r dr = 2 vᵀM₁v = 2|w|² in the M₁-orthonormal modes
    for i, (node, _, _) in enumerate(op.dir_ends):
        v = int(np.searchsorted(num.node_start, node, side="right")) - 1
        cs = num.vessel_cells(v)
        first = node == num.node_start[v]
        c0, c1 = (cs.start, cs.start + 1) if first else (cs.stop - 1, cs.stop - 2)
        w_end = 1.5 * w0[:, :, c0] - 0.5 * w0[:, :, c1] if cs.stop - cs.start > 1 else w0[:, :, c0]
        out[:, i] = -0.5 * op.rho * 2.0 * np.sum(w_end**2, axis=1)
    return out


def junction_members(op: NetworkOperator) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every junction member's end node, its end cell, the cell next to it and the sign with
    which the node's pressure enters the end cell's gradient (+1 at a parent's outlet, −1 at a
    daughter's inlet)."""
    num = op.num
    flux_pids = {pid for _, pid, _ in op.flux_ends}
    nodes, cells, nexts, signs = [], [], [], []
    for g, members in zip(num.group_pid, num.groups, strict=True):
        if int(g) in flux_pids or len(members) < 2:
            continue
        for node in members:
            v = int(np.searchsorted(num.node_start, node, side="right")) - 1
            cs = num.vessel_cells(v)
            first = node == num.node_start[v]
            nodes.append(int(node))
            cells.append(cs.start if first else cs.stop - 1)
            nexts.append(cs.start + 1 if first else cs.stop - 2)
            signs.append(-1.0 if first else 1.0)
    return (np.array(nodes, dtype=int), np.array(cells, dtype=int), np.array(nexts, dtype=int), np.array(signs))


def junction_dynamic_offsets(op: NetworkOperator, w0: np.ndarray) -> np.ndarray:
    """ρ⟨v_z⁰⁰²⟩/2 at every junction member's end node at L levels [Pa] (L, N_n), zero at
    every other node: how far below the junction's pressure each member's static p¹⁰ lies
    where ``junction = "total-pressure"`` makes p¹⁰ + ρ⟨v⁰⁰²⟩/2 continuous (the O(ε) part of
    the total pressure's continuity; the profile extrapolated to the end node from the
    member's two nearest cells, as at an end with ``epsilon_boundary = "total"``)."""
    nodes, cells, nexts, _ = junction_members(op)
    out = np.zeros((w0.shape[0], op.num.n_nodes))
    w_end = 1.5 * w0[:, :, cells] - 0.5 * w0[:, :, nexts]
    out[:, nodes] = op.rho * np.sum(w_end**2, axis=1)  # ρ⟨v²⟩/2 = ρ|w|² (M₁-orthonormal modes)
    return out


def junction_static_gradients(op: NetworkOperator, q_mid: np.ndarray) -> np.ndarray:
    """The cell forcing (K, N_c) [Pa/m] that turns the junction's pressure into each member's
    static pressure p_J − q_k in the gradient of the member's end cell (the momentum equation
    is driven by the static pressure; the junction's unknown is the total)."""
    nodes, cells, _, signs = junction_members(op)
    out = np.zeros((q_mid.shape[0], op.num.n_cells))
    out[:, cells] = -signs * q_mid[:, nodes] / op.dz[cells]
    return out
