"""The inputs of a simulation: the physical problem, the numerics and the model options.

All times are in seconds, pressures relative to the reference pressure p_ref [Pa].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .boundary import Waveform
from .coupled import SCHEMES
from .ends import EndCondition, PressureEnd, check_pair
from .errors import ParameterError
from .parameters import Fluid, Vessel
from .radial import RADIAL_BASES

__all__ = [
    "Problem",
    "Numerics",
    "ModelOptions",
    "CORRECTIONS",
    "DEFAULT_CORRECTIONS",
    "default_corrections",
    "NETWORK_CORRECTIONS",
    "DELTA_BOUNDARIES",
    "EPSILON_BOUNDARIES",
    "PRESSURE_LAWS",
    "STARTS",
    "FORMULATIONS",
    "EndsTiming",
]

#: "epsilon" is the consistent ε-correction (η¹⁰, p¹⁰, v¹⁰ with its own mass balance and the
#: unforced end laws); "epsilon-paper" the heat equation (5.6) alone, as the paper prints it
CORRECTIONS = ("delta", "epsilon", "epsilon-paper")
#: the corrections a network runs: the paper's (5.6), "epsilon-paper", has no end or junction
#: law (its flow is not conserved), so it runs on one vessel only
NETWORK_CORRECTIONS = ("delta", "epsilon")
#: the default correction set of each formulation: the one closest to the independent benchmark
#: (the carotid's 3D solution, one alignment shift for every candidate; README, docs/model.md):
#: ["epsilon"] for the expansion (mean of its six errors 0.42 of the 1D FV scheme's, the largest
#: 0.59; the zeroth order 0.42 / 0.69, with δ 0.70 / 0.81, both 0.82 / 0.97); [] for the
#: free-boundary formulation (0.68 / 0.80; with its consistent ε-correction 0.79 / 0.93, with
#: (4.26) as printed 6.4 / 22.8)
DEFAULT_CORRECTIONS = ("epsilon",)
FREE_BOUNDARY_DEFAULT_CORRECTIONS: tuple[str, ...] = ()
DELTA_BOUNDARIES = ("pressure", "displacement")
#: p¹⁰ at a prescribed-pressure end: 0 ("static": the given pressure is the static one) or
#: −ρ⟨v⁰⁰²⟩/2 ("total": the O(ε) part of (3.5), the given pressure being p + ρv²/2)
EPSILON_BOUNDARIES = ("static", "total")
PRESSURE_LAWS = ("deformed", "linear")
STARTS = ("rest", "periodic")
#: how a network's run started periodic gets its levels: stepped from the discrete orbit, or
#: the semi-discrete periodic solution at the output times (zeroth order; network_orbit)
PERIODIC_SOLUTIONS = ("stepped", "semi-discrete")


def default_corrections(formulation: str) -> tuple[str, ...]:
    """The default ``corrections`` of a formulation (:data:`DEFAULT_CORRECTIONS`, or
    :data:`FREE_BOUNDARY_DEFAULT_CORRECTIONS` for "free-boundary")."""
    return FREE_BOUNDARY_DEFAULT_CORRECTIONS if formulation == "free-boundary" else DEFAULT_CORRECTIONS


#: bounds on a run, checked before anything is allocated (Numerics.validate)
MAX_DURATION_S = 1e6
MAX_AXIAL_CELLS = 2**20
MAX_RADIAL_NODES = {"spectral": 256, "p1": 4096}  # the spectral matrices are dense
MAX_WORK = 5e10  # unknown-steps: ~12 min for the zeroth order at 15 ns each, ~1.5 h with both corrections
MAX_OUTPUT_BYTES = 4e9
FORMULATIONS = ("expansion", "free-boundary")


class EndsTiming:
    """The time scales of a set of end conditions (``self.ends``): their common period, whether
    they are periodic, their highest significant frequency. Shared by one vessel's
    :class:`Problem` and a network's."""

    @property
    def ends(self) -> tuple[EndCondition, ...]:  # pragma: no cover - interface
        raise NotImplementedError

    @property
    def period_s(self) -> float | None:
        """The longest period among the periodic forcings [s], or None."""
        periods = [e.period_s for e in self.ends if e.period_s]
        return max(periods) if periods else None

    @property
    def periodic(self) -> bool:
        """Whether every forcing is periodic from t = 0 with one common period."""
        p = self.period_s
        if p is None:
            return False
        for e in self.ends:
            q = e.period_s
            if e.forced and q is None:
                return False
            if q is not None and abs(p / q - round(p / q)) > 1e-9:
                return False
        return True

    @property
    def max_frequency_hz(self) -> float:
        """Highest significant frequency of the forcings [Hz]."""
        out = 0.0
        for e in self.ends:
            f, a = e.spectrum()
            if len(a) and max(a) > 0:
                out = max(out, float(f[[i for i, x in enumerate(a) if x > 1e-3 * max(a)][-1]]))
        return out or 1.0 / (self.period_s or 1.0)


