"""Error metrics and loop measures: pure functions on arrays (SI in, SI out).

Definitions (``ref`` is the measurement or reference, ``x`` the simulation, sampled at the
same times):

* relative L2 error  ‖x − ref‖₂ / ‖ref‖₂                      [-]
* RMS error          sqrt(mean((x − ref)²))                     [unit of x]
* maximum error      max |x − ref|                             [unit of x]
* peak error         max x − max ref, and the time between the two maxima [unit, s]
* range-normalised   sqrt(mean((x − ref)²)) / (max ref − min ref): the RMS error over the
  RMS error          pulsatile (peak-to-peak) range [-] — beside the relative L2 error, which a
                     large mean dominates (a rigid tube scores ~1 % on a diameter whose whole
                     pulsation is 2 % of its mean)
* amplitude error    (ptp x − ptp ref) / ptp ref [-]: the pulsation's size alone
* mean error         (mean x − mean ref) / ptp ref [-]: the offset, on the same scale
* phase lag          the time shift τ maximising the circular cross-correlation of the
                     two (mean-removed) periodic signals, refined by a parabola through the
                     peak; positive when ``x`` lags ``ref``                          [s]
* loop area          ∮ y dx by the shoelace formula over a closed loop        [unit x · unit y]
* Armentano moduli   the least-squares fit p = p₀ + E_D (D − D̄) + η_D dD/dt of a pressure–
                     diameter loop: E_D [Pa/m] is the elastic and η_D [Pa·s/m] the viscous
                     coefficient, η_D being the ∂D/∂t coefficient that closes the loop onto a
                     line (Armentano et al. 1995)
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "last_period",
    "stress_strain_8_1",
    "relative_l2",
    "rms_error",
    "range_rms_error",
    "amplitude_error",
    "mean_error",
    "max_error",
    "peak_error",
    "phase_lag_s",
    "loop_area",
    "armentano_moduli",
]


def last_period(t_s, period_s: float) -> np.ndarray:
    """Mask of the samples of the last period of ``t_s`` [s], its first point excluded (so a
    closed loop is not drawn twice)."""
    t = np.asarray(t_s, dtype=float)
    return t > t[-1] - period_s + 1e-9 * period_s


def stress_strain_8_1(pressure_pa, eta_m, radius_m: float, thickness_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Stress τ [Pa] and strain e [-] of (8.1): τ = 2p (r_e r_i)² / ((r_e² − r_i²) R²),
    e = (R + η)/R, with r_{e,i} = R ± h/2."""
    R, h = radius_m, thickness_m
    re, ri = R + h / 2, R - h / 2
    p = np.asarray(pressure_pa, dtype=float)
    return 2 * p * (re * ri) ** 2 / ((re**2 - ri**2) * R**2), (R + np.asarray(eta_m, dtype=float)) / R


def _pair(x, ref):
    a = np.asarray(x, dtype=float)
    b = np.asarray(ref, dtype=float)
    if a.shape != b.shape or a.ndim != 1 or a.size == 0:
        raise ValueError(f"expected two 1-D series of equal length, got {a.shape} and {b.shape}")
    return a, b


def relative_l2(x, ref) -> float:
    """‖x − ref‖₂ / ‖ref‖₂ [-]."""
    a, b = _pair(x, ref)
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def rms_error(x, ref) -> float:
    """Root-mean-square difference [unit of x]."""
    a, b = _pair(x, ref)
    return float(np.sqrt(np.mean((a - b) ** 2)))


def _range(b: np.ndarray) -> float:
    r = float(np.ptp(b))
    if r == 0.0:
        raise ValueError("the reference has no range (a constant): normalise by its mean instead")
    return r


def range_rms_error(x, ref) -> float:
    """RMS difference over the reference's peak-to-peak range [-]."""
    a, b = _pair(x, ref)
    return float(np.sqrt(np.mean((a - b) ** 2)) / _range(b))


