"""One experiment through the stages load → calibrate → simulate → compare, and the check of
its thresholds.

``run_experiment`` writes ``runs/<experiment>/`` atomically: ``metrics.json`` (deterministic:
no timings, no timestamps), ``timing.json`` and one folder per simulation with the files of
``pipeline simulate``. A bad input raises :class:`~pipeline.errors.ConfigError` before
anything is replaced.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import math
import platform
import re
import subprocess
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .calibration import fit_wall, modulus_conventions, two_point_modulus
from .config import (
    NetworkConfig,
    SimulationConfig,
    config_from_dict,
    is_network,
    network_config_from_dict,
    network_sections,
    network_toml,
    resolved_sections,
    to_toml,
)
from .datasets import DATASETS_DIR, Dataset, load_dataset
from .errors import MISSING, ConfigError
from .experiments import Experiment, MetricSpec
from .extract import EXTRACTORS, Context
from .model import make_simulation
from .model.parameters import wave_speed_m_s
from .model.problem import default_corrections
from .outcome import ExperimentRun
from .run_writer import metrics_document, write_experiment
from .runfolder import METRICS_FILE, check_metrics
from .sites import resolve
from .units import UNITS, to_si, unit_of_column, units_of_dimension

__all__ = [
    "ExperimentRun",
    "run_experiment",
    "build_configs",
    "check_metrics",
    "metrics_document",
    "write_experiment",
    "METRICS_FILE",
    "provenance",
    "calibrate",
]


# -- provenance ----------------------------------------------------------------------------
def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(
            ["git", *args], capture_output=True, text=True, check=True, cwd=Path(__file__).resolve().parent
        )
    except (OSError, subprocess.CalledProcessError):
        return None
    return out.stdout.strip()


def _sections(cfg: SimulationConfig | NetworkConfig) -> dict[str, Any]:
    return network_sections(cfg) if isinstance(cfg, NetworkConfig) else resolved_sections(cfg)


def _toml(cfg: SimulationConfig | NetworkConfig) -> str:
    return network_toml(network_sections(cfg)) if isinstance(cfg, NetworkConfig) else to_toml(resolved_sections(cfg))


def provenance(
    configs: dict[str, SimulationConfig | NetworkConfig], datasets: dict[str, Dataset], files: list[Path] | None = None
) -> dict[str, Any]:
    """Package and library versions, git commit and cleanliness (of the tool's checkout),
    configuration and dataset checksums, and the git status of every file the run used
    (:func:`files_status`; all deterministic for a given tree)."""
    from importlib.metadata import PackageNotFoundError, version

    import pandas
    import scipy

    def installed(dist: str) -> str | None:  # without importing it (rerun's import takes seconds)
        try:
            return version(dist)
        except PackageNotFoundError:  # pragma: no cover - optional at this stage
            return None

    status = _git("status", "--porcelain", "--untracked-files=no")
    return {
        "package": "arterial-fsi-pipeline",
        "version": __version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "pandas": pandas.__version__,
        "rerun_sdk": installed("rerun-sdk"),
        "mcap": installed("mcap"),
        "git_commit": _git("rev-parse", "HEAD"),
        "git_clean": (status == "") if status is not None else None,
        "configurations_sha256": {k: hashlib.sha256(_toml(c).encode()).hexdigest() for k, c in sorted(configs.items())},
        "datasets_sha256": {k: d.checksums for k, d in sorted(datasets.items())},
        "files": files_status(files or []),
    }


def files_status(paths: list[Path]) -> dict[str, str]:
    """For every file a run used (experiment, configurations, tables, dataset files): whether
    git tracks it unchanged ("tracked, unchanged"), tracked but edited ("tracked, modified"),
    not tracked ("untracked"), or lies outside any repository ("outside a git repository").
    Keys are the paths relative to the repository that holds them (else as given)."""
    out: dict[str, str] = {}
    for path in sorted({Path(p).resolve() for p in paths}):
        top = _git_in(path.parent, "rev-parse", "--show-toplevel")
        if top is None:
            out[str(path)] = "outside a git repository"
            continue
        rel = str(path.relative_to(Path(top)))
        if _git_in(Path(top), "ls-files", "--error-unmatch", rel) is None:
            out[rel] = "untracked"
        elif _git_in(Path(top), "diff", "--quiet", "HEAD", "--", rel) is None:
            out[rel] = "tracked, modified"
        else:
            out[rel] = "tracked, unchanged"
    return out


def _git_in(cwd: Path, *args: str) -> str | None:
    try:
        out = subprocess.run(["git", *args], capture_output=True, text=True, check=True, cwd=cwd)
    except (OSError, subprocess.CalledProcessError):
        return None
    return out.stdout.strip()


# -- building the matched simulations ----------------------------------------------------------
def _set_dotted(data: dict, key: str, value: Any, file: Path) -> None:
    sec, _, name = key.partition(".")
    if not name or sec not in data or not isinstance(data[sec], dict):
        raise ConfigError(file, f"set {key!r}", value, "a dotted key section.key of the simulation configuration")
    data[sec][name] = value


def _reconstructed_inputs(exp: Experiment, datasets: dict[str, Dataset], data: dict, vessel_speed: float) -> None:
    spec = exp.inputs or {}
    if spec.get("kind") != "reconstructed-cosine":
        raise ConfigError(exp.path, "[inputs] kind", spec.get("kind"), '"reconstructed-cosine"')
    ds = datasets[spec["dataset"]]
    lo, hi = ds.fact(spec["low"]), ds.fact(spec["high"])
    f = float(spec["frequency_hz"])
    half = 0.5 * (hi - lo)
    data["inlet"] = {"kind": "fourier", "frequency_hz": f, "mean_pa": half, "cos_pa": [-half], "sin_pa": [0.0]}
    outlet = spec.get("outlet", "same")
    if outlet in ("delayed", "delayed-from-rest"):
        tau = data["vessel"]["length_m"] / vessel_speed
        if outlet == "delayed":  # the periodic shift: P(t − τ) for all t
            w = 2 * math.pi * f
            data["outlet"] = {
                "kind": "fourier",
                "frequency_hz": f,
                "mean_pa": half,
                "cos_pa": [-half * math.cos(w * tau)],
                "sin_pa": [-half * math.sin(w * tau)],
            }
        else:  # the wave reaches the outlet at t = τ: zero before, no jump from rest
            data["outlet"] = {**copy.deepcopy(data["inlet"]), "delay_s": tau}
    else:
        data["outlet"] = copy.deepcopy(data["inlet"])


def calibrate(exp: Experiment, datasets: dict[str, Dataset]) -> dict[str, Any]:
    """Run the experiment's calibration; returns parameter values (SI) and the details."""
    spec = exp.calibration
    if not spec:
        return {}
    if spec.get("method") == "pressure-diameter-series":
        return _series_calibration(exp, datasets, spec)
    if spec.get("method") != "two-point-diameter":
        raise ConfigError(
            exp.path, "[calibration] method", spec.get("method"), '"two-point-diameter" or "pressure-diameter-series"'
        )
    ds = datasets[spec["dataset"]]
    d_lo, d_hi = ds.fact("diameter_at_reference_pressure"), ds.fact("diameter_at_peak_systolic_pressure")
    p_lo, p_hi = ds.fact("reference_pressure"), ds.fact("peak_systolic_pressure")
    if not (d_hi > d_lo and p_hi > p_lo):  # two readings on one rising line, or no modulus at all
        raise ConfigError(
            exp.path,
            f"[calibration] dataset {ds.name}: diameter_at_peak_systolic_pressure",
            f"{d_hi:g} m at {p_hi:g} Pa against {d_lo:g} m at {p_lo:g} Pa",
            "a larger diameter at a higher pressure than the reference reading (two-point calibration)",
        )
    h, R = ds.fact("wall_thickness"), ds.fact("radius")
    reading = float(spec.get("reading_resolution_m", 1e-4))
    # the convention of Table 4.1: R = 0.011 m, sigma = 0.5, p_ref = 0, bending factor kept;
    # the pressure difference is measured from the reference (84 mmHg) state. E is fitted
    # with the law the calibrated simulations run; the paper's calculation (the linear law of
    # (4.17)) is kept beside it for the comparison with its printed E
    law = _calibrated_wall_law(exp)
    e, sig = two_point_modulus(d_lo, p_lo, d_hi, p_hi, h, 0.5, R, 0.0, True, reading, law)
    e_lin, sig_lin = two_point_modulus(d_lo, p_lo, d_hi, p_hi, h, 0.5, R, 0.0, True, reading, "linear")
    conv = modulus_conventions(d_lo, p_lo, d_hi, p_hi, h, R, p_lo)
    paper = ds.fact("young_modulus")
    closest = min(conv, key=lambda c: abs(c["young_modulus_pa"] - paper))
    # residual of the two-point least squares is zero (two points, one line through them)
    return {
        "vessel.young_modulus_pa": e,
        "vessel.young_modulus_pa.unit": "Pa",
        "vessel.young_modulus_pa.sigma": sig,
        "residual_pa": 0.0,
        "linear_law_young_modulus_pa": e_lin,
        "linear_law_young_modulus_pa.unit": "Pa",
        "linear_law_young_modulus_sigma_pa": sig_lin,
        "wall_law": law,
        "method": (
            "E from two diameter readings by the wall law the simulations run, "
            + (
                "p (1 + eta/R) = C0(E) eta (the dynamic condition (3.10), expanded by the delta-correction)"
                if law == "deformed"
                else "p - p_ref = C0(E) eta ((4.17) with C_V = 0)"
            )
            + "; R = 0.011 m (Table 4.1), sigma = 0.5, no prestress term, bending factor kept"
        ),
        "paper_value_pa": paper,
        "closest_convention": closest,
        "conventions": conv,
    }


_SERIES_CAL_KEYS = {"method", "dataset", "file", "diameter", "pressure", "fit_viscosity"}


def _series_calibration(exp: Experiment, datasets: dict[str, Dataset], spec: dict) -> dict[str, Any]:
    """E (and hC_v/R with ``fit_viscosity``, default true) fitted by least squares to a
    measured pressure–diameter series (:func:`pipeline.calibration.fit_wall`) by the wall law
    the calibrated simulations run: (p − p_ref)(1 + η/R) = C0(E) η + D0 ∂η/∂t with the
    deformed law, without the factor with the linear one; the prestress term p_ref/R η of
    C0 as the simulations have it. R, h, σ and p_ref are the calibrated simulation's; the
    series (uniform sampling, whole periods) is put on its datum. Uncertainties: the least
    squares' standard errors."""
    for k in spec:
        if k not in _SERIES_CAL_KEYS:
            raise ConfigError(exp.path, f"[calibration] {k}", spec[k], f"one of the keys {sorted(_SERIES_CAL_KEYS)}")
    name, file = spec.get("dataset"), spec.get("file")
    if name not in datasets:
        raise ConfigError(
            exp.path, "[calibration] dataset", name, f"one of this experiment's datasets {sorted(datasets)}"
        )
    ds = datasets[name]
    if file not in ds.series:
        raise ConfigError(exp.path, "[calibration] file", file, f"a series file of {name} ({sorted(ds.series)})")
    d_col, p_col = spec.get("diameter", "diameter_mid_m"), spec.get("pressure", "pressure_mid_pa")
    data = ds.series[file]
    for key, col, unit in (("diameter", d_col, "m"), ("pressure", p_col, "Pa")):
        if col not in data or ds.series_units.get(file, {}).get(col) != unit:
            raise ConfigError(exp.path, f"[calibration] {key}", col, f"a column of {file} in {unit}")
    sims = [s for s in exp.simulations if s.calibrated]
    if not sims:
        raise ConfigError(exp.path, "[[simulations]] calibrated", MISSING, "a simulation that takes the fitted E")
    cfg = build_configs(dataclasses.replace(exp, simulations=(sims[0],), inputs=exp.inputs), datasets, {})
    one = cfg[sims[0].label]
    if isinstance(one, NetworkConfig):
        raise ConfigError(exp.path, "[[simulations]] calibrated", sims[0].label, "a single-vessel simulation")
    vessel = one.problem.vessel
    law = _calibrated_wall_law(exp)
    t = data["time_s"].to_numpy(dtype=float)
    steps = np.diff(t)
    if steps.max() - steps.min() > 1e-6 * steps.mean():
        raise ConfigError(ds.name, f"{file} time_s", "non-uniform", "a uniformly sampled series (the fit wraps dD/dt)")
    datum = ds.series_datums.get(file, {}).get(p_col)
    if datum == "difference":
        raise ConfigError(ds.name, f"{file} {p_col} datum", datum, '"gauge" or "reference" (a pressure level)')
    p = data[p_col].to_numpy(dtype=float) - (vessel.reference_pressure_pa if datum == "gauge" else 0.0)
    fit_visc = bool(spec.get("fit_viscosity", True))
    fit = fit_wall(
        t,
        data[d_col].to_numpy(dtype=float),
        p,
        vessel.radius_m,
        vessel.wall_thickness_m,
        vessel.poisson_ratio,
        vessel.reference_pressure_pa if vessel.prestress_term else 0.0,
        fit_visc,
        law == "deformed",
    )
    out: dict[str, Any] = {
        "vessel.young_modulus_pa": fit.young_modulus_pa,
        "vessel.young_modulus_pa.unit": "Pa",
        "vessel.young_modulus_pa.sigma": fit.young_modulus_sigma_pa,
        "residual_pa": fit.residual_rms_pa,
        "wall_law": law,
        "method": (
            f"E{' and hC_v/R' if fit_visc else ''} by least squares on {file} of {ds.name} ({len(t)} samples), "
            + ("(p - p_ref)(1 + eta/R)" if law == "deformed" else "p - p_ref")
            + " = C0(E) eta + D0 d(eta)/dt, the wall law the calibrated simulations run"
            + (
                f"; gauge pressures less reference_pressure_pa = {vessel.reference_pressure_pa:.6g} Pa"
                if datum == "gauge"
                else ""
            )
        ),
    }
    if fit_visc:
        out["vessel.wall_viscosity_pa_s"] = fit.viscous_modulus_pa_s
        out["vessel.wall_viscosity_pa_s.unit"] = "Pa*s"
        out["vessel.wall_viscosity_pa_s.sigma"] = fit.viscous_modulus_sigma_pa_s
    return out


def _calibrated_wall_law(exp: Experiment) -> str:
    """The static wall law the calibrated simulations run: "deformed" when they solve the
    dynamic condition (3.10) beyond the zeroth order (the free-boundary formulation, or the
    δ-correction, with ``pressure_law = "deformed"``), "linear" otherwise (the zeroth order
    alone is linear). All calibrated simulations must run the same law."""
    laws = set()
    for s in exp.simulations:
        if not s.calibrated:
            continue
        try:
            model = dict(tomllib.loads(s.config.read_text(encoding="utf-8")).get("model", {}))
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(s.config, "syntax", str(exc), "valid TOML") from None
        for key, value in s.overrides.items():
            if key.startswith("model."):
                model[key[len("model.") :]] = value
        formulation = model.get("formulation", "expansion")
        corr = model.get("corrections", list(default_corrections(formulation)))
        beyond_zeroth = formulation == "free-boundary" or "delta" in corr
        laws.add("deformed" if beyond_zeroth and model.get("pressure_law", "deformed") == "deformed" else "linear")
    if len(laws) > 1:
        raise ConfigError(
            exp.path, "[[simulations]] calibrated", sorted(laws), "calibrated simulations that run one wall law"
        )
    return laws.pop() if laws else "linear"


def build_configs(
    exp: Experiment, datasets: dict[str, Dataset], calibration: dict[str, Any]
) -> dict[str, SimulationConfig | NetworkConfig]:
    """The resolved simulation configuration of every simulation of the experiment."""
    out: dict[str, SimulationConfig | NetworkConfig] = {}
    for s in exp.simulations:
        try:
            data = tomllib.loads(s.config.read_text(encoding="utf-8"))
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(s.config, "syntax", str(exc), "valid TOML") from None
        if s.calibrated:
            for key, value in calibration.items():
                if key.count(".") == 1 and isinstance(value, float):
                    _set_dotted(data, key, value, exp.path)
        # explicit overrides come last: they win over the calibration (a sweep over E of a
        # calibrated experiment varies E)
        for key, value in s.overrides.items():
            _set_dotted(data, key, value, exp.path)
        if exp.inputs:
            # the transit time uses the wave speed of this very vessel (after overrides)
            probe = config_from_dict({**data, "numerics": {"duration_s": 1.0}}, s.config.parent, s.config).problem
            _reconstructed_inputs(exp, datasets, data, wave_speed_m_s(probe.vessel, probe.fluid))
        if is_network(data):
            out[s.label] = network_config_from_dict(data, s.config.parent, s.config)
        else:
            out[s.label] = config_from_dict(data, s.config.parent, s.config)
    return out


# -- comparing ------------------------------------------------------------------------------------
def _reference(exp: Experiment, m: MetricSpec, datasets: dict[str, Dataset], ctx: Context) -> dict[str, Any] | None:
    ref = m.reference
    if ref is None:
        return None
    if "dataset" in ref:
        ds = datasets[ref["dataset"]]
        rows = ds.facts[ds.facts["quantity"] == ref["quantity"]]
        if rows.empty:
            raise ConfigError(
                exp.path, f"[[metrics]] {m.id} reference.quantity", ref["quantity"], f"a quantity of {ds.name}"
            )
        row = rows.iloc[0]
        out = {
            "value": float(row["value"]),
            "unit": row["unit"],
            "uncertainty": None if math.isnan(row["uncertainty"]) else float(row["uncertainty"]),
            "kind": row["kind"],
            "source": f"{ds.name}: {row['quantity']} ({row['source']})",
        }
        if row.get("datum"):
            out["datum"] = str(row["datum"])
        return out
    if "computed" in ref:
        value, unit = EXTRACTORS[ref["computed"]](ctx, **ref.get("args", {}))
        return {"value": value, "unit": unit, "uncertainty": None, "kind": "exact", "source": ref["source"]}
    value, unit = float(ref["value"]), str(ref["unit"])
    if unit in UNITS:  # converted at the edge; a compound SI unit ("Pa*m") stays as written
        value, unit = to_si(value, unit)
    out = {
        "value": value,
        "unit": unit,
        "uncertainty": None,
        "kind": ref.get("kind", "reported"),
        "source": ref["source"],
    }
    if unit != ref["unit"]:
        out["as_given"] = f"{ref['value']} {ref['unit']}"
    if ref.get("datum"):
        out["datum"] = str(ref["datum"])
    return out


def _first_author(citation: str) -> str:
    """ "Boileau et al. 2015" from a citation that starts "Boileau E, Nithiarasu P, ... 2015"."""
    who = re.match(r"([A-Z][\w'-]+)\s+[A-Z]{1,3}\b", citation)
    year = re.search(r"\b(19|20)\d\d\b", citation)
    if who is None:
        return citation[:60]
    return f"{who.group(1)} et al." + (f" {year.group(0)}" if year else "")


def _compared_with(m: MetricSpec, datasets: dict[str, Dataset]) -> dict[str, Any] | None:
    """The dataset series a metric compares with (its ``dataset`` and ``file`` arguments):
    who computed or measured it, and its kind — what the report names as the reference."""
    ds = datasets.get(str(m.args.get("dataset", "")))
    file = m.args.get("file")
    if ds is None or not isinstance(file, str) or file not in ds.series:
        return None
    kinds = sorted(set(ds.series_kinds.get(file, {}).values()) - {"row"})
    models = sorted(set(ds.series_models.get(file, {}).values()))
    return {
        "dataset": ds.name,
        "file": file,
        "kind": ", ".join(kinds),
        "model": "; ".join(models) or None,
        "by": _first_author(ds.citation),
        "candidate_file": m.args.get("candidate_file"),
    }


def _value_datum(m: MetricSpec) -> str | None:
    """The datum of a metric's value when it is a simulated pressure: a level relative to
    ``reference_pressure_pa`` (the largest or smallest of a pressure probe), a difference
    (its range); None for anything else."""
    column = str(m.args.get("column", ""))
    if unit_of_column(column) != "Pa":
        return None
    return {"probe_max": "reference", "probe_min": "reference", "probe_range": "difference"}.get(m.extract)


def _candidate(m: MetricSpec) -> str:
    """The label of the result a metric reads: its simulation, or a site of a network
    (``"<simulation>/<vessel>"``, ``"<simulation>/<vessel>@<site>"``: :mod:`pipeline.sites`)."""
    assert m.simulation is not None
    if "vessel" not in m.args:
        return m.simulation
    site = m.args.get("site", "mid")
    return f"{m.simulation}/{m.args['vessel']}" + ("" if site == "mid" else f"@{site}")


def _on_value_datum(exp: Experiment, m: MetricSpec, ref: dict | None, ctx: Context) -> dict | None:
    """The reference put on the datum of the metric's value (a gauge pressure compared with a
    simulated one loses the simulation's ``reference_pressure_pa``); a pressure the two sides
    do not share a datum for is refused."""
    if ref is None or ref.get("kind") == "exact" or ref["unit"] != "Pa":
        return ref
    value_datum, ref_datum = _value_datum(m), ref.get("datum", "")
    if value_datum is None and not ref_datum:
        return ref  # a modulus or a stress, not a pressure level
    if value_datum == ref_datum:
        return ref
    if value_datum == "reference" and ref_datum == "gauge" and m.simulation is not None:
        res = resolve(ctx.results, _candidate(m))
        # a network's vessels share its reference pressure (the root's, for a metric on the whole)
        p_ref = (res.problem.root.vessel if hasattr(res, "vessels") else res.problem.vessel).reference_pressure_pa
        ctx.notes.append(
            f"the reference is a gauge pressure: {ref['value']:.6g} Pa - reference_pressure_pa {p_ref:.6g} Pa "
            "is compared with the simulated pressure"
        )
        return {**ref, "value": ref["value"] - p_ref, "datum": "reference", "as_given_pa": ref["value"]}
    raise ConfigError(
        exp.path,
        f"[[metrics]] {m.id} reference",
        f"{ref['source']} ({ref_datum or 'no datum'})",
        f"a pressure on the datum of {m.extract}'s value ({value_datum or 'not a pressure level'}): "
        'declare the reference\'s datum ("gauge", "reference" or "difference")',
    )


def threshold_in_si(exp: Experiment, m: MetricSpec, unit: str) -> Any:
    """The metric's threshold in the SI unit of its value (``threshold_unit`` may be any unit
    of the table of the same dimension: "mmHg" for a pressure in Pa, "%" for a relative
    error); a unit of another dimension is one line."""
    thr, tu = m.threshold, m.threshold_unit
    target = "-" if m.compare in ("relative_error", "ratio_within") else unit
    if tu == target:
        return thr
    if tu not in UNITS or UNITS[tu][1] != target:
        same = units_of_dimension(target) or [target]
        raise ConfigError(
            exp.path,
            f"[[metrics]] {m.id} threshold_unit",
            tu,
            f"a unit of the value's dimension ({', '.join(same)})"
            + (" for a relative comparison" if target == "-" else f"; the value is in {unit}"),
        )
    factor = UNITS[tu][0]
    return [factor * float(x) for x in thr] if isinstance(thr, list) else factor * float(thr)


def _si_threshold_unit(m: MetricSpec, unit: str) -> str:
    return "-" if m.compare in ("relative_error", "ratio_within") else unit


def _judge(
    exp: Experiment, m: MetricSpec, value: float, unit: str, ref: dict | None
) -> tuple[float | None, bool | None]:
    if m.compare == "none":
        return None, None
    thr = threshold_in_si(exp, m, unit)
    if m.compare in ("relative_error", "absolute_error", "ratio_within") and ref is None:
        raise ConfigError(exp.path, f"[[metrics]] {m.id} reference", None, "a reference to compare with")
    if ref is not None and m.compare in ("relative_error", "absolute_error", "ratio_within") and ref["unit"] != unit:
        raise ConfigError(exp.path, f"[[metrics]] {m.id} reference", ref["unit"], f"a reference in {unit}")
    r = float(ref["value"]) if ref is not None else math.nan
    if m.compare == "relative_error":
        score = abs(value - r) / abs(r)
        return score, score <= float(thr)
    if m.compare == "absolute_error":
        score = abs(value - r)
        return score, score <= float(thr)
    if m.compare == "ratio_within":
        score = value / r
        return score, float(thr[0]) <= score <= float(thr[1])
    if m.compare == "within":
        return value, float(thr[0]) <= value <= float(thr[1])
    if m.compare == "less_than":
        return value, value <= float(thr)
    return value, value >= float(thr)


def _config_values(configs: dict[str, SimulationConfig | NetworkConfig]) -> list[float]:
    """Every number of the experiment's resolved configurations (its inputs)."""
    out: list[float] = []

    def walk(x):
        if isinstance(x, bool):
            return
        if isinstance(x, (int, float)):
            out.append(float(x))
        elif isinstance(x, dict):
            for v in x.values():
                walk(v)
        elif isinstance(x, (list, tuple)):
            for v in x:
                walk(v)

    for cfg in configs.values():
        walk(_sections(cfg))
    return out


def _input_reference(m: MetricSpec, ref: dict | None, inputs: list[float]) -> str | None:
    """Why a metric's reference is one of the experiment's own inputs (None if it is not):
    a value derived from the configuration, or equal to a configuration value."""
    if m.extract == "calibrated":
        return "its value is the calibration's own result"
    if ref is None:
        return None
    if ref["kind"] == "exact":
        return f"its reference is computed from the configuration ({ref['source']})"
    v = float(ref["value"])
    if v != 0 and any(abs(x - v) <= 1e-9 * abs(v) for x in inputs):
        return f"its reference {v:g} {ref['unit']} is a value of the simulation configuration"
    return None


def compare(exp: Experiment, ctx: Context, datasets: dict[str, Dataset], configs=None) -> list[dict[str, Any]]:
    """Every metric of the experiment, with its role, reference, threshold and verdict, and
    the periodicity of every simulation's judged cycle (a verification metric each when the
    experiment states a periodic tolerance)."""
    input_kind = None
    if exp.inputs:
        input_kind = "reconstructed"
    inputs = _config_values(configs) if configs else []
    out = []
    for m in exp.metrics:
        args = dict(m.args)
        if m.simulation is not None:
            args["sim"] = _candidate(m)  # a simulation, or a site of a network
            if "vessel" in args:
                del args["vessel"]
                args.pop("site", None)
        ctx.notes.clear()
        try:
            value, unit = EXTRACTORS[m.extract](ctx, **args)
        except TypeError as exc:
            raise ConfigError(
                exp.path, f"[[metrics]] {m.id} args", m.args, f"the arguments of {m.extract} ({exc})"
            ) from None
        except KeyError as exc:
            raise ConfigError(
                exp.path, f"[[metrics]] {m.id} args", m.args, f"names that exist ({exc.args[0]!r} is not one)"
            ) from None
        except ValueError as exc:
            raise ConfigError(
                exp.path, f"[[metrics]] {m.id} args", m.args, f"arguments {m.extract} can use ({exc})"
            ) from None
        if value is None or not math.isfinite(float(value)):
            raise ConfigError(
                exp.path, f"[[metrics]] {m.id}", value, f"a finite value from {m.extract} (the simulation gave none)"
            )
        ref = _on_value_datum(exp, m, _reference(exp, m, datasets, ctx), ctx)
        why = _input_reference(m, ref, inputs)
        if why is not None and m.role != "consistency":
            raise ConfigError(
                exp.path, f"[[metrics]] {m.id} role", m.role, f'"consistency": {why}, so it cannot prove more'
            )
        score, passed = _judge(exp, m, float(value), unit, ref)
        out.append(
            {
                "id": m.id,
                "description": m.description,
                "role": m.role,
                "extract": m.extract,
                "simulation": m.simulation,
                "args": m.args,
                "value": float(value),
                "unit": unit,
                "reference": ref,
                "compare": m.compare,
                "score": score,
                "threshold": m.threshold if m.compare == "none" else threshold_in_si(exp, m, unit),
                "threshold_unit": m.threshold_unit if m.compare == "none" else _si_threshold_unit(m, unit),
                "threshold_as_given": None if m.compare == "none" else f"{m.threshold} {m.threshold_unit}",
                "threshold_reason": m.threshold_reason,
                "passed": passed,
                "known_gap": m.known_gap or None,
                "as_declared": passed is None or passed == (not m.known_gap),
                "input_derived": why,
                "depends_on_reconstructed_input": bool(m.depends_on_inputs and input_kind == "reconstructed"),
                "notes": list(ctx.notes),
                "compared_with": _compared_with(m, datasets),
            }
        )
    if exp.periodic_tolerance is not None:
        for label, res in sorted(ctx.results.items()):
            change = (res.periodicity.get("change") or {}).get("max")
            passed = change is not None and change <= exp.periodic_tolerance
            out.append(
                {
                    "id": f"periodicity_{label}",
                    "description": f"cycle-to-cycle change of the judged (last) cycle of {label} at mid-tube "
                    "(eta, p, Q, each relative to its range)",
                    "role": "verification",
                    "extract": "periodicity",
                    "simulation": label,
                    "args": {},
                    "value": math.inf if change is None else float(change),
                    "unit": "-",
                    "reference": None,
                    "compare": "less_than",
                    "score": math.inf if change is None else float(change),
                    "threshold": exp.periodic_tolerance,
                    "threshold_unit": "-",
                    "threshold_reason": "the experiment's stated periodic tolerance: metrics judge the periodic state",
                    "passed": passed,
                    "known_gap": None,
                    "as_declared": passed,
                    "input_derived": None,
                    "depends_on_reconstructed_input": False,
                }
            )
    return out


# -- the stage ------------------------------------------------------------------------------------
def _datasets(exp: Experiment, root: Path | list[Path]) -> dict[str, Dataset]:
    """The experiment's datasets, each from the first of the roots that holds it."""
    roots = [Path(r) for r in root] if isinstance(root, list) else [Path(root)]
    out = {}
    for name in exp.datasets:
        found = [r for r in roots if (r / name).exists()]
        if not found:
            raise ConfigError(
                exp.path, "[experiment] datasets", name, f"a dataset folder under {' or '.join(map(str, roots))}"
            )
        out[name] = load_dataset(name, found[0])
    return out


def run_experiment(
    exp: Experiment,
    runs_dir: Path | str,
    datasets_root: Path | list[Path] = DATASETS_DIR,
    write: bool = True,
    progress=None,
) -> ExperimentRun:
    """Load, calibrate, simulate and compare one experiment; write its folder if ``write``."""
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    datasets = _datasets(exp, datasets_root)
    calibration = calibrate(exp, datasets)
    configs = build_configs(exp, datasets, calibration)
    timings["load_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    results: dict[str, Any] = {}
    for label, cfg in configs.items():
        if isinstance(cfg, NetworkConfig):
            from .model import make_network_simulation  # the network modules, only for a network

            sim = make_network_simulation(
                cfg.problem, cfg.numerics, cfg.cells, cfg.options, cfg.periodic_solution, cfg.radial_nodes
            )
            results[label] = sim.run(progress=progress)
        else:
            results[label] = make_simulation(cfg.problem, cfg.numerics, cfg.options).run(progress=progress)
        results[label].warnings[:0] = cfg.notes
    timings["simulate_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    ctx = Context(results, calibration, datasets)
    metrics = compare(exp, ctx, datasets, configs)
    timings["compare_s"] = time.perf_counter() - t0
    used = [exp.path] + [s.config for s in exp.simulations]
    used += [
        spec.file
        for c in configs.values()
        for spec in (c.ends.values() if isinstance(c, NetworkConfig) else (c.inlet, c.outlet))
        if spec.file is not None
    ]
    used += [d.folder / f for d in datasets.values() if d.folder for f in [*d.checksums, "manifest.toml"]]
    run = ExperimentRun(
        exp, configs, results, datasets, calibration, metrics, provenance(configs, datasets, used), timings, ctx.aligned
    )
    if write:
        write_experiment(run, Path(runs_dir) / exp.name)
    return run
