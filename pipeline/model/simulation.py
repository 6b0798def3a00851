"""One simulation of the reduced model: the zeroth-order problem and its corrections on one
grid, stepped together (:mod:`~pipeline.model.schedules`), observed at the output times
(:mod:`~pipeline.model.observe`).

Memory is bounded by what is kept: probes and mid-tube profiles at every output time, full
(r, z) fields only at the field times.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import validity
from .axial import AxialGrid
from .balance import CycleBalance, flow_end_residual
from .corrections import convective_source, delta_inputs, dynamic_end_pressure
from .coupled import CoupledSystem, theta_of
from .ends import BoundEnd
from .errors import ParameterError, SimulationError
from .observe import Level, ProbeRow, observe, observe_probe_rows, observe_probes, probe_columns
from .outputs import MemoryOutput, OutputBlock, OutputLayout, RunOutput, Tail
from .periodic import periodic_heat_state, periodic_state
from .problem import CORRECTIONS, DELTA_BOUNDARIES, ModelOptions, Numerics, Problem
from .radial import radial_basis
from .schedules import advance_blocks, advance_per_step, corrections_block, step_systems, zeroth_block

__all__ = [
    "Problem",
    "Numerics",
    "ModelOptions",
    "Simulation",
    "SimulationResult",
    "Level",
    "CORRECTIONS",
    "DELTA_BOUNDARIES",
    "cycle_change",
]

#: the probes whose largest magnitudes give the measured flow speed and pressure scale
PROBE_FLOWS = ("flow_inlet_m3_s", "flow_mid_m3_s", "flow_outlet_m3_s")
PROBE_PRESSURES = ("pressure_inlet_pa", "pressure_mid_pa", "pressure_outlet_pa")
#: the probes whose cycle-to-cycle change measures periodicity
PERIODICITY_COLUMNS = ("eta_mid_m", "pressure_mid_pa", "flow_mid_m3_s")


@dataclass
class SimulationResult:
    """Arrays of one run, SI units throughout.

    Attributes
    ----------
    time_s : ndarray (n_out,)
        Output times [s], starting at t = 0.
    probes : dict of str -> ndarray (n_out,)
        The probe columns (:func:`~pipeline.model.observe.probe_columns`: pressures relative
        to p_ref [Pa], displacement and diameter [m], flow rates [m³/s], velocity [m/s]).
    r_m : ndarray (n_r,)
        Radial nodes [m], 0 .. R (of the free-boundary formulation: ξ_i R, the node i of a
        column at r = ξ_i (R + η) there).
    r_mid_m : ndarray (n_out, n_r)
        The physical radius of the mid-tube profile nodes at every output time [m] (``r_m``
        for the expansion, ξ_i (R + η_mid) for the free-boundary formulation).
    z_m, zc_m : ndarray
        Axial nodes and cell centres [m].
    vz_mid_m_s, vr_mid_m_s : ndarray (n_out, n_r)
        Axial and radial velocity profiles at z = L/2 [m/s].
    eta_zt_m : ndarray (n_out, N_z+1)
        Displacement along the tube at every output time [m] (the space–time field η(z,t)).
    field_time_s : ndarray (n_f,)
        Times of the full fields [s].
    eta_field_m, pressure_field_pa : ndarray (n_f, N_z+1)
        η and p − p_ref at the nodes.
    vz_field_m_s : ndarray (n_f, n_r, N_z)
        v_z at the cell centres.
    vr_field_m_s : ndarray (n_f, n_r, N_z+1)
        v_r at the nodes (end nodes extrapolated, for display).
    wall_time_s : float
        Wall-clock time of the run [s].
    periodicity : dict
        ``cycles`` run, ``change`` (the last cycle's change from the one before, per
        :data:`PERIODICITY_COLUMNS` and their maximum ``max``, each relative to its range
        over the cycle [-]; None with fewer than two cycles), ``tolerance`` and whether it
        was ``met``.
    warnings : list of str
        What the run could not meet (a periodic tolerance within the duration) or where it
        ran outside the expansion's measured regime (:mod:`pipeline.model.validity`).
    regime : dict
        δ, ε, α and η α/R measured on the judged part of the run, and the lines ``outside``
        the measured regime (:func:`pipeline.model.validity.measure`).
    """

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
    problem: Problem
    numerics: Numerics
    options: ModelOptions
    r_mid_m: np.ndarray | None = None
    wall_time_s: float = 0.0
    steps: int = 0
    regime: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)
    periodicity: dict = field(default_factory=dict)
    verification: dict = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)


def cycle_change(time_s: np.ndarray, columns: dict[str, np.ndarray], period_s: float) -> dict[str, float] | None:
    """The change of the last cycle from the one before, per column, relative to the column's
    range over the last cycle [-] (max over the cycle of |x(t) − x(t − T)| / range), and its
    maximum ``max``; None when fewer than two whole cycles are present."""
    t = np.asarray(time_s, dtype=float)
    if t.size < 3 or t[-1] - t[0] < 2 * period_s * (1 - 1e-9):
        return None
    last = t >= t[-1] - period_s * (1 + 1e-9)
    out: dict[str, float] = {}
    for name, x in columns.items():
        now = x[last]
        before = np.interp(t[last] - period_s, t, x)
        span = float(np.ptp(now))
        out[name] = float(np.max(np.abs(now - before)) / span) if span > 0 else 0.0
    out["max"] = max(out.values())
    return out


class Simulation:
    """The reduced model on one grid, with ``advance()`` as a generator of time levels.

    Parameters
    ----------
    problem : Problem
    numerics : Numerics
    options : ModelOptions
    """

    #: values (levels × unknowns) a block of the Crank–Nicolson path keeps at most: small
    #: enough that a block's arrays stay in cache (see :mod:`pipeline.model.stepping`)
    BLOCK_VALUES = 2**16

    def __init__(self, problem: Problem, numerics: Numerics, options: ModelOptions | None = None) -> None:
        numerics.validate()
        self.problem, self.numerics = problem, numerics
        self.options = options or ModelOptions()
        v, f = problem.vessel, problem.fluid
        for e in problem.ends:
            e.check_covers(numerics.duration_s)
        self.axial = AxialGrid(v.length_m, numerics.axial_cells)
        self.radial = radial_basis(numerics.radial_basis, v.radius_m, numerics.radial_nodes, f.viscosity_pa_s > 0)
        self.dt = numerics.time_step_s
        theta = theta_of(self.options.scheme)
        #: the end conditions bound to the step: of the zeroth order, and as the δ-correction
        #: sees them (the same laws without forcing)
        self.ends0 = tuple(BoundEnd(e, self.dt, theta) for e in problem.ends)
        self.ends1 = tuple(BoundEnd(e.homogeneous(), self.dt, theta) for e in problem.ends)
        self.level_y = tuple(e.level_admittance() for e in problem.ends)
        self.system = CoupledSystem(
            v.stiffness_pa_m,
            v.damping_pa_s_m,
            v.radius_m,
            f.density_kg_m3,
            f.viscosity_pa_s,
            self.axial,
            self.radial,
            self.dt,
            self.options.scheme,
            self.ends0,  # type: ignore[arg-type]
        )
        corr = self.options.corrections
        self.delta = "delta" in corr
        #: the consistent ε-correction (a coupled system: η¹⁰, p¹⁰, v¹⁰) of the expansion
        self.eps_coupled = "epsilon" in corr and self.options.formulation == "expansion"
        #: any ε-correction (its velocity v¹⁰; a heat equation alone unless ``eps_coupled``)
        self.epsilon = self.eps_coupled or "epsilon" in corr or "epsilon-paper" in corr
        self.state0 = self.system.rest_state()
        self.state1 = self.system.rest_state()
        self.state1.ends[:] = [b.end.initial_state() for b in self.ends1]
        self.state10 = self.system.rest_state()
        self.state10.ends[:] = [b.end.initial_state() for b in self.ends1]
        self.v10 = np.zeros((self.radial.n_free, self.axial.n_cells), order="F")
        self.n = 0
        #: step the general per-step path even for Crank–Nicolson (the reference of a test)
        self.per_step = self.options.scheme != "second-order"
        #: steps per block: up to 64 (Python's per-call cost shared), fewer on big grids
        self.block_steps = int(np.clip(self.BLOCK_VALUES // (self.axial.n_cells * self.radial.n_nodes), 1, 64))
        # δ data (g, q) and ε load at the current level; None = not yet computed
        self._gq: tuple[np.ndarray, np.ndarray] | None = None
        self._eps_src: np.ndarray | None = None
        self._ends_now: tuple[int, np.ndarray] = (-1, np.zeros(2))
        if numerics.start == "periodic":
            self.start_periodic()

    @property
    def t(self) -> float:
        """Current time [s]."""
        return self.n * self.dt

    @property
    def probe_columns(self) -> tuple[str, ...]:
        """The columns of :meth:`observe_probes` rows (unit in each name)."""
        return probe_columns(self)

    def set_state(self, eta_m: np.ndarray, vz_cells_m_s: np.ndarray, end_states=None) -> None:
        """Start the zeroth-order problem from a given state instead of rest.

        Parameters
        ----------
        eta_m : ndarray (N_z+1,)
            Displacement at the axial nodes [m].
        vz_cells_m_s : ndarray (N_r, N_z)
            Axial velocity at all radial nodes of every cell [m/s] (the wall row is ignored
            when μ > 0).
        end_states : array_like (2,), optional
            States of the end conditions (a Windkessel's capacitor pressure [Pa]).
        """
        self.state0.eta[:] = eta_m
        self.state0.vel = np.asfortranarray(np.asarray(vz_cells_m_s, dtype=float)[: self.radial.n_free].copy())
        if end_states is not None:
            self.state0.ends[:] = end_states
        self.forget_current(None)
        lv = self.current()
        self.state0.p_last = observe(self, Level(lv.k, lv.ends, lv.eta0, lv.vel0, x0=lv.x0))["pressure_pa"].copy()

    def start_periodic(self) -> None:
        """Put every system on its discrete periodic orbit at t = 0
        (:mod:`pipeline.model.periodic`): the zeroth order from its forcing, then the
        corrections from the data of the zeroth order's orbit over one period."""
        if self.n != 0:
            raise SimulationError("the periodic start is the state at t = 0")
        n_period = self.period_steps()
        with np.errstate(all="ignore"):  # overflow is reported below, with a clear message
            self._solve_periodic(n_period)
        states = (
            self.state0.eta,
            self.state0.vel,
            self.state1.eta,
            self.state1.vel,
            self.v10,
            self.state10.eta,
            self.state10.vel,
        )
        if not all(np.all(np.isfinite(a)) for a in states):
            raise SimulationError(
                "the periodic state is not finite (the forcing is too large for the model); "
                "check the end conditions' values"
            )
        self.forget_current(None)
        self.state0.p_last = self.observe()["pressure_pa"].copy()

    def period_steps(self) -> int:
        """The steps of one period of the forcing, once the problem is checked to have a
        discrete periodic orbit of its own (else the one line of ``start = "periodic"``)."""
        period = self.problem.period_s
        if period is None or not self.problem.periodic:
            raise ParameterError("start", "periodic", "periodic forcing at both ends (or start = rest)")
        if self.options.scheme != "second-order":
            raise ParameterError("start", "periodic", 'scheme = "second-order" (or start = rest)')
        if self.problem.fluid.viscosity_pa_s == 0:
            raise ParameterError(
                "start", "periodic", "a viscous fluid (an inviscid mean flow is undetermined), or start = rest"
            )
        return self.numerics.steps(period, "the period of the forcing (for start = periodic)")

    def _solve_periodic(self, n_period: int) -> None:
        """The periodic states of every system (:meth:`start_periodic`)."""
        ks = np.arange(n_period + 1)
        data, b, end_eta = zeroth_block(self, ks)
        sol = periodic_state(self.system, data, end_eta)
        self.state0.eta[:], self.state0.vel, self.state0.ends[:] = sol.eta, sol.vel, sol.ends
        if self.delta or self.epsilon:
            # the zeroth order's orbit over one period drives the corrections
            nz, nf = self.axial.n_cells, self.radial.n_free
            trace = (np.empty((n_period + 1, nz + 1)), np.empty((nf, n_period + 1, nz)), np.empty((n_period + 1, 2)))
            trace[0][0], trace[1][:, 0], trace[2][0] = sol.eta, sol.vel, sol.ends
            saved = self.state0.copy()
            data, b, _ = zeroth_block(self, ks)
            step_systems(self, data, True, False, trace=trace)
            self.state0 = saved
            cd = corrections_block(self, ks, b, trace)
            if cd.delta is not None:
                s1 = periodic_state(self.system, cd.delta, cd.end_eta_delta)
                self.state1.eta[:], self.state1.vel, self.state1.ends[:] = s1.eta, s1.vel, s1.ends
            if cd.epsilon is not None:
                s10 = periodic_state(self.system, cd.epsilon, cd.end_eta_epsilon)
                self.state10.eta[:], self.state10.vel, self.state10.ends[:] = s10.eta, s10.vel, s10.ends
            elif self.epsilon:
                assert cd.data.heat is not None
                self.v10 = periodic_heat_state(self.system, cd.data.heat)

    # -- end data ----------------------------------------------------------------------------
    def boundary(self, k) -> np.ndarray:
        """The pressures of Dirichlet ends at the step indices ``k`` [Pa], shape (len(k), 2)
        (0 at flux ends)."""
        t = np.asarray(k) * self.dt
        out = np.zeros((t.size, 2))
        for side, e in enumerate(self.problem.ends):
            if e.dirichlet:
                out[:, side] = e.pressure(t)
        return out

    def step_offsets(self, k, correction: bool) -> np.ndarray:
        """Data part d of the outflow offsets of flux ends for the steps between the levels
        ``k`` [m³/s], shape (len(k) − 1, 2) (0 at Dirichlet ends)."""
        t = np.asarray(k) * self.dt
        out = np.zeros((t.size - 1, 2))
        for side, b in enumerate(self.ends1 if correction else self.ends0):
            if not b.dirichlet:
                out[:, side] = b.offsets(t)
        return out

    def state_forcing(self, correction: bool) -> np.ndarray:
        """e of the state recurrences of both ends [Pa] (2,)."""
        return np.array([b.e for b in (self.ends1 if correction else self.ends0)])

    def epsilon_end_pressures(self, vel_levels: np.ndarray) -> np.ndarray:
        """p¹⁰ of the consistent ε-correction at Dirichlet ends at L levels [Pa], (L, 2), from
        v_z⁰⁰ (n_free, L, N_z): 0 (``epsilon_boundary = "static"``) or −ρ⟨v⁰⁰²⟩/2
        (``"total"``, the O(ε) part of (3.5)); 0 at flux ends."""
        out = np.zeros((vel_levels.shape[1], 2))
        if self.options.epsilon_boundary == "total":
            dyn = dynamic_end_pressure(self.radial, vel_levels, self.problem.fluid.density_kg_m3)
            for side, e in enumerate(self.problem.ends):
                if e.dirichlet:
                    out[:, side] = dyn[:, side]
        return out

    def level_offsets(self, ks, states: np.ndarray, correction: bool) -> np.ndarray:
        """b0 of Q_out = Y0 p − b0 of both ends at the levels ``ks`` with the end states
        ``states`` (L, 2) [m³/s], (L, 2) (0 at Dirichlet ends)."""
        t = np.asarray(ks, dtype=float) * self.dt
        out = np.zeros((t.size, 2))
        for side, b in enumerate(self.ends1 if correction else self.ends0):
            if not b.dirichlet:
                out[:, side] = b.end.level_offset(t, states[:, side])
        return out

    def level_end_pressures(self, ks, eta: np.ndarray, vel2d: np.ndarray, states: np.ndarray, given) -> np.ndarray:
        """Zeroth-order pressures at the end nodes at the levels ``ks`` [Pa] (L, 2): the given
        ones at Dirichlet ends, solved from the law at flux ends."""
        if not self.system.has_flux_ends:
            return given
        flow = (self.system.m2pi @ vel2d).reshape(len(ks), self.axial.n_cells)
        b0 = self.level_offsets(ks, states, correction=False)
        p, _, _ = self.system.end_levels(eta[:, [0, -1]], flow, given, self.level_y, b0)
        return p

    # -- the current level ------------------------------------------------------------------
    def _ends(self) -> np.ndarray:
        """Dirichlet pressures at the current level [Pa] (cached)."""
        if self._ends_now[0] != self.n:
            self._ends_now = (self.n, self.boundary([self.n])[0])
        return self._ends_now[1]

    def forget_current(self, ends_now: np.ndarray | None) -> None:
        """Drop what was cached about the current level (after a step)."""
        self._gq, self._eps_src = None, None
        self._ends_now = (self.n, ends_now) if ends_now is not None else (-1, np.zeros(2))

    def remember_delta(self, g: np.ndarray, q: np.ndarray) -> None:
        """Cache the δ data of the current level (computed by a schedule)."""
        self._gq = (g, q)

    def delta_gq(self) -> tuple[np.ndarray, np.ndarray]:
        """(g, q) of the δ-correction at the current level."""
        if self._gq is None:
            st0 = self.state0
            ends_p = self.level_end_pressures([self.n], st0.eta[None], st0.vel, st0.ends[None], self._ends()[None])
            p, grad, _, _ = self.system.levels_diagnostics(st0.eta[None, :], st0.vel, ends_p)
            g, q = delta_inputs(self.system, st0.eta[None, :], st0.vel, p, grad, self.options.pressure_law)
            self._gq = (g[0], q[0])
        return self._gq

    def convective_load(self) -> np.ndarray:
        """The load of (5.6) at the current level."""
        if self._eps_src is None:
            rho = self.problem.fluid.density_kg_m3
            self._eps_src = convective_source(self.radial, self.axial, self.radial.full(self.state0.vel), rho)
        return self._eps_src

    def current(self) -> Level:
        """The solution at the current level (the solver's arrays, not copies)."""
        g, q = self.delta_gq() if self.delta else (None, None)
        return Level(
            self.n,
            self._ends(),
            self.state0.eta,
            self.state0.vel,
            self.state1.eta if self.delta else None,
            self.state1.vel if self.delta else None,
            (self.state10.vel if self.eps_coupled else self.v10) if self.epsilon else None,
            g,
            q,
            self.state0.ends,
            self.state1.ends if self.delta else None,
            eta10=self.state10.eta if self.eps_coupled else None,
            x10=self.state10.ends if self.eps_coupled else None,
        )

    # -- time stepping ---------------------------------------------------------------------
    def advance(self, n_steps: int, keep: Callable[[np.ndarray], np.ndarray] | None = None) -> Iterator[Level]:
        """Advance by ``n_steps`` steps, yielding the solution at the kept levels, in order.

        Parameters
        ----------
        n_steps : int
        keep : callable, optional
            Maps an array of step indices to a boolean array: which levels to yield. None
            yields none (the state is complete when the generator is exhausted).

        Notes
        -----
        Crank–Nicolson steps blocks of :attr:`block_steps` steps, the corrections one block
        behind the zeroth order (:mod:`pipeline.model.schedules`), so ``self`` is consistent
        only once the generator is exhausted — use the yielded levels. Douglas–Rachford (and
        ``per_step``) steps everything one step at a time.
        """
        if self.per_step:
            yield from advance_per_step(self, n_steps, keep)
        else:
            yield from advance_blocks(self, n_steps, keep)

    # -- observation -------------------------------------------------------------------------
    def observe(self, level: Level | None = None) -> dict[str, np.ndarray]:
        """The total solution at one level (default: the current one) on the whole grid
        (:func:`pipeline.model.observe.observe`)."""
        return observe(self, self.current() if level is None else level)

    def observe_probes(self, level: Level | None = None) -> ProbeRow:
        """The probe row by column name and the mid-tube profiles v_z(r), v_r(r) at one level
        (default: the current one) (:func:`pipeline.model.observe.observe_probes`)."""
        return observe_probes(self, self.current() if level is None else level)

    def probe_rows(self, levels: list[Level]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The probe rows and mid-tube profiles at L levels
        (:func:`pipeline.model.observe.observe_probe_rows`)."""
        return observe_probe_rows(self, levels)

    def profile_radius(self, eta_mid_m: np.ndarray) -> np.ndarray:
        """The physical radius of the mid-tube profile nodes at L levels [m] (L, N_r): the
        fixed nodes of the expansion."""
        return np.broadcast_to(self.radial.r, (len(eta_mid_m), self.radial.n_nodes)).copy()

    def cycle_balance(self) -> CycleBalance | None:
        """What records the run's mass balance (:mod:`pipeline.model.balance`)."""
        return CycleBalance(self.system)

    def run(self, progress: Callable[[float], None] | None = None, output: RunOutput | None = None) -> SimulationResult:
        """Run the whole duration (or up to the periodic tolerance) and collect the outputs.

        Parameters
        ----------
        progress : callable, optional
            Called with the fraction done (0..1) about a hundred times per run.
        output : RunOutput, optional
            Receives the outputs as the run goes (:mod:`pipeline.model.outputs`). Default:
            kept in memory, in the result. With another output, the result's arrays hold
            only the last two periods (what the run judged its periodicity and regime on)
            and no fields.
        """
        num = self.numerics
        n_steps = num.steps(num.duration_s, "duration_s")
        every = num.steps(num.output_interval_s, "output_interval_s")
        f_every = num.steps(num.field_interval_s, "field_interval_s")
        period = self.problem.period_s
        tol = num.periodic_tolerance
        cycle_steps = None
        if tol is not None:
            if period is None or not self.problem.periodic:
                raise ParameterError("periodic_tolerance", tol, "periodic forcing at both ends (or no tolerance)")
            cycle_steps = num.steps(period, "the period of the forcing (for periodic_tolerance)")
            if cycle_steps % every:
                raise ParameterError("output_interval_s", num.output_interval_s, "an interval dividing the period")
        f_first = int(math.ceil(num.field_start_s / self.dt - 1e-9))
        columns = self.probe_columns
        nr, nz = self.radial.n_nodes, self.axial.n_cells
        out: RunOutput = MemoryOutput() if output is None else output
        out.begin(OutputLayout(columns, self.radial.r.copy(), self.axial.z.copy(), self.axial.zc.copy()))
        # two periods and a little: the cycle-to-cycle change of the last cycle
        tail = Tail(None if period is None else 2 * period + 2 * num.output_interval_s)
        fields: list[int] = []  # the field levels seen (the last cycle's only, with a tolerance)
        t0 = time.perf_counter()
        tick = max(1, n_steps // 100)
        watch = [columns.index(c) for c in PERIODICITY_COLUMNS]
        i_eta = columns.index("eta_mid_m")

        def is_field(k: int) -> bool:
            if cycle_steps is not None:  # the last cycle is not known in advance: keep every cycle's
                return (k % cycle_steps) % f_every == 0
            return k >= f_first and (k - f_first) % f_every == 0

        # the mass balance needs every level of its window: the last cycle (or the whole run)
        balance = self.cycle_balance()
        whole_cycle = None
        if period is not None:
            try:
                whole_cycle = num.steps(period, "period")
            except ParameterError:
                whole_cycle = None
        bal_from = 0 if tol is not None or whole_cycle is None else max(0, n_steps - whole_cycle)

        def keep(ks: np.ndarray) -> np.ndarray:
            if cycle_steps is not None:
                fk = (ks % cycle_steps) % f_every == 0
            else:
                fk = (ks >= f_first) & ((ks - f_first) % f_every == 0)
            kept = (ks % every == 0) | fk | (ks == n_steps)
            return kept | (ks >= bal_from) if balance is not None else kept

        batch: list[Level] = []

        def flush() -> None:
            """Observe the buffered output levels at once and hand them on."""
            if not batch:
                return
            rows, vzm, vrm = self.probe_rows(batch)
            eta_zt = np.stack([lv.eta0 for lv in batch])
            for part in ("eta1", "eta10"):
                if getattr(batch[0], part) is not None:
                    eta_zt += np.stack([getattr(lv, part) for lv in batch])
            finite = np.all(np.isfinite(rows), axis=1) & np.all(np.isfinite(vzm), axis=1)
            if not finite.all():
                bad = batch[int(np.argmin(finite))].k
                raise SimulationError(
                    f"the solution became non-finite at t = {bad * self.dt:.6g} s (step {bad}); "
                    "check the parameters and try a smaller time_step_s"
                )
            block = OutputBlock(rows, vzm, vrm, self.profile_radius(rows[:, i_eta]), eta_zt)
            out.rows(block)
            tail.add(block)
            batch.clear()

        def record(lv: Level) -> None:
            k = lv.k
            if balance is not None and k >= bal_from:
                balance.add(lv)
                if tol is not None and whole_cycle is not None:  # only the last two cycles are needed
                    balance.forget(k - 2 * whole_cycle - 1)
            if k % every == 0:
                batch.append(lv)  # the schedules yield copies, so levels can wait in a batch
                if len(batch) >= 256:
                    flush()
            if is_field(k):
                obs = self.observe(lv)
                out.field(
                    k,
                    k * self.dt,
                    {key: np.array(obs[key]) for key in ("eta_m", "pressure_pa", "vz_m_s")}
                    | {"vr_m_s": _vr_nodes(obs["vr_m_s"])},
                )
                fields.append(k)
                if cycle_steps is not None:  # only the last cycle's fields are kept
                    out.forget_fields(k - cycle_steps)
                    while fields[0] < k - cycle_steps:
                        fields.pop(0)

        record(self.current().copy())
        next_tick, last = tick, 0
        met = False
        # overflow is caught by the finiteness check at the next output, with a clear message
        with np.errstate(over="ignore", invalid="ignore"):
            for lv in self.advance(n_steps, keep):
                record(lv)
                last = lv.k
                if progress is not None and lv.k >= next_tick:
                    progress(lv.k / n_steps)
                    next_tick = lv.k + tick
                if cycle_steps is not None and lv.k % cycle_steps == 0 and lv.k >= 2 * cycle_steps:
                    assert period is not None and tol is not None
                    flush()
                    tb = tail.joined(len(columns), nr, nz)
                    sofar = {c: tb.probes[:, j] for c, j in zip(PERIODICITY_COLUMNS, watch, strict=True)}
                    ch = cycle_change(tb.time_s, sofar, period)
                    if ch is not None and ch["max"] < tol:
                        met = True
                        break
            flush()
        if last != n_steps and not met:
            raise SimulationError(f"the run stopped at step {last} of {n_steps}")
        f_levels = [k for k in fields if k <= last and (cycle_steps is None or k >= last - cycle_steps)]
        kept = out.finish(f_levels)
        tb = tail.joined(len(columns), nr, nz)
        if kept is not None:
            arrays: dict[str, Any] = kept
        else:  # the outputs went elsewhere: the result holds the tail
            e = np.empty
            arrays = {
                "time_s": tb.time_s.copy(),
                "probes": {c: tb.probes[:, i].copy() for i, c in enumerate(columns)},
                "r_mid_m": tb.r_mid_m,
                "vz_mid_m_s": tb.vz_mid_m_s,
                "vr_mid_m_s": tb.vr_mid_m_s,
                "eta_zt_m": tb.eta_zt_m,
                "field_time_s": e(0),
                "eta_field_m": e((0, nz + 1)),
                "pressure_field_pa": e((0, nz + 1)),
                "vz_field_m_s": e((0, nr, nz)),
                "vr_field_m_s": e((0, nr, nz + 1)),
            }
        result = SimulationResult(
            r_m=self.radial.r.copy(),
            z_m=self.axial.z.copy(),
            zc_m=self.axial.zc.copy(),
            problem=self.problem,
            numerics=num,
            options=self.options,
            wall_time_s=time.perf_counter() - t0,
            steps=last,
            **arrays,
        )
        cycles = last * self.dt / period if period else None
        t_tail = tb.time_s
        change = (
            cycle_change(t_tail, {c: tb.probes[:, j] for c, j in zip(PERIODICITY_COLUMNS, watch, strict=True)}, period)
            if period
            else None
        )
        result.periodicity = {
            "period_s": period,
            "cycles": None if cycles is None else round(cycles, 9),
            "change": change,
            "tolerance": tol,
            "met": None if tol is None else met,
        }
        shot = getattr(self, "shooting", None)  # the free boundary's periodic start
        if shot is not None and tol is not None:
            result.periodicity["shooting"] = shot.summary(tol)
            if not shot.converged:
                result.warnings.append(
                    f"the periodic start's shooting did not reach {tol:g} in {shot.periods} periods (residual "
                    f"{shot.residual:.3g}): the run stepped on from its best state"
                )
        # verification: the mass balance over the last cycle (or the run) and the flow-end residual
        if balance is not None:
            k0 = max(0, last - whole_cycle) if whole_cycle is not None else 0
            t0 = k0 * self.dt
            window = t_tail >= t0 - 1e-9 * max(1.0, t0)
            result.verification = {
                "mass_balance": balance.mass_balance(k0, last),
                "flow_end_residual": flow_end_residual(
                    self.problem.ends,
                    t_tail[window],
                    {c: tb.probes[window, i] for i, c in enumerate(columns) if c.startswith("flow_")},
                ),
                "window_s": [t0, last * self.dt],
            }
        # the regime of the expansion, measured on the judged part (the last cycle if there is one)
        if period and t_tail[-1] >= period:
            judged = tb.eta_zt_m[t_tail >= t_tail[-1] - period * (1 + 1e-9)]
        else:
            judged = np.array([tail.eta_max_m])
        v, fl = self.problem.vessel, self.problem.fluid
        result.regime = validity.measure(
            judged,
            v.radius_m,
            v.length_m,
            1.0 / period if period else self.problem.max_frequency_hz,
            fl.density_kg_m3,
            fl.viscosity_pa_s,
        )
        # the wall's grid-scale part at the end (a start's sudden front may pass through earlier)
        osc = validity.grid_oscillation(tb.eta_zt_m[-1:])
        result.regime["grid_oscillation"] = osc
        result.regime["grid_oscillation_flag"] = osc > validity.GRID_OSCILLATION_LIMIT
        # the tail's probes on the judged cycle (the last one if there is one)
        on = t_tail >= t_tail[-1] - period * (1 + 1e-9) if period and t_tail[-1] >= period else slice(None)
        seen = {c: tb.probes[on, i] for i, c in enumerate(columns)}
        if balance is not None:
            result.regime["corrections"] = validity.correction_sizes(
                seen, slice(None), self.options.corrections, balance.profile_sizes(k0, last)
            )
            result.regime["mass_balance"] = result.verification["mass_balance"]
            result.regime["flow_end_residual"] = result.verification["flow_end_residual"]
        # U/c: the largest cross-section mean speed at the probes over the wave speed
        speed = max(float(np.abs(seen[c]).max()) for c in PROBE_FLOWS) / (math.pi * v.radius_m**2)
        c_wave = math.sqrt(v.radius_m * v.stiffness_pa_m / (2.0 * fl.density_kg_m3))
        result.regime["speed_ratio"] = speed / c_wave
        # the pressure scale of (3.22) measured on the judged cycle: max|p − p_ref| at the probes
        result.regime["pressure_scale_pa"] = max(float(np.abs(seen[c]).max()) for c in PROBE_PRESSURES)
        outside = validity.warnings_for(
            result.regime, self.options.formulation, self.options.corrections, self.options.scheme
        )
        result.regime["outside"] = outside
        result.warnings.extend(outside)
        if tol is not None and not met:
            worst = "n/a" if change is None else f"{change['max']:.3g}"
            result.warnings.append(
                f"periodic_tolerance {tol:g} not met within duration_s = {num.duration_s:g} s "
                f"({cycles:g} cycles; last cycle-to-cycle change {worst})"
            )
        return result


def _vr_nodes(vr: np.ndarray) -> np.ndarray:
    """v_r at all axial nodes from the interior ones (end nodes extrapolated, for display)."""
    out = np.empty((vr.shape[0], vr.shape[1] + 2))
    out[:, 1:-1] = vr
    out[:, 0] = 2 * vr[:, 0] - vr[:, 1] if vr.shape[1] > 1 else vr[:, 0]
    out[:, -1] = 2 * vr[:, -1] - vr[:, -2] if vr.shape[1] > 1 else vr[:, -1]
    return out
