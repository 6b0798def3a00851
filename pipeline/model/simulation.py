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
from .corrections import convective_source, radial_velocity_nodes
from .coupled import SCHEMES, CoupledState, CoupledSystem, StepSources
from .errors import ParameterError, SimulationError
from .parameters import Fluid, Vessel
from .radial import RadialMesh

__all__ = ["Problem", "Numerics", "ModelOptions", "Simulation", "SimulationResult", "PROBE_COLUMNS"]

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


class Simulation:
    """The reduced model on one grid, with ``advance()`` as a generator of time steps.

    Parameters
    ----------
    problem : Problem
    numerics : Numerics
    options : ModelOptions
    """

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
        self.t = 0.0
        self.n = 0
        self._bblock = (0, np.zeros((0, 2)))
        self._z0: _Zeroth | None = None
        self._g = np.zeros(self.axial.n_cells)
        self._q = np.zeros(self.axial.n_cells + 1)
        self._eps_src = np.zeros_like(self.v10)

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
        self._z0 = None
        self.state0.p_last = self.zeroth_diagnostics().pressure.copy()

    # -- diagnostics at an integer time level --------------------------------------------
    _BLOCK = 4096

    def _boundary_at_step(self, k: int) -> np.ndarray:
        """(P_0, P_L) at t = k Δt [Pa], evaluated in vectorised blocks of steps."""
        start, vals = self._bblock
        if not (start <= k < start + len(vals)):
            t = (k + np.arange(self._BLOCK)) * self.dt
            vals = np.stack([self.problem.inlet(t), self.problem.outlet(t)], axis=1)
            self._bblock = (k, vals)
            start = k
        return vals[k - start]

    def _zeroth(self, st: CoupledState, k: int) -> _Zeroth:
        sysm = self.system
        flow = sysm.flow(st.vel)
        deta = sysm.deta_dt_from_flow(flow)
        p = np.empty(self.axial.n_cells + 1)
        p[1:-1] = sysm.C * st.eta[1:-1] + sysm.D * deta
        p[0], p[-1] = self._boundary_at_step(k)
        return _Zeroth(p, self.axial.gradient(p), deta, flow)

    def zeroth_diagnostics(self, k: int | None = None) -> _Zeroth:
        """Pressure, gradient, ∂η/∂t and flow of the zeroth-order state (cached per step)."""
        if self._z0 is None:
            self._z0 = self._zeroth(self.state0, self.n if k is None else k)
        return self._z0

    def _delta_inputs(self, st0: CoupledState, z0: _Zeroth) -> tuple[np.ndarray, np.ndarray]:
        """Lifted wall value g (cells) and pressure offset q (nodes) of the δ-correction."""
        R = self.problem.vessel.radius_m
        eta_c = 0.5 * (st0.eta[:-1] + st0.eta[1:])
        g = -eta_c * self.system.wall_shear_rate(st0.vel, z0.grad)
        q = -st0.eta * z0.pressure / R
        return g, q

    # -- time stepping ---------------------------------------------------------------------
    def advance(self, n_steps: int) -> Iterator[int]:
        """Advance by ``n_steps`` steps, yielding the step index after each one."""
        sysm, dt = self.system, self.dt
        R = self.problem.vessel.radius_m
        rho = self.problem.fluid.density_kg_m3
        cn = self.options.scheme == "second-order"
        for _ in range(n_steps):
            t_new = (self.n + 1) * dt
            b_old, b_new = self._boundary_at_step(self.n), self._boundary_at_step(self.n + 1)
            eta0_old = self.state0.eta.copy() if self.delta else self.state0.eta
            sysm.step_plain(self.state0, b_new, 0.5 * (b_old + b_new))
            self._z0 = None
            if self.delta:
                z0_new = self.zeroth_diagnostics(self.n + 1)
                g_new, q_new = self._delta_inputs(self.state0, z0_new)
                g_old, q_old = self._g, self._q
                zeros = np.zeros(2)
                src = StepSources(
                    end_new=zeros,
                    end_mid=zeros,
                    end_kind=self.options.delta_boundary,
                    q_new=q_new,
                    q_mid=0.5 * (q_old + q_new) if cn else q_new,
                    s_mid=-(self.state0.eta**2 - eta0_old**2) / (2.0 * R * dt),
                    e_mid=rho * (g_new - g_old) / dt,
                    flux_mid=math.pi * R * R * (0.5 * (g_old + g_new) if cn else g_new),
                )
                sysm.step(self.state1, src)
                self._g, self._q = g_new, q_new
            if self.epsilon:
                f_new = convective_source(self.radial, self.axial, self.radial.full(self.state0.vel), rho)
                rhs = sysm.heat_rhs.matvec(self.v10)
                rhs += 0.5 * (self._eps_src + f_new) if cn else f_new
                self.v10 = sysm.heat.solve(np.asfortranarray(rhs))
                self._eps_src = f_new
            self.n += 1
            self.t = t_new
            yield self.n

    # -- observation -------------------------------------------------------------------------
    def observe(self) -> dict[str, np.ndarray]:
        """The total solution at the current time level, on the whole grid.

        Returns a dict with ``eta`` and ``pressure`` (nodes), ``flow`` (cells), ``vz`` (all
        radial nodes × cells), ``vr`` (all radial nodes × interior nodes) and the parts
        ``eta00``, ``eta01``, ``flow00``, ``flow01``, ``flow10``.
        """
        sysm, R = self.system, self.problem.vessel.radius_m
        z0, st0 = self.zeroth_diagnostics(), self.state0
        vz = self.radial.full(st0.vel)
        out = {
            "eta00": st0.eta,
            "eta01": np.zeros_like(st0.eta),
            "pressure": z0.pressure.copy(),
            "flow00": z0.flow,
            "flow01": np.zeros_like(z0.flow),
            "flow10": np.zeros_like(z0.flow),
        }
        out["vr"] = radial_velocity_nodes(self.radial, self.axial, vz, z0.deta_dt)
        if self.delta:
            st1 = self.state1
            lift = math.pi * R * R * self._g
            source = -st0.eta * np.concatenate([[0.0], z0.deta_dt, [0.0]]) / R
            deta1 = sysm.deta_dt(st1.vel, extra_flux=lift, source=source)
            p1 = np.zeros_like(st1.eta)
            p1[1:-1] = sysm.C * st1.eta[1:-1] + sysm.D * deta1 + self._q[1:-1]
            if self.options.delta_boundary == "displacement":
                p1[[0, -1]] = self._q[[0, -1]]
            out["eta01"] = st1.eta
            out["pressure"] += p1
            out["flow01"] = sysm.flow(st1.vel) + lift
            vz = vz + self.radial.full(st1.vel, wall=0.0) + self._g[None, :]
        if self.epsilon:
            out["flow10"] = sysm.flow(self.v10)
            vz = vz + self.radial.full(self.v10)
        out["eta"] = out["eta00"] + out["eta01"]
        out["flow"] = out["flow00"] + out["flow01"] + out["flow10"]
        out["vz"] = vz
        return out

    def observe_probes(self) -> tuple[list[float], np.ndarray, np.ndarray]:
        """The probe row (:data:`PROBE_COLUMNS`) and the mid-tube profiles v_z(r), v_r(r).

        Only the two cells around z = L/2 are expanded to profiles, so this is cheap enough to
        call at every output time.
        """
        sysm, ax, rad = self.system, self.axial, self.radial
        j = ax.mid
        R = self.problem.vessel.radius_m
        two = slice(j - 1, j + 1)
        st0 = self.state0
        q00 = sysm.flow(st0.vel)
        vol_j = ax.volume[j]
        deta0 = (q00[j - 1] - q00[j]) / (2 * math.pi * R * vol_j)
        p = sysm.C * st0.eta[j] + sysm.D * deta0
        vz = rad.full(st0.vel[:, two])
        vr = radial_velocity_nodes(rad, ax, vz, np.array([deta0]))[:, 0]
        eta01 = 0.0
        q01 = np.zeros_like(q00)
        q10 = np.zeros_like(q00)
        if self.delta:
            st1 = self.state1
            q01 = sysm.flow(st1.vel) + math.pi * R * R * self._g
            deta1 = (q01[j - 1] - q01[j]) / (2 * math.pi * R * vol_j) - st0.eta[j] * deta0 / R
            p += sysm.C * st1.eta[j] + sysm.D * deta1 + self._q[j]
            eta01 = st1.eta[j]
            vz = vz + rad.full(st1.vel[:, two]) + self._g[None, two]
        if self.epsilon:
            q10 = sysm.flow(self.v10)
            vz = vz + rad.full(self.v10[:, two])
        flow = q00 + q01 + q10
        b = self._boundary_at_step(self.n)
        eta = st0.eta[j] + eta01
        row = [
            self.t,
            eta,
            2.0 * (R + eta),
            b[0],
            p,
            b[1],
            1.5 * flow[0] - 0.5 * flow[1],
            0.5 * (flow[j - 1] + flow[j]),
            1.5 * flow[-1] - 0.5 * flow[-2],
            0.5 * (vz[0, 0] + vz[0, 1]),
            st0.eta[j],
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

        def record(k: int) -> None:
            if k % every == 0:
                row, vzm, vrm = self.observe_probes()
                i = k // every
                probes[i] = row
                vz_mid[i], vr_mid[i] = vzm, vrm
                eta_zt[i] = self.state0.eta
                if self.delta:
                    eta_zt[i] += self.state1.eta
                if not (np.all(np.isfinite(probes[i])) and np.all(np.isfinite(vzm))):
                    raise SimulationError(
                        f"the solution became non-finite at t = {self.t:.6g} s (step {k}); "
                        "check the parameters and try a smaller time_step_s"
                    )
            if k in f_set:
                obs = self.observe()
                i = f_set[k]
                f_time[i] = self.t
                f_eta[i] = obs["eta"]
                f_p[i] = obs["pressure"]
                f_vz[i] = obs["vz"]
                vr = obs["vr"]
                f_vr[i][:, 1:-1] = vr
                f_vr[i][:, 0] = 2 * vr[:, 0] - vr[:, 1] if vr.shape[1] > 1 else vr[:, 0]
                f_vr[i][:, -1] = 2 * vr[:, -1] - vr[:, -2] if vr.shape[1] > 1 else vr[:, -1]

        record(0)
        # overflow is caught by the finiteness check at the next output, with a clear message
        with np.errstate(over="ignore", invalid="ignore"):
            for k in self.advance(n_steps):
                record(k)
                if progress is not None and k % tick == 0:
                    progress(k / n_steps)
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
