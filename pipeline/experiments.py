"""Experiment definitions: which data, which matched simulation(s), which metrics.

An experiment file (``experiments/<name>.toml``)::

    [experiment]
    title = "..."
    question = "..."                    # what the comparison answers
    paper = "Section 7, Fig. 7.3"       # what it reproduces
    datasets = ["texas-heart-mock-loop"]
    periodic_tolerance = 1e-6           # the judged cycle is periodic to this (a metric per simulation)
    transient = "..."                   # instead of periodic_tolerance (one of the two): why
                                        # this experiment judges a transient, not the periodic state
    figure = "amplitude-sweep"          # optional: a report figure other than the default (FIGURES)
    notes = "..."                       # optional: what the comparison cannot show, and why

    [inputs]                            # optional: boundary pressures built from reported facts
    kind = "reconstructed-cosine"       # p - p_ref = (P_high - P_low)/2 (1 - cos 2 pi f t)
    dataset = "texas-heart-mock-loop"
    low = "reference_pressure"          # dataset quantities
    high = "peak_systolic_pressure"
    frequency_hz = 1.0                  # an assumption, stated in `recipe`
    outlet = "delayed"                  # "same"; "delayed" by the transit time L/c (a periodic
                                        # shift); "delayed-from-rest" (zero until t = L/c)
    recipe = "..."

    [calibration]                       # optional
    method = "two-point-diameter"
    dataset = "texas-heart-mock-loop"
    reading_resolution_m = 1e-4         # optional (default 1e-4): the diameters' reading, for E's sigma

    [[simulations]]                     # one or more
    label = "latex"
    config = "simulations/x.toml"       # a `pipeline simulate` configuration, relative to this file
    calibrated = true                   # take E from the calibration
    [simulations.set]                   # dotted overrides of the configuration
    "vessel.wall_viscosity_pa_s" = 0.0
    [simulations.sweep]                 # optional: one simulation per position of these lists
    "inlet.mean_pa" = [100.0, 200.0]    # (labels "latex-0", "latex-1", ...; an extractor's
                                        # ``sweep`` argument names the family by its label)

    [[metrics]]
    id = "..."
    description = "..."
    extract = "probe_max"               # see pipeline.extract.EXTRACTORS (`pipeline list --extractors`)
    simulation = "latex"                # the extractor's ``sim`` argument
    args = { column = "eta_mid_m" }     # the extractor's other arguments (only here, never top level)
    compare = "relative_error"          # see COMPARISONS
    reference = { dataset = "...", quantity = "..." }   # or { value = 1.0, unit = "m", source = "...",
                                        # kind = "reported", datum = "gauge" } (unit converted to SI),
                                        # or { computed = "exact_wall_lag", args = {...}, source = "..." }
    threshold = 0.1
    threshold_unit = "-"                # any unit of the value's dimension ("mmHg", "%", ...), converted
    threshold_reason = "..."            # why this threshold (an uncertainty, a method's tolerance)
    role = "validation"                 # what the metric proves (ROLES)
    known_gap = "..."                   # optional: the model misses this threshold, and why
    depends_on_inputs = true            # optional (default false): the value depends on the
                                        # reconstructed [inputs], and is marked so

Roles (:data:`ROLES`):

``verification``
    the solver against an exact or manufactured answer (or a property of its solution such
    as the periodicity of the judged cycle);
``consistency``
    the pipeline reproduces an input, a printed calculation, or a consequence of the model's
    own law (a recovered parameter, a lag that follows from the wall law);
``validation``
    the model against an independent observable that was not fed into it: measured, or
    computed by another model.

A metric with a ``known_gap`` is expected to fail: ``pipeline check`` and the report show it
failing, and the test suite fails only when a verdict differs from what the file declares.
"""

from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import MISSING, ConfigError, read_toml

__all__ = [
    "Experiment",
    "SimulationSpec",
    "MetricSpec",
    "load_experiment",
    "EXPERIMENTS_DIR",
    "COMPARISONS",
    "ROLES",
    "INPUT_OUTLETS",
]

