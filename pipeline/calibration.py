"""Calibration of wall parameters by least squares.

Two problems:

* **Two diameter readings** (§7): E from diameters d_lo at p_lo and d_hi at p_hi with the
  elastic law of (4.17), p − p_ref = C0(E)·η. The paper does not say which radius enters
  C0, whether p_ref enters through its prestress term, nor σ; :func:`modulus_conventions`
  evaluates the candidates so that the one closest to the paper's E = 1.0587e6 Pa can be
  stated (``docs/experiments.md``).
* **A pressure–diameter series** (any data, measured or synthetic): p − p_ref = C0(E) η +
  D0(hC_v/R) ∂η/∂t is linear in (E, hC_v/R) for a known geometry, so the fit is a linear
  least-squares problem whose covariance gives the uncertainties (:func:`fit_wall`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["two_point_modulus", "modulus_conventions", "fit_wall", "WallFit"]


def two_point_modulus(
    d_lo_m: float,
    p_lo_pa: float,
    d_hi_m: float,
    p_hi_pa: float,
    thickness_m: float,
    poisson: float = 0.5,
    radius_m: float | None = None,
    prestress_pa: float = 0.0,
    bending: bool = True,
    reading_m: float = 0.0,
    law: str = "linear",
) -> tuple[float, float]:
    """E [Pa] from two (diameter, pressure) readings by the elastic wall law.

    C0 = (hE/(R²(1−σ²)))·(1 + h²/12R²)·[bending] + p_ref/R, with Δη = (d_hi − d_lo)/2 and
    ``law`` "linear" (p − p_ref = C0 η, (4.17) with C_V = 0: C0 = Δp/Δη) or "deformed" (the
    dynamic condition (3.10), p (1 + η/R) = C0 η: C0 = Δp (1 + Δη/R)/Δη) — calibrate with the
    law the simulation runs.

    Parameters
    ----------
    radius_m : float, optional
        R in C0 [m]; default d_lo/2 (the reference state).
    prestress_pa : float
        p_ref of the prestress term [Pa] (0: not included).
    reading_m : float
        Resolution of each diameter reading [m]; gives the returned uncertainty.

    Returns
    -------
    (E, sigma_E) : tuple of float
        Modulus and its standard uncertainty from the reading resolution [Pa].
    """
    R = d_lo_m / 2 if radius_m is None else radius_m
    h = thickness_m
    deta = 0.5 * (d_hi_m - d_lo_m)
    if deta <= 0:
        raise ValueError("the diameter must grow with the pressure")
    bf = 1.0 + h * h / (12.0 * R * R) if bending else 1.0
    if law not in ("linear", "deformed"):
        raise ValueError(f"law {law!r}: expected 'linear' or 'deformed'")
    c0 = (p_hi_pa - p_lo_pa) / deta * ((1.0 + deta / R) if law == "deformed" else 1.0)
    e = (c0 - prestress_pa / R) * R * R * (1.0 - poisson**2) / (h * bf)
    # Δη has the uncertainty of two readings of d/2: sqrt(2)·reading/2; E ∝ 1/Δη (the
    # prestress part is independent of the readings)
    sig_deta = math.sqrt(2.0) * 0.5 * reading_m
    # d c0/dΔη: −c0/Δη for the linear law; −(Δp/Δη²) for the deformed one (its 1/R part is constant)
    dc0 = (p_hi_pa - p_lo_pa) / deta**2
    sig_e = dc0 * sig_deta * R * R * (1.0 - poisson**2) / (h * bf)
    return e, sig_e


def modulus_conventions(d_lo, p_lo, d_hi, p_hi, h, table_radius, reference_pressure) -> list[dict]:
    """E under each reading of §7 (radius, σ, prestress, bending factor), sorted by value."""
    out = []
    for r_name, R in (("Table 4.1 radius", table_radius), ("d_ref/2", d_lo / 2), ("mean radius", (d_lo + d_hi) / 4)):
        for sigma in (0.5, 0.45):
            for pre_name, pre in (("p_ref = 0", 0.0), ("p_ref = reference pressure", reference_pressure)):
                for bending in (True, False):
                    e, _ = two_point_modulus(d_lo, p_lo, d_hi, p_hi, h, sigma, R, pre, bending)
                    out.append(
                        {
                            "radius": r_name,
                            "radius_m": R,
                            "poisson_ratio": sigma,
                            "prestress": pre_name,
                            "bending_factor": bending,
                            "young_modulus_pa": e,
                        }
                    )
    return sorted(out, key=lambda c: c["young_modulus_pa"])


@dataclass(frozen=True)
class WallFit:
    """Result of :func:`fit_wall` (SI units).

    Attributes
    ----------
    young_modulus_pa, viscous_modulus_pa_s : float
        E [Pa] and hC_v/R [Pa·s].
    young_modulus_sigma_pa, viscous_modulus_sigma_pa_s : float
        Standard errors from the least-squares covariance.
    residual_rms_pa : float
        RMS of the pressure residual [Pa].
    """

    young_modulus_pa: float
    viscous_modulus_pa_s: float
    young_modulus_sigma_pa: float
    viscous_modulus_sigma_pa_s: float
    residual_rms_pa: float


def fit_wall(
    t_s,
    diameter_m,
    pressure_pa,
    radius_m,
    thickness_m,
    poisson=0.5,
    reference_pressure_pa=0.0,
    fit_viscosity=True,
    large_displacement=True,
) -> WallFit:
    """Least-squares (E, hC_v/R) of (p − p_ref)·(1 + η/R) = C0(E)η + D0(hC_v/R)∂η/∂t, η = D/2 − R.

    The factor (1 + η/R) is the dynamic condition (3.10) that the δ-correction expands; with
    ``large_displacement=False`` it is dropped (the linear law (5.2)), which biases the fit by
    O(δ) for a model run with the δ-correction.

    Parameters
    ----------
    t_s, diameter_m, pressure_pa : array_like
        A uniformly sampled series over whole periods (the derivative wraps) [s, m, Pa];
        pressure relative to p_ref.
    radius_m, thickness_m : float
        Reference radius R and thickness h [m].
    fit_viscosity : bool
        Also fit hC_v/R (else it is held at 0).
    """
    t = np.asarray(t_s, float)
    d = np.asarray(diameter_m, float)
    p = np.asarray(pressure_pa, float)
    R, h = radius_m, thickness_m
    bf = 1.0 + h * h / (12.0 * R * R)
    eta = 0.5 * d - R
    dt = float(np.mean(np.diff(t)))
    deta = (np.roll(eta, -1) - np.roll(eta, 1)) / (2.0 * dt)
    a_e = h / (R * R * (1.0 - poisson**2)) * bf * eta  # ∂p/∂E
    a_w = bf / R * deta  # ∂p/∂(hC_v/R)
    y = p * (1.0 + eta / R) if large_displacement else p
    y = y - reference_pressure_pa / R * eta
    cols = [a_e, a_w] if fit_viscosity else [a_e]
    a = np.column_stack(cols)
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    res = y - a @ coef
    dof = max(1, len(y) - len(coef))
    s2 = float(res @ res) / dof
    cov = s2 * np.linalg.inv(a.T @ a)
    w = float(coef[1]) if fit_viscosity else 0.0
    sw = float(math.sqrt(cov[1, 1])) if fit_viscosity else 0.0
    return WallFit(float(coef[0]), w, float(math.sqrt(cov[0, 0])), sw, float(math.sqrt(np.mean(res**2))))
