"""One simulation of the reduced model: the zeroth-order problem and its corrections,
stepped together, observed at the output times.

The total solution reported is

    η = η⁰⁰ + η⁰¹,   p − p_ref = p⁰⁰ + p⁰¹,   v_z = v_z⁰⁰ + v_z⁰¹ + v_z¹⁰,   v_r = v_r¹⁰,

with the terms of the corrections that are switched off left out. Memory is bounded by
what is kept: probes and mid-tube profiles at every output time, full (r, z) fields only at
the field times.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

from .axial import AxialGrid
from .boundary import Waveform
from .corrections import convective_source, delta_inputs, delta_sources, radial_velocity_nodes
from .coupled import SCHEMES, CoupledSystem, StepSources
from .errors import ParameterError, SimulationError
from .parameters import Fluid, Vessel
from .radial import RadialMesh
from .stacked import BlockData, coupled_data, pressure_end_displacement, step_block

__all__ = ["Problem", "Numerics", "ModelOptions", "Simulation", "SimulationResult", "Level", "PROBE_COLUMNS"]

CORRECTIONS = ("delta", "epsilon")
DELTA_BOUNDARIES = ("pressure", "displacement")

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
)


@dataclass(frozen=True)
class Problem:
    """Vessel, fluid and the two boundary pressures (relative to p_ref) [Pa]."""

    vessel: Vessel
    fluid: Fluid
    inlet: Waveform
    outlet: Waveform

    @property
    def period_s(self) -> float | None:
        """The longest period among the periodic boundary waveforms [s], or None."""
        periods = [w.period_s for w in (self.inlet, self.outlet) if w.period_s]
        return max(periods) if periods else None

    @property
    def max_frequency_hz(self) -> float:
        """Highest significant frequency of the two boundary pressures [Hz]."""
        return max(self.inlet.max_frequency_hz(), self.outlet.max_frequency_hz())

    @property
    def pressure_scale_pa(self) -> float:
        """𝒫 of (3.22): the largest boundary pressure magnitude [Pa]."""
        return max(self.inlet.amplitude_pa(), self.outlet.amplitude_pa())


@dataclass(frozen=True)
class Numerics:
    """Resolution and output times. All times in seconds.

    Attributes
    ----------
    duration_s : float
        Simulated time [s].
    axial_cells : int
        Cells along z (even).
    radial_nodes : int
        Radial nodes including r = 0 and r = R.
    time_step_s : float
        Δt [s]; must divide the duration and the output interval.
    output_interval_s : float
        Interval of probes and mid-tube profiles [s] (a multiple of Δt).
    field_interval_s : float
        Interval of full (r, z) fields [s] (a multiple of Δt).
    field_start_s : float
        First time at which fields are kept [s].
    """

    duration_s: float
    axial_cells: int
    radial_nodes: int
    time_step_s: float
    output_interval_s: float
    field_interval_s: float
    field_start_s: float

    def steps(self, interval_s: float, name: str) -> int:
        """Number of time steps in ``interval_s``; raise if it is not a whole number."""
        k = interval_s / self.time_step_s
        if k < 1 - 1e-9 or abs(k - round(k)) > 1e-6 * max(1.0, k):
            raise ParameterError(name, interval_s, f"a whole multiple of time_step_s = {self.time_step_s} s")
        return int(round(k))

    def validate(self) -> None:
        """Check the numbers fit together; raise :class:`ParameterError` if not."""
        for name in ("duration_s", "time_step_s", "output_interval_s", "field_interval_s"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ParameterError(name, v, "a time > 0 s")
        if not (isinstance(self.field_start_s, (int, float)) and 0 <= self.field_start_s <= self.duration_s):
            raise ParameterError("field_start_s", self.field_start_s, f"a time in [0, {self.duration_s}] s")
        if not (isinstance(self.axial_cells, int) and self.axial_cells >= 2 and self.axial_cells % 2 == 0):
            raise ParameterError("axial_elements", self.axial_cells, "an even integer >= 2")
        if not (isinstance(self.radial_nodes, int) and self.radial_nodes >= 3):
            raise ParameterError("radial_nodes", self.radial_nodes, "an integer >= 3")
        if self.output_interval_s > self.duration_s * (1 + 1e-12):
            raise ParameterError(
                "output_interval_s", self.output_interval_s, f"at most duration_s = {self.duration_s} s"
            )
        self.steps(self.duration_s, "duration_s")
        self.steps(self.output_interval_s, "output_interval_s")
        self.steps(self.field_interval_s, "field_interval_s")


@dataclass(frozen=True)
class ModelOptions:
    """Which parts of the model run, and how.

    Attributes
    ----------
    corrections : tuple of str
        Subset of ("delta", "epsilon"); () is the zeroth-order problem alone.
    scheme : str
        "second-order" (Crank–Nicolson, default) or "douglas-rachford" (§6, first order).
    delta_boundary : str
        End condition of the δ-correction: "pressure" (p⁰¹ = 0, default) or
        "displacement" (η⁰¹ = 0, as (5.3) prints it).
    """

    corrections: tuple[str, ...] = CORRECTIONS
    scheme: str = "second-order"
    delta_boundary: str = "pressure"

    def __post_init__(self) -> None:
        for c in self.corrections:
            if c not in CORRECTIONS:
                raise ParameterError("corrections", c, f"a subset of {list(CORRECTIONS)}")
        if len(set(self.corrections)) != len(self.corrections):
            raise ParameterError("corrections", list(self.corrections), "each correction at most once")
        if self.scheme not in SCHEMES:
            raise ParameterError("scheme", self.scheme, f"one of {list(SCHEMES)}")
        if self.delta_boundary not in DELTA_BOUNDARIES:
            raise ParameterError("delta_boundary", self.delta_boundary, f"one of {list(DELTA_BOUNDARIES)}")


@dataclass
class SimulationResult:
    """Arrays of one run, SI units throughout.

    Attributes
    ----------
    time_s : ndarray (n_out,)
        Output times [s], starting at t = 0.
    probes : dict of str -> ndarray (n_out,)
        The :data:`PROBE_COLUMNS` (pressures relative to p_ref [Pa], displacement and
        diameter [m], flow rates [m³/s], velocity [m/s]).
    r_m : ndarray (n_r,)
        Radial nodes [m], 0 .. R.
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
    wall_time_s: float = 0.0
    steps: int = 0
    extra: dict = field(default_factory=dict)