EXPERIMENTS_DIR = Path(__file__).resolve().parent.parent / "experiments"
COMPARISONS = ("relative_error", "absolute_error", "within", "less_than", "greater_than", "ratio_within", "none")
ROLES = ("verification", "consistency", "validation")
INPUT_OUTLETS = ("same", "delayed", "delayed-from-rest")
_TOP = {"experiment", "inputs", "calibration", "simulations", "metrics"}
#: the most simulations an experiment runs (the expansion-regime study runs 42; each is
#: recorded and drawn in the report: beyond this a study belongs in a sweep)
MAX_SIMULATIONS = 500
_METRIC_ID = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}")
_EXP_KEYS = {"title", "question", "paper", "datasets", "notes", "periodic_tolerance", "transient", "figure"}
#: the report figures an experiment may ask for (default: chosen from its content)
FIGURES = ("amplitude-sweep",)
_INPUT_KEYS = {"kind", "dataset", "low", "high", "frequency_hz", "outlet", "recipe"}
_SIM_KEYS = {"label", "config", "calibrated", "set", "sweep"}
_METRIC_KEYS = {
    "id",
    "description",
    "extract",
    "simulation",
    "compare",
    "reference",
    "threshold",
    "threshold_unit",
    "args",
    "depends_on_inputs",
    "role",
    "threshold_reason",
    "known_gap",
}


@dataclass(frozen=True)
class SimulationSpec:
    label: str
    config: Path
    calibrated: bool = False
    overrides: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class MetricSpec:
    id: str
    description: str
    extract: str
    simulation: str | None
    compare: str
    reference: dict[str, Any] | None
    threshold: Any
    threshold_unit: str | None
    args: dict[str, Any]
    depends_on_inputs: bool
    role: str = "consistency"
    threshold_reason: str = ""
    known_gap: str = ""


@dataclass(frozen=True)
class Experiment:
    name: str
    path: Path
    title: str
    question: str
    paper: str
    datasets: tuple[str, ...]
    inputs: dict[str, Any] | None
    calibration: dict[str, Any] | None
    simulations: tuple[SimulationSpec, ...]
    metrics: tuple[MetricSpec, ...]
    notes: str = ""
    periodic_tolerance: float | None = None
    transient: str = ""
    figure: str = ""


def _check_threshold(file, where: str, comp: str, thr) -> None:
    """A comparison's threshold: a finite number (≥ 0 for an error), or an increasing pair of
    finite numbers for an interval."""

    def finite(x) -> bool:
        return not isinstance(x, bool) and isinstance(x, (int, float)) and math.isfinite(x)

    if comp in ("within", "ratio_within"):
        if not (isinstance(thr, list) and len(thr) == 2 and all(finite(x) for x in thr) and thr[0] < thr[1]):
            raise ConfigError(
                file,
                f"{where} threshold",
                thr,
                f"an interval [low, high] of finite numbers, low < high, for compare = {comp!r}",
            )
        return
    if not finite(thr):
        raise ConfigError(file, f"{where} threshold", thr, f"a finite number for compare = {comp!r}")
    if comp in ("relative_error", "absolute_error") and thr < 0:
        raise ConfigError(file, f"{where} threshold", thr, "an error bound >= 0")


def _keys(file, where, table, allowed):
    for k in table:
        if k not in allowed:
            raise ConfigError(file, f"{where} {k}", table[k], f"one of {sorted(allowed)}")


