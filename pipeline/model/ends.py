"""End conditions of the tube: what is prescribed at z = 0 and z = L.

The paper prescribes a pressure at both ends, (3.5); bench loops and clinical data are driven
by a flow rate and end in resistances and compliances. Every condition here is one class
that says

* its **kind** for the discrete operator: ``dirichlet`` (the end pressure is given; the end
  node leaves the pressure system) or a *flux* end, whose outward flow rate at the step's
  θ-point (θ = 1/2 for Crank–Nicolson, 1 for the backward-Euler substeps of
  Douglas–Rachford) is linear in the end pressure,

      Q_out = Y p_end − b,    b = c x + d(t),

  with a constant admittance Y [m³/(s·Pa)], time data d(t) and at most one scalar state x
  per system (a Windkessel's capacitor pressure) that steps as x' = A x + B p_end + e;
* what it needs from the time (its waveform) and its spectrum (for the default resolution
  and the periodic state);
* the relation it imposes at a time level (``level_admittance`` and ``level_offset``), used
  to observe the end pressure and flow at output times;
* the condition the δ-correction (5.3) sees at that end (:meth:`EndCondition.homogeneous`):
  the total pressure or flow is prescribed, so its first-order part satisfies the same
  linear law with the forcing removed (p⁰¹ = 0, Q⁰¹ = 0, a Windkessel with no venous
  pressure that starts empty).

"Outward" is out of the tube: −Q(0, t) at the inlet, +Q(L, t) at the outlet. Pressures are
relative to the reference pressure p_ref [Pa], as everywhere in the model.

Adding a condition is one subclass here and one entry in :data:`END_CONDITIONS` (the
configuration reads it by its ``name``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from .boundary import Waveform
from .errors import ParameterError

__all__ = [
    "EndCondition",
    "PressureEnd",
    "FlowEnd",
    "ResistanceEnd",
    "WindkesselEnd",
    "BoundEnd",
    "END_CONDITIONS",
    "SIDES",
]

SIDES = ("inlet", "outlet")


def _positive(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
        raise ParameterError(name, value, "a finite value > 0")
    return float(value)


def _finite(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ParameterError(name, value, "a finite number")
    return float(value)


class EndCondition:
    """Interface of an end condition (see the module docstring)."""

    #: the configuration's ``condition`` value
    name: ClassVar[str] = ""
    #: where the condition may stand
    sides: ClassVar[tuple[str, ...]] = SIDES
    #: True when the end pressure is given
    dirichlet: ClassVar[bool] = False
    #: True when the condition carries a state (one scalar per system)
    stateful: ClassVar[bool] = False
    #: True when the condition has a time-dependent forcing (a waveform)
    forced: ClassVar[bool] = False

    side: str = "inlet"

    # -- time ------------------------------------------------------------------------------
    @property
    def period_s(self) -> float | None:
        """Period of the forcing [s], None if not periodic (or no forcing)."""
        return None

    def spectrum(self) -> tuple[np.ndarray, np.ndarray]:
        """Frequencies [Hz] and amplitudes (in the forcing's unit) of the oscillating part."""
        return np.zeros(0), np.zeros(0)

    def check_covers(self, t_end_s: float) -> None:
        """Raise if the forcing does not cover [0, t_end] [s]."""

    # -- Dirichlet ends ----------------------------------------------------------------------
    def pressure(self, t_s) -> np.ndarray:  # pragma: no cover - interface
        """The prescribed end pressure [Pa] at the times ``t_s`` [s]."""
        raise NotImplementedError

    # -- flux ends: the relation at the step's θ-point ---------------------------------------
    def admittance(self, dt_s: float, theta: float) -> float:
        """Y [m³/(s·Pa)] of Q_out = Y p − b over a step (state eliminated)."""
        return 0.0

    def offset(self, t_s: np.ndarray, dt_s: float, theta: float) -> np.ndarray:
        """d of b = c x + d for the steps between the levels ``t_s`` (K+1,) [m³/s], (K,)."""
        return np.zeros(len(t_s) - 1)

    def state_step(self, dt_s: float, theta: float) -> tuple[float, float, float, float]:
        """(A, B, e, c) of x' = A x + B p + e and b = c x + d for a stateful end."""
        return 1.0, 0.0, 0.0, 0.0

    def initial_state(self) -> float:
        """The state at t = 0 (0 for a condition without one)."""
        return 0.0

    # -- flux ends: the relation at a time level ---------------------------------------------
    def level_admittance(self) -> float:
        """Y0 of Q_out = Y0 p − b0 at a time level [m³/(s·Pa)]."""
        return 0.0

    def level_offset(self, t_s: np.ndarray, state: np.ndarray) -> np.ndarray:
        """b0 at the levels ``t_s`` with the states ``state`` [m³/s]."""
        return np.zeros(np.shape(t_s))

    # -- frequency domain ------------------------------------------------------------------
    def harmonics(self) -> tuple[float, np.ndarray] | None:
        """(f [Hz], complex amplitudes n = 0..N) of the forcing when it is a Fourier series."""
        return None

    def impedance(self, omega_1_s: float) -> complex | None:
        """Z(ω) of p = Z Q_out for a passive outlet [Pa·s/m³] (None: not an impedance)."""
        return None

    def mean_offset_pa(self) -> float:
        """p − Z(0) Q_out of a passive outlet at steady state [Pa] (its venous pressure)."""
        return 0.0

    # -- the δ-correction ------------------------------------------------------------------
    def homogeneous(self) -> EndCondition:
        """The condition the δ-correction sees at this end: the same law without forcing."""
        raise NotImplementedError  # pragma: no cover - interface

    # -- scales ----------------------------------------------------------------------------
    def pressure_scale_pa(self) -> float | None:
        """The largest |end pressure| when it is known before the run [Pa], else None."""
        return None

    def flow_scale_m3_s(self) -> float | None:
        """The largest |prescribed flow| [m³/s], else None."""
        return None

    def describe(self) -> str:
        """A short label for messages and reports."""
        return self.name


@dataclass(frozen=True)
class PressureEnd(EndCondition):
    """A prescribed pressure p(t) − p_ref [Pa], (3.5)/(5.1).

    Parameters
    ----------
    waveform : Waveform
        The pressure [Pa] as a function of time [s].
    side : str
        "inlet" or "outlet".
    """

    waveform: Waveform
    side: str = "inlet"

    name: ClassVar[str] = "pressure"
    dirichlet: ClassVar[bool] = True
    forced: ClassVar[bool] = True
    #: unit suffix of the waveform's configuration keys and its table column
    value_suffix: ClassVar[str] = "pa"
    table_column: ClassVar[str] = "pressure_pa"

    @property
    def period_s(self) -> float | None:
        return self.waveform.period_s

    def spectrum(self):
        return self.waveform.spectrum()

    def check_covers(self, t_end_s: float) -> None:
        check = getattr(self.waveform, "check_covers", None)
        if check is not None:
            check(t_end_s)

    def pressure(self, t_s):
        return self.waveform(t_s)

    def harmonics(self):
        return self.waveform.harmonics()

    def homogeneous(self) -> PressureEnd:
        from .boundary import FourierPressure

        return PressureEnd(FourierPressure(1.0 / (self.period_s or 1.0)), self.side)

    def pressure_scale_pa(self) -> float:
        return self.waveform.amplitude_pa()


@dataclass(frozen=True)
class FlowEnd(EndCondition):
    """A prescribed flow rate Q(t) in the +z direction [m³/s] at the inlet or the outlet.

    Parameters
    ----------
    waveform : Waveform
        Q [m³/s] as a function of time [s] (positive: towards +z, into the tube at the inlet).
    side : str
        "inlet" or "outlet".
    """

    waveform: Waveform
    side: str = "inlet"

    name: ClassVar[str] = "flow"
    forced: ClassVar[bool] = True
    value_suffix: ClassVar[str] = "m3_s"
    table_column: ClassVar[str] = "flow_m3_s"

    @property
    def _sign(self) -> float:
        # outward flow: −Q at the inlet, +Q at the outlet; b = −Q_out
        return 1.0 if self.side == "inlet" else -1.0

    @property
    def period_s(self) -> float | None:
        return self.waveform.period_s

    def spectrum(self):
        return self.waveform.spectrum()

    def check_covers(self, t_end_s: float) -> None:
        check = getattr(self.waveform, "check_covers", None)
        if check is not None:
            check(t_end_s)

    def offset(self, t_s, dt_s, theta):
        q = self.waveform(np.asarray(t_s, dtype=float))
        return self._sign * ((1.0 - theta) * q[:-1] + theta * q[1:])

    def level_offset(self, t_s, state):
        return self._sign * self.waveform(np.asarray(t_s, dtype=float))

    def harmonics(self):
        return self.waveform.harmonics()

    def homogeneous(self) -> FlowEnd:
        from .boundary import FourierPressure

        return FlowEnd(FourierPressure(1.0 / (self.period_s or 1.0)), self.side)

    def flow_scale_m3_s(self) -> float:
        return self.waveform.amplitude_pa()


@dataclass(frozen=True)
class ResistanceEnd(EndCondition):
    """p − P_v = R Q at the outlet: a resistance to a venous pressure.

    Parameters
    ----------
    resistance_pa_s_m3 : float
        R > 0 [Pa·s/m³].
    venous_pressure_pa : float
        P_v − p_ref [Pa].
    """

    resistance_pa_s_m3: float
    venous_pressure_pa: float = 0.0
    side: str = "outlet"

    name: ClassVar[str] = "resistance"
    sides: ClassVar[tuple[str, ...]] = ("outlet",)

    def __post_init__(self) -> None:
        _positive("resistance_pa_s_m3", self.resistance_pa_s_m3)
        _finite("venous_pressure_pa", self.venous_pressure_pa)

    def admittance(self, dt_s, theta):
        return 1.0 / self.resistance_pa_s_m3

    def offset(self, t_s, dt_s, theta):
        return np.full(len(t_s) - 1, self.venous_pressure_pa / self.resistance_pa_s_m3)

    def level_admittance(self):
        return 1.0 / self.resistance_pa_s_m3

    def level_offset(self, t_s, state):
        return np.full(np.shape(t_s), self.venous_pressure_pa / self.resistance_pa_s_m3)

    def impedance(self, omega_1_s):
        return complex(self.resistance_pa_s_m3)

    def mean_offset_pa(self):
        return self.venous_pressure_pa

    def homogeneous(self) -> ResistanceEnd:
        return replace(self, venous_pressure_pa=0.0)


@dataclass(frozen=True)
class WindkesselEnd(EndCondition):
    """The three-element Windkessel R1–C–R2 at the outlet.

    Q_out = (p − P_c)/R1 into a capacitor of pressure P_c that drains through R2 to P_v:
    C dP_c/dt = Q_out − (P_c − P_v)/R2. Over a step it is discretised with the same θ as the
    tube (Crank–Nicolson: second order, no lag of a step) and eliminated into the end row of
    the pressure system, which leaves Q_out = Y p − (c P_c^n + d) (module docstring):

        a = C/(θΔt), β = a + 1/R1 + 1/R2,  P_c^θ = (a P_c^n + p/R1 + P_v/R2)/β,
        Y = (1 − 1/(R1 β))/R1,  c = a/(R1 β),  d = P_v/(R1 R2 β),
        P_c^{n+1} = P_c^n + (P_c^θ − P_c^n)/θ.

    Parameters
    ----------
    proximal_resistance_pa_s_m3, distal_resistance_pa_s_m3 : float
        R1, R2 > 0 [Pa·s/m³].
    compliance_m3_pa : float
        C > 0 [m³/Pa].
    venous_pressure_pa : float
        P_v − p_ref [Pa].
    initial_pressure_pa : float
        P_c − p_ref at t = 0 [Pa].
    """

    proximal_resistance_pa_s_m3: float
    compliance_m3_pa: float
    distal_resistance_pa_s_m3: float
    venous_pressure_pa: float = 0.0
    initial_pressure_pa: float = 0.0
    side: str = "outlet"

    name: ClassVar[str] = "windkessel"
    sides: ClassVar[tuple[str, ...]] = ("outlet",)
    stateful: ClassVar[bool] = True

    def __post_init__(self) -> None:
        _positive("proximal_resistance_pa_s_m3", self.proximal_resistance_pa_s_m3)
        _positive("compliance_m3_pa", self.compliance_m3_pa)
        _positive("distal_resistance_pa_s_m3", self.distal_resistance_pa_s_m3)
        _finite("venous_pressure_pa", self.venous_pressure_pa)
        _finite("initial_pressure_pa", self.initial_pressure_pa)

    def _beta(self, dt_s: float, theta: float) -> tuple[float, float]:
        a = self.compliance_m3_pa / (theta * dt_s)
        return a, a + 1.0 / self.proximal_resistance_pa_s_m3 + 1.0 / self.distal_resistance_pa_s_m3

    def admittance(self, dt_s, theta):
        r1 = self.proximal_resistance_pa_s_m3
        _, beta = self._beta(dt_s, theta)
        return (1.0 - 1.0 / (r1 * beta)) / r1

    def offset(self, t_s, dt_s, theta):
        r1, r2 = self.proximal_resistance_pa_s_m3, self.distal_resistance_pa_s_m3
        _, beta = self._beta(dt_s, theta)
        return np.full(len(t_s) - 1, self.venous_pressure_pa / (r1 * r2 * beta))

    def state_step(self, dt_s, theta):
        r1, r2 = self.proximal_resistance_pa_s_m3, self.distal_resistance_pa_s_m3
        a, beta = self._beta(dt_s, theta)
        A = 1.0 + (a / beta - 1.0) / theta
        B = 1.0 / (r1 * beta * theta)
        e = self.venous_pressure_pa / (r2 * beta * theta)
        c = a / (r1 * beta)
        return A, B, e, c

    def initial_state(self):
        return self.initial_pressure_pa

    def level_admittance(self):
        return 1.0 / self.proximal_resistance_pa_s_m3

    def level_offset(self, t_s, state):
        return np.asarray(state, dtype=float) / self.proximal_resistance_pa_s_m3

    def impedance(self, omega_1_s):
        r1, c, r2 = self.proximal_resistance_pa_s_m3, self.compliance_m3_pa, self.distal_resistance_pa_s_m3
        return r1 + r2 / (1.0 + 1j * omega_1_s * r2 * c)

    def mean_offset_pa(self):
        return self.venous_pressure_pa

    def homogeneous(self) -> WindkesselEnd:
        return replace(self, venous_pressure_pa=0.0, initial_pressure_pa=0.0)


#: the conditions a configuration can name, by their ``condition`` value
END_CONDITIONS: dict[str, type[EndCondition]] = {
    c.name: c for c in (PressureEnd, FlowEnd, ResistanceEnd, WindkesselEnd)
}


@dataclass
class BoundEnd:
    """An end condition bound to a time step and a scheme's θ: the numbers the stepping
    machinery uses (module docstring).

    Attributes
    ----------
    end : EndCondition
    dt_s, theta : float
    Y : float or None
        Step admittance [m³/(s·Pa)]; None for a Dirichlet end.
    A, B, e, c : float
        State recurrence of a stateful end (identity and zeros otherwise).
    """

    end: EndCondition
    dt_s: float
    theta: float

    def __post_init__(self) -> None:
        e = self.end
        self.Y: float | None = None if e.dirichlet else e.admittance(self.dt_s, self.theta)
        self.A, self.B, self.e, self.c = e.state_step(self.dt_s, self.theta)

    @property
    def dirichlet(self) -> bool:
        return self.end.dirichlet

    @property
    def stateful(self) -> bool:
        return self.end.stateful

    def offsets(self, t_s: np.ndarray) -> np.ndarray:
        """d for the steps between the levels ``t_s`` [m³/s] (K,)."""
        return self.end.offset(np.asarray(t_s, dtype=float), self.dt_s, self.theta)


def check_pair(inlet: EndCondition, outlet: EndCondition) -> None:
    """Refuse conditions at the wrong end and pairs that leave the problem ill-posed."""
    for side, end in (("inlet", inlet), ("outlet", outlet)):
        if side not in end.sides:
            raise ParameterError(f"{side} condition", end.name, f"a condition allowed at the {side}")
        if end.side != side:
            raise ParameterError(f"{side} condition", end.side, f"a condition built for the {side}")
    if isinstance(inlet, FlowEnd) and isinstance(outlet, FlowEnd):
        raise ParameterError(
            "outlet condition",
            "flow",
            "not a flow at both ends (the mean pressure and volume would be undetermined): a pressure, "
            "resistance or windkessel at one end",
        )
