"""The mass balance and the flow-end residual of a run's total solution: verification metrics
(consistency checks of the scheme and of the corrections, not validations).

Mass balance
    Every problem of the expansion conserves mass node by node: summed over the interior nodes,
    the discrete mass equations of one Crank–Nicolson step telescope to

        Δt (Q_first^{n+1/2} − Q_last^{n+1/2}) = ΔV,   V = Σ_interior vol (2πR η + π (η⁰⁰)²),

    where Q^{n+1/2} of a cell is the mean of its two levels (Q is linear in the profile, and the
    δ-correction's lifted wall flow π R² g is taken at the midpoint), η is the total
    displacement and the π (η⁰⁰)² term is the storage of the δ-correction's mass source
    −∂(η⁰⁰)²/∂t/(2R). The zeroth order, the δ-correction and the consistent ε-correction each
    satisfy it to round-off; the paper's ε-correction (5.6) adds a flow with no storage and
    breaks it. The residual over a window of whole steps, divided by the window's duration and
    the flow's amplitude, is :attr:`CycleBalance.mass_balance`.

Flow-end residual
    The total flow at a flow end minus the prescribed one, relative to the prescribed
    amplitude: zero to round-off when every part obeys the end's law (the corrections with the
    law without forcing, Q = 0).
"""

from __future__ import annotations

import math

import numpy as np

from .coupled import CoupledSystem
from .ends import EndCondition
from .observe import Level

__all__ = ["CycleBalance", "MovingBalance", "flow_end_residual"]


