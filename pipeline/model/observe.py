"""Observing the discrete solution: one time level in, the total fields or the probe row out.

The total solution reported is

    η = η⁰⁰ + η⁰¹ + η¹⁰,   p − p_ref = p⁰⁰ + p⁰¹ + p¹⁰,   v_z = v_z⁰⁰ + v_z⁰¹ + v_z¹⁰,   v_r = v_r¹⁰,

with the terms of the corrections that are switched off left out (η¹⁰ and p¹⁰ only with the
consistent ε-correction; the paper's (5.6) has none).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .axial import AxialGrid
from .corrections import radial_velocity_nodes
from .coupled import CoupledSystem
from .ends import WindkesselEnd
from .problem import ModelOptions, Problem
from .radial import RadialMesh

__all__ = [
    "Level",
    "ProbeRow",
    "PROBE_COLUMNS",
    "probe_columns",
    "observe",
    "observe_probes",
    "observe_probe_rows",
    "EndsAtLevel",
    "LevelStack",
    "Observed",
]


class Observed(Protocol):
    """What observing a level needs of a simulation: its problem, discretisation and end
    data (:class:`~pipeline.model.simulation.Simulation` has them; the observer does not
    depend on how the levels were stepped)."""

    problem: Problem
    options: ModelOptions
    system: CoupledSystem
    axial: AxialGrid
    radial: RadialMesh
    dt: float
    level_y: tuple[float, ...]

    def level_offsets(self, ks, states: np.ndarray, correction: bool) -> np.ndarray:
        """b0 of Q_out = Y0 p − b0 of both ends at the levels ``ks`` [m³/s] (L, 2)."""
        ...

    def epsilon_end_pressures(self, vel_levels: np.ndarray) -> np.ndarray:
        """p¹⁰ of the consistent ε-correction at Dirichlet ends at L levels [Pa] (L, 2)."""
        ...


#: probe columns of every result, with their units in the name
PROBE_COLUMNS = (
    "time_s",
    "eta_mid_m",
    "diameter_mid_m",
    "pressure_inlet_pa",
    "pressure_mid_pa",
    "pressure_outlet_pa",
    "flow_inlet_m3_s",
    "flow_mid_m3_s",
    "flow_outlet_m3_s",
    "vz_axis_mid_m_s",
    "eta00_mid_m",
    "eta01_mid_m",
    "flow00_mid_m3_s",
    "flow01_mid_m3_s",
    "flow10_mid_m3_s",
    "eta10_mid_m",
)
#: extra columns, present when their condition stands at an end
WINDKESSEL_COLUMN = "windkessel_pressure_pa"


def probe_columns(sim: Observed) -> tuple[str, ...]:
    """The probe columns of a simulation: :data:`PROBE_COLUMNS`, and the Windkessel's
    capacitor pressure P_c − p_ref [Pa] when the outlet has one."""
    extra = (WINDKESSEL_COLUMN,) if isinstance(sim.problem.outlet, WindkesselEnd) else ()
    return PROBE_COLUMNS + extra


@dataclass
class Level:
    """The whole discrete solution at one time level k (the parts that are switched off are
    None). Arrays are the solver's own at the current level, copies otherwise.

    Attributes
    ----------
    k : int
        Step index; t = k Δt [s].
    ends : ndarray (2,)
        The prescribed pressures P_0, P_L of Dirichlet ends [Pa] (0 at flux ends).
    eta0 : ndarray (N_z+1,)
        η⁰⁰ [m].
    vel0 : ndarray (n_free, N_z)
        v_z⁰⁰ at the free radial nodes of every cell [m/s].
    eta1, vel1 : ndarray or None
        η⁰¹ [m] and the lifted v⁰¹ − g [m/s] of the δ-correction.
    v10 : ndarray (n_free, N_z) or None
        v_z¹⁰ of the ε-correction [m/s] (of either kind).
    g : ndarray (N_z,) or None
        Wall value of v⁰¹ at the cells [m/s].
    q : ndarray (N_z+1,) or None
        Pressure-law offset of (5.4) at the nodes [Pa].
    x0, x1 : ndarray (2,) or None
        End states of the zeroth order and of the δ-correction (a Windkessel's capacitor
        pressure [Pa]).
    eta10, x10 : ndarray or None
        η¹⁰ [m] and the end states of the consistent ε-correction (None for (5.6)).
    """

    k: int
    ends: np.ndarray
    eta0: np.ndarray
    vel0: np.ndarray
    eta1: np.ndarray | None = None
    vel1: np.ndarray | None = None
    v10: np.ndarray | None = None
    g: np.ndarray | None = None
    q: np.ndarray | None = None
    x0: np.ndarray | None = None
    x1: np.ndarray | None = None
    eta10: np.ndarray | None = None
    x10: np.ndarray | None = None

    def copy(self) -> Level:
        """A copy that owns its arrays."""

        def cp(a):
            return None if a is None else a.copy(order="K")

        return Level(
            self.k,
            cp(self.ends),
            cp(self.eta0),
            cp(self.vel0),
            cp(self.eta1),
            cp(self.vel1),
            cp(self.v10),
            cp(self.g),
            cp(self.q),
            cp(self.x0),
            cp(self.x1),
            cp(self.eta10),
            cp(self.x10),
        )


@dataclass
class LevelStack:
    """L levels stacked, the attributes of :class:`Level` with a leading level axis (the
    velocities (n_free, L, N_z)); the parts switched off are None (end states may be None
    and read as zeros)."""

    k: np.ndarray
    ends: np.ndarray
    eta0: np.ndarray
    vel0: np.ndarray
    eta1: np.ndarray | None = None
    vel1: np.ndarray | None = None
    v10: np.ndarray | None = None
    g: np.ndarray | None = None
    q: np.ndarray | None = None
    x0: np.ndarray | None = None
    x1: np.ndarray | None = None
    eta10: np.ndarray | None = None
    x10: np.ndarray | None = None

    @classmethod
    def of(cls, levels: list[Level] | LevelStack) -> LevelStack:
        """The levels stacked (a stack is returned as it is)."""
        if isinstance(levels, LevelStack):
            return levels
        first = levels[0]

        def rows(name: str, axis: int = 0):
            if getattr(first, name) is None:
                return None
            return np.stack([getattr(lv, name) for lv in levels], axis=axis)

        x = {n: _states(levels, n) if getattr(first, n) is not None else None for n in ("x0", "x1", "x10")}
        return cls(
            np.array([lv.k for lv in levels]),
            rows("ends"),
            rows("eta0"),
            rows("vel0", axis=1),
            rows("eta1"),
            rows("vel1", axis=1),
            rows("v10", axis=1),
            rows("g"),
            rows("q"),
            eta10=rows("eta10"),
            **x,
        )

    def __len__(self) -> int:
        return len(self.k)

    def states(self, name: str) -> np.ndarray:
        """End states ``name`` (x0, x1, x10) at the levels, zeros where there are none (L, 2)."""
        x = getattr(self, name)
        return np.zeros((len(self.k), 2)) if x is None else x

    def cells(self, name: str) -> np.ndarray:
        """A velocity (n_free, L·N_z), level-major columns."""
        v = getattr(self, name)
        return v.reshape(v.shape[0], -1)


@dataclass
class EndsAtLevel:
    """Pressure [Pa], outward flow [m³/s] and ∂η/∂t [m/s] at the two end nodes at L levels
    (each (L, 2))."""

    pressure: np.ndarray
    q_out: np.ndarray
    deta: np.ndarray


def zeroth_ends(
    sim: Observed, levels: list[Level] | LevelStack, flow0: np.ndarray, eta0: np.ndarray | None = None
) -> EndsAtLevel:
    """The zeroth order's end values at L levels (flux ends solved from their law);
    ``flow0`` (L, N_z) [m³/s]; ``eta0`` (L, N_z+1), the levels' η⁰⁰ stacked, if at hand."""
    st = LevelStack.of(levels)
    given = st.ends
    eta_ends = (st.eta0 if eta0 is None else eta0)[:, [0, -1]]
    b0 = sim.level_offsets(st.k, st.states("x0"), correction=False)
    p, q, d = sim.system.end_levels(eta_ends, flow0, given, sim.level_y, b0)
    return EndsAtLevel(p, q, d)


