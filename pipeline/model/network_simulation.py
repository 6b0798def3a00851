"""One simulation of a network: the zeroth-order problem stepped by the coupled
Crank–Nicolson scheme (:mod:`~pipeline.model.network_operator`) from rest or from its
periodic state (:mod:`~pipeline.model.network_periodic`), observed per vessel with the
single vessel's probes, profiles and fields (:class:`VesselResult`).

Per vessel the probes are those of one vessel (:data:`~pipeline.model.observe.PROBE_COLUMNS`,
the Windkessel's capacitor pressure at a leaf that has one) and ``eta_inlet_m``,
``eta_outlet_m``. At a junction every member's end shows the junction's pressure and its own
displacement and end flow; the end flows are the flows through the end sections (the cell's
flow less the half end volume's storage), so the parent's outlet flow is the sum of its
daughters' inlet flows at every level to round-off.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from . import validity
from .ends import WindkesselEnd
from .errors import ParameterError, SimulationError
from .junction import level_relation
from .network import NetworkProblem, Segment
from .network_operator import NetworkOperator
from .network_periodic import periodic_network_state
from .observe import PROBE_COLUMNS, WINDKESSEL_COLUMN
from .problem import ModelOptions, Numerics
from .simulation import PERIODICITY_COLUMNS, cycle_change

__all__ = ["NetworkSimulation", "NetworkResult", "VesselResult", "network_probe_columns", "END_ETA_COLUMNS"]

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


class NetworkSimulation:
    """The reduced model's zeroth order on a network.

    Parameters
    ----------
    problem : NetworkProblem
    numerics : Numerics
        Time step, durations, radial basis and nodes (shared by every vessel), start;
        ``axial_cells`` is not used (``cells`` gives them per vessel).
    cells : dict of str -> int
        Axial cells of every vessel (even).
    options : ModelOptions, optional
        The expansion's zeroth order with Crank–Nicolson (``corrections = []``).
    """

    def __init__(
        self, problem: NetworkProblem, numerics: Numerics, cells: dict[str, int], options: ModelOptions | None = None
    ) -> None:
        numerics.validate()
        self.options = options = options or ModelOptions(corrections=())
        if options.formulation != "expansion":
            raise ParameterError(
                "model.formulation",
                options.formulation,
                '"expansion" on a network (the free-boundary formulation runs one vessel)',
            )
        if options.corrections:
            raise ParameterError(
                "model.corrections", list(options.corrections), "[] on a network (the corrections run on one vessel)"
            )
        if options.scheme != "second-order":
            raise ParameterError("model.scheme", options.scheme, '"second-order" on a network')
        if numerics.periodic_tolerance is not None:
            raise ParameterError(
                "numerics.periodic_tolerance",
                numerics.periodic_tolerance,
                'none on a network (start = "periodic" starts on the orbit)',
            )
        for e in problem.ends:
            e.check_covers(numerics.duration_s)
        self.problem, self.numerics = problem, numerics
        self.cells = {s.name: int(cells[s.name]) for s in problem.segments}
        self.op = NetworkOperator(
            problem, self.cells, numerics.radial_nodes, numerics.radial_basis, numerics.time_step_s
        )
        self.dt = self.op.dt
        op = self.op
        self.eta = np.zeros(op.num.n_nodes)
        self.w = np.zeros_like(op.a)
        self.x = op.initial_states()
        self.n = 0
        if numerics.start == "periodic":
            self.start_periodic()

    def start_periodic(self) -> None:
        """Put the network on its discrete periodic orbit at t = 0."""
        period = self.problem.period_s
        if period is None or not self.problem.periodic:
            raise ParameterError("start", "periodic", "periodic forcing at every end (or start = rest)")
        if self.problem.fluid.viscosity_pa_s == 0:
            raise ParameterError(
                "start", "periodic", "a viscous fluid (an inviscid mean flow is undetermined), or start = rest"
            )
        n_period = self.numerics.steps(period, "the period of the forcing (for start = periodic)")
        with np.errstate(all="ignore"):
            self.eta, self.w, self.x = periodic_network_state(self.op, n_period)
        if not (np.all(np.isfinite(self.eta)) and np.all(np.isfinite(self.w))):
            raise SimulationError("the periodic state is not finite; check the end conditions' values")

    # -- stepping ----------------------------------------------------------------------------
    def advance(self, n_steps: int, record: Callable[[int], None] | None = None, report: list | None = None) -> None:
        """Advance by ``n_steps`` steps; ``record(k)`` after each (the state is the
        simulation's); ``report`` receives (P^{n+1/2}, Q^{n+1/2}, flux-end outflows) per step."""
        op = self.op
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
                    record(self.n)
            done += m

    def flows(self, w: np.ndarray) -> np.ndarray:
        """Q of every cell [m³/s] from modal velocities (…, n_free, N_c)."""
        return np.einsum("ic,...ic->...c", self.op.q_row, w)

    # -- observation -------------------------------------------------------------------------
    def levels(self, t_s: np.ndarray, eta: np.ndarray, q: np.ndarray, x: np.ndarray):
        """Pressure [Pa] and ∂η/∂t [m/s] at every node and the flows through every vessel's
        inlet and outlet sections [m³/s] at L levels ((L, N_n), (L, N_n), (L, V), (L, V))."""
        op, num = self.op, self.op.num
        L = eta.shape[0]
        if not hasattr(self, "_node_div"):
            nc = num.n_cells
            self._node_div = sp.csr_matrix(
                (
                    np.concatenate([np.ones(nc), -np.ones(nc)]),
                    (np.concatenate([num.right, num.left]), np.concatenate([np.arange(nc)] * 2)),
                ),
                shape=(num.n_nodes, nc),
            )
        net = (self._node_div @ q.T).T
        deta = net / op.W
        p = op.C * eta + op.D * deta
        for g, members in zip(num.group_pid, num.groups, strict=True):
            y0, b0 = 0.0, np.zeros(L)
            for i, (_, pid, bnd) in enumerate(op.flux_ends):
                if pid == g:
                    end = bnd.end
                    y0 = end.level_admittance()
                    state = x[:, op.stateful.index(i)] if i in op.stateful else np.zeros(L)
                    b0 = end.level_offset(t_s, state)
            pg, dg = level_relation(
                op.W[members], op.C[members], op.D[members], eta[:, members], net[:, members].sum(axis=1), y0, b0
            )
            p[:, members] = pg[:, None]
            deta[:, members] = dg
        pd = op.dirichlet_pressures(t_s)
        for i, (node, _, _) in enumerate(op.dir_ends):
            p[:, node] = pd[:, i]
        V = len(self.problem.segments)
        q_in, q_out = np.empty((L, V)), np.empty((L, V))
        dir_nodes = set(int(n) for n in op.dir_nodes)
        for v in range(V):
            first, last = int(num.node_start[v]), int(num.node_start[v + 1]) - 1
            c0, c1 = int(num.cell_start[v]), int(num.cell_start[v + 1]) - 1
            if first in dir_nodes:
                q_in[:, v] = 1.5 * q[:, c0] - 0.5 * q[:, c0 + 1]
            else:
                q_in[:, v] = q[:, c0] + op.W[first] * deta[:, first]
            if last in dir_nodes:
                q_out[:, v] = 1.5 * q[:, c1] - 0.5 * q[:, c1 - 1]
            else:
                q_out[:, v] = q[:, c1] - op.W[last] * deta[:, last]
        return p, deta, q_in, q_out

    def _vr(self, v_full: np.ndarray, R: float, dz: float, deta: np.ndarray) -> np.ndarray:
        """v_r of (5.5) at nodes between consecutive cells: v_full (N_r, …, m+1 cells) of
        radius R, ∂η/∂t (…, m) → (N_r, …, m) [m/s]."""
        basis = self.op.basis
        dvz = (v_full[..., 1:] - v_full[..., :-1]) / dz
        shape = dvz.shape
        inner = basis.cumulative_r_integral(dvz.reshape(shape[0], -1)).reshape(shape) * R * R
        outer = inner[-1] - inner
        s = basis.r
        num = R * deta[None] + outer
        vr = np.zeros_like(num)
        vr[1:] = num[1:] / (R * s[1:]).reshape((-1,) + (1,) * (num.ndim - 1))
        return vr

    def run(self, progress: Callable[[float], None] | None = None) -> NetworkResult:
        """Run the whole duration and collect every vessel's outputs."""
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
        eta_out = np.empty((n_out, nb.n_nodes))
        q_out = np.empty((n_out, nb.n_cells))
        x_out = np.empty((n_out, len(op.stateful)))
        w_mid = np.empty((n_out,) + (op.a.shape[0], mid_cells.size))
        fields: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        t0 = time.perf_counter()
        tick = max(1, n_steps // 100)

        def record(k: int) -> None:
            if k % every == 0:
                i = k // every
                eta_out[i] = self.eta
                q_out[i] = self.flows(self.w)
                x_out[i] = self.x
                w_mid[i] = self.w[:, mid_cells]
                if not np.isfinite(q_out[i]).all():
                    raise SimulationError(
                        f"the solution became non-finite at t = {k * self.dt:.6g} s (step {k}); "
                        "check the parameters and try a smaller time_step_s"
                    )
            if k >= f_first and (k - f_first) % f_every == 0:
                fields[k] = (self.eta.copy(), self.w.copy(), self.x.copy())
            if progress is not None and k % tick == 0:
                progress(k / n_steps)

        record(self.n)
        with np.errstate(over="ignore", invalid="ignore"):
            self.advance(n_steps, record)
        t_s = np.arange(n_out) * every * self.dt
        p, deta, qin, qout = self.levels(t_s, eta_out, q_out, x_out)
        f_levels = sorted(fields)
        f_t = np.array(f_levels, dtype=float) * self.dt
        if f_levels:
            f_eta = np.stack([fields[k][0] for k in f_levels])
            f_w = np.stack([fields[k][1] for k in f_levels])
            f_x = np.stack([fields[k][2] for k in f_levels])
            f_p, f_deta, _, _ = self.levels(f_t, f_eta, self.flows(f_w), f_x)
        phi = op.phi
        basis = op.basis
        nr = basis.n_nodes
        vessels: dict[str, VesselResult] = {}
        period = self.problem.period_s
        warnings: list[str] = []
        changes = {}
        fl = self.problem.fluid
        for v, seg in enumerate(self.problem.segments):
            ns, cs = nb.vessel_nodes(v), nb.vessel_cells(v)
            k = int(nb.cells[v])
            j = ns.start + k // 2
            dz = seg.vessel.length_m / k
            R_mid = float(op.R_node[j])
            Rc = op.R_cell[cs.start + k // 2 - 1 : cs.start + k // 2 + 1]
            prof = np.einsum("ri,lic->rlc", phi, w_mid[:, :, 2 * v : 2 * v + 2])  # (n_free, L, 2)
            full = np.zeros((nr, n_out, 2))
            full[: prof.shape[0]] = prof
            vz_mid = 0.5 * (full[:, :, 0] + full[:, :, 1]).T
            vr_mid = self._vr(full, float(Rc.mean()), dz, deta[:, j][:, None])[:, :, 0].T
            cols = {
                "time_s": t_s,
                "eta_mid_m": eta_out[:, j],
                "diameter_mid_m": 2.0 * (R_mid + eta_out[:, j]),
                "pressure_inlet_pa": p[:, ns.start],
                "pressure_mid_pa": p[:, j],
                "pressure_outlet_pa": p[:, ns.stop - 1],
                "flow_inlet_m3_s": qin[:, v],
                "flow_mid_m3_s": 0.5 * (q_out[:, cs.start + k // 2 - 1] + q_out[:, cs.start + k // 2]),
                "flow_outlet_m3_s": qout[:, v],
                "vz_axis_mid_m_s": vz_mid[:, 0],
                "eta00_mid_m": eta_out[:, j],
                "eta01_mid_m": np.zeros(n_out),
                "flow00_mid_m3_s": 0.5 * (q_out[:, cs.start + k // 2 - 1] + q_out[:, cs.start + k // 2]),
                "flow01_mid_m3_s": np.zeros(n_out),
                "flow10_mid_m3_s": np.zeros(n_out),
                "eta10_mid_m": np.zeros(n_out),
                "eta_inlet_m": eta_out[:, ns.start],
                "eta_outlet_m": eta_out[:, ns.stop - 1],
            }
            if isinstance(seg.outlet, WindkesselEnd):
                i = next(i for i, (node, _, _) in enumerate(op.flux_ends) if node == ns.stop - 1)
                cols[WINDKESSEL_COLUMN] = x_out[:, op.stateful.index(i)]
            columns = network_probe_columns(seg)
            probes = {c: np.ascontiguousarray(cols[c]) for c in columns}
            if not all(np.isfinite(a).all() for a in probes.values()):
                raise SimulationError(f"vessel {seg.name!r}: the solution became non-finite")
            if f_levels:
                fw = np.einsum("ri,lic->lrc", phi, f_w[:, :, cs])
                vz_f = np.zeros((len(f_levels), nr, k))
                vz_f[:, : fw.shape[1]] = fw
                vr_in = self._vr(
                    np.moveaxis(vz_f, 1, 0), float(op.R_cell[cs].mean()), dz, f_deta[:, ns.start + 1 : ns.stop - 1]
                )
                vr_in = np.moveaxis(vr_in, 0, 1)  # (L, N_r, k − 1)
                vr_f = np.empty((len(f_levels), nr, k + 1))
                vr_f[:, :, 1:-1] = vr_in
                vr_f[:, :, 0] = 2 * vr_in[:, :, 0] - vr_in[:, :, 1] if k > 2 else vr_in[:, :, 0]
                vr_f[:, :, -1] = 2 * vr_in[:, :, -1] - vr_in[:, :, -2] if k > 2 else vr_in[:, :, -1]
                eta_f, p_f = f_eta[:, ns], f_p[:, ns]
            else:
                vz_f, vr_f = np.empty((0, nr, k)), np.empty((0, nr, k + 1))
                eta_f = p_f = np.empty((0, k + 1))
            z = np.linspace(0.0, seg.vessel.length_m, k + 1)
            judged = t_s >= t_s[-1] - period * (1 + 1e-9) if period and t_s[-1] >= period else slice(None)
            regime = validity.measure(
                eta_out[judged][:, ns],
                seg.vessel.radius_m,
                seg.vessel.length_m,
                1.0 / period if period else self.problem.max_frequency_hz,
                fl.density_kg_m3,
                fl.viscosity_pa_s,
            )
            outside = validity.warnings_for(regime, self.options.formulation, self.options.corrections)
            regime["outside"] = outside
            warnings.extend(f"vessel {seg.name!r}: {w}" for w in outside)
            vessels[seg.name] = VesselResult(
                segment=seg,
                time_s=t_s,
                probes=probes,
                r_m=R_mid * basis.r,
                z_m=z,
                zc_m=0.5 * (z[:-1] + z[1:]),
                vz_mid_m_s=vz_mid,
                vr_mid_m_s=vr_mid,
                eta_zt_m=eta_out[:, ns].copy(),
                field_time_s=f_t,
                eta_field_m=eta_f,
                pressure_field_pa=p_f,
                vz_field_m_s=vz_f,
                vr_field_m_s=vr_f,
                cells=k,
                regime=regime,
                r_mid_m=np.broadcast_to(R_mid * basis.r, (n_out, nr)).copy(),
            )
            if period:
                ch = cycle_change(t_s, {c: probes[c] for c in PERIODICITY_COLUMNS}, period)
                if ch is not None:
                    changes[seg.name] = ch["max"]
        change = None
        if changes:
            worst = max(changes, key=changes.__getitem__)
            change = {"max": changes[worst], "vessel": worst, "per_vessel": changes}
        cycles = n_steps * self.dt / period if period else None
        # verification: mass at every junction, the parent's outlet flow less its daughters'
        # inlet flows at every output level, relative to the largest flow through the junction
        mass_worst, where = 0.0, None
        index = {s.name: i for i, s in enumerate(self.problem.segments)}
        for seg in self.problem.segments:
            kids = self.problem.children[seg.name]
            if kids:
                q = qout[:, index[seg.name]]
                miss = q - sum(qin[:, index[k]] for k in kids)
                rel = float(np.abs(miss).max() / max(float(np.abs(q).max()), 1e-300))
                if rel >= mass_worst:
                    mass_worst, where = rel, seg.name
        verification = {"junction_mass_balance": mass_worst if where else None, "worst_junction": where}
        return NetworkResult(
            problem=self.problem,
            numerics=num_,
            options=self.options,
            time_s=t_s,
            vessels=vessels,
            wall_time_s=time.perf_counter() - t0,
            steps=n_steps,
            periodicity={
                "period_s": period,
                "cycles": None if cycles is None else round(cycles, 9),
                "change": change,
                "tolerance": None,
                "met": None,
            },
            warnings=warnings,
            cells=dict(self.cells),
            verification=verification,
        )
