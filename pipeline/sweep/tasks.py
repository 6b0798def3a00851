"""The work of one sweep point, run in a worker process (module-level, picklable)."""

from __future__ import annotations

import copy
import dataclasses
import gc
import pickle
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["run_point", "run_batch"]


def on_orbit(cfg) -> bool:
    """Whether a configuration's sweep metrics come from its periodic orbit without steps
    (:mod:`pipeline.model.orbit`): the expansion started on its periodic state, run without
    a periodic tolerance (a run that may stop early is stepped)."""
    num, opt = cfg.numerics, cfg.options
    return (
        num.start == "periodic"
        and num.periodic_tolerance is None
        and opt.formulation == "expansion"
        and opt.scheme == "second-order"
        and cfg.problem.period_s is not None
    )


def _orbit_setup(cfg):
    """The simulation (at rest) whose orbit gives a point's metrics, and the levels
    ``pipeline simulate`` outputs (every output interval and the last step) that its last
    cycle holds, each taken at its phase of the orbit."""
    from ..metrics import last_period
    from ..model import Simulation

    num = cfg.numerics
    sim = Simulation(cfg.problem, dataclasses.replace(num, start="rest"), cfg.options)
    n_steps = num.steps(num.duration_s, "duration_s")
    every = num.steps(num.output_interval_s, "output_interval_s")
    ks = np.arange(0, n_steps + 1, every)
    if ks[-1] != n_steps:
        ks = np.append(ks, n_steps)
    return sim, ks[last_period(ks * sim.dt, cfg.problem.period_s)]


def _orbit_metrics(setups: list) -> list[dict[str, float]]:
    """The metrics of points (:func:`_orbit_setup` each) sharing one grid, time step and
    output levels, their periodic orbits solved together (:func:`orbit_levels_many
    <pipeline.model.orbit.orbit_levels_many>`)."""
    from ..model.observe import observe_probe_rows
    from ..model.orbit import orbit_levels_many

    sims = [sim for sim, _ in setups]
    levels = orbit_levels_many(sims, setups[0][1])
    return [
        _column_stats(sim.probe_columns, observe_probe_rows(sim, lv)[0]) for sim, lv in zip(sims, levels, strict=True)
    ]


def _column_stats(columns, rows: np.ndarray) -> dict[str, float]:
    """min, max and mean of every probe column but time over the rows (the last cycle)."""
    # each column contiguous: its mean summed as numpy sums one column alone (pairwise)
    cols = np.ascontiguousarray(rows.T)
    lo, hi, mean = cols.min(axis=1), cols.max(axis=1), np.mean(cols, axis=1)
    out = {}
    for i, col in enumerate(columns):
        if col != "time_s":
            out[f"{col}.min"], out[f"{col}.max"], out[f"{col}.mean"] = float(lo[i]), float(hi[i]), float(mean[i])
    return out


def _config(data: dict, base: Path):
    from ..config import config_from_dict

    return config_from_dict(data, base.parent, base)


def _simulation_metrics(data: dict, base: Path, stepped: bool = False) -> dict[str, float]:
    """min, max and mean over the last cycle of every probe of one configuration.

    From a periodic start (:func:`on_orbit`) the last cycle is the periodic orbit, computed
    without steps: the numbers of ``pipeline simulate`` to round-off (a test), at the cost
    of the periodic solve. Otherwise, or with ``stepped``, the run of ``pipeline simulate``
    (the same steps, so the same numbers), keeping only what the run judges on (its last
    two periods), not the whole output."""
    from ..metrics import last_period
    from ..model import make_simulation
    from ..model.outputs import DiscardOutput

    cfg = _config(data, base)
    if not stepped and on_orbit(cfg):
        return _orbit_metrics([_orbit_setup(cfg)])[0]
    period = cfg.problem.period_s
    sim = make_simulation(cfg.problem, cfg.numerics, cfg.options)
    # without a period the "last cycle" is the whole run: keep it all
    res = sim.run(output=DiscardOutput() if period else None)
    sel = last_period(res.time_s, period or cfg.numerics.duration_s)
    columns = tuple(res.probes)
    return _column_stats(columns, np.column_stack([res.probes[c][sel] for c in columns]))


