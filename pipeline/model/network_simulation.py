"""One simulation of a network: the zeroth-order problem and its δ- and consistent
ε-corrections (:mod:`~pipeline.model.network_corrections`) stepped by the coupled
Crank–Nicolson scheme (:mod:`~pipeline.model.network_operator`) from rest or from their
periodic states (:mod:`~pipeline.model.network_periodic`), observed per vessel with the
single vessel's probes, profiles and fields (:class:`VesselResult`): the total solution,
the sum of the orders switched on (as :mod:`~pipeline.model.observe` for one vessel), its
parts in the ``*00*``, ``*01*``, ``*10*`` columns, and per vessel the verification of the
total (mass balance over the last cycle, flow-end residual) and the regime guard.

Per vessel the probes are those of one vessel (:data:`~pipeline.model.observe.PROBE_COLUMNS`,
the Windkessel's capacitor pressure at a leaf that has one) and ``eta_inlet_m``,
``eta_outlet_m``. At a junction every member's end shows the junction's pressure (less its
dynamic pressure's share with ``junction = "total-pressure"``) and its own displacement and
end flow; the end flows are the flows through the end sections (the cell's
flow less the half end volume's storage), so the parent's outlet flow is the sum of its
daughters' inlet flows at every level to round-off.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from . import validity
from .axial import AxialGrid
from .balance import flow_end_residual
from .ends import WindkesselEnd
from .errors import ParameterError, SimulationError
from .junction import level_relation
from .network import NetworkProblem, Segment
from .network_corrections import (
    NetworkCorrectionData,
    convective_modal_loads,
    delta_level_data,
    delta_step_sources,
    dynamic_pressures,
    junction_dynamic_offsets,
    junction_static_gradients,
)
from .network_operator import NetworkOperator, vessel_radial_nodes
from .network_orbit import NetworkOrbit
from .network_periodic import PeriodSweep, periodic_network_state
from .observe import PROBE_COLUMNS, WINDKESSEL_COLUMN
from .problem import NETWORK_CORRECTIONS, PERIODIC_SOLUTIONS, ModelOptions, Numerics
from .simulation import PERIODICITY_COLUMNS, PROBE_FLOWS, PROBE_PRESSURES, cycle_change

__all__ = [
    "NetworkSimulation",
    "NetworkResult",
    "VesselResult",
    "network_probe_columns",
    "vessel_regime",
    "network_verification",
    "worst_change",
    "END_ETA_COLUMNS",
]

#: the columns a vessel of a network adds to the single vessel's
END_ETA_COLUMNS = ("eta_inlet_m", "eta_outlet_m")


def network_probe_columns(segment: Segment) -> tuple[str, ...]:
    """The probe columns of one vessel of a network (units in the names)."""
    extra = (WINDKESSEL_COLUMN,) if isinstance(segment.outlet, WindkesselEnd) else ()
    return PROBE_COLUMNS + extra + END_ETA_COLUMNS


@dataclass
class VesselResult:
    """The arrays of one vessel of a network run, named as a single vessel's
    (:class:`~pipeline.model.simulation.SimulationResult`); SI units, pressures relative to
    the network's reference pressure."""

    segment: Segment
    time_s: np.ndarray
    probes: dict[str, np.ndarray]
    r_m: np.ndarray
    z_m: np.ndarray
    zc_m: np.ndarray
    vz_mid_m_s: np.ndarray
    vr_mid_m_s: np.ndarray
    eta_zt_m: np.ndarray
    field_time_s: np.ndarray
    eta_field_m: np.ndarray
    pressure_field_pa: np.ndarray
    vz_field_m_s: np.ndarray
    vr_field_m_s: np.ndarray
    cells: int
    regime: dict = field(default_factory=dict)
    r_mid_m: np.ndarray | None = None
    verification: dict = field(default_factory=dict)


@dataclass
class NetworkResult:
    """The outcome of a network run: per vessel (``vessels[name]``), and for the whole."""

    problem: NetworkProblem
    numerics: Numerics
    options: ModelOptions
    time_s: np.ndarray
    vessels: dict[str, VesselResult]
    wall_time_s: float = 0.0
    steps: int = 0
    periodicity: dict = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    cells: dict[str, int] = field(default_factory=dict)
    verification: dict = field(default_factory=dict)


@dataclass
class PartLevel:
    """One part of the solution (the zeroth order or a correction) at one level: η (N_n,)
    [m], modal velocities (n_free, N_c) [m/s], end states (N_s,) [Pa], its Dirichlet
    pressures (N_d,) [Pa] (None: the zeroth order's data) and the δ data g, q, s at the level
    (:func:`~pipeline.model.network_corrections.delta_level_data`)."""

    eta: np.ndarray
    w: np.ndarray
    x: np.ndarray
    p_dir: np.ndarray | None = None
    g: np.ndarray | None = None
    q: np.ndarray | None = None
    s: np.ndarray | None = None

    def copy(self) -> PartLevel:
        def cp(a):
            return None if a is None else np.array(a, copy=True)

        return PartLevel(*(cp(getattr(self, k)) for k in ("eta", "w", "x", "p_dir", "g", "q", "s")))


#: the memory the corrections' periodic start may hold for one period's data [bytes]
MAX_PERIOD_BYTES = 2e9