def _states(levels: list[Level], name: str) -> np.ndarray:
    return np.stack([getattr(lv, name) if getattr(lv, name) is not None else np.zeros(2) for lv in levels])


def delta_ends(
    sim: Observed,
    levels: list[Level] | LevelStack,
    flow1: np.ndarray,
    z0: EndsAtLevel,
    eta0: np.ndarray | None = None,
    eta1: np.ndarray | None = None,
    q: np.ndarray | None = None,
) -> EndsAtLevel:
    """The δ-correction's end values at L levels: p⁰¹ = 0 (or q with η⁰¹ = 0) at Dirichlet
    ends; at flux ends the forcing-free law with the pressure offset q and the mass source
    s = −η⁰⁰ ∂η⁰⁰/∂t / R of (5.3)."""
    R = sim.problem.vessel.radius_m
    st = LevelStack.of(levels)
    q_ends = (st.q if q is None else q)[:, [0, -1]]  # type: ignore[index]
    given = q_ends.copy() if sim.options.delta_boundary == "displacement" else np.zeros_like(q_ends)
    s_ends = -(st.eta0 if eta0 is None else eta0)[:, [0, -1]] * z0.deta / R
    b1 = sim.level_offsets(st.k, st.states("x1"), correction=True)
    eta1_ends = (st.eta1 if eta1 is None else eta1)[:, [0, -1]]  # type: ignore[index]
    p, qo, d = sim.system.end_levels(eta1_ends, flow1, given, sim.level_y, b1, q_ends, s_ends)
    return EndsAtLevel(p, qo, d)