def load_experiment(path: str | Path, known_extractors=None, known_datasets=None) -> Experiment:
    """Read and check an experiment file; raise :class:`ConfigError` naming file and field."""
    p = Path(path)
    data = read_toml(p, "an experiment TOML file")
    _keys(p, "", data, _TOP)
    head = data.get("experiment", MISSING)
    if not isinstance(head, dict):
        raise ConfigError(p, "[experiment]", head, "a table with title, question, paper, datasets")
    _keys(p, "[experiment]", head, _EXP_KEYS)
    for key in ("title", "question", "paper"):
        if not isinstance(head.get(key), str):
            raise ConfigError(p, f"[experiment] {key}", head.get(key, MISSING), "a string")
    datasets = head.get("datasets", [])
    if not isinstance(datasets, list):
        raise ConfigError(p, "[experiment] datasets", datasets, "a list of dataset names")
    if known_datasets is not None:
        for d in datasets:
            if d not in known_datasets:
                raise ConfigError(p, "[experiment] datasets", d, f"one of the datasets {sorted(known_datasets)}")
    tol = head.get("periodic_tolerance")
    transient = head.get("transient", "")
    if tol is not None and (isinstance(tol, bool) or not isinstance(tol, (int, float)) or not 0 < tol < 1):
        raise ConfigError(p, "[experiment] periodic_tolerance", tol, "a relative cycle-to-cycle change in (0, 1)")
    if not isinstance(transient, str):
        raise ConfigError(p, "[experiment] transient", transient, "a string: why a transient is judged")
    if (tol is None) == (not transient):
        raise ConfigError(
            p,
            "[experiment] periodic_tolerance",
            tol if tol is not None else MISSING,
            'either periodic_tolerance (the judged cycle is periodic to it) or transient = "why not", not both',
        )
    figure = head.get("figure", "")
    if figure and figure not in FIGURES:
        raise ConfigError(
            p, "[experiment] figure", figure, f"one of {list(FIGURES)} (or no key: chosen from the content)"
        )
    inputs = data.get("inputs")
    if inputs is not None:
        if not isinstance(inputs, dict):
            raise ConfigError(p, "[inputs]", inputs, "a table")
        _keys(p, "[inputs]", inputs, _INPUT_KEYS)
        if inputs.get("outlet", "same") not in INPUT_OUTLETS:
            raise ConfigError(p, "[inputs] outlet", inputs.get("outlet"), f"one of {list(INPUT_OUTLETS)}")
    sims = []
    entries = data.get("simulations", [])
    if not isinstance(entries, list):
        raise ConfigError(p, "[[simulations]]", entries, "an array of tables [[simulations]]")
    for n, s in enumerate(entries):
        where = f"[[simulations]] #{n + 1}"
        if not isinstance(s, dict):
            raise ConfigError(p, where, s, "a table with label and config")
        _keys(p, where, s, _SIM_KEYS)
        if not isinstance(s.get("set", {}), dict):
            raise ConfigError(p, f"{where} set", s["set"], "a table of dotted keys and values")
        if not isinstance(s.get("calibrated", False), bool):
            raise ConfigError(p, f"{where} calibrated", s["calibrated"], "true or false")
        if not isinstance(s.get("label"), str) or not isinstance(s.get("config"), str):
            raise ConfigError(p, f"{where} label/config", s.get("label", MISSING), "a label and a config file")
        cfg = (p.parent / s["config"]).resolve()
        if not cfg.exists():
            raise ConfigError(p, f"{where} config", s["config"], "an existing simulation configuration")
        base = dict(s.get("set", {}))
        sweep = s.get("sweep")
        if sweep is None:
            sims.append(SimulationSpec(s["label"], cfg, bool(s.get("calibrated", False)), base))
            continue
        lengths = {len(v) for v in sweep.values() if isinstance(v, list)} if isinstance(sweep, dict) else set()
        if (
            not isinstance(sweep, dict)
            or not sweep
            or len(lengths) != 1
            or any(not isinstance(v, list) for v in sweep.values())
        ):
            raise ConfigError(
                p, f"{where} sweep", sweep, "a table of dotted keys, each a list of values of one common length"
            )
        for i in range(lengths.pop()):
            values = {key: vals[i] for key, vals in sweep.items()}
            sims.append(SimulationSpec(f"{s['label']}-{i}", cfg, bool(s.get("calibrated", False)), {**base, **values}))
    if not sims:
        raise ConfigError(p, "[[simulations]]", MISSING, "at least one simulation")
    if len(sims) > MAX_SIMULATIONS:
        raise ConfigError(
            p,
            "[[simulations]]",
            f"{len(sims)} simulations",
            f"at most {MAX_SIMULATIONS} (each is recorded and drawn; a larger study is a `pipeline sweep`)",
        )
    labels = {s.label for s in sims}
    if len(labels) != len(sims):
        dup = next(s.label for s in sims if [x.label for x in sims].count(s.label) > 1)
        raise ConfigError(p, "[[simulations]] label", dup, "a label used by one simulation only")
    metrics: list[MetricSpec] = []
    specs = data.get("metrics", [])
    if not isinstance(specs, list):
        raise ConfigError(p, "[[metrics]]", specs, "an array of tables [[metrics]]")
    for n, m in enumerate(specs):
        where = f"[[metrics]] #{n + 1}"
        if not isinstance(m, dict):
            raise ConfigError(p, where, m, "a table with id, extract, compare and role")
        _keys(p, where, m, _METRIC_KEYS)
        mid = m.get("id")
        if not isinstance(mid, str) or not _METRIC_ID.fullmatch(mid):
            raise ConfigError(
                p,
                f"{where} id",
                mid if mid is not None else MISSING,
                "a metric id of letters, digits, '_', '-' or '.' (it names recording entities and files)",
            )
        where = f"[[metrics]] {mid}"
        if any(x.id == mid for x in metrics):
            raise ConfigError(p, f"{where} id", mid, "an id used by one metric only")
        ext = m.get("extract", MISSING)
        if known_extractors is not None and ext not in known_extractors:
            raise ConfigError(p, f"{where} extract", ext, f"one of {sorted(known_extractors)}")
        comp = m.get("compare", MISSING)
        if comp not in COMPARISONS:
            raise ConfigError(p, f"{where} compare", comp, f"one of {list(COMPARISONS)}")
        role = m.get("role", MISSING)
        if role not in ROLES:
            raise ConfigError(p, f"{where} role", role, f"what the metric proves: one of {list(ROLES)}")
        for key in ("threshold_reason", "known_gap"):
            if not isinstance(m.get(key, ""), str):
                raise ConfigError(p, f"{where} {key}", m[key], "a string")
        if comp != "none" and not m.get("threshold_reason"):
            raise ConfigError(
                p, f"{where} threshold_reason", MISSING, "why the threshold is what it is (an uncertainty, a tolerance)"
            )
        if comp == "none" and m.get("known_gap"):
            raise ConfigError(p, f"{where} known_gap", m["known_gap"], "a judged metric (compare is none)")
        sim = m.get("simulation")
        if sim is not None and sim not in labels:
            raise ConfigError(p, f"{where} simulation", sim, f"one of the simulation labels {sorted(labels)}")
        if comp != "none":
            if "threshold" not in m:
                raise ConfigError(p, f"{where} threshold", MISSING, "a threshold")
            _check_threshold(p, where, comp, m["threshold"])
            if not isinstance(m.get("threshold_unit"), str):
                raise ConfigError(
                    p, f"{where} threshold_unit", m.get("threshold_unit", MISSING), "the threshold's unit"
                )
        ref = m.get("reference")
        if ref is not None and not isinstance(ref, dict):
            raise ConfigError(
                p,
                f"{where} reference",
                ref,
                "a table: {dataset, quantity}, {computed, source} or {value, unit, source}",
            )
        if isinstance(ref, dict) and "value" in ref:
            v = ref["value"]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(p, f"{where} reference.value", v, "a finite number")
            if comp in ("relative_error", "ratio_within") and v == 0:
                raise ConfigError(p, f"{where} reference.value", v, f"a non-zero reference for compare = {comp!r}")
        if not isinstance(m.get("args", {}), dict):
            raise ConfigError(p, f"{where} args", m["args"], "a table of the extractor's arguments")
        if ref is not None:
            if "dataset" in ref:
                if ref["dataset"] not in datasets:
                    raise ConfigError(
                        p, f"{where} reference.dataset", ref["dataset"], f"one of this experiment's datasets {datasets}"
                    )
                if "quantity" not in ref:
                    raise ConfigError(p, f"{where} reference.quantity", MISSING, "a quantity of the dataset")
            elif "computed" in ref:
                if known_extractors is not None and ref["computed"] not in known_extractors:
                    raise ConfigError(
                        p, f"{where} reference.computed", ref["computed"], f"one of {sorted(known_extractors)}"
                    )
                if "source" not in ref:
                    raise ConfigError(
                        p, f"{where} reference.source", MISSING, "where the computed reference comes from"
                    )
            elif not {"value", "unit", "source"} <= set(ref):
                raise ConfigError(
                    p, f"{where} reference", ref, "{dataset, quantity}, {computed, source} or {value, unit, source}"
                )
        metrics.append(
            MetricSpec(
                mid,
                str(m.get("description", "")),
                ext,
                sim,
                comp,
                copy.deepcopy(ref),
                m.get("threshold"),
                m.get("threshold_unit"),
                dict(m.get("args", {})),
                bool(m.get("depends_on_inputs", False)),
                role,
                str(m.get("threshold_reason", "")),
                str(m.get("known_gap", "")),
            )
        )
    if not metrics:
        raise ConfigError(p, "[[metrics]]", MISSING, "at least one metric")
    return Experiment(
        name=p.stem,
        path=p,
        title=head["title"],
        question=head["question"],
        paper=head["paper"],
        datasets=tuple(datasets),
        inputs=inputs,
        calibration=data.get("calibration"),
        simulations=tuple(sims),
        metrics=tuple(metrics),
        notes=str(head.get("notes", "")),
        periodic_tolerance=None if tol is None else float(tol),
        transient=transient,
        figure=figure,
    )