class NetworkSimulation:
    """The reduced model's expansion on a network: the zeroth order and its corrections.

    Parameters
    ----------
    problem : NetworkProblem
    numerics : Numerics
        Time step, durations, radial basis and nodes (every vessel's unless
        ``radial_nodes`` gives them per vessel), start; ``axial_cells`` is not used (``cells``
        gives them per vessel).
    cells : dict of str -> int
        Axial cells of every vessel (even).
    options : ModelOptions, optional
        The expansion with Crank–Nicolson and any of :data:`NETWORK_CORRECTIONS` (default:
        none).
    periodic_solution : str
        "stepped" or "semi-discrete" (:mod:`~pipeline.model.network_orbit`).
    radial_nodes : dict of str -> int, optional
        Radial nodes of every vessel (default: ``numerics.radial_nodes`` for all); the
        vessels with the same count share one unit basis
        (:class:`~pipeline.model.network_operator.RadialGroup`).

    Notes
    -----
    The corrections step in blocks of up to 64 steps behind the zeroth order: a block of the
    zeroth order is stepped keeping its levels, the corrections' data are computed for the
    whole block at once (:mod:`~pipeline.model.network_corrections`), then each correction
    steps the block with the same operator (:meth:`NetworkOperator.step` with sources).
    """

    #: values (levels × unknowns) a block keeps at most (a few arrays of 8 MB): a block of
    #: one step made a big network's corrections cost its per-vessel loops at every step
    #: (ADAN56 with ["epsilon"] at dt 1 ms: 2**16 gave blocks of 1 step and 4.6 times the
    #: stepping time of blocks of 30, with the same numbers)
    BLOCK_VALUES = 2**20
    #: values (levels × unknowns) a chunk of the corrections' periodic start keeps at most
    #: (a few arrays of this many doubles: the chunk's levels, loads and profiles)
    PERIOD_CHUNK_VALUES = 2**20

    def __init__(
        self,
        problem: NetworkProblem,
        numerics: Numerics,
        cells: dict[str, int],
        options: ModelOptions | None = None,
        periodic_solution: str = "stepped",
        radial_nodes: dict[str, int] | None = None,
    ) -> None:
        numerics.validate()
        nodes = vessel_radial_nodes(problem, numerics.radial_nodes if radial_nodes is None else radial_nodes)
        for name, n in nodes.items():
            try:
                replace(numerics, radial_nodes=n).validate()
            except ParameterError as exc:
                raise ParameterError(f"vessel {name}: radial_nodes", exc.value, exc.expected) from None
        self.options = options = options or ModelOptions(corrections=())
        if options.formulation != "expansion":
            raise ParameterError(
                "model.formulation",
                options.formulation,
                '"expansion" for this class (the free boundary on a network: make_network_simulation)',
            )
        if any(c not in NETWORK_CORRECTIONS for c in options.corrections):
            raise ParameterError(
                "model.corrections",
                list(options.corrections),
                'a list of "delta" and "epsilon" on a network (the paper\'s (5.6), "epsilon-paper", obeys no '
                "end or junction law)",
            )
        if options.scheme != "second-order":
            raise ParameterError("model.scheme", options.scheme, '"second-order" on a network')
        #: p + ρu²/2 continuous at the junctions: at O(ε), the ε-correction's law there
        self.total_pressure = problem.junction == "total-pressure"
        if self.total_pressure and "epsilon" not in options.corrections:
            raise ParameterError(
                "network.junction",
                problem.junction,
                '"pressure", or corrections with "epsilon" (the order that carries the convective inertia a '
                "total pressure needs; the zeroth order and the delta-correction have none)",
            )
        if numerics.periodic_tolerance is not None:
            raise ParameterError(
                "numerics.periodic_tolerance",
                numerics.periodic_tolerance,
                'none on a network (start = "periodic" starts on the orbit)',
            )
        if periodic_solution not in PERIODIC_SOLUTIONS:
            raise ParameterError("numerics.periodic_solution", periodic_solution, f"one of {list(PERIODIC_SOLUTIONS)}")
        #: the run's levels from the semi-discrete periodic solution's harmonics, no steps
        #: (:mod:`~pipeline.model.network_orbit`)
        self.semi_discrete = periodic_solution == "semi-discrete"
        if self.semi_discrete and (numerics.start != "periodic" or options.corrections):
            raise ParameterError(
                "numerics.periodic_solution",
                periodic_solution,
                '"stepped", or start = "periodic" with corrections = [] (the semi-discrete periodic solution is '
                "the zeroth order's)",
            )
        for e in problem.ends:
            e.check_covers(numerics.duration_s)
        self.problem, self.numerics = problem, numerics
        self.cells = {s.name: int(cells[s.name]) for s in problem.segments}
        self.op = NetworkOperator(problem, self.cells, nodes, numerics.radial_basis, numerics.time_step_s)
        self.dt = self.op.dt
        op = self.op
        self.eta = np.zeros(op.num.n_nodes)
        self.w = np.zeros_like(op.a)
        self.x = op.initial_states()
        self.n = 0
        #: the corrections switched on, in the order δ, ε, and their states (η, w, x)
        self.parts = tuple(c for c in NETWORK_CORRECTIONS if c in options.corrections)
        self.corr = {
            name: (np.zeros(op.num.n_nodes), np.zeros_like(op.a), op.initial_states(correction=True))
            for name in self.parts
        }
        self.axials = [AxialGrid(s.vessel.length_m, self.cells[s.name]) for s in problem.segments]
        self.block_steps = int(np.clip(self.BLOCK_VALUES // max(op.a.size, 1), 1, 64))
        if numerics.start == "periodic" and not self.semi_discrete:
            self.start_periodic()
        elif self.semi_discrete:
            self._periodic_forcing()

    def _periodic_forcing(self) -> float:
        """The forcing's period [s]; raise unless a periodic state is defined (periodic forcing
        at every end, a viscous fluid)."""
        period = self.problem.period_s
        if period is None or not self.problem.periodic:
            raise ParameterError("start", "periodic", "periodic forcing at every end (or start = rest)")
        if self.problem.fluid.viscosity_pa_s == 0:
            raise ParameterError(
                "start", "periodic", "a viscous fluid (an inviscid mean flow is undetermined), or start = rest"
            )
        return float(period)

    def start_periodic(self) -> None:
        """Put the network on its discrete periodic orbit at t = 0: the zeroth order from its
        forcing, then every correction from the data of the zeroth order's orbit over one
        period (:mod:`~pipeline.model.network_periodic`)."""
        period = self._periodic_forcing()
        n_period = self.numerics.steps(period, "the period of the forcing (for start = periodic)")
        op = self.op
        with np.errstate(all="ignore"):
            self.eta, self.w, self.x = periodic_network_state(op, n_period)
            if self.parts:
                saved, n = (self.eta.copy(), self.w.copy(), self.x.copy()), self.n
                try:
                    sweeps = self._sweep_period(n_period)
                finally:
                    self.eta, self.w, self.x = saved
                    self.n = n
                for name, sweep in sweeps.items():
                    self.corr[name] = periodic_network_state(op, n_period, sweep.data())
        states = [self.eta, self.w] + [a for st in self.corr.values() for a in st[:2]]
        if not all(np.all(np.isfinite(a)) for a in states):
            raise SimulationError("the periodic state is not finite; check the end conditions' values")

    def _sweep_period(self, n_period: int) -> dict[str, PeriodSweep]:
        """Step the zeroth order over one period from its orbit in chunks of levels, each
        correction's data of a chunk folded into its :class:`PeriodSweep` and dropped: the
        memory held is the period's per-node and per-cell series, never a period of levels
        or loads (n_free times larger). Refused when those series alone exceed
        :data:`MAX_PERIOD_BYTES`."""
        op = self.op
        chunk = int(np.clip(self.PERIOD_CHUNK_VALUES // max(op.a.size, 1), 1, n_period))
        sweeps: dict[str, PeriodSweep] = {}
        done = 0
        while done < n_period:
            m = min(chunk, n_period - done)
            t = (self.n + np.arange(m + 1)) * self.dt
            trace = self._step_zeroth(t)
            d1 = op.flux_offsets(t, correction=True)
            data = self._corrections_data(t, trace)
            # (q_new is not kept: the orbit's elastic Dirichlet ends take q at level 0, q0)
            steps = {name: {"p_mid": cd.p_mid, "d": d1, **cd.src} for name, cd in data.items()}
            if not sweeps:
                need = sum(PeriodSweep.bytes_needed(op, n_period, st) for st in steps.values())
                if need > MAX_PERIOD_BYTES:
                    raise ParameterError(
                        "start",
                        "periodic",
                        f"start = rest, or a coarser grid, with corrections on this network (one period's data "
                        f"would take {need / 1e9:.3g} GB, more than {MAX_PERIOD_BYTES / 1e9:g} GB)",
                    )
                sweeps = {name: PeriodSweep(op, n_period) for name in steps}
            for name, cd in data.items():
                sweeps[name].add(steps[name], cd.p_levels[0], None if cd.q is None else cd.q[0])
            done += m
        return sweeps

    # -- stepping ----------------------------------------------------------------------------
    def _step_zeroth(self, t: np.ndarray, report: list | None = None) -> tuple[np.ndarray, ...]:
        """Step the zeroth order between the levels ``t`` (L,) [s], keeping them: η (L, N_n),
        w (L, n_free, N_c), x (L, N_s)."""
        op = self.op
        m = len(t) - 1
        pd = op.dirichlet_pressures(t)
        pm = 0.5 * (pd[:-1] + pd[1:])
        d = op.flux_offsets(t)
        eta = np.empty((m + 1, op.num.n_nodes))
        w = np.empty((m + 1,) + op.a.shape)
        x = np.empty((m + 1, len(op.stateful)))
        eta[0], w[0], x[0] = self.eta, self.w, self.x
        for i in range(m):
            out = op.step(self.eta, self.w, self.x, pm[i], pd[i + 1], d[i])
            self.n += 1
            if report is not None:
                report.append(out[:3])
            eta[i + 1], w[i + 1], x[i + 1] = self.eta, self.w, self.x
        return eta, w, x

    def _corrections_data(self, t: np.ndarray, trace: tuple[np.ndarray, ...]) -> dict[str, NetworkCorrectionData]:
        """The data of every correction between the zeroth order's levels ``trace`` at ``t``."""
        op, opt = self.op, self.options
        eta0, w0, x0 = trace
        L, nd = len(t), op.num.n_dirichlet
        out: dict[str, NetworkCorrectionData] = {}

        def dirichlet(p_lv: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            return 0.5 * (p_lv[:-1] + p_lv[1:]), p_lv[1:], p_lv

        if "delta" in self.parts:
            p0, deta0, _, _ = self.levels(t, eta0, self.flows(w0), x0)
            g, q, s = delta_level_data(op, eta0, w0, p0, deta0, opt.pressure_law)
            # p⁰¹ = 0 at a pressure end (or η⁰¹ = 0, p⁰¹ = q: delta_boundary = "displacement")
            given = q[:, op.dir_nodes] if q is not None and opt.delta_boundary == "displacement" else np.zeros((L, nd))
            out["delta"] = NetworkCorrectionData(delta_step_sources(op, eta0, g, q), *dirichlet(given), g, q, s)
        if "epsilon" in self.parts:
            given = dynamic_pressures(op, w0) if opt.epsilon_boundary == "total" else np.zeros((L, nd))
            src = {"load": convective_modal_loads(op, self.axials, w0)}
            q_j = None
            if self.total_pressure:
                # p¹⁰ + ρ⟨v⁰⁰²⟩/2 continuous: each member's static p¹⁰ lies ρ⟨v⁰⁰_k²⟩/2 below the
                # junction's, an offset of its wall law (as the δ-correction's q)
                q_j = junction_dynamic_offsets(op, w0)
                src["q"], src["q_new"] = 0.5 * (q_j[:-1] + q_j[1:]), q_j[1:]
                src["e"] = junction_static_gradients(op, src["q"])
            out["epsilon"] = NetworkCorrectionData(src, *dirichlet(given), q=q_j)
        return out

    def _step_correction(self, name: str, t: np.ndarray, cd: NetworkCorrectionData, reports=None) -> list[PartLevel]:
        """Step one correction between the levels ``t`` with its data; its levels 1..K."""
        op = self.op
        eta, w, x = self.corr[name]
        d1 = op.flux_offsets(t, correction=True)
        kept = []
        for i in range(len(t) - 1):
            out = op.step(
                eta, w, x, cd.p_mid[i], cd.p_new[i], d1[i], {k: v[i] for k, v in cd.src.items()}, correction=True
            )
            if reports is not None:
                reports.setdefault(name, []).append(out[:3])
            kept.append(
                PartLevel(
                    eta.copy(),
                    w.copy(),
                    x.copy(),
                    cd.p_levels[i + 1],
                    None if cd.g is None else cd.g[i + 1],
                    None if cd.q is None else cd.q[i + 1],
                    None if cd.s is None else cd.s[i + 1],
                )
            )
        return kept

    def current(self) -> dict[str, PartLevel]:
        """The current level of every part (the solver's arrays; the corrections' δ data are
        not at hand here: only at the levels :meth:`advance` gives)."""
        out = {"zeroth": PartLevel(self.eta, self.w, self.x)}
        for name in self.parts:
            eta, w, x = self.corr[name]
            out[name] = PartLevel(eta, w, x)
        return out

    def advance(
        self,
        n_steps: int,
        record: Callable[[int, dict | None], None] | None = None,
        report: list | None = None,
        reports: dict | None = None,
    ) -> None:
        """Advance by ``n_steps`` steps; ``record(k, level)`` at every level k reached, with
        ``level`` the parts' :class:`PartLevel` by name (None without corrections: the state
        is the simulation's). ``report`` receives the zeroth order's (P^{n+1/2}, Q^{n+1/2},
        flux-end outflows) per step, ``reports[name]`` a correction's."""
        op = self.op
        if not self.parts:
            chunk = 4096
            done = 0
            while done < n_steps:
                m = min(chunk, n_steps - done)
                t = (self.n + np.arange(m + 1)) * self.dt
                pd = op.dirichlet_pressures(t)
                pm = 0.5 * (pd[:-1] + pd[1:])
                d = op.flux_offsets(t)
                for i in range(m):
                    out = op.step(self.eta, self.w, self.x, pm[i], pd[i + 1], d[i])
                    self.n += 1
                    if report is not None:
                        report.append(out[:3])
                    if record is not None:
                        record(self.n, None)
                done += m
            return
        done = 0
        while done < n_steps:
            m = min(self.block_steps, n_steps - done)
            k0 = self.n
            t = (k0 + np.arange(m + 1)) * self.dt
            trace = self._step_zeroth(t, report)
            data = self._corrections_data(t, trace)
            kept = {name: self._step_correction(name, t, cd, reports) for name, cd in data.items()}
            if record is not None:
                for i in range(1, m + 1):
                    lv = {"zeroth": PartLevel(trace[0][i], trace[1][i], trace[2][i])}
                    lv.update({name: kept[name][i - 1] for name in self.parts})
                    record(k0 + i, lv)
            done += m

    def flows(self, w: np.ndarray) -> np.ndarray:
        """Q of every cell [m³/s] from modal velocities (…, n_free, N_c)."""
        return np.einsum("ic,...ic->...c", self.op.q_row, w)

    # -- observation -------------------------------------------------------------------------
    def levels(
        self,
        t_s: np.ndarray,
        eta: np.ndarray,
        q: np.ndarray,
        x: np.ndarray,
        q_off: np.ndarray | None = None,
        s: np.ndarray | None = None,
        p_dir: np.ndarray | None = None,
        correction: bool = False,
        static_offsets: bool = False,
    ):
        """Pressure [Pa] and ∂η/∂t [m/s] at every node and the flows through every vessel's
        inlet and outlet sections [m³/s] at L levels ((L, N_n), (L, N_n), (L, V), (L, V)),
        of the zeroth order or of a correction (its pressure offset ``q_off`` and mass source
        ``s`` at the nodes (L, N_n), its Dirichlet pressures ``p_dir`` (L, N_d) and its flux
        ends' laws without forcing): p = C η + D ∂η/∂t + q, W ∂η/∂t = (net inflow) + W s, at
        a junction or flux end :func:`~pipeline.model.junction.level_relation` with η + q/C.
        With ``static_offsets`` q is instead a junction member's static pressure below the
        junction's (the ε-correction at a ``"total-pressure"`` junction): the members' wall
        law is C η + D ∂η/∂t = p_J − q_k, and each member shows p_J − q_k."""
        op, num = self.op, self.op.num
        L = eta.shape[0]
        # the net inflow of every node, vessel by vessel: the cell on its left in, the one on
        # its right out (the ends have one of them)
        net = np.empty((L, num.n_nodes))
        for v in range(len(self.problem.segments)):
            n0, n1, c0, c1 = num.node_start[v], num.node_start[v + 1], num.cell_start[v], num.cell_start[v + 1]
            np.subtract(q[:, c0 : c1 - 1], q[:, c0 + 1 : c1], out=net[:, n0 + 1 : n1 - 1])
            net[:, n0] = -q[:, c0]
            net[:, n1 - 1] = q[:, c1 - 1]
        deta = net / op.W if s is None else net / op.W + s
        p = op.C * eta
        if op.D.any():  # (an elastic network's D ∂η/∂t is zero: not computed)
            p += op.D * deta
        if q_off is not None:
            p += q_off
        eta_eff = eta if q_off is None else eta + q_off / op.C
        inflow = net if s is None else net + op.W * s
        ends = op.bound_flux_ends(correction)
        for g, members in zip(num.group_pid, num.groups, strict=True):
            y0, b0 = 0.0, np.zeros(L)
            for i, (_, pid, bnd) in enumerate(ends):
                if pid == g:
                    end = bnd.end
                    y0 = end.level_admittance()
                    state = x[:, op.stateful.index(i)] if i in op.stateful else np.zeros(L)
                    b0 = end.level_offset(t_s, state)
            pg, dg = level_relation(
                op.W[members], op.C[members], op.D[members], eta_eff[:, members], inflow[:, members].sum(axis=1), y0, b0
            )
            p[:, members] = pg[:, None] - q_off[:, members] if static_offsets and q_off is not None else pg[:, None]
            deta[:, members] = dg
        pd = op.dirichlet_pressures(t_s) if p_dir is None else p_dir
        for i, (node, _, _) in enumerate(op.dir_ends):
            p[:, node] = pd[:, i]
        V = len(self.problem.segments)
        q_in, q_out = np.empty((L, V)), np.empty((L, V))
        dir_nodes = set(int(n) for n in op.dir_nodes)
        stored = deta if s is None else deta - s  # the storage the sections' flows feed
        for v in range(V):
            first, last = int(num.node_start[v]), int(num.node_start[v + 1]) - 1
            c0, c1 = int(num.cell_start[v]), int(num.cell_start[v + 1]) - 1
            if first in dir_nodes:
                q_in[:, v] = 1.5 * q[:, c0] - 0.5 * q[:, c0 + 1]
            else:
                q_in[:, v] = q[:, c0] + op.W[first] * stored[:, first]
            if last in dir_nodes:
                q_out[:, v] = 1.5 * q[:, c1] - 0.5 * q[:, c1 - 1]
            else:
                q_out[:, v] = q[:, c1] - op.W[last] * stored[:, last]
        return p, deta, q_in, q_out

    def _vr(self, v_full: np.ndarray, R_cells: np.ndarray, dz, deta: np.ndarray, basis=None) -> np.ndarray:
        """v_r of (5.5) at nodes between consecutive cells: v_full (N_r, …, m+1 cells) on the
        unit radial nodes s of ``basis`` (default: the network's one, when its vessels share it)
        of cells of radii ``R_cells`` (m+1,), ∂η/∂t (…, m) → (N_r, …, m) [m/s]
        (:meth:`_vr_of`, with the mean and the difference of every two consecutive cells)."""
        dvz = (v_full[..., 1:] - v_full[..., :-1]) / dz
        V = 0.5 * (v_full[..., 1:] + v_full[..., :-1])
        return self._vr_of(V, dvz, R_cells, dz, deta, basis)

    def _vr_of(self, V: np.ndarray, dvz: np.ndarray, R_cells: np.ndarray, dz, deta: np.ndarray, basis=None):
        """v_r of (5.5) at nodes between consecutive cells from v_z = V there and ∂v_z/∂z = dvz
        at fixed s (N_r, …, m) each, the cells' radii ``R_cells`` (m+1,) and ∂η/∂t (…, m).

        Continuity at fixed r, with v_z = V(s, z) and s = r/R(z): ∂v_z/∂z|_r = V_z − s (R'/R) V_s,
        so r v_r = −R² ∫₀^s ξ V_z dξ + R R' (s² V − 2 ∫₀^s ξ V dξ) =: −I(s). The wall's
        r v_r = R ∂η/∂t = −I(1) is mass conservation, and v_r = (R ∂η/∂t + I(1) − I(s))/r holds
        the wall's value exactly; in a tapered vessel the R' term keeps v_r regular on the
        axis (without it, the taper's share of ∂v_z/∂z at fixed s is left over as 1/r)."""
        basis = self.op.basis if basis is None else basis
        R = 0.5 * (R_cells[..., 1:] + R_cells[..., :-1])
        dR = (R_cells[..., 1:] - R_cells[..., :-1]) / dz
        shape = dvz.shape
        s = basis.r
        col = (-1,) + (1,) * (len(shape) - 1)
        cum = basis.cumulative_r_integral
        inner = R * R * cum(dvz.reshape(shape[0], -1)).reshape(shape)
        inner -= R * dR * (s.reshape(col) ** 2 * V - 2.0 * cum(V.reshape(shape[0], -1)).reshape(shape))
        num = R * deta[None] + inner[-1] - inner
        vr = np.zeros_like(num)
        vr[1:] = num[1:] / (R * s[1:].reshape(col))
        return vr

    def run(self, progress: Callable[[float], None] | None = None) -> NetworkResult:
        """Run the whole duration and collect every vessel's outputs (the total solution, the
        sum of the parts switched on, as :mod:`~pipeline.model.observe` for one vessel)."""
        num_ = self.numerics
        op, nb = self.op, self.op.num
        n_steps = num_.steps(num_.duration_s, "duration_s")
        every = num_.steps(num_.output_interval_s, "output_interval_s")
        f_every = num_.steps(num_.field_interval_s, "field_interval_s")
        f_first = int(math.ceil(num_.field_start_s / self.dt - 1e-9))
        n_out = n_steps // every + 1
        V = len(self.problem.segments)
        mid_cells = np.array(
            [[nb.cell_start[v] + nb.cells[v] // 2 - 1, nb.cell_start[v] + nb.cells[v] // 2] for v in range(V)]
        ).ravel()
        names = ("zeroth",) + self.parts
        nn, nc, ns, nd = nb.n_nodes, nb.n_cells, len(op.stateful), nb.n_dirichlet
        rec = {
            name: {
                "eta": np.empty((n_out, nn)),
                "q": np.empty((n_out, nc)),
                "x": np.empty((n_out, ns)),
                # the semi-discrete run's mid profiles come from their harmonics (_orbit_mid_profiles)
                "w_mid": np.empty((0 if self.semi_discrete else n_out, op.a.shape[0], mid_cells.size)),
                "p_dir": np.zeros((n_out, nd)),
            }
            for name in names
        }
        if "delta" in self.parts:
            rec["delta"].update(g=np.zeros((n_out, nc)), q_off=np.zeros((n_out, nn)), s=np.zeros((n_out, nn)))
        if self.total_pressure:
            rec["epsilon"]["q_off"] = np.zeros((n_out, nn))
        fields: dict[int, dict[str, PartLevel]] = {}
        t0 = time.perf_counter()
        tick = max(1, n_steps // 100)
        period = self.problem.period_s
        whole = None
        if period:
            try:
                whole = num_.steps(period, "period")
            except ParameterError:
                whole = None
        bal_from = 0 if whole is None else max(0, n_steps - whole)
        balance: _VesselBalance | _OrbitBalance
        if not self.semi_discrete:
            balance = _VesselBalance(self, bal_from, n_steps)
        lifted = math.pi * op.R_cell**2

        def record(k: int, lv: dict | None) -> None:
            lv = self.current() if lv is None else lv
            if k % every == 0:
                i = k // every
                for name, part in lv.items():
                    r = rec[name]
                    r["eta"][i] = part.eta
                    r["q"][i] = self.flows(part.w) if part.g is None else self.flows(part.w) + lifted * part.g
                    r["x"][i] = part.x
                    r["w_mid"][i] = part.w[:, mid_cells]
                    if part.p_dir is not None:
                        r["p_dir"][i] = part.p_dir
                    if part.g is not None:
                        r["g"][i] = part.g
                        r["s"][i] = part.s
                    if part.q is not None:
                        r["q_off"][i] = part.q
                if not np.isfinite(rec["zeroth"]["q"][i]).all() or not all(
                    np.isfinite(rec[n]["q"][i]).all() for n in self.parts
                ):
                    raise SimulationError(
                        f"the solution became non-finite at t = {k * self.dt:.6g} s (step {k}); "
                        "check the parameters and try a smaller time_step_s"
                    )
            if k >= f_first and (k - f_first) % f_every == 0:
                fields[k] = {name: part.copy() for name, part in lv.items()}
            if k >= bal_from and isinstance(balance, _VesselBalance):
                balance.add(k, lv)
            if progress is not None and k % tick == 0:
                progress(k / n_steps)

        t_s = np.arange(n_out) * every * self.dt
        if self.semi_discrete:
            balance = self._orbit_levels(t_s, rec["zeroth"], mid_cells, fields, f_first, f_every, n_steps)
            if progress is not None:
                progress(1.0)
        else:
            if self.parts and self.n == 0:
                # the first level's δ data (the schedule gives them from the second level on)
                record(self.n, self._first_level())
            else:
                record(self.n, None)
            with np.errstate(over="ignore", invalid="ignore"):
                self.advance(n_steps, record)
        rec["zeroth"]["p_dir"] = op.dirichlet_pressures(t_s)
        obs = {name: self._observe_part(name, t_s, rec[name]) for name in names}
        p = _total(o[0] for o in obs.values())
        qin = _total(o[2] for o in obs.values())
        qout = _total(o[3] for o in obs.values())
        deta0 = obs["zeroth"][1]
        eta_tot = _total(rec[name]["eta"] for name in names)
        q_tot = _total(rec[name]["q"] for name in names)
        f_levels = sorted(fields)
        f_t = np.array(f_levels, dtype=float) * self.dt
        if f_levels:
            f_parts = {}
            for name in names:
                part: dict[str, Any] = {
                    "eta": np.stack([fields[k][name].eta for k in f_levels]),
                    "w": np.stack([fields[k][name].w for k in f_levels]),
                    "x": np.stack([fields[k][name].x for k in f_levels]),
                }
                fr: dict[str, Any] = {"eta": part["eta"], "x": part["x"], "q": self.flows(part["w"]), "p_dir": None}
                if name != "zeroth":
                    fr["p_dir"] = _levels_of(fields, f_levels, name, "p_dir")
                if name == "delta":
                    g = _levels_of(fields, f_levels, name, "g")
                    fr["q"] = fr["q"] + lifted * g
                    fr["s"] = _levels_of(fields, f_levels, name, "s")
                    if self.options.pressure_law == "deformed":
                        fr["q_off"] = _levels_of(fields, f_levels, name, "q")
                    part["g"] = g
                if name == "epsilon" and self.total_pressure:
                    fr["q_off"] = _levels_of(fields, f_levels, name, "q")
                fp, fd, _, _ = self._observe_part(name, f_t, fr)
                f_parts[name] = (part, fp, fd)
            f_eta = _total(f_parts[n][0]["eta"] for n in names)
            f_p = _total(f_parts[n][1] for n in names)
            f_deta0 = f_parts["zeroth"][2]
        # the radial nodes: N_r the most of any vessel; a vessel's arrays hold its own nodes'
        # values in their first rows (zeros beyond), and its results only those rows
        groups = op.groups
        nr = max(grp.n_nodes for grp in groups)
        g_vessels = [np.array(grp.vessels, dtype=int) for grp in groups]
        vessels: dict[str, VesselResult] = {}
        warnings: list[str] = []
        changes = {}

        def mid_profiles(name: str) -> np.ndarray:
            """The part's v_z at every radial node of every vessel's two mid cells (N_r, L, V, 2)
            (one matrix product per radial group)."""
            w_mid = rec[name]["w_mid"].reshape(n_out, -1, V, 2)
            full = np.zeros((nr, n_out, V, 2))
            for grp, vs in zip(groups, g_vessels, strict=True):
                part = w_mid[:, : grp.n_free, vs] if len(groups) > 1 else w_mid
                prof = (grp.phi @ np.moveaxis(part, 1, 0).reshape(grp.n_free, -1)).reshape(-1, n_out, vs.size, 2)
                full[: prof.shape[0], :, vs] = prof
            if name == "delta":
                full += rec[name]["g"][:, mid_cells].reshape(n_out, V, 2)[None]
                for grp, vs in zip(groups, g_vessels, strict=True):
                    full[grp.n_nodes :, :, vs] = 0.0  # beyond the vessel's own nodes
            return full

        centre = np.array([nb.node_start[v] + int(nb.cells[v]) // 2 for v in range(V)])
        mid_dz = np.array([s.vessel.length_m / int(nb.cells[v]) for v, s in enumerate(self.problem.segments)])
        mid_R = op.R_cell[mid_cells].reshape(V, 2)
        if self.semi_discrete:
            vz_mids, vr_mids = self._orbit_mid_profiles(t_s, mid_cells, centre, mid_dz)
        else:
            zeroth_mids = mid_profiles("zeroth")
            full_mids = zeroth_mids + sum(mid_profiles(n) for n in self.parts) if self.parts else zeroth_mids
            vz_mids = 0.5 * (full_mids[..., 0] + full_mids[..., 1])  # (N_r, L, V): the mid node's
            # v_r at the mid node of every vessel at once per radial group: its two mid cells,
            # their radii and length
            vr_mids = np.zeros((nr, n_out, V))
            for grp, vs in zip(groups, g_vessels, strict=True):
                vr_mids[: grp.n_nodes, :, vs] = self._vr(
                    zeroth_mids[: grp.n_nodes, :, vs],
                    mid_R[vs],
                    mid_dz[vs, None],
                    deta0[:, centre[vs]][:, :, None],
                    grp.basis,
                )[..., 0]

        def at_mid(a: np.ndarray, cs: slice, k: int) -> np.ndarray:
            return 0.5 * (a[:, cs.start + k // 2 - 1] + a[:, cs.start + k // 2])

        if f_levels:
            # every vessel's fields at once: v_z of the parts at every cell, and v_r of the zeroth
            # order between every two consecutive cells (the pairs across two vessels unused)
            vz_fields = np.zeros((len(f_levels), nr, nb.n_cells))
            vr_fields = np.zeros((len(f_levels), nr, max(nb.n_cells - 1, 0)))
            owner = np.searchsorted(nb.cell_start, np.arange(nb.n_cells - 1), side="right") - 1
            between = nb.node_start[owner] + (np.arange(nb.n_cells - 1) - nb.cell_start[owner]) + 1
            for grp in groups:
                nf, gn, c = grp.n_free, grp.n_nodes, grp.cells
                for n in names:
                    part = f_parts[n][0]
                    vz_fields[:, :nf, c] += grp.phi @ part["w"][:, :nf, c]  # (L, n_free, cells)
                    if n == "delta":
                        vz_fields[:, :gn, c] += part["g"][:, None, c]
                # v_r between consecutive cells of the group (those within one vessel are used)
                idx = np.arange(nb.n_cells)[c]
                z0 = np.zeros((gn, len(f_levels), idx.size))
                z0[:nf] = np.moveaxis(grp.phi @ f_parts["zeroth"][0]["w"][:, :nf, c], 1, 0)
                pairs = idx[:-1]
                vr_fields[:, :gn, pairs] = np.moveaxis(
                    self._vr(z0, op.R_cell[idx], op.dz[pairs], f_deta0[:, between[pairs]], grp.basis), 0, 1
                )
        for v, seg in enumerate(self.problem.segments):
            ns_, cs = nb.vessel_nodes(v), nb.vessel_cells(v)
            k = int(nb.cells[v])
            j = ns_.start + k // 2
            R_mid = float(op.R_node[j])
            nr_v = groups[op.vessel_group[v]].n_nodes
            basis = groups[op.vessel_group[v]].basis
            vz_mid = vz_mids[:nr_v, :, v].T
            vr_mid = vr_mids[:nr_v, :, v].T
            zero = np.zeros(n_out)
            part_eta = {n: rec[n]["eta"][:, j] if n in rec else zero for n in ("zeroth", "delta", "epsilon")}
            part_q = {n: at_mid(rec[n]["q"], cs, k) if n in rec else zero for n in ("zeroth", "delta", "epsilon")}
            cols = {
                "time_s": t_s,
                "eta_mid_m": eta_tot[:, j],
                "diameter_mid_m": 2.0 * (R_mid + eta_tot[:, j]),
                "pressure_inlet_pa": p[:, ns_.start],
                "pressure_mid_pa": p[:, j],
                "pressure_outlet_pa": p[:, ns_.stop - 1],
                "flow_inlet_m3_s": qin[:, v],
                "flow_mid_m3_s": at_mid(q_tot, cs, k),
                "flow_outlet_m3_s": qout[:, v],
                "vz_axis_mid_m_s": vz_mid[:, 0],
                "eta00_mid_m": part_eta["zeroth"],
                "eta01_mid_m": part_eta["delta"],
                "flow00_mid_m3_s": part_q["zeroth"],
                "flow01_mid_m3_s": part_q["delta"],
                "flow10_mid_m3_s": part_q["epsilon"],
                "eta10_mid_m": part_eta["epsilon"],
                "eta_inlet_m": eta_tot[:, ns_.start],
                "eta_outlet_m": eta_tot[:, ns_.stop - 1],
            }
            if isinstance(seg.outlet, WindkesselEnd):
                i = next(i for i, (node, _, _) in enumerate(op.flux_ends) if node == ns_.stop - 1)
                cols[WINDKESSEL_COLUMN] = _total(rec[n]["x"][:, op.stateful.index(i)] for n in names)
            columns = network_probe_columns(seg)
            probes = {c: np.ascontiguousarray(cols[c]) for c in columns}
            if not all(np.isfinite(a).all() for a in probes.values()):
                raise SimulationError(f"vessel {seg.name!r}: the solution became non-finite")
            if f_levels:
                vz_f = vz_fields[:, :nr_v, cs]
                vr_in = vr_fields[:, :nr_v, cs.start : cs.stop - 1]  # the pairs of this vessel's cells (L, N_r, k − 1)
                vr_f = np.empty((len(f_levels), nr_v, k + 1))
                vr_f[:, :, 1:-1] = vr_in
                vr_f[:, :, 0] = 2 * vr_in[:, :, 0] - vr_in[:, :, 1] if k > 2 else vr_in[:, :, 0]
                vr_f[:, :, -1] = 2 * vr_in[:, :, -1] - vr_in[:, :, -2] if k > 2 else vr_in[:, :, -1]
                eta_f, p_f = f_eta[:, ns_], f_p[:, ns_]
            else:
                vz_f, vr_f = np.empty((0, nr_v, k)), np.empty((0, nr_v, k + 1))
                eta_f = p_f = np.empty((0, k + 1))
            z = np.linspace(0.0, seg.vessel.length_m, k + 1)
            mass = balance.mass_balance(v)
            regime, residual = vessel_regime(
                seg,
                self.problem,
                self.options,
                t_s,
                eta_tot[:, ns_],
                probes,
                mass,
                balance.t_start,
                balance.profile_sizes(v),
            )
            warnings.extend(f"vessel {seg.name!r}: {w}" for w in regime["outside"])
            vessels[seg.name] = VesselResult(
                segment=seg,
                time_s=t_s,
                probes=probes,
                r_m=R_mid * basis.r,
                z_m=z,
                zc_m=0.5 * (z[:-1] + z[1:]),
                vz_mid_m_s=vz_mid,
                vr_mid_m_s=vr_mid,
                eta_zt_m=eta_tot[:, ns_].copy(),
                field_time_s=f_t,
                eta_field_m=eta_f,
                pressure_field_pa=p_f,
                vz_field_m_s=vz_f,
                vr_field_m_s=vr_f,
                cells=k,
                regime=regime,
                r_mid_m=np.broadcast_to(R_mid * basis.r, (n_out, nr_v)).copy(),
                verification={"mass_balance": mass, "flow_end_residual": residual},
            )
            if period:
                ch = cycle_change(t_s, {c: probes[c] for c in PERIODICITY_COLUMNS}, period)
                if ch is not None:
                    changes[seg.name] = ch["max"]
        change = worst_change(changes)
        cycles = n_steps * self.dt / period if period else None
        verification = network_verification(self.problem, vessels, qin, qout, [balance.t_start, n_steps * self.dt])
        return NetworkResult(
            problem=self.problem,
            numerics=num_,
            options=self.options,
            time_s=t_s,
            vessels=vessels,
            wall_time_s=time.perf_counter() - t0,
            steps=0 if self.semi_discrete else n_steps,
            periodicity={
                "period_s": period,
                "cycles": None if cycles is None else round(cycles, 9),
                "change": change,
                "tolerance": None,
                "met": None,
                **(
                    {"solution": "semi-discrete", "harmonics": int(self.orbit.K), "tail": self.orbit.tail}
                    if self.semi_discrete
                    else {}
                ),
            },
            warnings=warnings,
            cells=dict(self.cells),
            verification=verification,
        )

    def _orbit_levels(
        self, t_s: np.ndarray, rec: dict, mid_cells: np.ndarray, fields: dict, f_first: int, f_every: int, n_steps: int
    ) -> _OrbitBalance:
        """Fill the zeroth order's recorded levels ``rec`` at the output times ``t_s`` and the
        ``fields`` levels from the semi-discrete periodic solution (no steps); its balance."""
        orbit = NetworkOrbit(self.op, self._periodic_forcing())
        self.orbit = orbit
        dt = self.dt  # the output times are whole steps: a grid even when their spacing is not
        # the values themselves, not copied into the records' arrays (the same shapes)
        rec["eta"] = orbit.at(orbit.eta, t_s, dt)
        rec["q"] = orbit.at(orbit.q, t_s, dt)
        rec["x"] = orbit.at(orbit.x, t_s, dt) if orbit.x.size else np.zeros((t_s.size, 0))
        ks = np.arange(f_first, n_steps + 1, f_every)
        if ks.size:
            f_t = ks * self.dt
            eta, x = orbit.at(orbit.eta, f_t, dt), orbit.at(orbit.x, f_t, dt)
            w = orbit.modes_at(f_t)
            for i, k in enumerate(ks):
                fields[int(k)] = {"zeroth": PartLevel(eta[i], w[i], x[i])}
        return _OrbitBalance(self, orbit, t_s, rec["q"])

    def _orbit_mid_profiles(
        self, t_s: np.ndarray, mid_cells: np.ndarray, centre: np.ndarray, mid_dz: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """v_z and v_r of the semi-discrete solution at every vessel's mid node at the output
        times ``t_s`` ((N_r, L, V) each) [m/s]: the two mid cells' modal velocities, their sum
        and difference, and the mid node's net inflow (∂η/∂t = net inflow/W there, as
        :meth:`levels`) are taken to the times from their harmonics; the profiles and
        :meth:`_vr_of` follow in real arithmetic at the times. The differences of the two cells
        are taken harmonic by harmonic, before the sum over the harmonics: at the times they
        would be small differences of large values (v_r to 1e-11 of its range instead of 5e-13
        for ADAN56's aorta, against an extended-precision evaluation)."""
        orbit, op = self.orbit, self.op
        V, K1 = centre.size, orbit.K + 1
        nf = op.a.shape[0]
        nr = max(grp.n_nodes for grp in op.groups)  # a vessel's own nodes in the first rows
        modes = orbit.modes(mid_cells).reshape(K1, nf, V, 2)
        q = orbit.q[:, mid_cells].reshape(K1, V, 2)
        hat = np.concatenate(
            [
                (modes[..., 0] + modes[..., 1]).reshape(K1, -1),
                (modes[..., 1] - modes[..., 0]).reshape(K1, -1),
                (q[..., 0] - q[..., 1]) / op.W[centre],  # ∂η/∂t at the mid node (K + 1, V)
            ],
            axis=1,
        )
        vals = orbit.at(hat, t_s, self.dt)  # (L, …)
        L = vals.shape[0]
        w_sum = vals[:, : nf * V].reshape(L, nf, V)
        w_dif = vals[:, nf * V : 2 * nf * V].reshape(L, nf, V)
        deta = vals[:, 2 * nf * V :]  # (L, V)
        vz, vr = np.zeros((nr, L, V)), np.zeros((nr, L, V))
        mid_R = op.R_cell[mid_cells].reshape(V, 2)
        for grp in op.groups:  # each radial group in its own basis
            vs = np.array(grp.vessels, dtype=int)
            n, gn = grp.n_free, grp.n_nodes
            mean, dvz = np.zeros((gn, L, vs.size)), np.zeros((gn, L, vs.size))
            mean[:n] = 0.5 * (grp.phi @ np.moveaxis(w_sum[:, :n, vs], 1, 0).reshape(n, -1)).reshape(n, L, vs.size)
            dvz[:n] = (grp.phi @ np.moveaxis(w_dif[:, :n, vs], 1, 0).reshape(n, -1)).reshape(n, L, vs.size)
            dvz /= mid_dz[vs]
            vz[:gn, :, vs] = mean
            vr[:gn, :, vs] = self._vr_of(
                mean[..., None], dvz[..., None], mid_R[vs], mid_dz[vs, None], deta[:, vs][..., None], grp.basis
            )[..., 0]
        return vz, vr

    def _first_level(self) -> dict[str, PartLevel]:
        """The current level of every part with the δ data and the corrections' Dirichlet
        pressures computed (for the level a run starts from)."""
        lv = self.current()
        t = np.array([self.n * self.dt, (self.n + 1) * self.dt])
        one = (self.eta[None].repeat(2, 0), self.w[None].repeat(2, 0), self.x[None].repeat(2, 0))
        for name, cd in self._corrections_data(t, one).items():
            lv[name].p_dir = cd.p_levels[0]
            if cd.g is not None:
                lv[name].g, lv[name].s = cd.g[0], cd.s[0]  # type: ignore[index]
            lv[name].q = None if cd.q is None else cd.q[0]
        return lv

    def _observe_part(self, name: str, t_s: np.ndarray, r: dict) -> tuple[np.ndarray, ...]:
        """:meth:`levels` of one part from what was recorded of it."""
        deformed = name == "delta" and self.options.pressure_law == "deformed"
        total = name == "epsilon" and self.total_pressure
        return self.levels(
            t_s,
            r["eta"],
            r["q"],
            r["x"],
            q_off=r.get("q_off") if deformed or total else None,
            s=r.get("s"),
            p_dir=r["p_dir"],
            correction=name != "zeroth",
            static_offsets=total,
        )


def vessel_regime(
    seg: Segment,
    problem: NetworkProblem,
    options: ModelOptions,
    t_s: np.ndarray,
    eta_zt_m: np.ndarray,
    probes: dict[str, np.ndarray],
    mass: float | None,
    t_start_s: float,
    sizes: dict,
) -> tuple[dict, float | None]:
    """The regime guard of one vessel of a network run (either formulation), measured on the
    judged part (the last cycle if there is one): δ, ε, α, ηα/R of its displacement
    ``eta_zt_m`` (L, nodes) [m], the wall's grid-scale part at the end, the corrections' sizes
    (``sizes``: their profiles' norms), the mass balance ``mass`` and the flow-end residual from
    ``t_start_s`` [s] on, U/c and the pressure scale at its probes, and the lines outside the
    measured regime (``outside``). Returns the regime and the flow-end residual."""
    period, fl = problem.period_s, problem.fluid
    judged = t_s >= t_s[-1] - period * (1 + 1e-9) if period and t_s[-1] >= period else slice(None)
    regime = validity.measure(
        eta_zt_m[judged],
        seg.vessel.radius_m,
        seg.vessel.length_m,
        1.0 / period if period else problem.max_frequency_hz,
        fl.density_kg_m3,
        fl.viscosity_pa_s,
    )
    # the wall's grid-scale part at the end (a start's sudden front may pass through earlier)
    osc = validity.grid_oscillation(eta_zt_m[-1:])
    regime["grid_oscillation"] = osc
    regime["grid_oscillation_flag"] = osc > validity.GRID_OSCILLATION_LIMIT
    seen = {c: a[judged] for c, a in probes.items()}
    window = t_s >= t_start_s - 1e-9 * max(1.0, t_start_s)
    residual = flow_end_residual(
        (seg.inlet, seg.outlet),  # type: ignore[arg-type]
        t_s[window],
        {c: probes[c][window] for c in ("flow_inlet_m3_s", "flow_outlet_m3_s")},
    )
    regime["corrections"] = validity.correction_sizes(seen, slice(None), options.corrections, sizes)
    regime["mass_balance"] = mass
    regime["flow_end_residual"] = residual
    speed = max(float(np.abs(seen[c]).max()) for c in PROBE_FLOWS) / (math.pi * seg.vessel.radius_m**2)
    c_wave = math.sqrt(seg.vessel.radius_m * seg.vessel.stiffness_pa_m / (2.0 * fl.density_kg_m3))
    regime["speed_ratio"] = speed / c_wave
    regime["pressure_scale_pa"] = max(float(np.abs(seen[c]).max()) for c in PROBE_PRESSURES)
    regime["outside"] = validity.warnings_for(regime, options.formulation, options.corrections)
    return regime, residual


def worst_change(changes: dict[str, float]) -> dict | None:
    """The periodicity's ``change`` of a network run from every vessel's cycle change: the
    largest, its vessel and all of them (None without any)."""
    if not changes:
        return None
    worst = max(changes, key=changes.__getitem__)
    return {"max": changes[worst], "vessel": worst, "per_vessel": changes}


def network_verification(
    problem: NetworkProblem, vessels: dict[str, VesselResult], qin: np.ndarray, qout: np.ndarray, window_s: list
) -> dict:
    """The verification of a network run: mass at every junction (the parent's outlet flow less
    its daughters' inlet flows at every output level, relative to the largest flow through the
    junction; ``qin``/``qout`` (L, V) [m³/s]), the worst junction, and the worst of the vessels'
    mass balance and flow-end residual over ``window_s`` [s]."""
    mass_worst, where = 0.0, None
    index = {s.name: i for i, s in enumerate(problem.segments)}
    for seg in problem.segments:
        kids = problem.children[seg.name]
        if kids:
            q = qout[:, index[seg.name]]
            miss = q - sum(qin[:, index[k]] for k in kids)
            rel = float(np.abs(miss).max() / max(float(np.abs(q).max()), 1e-300))
            if rel >= mass_worst:
                mass_worst, where = rel, seg.name
    per_vessel = [vs.verification for vs in vessels.values()]
    return {
        "junction_mass_balance": mass_worst if where else None,
        "worst_junction": where,
        "mass_balance": _worst(d["mass_balance"] for d in per_vessel),
        "flow_end_residual": _worst(d["flow_end_residual"] for d in per_vessel),
        "window_s": window_s,
    }


def _levels_of(fields: dict, levels: list[int], name: str, attr: str) -> np.ndarray:
    """One attribute of one part stacked over the kept field levels."""
    return np.stack([getattr(fields[k][name], attr) for k in levels])


def _total(arrays) -> np.ndarray:
    """The sum of the parts' arrays (the total solution; the zeroth order's own array, not a
    copy, when it is the only part: read only)."""
    out: np.ndarray | None = None
    for a in arrays:
        out = np.asarray(a, dtype=float) if out is None else out + a
    assert out is not None
    return out


def _worst(values) -> float | None:
    """The largest magnitude of the values that are not None (None if all are)."""
    vals = [abs(v) for v in values if v is not None]
    return max(vals) if vals else None


class _OrbitBalance:
    """Per vessel, the mass balance of the semi-discrete periodic solution over its last
    cycle (:class:`_VesselBalance`'s measure): the volume moved through the vessel's first and
    last cells over a whole period is T times their mean flows' difference (the harmonic 0),
    the change of the interior nodes' storage that of the window's end levels."""

    def __init__(self, sim: NetworkSimulation, orbit: NetworkOrbit, t_s: np.ndarray, q: np.ndarray) -> None:
        nb, op = sim.op.num, sim.op
        self.T = orbit.T
        self.t_start = float(t_s[-1]) - self.T
        window = t_s >= self.t_start - 1e-9 * max(1.0, self.T)
        self.first, self.last = nb.cell_start[:-1], nb.cell_start[1:] - 1
        self.moved = self.T * (orbit.q[0, self.first] - orbit.q[0, self.last]).real
        ends = orbit.at(orbit.eta, [self.t_start, float(t_s[-1])])
        self.stored = np.array(
            [
                (ends[1, i] - ends[0, i]) @ op.W[i]
                for i in (slice(nb.node_start[v] + 1, nb.node_start[v + 1] - 1) for v in range(len(nb.cells)))
            ]
        )
        self.scale = np.ptp(q[window][:, self.first], axis=0)

    def mass_balance(self, v: int) -> float:
        scale = float(self.scale[v]) or 1.0
        return float((self.moved[v] - self.stored[v]) / (self.T * scale))

    def profile_sizes(self, v: int) -> dict[str, float]:
        return {}


class _VesselBalance:
    """Per vessel, the mass balance of the total solution over the last cycle (the single
    vessel's :class:`~pipeline.model.balance.CycleBalance`: the first and last cells' flows,
    the interior nodes' storage 2πR η + π(η⁰⁰)², the δ-correction's source's share) and the
    sizes of the corrections' profiles (‖v‖ of every part over the vessel's cells)."""

    def __init__(self, sim: NetworkSimulation, k_start: int, k_end: int) -> None:
        op, nb = sim.op, sim.op.num
        self.sim, self.k_start, self.k_end = sim, k_start, k_end
        self.t_start = k_start * sim.dt
        V = len(nb.cells)
        self.first = nb.cell_start[:-1]
        self.last = nb.cell_start[1:] - 1
        interior = np.zeros((V, nb.n_nodes))
        for v in range(V):
            interior[v, nb.node_start[v] + 1 : nb.node_start[v + 1] - 1] = 1.0
        self.store_eta = interior * op.W[None]  # 2πR vol over each vessel's interior nodes
        self.store_sq = interior * (math.pi * op.vol)[None]
        self.cell_of = np.zeros((V, nb.n_cells))
        for v in range(V):
            self.cell_of[v, nb.vessel_cells(v)] = 1.0
        # ‖Φw + g‖² in M_R = R²M₁: R²|w + g Φᵀ M₁ 1|² (the wall value left out, as one vessel's),
        # each cell in its own group's basis (zero on the modes it does not have)
        if op.uniform:
            g0 = op.groups[0]
            self.ones = (g0.phi.T @ g0.M1 @ np.ones(g0.M1.shape[0]))[:, None]
        else:
            self.ones = np.zeros(op.a.shape)
            for g in op.groups:
                self.ones[: g.n_free, g.cells] = (g.phi.T @ g.M1 @ np.ones(g.M1.shape[0]))[:, None]
        self.R2 = op.R_cell**2
        self.rows: dict[int, np.ndarray] = {}
        self.norms: dict[int, np.ndarray] = {}
        self._stacked: np.ndarray | None = None

    def add(self, k: int, lv: dict) -> None:
        sim = self.sim
        op = sim.op
        lifted = math.pi * op.R_cell**2
        q = np.zeros(op.num.n_cells)
        eta = np.zeros(op.num.n_nodes)
        norms = []
        sq = 0.0
        for name in ("zeroth", "delta", "epsilon"):
            part = lv.get(name)
            if part is None:
                if sim.parts:
                    norms.append(np.zeros(len(self.first)))
                continue
            qc = sim.flows(part.w)
            w = part.w
            if name == "delta" and part.g is not None:
                qc = qc + lifted * part.g
                w = w + part.g[None] * self.ones
                sq = self.store_sq @ lv["zeroth"].eta ** 2
            q += qc
            eta += part.eta
            if sim.parts:  # the profiles' sizes measure the corrections against the zeroth order
                norms.append(np.sqrt(self.cell_of @ (self.R2 * np.sum(w * w, axis=0))))
        self.rows[k] = np.column_stack([q[self.first], q[self.last], self.store_eta @ eta + sq])
        if norms:
            self.norms[k] = np.column_stack(norms)

    def mass_balance(self, v: int) -> float | None:
        ks = range(self.k_start, self.k_end + 1)
        if self.k_end <= self.k_start or any(k not in self.rows for k in ks):
            return None
        if self._stacked is None or len(self._stacked) != len(ks):
            self._stacked = np.array([self.rows[k] for k in ks])  # (levels, vessels, 3), once for all vessels
        rows = self._stacked[:, v]
        dt = self.sim.dt
        net = rows[:, 0] - rows[:, 1]
        moved = dt * float(np.sum(0.5 * (net[:-1] + net[1:])))
        stored = float(rows[-1, 2] - rows[0, 2])
        scale = float(np.ptp(rows[:, 0])) or float(np.abs(rows[:, 0]).max()) or 1.0
        return (moved - stored) / ((self.k_end - self.k_start) * dt * scale)

    def profile_sizes(self, v: int) -> dict[str, float]:
        if not self.norms:
            return {}
        top = np.array([n[v] for n in self.norms.values()]).max(axis=0)
        if top[0] == 0:
            return {}
        return {"delta": float(top[1] / top[0]), "epsilon": float(top[2] / top[0])}
