"""The work of one sweep point, run in a worker process (module-level, picklable)."""

from __future__ import annotations

import copy
import dataclasses
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["run_point", "run_batch"]


def _simulation_metrics(data: dict, base: Path) -> dict[str, float]:
    from ..config import config_from_dict
    from ..metrics import last_period
    from ..model import make_simulation

    cfg = config_from_dict(data, base.parent, base)
    res = make_simulation(cfg.problem, cfg.numerics, cfg.options).run()
    sel = last_period(res.time_s, cfg.problem.period_s or cfg.numerics.duration_s)
    out = {}
    for col in res.probes:
        if col == "time_s":
            continue
        x = res.probes[col][sel]
        out[f"{col}.min"], out[f"{col}.max"], out[f"{col}.mean"] = float(x.min()), float(x.max()), float(np.mean(x))
    return out


def _experiment_metrics(base: Path, point: dict[str, float]) -> dict[str, float]:
    from ..datasets import dataset_roots
    from ..experiments import load_experiment
    from ..extract import EXTRACTORS
    from ..validation import run_experiment

    exp = load_experiment(base, EXTRACTORS)
    sims = tuple(dataclasses.replace(s, overrides={**s.overrides, **point}) for s in exp.simulations)
    exp = dataclasses.replace(exp, simulations=sims)
    # the experiment's own project folder first (experiments/<name>.toml beside datasets/)
    run = run_experiment(exp, Path("."), dataset_roots(Path(base).resolve().parent.parent), write=False)
    return {m["id"]: float(m["value"]) for m in run.metrics}


def run_point(base: str, kind: str, point: dict[str, float]) -> dict[str, Any]:
    """Run one point; never raises: a failure is returned with its message."""
    t0 = time.perf_counter()
    try:
        base_p = Path(base)
        if kind == "experiment":
            metrics = _experiment_metrics(base_p, point)
        else:
            data = copy.deepcopy(tomllib.loads(base_p.read_text(encoding="utf-8")))
            for key, value in point.items():
                sec, _, name = key.partition(".")
                if name in ("axial_elements", "radial_nodes"):
                    value = int(round(value)) if float(value).is_integer() else value
                data.setdefault(sec, {})[name] = value
            metrics = _simulation_metrics(data, base_p)
        return {"status": "ok", "error": "", "metrics": metrics, "run_time_s": time.perf_counter() - t0}
    except Exception as exc:  # a failed run is data, not a crash of the sweep
        return {
            "status": "failed",
            "error": f"{type(exc).__name__}: {exc}",
            "metrics": {},
            "run_time_s": time.perf_counter() - t0,
        }


def run_batch(base: str, kind: str, points: list[dict[str, float]]) -> list[dict[str, Any]]:
    """Several points in one task (amortises a distributed scheduler's per-task cost)."""
    return [run_point(base, kind, pt) for pt in points]