def epsilon_ends(sim: Observed, levels: list[Level] | LevelStack, flow10: np.ndarray) -> EndsAtLevel:
    """The consistent ε-correction's end values at L levels: its Dirichlet pressure
    (:meth:`Simulation.epsilon_end_pressures`) at pressure ends, the forcing-free law at flux
    ends."""
    st = LevelStack.of(levels)
    given = sim.epsilon_end_pressures(st.vel0)
    b1 = sim.level_offsets(st.k, st.states("x10"), correction=True)
    eta10 = st.eta10[:, [0, -1]]  # type: ignore[index]
    p, q, d = sim.system.end_levels(eta10, flow10, given, sim.level_y, b1)
    return EndsAtLevel(p, q, d)


def observe(sim: Observed, lv: Level) -> dict[str, np.ndarray]:
    """The total solution at one level on the whole grid.

    Returns a dict, units in the keys: ``eta_m`` and ``pressure_pa`` (p − p_ref, nodes),
    ``flow_m3_s`` (cells), ``vz_m_s`` (all radial nodes × cells), ``vr_m_s`` (all radial nodes ×
    interior nodes) and the parts ``eta00_m``, ``eta01_m``, ``flow00_m3_s``, ``flow01_m3_s``,
    ``flow10_m3_s``.
    """
    sysm, R = sim.system, sim.problem.vessel.radius_m
    flow0 = sysm.flow(lv.vel0)
    e0 = zeroth_ends(sim, [lv], flow0[None])
    p0, _, deta0, _ = sysm.levels_diagnostics(lv.eta0[None], lv.vel0, e0.pressure)
    vz = sim.radial.full(lv.vel0)
    out = {
        "eta00_m": lv.eta0,
        "eta01_m": np.zeros_like(lv.eta0),
        "pressure_pa": p0[0].copy(),
        "flow00_m3_s": flow0,
        "flow01_m3_s": np.zeros_like(flow0),
        "flow10_m3_s": np.zeros_like(flow0),
    }
    out["vr_m_s"] = radial_velocity_nodes(sim.radial, sim.axial, vz, deta0[0])
    if lv.eta1 is not None and lv.vel1 is not None and lv.g is not None and lv.q is not None:
        lift = math.pi * R * R * lv.g
        source = -lv.eta0 * np.concatenate([[0.0], deta0[0], [0.0]]) / R
        deta1 = sysm.deta_dt(lv.vel1, extra_flux=lift, source=source)
        flow1 = sysm.flow(lv.vel1) + lift
        e1 = delta_ends(sim, [lv], flow1[None], e0)
        p1 = np.empty_like(lv.eta1)
        p1[1:-1] = sysm.C * lv.eta1[1:-1] + sysm.D * deta1 + lv.q[1:-1]
        p1[[0, -1]] = e1.pressure[0]
        out["eta01_m"] = lv.eta1
        out["pressure_pa"] += p1
        out["flow01_m3_s"] = flow1
        vz = vz + sim.radial.full(lv.vel1, wall=0.0) + lv.g[None, :]
    out["eta10_m"] = np.zeros_like(lv.eta0)
    if lv.v10 is not None:
        out["flow10_m3_s"] = sysm.flow(lv.v10)
        vz = vz + sim.radial.full(lv.v10)
    if lv.v10 is not None and lv.eta10 is not None:
        deta10 = sysm.deta_dt(lv.v10)
        p10 = sysm.C * lv.eta10 + 0.0
        p10[1:-1] += sysm.D * deta10
        p10[[0, -1]] = epsilon_ends(sim, [lv], out["flow10_m3_s"][None]).pressure[0]
        out["eta10_m"] = lv.eta10
        out["pressure_pa"] += p10
    out["eta_m"] = out["eta00_m"] + out["eta01_m"] + out["eta10_m"]
    out["flow_m3_s"] = out["flow00_m3_s"] + out["flow01_m3_s"] + out["flow10_m3_s"]
    out["vz_m_s"] = vz
    return out


