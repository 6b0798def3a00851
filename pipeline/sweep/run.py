"""Running a sweep: resumable, one atomic file per finished batch, results table at the end.

``DIR/sweep.json`` identifies the sweep (its fingerprint); ``DIR/points/`` holds each
finished batch (batches are the unit of work of both executors), written atomically the
moment it finishes — ``<key>.json`` a batch of one point (its record), ``<first key>+<n>.json``
a batch of n (``{"records": [...]}``, each record with its point's ``key``) — so an
interrupted sweep resumes with only the missing points; ``DIR/results.parquet`` and
``DIR/results.csv`` are built from the records in sweep order (those of this run kept in
memory, not read back); ``DIR/sensitivity.json`` holds the Sobol indices of a sampled sweep, and
``DIR/report.md`` / ``DIR/index.html`` show the runs and the indices.
"""

from __future__ import annotations

import json
import os
import sys
import time
from concurrent.futures import as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..atomic import atomic_file, folder_lock, remove_stale
from ..errors import ConfigError, SystemFailure
from ..progress import Progress
from .executors import executor, probe_scheduler
from .report import write_sweep_report
from .sensitivity import sobol_indices
from .spec import SweepSpec, point_key
from .tasks import run_batch

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["run_sweep", "collect"]


def _check_folder(spec: SweepSpec, out: Path) -> None:
    """Refuse a folder that holds something else (nothing is created here)."""
    meta = out / "sweep.json"
    if out.exists() and not out.is_dir():
        raise ConfigError(out, "folder", str(out), "a folder (this is a file)")
    if meta.exists():
        try:
            old = json.loads(meta.read_text())
        except (UnicodeDecodeError, json.JSONDecodeError, RecursionError):
            raise ConfigError(meta, "syntax", "not JSON", "the sweep.json a sweep writes") from None
        if not isinstance(old, dict) or old.get("fingerprint") != spec.fingerprint:
            raise ConfigError(
                out,
                "sweep.json fingerprint",
                old.get("fingerprint") if isinstance(old, dict) else old,
                f"{spec.fingerprint} (this folder holds a different sweep)",
            )
    elif out.exists() and any(out.iterdir()):
        raise ConfigError(out, "folder", str(out), "an empty folder or one holding this sweep's results")


def _make_folder(spec: SweepSpec, out: Path) -> None:
    meta = out / "sweep.json"
    out.mkdir(parents=True, exist_ok=True)
    for folder in (out, out / "points"):  # the temporaries a killed sweep left
        remove_stale(folder)
    (out / "points").mkdir(exist_ok=True)
    if not meta.exists():
        with atomic_file(meta) as fh:
            json.dump(
                {"fingerprint": spec.fingerprint, "sweep": str(spec.path), "base": str(spec.base), "keys": spec.keys},
                fh,
                indent=2,
            )


_POINT_KEYS = {"status": str, "error": str, "metrics": dict}


def _valid(rec: Any) -> bool:
    """Whether ``rec`` is the record of a point a sweep writes."""
    return (
        isinstance(rec, dict)
        and all(isinstance(rec.get(k), t) for k, t in _POINT_KEYS.items())
        and isinstance(rec.get("run_time_s"), (int, float))
    )


def _stored(out: Path) -> tuple[dict[str, dict[str, Any]], list[Path]]:
    """The stored records by point key, and the files that are damaged (truncated, not JSON,
    not what a sweep writes: their points are computed again).

    A file holds one point (``points/<key>.json``, the record itself) or a batch of them
    (``points/<first key>+<n>.json``: ``{"records": [...]}``, each record with its ``key``);
    a file is used whole or not at all."""
    records: dict[str, dict[str, Any]] = {}
    damaged = []
    for f in sorted((out / "points").glob("*.json")):
        try:
            doc = json.loads(f.read_bytes().decode("utf-8"))
        except (OSError, UnicodeDecodeError, ValueError, RecursionError):
            damaged.append(f)
            continue
        if isinstance(doc, dict) and "records" in doc:
            recs = doc["records"] if isinstance(doc["records"], list) else [None]
            pairs = [(r.get("key") if isinstance(r, dict) else None, r) for r in recs]
        else:
            pairs = [(f.stem, doc)]
        if not pairs or not all(isinstance(k, str) and _valid(r) for k, r in pairs):
            damaged.append(f)
            continue
        records.update({k: r for k, r in pairs if isinstance(k, str) and isinstance(r, dict)})
    return records, damaged


def _store(out: Path, keys: list[str], records: list[dict[str, Any]]) -> None:
    """Store a finished batch atomically in one file (one point: its record alone)."""
    if len(records) == 1:
        name, doc = f"{keys[0]}.json", records[0]
    else:
        name, doc = (
            f"{keys[0]}+{len(keys)}.json",
            {"records": [{**r, "key": k} for k, r in zip(keys, records, strict=True)]},
        )
    with atomic_file(out / "points" / name) as fh:
        fh.write(json.dumps(doc, sort_keys=True))  # dumps: the C encoder (dump is Python's)


