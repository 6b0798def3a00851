"""Default resolution: grid and time step chosen from the physics of the input.

Each significant harmonic n of the boundary pressures (frequency f_n, amplitude a_n relative
to the largest one) contributes an error; each of the three discretisation errors is kept
below ``TARGET`` per harmonic, weighted by a_n:

* radial, the spectral basis (default): the profile error of harmonic n falls
  exponentially with the nodes once N_r exceeds about 2.4 √α_n + 2, by roughly a decade per
  node or two (measured against the Womersley profile, ``tests/test_radial.py``); harmonic n
  asks for ``SPECTRAL_SLOPE`` √α_n + ``SPECTRAL_OFFSET`` + 0.7 log10 a_n nodes, at least
  ``SPECTRAL_MIN``, for a profile error below ``RADIAL_TARGET``;
* radial, P1 on the sine-graded mesh (the boundary layer of thickness R/α_n): relative
  profile error ≈ 0.15 max(α_n, 13) / (N_r − 1)², kept below ``RADIAL_TARGET``;
* axial (second-order staggered grid): relative error ≈ G_n (|κ_n| Δz)² max(1, |κ_n| L) / 24,
  with κ_n the complex wavenumber of the exact dispersion relation (``exact``), so short
  waves, viscoelastic walls and low Womersley numbers are all covered, and G_n >= 1 the
  gain of the tube at that frequency (large near a resonance, κL ≈ mπ);
* time (Crank–Nicolson): relative error ≈ G_n max(1, |κ_n| L) (ω_n Δt)² / 12; and, for a run
  started from rest (or a forcing without harmonics), the wave Courant number c Δt/Δz at most
  ``COURANT_FROM_REST``, c = √(R C0/(2ρ)): the start excites the tube's own waves at every
  wave number the grid holds, which the forcing's spectrum does not bound (a constant forcing
  had no bound at all: 10 ms, Courant 3.6–8.4). Measured on the latex tube with blood's
  viscosity, constant end pressures switched on at t = 0 (``docs/model.md``): at Courant 3.6
  the free-boundary step needs 2.0–2.9 corrector passes on average (16–30 kPa) and the wall
  ends with a grid-scale oscillation of 0.6–2.6 % of R; at Courant 0.9, 1.00–1.05 passes and
  0.03–1.1 %. A periodic start needs no such bound (its orbit holds the forced harmonics only).

The constants were measured against the exact periodic solution (``tests/test_exact.py``
checks the resulting accuracy) and the Douglas–Rachford scheme, being first order, gets a
time step ``DR_FACTOR`` times smaller.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import ParameterError
from .exact import womersley_f10_many, womersley_f10_rows
from .problem import Numerics, Problem

__all__ = ["default_numerics", "prepare_defaults", "TARGET"]

TARGET = 2.0e-4
#: the largest wave Courant number c Δt/Δz of a run from rest by default (module docstring)
COURANT_FROM_REST = 1.0
RADIAL_CONSTANT = 0.15
RADIAL_TARGET = 4.0e-4
RADIAL_ALPHA_FLOOR = 13.0
SPECTRAL_SLOPE = 2.4
SPECTRAL_OFFSET = 2.0
SPECTRAL_MIN = 9
DR_FACTOR = 0.05
FIELDS_PER_CYCLE = 8


def _harmonics(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    f_all, a_all = [], []
    for w in (problem.inlet, problem.outlet):
        f, a = w.spectrum()
        f_all.append(np.asarray(f))
        a_all.append(np.asarray(a))
    f = np.concatenate(f_all)
    a = np.concatenate(a_all)
    if a.size == 0 or a.max() == 0:
        return np.array([1.0]), np.array([0.0])
    keep = a > 1e-3 * a.max()
    return f[keep], a[keep] / a.max()


def _womersley(w: np.ndarray, R: float, rho: float, mu: float) -> np.ndarray:
    """α = R √(ωρ/μ) at every ω [rad/s] [-]."""
    return R * np.sqrt(w * rho / mu)


def prepare_defaults(problems: list[Problem]) -> None:
    """Ready the Womersley factors :func:`default_numerics` will ask for the given problems
    (a network's vessels), all in one pass (:func:`~pipeline.model.exact.womersley_f10_rows`):
    the same numbers as one problem at a time."""
    alphas = []
    for problem in problems:
        mu, rho = problem.fluid.viscosity_pa_s, problem.fluid.density_kg_m3
        if mu > 0:
            alphas.append(_womersley(2.0 * math.pi * _harmonics(problem)[0], problem.vessel.radius_m, rho, mu))
    womersley_f10_rows(alphas)


def _wavenumbers(w: np.ndarray, R: float, C: float, D: float, rho: float, mu: float) -> np.ndarray:
    """κ of the exact dispersion relation κ² = 2ρω²/(R F₁₀ (C + iωD)) [1/m] at every ω [rad/s]."""
    w = np.asarray(w, dtype=float)
    f10 = womersley_f10_many(_womersley(w, R, rho, mu)) if mu > 0 else np.ones(w.shape, dtype=complex)
    return np.sqrt(2 * rho * w * w / (R * f10 * (C + 1j * w * D)))


def _snap_step(dt_max: float, interval: float) -> float:
    """The largest Δt <= dt_max that divides ``interval`` a whole number of times."""
    k = max(1, math.ceil(interval / dt_max - 1e-9))
    return interval / k


def _starts_from_rest(problem: Problem, dt: float, mu: float, scheme: str, start) -> bool:
    """Whether the run starts from rest: as ``start`` says, else wherever the periodic state
    is not defined (it needs periodic forcing whose period is a whole number of steps, a viscous
    fluid and Crank–Nicolson, docs/model.md)."""
    if start is not None:
        return start == "rest"
    k = problem.period_s / dt if problem.period_s else 0.5
    whole = abs(k - round(k)) < 1e-6 * max(1.0, k) and round(k) >= 1
    return not (problem.periodic and whole and mu > 0 and scheme == "second-order")


def default_numerics(problem: Problem, duration_s: float, scheme: str = "second-order", **given) -> Numerics:
    """Fill in the numerics not ``given`` (keys of :class:`Numerics`) from the problem.

    Parameters
    ----------
    problem : Problem
    duration_s : float
        Simulated time [s].
    scheme : str
        The time scheme; Douglas–Rachford needs a much smaller step.
    **given
        Any of ``axial_cells``, ``radial_nodes``, ``time_step_s``, ``output_interval_s``,
        ``field_interval_s``, ``field_start_s``, ``start`` (default "periodic" where the
        periodic state is defined, else "rest"), ``periodic_tolerance``, ``radial_basis``
        (default "spectral").
    """
    if not (isinstance(duration_s, (int, float)) and math.isfinite(duration_s) and duration_s > 0):
        raise ParameterError("duration_s", duration_s, "a time > 0 s")
    unknown = set(given) - {
        "axial_cells",
        "radial_nodes",
        "time_step_s",
        "output_interval_s",
        "field_interval_s",
        "field_start_s",
        "start",
        "periodic_tolerance",
        "radial_basis",
    }
    if unknown:
        raise ParameterError(sorted(unknown)[0], given[sorted(unknown)[0]], "a key of [numerics]")
    # the given times are checked before any default is derived from them
    for key in ("time_step_s", "output_interval_s", "field_interval_s"):
        if key in given:
            v = given[key]
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and 0 < v <= duration_s):
                raise ParameterError(key, v, f"a time in (0, duration_s = {duration_s:g}] s")
    if "field_start_s" in given:
        v = given["field_start_s"]
        if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and 0 <= v <= duration_s):
            raise ParameterError("field_start_s", v, f"a time in [0, duration_s = {duration_s:g}] s")
    v, fl = problem.vessel, problem.fluid
    R, L = v.radius_m, v.length_m
    C, D = v.stiffness_pa_m, v.damping_pa_s_m
    rho, mu = fl.density_kg_m3, fl.viscosity_pa_s
    f, a = _harmonics(problem)
    w = 2.0 * math.pi * f
    # radial
    basis = str(given.get("radial_basis", "spectral"))
    if mu == 0:
        nr = 3  # an inviscid fluid moves as a plug: the profile is exact on any basis
    elif basis == "spectral":
        alpha = _womersley(w, R, rho, mu)
        need = SPECTRAL_SLOPE * np.sqrt(alpha) + SPECTRAL_OFFSET + 0.7 * np.log10(np.maximum(a, 1e-3))
        nr = int(min(max(SPECTRAL_MIN, math.ceil(float(np.max(need)))), 65))
    else:
        alpha = _womersley(w, R, rho, mu)
        alpha_eff = np.maximum(alpha, RADIAL_ALPHA_FLOOR)  # below it the profile error stops shrinking with α
        nr = 1 + int(math.ceil(math.sqrt(max(RADIAL_CONSTANT * float(np.max(alpha_eff * a)) / RADIAL_TARGET, 256.0))))
        nr = min(nr, 257)
    # axial
    kappa = _wavenumbers(w, R, C, D, rho, mu)
    zs = np.linspace(0.0, L, 33)
    gain = np.maximum(1.0, np.max(np.abs(np.sin(kappa[:, None] * zs)), axis=1) / np.abs(np.sin(kappa * L)))
    kk = np.abs(kappa)
    err_unit = a * gain * kk**2 * np.maximum(1.0, kk * L) / 24.0  # error per Δz²
    nz = int(math.ceil(L * math.sqrt(float(np.max(err_unit)) / TARGET)))
    nz = min(max(16, nz + nz % 2), 4096)
    # time
    # CN shifts each frequency by (ωΔt)²/12, which the tube amplifies like an error in κ
    dt_max = float(np.min(np.sqrt(12.0 * TARGET / np.maximum(a * gain * np.maximum(1.0, kk * L), 1e-12)) / w))
    if scheme != "second-order":
        dt_max *= DR_FACTOR
    period = problem.period_s or duration_s
    out = given.get("output_interval_s")
    if out is None:
        out = min(period / 100.0, 1.0 / (20.0 * float(np.max(f))), duration_s)
        out = duration_s / math.ceil(duration_s / out - 1e-9)
    dt = given.get("time_step_s")
    if dt is None:
        dt = _snap_step(dt_max, out)
        if _starts_from_rest(problem, dt, mu, scheme, given.get("start")) or not np.any(a > 0):
            c = math.sqrt(R * C / (2.0 * rho))
            dt = _snap_step(min(dt_max, COURANT_FROM_REST * (L / int(given.get("axial_cells", nz))) / c), out)
    elif "output_interval_s" not in given:
        out = dt * max(1, round(out / dt))
    f_int = given.get("field_interval_s")
    if f_int is None:
        f_int = dt * max(1, round(min(period, duration_s) / FIELDS_PER_CYCLE / dt))
    f_start = given.get("field_start_s")
    if f_start is None:
        f_start = min(dt * math.ceil(max(0.0, duration_s - period) / dt - 1e-9), duration_s)
    start = "rest" if _starts_from_rest(problem, dt, mu, scheme, given.get("start")) else "periodic"
    return Numerics(
        duration_s=float(duration_s),
        axial_cells=int(given.get("axial_cells", nz)),
        radial_nodes=int(given.get("radial_nodes", nr)),
        time_step_s=float(dt),
        output_interval_s=float(out),
        field_interval_s=float(f_int),
        field_start_s=float(f_start),
        start=str(start),
        periodic_tolerance=None if given.get("periodic_tolerance") is None else float(given["periodic_tolerance"]),
        radial_basis=basis,
    )