def _with_point(data: dict, point: dict[str, float]) -> dict:
    """The base configuration with a point's values set (the base is not changed)."""
    d = {k: (dict(v) if isinstance(v, dict) else v) for k, v in data.items()}
    for key, value in point.items():
        sec, _, name = key.partition(".")
        if name in ("axial_elements", "radial_nodes"):
            value = int(round(value)) if float(value).is_integer() else value
        d[sec] = dict(d.get(sec, {}))
        d[sec][name] = value
    return d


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


def run_point(
    base: str, kind: str, point: dict[str, float], data: dict | None = None, stepped: bool = False
) -> dict[str, Any]:
    """Run one point; never raises: a failure is returned with its message. ``data``: the
    base configuration, parsed (a batch parses it once); ``stepped``: see
    :func:`_simulation_metrics`."""
    t0 = time.perf_counter()
    try:
        base_p = Path(base)
        if kind == "experiment":
            metrics = _experiment_metrics(base_p, point)
        else:
            if data is None:
                data = tomllib.loads(base_p.read_text(encoding="utf-8"))
            metrics = _simulation_metrics(copy.deepcopy(_with_point(data, point)), base_p, stepped)
        return {"status": "ok", "error": "", "metrics": metrics, "run_time_s": time.perf_counter() - t0}
    except Exception as exc:  # a failed run is data, not a crash of the sweep
        return {
            "status": "failed",
            "error": f"{type(exc).__name__}: {exc}",
            "metrics": {},
            "run_time_s": time.perf_counter() - t0,
        }


#: the points whose orbits are solved together at most: 8 keep their arrays (about 2 MB) in
#: cache (measured on the latex tube, 128 points: 10.6, 9.9, 10.7, 10.7 ms each at 4, 8, 16, 32)
ORBIT_CHUNK = 8


def run_batch(base: str, kind: str, points: list[dict[str, float]], stepped: bool = False) -> list[dict[str, Any]]:
    """Several points in one task, the unit of work of both executors: the base is read and
    parsed once, the imports paid once per worker, and the scheduler's per-task cost shared.

    Points on their periodic orbit (:func:`on_orbit`) that share a grid, a time step and
    output levels are solved together, up to :data:`ORBIT_CHUNK` at a time (each system's
    harmonics of every point in the same array operations); their ``run_time_s`` is their
    own configuration's time plus an equal share of their chunk's. A chunk that fails is
    run again point by point, so that each point reports its own error."""
    # the objects that stand (modules, the base) out of the collector's way: a batch allocates
    # many small ones, and every full collection would walk them all again
    gc.freeze()
    data = None
    if kind != "experiment":
        try:
            data = tomllib.loads(Path(base).read_text(encoding="utf-8"))
        except (OSError, tomllib.TOMLDecodeError):
            data = None  # each point reports the error
    if data is None or stepped:
        return [run_point(base, kind, pt, data, stepped) for pt in points]
    from ..model.orbit import batch_key

    records: list[dict[str, Any] | None] = [None] * len(points)
    groups: dict[tuple, list] = {}
    blob = pickle.dumps(data)  # each point's own deep copy of the base: unpickled (C speed)
    for i, pt in enumerate(points):
        t0 = time.perf_counter()
        try:
            cfg = _config(_with_point(pickle.loads(blob), pt), Path(base))
            if not on_orbit(cfg):
                records[i] = run_point(base, kind, pt, data)
                continue
            sim, ks = _orbit_setup(cfg)
            key = (batch_key(sim), ks.tobytes())
        except Exception:  # the point's own run says why
            records[i] = run_point(base, kind, pt, data)
            continue
        groups.setdefault(key, []).append((i, (sim, ks), time.perf_counter() - t0))
    for members in groups.values():
        for c in range(0, len(members), ORBIT_CHUNK):
            chunk = members[c : c + ORBIT_CHUNK]
            t0 = time.perf_counter()
            try:
                metrics = _orbit_metrics([setup for _, setup, _ in chunk])
            except Exception:
                for i, _, _ in chunk:
                    records[i] = run_point(base, kind, points[i], data)
                continue
            share = (time.perf_counter() - t0) / len(chunk)
            for (i, _, setup_s), m in zip(chunk, metrics, strict=True):
                records[i] = {"status": "ok", "error": "", "metrics": m, "run_time_s": setup_s + share}
    return records  # type: ignore[return-value]