@dataclass
class _Zeroth:
    """Diagnostics of the zeroth-order state at one time level."""

    pressure: np.ndarray  # nodes [Pa]
    grad: np.ndarray  # cells [Pa/m]
    deta_dt: np.ndarray  # interior nodes [m/s]
    flow: np.ndarray  # cells [m^3/s]


@dataclass
class Level:
    """The whole discrete solution at one time level k (the parts that are switched off are
    None). Arrays are the solver's own at the current level, copies otherwise.

    Attributes
    ----------
    k : int
        Step index; t = k Δt [s].
    eta0 : ndarray (N_z+1,)
        η⁰⁰ [m].
    vel0 : ndarray (n_free, N_z)
        v_z⁰⁰ at the free radial nodes of every cell [m/s].
    eta1, vel1 : ndarray or None
        η⁰¹ [m] and the lifted v⁰¹ − g [m/s] of the δ-correction.
    v10 : ndarray (n_free, N_z) or None
        v_z¹⁰ of the ε-correction [m/s].
    g : ndarray (N_z,) or None
        Wall value of v⁰¹ at the cells [m/s].
    q : ndarray (N_z+1,) or None
        Pressure-law offset of (5.4) at the nodes [Pa].
    ends : ndarray (2,)
        The boundary pressures P_0, P_L [Pa].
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

    def copy(self) -> Level:
        """A copy that owns its arrays."""

        def cp(a):
            return None if a is None else a.copy(order="K")

        parts = (self.ends, self.eta0, self.vel0, self.eta1, self.vel1, self.v10, self.g, self.q)
        return Level(self.k, *map(cp, parts))


class Simulation:
    """The reduced model on one grid, with ``advance()`` as a generator of time levels.

    Parameters
    ----------
    problem : Problem
    numerics : Numerics
    options : ModelOptions
    """

    #: values (levels × unknowns) a block of the Crank–Nicolson path keeps at most: small
    #: enough that a block's arrays stay in cache (see :mod:`pipeline.model.stacked`)
    BLOCK_VALUES = 2**16

    def __init__(self, problem: Problem, numerics: Numerics, options: ModelOptions | None = None) -> None:
        numerics.validate()
        self.problem, self.numerics = problem, numerics
        self.options = options or ModelOptions()
        v, f = problem.vessel, problem.fluid
        for w in (problem.inlet, problem.outlet):
            check = getattr(w, "check_covers", None)
            if check is not None:
                check(numerics.duration_s)
        self.axial = AxialGrid(v.length_m, numerics.axial_cells)
        self.radial = RadialMesh(v.radius_m, numerics.radial_nodes, no_slip=f.viscosity_pa_s > 0)
        self.dt = numerics.time_step_s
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
        )
        self.delta = "delta" in self.options.corrections
        self.epsilon = "epsilon" in self.options.corrections
        self.state0 = self.system.rest_state()
        self.state1 = self.system.rest_state()
        self.v10 = np.zeros((self.radial.n_free, self.axial.n_cells), order="F")
        self.n = 0
        #: step the general per-step path even for Crank–Nicolson (the reference of a test)
        self.per_step = self.options.scheme != "second-order"
        #: steps per block: up to 64 (Python's per-call cost shared), fewer on big grids
        self.block_steps = int(np.clip(self.BLOCK_VALUES // (self.axial.n_cells * self.radial.n_nodes), 1, 64))
        self._z0: _Zeroth | None = None
        # δ data (g, q) and ε load at the current level; None = not yet computed
        self._gq: tuple[np.ndarray, np.ndarray] | None = None
        self._eps_src: np.ndarray | None = None
        self._ends_now: tuple[int, np.ndarray] = (-1, np.zeros(2))

    @property
    def t(self) -> float:
        """Current time [s]."""
        return self.n * self.dt

    def set_state(self, eta_m: np.ndarray, vz_cells_m_s: np.ndarray) -> None:
        """Start the zeroth-order problem from a given state instead of rest.

        Parameters
        ----------
        eta_m : ndarray (N_z+1,)
            Displacement at the axial nodes [m].
        vz_cells_m_s : ndarray (N_r, N_z)
            Axial velocity at all radial nodes of every cell [m/s] (the wall row is ignored
            when μ > 0).
        """
        self.state0.eta[:] = eta_m
        self.state0.vel = np.asfortranarray(np.asarray(vz_cells_m_s, dtype=float)[: self.radial.n_free].copy())
        self._z0, self._gq, self._eps_src = None, None, None
        self.state0.p_last = self.zeroth_diagnostics().pressure.copy()

    # -- diagnostics -------------------------------------------------------------------------
    def boundary(self, k) -> np.ndarray:
        """(P_0, P_L) at the step indices ``k`` [Pa], shape (len(k), 2)."""
        t = np.asarray(k) * self.dt
        return np.stack([self.problem.inlet(t), self.problem.outlet(t)], axis=1)

    def _ends(self) -> np.ndarray:
        """(P_0, P_L) at the current level [Pa] (cached)."""
        if self._ends_now[0] != self.n:
            self._ends_now = (self.n, self.boundary([self.n])[0])
        return self._ends_now[1]

    def _zeroth(self, eta: np.ndarray, vel: np.ndarray, ends: np.ndarray) -> _Zeroth:
        p, grad, deta, flow = self.system.levels_diagnostics(eta[None, :], vel, ends[None, :])
        return _Zeroth(p[0], grad[0], deta[0], flow[0])

    def zeroth_diagnostics(self) -> _Zeroth:
        """Pressure, gradient, ∂η/∂t and flow of the current zeroth-order state (cached)."""
        if self._z0 is None:
            self._z0 = self._zeroth(self.state0.eta, self.state0.vel, self._ends())
        return self._z0

    def _delta_gq(self) -> tuple[np.ndarray, np.ndarray]:
        """(g, q) of the δ-correction at the current level."""
        if self._gq is None:
            z0 = self.zeroth_diagnostics()
            st0 = self.state0
            g, q = delta_inputs(self.system, st0.eta[None, :], st0.vel, z0.pressure[None], z0.grad[None])
            self._gq = (g[0], q[0])
        return self._gq

    def _convective_load(self) -> np.ndarray:
        """The load of (5.6) at the current level."""
        if self._eps_src is None:
            rho = self.problem.fluid.density_kg_m3
            self._eps_src = convective_source(self.radial, self.axial, self.radial.full(self.state0.vel), rho)
        return self._eps_src

    def current(self) -> Level:
        """The solution at the current level (the solver's arrays, not copies)."""
        g, q = self._delta_gq() if self.delta else (None, None)
        return Level(
            self.n,
            self._ends(),
            self.state0.eta,
            self.state0.vel,
            self.state1.eta if self.delta else None,
            self.state1.vel if self.delta else None,
            self.v10 if self.epsilon else None,
            g,
            q,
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
        behind the zeroth order (:mod:`pipeline.model.stacked`), so ``self`` is consistent
        only once the generator is exhausted — use the yielded levels. Douglas–Rachford (and
        ``per_step``) steps everything one step at a time.
        """
        if self.per_step:
            yield from self._advance_per_step(n_steps, keep)
        else:
            yield from self._advance_blocks(n_steps, keep)

    def _advance_per_step(self, n_steps: int, keep) -> Iterator[Level]:
        sysm, dt = self.system, self.dt
        R = self.problem.vessel.radius_m
        rho = self.problem.fluid.density_kg_m3
        cn = self.options.scheme == "second-order"
        zeros = np.zeros(2)
        # boundary values and kept steps are evaluated for chunks of steps at once
        chunk, ends, mask = 0, np.zeros((0, 2)), None
        for step in range(n_steps):
            if step == chunk:
                ks = self.n + np.arange(min(4096, n_steps - step) + 1)
                ends, mask = self.boundary(ks), None if keep is None else keep(ks[1:])
                chunk, base = step + len(ks) - 1, step
            b_old, b_new = ends[step - base], ends[step - base + 1]
            gq_old = self._delta_gq() if self.delta else None
            f_old = self._convective_load() if self.epsilon else None
            eta0_old = self.state0.eta.copy() if self.delta else None
            sysm.step(self.state0, StepSources(end_new=b_new, end_mid=0.5 * (b_old + b_new)))
            self.n += 1
            self._z0, self._gq, self._eps_src = None, None, None
            self._ends_now = (self.n, b_new)
            if self.delta:
                assert gq_old is not None and eta0_old is not None
                g_new, q_new = self._delta_gq()
                src = delta_sources(
                    np.stack([gq_old[0], g_new]),
                    np.stack([gq_old[1], q_new]),
                    np.stack([eta0_old, self.state0.eta]),
                    R,
                    rho,
                    dt,
                    midpoint=cn,
                )
                sources = {key: val[0] for key, val in src.items()}
                sysm.step(
                    self.state1,
                    StepSources(end_new=zeros, end_mid=zeros, end_kind=self.options.delta_boundary, **sources),
                )
            if self.epsilon:
                f_new = self._convective_load()
                rhs = sysm.heat_rhs.matvec(self.v10)
                rhs += 0.5 * (f_old + f_new) if cn else f_new
                self.v10 = sysm.heat.solve(np.asfortranarray(rhs))
            if mask is not None and mask[step - base]:
                yield self.current().copy()

    def _advance_blocks(self, n_steps: int, keep) -> Iterator[Level]:
        """Crank–Nicolson in blocks. The corrections run one block behind the zeroth order,
        stacked with it in the same solves: while the zeroth order steps block j, the
        corrections step block j−1, whose data were computed at once from the zeroth-order
        levels of that block (:mod:`pipeline.model.stacked`)."""
        sysm = self.system
        end = self.n + n_steps
        corrected = self.delta or self.epsilon
        pending: _Pending | None = None
        while self.n < end or pending is not None:
            if self.n >= end:  # the last block of the corrections, alone
                assert pending is not None
                yield from pending.levels(self, self._step_systems(pending.data, False, True, pending.mask))
                pending = None
                continue
            steps = min(self.block_steps, end - self.n)
            ks = self.n + np.arange(steps + 1)
            b = self.boundary(ks)
            b_mid = 0.5 * (b[:-1] + b[1:])
            data = coupled_data(sysm, b_mid, pressure_end_displacement(sysm, self.state0.eta[[0, -1]], b[1:], b_mid))
            mask = None if keep is None else keep(ks[1:])
            if not corrected:
                kept0 = self._step_systems(data, True, False, mask)
                self.n += steps
                for i, e, v in kept0:
                    yield Level(int(ks[i]), b[i], e[:, 0], v)
                continue
            nz, nf = self.axial.n_cells, self.radial.n_free
            trace = (np.empty((steps + 1, nz + 1)), np.empty((nf, steps + 1, nz)))
            trace[0][0], trace[1][:, 0] = self.state0.eta, self.state0.vel
            if pending is None:
                self._step_systems(data, True, False, trace=trace)
            else:
                # only the last zeroth-order block can be shorter than the pending one
                both = data.stacked_with(pending.data.part(0, steps))
                pmask = pending.mask
                kept = self._step_systems(both, True, True, None if pmask is None else pmask[:steps], trace)
                if steps < pending.data.steps:
                    rest = pending.data.part(steps, pending.data.steps)
                    more = self._step_systems(rest, False, True, None if pmask is None else pmask[steps:])
                    kept += [(i + steps, e, v) for i, e, v in more]
                yield from pending.levels(self, kept)
            self.n += steps
            pending = self._corrections_data(ks, b, mask, trace)
        self._z0, self._eps_src = None, None

    def _step_systems(self, data: BlockData, zeroth: bool, corrections: bool, keep=None, trace=None) -> list:
        """:func:`step_block` on the current states of the chosen systems (in the order
        zeroth, δ, ε), writing the results back."""
        nz = self.axial.n_cells
        coupled = ([self.state0] if zeroth else []) + ([self.state1] if corrections and self.delta else [])
        vels = [st.vel for st in coupled] + ([self.v10] if corrections and self.epsilon else [])
        if coupled:
            eta = np.asfortranarray(np.stack([st.eta for st in coupled], axis=1))
        else:
            eta = np.empty((nz + 1, 0), order="F")
        vel = vels[0] if len(vels) == 1 else np.asfortranarray(np.hstack(vels))
        vel, kept = step_block(self.system, eta, vel, data, len(coupled), keep, trace)
        for c, st in enumerate(coupled):
            st.eta[:] = eta[:, c]
            st.vel = vel[:, c * nz : (c + 1) * nz]
        if corrections and self.epsilon:
            self.v10 = vel[:, -nz:]
        return kept

    def _corrections_data(self, ks, b, mask, trace) -> _Pending:
        """The data of both corrections for the block whose zeroth-order levels are ``trace``
        (the corrections are at the block's first level)."""
        sysm = self.system
        R, rho = self.problem.vessel.radius_m, self.problem.fluid.density_kg_m3
        steps = len(ks) - 1
        trace_eta, trace_vel = trace
        vel2d = trace_vel.reshape(trace_vel.shape[0], -1)
        data = BlockData(steps)
        g = q = None
        if self.delta:
            p, grad, _, _ = sysm.levels_diagnostics(trace_eta, vel2d, b)
            g, q = delta_inputs(sysm, trace_eta, vel2d, p, grad)
            src = delta_sources(g, q, trace_eta, R, rho, self.dt, midpoint=True)
            q_new = src.pop("q_new")
            if self.options.delta_boundary == "pressure":  # p⁰¹ = 0: C η + D η' = −q at the ends
                p_ends = np.zeros((steps, 2))
                eta_ends = pressure_end_displacement(
                    sysm, self.state1.eta[[0, -1]], -q_new[:, [0, -1]], -src["q_mid"][:, [0, -1]]
                )
            else:  # η⁰¹ = 0, so p⁰¹ = q there
                p_ends, eta_ends = src["q_mid"][:, [0, -1]], np.zeros((steps, 2))
            data = coupled_data(sysm, p_ends, eta_ends, **src)
        if self.epsilon:
            f = convective_source(self.radial, self.axial, self.radial.full(trace_vel), rho)
            data.heat = np.ascontiguousarray(np.moveaxis(0.5 * (f[:, :-1] + f[:, 1:]), 1, 0))
        if g is not None and q is not None:
            self._gq = (g[-1], q[-1])
        return _Pending(ks, b, trace_eta, trace_vel, g, q, data, mask)

    # -- observation -------------------------------------------------------------------------
    def observe(self, level: Level | None = None) -> dict[str, np.ndarray]:
        """The total solution at one level (default: the current one), on the whole grid.

        Returns a dict with ``eta`` and ``pressure`` (nodes), ``flow`` (cells), ``vz`` (all
        radial nodes × cells), ``vr`` (all radial nodes × interior nodes) and the parts
        ``eta00``, ``eta01``, ``flow00``, ``flow01``, ``flow10``.
        """
        lv = self.current() if level is None else level
        sysm, R = self.system, self.problem.vessel.radius_m
        z0 = self.zeroth_diagnostics() if level is None else self._zeroth(lv.eta0, lv.vel0, lv.ends)
        vz = self.radial.full(lv.vel0)
        out = {
            "eta00": lv.eta0,
            "eta01": np.zeros_like(lv.eta0),
            "pressure": z0.pressure.copy(),
            "flow00": z0.flow,
            "flow01": np.zeros_like(z0.flow),
            "flow10": np.zeros_like(z0.flow),
        }
        out["vr"] = radial_velocity_nodes(self.radial, self.axial, vz, z0.deta_dt)
        if lv.eta1 is not None and lv.vel1 is not None and lv.g is not None and lv.q is not None:
            lift = math.pi * R * R * lv.g
            source = -lv.eta0 * np.concatenate([[0.0], z0.deta_dt, [0.0]]) / R
            deta1 = sysm.deta_dt(lv.vel1, extra_flux=lift, source=source)
            p1 = np.zeros_like(lv.eta1)
            p1[1:-1] = sysm.C * lv.eta1[1:-1] + sysm.D * deta1 + lv.q[1:-1]
            if self.options.delta_boundary == "displacement":
                p1[[0, -1]] = lv.q[[0, -1]]
            out["eta01"] = lv.eta1
            out["pressure"] += p1
            out["flow01"] = sysm.flow(lv.vel1) + lift
            vz = vz + self.radial.full(lv.vel1, wall=0.0) + lv.g[None, :]
        if lv.v10 is not None:
            out["flow10"] = sysm.flow(lv.v10)
            vz = vz + self.radial.full(lv.v10)
        out["eta"] = out["eta00"] + out["eta01"]
        out["flow"] = out["flow00"] + out["flow01"] + out["flow10"]
        out["vz"] = vz
        return out

    def observe_probes(self, level: Level | None = None) -> tuple[list[float], np.ndarray, np.ndarray]:
        """The probe row (:data:`PROBE_COLUMNS`) and the mid-tube profiles v_z(r), v_r(r) at
        one level (default: the current one).

        Only the two cells around z = L/2 are expanded to profiles, so this is cheap enough to
        call at every output time.
        """
        lv = self.current() if level is None else level
        sysm, ax, rad = self.system, self.axial, self.radial
        j = ax.mid
        R = self.problem.vessel.radius_m
        two = slice(j - 1, j + 1)
        q00 = sysm.flow(lv.vel0)
        vol_j = ax.volume[j]
        deta0 = (q00[j - 1] - q00[j]) / (2 * math.pi * R * vol_j)
        p = sysm.C * lv.eta0[j] + sysm.D * deta0
        vz = rad.full(lv.vel0[:, two])
        vr = radial_velocity_nodes(rad, ax, vz, np.array([deta0]))[:, 0]
        eta01 = 0.0
        q01 = np.zeros_like(q00)
        q10 = np.zeros_like(q00)
        if lv.eta1 is not None and lv.vel1 is not None and lv.g is not None and lv.q is not None:
            q01 = sysm.flow(lv.vel1) + math.pi * R * R * lv.g
            deta1 = (q01[j - 1] - q01[j]) / (2 * math.pi * R * vol_j) - lv.eta0[j] * deta0 / R
            p += sysm.C * lv.eta1[j] + sysm.D * deta1 + lv.q[j]
            eta01 = lv.eta1[j]
            vz = vz + rad.full(lv.vel1[:, two]) + lv.g[None, two]
        if lv.v10 is not None:
            q10 = sysm.flow(lv.v10)
            vz = vz + rad.full(lv.v10[:, two])
        flow = q00 + q01 + q10
        b = lv.ends
        eta = lv.eta0[j] + eta01
        row = [
            lv.k * self.dt,
            eta,
            2.0 * (R + eta),
            b[0],
            p,
            b[1],
            1.5 * flow[0] - 0.5 * flow[1],
            0.5 * (flow[j - 1] + flow[j]),
            1.5 * flow[-1] - 0.5 * flow[-2],
            0.5 * (vz[0, 0] + vz[0, 1]),
            lv.eta0[j],
            eta01,
            0.5 * (q00[j - 1] + q00[j]),
            0.5 * (q01[j - 1] + q01[j]),
            0.5 * (q10[j - 1] + q10[j]),
        ]
        return row, 0.5 * (vz[:, 0] + vz[:, 1]), vr

    def run(self, progress: Callable[[float], None] | None = None) -> SimulationResult:
        """Run the whole duration and collect the outputs.

        Parameters
        ----------
        progress : callable, optional
            Called with the fraction done (0..1) about a hundred times per run.
        """
        num = self.numerics
        n_steps = num.steps(num.duration_s, "duration_s")
        every = num.steps(num.output_interval_s, "output_interval_s")
        f_every = num.steps(num.field_interval_s, "field_interval_s")
        f_first = int(math.ceil(num.field_start_s / self.dt - 1e-9))
        n_out = n_steps // every + 1
        f_steps = [k for k in range(f_first, n_steps + 1) if (k - f_first) % f_every == 0]
        nr, nz = self.radial.n_nodes, self.axial.n_cells
        probes = np.empty((n_out, len(PROBE_COLUMNS)))
        vz_mid = np.empty((n_out, nr))
        vr_mid = np.empty((n_out, nr))
        eta_zt = np.empty((n_out, nz + 1))
        nf = len(f_steps)
        f_time = np.empty(nf)
        f_eta = np.empty((nf, nz + 1))
        f_p = np.empty((nf, nz + 1))
        f_vz = np.empty((nf, nr, nz))
        f_vr = np.empty((nf, nr, nz + 1))
        f_set = {k: i for i, k in enumerate(f_steps)}
        t0 = time.perf_counter()
        tick = max(1, n_steps // 100)

        f_array = np.array(f_steps, dtype=int)

        def keep(ks: np.ndarray) -> np.ndarray:
            return (ks % every == 0) | np.isin(ks, f_array)

        def record(lv: Level) -> None:
            k = lv.k
            if k % every == 0:
                row, vzm, vrm = self.observe_probes(lv)
                i = k // every
                probes[i] = row
                vz_mid[i], vr_mid[i] = vzm, vrm
                eta_zt[i] = lv.eta0
                if lv.eta1 is not None:
                    eta_zt[i] += lv.eta1
                if not (np.all(np.isfinite(probes[i])) and np.all(np.isfinite(vzm))):
                    raise SimulationError(
                        f"the solution became non-finite at t = {k * self.dt:.6g} s (step {k}); "
                        "check the parameters and try a smaller time_step_s"
                    )
            if k in f_set:
                obs = self.observe(lv)
                i = f_set[k]
                f_time[i] = k * self.dt
                f_eta[i] = obs["eta"]
                f_p[i] = obs["pressure"]
                f_vz[i] = obs["vz"]
                vr = obs["vr"]
                f_vr[i][:, 1:-1] = vr
                f_vr[i][:, 0] = 2 * vr[:, 0] - vr[:, 1] if vr.shape[1] > 1 else vr[:, 0]
                f_vr[i][:, -1] = 2 * vr[:, -1] - vr[:, -2] if vr.shape[1] > 1 else vr[:, -1]

        record(self.current())
        next_tick = tick
        # overflow is caught by the finiteness check at the next output, with a clear message
        with np.errstate(over="ignore", invalid="ignore"):
            for lv in self.advance(n_steps, keep):
                record(lv)
                if progress is not None and lv.k >= next_tick:
                    progress(lv.k / n_steps)
                    next_tick = lv.k + tick
        if not np.all(np.isfinite(self.state0.eta)):
            raise SimulationError(f"the solution became non-finite before t = {self.t:.6g} s")
        return SimulationResult(
            time_s=probes[:, 0].copy(),
            probes={c: probes[:, i].copy() for i, c in enumerate(PROBE_COLUMNS)},
            r_m=self.radial.r.copy(),
            z_m=self.axial.z.copy(),
            zc_m=self.axial.zc.copy(),
            vz_mid_m_s=vz_mid,
            vr_mid_m_s=vr_mid,
            eta_zt_m=eta_zt,
            field_time_s=f_time,
            eta_field_m=f_eta,
            pressure_field_pa=f_p,
            vz_field_m_s=f_vz,
            vr_field_m_s=f_vr,
            problem=self.problem,
            numerics=num,
            options=self.options,
            wall_time_s=time.perf_counter() - t0,
            steps=n_steps,
        )


@dataclass
class _Pending:
    """A block whose zeroth order is done and whose corrections are still to step."""

    ks: np.ndarray
    ends: np.ndarray
    eta0: np.ndarray
    vel0: np.ndarray
    g: np.ndarray | None
    q: np.ndarray | None
    data: BlockData
    mask: np.ndarray | None

    def levels(self, sim: Simulation, kept: list) -> Iterator[Level]:
        """The kept levels of this block: its zeroth order joined with the corrections."""
        nz = sim.axial.n_cells
        for i, e, v in kept:
            off = v.shape[1] - nz * (int(sim.delta) + int(sim.epsilon))
            yield Level(
                int(self.ks[i]),
                self.ends[i],
                self.eta0[i],
                self.vel0[:, i],
                e[:, -1] if sim.delta else None,
                v[:, off : off + nz] if sim.delta else None,
                v[:, -nz:] if sim.epsilon else None,
                None if self.g is None else self.g[i],
                None if self.q is None else self.q[i],
            )