def amplitude_error(x, ref) -> float:
    """(ptp x − ptp ref) / ptp ref [-]: the relative error of the pulsation's size."""
    a, b = _pair(x, ref)
    return float((np.ptp(a) - np.ptp(b)) / _range(b))


def mean_error(x, ref) -> float:
    """(mean x − mean ref) / ptp ref [-]: the offset, relative to the pulsation."""
    a, b = _pair(x, ref)
    return float((a.mean() - b.mean()) / _range(b))


def max_error(x, ref) -> float:
    """Largest absolute difference [unit of x]."""
    a, b = _pair(x, ref)
    return float(np.max(np.abs(a - b)))


def peak_error(t_s, x, ref) -> tuple[float, float]:
    """(max x − max ref [unit of x], time of max x − time of max ref [s])."""
    a, b = _pair(x, ref)
    t = np.asarray(t_s, dtype=float)
    i, j = int(np.argmax(a)), int(np.argmax(b))
    return float(a[i] - b[j]), float(t[i] - t[j])


def phase_lag_s(t_s, x, ref) -> float:
    """Lag of ``x`` behind ``ref`` [s] for signals sampled uniformly over whole periods.

    The circular cross-correlation c(k) = Σ_n x̃[n+k] r̃[n] (tildes: mean removed) is
    maximised over the shift k and refined to sub-sample accuracy by a parabola through the
    peak and its neighbours.
    """
    a, b = _pair(x, ref)
    t = np.asarray(t_s, dtype=float)
    dt = float(np.mean(np.diff(t)))
    a = a - a.mean()
    b = b - b.mean()
    c = np.fft.irfft(np.fft.rfft(a) * np.conj(np.fft.rfft(b)), n=a.size)
    k = int(np.argmax(c))
    cm, c0, cp = c[k - 1], c[k], c[(k + 1) % a.size]
    denom = cm - 2 * c0 + cp
    frac = 0.5 * (cm - cp) / denom if denom != 0 else 0.0
    lag = (k + frac) * dt
    period = a.size * dt
    if lag > period / 2:
        lag -= period
    return float(lag)


def loop_area(x, y) -> float:
    """Area enclosed by the closed curve (x_i, y_i) [unit x · unit y] (shoelace; ≥ 0).

    The curve is closed implicitly (the last point joins the first); pass one period.
    """
    a, b = _pair(x, y)
    return float(0.5 * abs(np.sum(a * np.roll(b, -1) - np.roll(a, -1) * b)))


def armentano_moduli(t_s, diameter_m, pressure_pa) -> dict[str, float]:
    """Elastic and viscous coefficients of a pressure–diameter loop (Armentano's method).

    Fits p = p₀ + E_D (D − D̄) + η_D dD/dt by least squares, dD/dt from central differences
    (periodic wrap for a whole period).

    Returns
    -------
    dict
        ``elastic_pa_m`` E_D [Pa/m], ``viscous_pa_s_m`` η_D [Pa·s/m], ``offset_pa`` p₀ [Pa]
        and ``residual_pa`` (RMS of the fit) [Pa]. For the reduced model's wall,
        p − p_ref = C0 η + D0 ∂η/∂t with D = 2(R + η), so E_D = C0/2 and η_D = D0/2.
    """
    t = np.asarray(t_s, dtype=float)
    d, p = _pair(diameter_m, pressure_pa)
    dt = float(np.mean(np.diff(t)))
    ddt = (np.roll(d, -1) - np.roll(d, 1)) / (2 * dt)
    a = np.column_stack([np.ones_like(d), d - d.mean(), ddt])
    coef, *_ = np.linalg.lstsq(a, p, rcond=None)
    res = p - a @ coef
    return {
        "offset_pa": float(coef[0]),
        "elastic_pa_m": float(coef[1]),
        "viscous_pa_s_m": float(coef[2]),
        "residual_pa": float(np.sqrt(np.mean(res**2))),
    }
