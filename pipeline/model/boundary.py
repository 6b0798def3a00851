"""Waveforms of the end conditions: the pressures P_0(t), P_L(t) of (3.5)/(5.1), and the flow
rates of flow ends (:mod:`pipeline.model.ends`).

The classes are named after their first use, pressures relative to the reference pressure
p_ref [Pa]; a flow end uses them for Q(t) [m³/s] (units below read [Pa] or [m³/s]). Two
kinds: a Fourier series and a sampled table (periodic or not). Both evaluate on arrays and
know their highest significant frequency, which the automatic resolution uses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import ParameterError

__all__ = ["Waveform", "FourierPressure", "TablePressure"]


class Waveform:
    """Interface of a boundary pressure waveform [Pa] as a function of time [s]."""

    #: period [s] if the waveform is periodic, else None
    period_s: float | None = None

    def __call__(self, t_s):  # pragma: no cover - interface
        raise NotImplementedError

    def derivative(self, t_s):  # pragma: no cover - interface
        """dP/dt [Pa/s]."""
        raise NotImplementedError

    def spectrum(self) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - interface
        """Frequencies [Hz] and amplitudes [Pa] of the oscillating part (no mean)."""
        raise NotImplementedError

    def max_frequency_hz(self) -> float:
        """Highest frequency whose amplitude exceeds 1e-3 of the largest one [Hz]."""
        freq, amp = self.spectrum()
        if amp.size == 0 or amp.max() == 0:
            return float(freq[0]) if freq.size else 1.0
        return float(freq[np.nonzero(amp > 1e-3 * amp.max())[0][-1]])

    def amplitude_pa(self) -> float:  # pragma: no cover - interface
        """Largest |P(t)| [Pa]: the pressure scale 𝒫 of (3.22)."""
        raise NotImplementedError

    def harmonics(self) -> tuple[float, np.ndarray] | None:
        """(frequency [Hz], complex amplitudes [Pa] for n = 0..N) when exactly a Fourier series.

        The amplitudes follow P(t) = Re Σ_n P̂_n exp(2πi n f t), so P̂_0 is the mean.
        """
        return None


#: the range of a forcing's fundamental [Hz] and of its number of harmonics, and the largest
#: magnitude of a coefficient (a pressure [Pa] or a flow [m³/s]): far beyond any heart or pump
MIN_FREQUENCY_HZ, MAX_FREQUENCY_HZ = 1e-3, 1e3
MAX_HARMONICS = 1000
MAX_VALUE = 1e8


@dataclass(frozen=True)
class FourierPressure(Waveform):
    """P(t) = mean + Σ_n cos_n cos(2πnft) + sin_n sin(2πnft) [Pa].

    Parameters
    ----------
    frequency_hz : float
        Fundamental frequency f [Hz], > 0.
    mean_pa : float
        Mean value [Pa].
    cos_pa, sin_pa : tuple of float
        Coefficients of harmonics n = 1, 2, ... [Pa]; the shorter is padded with zeros.
    """

    frequency_hz: float
    mean_pa: float = 0.0
    cos_pa: tuple[float, ...] = ()
    sin_pa: tuple[float, ...] = ()
    _a: np.ndarray = field(init=False, repr=False, compare=False)
    _b: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        f = self.frequency_hz
        if not (isinstance(f, (int, float)) and math.isfinite(f) and MIN_FREQUENCY_HZ <= f <= MAX_FREQUENCY_HZ):
            raise ParameterError("frequency_hz", f, f"a frequency in [{MIN_FREQUENCY_HZ:g}, {MAX_FREQUENCY_HZ:g}] Hz")
        if len(self.cos_pa) > MAX_HARMONICS or len(self.sin_pa) > MAX_HARMONICS:
            raise ParameterError(
                "cos_pa", f"{max(len(self.cos_pa), len(self.sin_pa))} harmonics", f"at most {MAX_HARMONICS}"
            )
        for name, vals in (("mean_pa", (self.mean_pa,)), ("cos_pa", self.cos_pa), ("sin_pa", self.sin_pa)):
            for v in vals:
                if not (isinstance(v, (int, float)) and math.isfinite(v) and abs(v) <= MAX_VALUE):
                    raise ParameterError(name, v, f"finite values of magnitude at most {MAX_VALUE:g}")
        n = max(len(self.cos_pa), len(self.sin_pa))
        a = np.zeros(n)
        b = np.zeros(n)
        a[: len(self.cos_pa)] = self.cos_pa
        b[: len(self.sin_pa)] = self.sin_pa
        object.__setattr__(self, "_a", a)
        object.__setattr__(self, "_b", b)

    @property
    def period_s(self) -> float:  # type: ignore[override]
        return 1.0 / self.frequency_hz

    def _phases(self, t_s):
        t = np.asarray(t_s, dtype=float)
        n = np.arange(1, self._a.size + 1)
        return 2.0 * math.pi * self.frequency_hz * np.multiply.outer(t, n), n

    def __call__(self, t_s):
        if self._a.size == 0:
            return np.full(np.shape(t_s), float(self.mean_pa))
        ph, _ = self._phases(t_s)
        return self.mean_pa + np.cos(ph) @ self._a + np.sin(ph) @ self._b

    def derivative(self, t_s):
        if self._a.size == 0:
            return np.zeros(np.shape(t_s))
        ph, n = self._phases(t_s)
        w = 2.0 * math.pi * self.frequency_hz * n
        return np.sin(ph) @ (-w * self._a) + np.cos(ph) @ (w * self._b)

    def spectrum(self) -> tuple[np.ndarray, np.ndarray]:
        n = np.arange(1, self._a.size + 1)
        return self.frequency_hz * n, np.hypot(self._a, self._b)

    def amplitude_pa(self) -> float:
        t = np.linspace(0.0, self.period_s, 64 * max(1, self._a.size) + 1)
        return float(np.max(np.abs(self(t))))

    def harmonics(self) -> tuple[float, np.ndarray]:
        amps = np.concatenate([[self.mean_pa + 0j], self._a - 1j * self._b])
        return self.frequency_hz, amps


class Pchip:
    """The monotone piecewise-cubic Hermite interpolant of samples (Fritsch–Carlson slopes:
    the weighted harmonic mean of the neighbouring secants, zero at a local extremum; the
    ends' one-sided three-point slope, limited to keep the shape), as SciPy's
    ``PchipInterpolator`` builds it (the same formulas, so the same values to round-off:
    ``tests/test_boundary.py``), in NumPy: a table needs no SciPy import. NaN outside the
    samples.

    Parameters
    ----------
    x : ndarray (n,)
        Strictly increasing abscissae.
    y : ndarray (n,)
        Samples.
    """

    def __init__(self, x: np.ndarray, y: np.ndarray) -> None:
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        h = np.diff(x)
        m = np.diff(y) / h
        d = np.zeros_like(y)
        if y.size == 2:
            d[:] = m[0]
        else:
            sm = np.sign(m)
            flat = (sm[1:] != sm[:-1]) | (m[1:] == 0) | (m[:-1] == 0)
            w1, w2 = 2 * h[1:] + h[:-1], h[1:] + 2 * h[:-1]
            with np.errstate(divide="ignore", invalid="ignore"):
                mean = (w1 / m[:-1] + w2 / m[1:]) / (w1 + w2)
                d[1:-1] = np.where(flat, 0.0, 1.0 / mean)
            d[0] = self._end(h[0], h[1], m[0], m[1])
            d[-1] = self._end(h[-1], h[-2], m[-1], m[-2])
        # local power basis of each interval: ((c0 s + c1) s + d_i) s + y_i, s = t − x_i
        self.x, self.y, self.d = x, y, d
        self.c0 = (d[:-1] + d[1:] - 2 * m) / (h * h)
        self.c1 = (3 * m - 2 * d[:-1] - d[1:]) / h

    @staticmethod
    def _end(h0: float, h1: float, m0: float, m1: float) -> float:
        """The one-sided three-point slope at an end, limited (zero if it points against the
        first secant, three times it if it overshoots where the secants change sign)."""
        d = ((2 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
        if np.sign(d) != np.sign(m0):
            return 0.0
        if np.sign(m0) != np.sign(m1) and abs(d) > 3.0 * abs(m0):
            return 3.0 * m0
        return float(d)

    def _local(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        i = np.clip(np.searchsorted(self.x, t, side="right") - 1, 0, self.x.size - 2)
        outside = (t < self.x[0]) | (t > self.x[-1]) | np.isnan(t)
        return i, t - self.x[i], outside

    def __call__(self, t) -> np.ndarray:
        i, s, outside = self._local(t)
        v = ((self.c0[i] * s + self.c1[i]) * s + self.d[i]) * s + self.y[i]
        return np.where(outside, np.nan, v)

    def derivative(self, t) -> np.ndarray:
        i, s, outside = self._local(t)
        v = (3 * self.c0[i] * s + 2 * self.c1[i]) * s + self.d[i]
        return np.where(outside, np.nan, v)


class TablePressure(Waveform):
    """A sampled pressure P(t_i) [Pa], interpolated monotonically (PCHIP, C¹, no overshoot).

    Parameters
    ----------
    time_s : array_like
        Strictly increasing sample times [s]. A periodic table spans one period: its last
        time is the period, and its last value should equal its first.
    pressure_pa : array_like
        Samples [Pa], finite.
    periodic : bool
        If True the table repeats with period ``time_s[-1] − time_s[0]``; otherwise it must
        cover the simulated interval, which :meth:`check_covers` verifies.
    source : str
        Where the table came from (file name), used in error messages.
    column : str
        Name of the value column, used in error messages (a flow table: ``flow_m3_s``).
    """

    def __init__(self, time_s, pressure_pa, periodic: bool, source: str = "table", column: str = "pressure_pa") -> None:
        t = np.asarray(time_s, dtype=float)
        p = np.asarray(pressure_pa, dtype=float)
        if t.ndim != 1 or t.size < 2 or t.shape != p.shape:
            raise ParameterError(f"{source}: time_s", t.size, f"at least two rows of time_s, {column}")
        bad = np.nonzero(~np.isfinite(t))[0]
        if bad.size:
            raise ParameterError(f"{source}: time_s (row {bad[0] + 1})", float(t[bad[0]]), "a finite time in s")
        bad = np.nonzero(~np.isfinite(p))[0]
        if bad.size:
            raise ParameterError(f"{source}: {column} (row {bad[0] + 1})", float(p[bad[0]]), "a finite value")
        steps = np.diff(t)
        bad = np.nonzero(steps <= 0)[0]
        if bad.size:
            raise ParameterError(
                f"{source}: time_s (row {bad[0] + 2})", float(t[bad[0] + 1]), f"times increasing past {t[bad[0]]} s"
            )
        self.source = source
        self.column = column
        self._spectrum: tuple[np.ndarray, np.ndarray] | None = None
        self.periodic = bool(periodic)
        self.time_s = t
        self.pressure_pa = p
        if self.periodic:
            scale = max(float(np.max(np.abs(p))), 1e-300)
            if abs(p[-1] - p[0]) > 1e-9 * scale:
                raise ParameterError(
                    f"{source}: {column} (row {t.size})",
                    float(p[-1]),
                    f"the first row's value {p[0]:g} again: a periodic table spans one period, its last row is its "
                    "first (or periodic = false)",
                )
            span = t[-1] - t[0]
            self.period_s = float(span)
            # Interpolate one period padded by a period on each side, so that the periodic
            # extension is C¹ across the seam (the last sample is the first one again).
            tt = np.concatenate([t[:-1] - span, t[:-1], t + span])
            pp = np.concatenate([p[:-1], p[:-1], p])
            self._interp = Pchip(tt, pp)
        else:
            self.period_s = None
            self._interp = Pchip(t, p)

    def _wrap(self, t_s):
        t = np.asarray(t_s, dtype=float)
        if self.period_s is not None:
            t0 = self.time_s[0]
            return t0 + np.mod(t - t0, self.period_s)
        return np.clip(t, self.time_s[0], self.time_s[-1])

    def __call__(self, t_s):
        return self._interp(self._wrap(t_s))

    def derivative(self, t_s):
        return self._interp.derivative(self._wrap(t_s))

    def check_covers(self, t_end_s: float) -> None:
        """Raise if a non-periodic table does not cover [0, t_end] [s]."""
        if self.periodic:
            return
        if self.time_s[0] > 0.0:
            raise ParameterError(f"{self.source}: time_s (row 1)", float(self.time_s[0]), "a first time <= 0 s")
        if self.time_s[-1] < t_end_s * (1 - 1e-12):
            raise ParameterError(
                f"{self.source}: time_s (last row)",
                float(self.time_s[-1]),
                f"a table reaching the duration {t_end_s} s (or periodic = true)",
            )

    def spectrum(self) -> tuple[np.ndarray, np.ndarray]:
        """(the base class's), sampled once and kept: a network's defaults ask every vessel
        for its root's inflow spectrum (77 times for ADAN56)."""
        if self._spectrum is None:
            if self.period_s is not None:
                n = 2048
                tt = self.time_s[0] + np.arange(n) * self.period_s / n
                x = self(tt)
                fs = n / self.period_s
            else:
                dt = float(np.min(np.diff(self.time_s)))
                n = int(min(2**16, max(64, math.ceil((self.time_s[-1] - self.time_s[0]) / dt) + 1)))
                tt = np.linspace(self.time_s[0], self.time_s[-1], n)
                x = self(tt)
                # remove the linear trend so that the ends do not look like a jump
                x = x - np.polyval(np.polyfit(tt, x, 1), tt)
                fs = (n - 1) / (self.time_s[-1] - self.time_s[0])
            amp = 2.0 * np.abs(np.fft.rfft(x)) / n
            freq = np.fft.rfftfreq(n, 1.0 / fs)
            self._spectrum = (freq[1:], amp[1:])
        return self._spectrum[0].copy(), self._spectrum[1].copy()

    def amplitude_pa(self) -> float:
        return float(np.max(np.abs(self.pressure_pa)))


class DelayedWaveform(Waveform):
    """A waveform that starts late: P(t) = F(t − τ) for t ≥ τ and F(0) before [unit of F].

    For a wave F that starts at rest (F(0) = F'(0) = 0, as (1 − cos 2πft)) this is the wave
    reaching the far end of a tube at its transit time τ, without the jump at t = 0 that a
    periodic shift F(t − τ) of all t would put into a run from rest. It is not periodic from
    t = 0 (``period_s`` is None), so a run with it starts from rest.

    Parameters
    ----------
    base : Waveform
    delay_s : float
        τ >= 0 [s].
    """

    def __init__(self, base: Waveform, delay_s: float) -> None:
        if not (isinstance(delay_s, (int, float)) and math.isfinite(delay_s) and delay_s >= 0):
            raise ParameterError("delay_s", delay_s, "a delay >= 0 s")
        self.base, self.delay_s = base, float(delay_s)
        self.period_s = None

    def __call__(self, t_s):
        t = np.asarray(t_s, dtype=float)
        return self.base(np.maximum(t - self.delay_s, 0.0))

    def derivative(self, t_s):
        t = np.asarray(t_s, dtype=float)
        return np.where(t >= self.delay_s, self.base.derivative(np.maximum(t - self.delay_s, 0.0)), 0.0)

    def spectrum(self):
        return self.base.spectrum()

    def amplitude_pa(self) -> float:
        return self.base.amplitude_pa()
