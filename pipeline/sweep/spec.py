"""The sweep file and its points.

::

    [sweep]
    base = "../experiments/texas-heart-latex-tube.toml"  # an experiment or a simulation configuration
    metrics = ["max_displacement_mid"]                    # optional: a subset to collect
    stepped = false                                       # optional: see below
    [sweep.grid]                                          # full factorial, dotted keys
    "vessel.young_modulus_pa" = [0.8e6, 1.0e6, 1.2e6]
    # or
    [sweep.sample]
    method = "sobol"            # or "latin-hypercube"
    n = 64
    seed = 1
    [sweep.sample.ranges]
    "vessel.young_modulus_pa" = [0.8e6, 1.2e6]

A dotted key names a section and a key of the base simulation configuration (for an
experiment, of every one of its simulations). Every value is checked against the
parameter's domain when the sweep is loaded.

A simulation base started on its periodic state (``start = "periodic"``) gives its metrics
from the periodic orbit without time steps (:mod:`pipeline.model.orbit`): the numbers of
``pipeline simulate`` to round-off. ``stepped = true`` steps every point as ``pipeline
simulate`` does (the same numbers exactly, at the cost of the steps).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from ..config import config_from_dict
from ..errors import MISSING, ConfigError, read_toml
from ..model import Fluid, ParameterError, Vessel

__all__ = ["SweepSpec", "load_sweep", "point_key", "MAX_POINTS"]

#: swept keys that are counts (a point holds floats)
INTEGER_KEYS = ("numerics.axial_elements", "numerics.radial_nodes")
#: the most points a sweep may hold (each is a simulation)
MAX_POINTS = 100_000


@dataclass(frozen=True)
class SweepSpec:
    """A loaded sweep: its base, the varied keys and the points (list of {key: value})."""

    path: Path
    base: Path
    base_kind: str  # "experiment" or "simulation"
    keys: tuple[str, ...]
    points: tuple[dict[str, float], ...]
    method: str  # "grid", "sobol", "latin-hypercube"
    ranges: dict[str, tuple[float, float]]
    metrics: tuple[str, ...] | None
    fingerprint: str
    stepped: bool = False


def point_key(point: dict[str, float]) -> str:
    """A stable name for a point (hash of its sorted values)."""
    text = json.dumps({k: float(v) for k, v in sorted(point.items())}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _base_configs(base: Path) -> tuple[str, list[tuple[Path, dict]]]:
    data = read_toml(base, "an experiment or simulation TOML file")
    if "experiment" in data:
        out = []
        for n, s in enumerate(data.get("simulations", [])):
            if not isinstance(s, dict) or not isinstance(s.get("config"), str):
                raise ConfigError(base, f"[[simulations]] #{n + 1} config", MISSING, "a simulation configuration file")
            cfg = (base.parent / s["config"]).resolve()
            d = read_toml(cfg, "a simulation configuration (TOML)")
            for k, v in s.get("set", {}).items():
                sec, _, name = k.partition(".")
                d.setdefault(sec, {})[name] = v
            out.append((cfg, d))
        if not out:
            raise ConfigError(base, "[[simulations]]", MISSING, "at least one simulation")
        return "experiment", out
    return "simulation", [(base, data)]


def _experiment_metric_ids(base: Path) -> set[str]:
    data = read_toml(base, "an experiment TOML file")
    return {m["id"] for m in data.get("metrics", []) if isinstance(m, dict) and isinstance(m.get("id"), str)}


def _simulation_metric_names(base: Path, base_cfgs) -> set[str]:
    """The metrics a simulation base gives: each probe column's min, max and mean over the
    last period (:func:`pipeline.sweep.tasks._simulation_metrics`)."""
    from ..model import make_simulation
    from ..model.observe import probe_columns

    cfg_path, data = base_cfgs[0]
    cfg = config_from_dict(data, cfg_path.parent, cfg_path)
    sim = make_simulation(cfg.problem, cfg.numerics, cfg.options)
    return {f"{c}.{stat}" for c in probe_columns(sim) if c != "time_s" for stat in ("min", "max", "mean")}


def _check_point(file: Path, base_cfgs, point: dict[str, float]) -> None:
    for cfg_path, data in base_cfgs:
        d = {k: dict(v) if isinstance(v, dict) else v for k, v in data.items()}
        for key, value in point.items():
            sec, _, name = key.partition(".")
            if key in INTEGER_KEYS and float(value).is_integer():
                value = int(value)  # points hold floats; these keys are counts
            d.setdefault(sec, {})[name] = value  # an optional section may be absent
        try:
            config_from_dict(d, cfg_path.parent, cfg_path)
        except ConfigError as exc:
            # a point is checked against the same rules as `pipeline simulate`: every error
            # stops the sweep before anything runs (named by the swept key when it is one)
            if exc.field.startswith("[") and key_of(exc.field) in point:
                raise ConfigError(file, f"[sweep] {key_of(exc.field)}", exc.value, exc.expected) from None
            raise ConfigError(
                file, f"[sweep] point {point}", f"{exc.field} = {exc.value!r}", f"{exc.expected} ({exc.file})"
            ) from None
        except ParameterError as exc:  # pragma: no cover - config_from_dict wraps these
            raise ConfigError(file, f"[sweep] {exc.name}", exc.value, exc.expected) from None


def key_of(field: str) -> str:
    """'[vessel] radius_m' -> 'vessel.radius_m'."""
    sec, _, name = field.partition("] ")
    return f"{sec.strip('[')}.{name}"


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and check a sweep file; raise :class:`ConfigError` (exit 2) on bad input."""
    p = Path(path)
    data = read_toml(p, "a sweep TOML file")
    sw = data.get("sweep")
    if not isinstance(sw, dict):
        raise ConfigError(p, "[sweep]", MISSING, "a [sweep] table")
    for section in data:
        if section != "sweep":
            raise ConfigError(p, f"[{section}]", "unknown section", "only a [sweep] table (and its sub-tables)")
    for k in sw:
        if k not in ("base", "grid", "sample", "metrics", "stepped"):
            raise ConfigError(p, f"[sweep] {k}", sw[k], "one of base, grid, sample, metrics, stepped")
    stepped = sw.get("stepped", False)
    if not isinstance(stepped, bool):
        raise ConfigError(p, "[sweep] stepped", stepped, "true or false")
    if not isinstance(sw.get("base"), str):
        raise ConfigError(p, "[sweep] base", sw.get("base", MISSING), "an experiment or simulation file")
    base = (p.parent / sw["base"]).resolve()
    if not base.is_file():
        raise ConfigError(p, "[sweep] base", sw["base"], "an existing file (relative to the sweep file)")
    kind, cfgs = _base_configs(base)
    if ("grid" in sw) == ("sample" in sw):
        raise ConfigError(p, "[sweep.grid] / [sweep.sample]", MISSING, "exactly one of the two")
    ranges: dict[str, tuple[float, float]] = {}
    if "grid" in sw:
        grid = sw["grid"]
        keys = tuple(grid)
        for k, vals in grid.items():
            if (
                not isinstance(vals, list)
                or not vals
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals)
            ):
                raise ConfigError(p, f"[sweep.grid] {k}", vals, "a non-empty list of numbers")
        size = math.prod(len(v) for v in grid.values())
        if size > MAX_POINTS:
            raise ConfigError(p, "[sweep.grid]", f"{size} points", f"at most {MAX_POINTS} points")
        points = [
            dict(zip(keys, (float(v) for v in combo), strict=True)) for combo in itertools.product(*grid.values())
        ]
        method = "grid"
    else:
        sm = sw["sample"]
        method = sm.get("method", MISSING)
        if method not in ("sobol", "latin-hypercube"):
            raise ConfigError(p, "[sweep.sample] method", method, '"sobol" or "latin-hypercube"')
        n, seed = sm.get("n", MISSING), sm.get("seed", MISSING)
        if isinstance(n, bool) or not isinstance(n, int) or not 2 <= n <= MAX_POINTS:
            raise ConfigError(p, "[sweep.sample] n", n, f"an integer in [2, {MAX_POINTS}]")
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ConfigError(p, "[sweep.sample] seed", seed, "an integer seed >= 0")
        rng = sm.get("ranges", {})
        if not rng:
            raise ConfigError(p, "[sweep.sample.ranges]", MISSING, "the ranges of the sampled keys")
        keys = tuple(rng)
        for k, r in rng.items():
            if not (
                isinstance(r, list) and len(r) == 2 and all(isinstance(v, (int, float)) for v in r) and r[0] < r[1]
            ):
                raise ConfigError(p, f"[sweep.sample.ranges] {k}", r, "[low, high] with low < high")
            ranges[k] = (float(r[0]), float(r[1]))
        d = len(keys)
        # here, not at the top: SciPy's stats package costs about a second of a `pipeline
        # sweep`'s start-up (half its processor time before the first point), and a grid needs none
        from scipy.stats import qmc

        if method == "sobol":
            unit = qmc.Sobol(d, scramble=True, seed=seed).random(n)
        else:
            unit = qmc.LatinHypercube(d, seed=seed).random(n)
        lo = np.array([ranges[k][0] for k in keys])
        hi = np.array([ranges[k][1] for k in keys])
        vals = lo + unit * (hi - lo)
        points = [dict(zip(keys, map(float, row), strict=True)) for row in vals]
    # every key must be a sweepable parameter, every value in its domain
    valid = (
        {f"vessel.{f.name}" for f in fields(Vessel)}
        | {f"fluid.{f.name}" for f in fields(Fluid)}
        | {
            "numerics.duration_s",
            "numerics.axial_elements",
            "numerics.radial_nodes",
            "numerics.time_step_s",
            "numerics.output_interval_s",
        }
    )
    for k in keys:
        if k not in valid:
            raise ConfigError(p, f"[sweep] {k!r}", "unknown", f"one of the parameters {sorted(valid)}")
    if ranges:
        for k, (lo_, hi_) in ranges.items():
            for v in (lo_, hi_):
                _check_point(p, cfgs, {k: v})
    else:
        for k in keys:
            for v in sorted({pt[k] for pt in points}):
                _check_point(p, cfgs, {k: v})
    metrics = sw.get("metrics")
    if metrics is not None and not (isinstance(metrics, list) and all(isinstance(m, str) for m in metrics)):
        raise ConfigError(p, "[sweep] metrics", metrics, "a list of metric names")
    if metrics is not None:
        known = _experiment_metric_ids(base) if kind == "experiment" else _simulation_metric_names(base, cfgs)
        for m in metrics:
            if m not in known:
                raise ConfigError(p, "[sweep] metrics", m, f"a metric of the base experiment {sorted(known)}")
    fp = hashlib.sha256(
        json.dumps(
            {
                "base": str(base),
                "base_sha": hashlib.sha256(base.read_bytes()).hexdigest(),
                "points": points,
                "metrics": metrics,
                "stepped": stepped,
            },
            sort_keys=True,
        ).encode()
    ).hexdigest()
    if any(not math.isfinite(v) for pt in points for v in pt.values()):
        raise ConfigError(p, "[sweep]", "nan", "finite parameter values")
    return SweepSpec(
        p, base, kind, keys, tuple(points), method, ranges, tuple(metrics) if metrics else None, fp, stepped
    )