def collect(spec: SweepSpec, out: Path, records: dict[str, dict[str, Any]] | None = None) -> pd.DataFrame:
    """The results table (one row per point, sweep order) from the stored points (``records``
    by point key, else read from ``out``)."""
    # pandas here, once the points are done: its import (about half a second) is not on the
    # way to the workers' first points, nor in a sweep that is stopped or refused before
    import pandas as pd

    if records is None:
        records = _stored(out)[0]
    rows = []
    missing: dict[str, Any] = {"status": "missing", "error": "", "metrics": {}, "run_time_s": np.nan}
    for i, pt in enumerate(spec.points):
        rec = records.get(point_key(pt), missing)
        metrics: dict[str, float] = rec["metrics"]
        # in name order, as a stored record holds them (the columns of a resumed sweep's
        # table the same as of one run whole)
        metrics = {k: metrics[k] for k in sorted(metrics) if not spec.metrics or k in spec.metrics}
        rows.append(
            {
                "index": i,
                **pt,
                **metrics,
                "status": rec["status"],
                "error": rec["error"],
                "run_time_s": rec["run_time_s"],
            }
        )
    return pd.DataFrame(rows)


def run_sweep(
    spec: SweepSpec, out: str | Path, scheduler: str | None = None, workers: int | None = None, quiet: bool = False
) -> pd.DataFrame:
    """Run the missing points of ``spec`` into ``out`` and write the results."""
    out = Path(out)
    if scheduler is not None and scheduler.startswith("tcp://"):
        probe_scheduler(scheduler)  # before the output folder exists
    _check_folder(spec, out)
    # two sweeps on one folder: the second is refused (the lock stands beside the folder, which
    # must stay empty or hold this sweep only)
    with folder_lock(out.parent, "pipeline sweep", f".{out.name}.lock"):
        return _run(spec, out, scheduler, workers, quiet)


def _run(spec: SweepSpec, out: Path, scheduler: str | None, workers: int | None, quiet: bool) -> pd.DataFrame:
    stored, damaged = _stored(out) if (out / "points").is_dir() else ({}, [])
    if damaged and not quiet:
        print(
            f"sweep: {len(damaged)} stored point file(s) damaged, computed again (first: {damaged[0]})",
            file=sys.stderr,
        )
    keys = [point_key(pt) for pt in spec.points]
    todo = [(k, pt) for k, pt in zip(keys, spec.points, strict=True) if k not in stored]
    bar = Progress("sweep")
    done = failed = 0
    t0 = time.monotonic()
    if not todo:
        _make_folder(spec, out)
    if todo:
        with executor(scheduler, workers) as (ex, _desc):
            _make_folder(spec, out)  # only once the executor stands: a scheduler failure leaves nothing
            for f in damaged:  # their points are computed again and stored anew
                f.unlink(missing_ok=True)
            # batches are the unit of work (a task's cost shared, the base parsed once): about
            # eight per worker, so the load stays balanced and progress shows, at most 64 points
            n_workers = workers or os.cpu_count() or 1
            size = max(1, min(64, len(todo) // (8 * n_workers)))
            batches = [todo[i : i + size] for i in range(0, len(todo), size)]
            futures = {
                ex.submit(run_batch, str(spec.base), spec.base_kind, [pt for _, pt in b], spec.stepped): b
                for b in batches
            }
            for fut in as_completed(futures):
                try:
                    records = fut.result()
                except BrokenProcessPool:
                    raise SystemFailure(
                        f"{out}: a worker process of the sweep died (killed, or out of memory); the {done} points "
                        "finished are stored and a new run resumes from them"
                    ) from None
                batch = futures[fut]
                for (_, pt), rec in zip(batch, records, strict=True):
                    rec["point"] = pt
                _store(out, [k for k, _ in batch], records)
                for (k, _), rec in zip(batch, records, strict=True):
                    stored[k] = rec
                    done += 1
                    failed += rec["status"] != "ok"
                if bar.enabled:
                    el = time.monotonic() - t0
                    left = el / done * (len(todo) - done)
                    bar.stream.write(
                        f"\rsweep: {done}/{len(todo)} done, {failed} failed, {len(todo) - done} remaining,"
                        f" ~{left:.0f} s left "
                    )
                    bar.stream.flush()
                    bar.shown = True
    bar.close()
    table = collect(spec, out, stored)
    with atomic_file(out / "results.csv") as fh:
        table.to_csv(fh, index=False)
    with atomic_file(out / "results.parquet", "wb") as fh:  # a pid-tagged temporary: two sweeps never collide
        table.to_parquet(fh, index=False)
    sens: dict | None = None
    if spec.method != "grid":
        ok = table[table["status"] == "ok"]
        metric_cols = [c for c in table.columns if c not in ("index", "status", "error", "run_time_s", *spec.keys)]
        sens = {}
        if len(ok) > 2:
            for c in metric_cols:
                y = ok[c].to_numpy(float)
                if np.all(np.isfinite(y)) and np.ptp(y) > 0:
                    sens[c] = dict(
                        zip(
                            ("first", "total", "r2"),
                            sobol_indices(
                                ok[list(spec.keys)].to_numpy(), y, [spec.ranges[k] for k in spec.keys]
                            ).values(),
                            strict=True,
                        )
                    )
                    sens[c]["parameters"] = list(spec.keys)
        with atomic_file(out / "sensitivity.json") as fh:
            json.dump(sens, fh, indent=2, sort_keys=True)
    write_sweep_report(spec, table, sens, out)
    n_fail = int((table["status"] != "ok").sum())
    if not quiet:
        print(f"sweep: {len(table)} runs ({len(todo)} computed now), {n_fail} failed -> {out / 'results.parquet'}")
    if len(table) and n_fail == len(table):
        first = str(table["error"].iloc[0])[:200]
        raise SystemFailure(f"{out}: every point of the sweep failed (first: {first}); the tables say why for each")
    return table