@dataclass
class ProbeRow:
    """The probes at one level, labelled.

    Attributes
    ----------
    values : dict of str -> float
        The :func:`probe_columns` by name (units in the names).
    r_m : ndarray (N_r,)
        The radial nodes [m].
    vz_mid_m_s, vr_mid_m_s : ndarray (N_r,)
        The mid-tube profiles v_z(r), v_r(r) [m/s].
    """

    values: dict[str, float]
    r_m: np.ndarray
    vz_mid_m_s: np.ndarray
    vr_mid_m_s: np.ndarray


def observe_probes(sim: Observed, lv: Level) -> ProbeRow:
    """The probe row and the mid-tube profiles at one level (:func:`observe_probe_rows` for
    one level)."""
    rows, vz, vr = observe_probe_rows(sim, [lv])
    return ProbeRow(dict(zip(probe_columns(sim), rows[0].tolist(), strict=True)), sim.radial.r.copy(), vz[0], vr[0])


def observe_probe_rows(sim: Observed, levels: list[Level] | LevelStack) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The probe rows (columns :func:`probe_columns`) and the mid-tube profiles v_z(r),
    v_r(r) at L levels at once: (L, n_columns), (L, N_r), (L, N_r).

    Only the two cells around z = L/2 are expanded to profiles. The flows at the ends are the
    boundary flows of flux ends (exactly the prescribed Q at a flow end), extrapolated from
    the cells at Dirichlet ends; the paper's ε-correction's flow is extrapolated at both (5.6
    has no end condition), the consistent one's obeys each end's law.
    """
    sysm, ax, rad = sim.system, sim.axial, sim.radial
    j = ax.mid
    R = sim.problem.vessel.radius_m
    levels = LevelStack.of(levels)
    n = len(levels)
    nz = ax.n_cells
    two = slice(j - 1, j + 1)
    cells = levels.cells

    def flows(vel):
        return (sysm.m2pi @ vel).reshape(n, nz)

    def mid_profiles(vel):  # (N_r, L, 2): the two cells around z = L/2 at every level
        v = vel.reshape(vel.shape[0], n, nz)[:, :, two]
        return rad.full(v.reshape(v.shape[0], -1)).reshape(rad.n_nodes, n, 2)

    eta0 = levels.eta0
    vel0 = cells("vel0")
    q00 = flows(vel0)
    e0 = zeroth_ends(sim, levels, q00, eta0)
    vol_j = ax.volume[j]
    deta0 = (q00[:, j - 1] - q00[:, j]) / (2 * math.pi * R * vol_j)
    p = sysm.C * eta0[:, j] + sysm.D * deta0
    p_ends = e0.pressure.copy()
    q_out = e0.q_out.copy()
    vz = mid_profiles(vel0)
    # v_r of (5.5) at the mid node: the pairs of cells side by side, every other column used
    deta_pairs = np.zeros(2 * n - 1)
    deta_pairs[::2] = deta0
    vr = radial_velocity_nodes(rad, ax, vz.reshape(rad.n_nodes, 2 * n), deta_pairs)[:, ::2].T
    eta01 = np.zeros(n)
    eta10 = np.zeros(n)
    q01 = np.zeros_like(q00)
    q10 = np.zeros_like(q00)
    wk = levels.states("x0")[:, 1]
    lv0 = levels
    if lv0.eta1 is not None and lv0.vel1 is not None and lv0.g is not None and lv0.q is not None:
        eta1, g, q = lv0.eta1, lv0.g, lv0.q
        vel1 = cells("vel1")
        q01 = flows(vel1) + math.pi * R * R * g
        deta1 = (q01[:, j - 1] - q01[:, j]) / (2 * math.pi * R * vol_j) - eta0[:, j] * deta0 / R
        p += sysm.C * eta1[:, j] + sysm.D * deta1 + q[:, j]
        eta01 = eta1[:, j]
        vz = vz + mid_profiles(vel1) + g[None, :, two]
        e1 = delta_ends(sim, levels, q01, e0, eta0, eta1, q)
        p_ends += e1.pressure
        q_out += e1.q_out
        if lv0.x1 is not None:
            wk = wk + levels.states("x1")[:, 1]
    if lv0.v10 is not None:
        v10 = cells("v10")
        q10 = flows(v10)
        vz = vz + mid_profiles(v10)
        if lv0.eta10 is not None:  # the consistent ε-correction: its own wall and end laws
            eta10 = lv0.eta10[:, j]
            p += sysm.C * eta10 + sysm.D * (q10[:, j - 1] - q10[:, j]) / (2 * math.pi * R * vol_j)
            e10 = epsilon_ends(sim, levels, q10)
            p_ends += e10.pressure
            q_out += e10.q_out
            if lv0.x10 is not None:
                wk = wk + levels.states("x10")[:, 1]
        else:
            q_out[:, 0] -= 1.5 * q10[:, 0] - 0.5 * q10[:, 1]
            q_out[:, 1] += 1.5 * q10[:, -1] - 0.5 * q10[:, -2]
    flow = q00 + q01 + q10
    eta = eta0[:, j] + eta01 + eta10
    cols = {
        "time_s": levels.k * sim.dt,
        "eta_mid_m": eta,
        "diameter_mid_m": 2.0 * (R + eta),
        "pressure_inlet_pa": p_ends[:, 0],
        "pressure_mid_pa": p,
        "pressure_outlet_pa": p_ends[:, 1],
        "flow_inlet_m3_s": -q_out[:, 0],
        "flow_mid_m3_s": 0.5 * (flow[:, j - 1] + flow[:, j]),
        "flow_outlet_m3_s": q_out[:, 1],
        "vz_axis_mid_m_s": 0.5 * (vz[0, :, 0] + vz[0, :, 1]),
        "eta00_mid_m": eta0[:, j],
        "eta01_mid_m": eta01,
        "flow00_mid_m3_s": 0.5 * (q00[:, j - 1] + q00[:, j]),
        "flow01_mid_m3_s": 0.5 * (q01[:, j - 1] + q01[:, j]),
        "flow10_mid_m3_s": 0.5 * (q10[:, j - 1] + q10[:, j]),
        "eta10_mid_m": eta10,
        WINDKESSEL_COLUMN: wk,
    }
    rows = np.column_stack([cols[c] for c in probe_columns(sim)])
    return rows, 0.5 * (vz[:, :, 0] + vz[:, :, 1]).T, vr
