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

__all__ = [
    "regime_kind",
    "PROFILE_CROSSOVER",
    "LARGEST_DELTA_TESTED",
    "LARGEST_EPSILON_JUDGED",
    "CORRECTION_EPSILONS",
    "CORRECTION_FRACTION",
    "LARGEST_SPEED_RATIO",
    "ROUND_OFF",
    "GRID_OSCILLATION_LIMIT",
    "grid_oscillation",
    "measure",
    "correction_sizes",
    "warnings_for",
    "regime_label",
]

#: η α/R beyond which the δ-corrected velocity profile is worse than the zeroth order's
#: (measured: 3.0 at α = 14.7, 2.5 at α = 29.5; none up to 1.3 at α = 3.9)
PROFILE_CROSSOVER = 2.5
#: the largest δ = max|η|/R at which the expansion was judged against (4.17)
LARGEST_DELTA_TESTED = 0.33
#: the largest ε = R/L at which the expansion was judged against an independent solution: the
#: bifurcation benchmark's aorta (R/L = 8.6/86 mm against the 3D solution; the carotid is at
#: 0.024, the regime experiment's latex tube at 0.032). The guard has no limit of its own on ε:
#: beyond this there is no measured regime to be inside of (:func:`regime_label`)
LARGEST_EPSILON_JUDGED = 0.1
#: a correction larger than this multiple of ε relative to the zeroth order is not the O(ε)
#: term the expansion assumes (both corrections are O(ε) under assumption (4), δ ≤ ε)
CORRECTION_EPSILONS = 3.0
#: the bound where ε is not defined [-]
CORRECTION_FRACTION = 0.1
#: U/c beyond which the reduced model's assumptions fail (convective inertia comparable to
#: the wave's; a steady flow in a compliant tube chokes at U/c = 1)
LARGEST_SPEED_RATIO = 0.5
#: residuals of the mass balance and at flow ends above this are not round-off
ROUND_OFF = 1e-9
#: the wall's grid-scale part (``grid_oscillation``) beyond which the axial grid does not
#: resolve the solution [-]: a resolved wave of wave number κ has a grid-scale part
#: sin²(κΔz/2) ≈ (κΔz)²/4 of its amplitude, 1e-3 at the default grid's κΔz (its axial error
#: below 2e-4), 0.05 at κΔz = 0.45 (14 cells a wavelength), 1 at the grid's own ±1 mode
GRID_OSCILLATION_LIMIT = 0.05


def grid_oscillation(eta_zt_m: np.ndarray) -> float:
    """The wall's grid-scale part on the given levels [-] (a run measures its last): max over the levels and interior
    nodes of |η_{j+1} − 2η_j + η_{j−1}|/4 (the difference between η and its [1/4, 1/2, 1/4]
    average; 1 for the ±1 mode of the grid, sin²(κΔz/2) for a wave of wave number κ) over
    max|η| on the same levels; 0 for fewer than three nodes or a wall at rest."""
    eta = np.atleast_2d(np.asarray(eta_zt_m, dtype=float))
    top = float(np.max(np.abs(eta))) if eta.size else 0.0
    if eta.shape[-1] < 3 or top == 0.0:
        return 0.0
    d2 = eta[:, 2:] - 2.0 * eta[:, 1:-1] + eta[:, :-2]
    return float(np.max(np.abs(d2))) / 4.0 / top


def correction_sizes(probes: dict[str, np.ndarray], judged, corrections: tuple[str, ...], norms: dict | None) -> dict:
    """The size of each correction relative to the zeroth order on the judged cycle [-].

    Per correction: ``flow_mean`` = |⟨Q_c⟩| over the zeroth order's flow amplitude (half its
    range), ``flow_oscillating`` = max|Q_c − ⟨Q_c⟩| over the same, ``eta`` = max|η_c| over
    max|η⁰⁰| (all at mid-tube), ``profile`` = max over the levels of ‖v_c‖/‖v⁰⁰‖ over the whole
    grid (when measured), and ``largest``, the largest of them.
    """
    q00 = probes["flow00_mid_m3_s"][judged]
    amp = 0.5 * float(np.ptp(q00)) or float(np.abs(q00).max()) or 1.0
    e00 = float(np.abs(probes["eta00_mid_m"][judged]).max()) or 1.0
    parts = {"delta": ("flow01_mid_m3_s", "eta01_mid_m"), "epsilon": ("flow10_mid_m3_s", "eta10_mid_m")}
    out = {}
    for name, (qc, ec) in parts.items():
        if not any(c == name or c == f"{name}-paper" for c in corrections):
            continue
        q = probes[qc][judged]
        mean = float(np.mean(q))
        size = {
            "flow_mean": abs(mean) / amp,
            "flow_oscillating": float(np.abs(q - mean).max()) / amp,
            "eta": float(np.abs(probes[ec][judged]).max()) / e00,
        }
        if norms and name in norms:
            size["profile"] = norms[name]
        size["largest"] = max(size.values())
        out[name] = size
    return out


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