@dataclass(frozen=True)
class Problem(EndsTiming):
    """Vessel, fluid and the two end conditions.

    Parameters
    ----------
    vessel : Vessel
    fluid : Fluid
    inlet, outlet : EndCondition or Waveform
        The conditions at z = 0 and z = L (:mod:`pipeline.model.ends`); a bare waveform is a
        prescribed pressure p − p_ref [Pa], the paper's (3.5).
    """

    vessel: Vessel
    fluid: Fluid
    inlet: EndCondition | Waveform
    outlet: EndCondition | Waveform

    def __post_init__(self) -> None:
        for side in ("inlet", "outlet"):
            end = getattr(self, side)
            if isinstance(end, Waveform):
                object.__setattr__(self, side, PressureEnd(end, side))
            elif not isinstance(end, EndCondition):
                raise ParameterError(side, type(end).__name__, "an end condition or a pressure waveform")
        check_pair(*self.ends)

    @property
    def ends(self) -> tuple[EndCondition, EndCondition]:
        """(inlet, outlet) as end conditions."""
        assert isinstance(self.inlet, EndCondition) and isinstance(self.outlet, EndCondition)
        return self.inlet, self.outlet

    @property
    def pressure_scale_pa(self) -> float:
        """𝒫 of (3.22): the largest end-pressure magnitude [Pa], estimated before the run.

        A prescribed pressure gives it directly; a flow into a resistance or Windkessel gives
        max|Q|·(R + R2 or R1 + R2) + |P_v| (the steady response, an estimate)."""
        known = [s for s in (e.pressure_scale_pa() for e in self.ends) if s is not None]
        flows = [s for s in (e.flow_scale_m3_s() for e in self.ends) if s is not None]
        out = self.ends[1]
        z0 = out.impedance(0.0)
        if flows and z0 is not None:
            known.append(max(flows) * abs(z0) + abs(out.mean_offset_pa()))
        return max(known) if known else 0.0


