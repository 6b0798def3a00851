"""Metric extractors: from the results of an experiment's simulations to one number and its
SI unit. Each takes the run context and the metric's arguments; all work over the last
cardiac cycle unless they say otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import metrics as mt
from . import regime
from .calibration import fit_wall
from .model import SimulationResult
from .sites import resolve
from .units import unit_of_column

__all__ = ["Context", "EXTRACTORS", "unit_of_column", "last_cycle"]


@dataclass
class Context:
    """What an extractor can see: the simulations by label, the calibration, the datasets.

    ``aligned`` caches the cycles aligned by :func:`aligned_cycle` (key: candidate, dataset,
    file), which the run folder also stores for the recordings."""

    results: dict[str, SimulationResult]
    calibration: dict[str, Any] = field(default_factory=dict)
    datasets: dict[str, Any] = field(default_factory=dict)
    aligned: dict[tuple[str, str, str], AlignedCycle] = field(default_factory=dict)
    #: errors of swept families already computed (key: reference, candidate, quantity, column)
    sweeps: dict[tuple, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    #: what the extractor of the metric being computed converted (a pressure's datum):
    #: cleared before each metric, stored with it
    notes: list[str] = field(default_factory=list)
    #: candidates' own fitted alignment shifts [s] (key: candidate, dataset, file)
    shifts: dict[tuple[str, str, str], float] = field(default_factory=dict)


def last_cycle(res: SimulationResult) -> np.ndarray:
    """Mask of the output times of the last period, without repeating its first point."""
    return mt.last_period(res.time_s, res.problem.period_s or res.numerics.duration_s)


def _series(ctx: Context, sim: str, column: str) -> tuple[np.ndarray, np.ndarray]:
    res = resolve(ctx.results, sim)
    sel = last_cycle(res)
    return res.time_s[sel], res.probes[column][sel]


def probe_max(ctx, sim, column):
    """The largest value of a probe column over the last cycle [the column's unit]."""
    return float(np.max(_series(ctx, sim, column)[1])), unit_of_column(column)


def probe_min(ctx, sim, column):
    """The smallest value of a probe column over the last cycle [the column's unit]."""
    return float(np.min(_series(ctx, sim, column)[1])), unit_of_column(column)


def probe_range(ctx, sim, column):
    """max − min of a probe column over the last cycle [the column's unit]."""
    return float(np.ptp(_series(ctx, sim, column)[1])), unit_of_column(column)


def phase_lag(ctx, sim, column, reference_column):
    """Lag of ``column`` behind ``reference_column`` [s] (cross-correlation)."""
    t, x = _series(ctx, sim, column)
    _, r = _series(ctx, sim, reference_column)
    return mt.phase_lag_s(t, x, r), "s"


def exact_wall_lag(ctx, sim):
    """Lag of η behind p at a node for the fundamental, from (5.2): atan(ωD0/C0)/ω [s]."""
    res = ctx.results[sim]
    v = res.problem.vessel
    w = 2.0 * math.pi / (res.problem.period_s or 1.0)
    return math.atan(w * v.damping_pa_s_m / v.stiffness_pa_m) / w, "s"


def loop_area(ctx, sim, x="diameter_mid_m", y="pressure_mid_pa"):
    """Area of the last cycle's loop of probe ``y`` over probe ``x`` [unit y · unit x]."""
    _, a = _series(ctx, sim, x)
    _, b = _series(ctx, sim, y)
    return mt.loop_area(a, b), f"{unit_of_column(y)}*{unit_of_column(x)}"


def normalised_loop_area(ctx, sim, x="diameter_mid_m", y="pressure_mid_pa"):
    """Loop area over the area of its bounding box [-]: 0 for a line, π/4 for a circle."""
    _, a = _series(ctx, sim, x)
    _, b = _series(ctx, sim, y)
    return mt.loop_area(a, b) / (np.ptp(a) * np.ptp(b)), "-"


def _wall_fit(ctx, sim):
    res = ctx.results[sim]
    t, d = _series(ctx, sim, "diameter_mid_m")
    _, p = _series(ctx, sim, "pressure_mid_pa")
    v = res.problem.vessel
    return fit_wall(t, d, p, v.radius_m, v.wall_thickness_m, v.poisson_ratio, v.reference_pressure_pa)


def loop_viscous_modulus(ctx, sim):
    """hC_v/R recovered from the mid-tube pressure–diameter loop by least squares [Pa·s]."""
    return _wall_fit(ctx, sim).viscous_modulus_pa_s, "Pa*s"


def loop_young_modulus(ctx, sim):
    """E recovered from the mid-tube pressure–diameter loop by least squares [Pa]."""
    return _wall_fit(ctx, sim).young_modulus_pa, "Pa"


def armentano_ddt_coefficient(ctx, sim):
    """Armentano's coefficient of ∂D/∂t from the mid-tube loop [Pa·s/m]."""
    t, d = _series(ctx, sim, "diameter_mid_m")
    _, p = _series(ctx, sim, "pressure_mid_pa")
    return mt.armentano_moduli(t, d, p)["viscous_pa_s_m"], "Pa*s/m"


def stress_strain_loop_area(ctx, sim):
    """Area of the stress–strain loop with τ, e of (8.1) [Pa]:
    τ = 2p (r_e r_i)² / ((r_e² − r_i²) R²), e = (R + η)/R, r_{e,i} = R ± h/2."""
    res = ctx.results[sim]
    v = res.problem.vessel
    _, p = _series(ctx, sim, "pressure_mid_pa")
    _, eta = _series(ctx, sim, "eta_mid_m")
    tau, e = mt.stress_strain_8_1(p, eta, v.radius_m, v.wall_thickness_m)
    return mt.loop_area(e, tau), "Pa"


def stress_strain_viscous_modulus(ctx, sim):
    """The viscous modulus of the stress–strain loop with τ, e of (8.1) [Pa·s]: η_τ of the
    least-squares fit τ = τ₀ + E_τ (e − ē) + η_τ de/dt over the last cycle — the quantity a
    stress–strain measurement (Armentano et al.) reports. For the reduced model's wall it is
    ≈ C_v = (R/h)·(hC_v/R), since τ ≈ pR/h and de/dt = (∂η/∂t)/R."""
    res = ctx.results[sim]
    v = res.problem.vessel
    t, p = _series(ctx, sim, "pressure_mid_pa")
    _, eta = _series(ctx, sim, "eta_mid_m")
    tau, e = mt.stress_strain_8_1(p, eta, v.radius_m, v.wall_thickness_m)
    return mt.armentano_moduli(t, e, tau)["viscous_pa_s_m"], "Pa*s"


def calibrated(ctx, parameter):
    """A value the experiment's calibration fitted (e.g. "vessel.young_modulus_pa") [its unit]."""
    return float(ctx.calibration[parameter]), ctx.calibration.get(parameter + ".unit", "-")


def field_max(ctx, sim, quantity, cycle_fraction):
    """max |v| over the (r, z) field at the field time nearest to the given fraction of the
    last cycle [m/s] (``quantity`` = "vz" or "vr")."""
    res = ctx.results[sim]
    period = res.problem.period_s or res.numerics.duration_s
    target = res.numerics.duration_s - period + cycle_fraction * period
    i = int(np.argmin(np.abs(res.field_time_s - target)))
    arr = res.vz_field_m_s if quantity == "vz" else res.vr_field_m_s
    return float(np.max(np.abs(arr[i]))), "m/s"


def roughness_ratio(ctx, sim, other, column="eta_mid_m"):
    """RMS second difference of ``column`` over the whole run, ``sim`` over ``other`` [-]:
    below 1 when ``sim`` is the smoother."""

    def rough(label):
        x = ctx.results[label].probes[column]
        return float(np.sqrt(np.mean(np.diff(x, 2) ** 2)))

    return rough(sim) / rough(other), "-"


def mean_difference(ctx, sim, other, column="eta_mid_m"):
    """|mean − mean of ``other``| / |mean of ``other``| of ``column`` over the last cycle [-]."""
    a = _series(ctx, sim, column)[1].mean()
    b = _series(ctx, other, column)[1].mean()
    return float(abs(a - b) / abs(b)), "-"


def relative_difference(ctx, sim, other, column="eta_mid_m"):
    """Relative L2 difference of ``column`` between two simulations over the whole run [-]."""
    return mt.relative_l2(ctx.results[sim].probes[column], ctx.results[other].probes[column]), "-"


def simulated_on_datum(ctx: Context, sim: str, column: str, datum: str, data_column: str) -> float:
    """The offset [Pa] that puts the simulated probe ``column`` on the datum of a data
    pressure ``data_column`` (0 for a column that is no pressure): the simulation writes
    pressures relative to its ``reference_pressure_pa``, so a gauge pressure is compared
    with p + p_ref. Raises ValueError (one line) for what cannot be converted."""
    if unit_of_column(column) != "Pa":
        return 0.0
    if datum == "reference":
        return 0.0
    p_ref = resolve(ctx.results, sim).problem.vessel.reference_pressure_pa
    if datum == "gauge":
        ctx.notes.append(
            f"{data_column} is a gauge pressure (against atmosphere): compared with the simulated {column} "
            f"+ reference_pressure_pa = {p_ref:.6g} Pa"
        )
        return p_ref
    raise ValueError(
        f"{data_column} is a pressure {datum or 'without a datum'}, {column} a pressure relative to "
        f"reference_pressure_pa = {p_ref:.6g} Pa: they cannot be compared (declare the column's datum "
        '"gauge" or "reference")'
    )


#: what :func:`series_error` can measure
SERIES_METRICS = ("relative_l2", "range_rms", "amplitude", "mean", "rms", "max", "phase_lag")


def series_error(ctx, sim, column, dataset, file, series_column, metric="relative_l2"):
    """Error of a simulated probe against a measured series of a dataset (e.g. a user's own
    bench data), over one cycle: the series' times are read modulo the period and matched to
    the last simulated cycle, the simulation interpolated onto them [-, or the column's unit].

    The two columns must carry the same unit; a pressure is compared on the series' datum
    (a gauge series with the simulated pressure plus ``reference_pressure_pa``,
    :func:`simulated_on_datum`).

    ``metric``: "relative_l2" (over the norm of the series: dominated by its mean),
    "range_rms" (RMS over the series' peak-to-peak range), "amplitude" ((ptp − ptp_ref)/ptp_ref),
    "mean" ((mean − mean_ref)/ptp_ref), "rms", "max" (in the column's unit) or "phase_lag" (s,
    positive when the simulation lags).

    Alignment rule: none — the series' times are the simulation's (t = 0 at the start of the
    run, read modulo the period); a lag is measured (``phase_lag``), never removed.
    """
    res = ctx.results[sim]
    period = res.problem.period_s or res.numerics.duration_s
    ds = ctx.datasets[dataset]
    data = ds.series[file]
    if series_column not in data:
        raise KeyError(series_column)
    unit, data_unit = unit_of_column(column), ds.series_units.get(file, {}).get(series_column, "-")
    if unit != data_unit:
        raise ValueError(f"{series_column} of {file} is in {data_unit}, the simulated {column} in {unit}")
    offset = simulated_on_datum(ctx, sim, column, ds.series_datums.get(file, {}).get(series_column, ""), series_column)
    t_data = np.mod(data["time_s"].to_numpy(), period)
    ref = data[series_column].to_numpy()
    t0 = res.time_s[-1] - period
    t_sim = res.time_s[res.time_s >= t0 - 1e-12] - t0
    x_sim = res.probes[column][res.time_s >= t0 - 1e-12] + offset
    x = np.interp(t_data, t_sim, x_sim)
    if metric not in SERIES_METRICS:
        raise ValueError(f"metric {metric!r} is not one of {list(SERIES_METRICS)}")
    if metric == "relative_l2":
        return mt.relative_l2(x, ref), "-"
    if metric in ("range_rms", "amplitude", "mean"):
        fn = {"range_rms": mt.range_rms_error, "amplitude": mt.amplitude_error, "mean": mt.mean_error}[metric]
        return fn(x, ref), "-"
    if metric == "rms":
        return mt.rms_error(x, ref), unit_of_column(column)
    if metric == "max":
        return mt.max_error(x, ref), unit_of_column(column)
    order = np.argsort(t_data)
    return mt.phase_lag_s(t_data[order], x[order], ref[order]), "s"


# -- against a reference cycle computed by others (a benchmark) -----------------------------------
#: the quantities of a benchmark comparison: (reference column, normalisation)
BENCHMARK_QUANTITIES = {
    "pressure": ("pressure_mid_abs_pa", "pointwise"),
    "flow": ("flow_mid_m3_s", "max"),
    "radius_change": ("radius_change_mid_m", "max"),
}


#: the columns an aligned cycle carries (the pressure drop P(0) − P(L) for display only)
ALIGNED_COLUMNS = ("pressure_mid_abs_pa", "flow_mid_m3_s", "radius_change_mid_m", "pressure_drop_pa")


@dataclass
class AlignedCycle:
    """One cycle of a candidate (a simulation or another dataset series) on the reference's
    time grid, shifted so that its mid-tube flow best matches the reference's.

    Attributes
    ----------
    time_s : ndarray
        The reference's times within the cycle [s].
    shift_s : float
        τ: the candidate at t + τ is compared with the reference at t [s].
    candidate, reference : dict of str -> ndarray
        ``pressure_mid_abs_pa`` [Pa, absolute], ``flow_mid_m3_s`` [m³/s],
        ``radius_change_mid_m`` [m, from the cycle's minimum] and, where both have it,
        ``pressure_drop_pa`` [Pa].
    p_ref_pa : float
        The reference pressure of the simulation (0 for a dataset candidate) [Pa].
    shift_from : str or None
        The candidate whose fitted shift is used (None: the candidate's own).
    """

    time_s: np.ndarray
    shift_s: float
    candidate: dict[str, np.ndarray]
    reference: dict[str, np.ndarray]
    p_ref_pa: float
    shift_from: str | None = None


_PRESSURE_SITES = ("pressure_mid_abs_pa", "pressure_outlet_abs_pa", "pressure_inlet_abs_pa")


def _site_columns(frame) -> dict[str, np.ndarray]:
    """The aligned columns of a dataset series, under their mid-vessel names: a series
    measured at another site of a vessel (``pressure_outlet_abs_pa``, ``flow_outlet_m3_s``,
    ``radius_change_outlet_m``: a junction as the parent's outlet) is read as the site the
    candidate puts in its mid columns (:mod:`pipeline.sites`)."""
    out = {}
    for c in ALIGNED_COLUMNS:
        if c in frame:
            out[c] = frame[c].to_numpy(dtype=float)
            continue
        for site in ("inlet", "outlet"):
            other = c.replace("_mid_", f"_{site}_")
            if other in frame:
                out[c] = frame[other].to_numpy(dtype=float)
                break
    return out


def _cycle_of(ctx: Context, candidate: str, dataset: str) -> tuple[np.ndarray, dict[str, np.ndarray], float, float]:
    """(phase times in [0, T), the three quantities, T, p_ref) of a simulation's last cycle or
    of a dataset series ("dataset file" as ``file:<name>``)."""
    if candidate.startswith("file:"):
        data = ctx.datasets[dataset].series[candidate[5:]]
        period = float(ctx.datasets[dataset].fact("period"))
        t = np.mod(data["time_s"].to_numpy(dtype=float), period)
        cols = _site_columns(data)
        return t, cols, period, 0.0
    res = resolve(ctx.results, candidate)
    period = res.problem.period_s or res.numerics.duration_s
    sel = last_cycle(res)
    t = res.time_s[sel] - (res.time_s[-1] - period)
    p_ref = res.problem.vessel.reference_pressure_pa
    eta = res.probes["eta_mid_m"][sel]
    cols = {
        "pressure_mid_abs_pa": res.probes["pressure_mid_pa"][sel] + p_ref,
        "flow_mid_m3_s": res.probes["flow_mid_m3_s"][sel],
        "radius_change_mid_m": eta - eta.min(),
        "pressure_drop_pa": res.probes["pressure_inlet_pa"][sel] - res.probes["pressure_outlet_pa"][sel],
    }
    return t, cols, period, p_ref


def aligned_cycle(ctx: Context, candidate: str, dataset: str, file: str, shift_from: str | None = None) -> AlignedCycle:
    """The candidate's cycle aligned on the reference's mid-tube flow (cached in the context).

    The reference (``dataset``'s series ``file``, one cycle) has its own time origin, so the
    candidate is shifted by the lag that maximises the circular cross-correlation of the two
    mid-tube flows (to 1/100 of the reference's sampling interval) and interpolated
    periodically (linearly) onto the reference's times. Radius changes are measured from
    each cycle's own minimum.

    ``shift_from`` (a simulation label or ``"file:<series>"``) fixes the shift instead: the one
    fitted on that candidate, so that every candidate sharing its time origin (the inflow's)
    is compared at one shift, fitted once, and a candidate's own fit cannot absorb part of its
    error. ``"<candidate>@<reference series>"`` fits it against another reference series of
    the dataset (one shift for every site of a benchmark whose reference files share a time
    origin).
    """
    key = (candidate, dataset, file)
    if key in ctx.aligned and ctx.aligned[key].shift_from == shift_from:
        return ctx.aligned[key]
    ref = ctx.datasets[dataset].series[file]
    for f in [file] + ([candidate[5:]] if candidate.startswith("file:") else []):
        datums = ctx.datasets[dataset].series_datums.get(f, {})
        # a series at another site of a vessel (a junction: pressure_outlet_abs_pa) is read as mid
        datum = next((datums[c] for c in _PRESSURE_SITES if c in datums), None)
        if datum != "gauge":
            raise ValueError(
                f"pressure_mid_abs_pa of {f} is {datum or 'absent'}; an aligned cycle needs a gauge pressure"
            )
    t_ref = ref["time_s"].to_numpy(dtype=float)
    reference = _site_columns(ref)
    reference["radius_change_mid_m"] = reference["radius_change_mid_m"] - reference["radius_change_mid_m"].min()
    t, cols, period, p_ref = _cycle_of(ctx, candidate, dataset)
    order = np.argsort(t)
    t, cols = t[order], {c: v[order] for c, v in cols.items()}

    def at(x, times):
        return np.interp(np.mod(times, period), t, x, period=period)

    # the shift maximising the circular cross-correlation of the mean-removed flows: the
    # whole-sample lag first, then a search at 1/100 of a sample around it (the correlation
    # of linearly interpolated samples is piecewise linear in the shift, so a parabola
    # through its peak would be biased)
    q_ref = reference["flow_mid_m3_s"] - reference["flow_mid_m3_s"].mean()
    q_mean = float(np.mean(at(cols["flow_mid_m3_s"], t_ref)))
    if shift_from is not None:
        on, _, against = shift_from.partition("@")
        shift = fitted_shift(ctx, on, dataset, against or file)
    elif (candidate, dataset, file) in ctx.shifts:
        shift = ctx.shifts[(candidate, dataset, file)]
    else:
        coarse = mt.phase_lag_s(t_ref, at(cols["flow_mid_m3_s"], t_ref), reference["flow_mid_m3_s"])
        dt = float(np.mean(np.diff(t_ref)))
        taus = coarse + dt * np.linspace(-1.5, 1.5, 301)
        corr = [float(np.dot(at(cols["flow_mid_m3_s"], t_ref + tau) - q_mean, q_ref)) for tau in taus]
        shift = float(taus[int(np.argmax(corr))])
        ctx.shifts[(candidate, dataset, file)] = shift
    cand = {c: at(v, t_ref + shift) for c, v in cols.items() if c in reference}
    cand["radius_change_mid_m"] = cand["radius_change_mid_m"] - cand["radius_change_mid_m"].min()
    out = AlignedCycle(t_ref, float(shift), cand, reference, p_ref, shift_from)
    ctx.aligned[key] = out
    return out


def fitted_shift(ctx: Context, candidate: str, dataset: str, file: str) -> float:
    """The candidate's own alignment shift on the reference's mid-tube flow [s] (cached)."""
    key = (candidate, dataset, file)
    if key not in ctx.shifts:
        if key in ctx.aligned and ctx.aligned[key].shift_from is None:
            ctx.shifts[key] = ctx.aligned[key].shift_s
        else:
            saved = ctx.aligned.pop(key, None)
            ctx.shifts[key] = aligned_cycle(ctx, candidate, dataset, file).shift_s
            if saved is not None:
                ctx.aligned[key] = saved
    return ctx.shifts[key]


def aligned_error(
    ctx,
    dataset,
    file,
    quantity,
    statistic,
    sim=None,
    candidate_file=None,
    align_on_file=None,
    align_reference_file=None,
):
    """Error of a simulation's last cycle (``sim``) or of another series of the dataset
    (``candidate_file``) against a reference cycle, after aligning on the mid-tube flow [-].

    ``quantity``: "pressure" (relative to the pointwise reference), "flow" or
    "radius_change" (relative to the reference's maximum over the cycle); ``statistic``:
    "rms" or "max" of the relative error over the cycle. ``align_on_file``: the dataset series
    whose own alignment shift is used (one shift for every candidate, fitted once), instead of
    the candidate's own; ``align_reference_file``: the reference series that shift is fitted
    against (default ``file``: one shift per site; another site's: one for the benchmark).
    """
    cand = sim if sim is not None else f"file:{candidate_file}"
    shift_from = None
    if align_on_file is not None:
        shift_from = f"file:{align_on_file}" + ("" if align_reference_file is None else f"@{align_reference_file}")
    al = aligned_cycle(ctx, cand, dataset, file, shift_from)
    column, norm = BENCHMARK_QUANTITIES[quantity]
    if quantity == "pressure" and sim is not None:
        ctx.notes.append(
            f"the reference pressure is gauge (against atmosphere): compared with the simulated pressure "
            f"+ reference_pressure_pa = {al.p_ref_pa:.6g} Pa"
        )
    ref = al.reference[column]
    err = al.candidate[column] - ref
    err = err / ref if norm == "pointwise" else err / np.abs(ref).max()
    value = float(np.sqrt(np.mean(err**2))) if statistic == "rms" else float(np.abs(err).max())
    return value, "-"


def alignment_shift(ctx, dataset, file, sim=None, candidate_file=None):
    """The time shift that aligns the candidate's cycle on the reference's flow best (its own
    fit) [s]."""
    cand = sim if sim is not None else f"file:{candidate_file}"
    return fitted_shift(ctx, cand, dataset, file), "s"


def cv_from_ddt_coefficient(ctx, dataset, coefficient, diameter, thickness, length_unit="m"):
    """C_v = 2·η_D·(D/2)²/h from Armentano's ∂D/∂t coefficient [Pa·s], lengths taken in
    ``length_unit`` as (8.2) does (see ERRATA: it works only with millimetres)."""
    ds = ctx.datasets[dataset]
    scale = {"m": 1.0, "mm": 1e3}[length_unit]
    coef = ds.fact(coefficient)
    r = ds.fact(diameter) / 2 * scale
    h = ds.fact(thickness) * scale
    return 2.0 * coef * r * r / h, "Pa*s"


def cv_from_viscous_modulus(ctx, dataset, modulus, radius, thickness):
    """C_v = (R/h)·(hC_v/R) from a reported viscous modulus hC_v/R [Pa·s] (section 8's step
    from Armentano's canine interval to C_v); arithmetic on the dataset's numbers."""
    ds = ctx.datasets[dataset]
    return ds.fact(modulus) * ds.fact(radius) / ds.fact(thickness), "Pa*s"


def viscous_modulus_from_cv(ctx, dataset, cv, diameter, thickness):
    """hC_v/R = C_v h/(D/2) from a reported C_v [Pa·s] with the measured diameter and wall
    thickness ((8.3) from (8.2)); arithmetic on the dataset's numbers."""
    ds = ctx.datasets[dataset]
    return ds.fact(cv) * ds.fact(thickness) / (ds.fact(diameter) / 2.0), "Pa*s"


def _family(ctx: Context, sweep: str) -> list[str]:
    """The labels of a swept simulation family ``sweep-0``, ``sweep-1``, … in order."""
    out: list[str] = []
    while f"{sweep}-{len(out)}" in ctx.results:
        out.append(f"{sweep}-{len(out)}")
    if not out:
        raise ValueError(f"no simulations {sweep}-0, {sweep}-1, ... in this experiment")
    return out


def sweep_errors(ctx: Context, reference: str, candidate: str, quantity: str, column: str | None = None):
    """(δ of each reference run, the candidate's errors against it) over two swept families
    of equal length (:mod:`pipeline.regime`)."""
    key = (reference, candidate, quantity, column)
    if key in ctx.sweeps:
        return ctx.sweeps[key]
    refs, cands = _family(ctx, reference), _family(ctx, candidate)
    if len(refs) != len(cands):
        raise ValueError(f"sweeps {reference} and {candidate} differ in length")
    deltas = [regime.amplitude(ctx.results[r]) for r in refs]
    errs = [
        regime.expansion_error(ctx.results[r], ctx.results[c], quantity, column)
        for r, c in zip(refs, cands, strict=True)
    ]
    ctx.sweeps[key] = (np.array(deltas), np.array(errs))
    return ctx.sweeps[key]


def amplitude_order(ctx, reference, candidate, quantity, points, column=None):
    """The slope in δ of the candidate's error against the reference, fitted over the sweep
    positions ``points`` (:func:`pipeline.regime.slope`) [-]."""
    d, e = sweep_errors(ctx, reference, candidate, quantity, column)
    idx = list(points)
    return regime.slope(d[idx], e[idx]), "-"


def sweep_error(ctx, reference, candidate, quantity, point, column=None):
    """The candidate's error at one sweep position (:func:`pipeline.regime.expansion_error`) [-]."""
    _, e = sweep_errors(ctx, reference, candidate, quantity, column)
    return float(e[point]), "-"


def correction_crossover(ctx, reference, zeroth, corrected, quantity):
    """η α/R at which the corrected family's error first exceeds the zeroth order's
    (:func:`pipeline.regime.crossover`); the largest η α/R swept when it never does [-]."""
    d, e0 = sweep_errors(ctx, reference, zeroth, quantity)
    _, e1 = sweep_errors(ctx, reference, corrected, quantity)
    res = ctx.results[_family(ctx, reference)[0]]
    f = 1.0 / (res.problem.period_s or 1.0)
    alpha = regime.womersley(
        res.problem.vessel.radius_m, f, res.problem.fluid.density_kg_m3, res.problem.fluid.viscosity_pa_s
    )
    x = d * alpha
    cross = regime.crossover(x, e0, e1)
    return (float(x[-1]) if cross is None else cross), "-"


EXTRACTORS: dict[str, Callable[..., tuple[float, str]]] = {
    f.__name__: f
    for f in (
        probe_max,
        probe_min,
        probe_range,
        phase_lag,
        exact_wall_lag,
        loop_area,
        normalised_loop_area,
        loop_viscous_modulus,
        loop_young_modulus,
        armentano_ddt_coefficient,
        stress_strain_loop_area,
        stress_strain_viscous_modulus,
        calibrated,
        field_max,
        roughness_ratio,
        relative_difference,
        mean_difference,
        series_error,
        cv_from_ddt_coefficient,
        cv_from_viscous_modulus,
        viscous_modulus_from_cv,
        aligned_error,
        alignment_shift,
        amplitude_order,
        sweep_error,
        correction_crossover,
    )
}

# the extractors of network runs live beside (issue 19)
from .extract_network import NETWORK_EXTRACTORS  # noqa: E402

EXTRACTORS.update(NETWORK_EXTRACTORS)