def warnings_for(
    regime: dict, formulation: str, corrections: tuple[str, ...], scheme: str = "second-order"
) -> list[str]:
    """One line per quantity outside the measured regime: of the expansion in δ only (the
    free-boundary formulation is not expanded in δ), the δ-corrected profile beyond
    :data:`PROFILE_CROSSOVER` and δ beyond :data:`LARGEST_DELTA_TESTED`; for every
    formulation, a correction larger than :data:`CORRECTION_EPSILONS` ε of the zeroth order
    (the free boundary's ε-correction is an expansion in ε too), U/c beyond
    :data:`LARGEST_SPEED_RATIO` (the reduced model, (4.17) included, leaves the convection to
    the ε-correction), a mass balance or flow-end residual that is not round-off
    (Crank–Nicolson and the free boundary's midpoint scheme; Douglas–Rachford's mass balance is
    its O(Δt) splitting error), and a wall whose grid-scale part exceeds
    :data:`GRID_OSCILLATION_LIMIT`."""
    out = []
    osc = regime.get("grid_oscillation") or 0.0
    if osc > GRID_OSCILLATION_LIMIT:
        out.append(
            f"the wall carries a grid-scale oscillation ({osc:.3g} of max|eta| > {GRID_OSCILLATION_LIMIT} in "
            "|eta[j+1] - 2 eta[j] + eta[j-1]|/4): the axial grid does not resolve the solution (a steepened wave "
            "front, or pressures switched on suddenly from rest); refine axial_cells, smooth the start or lower "
            "time_step_s"
        )
    expansion = formulation == "expansion"
    ea = regime.get("eta_alpha_over_r")
    if expansion and "delta" in corrections and ea is not None and ea > PROFILE_CROSSOVER:
        out.append(
            f"eta alpha/R = {ea:.3g} > {PROFILE_CROSSOVER}: the delta-correction's velocity profile is worse "
            "than the zeroth order's there (measured against the free-boundary problem, docs/model.md); "
            'use formulation = "free-boundary" or corrections without "delta" for profiles'
        )
    d = regime.get("delta") or 0.0
    if expansion and d > LARGEST_DELTA_TESTED:
        out.append(
            f"delta = max|eta|/R = {d:.3g} > {LARGEST_DELTA_TESTED}, the largest amplitude at which the expansion "
            'was judged against the free-boundary problem: use formulation = "free-boundary"'
        )
    eps = regime.get("epsilon") or 0.0
    limit = CORRECTION_EPSILONS * eps if eps > 0 else CORRECTION_FRACTION
    for name, size in (regime.get("corrections") or {}).items():
        if size["largest"] > limit:
            which = max((k for k in size if k != "largest"), key=lambda k: size[k])
            out.append(
                f"the {name}-correction is {size['largest']:.3g} of the zeroth order ({which.replace('_', ' ')}) > "
                f"{limit:.3g} = {CORRECTION_EPSILONS:g} epsilon: not the small term the "
                "expansion assumes; compare with corrections = []"
                + (" (and the free-boundary formulation)" if expansion else "")
            )
    ratio = regime.get("speed_ratio")
    if ratio is not None and ratio > LARGEST_SPEED_RATIO:
        out.append(
            f"U/c = {ratio:.3g} > {LARGEST_SPEED_RATIO}: the flow speed is comparable to the wave speed, where the "
            "expansion and the reduced model's assumptions fail (a steady flow in a compliant tube chokes at U/c = 1)"
        )
    mb, fr = regime.get("mass_balance"), regime.get("flow_end_residual")
    if mb is not None and scheme == "second-order" and abs(mb) > ROUND_OFF:
        out.append(
            f"mass balance {mb:.3g} over the last cycle (not round-off): a correction adds flow that no mass "
            'equation balances (corrections with "epsilon-paper"?), docs/model.md'
        )
    if fr is not None and fr > ROUND_OFF:
        out.append(f"the total flow at a flow end misses the prescribed one by {fr:.3g} of its maximum (not round-off)")
    return out


def regime_label(regime: dict, formulation: str) -> str:
    """What the report says of a run's regime: its warning lines when it has any; else that no
    limit of the guard was exceeded, and whether that is "inside the measured regime" — only
    where ε = R/L is within :data:`LARGEST_EPSILON_JUDGED` (the guard bounds δ, the
    corrections, U/c and the residuals, not ε itself)."""
    kind = regime_kind(regime, formulation)
    if kind == "warned":
        return "; ".join(regime["outside"])
    eps = regime.get("epsilon") or 0.0
    if kind == "beyond":
        return (
            f"no limit of the guard exceeded, but epsilon = R/L = {eps:.3g} is beyond the largest at which the "
            f"expansion was judged ({LARGEST_EPSILON_JUDGED:g}): no measured regime to be inside of"
        )
    if kind == "not-expanded":
        return "not expanded in delta (free-boundary); no limit of the guard exceeded"
    return "inside the measured regime (no limit of the guard exceeded)"


def regime_kind(regime: dict, formulation: str) -> str:
    """Which of :func:`regime_label`'s answers a run's regime gets: "warned" (a limit of the
    guard exceeded), "beyond" (none exceeded, but ε = R/L beyond
    :data:`LARGEST_EPSILON_JUDGED`), "not-expanded" (the free boundary, ε within it) or
    "inside" (the measured regime)."""
    if regime.get("outside"):
        return "warned"
    if (regime.get("epsilon") or 0.0) > LARGEST_EPSILON_JUDGED:
        return "beyond"
    return "not-expanded" if formulation == "free-boundary" else "inside"