@dataclass(frozen=True)
class Numerics:
    """Resolution and output times. All times in seconds.

    Attributes
    ----------
    duration_s : float
        Simulated time [s] (the upper bound when ``periodic_tolerance`` is set).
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
        First time at which fields are kept [s] (counted back from the end of the run when
        the run stops early on ``periodic_tolerance``: fields cover its last cycle).
    start : str
        "rest" (3.8) or "periodic": the discrete periodic state of the zeroth-order problem
        and of the corrections' linear systems (:mod:`pipeline.model.periodic`).
    radial_basis : str
        "p1" (linear elements on a sine-graded mesh) or "spectral" (Lagrange polynomials in
        (r/R)² at Gauss–Lobatto points; :mod:`pipeline.model.radial`).
    periodic_tolerance : float or None
        Stop at the end of the first whole cycle whose change from the previous one (η, p,
        Q at mid-tube, each relative to its range over the cycle) is below this [-].
    """

    duration_s: float
    axial_cells: int
    radial_nodes: int
    time_step_s: float
    output_interval_s: float
    field_interval_s: float
    field_start_s: float
    start: str = "rest"
    periodic_tolerance: float | None = None
    radial_basis: str = "p1"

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
        if self.start not in STARTS:
            raise ParameterError("start", self.start, f"one of {list(STARTS)}")
        if self.radial_basis not in RADIAL_BASES:
            raise ParameterError("radial_basis", self.radial_basis, f"one of {list(RADIAL_BASES)}")
        tol = self.periodic_tolerance
        if tol is not None and not (isinstance(tol, (int, float)) and math.isfinite(tol) and 0 < tol < 1):
            raise ParameterError("periodic_tolerance", tol, "a relative change in (0, 1)")
        if self.duration_s > MAX_DURATION_S:
            raise ParameterError("duration_s", self.duration_s, f"a time of at most {MAX_DURATION_S:g} s")
        if self.axial_cells > MAX_AXIAL_CELLS:
            raise ParameterError("axial_elements", self.axial_cells, f"at most {MAX_AXIAL_CELLS}")
        limit = MAX_RADIAL_NODES[self.radial_basis]
        if self.radial_nodes > limit:
            raise ParameterError(
                "radial_nodes", self.radial_nodes, f"at most {limit} with the {self.radial_basis} basis"
            )
        n_steps = self.steps(self.duration_s, "duration_s")
        every = self.steps(self.output_interval_s, "output_interval_s")
        self.steps(self.field_interval_s, "field_interval_s")
        self.check_budget(n_steps, every)

    def work(self) -> float:
        """The run's size: time steps × axial nodes × radial nodes [unknown·steps]."""
        return self.duration_s / self.time_step_s * (self.axial_cells + 1) * self.radial_nodes

    def check_budget(self, n_steps: int, every: int) -> None:
        """Refuse, before anything is allocated, a run whose work or kept output exceeds the
        bounds (:data:`MAX_WORK`, :data:`MAX_OUTPUT_BYTES`), with the estimate."""
        work = float(n_steps) * (self.axial_cells + 1) * self.radial_nodes
        if work > MAX_WORK:
            minutes = work * 15e-9 / 60.0
            raise ParameterError(
                "time_step_s",
                self.time_step_s,
                f"a run of at most {MAX_WORK:.0e} unknown-steps: {n_steps} steps x {self.axial_cells + 1} x "
                f"{self.radial_nodes} nodes = {work:.2e} (about {minutes:.0f} min for the zeroth order alone at "
                "15 ns each); lengthen time_step_s, coarsen the grid or shorten duration_s",
            )
        n_out = n_steps // every + 1
        per_output = 8 * (2 * self.radial_nodes + self.axial_cells + 1 + 20)
        if n_out * per_output > MAX_OUTPUT_BYTES:
            raise ParameterError(
                "output_interval_s",
                self.output_interval_s,
                f"at most {MAX_OUTPUT_BYTES / 1e9:g} GB of kept output: {n_out} output times x {per_output} bytes "
                f"= {n_out * per_output / 1e9:.3g} GB; lengthen output_interval_s",
            )