class CycleBalance:
    """Collects, level by level, the total flows of the first and last cells and the stored
    volume of the interior nodes, and gives the mass balance over a window of whole steps.

    Parameters
    ----------
    system : CoupledSystem
        The expansion's operator (its grid, radius and time step).
    """

    #: levels held before their flows, volumes and norms are computed together, one array
    #: operation for the batch instead of some twenty small ones per level (which cost as much
    #: as the step); a bound on the floats held keeps a fine grid's memory small
    BATCH_LEVELS, BATCH_FLOATS = 256, 1 << 21

    def __init__(self, system: CoupledSystem) -> None:
        self.sysm, self.dt = system, system.dt
        R = system.R
        self._vol = system.axial.volume[1:-1]
        self._two_pi_r, self._pi_r2 = 2.0 * math.pi * R, math.pi * R * R
        self.levels: dict[int, tuple[float, float, float]] = {}
        #: ‖v‖ of each part over the whole grid at the recorded levels (zeroth, δ, ε) [m/s·m]
        self.norms: dict[int, tuple[float, float, float]] = {}
        self._pending: list[Level] = []
        self._mass = system.radial.combination(1.0, 0.0)
        # a dense M (the spectral basis) as Lᵀ of M = L Lᵀ: ‖v‖² = |Lᵀ v|², one product and
        # one dot per norm (three norms at every level of the window)
        dense = getattr(self._mass, "matrix", None)
        self._mass_lt = None if dense is None else np.linalg.cholesky(dense).T

    def add(self, lv: Level) -> None:
        """Record one level: its k, total first/last cell flows [m³/s] and stored volume
        [m³/m·m], computed with the next ones (:meth:`flush`); its arrays must not change
        afterwards (the schedules yield copies)."""
        self._pending.append(lv)
        if len(self._pending) * lv.vel0.size * 3 >= self.BATCH_FLOATS or len(self._pending) >= self.BATCH_LEVELS:
            self.flush()

    def forget(self, k: int) -> None:
        """Drop level k (older than any window the run will judge)."""
        if self._pending and self._pending[0].k <= k:
            self.flush()
        self.levels.pop(k, None)
        self.norms.pop(k, None)

    def flush(self) -> None:
        """The flows, volumes and norms of the levels added since the last flush, together."""
        lvs, self._pending = self._pending, []
        if not lvs:
            return
        first = lvs[0]

        def stack(part: str, inner: bool = False) -> np.ndarray:  # (L, ...) of one part
            return np.stack([getattr(lv, part)[1:-1] if inner else getattr(lv, part) for lv in lvs])

        vel0, eta0 = stack("vel0"), stack("eta0", inner=True)  # (L, n_free, N_z), (L, interior nodes)
        flow = self._end_flows(vel0)  # (L, 2)
        eta = eta0.copy()
        zero = np.zeros(len(lvs))
        store, n1, n10 = zero, zero, zero
        if first.vel1 is not None and first.eta1 is not None and first.g is not None:
            vel1, g = stack("vel1"), stack("g")
            flow = flow + self._end_flows(vel1) + self._pi_r2 * g[:, [0, -1]]
            eta += stack("eta1", inner=True)
            store = math.pi * ((eta0**2) @ self._vol)
            n1 = self._norms(vel1 + g[:, None, :])
        if first.v10 is not None:
            v10 = stack("v10")
            flow = flow + self._end_flows(v10)
            n10 = self._norms(v10)
        n0 = self._norms(vel0)
        if first.eta10 is not None:
            eta += stack("eta10", inner=True)
        volume = self._two_pi_r * (eta @ self._vol) + store
        for i, lv in enumerate(lvs):
            self.norms[lv.k] = (float(n0[i]), float(n1[i]), float(n10[i]))
            self.levels[lv.k] = (float(flow[i, 0]), float(flow[i, 1]), float(volume[i]))

    def _end_flows(self, vel: np.ndarray) -> np.ndarray:
        """Q of the first and last cells at L levels (L, 2) [m³/s] from (L, n_free, N_z)."""
        return np.einsum("f,lfe->le", self.sysm.m2pi, vel[:, :, [0, -1]])

    def _norms(self, vel: np.ndarray) -> np.ndarray:
        """(Σ_cells v·M v)^½ of free radial values at L levels (L, n_free, N_z) → (L,) (the wall
        value of the δ-correction's lifted profile is left out: a norm for sizes, not an exact
        integral)."""
        if self._mass_lt is None:
            n_l, n_f, n_z = vel.shape
            cols = np.asfortranarray(vel.transpose(1, 0, 2).reshape(n_f, n_l * n_z))
            sq = (cols * self._mass.matvec(cols)).reshape(n_f, n_l, n_z).sum(axis=(0, 2))
            return np.sqrt(np.maximum(sq, 0.0))
        w = np.matmul(self._mass_lt, vel)
        return np.sqrt(np.einsum("lfc,lfc->l", w, w))

    def profile_sizes(self, k_start: int, k_end: int) -> dict[str, float]:
        """max over the window's levels of ‖v_c‖ over max of ‖v⁰⁰‖, per correction [-]."""
        self.flush()
        rows = np.array([self.norms[k] for k in range(k_start, k_end + 1) if k in self.norms])
        if not rows.size or rows[:, 0].max() == 0:
            return {}
        top = rows.max(axis=0)
        return {"delta": float(top[1] / top[0]), "epsilon": float(top[2] / top[0])}

    def mass_balance(self, k_start: int, k_end: int) -> float | None:
        """(∫(Q_first − Q_last) dt − ΔV) over the steps k_start … k_end, divided by the window's
        duration and the amplitude of Q_first (its range, or its largest magnitude for a
        steady flow) [-]; None when a level of the window was not recorded."""
        self.flush()
        ks = range(k_start, k_end + 1)
        if k_end <= k_start or any(k not in self.levels for k in ks):
            return None
        rows = np.array([self.levels[k] for k in ks])
        net = rows[:, 0] - rows[:, 1]
        moved = self.dt * float(np.sum(0.5 * (net[:-1] + net[1:])))
        stored = float(rows[-1, 2] - rows[0, 2])
        scale = float(np.ptp(rows[:, 0])) or float(np.abs(rows[:, 0]).max()) or 1.0
        return (moved - stored) / ((k_end - k_start) * self.dt * scale)


