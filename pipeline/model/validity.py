"""Where the expansion of section 5 holds: the numbers that place a run in its regime,
measured on the solution, and the limits measured against the free-boundary problem (4.17).

The expansion assumes δ = Ξ/R ≤ ε (assumption (4) of §4) and moves the no-slip condition
from R + η to R by a Taylor expansion across the boundary layer of thickness about R/α, so
its reach is set by δ, ε = R/L, the Womersley number α = R √(2π f ρ/μ) and η α/R. The
study ``experiments/expansion-regime.toml`` (docs/model.md, "The expansion's regime") solved
(4.17) directly and measured, for α = 3.9 and 14.7 (and 29.5 in a wider run), δ from 1e-3
to 0.33:

* in η, p and Q at mid-tube the δ-correction is closer to (4.17) than the zeroth order at
  every amplitude tested (errors ≈ 1.2 δ² in η against ≈ 1.1 δ for the zeroth order);
* in the axial velocity profile it stops paying at η α/R ≈ 3.0 (α = 14.7) and 2.5 (α = 29.5):
  beyond, the moved no-slip condition makes the profile worse than the zeroth order's.

So a run with the δ-correction is outside the measured regime when η α/R exceeds
:data:`PROFILE_CROSSOVER` (the smaller value), and any run when δ exceeds
:data:`LARGEST_DELTA_TESTED`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["PROFILE_CROSSOVER", "LARGEST_DELTA_TESTED", "measure", "warnings_for"]

#: η α/R beyond which the δ-corrected velocity profile is worse than the zeroth order's
#: (measured: 3.0 at α = 14.7, 2.5 at α = 29.5; none up to 1.3 at α = 3.9)
PROFILE_CROSSOVER = 2.5
#: the largest δ = max|η|/R at which the expansion was judged against (4.17)
LARGEST_DELTA_TESTED = 0.33


def measure(
    eta_zt_m: np.ndarray,
    radius_m: float,
    length_m: float,
    frequency_hz: float,
    density_kg_m3: float,
    viscosity_pa_s: float,
) -> dict[str, Any]:
    """δ, ε, α and η α/R of a run.

    Parameters
    ----------
    eta_zt_m : ndarray
        The displacement along the tube at the output times that are judged [m].
    radius_m, length_m : float
        R, L [m].
    frequency_hz : float
        The forcing's fundamental frequency [Hz] (1/period).
    density_kg_m3, viscosity_pa_s : float
        ρ_F, μ_F.

    Returns
    -------
    dict
        ``delta`` = max|η|/R, ``epsilon`` = R/L, ``womersley`` = R √(2π f ρ/μ) (None for an
        inviscid fluid), ``eta_alpha_over_r`` = δ α (None likewise) [-].
    """
    delta = float(np.max(np.abs(eta_zt_m))) / radius_m if np.size(eta_zt_m) else 0.0
    alpha = (
        radius_m * math.sqrt(2.0 * math.pi * frequency_hz * density_kg_m3 / viscosity_pa_s)
        if viscosity_pa_s > 0
        else None
    )
    return {
        "delta": delta,
        "epsilon": radius_m / length_m,
        "womersley": alpha,
        "eta_alpha_over_r": None if alpha is None else delta * alpha,
    }


def warnings_for(regime: dict, formulation: str, corrections: tuple[str, ...]) -> list[str]:
    """One line per quantity outside the measured regime of the expansion (none for the
    free-boundary formulation, which is not expanded)."""
    if formulation != "expansion":
        return []
    out = []
    ea = regime.get("eta_alpha_over_r")
    if "delta" in corrections and ea is not None and ea > PROFILE_CROSSOVER:
        out.append(
            f"eta alpha/R = {ea:.3g} > {PROFILE_CROSSOVER}: the delta-correction's velocity profile is worse "
            "than the zeroth order's there (measured against the free-boundary problem, docs/model.md); "
            'use formulation = "free-boundary" or corrections without "delta" for profiles'
        )
    d = regime.get("delta") or 0.0
    if d > LARGEST_DELTA_TESTED:
        out.append(
            f"delta = max|eta|/R = {d:.3g} > {LARGEST_DELTA_TESTED}, the largest amplitude at which the expansion "
            'was judged against the free-boundary problem: use formulation = "free-boundary"'
        )
    return out