@dataclass(frozen=True)
class ModelOptions:
    """Which parts of the model run, and how.

    Attributes
    ----------
    corrections : tuple of str
        Subset of ("delta", "epsilon", "epsilon-paper"); () is the zeroth-order problem alone.
        "epsilon" is the consistent ε-correction: (η¹⁰, p¹⁰, v¹⁰) solve the δ-correction's
        coupled system (mass balance, wall law, each end's law without forcing) with the
        convective forcing −ρ(v_r⁰⁰ ∂_r v_z⁰⁰ + v_z⁰⁰ ∂_z v_z⁰⁰) in the momentum equation.
        "epsilon-paper" is (5.6) as printed: the heat equation alone, with no pressure or
        displacement of its own (its mean flow is not small on periodic states; docs/model.md).
        At most one of the two. With ``formulation = "free-boundary"`` "epsilon" is the
        consistent correction linearised about the zeroth order's moving domain and
        "epsilon-paper" (4.26) as printed, the moving-domain form of (5.6).
    scheme : str
        "second-order" (Crank–Nicolson, default) or "douglas-rachford" (§6, first order).
    delta_boundary : str
        End condition of the δ-correction at a prescribed-pressure end: "pressure"
        (p⁰¹ = 0, default) or "displacement" (η⁰¹ = 0, as (5.3) prints it). Flux ends
        (flow, resistance, Windkessel) give the δ-correction their own law without forcing.
    pressure_law : str
        How the wall force depends on the displacement beyond the zeroth order: "deformed"
        (default, the paper's dynamic condition (3.10) p (1 + η/R) = C0 η + D0 ∂η/∂t, whose
        expansion gives the offset of (5.4)), or "linear" (p = C0 η + D0 ∂η/∂t exactly, the
        tube law of 1D benchmarks; the δ-correction then has no pressure offset). The zeroth
        order is the same for both.
    epsilon_boundary : str
        p¹⁰ of the consistent ε-correction at a prescribed-pressure end: "static" (p¹⁰ = 0,
        default: the given pressure is the static pressure) or "total" (p¹⁰ = −ρ⟨v⁰⁰²⟩/2, the
        O(ε) part of (3.5) when the given pressure is p + ρ v_z²/2, ⟨·⟩ the cross-section mean).
    formulation : str
        "expansion" (default: the fixed-domain problems (5.1)–(5.6) about the radius R) or
        "free-boundary" (the nonlinear problem (4.17) on the moving domain, with its
        ε-correction when ``corrections`` holds "epsilon" or "epsilon-paper";
        :mod:`pipeline.model.free_boundary`).

    The wall law's prestress term is a property of the vessel
    (:attr:`~pipeline.model.parameters.Vessel.prestress_term`), set by ``[model]
    prestress_term`` in a configuration.
    """

    corrections: tuple[str, ...] = DEFAULT_CORRECTIONS
    scheme: str = "second-order"
    delta_boundary: str = "pressure"
    pressure_law: str = "deformed"
    formulation: str = "expansion"
    epsilon_boundary: str = "static"

    def __post_init__(self) -> None:
        for c in self.corrections:
            if c not in CORRECTIONS:
                raise ParameterError("corrections", c, f"a subset of {list(CORRECTIONS)}")
        if len(set(self.corrections)) != len(self.corrections):
            raise ParameterError("corrections", list(self.corrections), "each correction at most once")
        if "epsilon" in self.corrections and "epsilon-paper" in self.corrections:
            raise ParameterError(
                "corrections", list(self.corrections), 'at most one of "epsilon" (consistent) and "epsilon-paper" (5.6)'
            )
        if self.epsilon_boundary not in EPSILON_BOUNDARIES:
            raise ParameterError("epsilon_boundary", self.epsilon_boundary, f"one of {list(EPSILON_BOUNDARIES)}")
        if self.scheme not in SCHEMES:
            raise ParameterError("scheme", self.scheme, f"one of {list(SCHEMES)}")
        if self.delta_boundary not in DELTA_BOUNDARIES:
            raise ParameterError("delta_boundary", self.delta_boundary, f"one of {list(DELTA_BOUNDARIES)}")
        if self.pressure_law not in PRESSURE_LAWS:
            raise ParameterError("pressure_law", self.pressure_law, f"one of {list(PRESSURE_LAWS)}")
        if self.formulation not in FORMULATIONS:
            raise ParameterError("formulation", self.formulation, f"one of {list(FORMULATIONS)}")
        if self.formulation == "free-boundary" and "delta" in self.corrections:
            raise ParameterError(
                "corrections",
                list(self.corrections),
                'no "delta" with formulation = "free-boundary" (its nonlinearity is solved, not expanded in delta): '
                '[], ["epsilon"] or ["epsilon-paper"]',
            )