class MovingBalance(CycleBalance):
    """The mass balance of the free-boundary formulation: the stored volume of the active nodes,
    Σ V_j π (R + η⁰_j)² (+ Σ V_j 2π (R + η⁰_j) η¹_j of the consistent ε-correction, its
    linearisation), against the flows into the first and out of the last active volume over
    each step at the step's midpoint (the scheme's own flows, which its volume balance
    telescopes to the solves' tolerance; the levels' flows differ from them by O(Δt²) on the
    moving domain). The paper's (4.26) adds its flow with no storage and breaks it.

    Parameters
    ----------
    sim : FreeBoundary
        The simulation; :meth:`add` reads the flows of its last step, so a level is added
        right after the step that made it.
    """

    def __init__(self, sim) -> None:
        self.sim, self.dt = sim, sim.dt
        self._sl = slice(sim.lo, sim.hi)
        self._vol = sim.axial.volume[self._sl]
        self._mass = sim.Mh
        self.levels = {}
        self.norms = {}
        self._pending = []  # every level is taken as it is added (it reads the step just made)

    def add(self, lv: Level) -> None:
        sim = self.sim
        eta = lv.eta0[self._sl]
        stored = math.pi * float(self._vol @ (sim.R + eta) ** 2)
        if lv.eta10 is not None:
            stored += 2.0 * math.pi * float(self._vol @ ((sim.R + eta) * lv.eta10[self._sl]))
        flows = (math.nan, math.nan)
        s = sim.last_step
        if lv.k == sim.n and lv.k > 0 and s:
            first, last = sim.step_end_flows()
            if "q1_mid_m3_s" in s:  # the ε-correction's
                q1 = s["q1_mid_m3_s"]
                y0, y1 = sim.flux
                if "p1_mid_pa" in s:  # consistent: its own end laws
                    p1, b1 = s["p1_mid_pa"], s["offsets1_m3_s"]
                    first += q1[0] if y0 is None else b1[0] - y0 * p1[0]
                    last += q1[-1] if y1 is None else y1 * p1[-1] - b1[1]
                else:
                    first, last = first + q1[0], last + q1[-1]
            flows = (float(first), float(last))
        self.levels[lv.k] = (*flows, stored)
        a = sim.cell_radius(lv.eta0)
        self.norms[lv.k] = (self._norm(lv.vel0 * a), 0.0, 0.0 if lv.v10 is None else self._norm(lv.v10 * a))

    def _norm(self, w: np.ndarray) -> float:
        """(Σ_cells wᵀ M w)^½ of a·v at the free mapped nodes: the profile's norm on the moving section."""
        return math.sqrt(max(float(np.sum(w * (self._mass @ w))), 0.0))

    def mass_balance(self, k_start: int, k_end: int) -> float | None:
        """(Σ Δt (Q_first − Q_last) over the steps − ΔV) over the steps k_start … k_end, divided
        by the window's duration and the amplitude of Q_first [-]; None when a step of the
        window was not recorded right after it was taken."""
        ks = range(k_start, k_end + 1)
        if k_end <= k_start or any(k not in self.levels for k in ks):
            return None
        rows = np.array([self.levels[k] for k in ks])
        if not np.all(np.isfinite(rows[1:, :2])):
            return None
        moved = self.dt * float(np.sum(rows[1:, 0] - rows[1:, 1]))
        stored = float(rows[-1, 2] - rows[0, 2])
        scale = float(np.ptp(rows[1:, 0])) or float(np.abs(rows[1:, 0]).max()) or 1.0
        return (moved - stored) / ((k_end - k_start) * self.dt * scale)


def flow_end_residual(
    ends: tuple[EndCondition, EndCondition], time_s: np.ndarray, probes: dict[str, np.ndarray]
) -> float | None:
    """max |total flow − prescribed flow| at the flow ends (inlet, outlet) over the given output
    times, relative to the prescribed flow's largest magnitude [-]; None without a flow end."""
    worst = None
    for e, column in zip(ends, ("flow_inlet_m3_s", "flow_outlet_m3_s"), strict=True):
        if getattr(e, "name", None) != "flow":
            continue
        given = np.asarray(e.waveform(np.asarray(time_s, dtype=float))).astype(float)  # type: ignore[attr-defined]
        scale = float(np.abs(given).max()) or 1.0
        r = float(np.abs(probes[column] - given).max()) / scale
        worst = r if worst is None else max(worst, r)
    return worst
