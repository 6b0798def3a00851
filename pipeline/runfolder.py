"""The run folder: the one module that writes and reads the files of finished runs.

A *simulation folder* (``pipeline simulate --out DIR``, and one per simulation inside an
experiment folder), written atomically — all or nothing:

``probes.parquet``
    One row per output time, from t = 0: the columns of
    :func:`pipeline.model.observe.probe_columns` (pressures relative to p_ref), written in
    row groups as the run goes (:mod:`pipeline.tables`).
``profiles_mid.parquet``
    Long form ``time_s, r_m, vz_m_s, vr_m_s`` at z = L/2, every output time, r = 0 .. R.
``fields.nc``
    netCDF (:mod:`pipeline.netcdf`): η(z, t) at every output time, and the full fields at
    the field times, on named coordinates with units (:func:`open_fields` opens it as an
    xarray Dataset).
``probes.csv``, ``profiles_mid.csv``
    Only when asked (``pipeline simulate --csv``, ``pipeline export``): the CSV export of the
    two tables, every double in its shortest exact form.
``config.resolved.toml``
    The configuration with every default filled in; tables are copied beside it, so
    ``pipeline simulate DIR/config.resolved.toml --out ...`` repeats the run.
``summary.json``
    Derived parameters, numerics, the periodicity of the last cycle (cycles run, its change
    from the cycle before), warnings, timings and versions.

An *experiment folder* (``runs/<experiment>/``): ``metrics.json`` (deterministic),
``run.json`` (the run id naming its recordings, and the series under ``measured/`` that the
metrics compared with), ``timing.json``, one simulation folder per simulation, and what the
later stages add: ``recording.rrd``, ``recording.mcap``, ``figure.png``.

Recordings, the report and ``pipeline check`` read a run folder only through
:func:`load_run` and :func:`read_metrics`. A simulation folder of the CSV layout written
before (``probes.csv`` without ``probes.parquet``) is refused with one line saying how to
redo it. The formats are in docs/formats.md.
"""

from __future__ import annotations

import json
import math
import os
import platform
import shutil
import sys
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import __version__
from .atomic import StagedDirectory, atomic_directory, atomic_file
from .config import NetworkConfig, SimulationConfig, network_sections, network_toml, resolved_sections, to_toml
from .errors import MISSING, ConfigError, read_toml
from .metrics import last_period
from .model import NetworkResult, SimulationResult
from .model import parameters as par
from .sites import resolve
from .tables import read_csv
from .tables import write_csv as _write_csv
from .units import unit_of_column

if TYPE_CHECKING:  # pragma: no cover  (outcome imports the datasets, and so pandas)
    from .outcome import ExperimentRun

__all__ = [
    "PROBES_FILE",
    "PROFILES_FILE",
    "FIELDS_FILE",
    "FolderOutput",
    "run_simulation",
    "export_tables",
    "read_simulation_tables",
    "open_fields",
    "METRICS_FILE",
    "TIMING_FILE",
    "write_simulation",
    "read_csv",
    "derived_quantities",
    "metrics_document",
    "write_experiment",
    "add_timing",
    "read_metrics",
    "check_metrics",
    "SimulatedRun",
    "Reference",
    "MeasuredSeries",
    "RunContent",
    "load_run",
]

METRICS_FILE = "metrics.json"
RUN_FILE = "run.json"
TIMING_FILE = "timing.json"


# -- simulation folders ------------------------------------------------------------------------
def derived_quantities(cfg: SimulationConfig, measured_scale_pa: float | None = None) -> dict[str, float]:
    """The derived parameters of §2–§4 for a configuration, keys carrying units.

    𝒫 of (3.22), and with it δ, V, Re₀ and Sh₀, is the largest end pressure where both ends
    prescribe one; where an end is a flow, resistance or Windkessel, ``measured_scale_pa`` (the
    run's own largest |p − p_ref| at the probes over the judged cycle) replaces the a-priori
    estimate max|Q|·(R1 + R2), which overstates it several times."""
    v, f = cfg.problem.vessel, cfg.problem.fluid
    shell = v.shell
    scale = cfg.problem.pressure_scale_pa or 1.0
    if measured_scale_pa is not None and not all(e.dirichlet for e in cfg.problem.ends):
        scale = measured_scale_pa or 1.0
    f0 = min(
        (w.spectrum()[0][0] for w in (cfg.problem.inlet, cfg.problem.outlet) if len(w.spectrum()[0])),
        default=1.0,
    )
    return {
        "C0_pa_m": shell.C0,
        "C1_pa_m": shell.C1,
        "C2_pa_m3": shell.C2,
        "D0_pa_s_m": shell.D0,
        "D1_pa_s_m": shell.D1,
        "D2_pa_s_m3": shell.D2,
        "cv_pa_s": v.cv_pa_s,
        "wave_speed_m_s": par.wave_speed_m_s(v, f),
        "omega_3_21_1_s": par.omega_energy_1_s(v, f),
        "omega_4_3_1_s": par.omega_scaling_1_s(v, f),
        "epsilon": v.aspect_ratio,
        "pressure_scale_pa": scale,
        "delta": par.displacement_ratio(v, scale),
        "velocity_scale_m_s": par.velocity_scale_m_s(v, f, scale),
        "reynolds_0": par.reynolds_0(v, f, scale),
        "strouhal_0": par.strouhal_0(v, f, scale),
        "womersley_fundamental": par.womersley_number(v, f, float(f0)),
        "max_frequency_hz": cfg.problem.max_frequency_hz,
    }


#: the files of a simulation folder that hold its results, and the CSV export of its tables
PROBES_FILE, PROFILES_FILE, FIELDS_FILE = "probes.parquet", "profiles_mid.parquet", "fields.nc"
CSV_EXPORTS = {PROBES_FILE: "probes.csv", PROFILES_FILE: "profiles_mid.csv"}
PROFILE_COLUMNS = ("time_s", "r_m", "vz_m_s", "vr_m_s")


class FolderOutput:
    """The outputs of a run written to a simulation folder as the run goes (a
    :class:`pipeline.model.outputs.RunOutput`): ``probes.parquet`` and
    ``profiles_mid.parquet`` in row groups, ``fields.nc`` from its spills at the end.

    Parameters
    ----------
    folder : Path
        The folder (a temporary one: :func:`run_simulation` renames it when complete).
    """

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)
        self.field_steps: list[int] = []

    def begin(self, layout) -> None:
        from .netcdf import NetCDFStream
        from .tables import TableStream

        self.probes = TableStream(self.folder / PROBES_FILE, layout.columns)
        self.profiles = TableStream(self.folder / PROFILES_FILE, PROFILE_COLUMNS)
        nz = layout.zc_m.size
        nc = NetCDFStream(
            self.folder / FIELDS_FILE,
            {"time_s": None, "z_m": nz + 1, "zc_m": nz, "r_m": layout.r_m.size, "field_time_s": None},
            record="time_s",
            attrs={
                "title": "fields of one simulation of the arterial-fsi pipeline",
                "source": f"pipeline {__version__}",
                "Conventions": "CF-1.8",
            },
        )
        m, s, pa, ms = "m", "s", "Pa", "m s-1"
        for name, dims, unit, long, data in (
            ("z_m", ("z_m",), m, "axial position of the nodes", layout.z_m),
            ("zc_m", ("zc_m",), m, "axial position of the cell centres", layout.zc_m),
            ("r_m", ("r_m",), m, "radial position of the nodes (reference radius)", layout.r_m),
            ("time_s", ("time_s",), s, "output time", None),
            ("eta_zt_m", ("time_s", "z_m"), m, "wall displacement eta(z, t) at every output time", None),
            ("field_time_s", ("field_time_s",), s, "time of the full fields", None),
            ("eta_m", ("field_time_s", "z_m"), m, "wall displacement", None),
            ("pressure_pa", ("field_time_s", "z_m"), pa, "pressure relative to reference_pressure_pa", None),
            ("vz_m_s", ("field_time_s", "r_m", "zc_m"), ms, "axial velocity at the cell centres", None),
            ("vr_m_s", ("field_time_s", "r_m", "z_m"), ms, "radial velocity at the nodes (ends extrapolated)", None),
        ):
            nc.variable(name, dims, {"units": unit, "long_name": long}, data=data)
        self.fields = nc

    def rows(self, block) -> None:
        self.probes.append(block.probes)
        t = block.probes[:, 0]
        nt, nr = block.vz_mid_m_s.shape
        long = np.empty((nt * nr, 4))
        long[:, 0] = np.repeat(t, nr)
        long[:, 1] = block.r_mid_m.ravel()
        long[:, 2] = block.vz_mid_m_s.ravel()
        long[:, 3] = block.vr_mid_m_s.ravel()
        self.profiles.append(long)
        self.fields.append("time_s", t)
        self.fields.append("eta_zt_m", block.eta_zt_m)

    def field(self, k: int, t_s: float, fields: dict[str, np.ndarray]) -> None:
        self.field_steps.append(k)
        self.fields.append("field_time_s", np.array([t_s]))
        for name in ("eta_m", "pressure_pa", "vz_m_s", "vr_m_s"):
            self.fields.append(name, fields[name][None])

    def forget_fields(self, before_k: int) -> None:
        """The spills keep them; :meth:`finish` writes only those kept."""

    def finish(self, kept_fields: list[int]) -> None:
        where = {k: i for i, k in enumerate(self.field_steps)}
        index = np.array([where[k] for k in kept_fields], dtype=int)
        for name in ("field_time_s", "eta_m", "pressure_pa", "vz_m_s", "vr_m_s"):
            self.fields.keep_rows(name, index)
        self.probes.close()
        self.profiles.close()
        self.fields.close()
        return None


def _write_result(result: SimulationResult, tmp: Path) -> None:
    """The arrays of a finished (in-memory) result through :class:`FolderOutput`."""
    from .model.outputs import OutputBlock, OutputLayout

    out = FolderOutput(tmp)
    columns = tuple(result.probes)
    out.begin(OutputLayout(columns, result.r_m, result.z_m, result.zc_m))
    nt = result.time_s.size
    r_mid = np.broadcast_to(result.r_m, (nt, result.r_m.size)) if result.r_mid_m is None else result.r_mid_m
    probes = np.column_stack([result.probes[c] for c in columns])
    out.rows(OutputBlock(probes, result.vz_mid_m_s, result.vr_mid_m_s, r_mid, result.eta_zt_m))
    for i, t in enumerate(result.field_time_s):
        out.field(
            i,
            float(t),
            {
                "eta_m": result.eta_field_m[i],
                "pressure_pa": result.pressure_field_pa[i],
                "vz_m_s": result.vz_field_m_s[i],
                "vr_m_s": result.vr_field_m_s[i],
            },
        )
    out.finish(list(range(result.field_time_s.size)))


def _write_metadata(result: SimulationResult, cfg: SimulationConfig, tmp: Path) -> None:
    """``config.resolved.toml`` (with copies of its tables) and ``summary.json``."""
    names = {}
    for side, spec in (("inlet", cfg.inlet), ("outlet", cfg.outlet)):
        if spec.file is not None:
            names[side] = f"{side}.csv"
            shutil.copyfile(spec.file, tmp / names[side])
    header = f"Resolved configuration written by pipeline {__version__}"
    if cfg.source is not None:
        header += f" from {cfg.source}"
    (tmp / "config.resolved.toml").write_text(to_toml(resolved_sections(cfg, names), header), encoding="utf-8")
    summary = {
        "pipeline_version": __version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "derived": {
            k: (v if math.isfinite(v) else None)
            for k, v in derived_quantities(cfg, result.regime.get("pressure_scale_pa")).items()
        },
        "numerics": resolved_sections(cfg, names)["numerics"],
        "steps": result.steps,
        "wall_time_s": result.wall_time_s,
        "periodicity": result.periodicity,
        "regime": result.regime,
        "verification": getattr(result, "verification", {}),
        "formulation": cfg.options.formulation,
        "warnings": result.warnings,
        "tables_sha256": {s: spec.sha256 for s, spec in (("inlet", cfg.inlet), ("outlet", cfg.outlet)) if spec.sha256},
        "files": {"probes": PROBES_FILE, "profiles": PROFILES_FILE, "fields": FIELDS_FILE},
        "command": " ".join(["pipeline"] + sys.argv[1:]) if sys.argv and "pipeline" in sys.argv[0] else None,
    }
    (tmp / "summary.json").write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n", encoding="utf-8")


def export_tables(folder: Path, target: Path | None = None) -> list[Path]:
    """The CSV export of a simulation folder's tables (``probes.csv``, ``profiles_mid.csv``),
    written into ``target`` (default: the folder itself), each atomically."""
    from .tables import export_csv

    folder = Path(folder)
    target = folder if target is None else Path(target)
    _check_layout(folder)
    written = []
    for src, name in CSV_EXPORTS.items():
        # under a pid-tagged temporary name (removed by the next run if this one is killed)
        part = target / f".{name}.tmp-{os.getpid()}-"
        try:
            export_csv(folder / src, part)
            os.replace(part, target / name)
        finally:
            part.unlink(missing_ok=True)
        written.append(target / name)
    return written


def write_network(result: NetworkResult, cfg: NetworkConfig, out_dir: str | Path, csv: bool = False) -> Path:
    """Write a network run: ``vessels/<name>/`` with one vessel's files (probes, with
    ``eta_inlet_m`` and ``eta_outlet_m`` besides the single vessel's columns, profiles and
    fields; their CSV export with ``csv``), and at the top the resolved configuration, its
    tables and summary.json with the network's description (``network``: the junction law and
    every vessel's parent, children, cells, length, radii, end conditions and regime)."""
    out = Path(out_dir)
    with atomic_directory(out) as tmp:
        for name, vr in result.vessels.items():
            folder = tmp / "vessels" / name
            folder.mkdir(parents=True)
            _write_result(vr, folder)  # type: ignore[arg-type]
            if csv:
                export_tables(folder)
        names = {}
        for key, spec in cfg.ends.items():
            if spec.file is not None:
                names[key] = f"{key.replace('.', '_')}.csv"
                shutil.copyfile(spec.file, tmp / names[key])
        header = f"Resolved configuration written by pipeline {__version__}"
        if cfg.source is not None:
            header += f" from {cfg.source}"
        sections = network_sections(cfg, names)
        (tmp / "config.resolved.toml").write_text(network_toml(sections, header), encoding="utf-8")
        pr = cfg.problem
        vessels = []
        for s in pr.segments:
            vessels.append(
                {
                    "name": s.name,
                    "parent": s.parent,
                    "children": list(pr.children[s.name]),
                    "cells": int(cfg.cells[s.name]),
                    "length_m": s.vessel.length_m,
                    "inlet_radius_m": s.vessel.radius_m,
                    "outlet_radius_m": s.radius_out_m,
                    "inlet_condition": None if s.inlet is None else s.inlet.name,
                    "outlet_condition": None if s.outlet is None else s.outlet.name,
                    "wave_speed_m_s": par.wave_speed_m_s(s.vessel, pr.fluid),
                    "regime": result.vessels[s.name].regime,
                }
            )
        summary = {
            "pipeline_version": __version__,
            "python": platform.python_version(),
            "numpy": np.__version__,
            "network": {
                "junction": pr.junction,
                "reference_pressure_pa": cfg.reference_pressure_pa,
                "root": pr.root.name,
                "cells": int(sum(cfg.cells.values())),
                "vessels": vessels,
            },
            "numerics": sections["numerics"],
            "steps": result.steps,
            "wall_time_s": result.wall_time_s,
            "periodicity": result.periodicity,
            "formulation": cfg.options.formulation,
            "warnings": result.warnings,
            "tables_sha256": {k: spec.sha256 for k, spec in cfg.ends.items() if spec.sha256},
            "files": {
                "vessels": "vessels/<name>/",
                "probes": PROBES_FILE,
                "profiles": PROFILES_FILE,
                "fields": FIELDS_FILE,
            },
            "command": " ".join(["pipeline"] + sys.argv[1:]) if sys.argv and "pipeline" in sys.argv[0] else None,
        }
        (tmp / "summary.json").write_text(
            json.dumps(summary, indent=2, sort_keys=True, default=_json_default) + "\n", encoding="utf-8"
        )
    return out


def write_simulation(
    result: SimulationResult | NetworkResult,
    cfg: SimulationConfig | NetworkConfig,
    out_dir: str | Path,
    csv: bool = False,
) -> Path:
    """Write the files of a finished (in-memory) run to ``out_dir`` (replacing it only when
    complete); ``result`` may also be the :class:`pipeline.runs.Result` of
    :func:`pipeline.simulate`. ``csv`` adds the CSV export of the tables. A network writes
    one folder per vessel (:func:`write_network`)."""
    result = getattr(result, "arrays", result)
    if isinstance(cfg, NetworkConfig):
        assert isinstance(result, NetworkResult)
        return write_network(result, cfg, out_dir, csv)
    assert isinstance(result, SimulationResult)
    out = Path(out_dir)
    with atomic_directory(out) as tmp:
        _write_result(result, tmp)
        _write_metadata(result, cfg, tmp)
        if csv:
            export_tables(tmp)
    return out


def run_simulation(
    cfg: SimulationConfig | NetworkConfig, out_dir: str | Path, progress=None, csv: bool = False
) -> SimulationResult | NetworkResult:
    """Run a configuration with its outputs streamed to ``out_dir`` as it goes (memory flat
    in the duration; the folder appears, or replaces an earlier one, only when complete).

    Returns the result, whose arrays hold only the last two periods
    (:meth:`pipeline.model.Simulation.run`). A network runs in memory and is written at the
    end (:func:`write_network`)."""
    from .model import NetworkSimulation, make_simulation

    if isinstance(cfg, NetworkConfig):
        res = NetworkSimulation(cfg.problem, cfg.numerics, cfg.cells, cfg.options).run(progress=progress)
        write_network(res, cfg, out_dir, csv)
        return res

    out = Path(out_dir)
    with atomic_directory(out) as tmp:
        sim = make_simulation(cfg.problem, cfg.numerics, cfg.options)
        result = sim.run(progress=progress, output=FolderOutput(tmp))
        _write_metadata(result, cfg, tmp)
        if csv:
            export_tables(tmp)
    return result


# -- experiment folders ------------------------------------------------------------------------
def metrics_document(run: ExperimentRun) -> dict[str, Any]:
    """The content of ``metrics.json`` (deterministic)."""
    exp = run.experiment
    cal = {k: v for k, v in run.calibration.items() if k != "conventions"}
    checkout = Path(__file__).resolve().parent.parent
    path = Path(exp.path).resolve()
    return {
        "experiment": exp.name,
        "experiment_file": str(path.relative_to(checkout)) if path.is_relative_to(checkout) else str(path),
        "title": exp.title,
        "question": exp.question,
        "paper": exp.paper,
        "inputs": exp.inputs,
        "datasets": {
            name: {
                "citation": d.citation,
                "kinds": sorted(
                    (set(d.facts["kind"]) if len(d.facts) else set())
                    | {k for cols in d.series_kinds.values() for k in cols.values() if k != "row"}
                ),
            }
            for name, d in sorted(run.datasets.items())
        },
        "calibration": cal,
        "metrics": run.metrics,
        "passed": all(m["passed"] is not False for m in run.metrics),
        "as_declared": all(m["as_declared"] for m in run.metrics),
        "periodic_tolerance": exp.periodic_tolerance,
        "transient": exp.transient or None,
        "figure": exp.figure or None,
        "regime": {label: _regime(res) for label, res in sorted(run.results.items())},
        "warnings": {label: res.warnings for label, res in sorted(run.results.items()) if res.warnings},
        "periodicity": {label: res.periodicity for label, res in sorted(run.results.items())},
        "verification": {label: res.verification for label, res in sorted(run.results.items())},
        "provenance": run.provenance,
        "configurations": {
            k: network_sections(c) if isinstance(c, NetworkConfig) else resolved_sections(c)
            for k, c in sorted(run.configs.items())
        },
    }


def _regime(res: SimulationResult | NetworkResult) -> dict:
    """A run's regime: one vessel's, or a network's per vessel."""
    if isinstance(res, NetworkResult):
        return {name: v.regime for name, v in res.vessels.items()}
    return res.regime


def _json_default(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, Path):
        return str(x)
    raise TypeError(type(x).__name__)


def write_experiment(run: ExperimentRun, folder: Path) -> None:
    """Write the experiment's folder (replacing an earlier one only when complete).

    Besides ``metrics.json`` and the simulations, the folder holds ``run.json`` (this run's
    id, which names its recordings) and, under ``measured/``, the dataset series the metrics
    compared with (SI, canonical columns, with their kind and source), so that recordings can
    be rebuilt from the folder alone.
    """
    stage_experiment(run, folder).commit()


def stage_experiment(run: ExperimentRun, folder: Path) -> StagedDirectory:
    """Write the experiment's folder beside ``folder`` (:func:`write_experiment`) without
    putting it in place: the caller adds the recordings and the figure to ``.path`` and then
    commits it, so that an interrupted ``pipeline run`` never leaves an incomplete folder
    where a complete one stood."""
    staged = StagedDirectory(folder)
    try:
        _write_experiment_files(run, staged.path)
    except BaseException:
        staged.discard()
        raise
    return staged


def _write_experiment_files(run: ExperimentRun, tmp: Path) -> None:
    for label, res in run.results.items():
        write_simulation(res, run.configs[label], tmp / label)
    measured = {}
    for m in run.experiment.metrics:
        if m.extract == "series_error":
            ds = run.datasets[m.args["dataset"]]
            file = m.args["file"]
            datums = ds.series_datums.get(file, {})
            gauge = [c for c, d in datums.items() if d == "gauge"]
            # a gauge pressure is placed as judged, on the simulation's datum (p - p_ref)
            key = f"{ds.name}__{Path(file).stem}" + (f"__{m.simulation}" if gauge else "")
            if key not in measured:
                (tmp / "measured").mkdir(exist_ok=True)
                frame = ds.series[file].copy()
                meta: dict[str, Any] = {
                    "dataset": ds.name,
                    "file": file,
                    "citation": ds.citation,
                    "kinds": ds.series_kinds.get(file, {}),
                    "datums": {c: ("reference" if d == "gauge" else d) for c, d in datums.items()},
                }
                if gauge:
                    p_ref = resolve(run.results, str(m.simulation)).problem.vessel.reference_pressure_pa
                    frame[gauge] -= p_ref
                    meta["simulation"] = m.simulation
                    meta["placed"] = f"gauge pressures {gauge} less reference_pressure_pa = {p_ref:.6g} Pa"
                _write_csv(tmp / "measured" / f"{key}.csv", list(frame.columns), frame.to_numpy(dtype=float))
                measured[key] = meta
    measured.update(_write_aligned(run, tmp))
    (tmp / "run.json").write_text(
        json.dumps({"run_id": str(uuid.uuid4()), "measured": measured}, indent=2, sort_keys=True) + "\n"
    )
    doc = metrics_document(run)
    (tmp / METRICS_FILE).write_text(json.dumps(doc, indent=2, sort_keys=True, default=_json_default) + "\n")
    (tmp / "timing.json").write_text(json.dumps(run.timings_s, indent=2, sort_keys=True) + "\n")


def _write_aligned(run: ExperimentRun, tmp: Path) -> dict[str, dict]:
    """The reference cycles the benchmark metrics compared with, placed as judged beside
    each simulation: on the simulation's last cycle (times are phases within it), pressures
    relative to its p_ref, the radius change from the simulation's own cycle minimum (so it
    draws beside η), and any other series of the dataset aligned on the same reference (the
    benchmark's 1D scheme) placed the same way. One CSV per (dataset file, simulation)."""
    out: dict[str, dict] = {}
    by_ref: dict[tuple[str, str], dict[str, Any]] = {}
    for (cand, dataset, file), al in sorted(run.aligned.items()):
        by_ref.setdefault((dataset, file), {})[cand] = al
    for (dataset, file), cands in by_ref.items():
        ds = run.datasets[dataset]
        others = {c[5:]: al for c, al in cands.items() if c.startswith("file:")}
        for label, al in cands.items():
            if label.startswith("file:"):
                continue
            res: Any = resolve(run.results, label)  # a simulation, or a site of a network
            period = res.problem.period_s or res.numerics.duration_s
            eta_min = float(res.probes["eta_mid_m"][last_period(res.time_s, period)].min())
            phase = np.mod(al.time_s + al.shift_s, period)
            for name, series, series_file in [(Path(file).stem, al.reference, file)] + [
                (Path(f).stem, o.candidate, f) for f, o in sorted(others.items())
            ]:
                key = f"{dataset}__{name}__{label.replace('/', '__').replace('@', '_at_')}"
                cols = {
                    "time_s": phase,
                    "pressure_mid_pa": series["pressure_mid_abs_pa"] - al.p_ref_pa,
                    "flow_mid_m3_s": series["flow_mid_m3_s"],
                    "eta_mid_m": series["radius_change_mid_m"] + eta_min,
                }
                if "pressure_drop_pa" in series:
                    cols["pressure_drop_pa"] = series["pressure_drop_pa"]
                (tmp / "measured").mkdir(exist_ok=True)
                _write_csv(tmp / "measured" / f"{key}.csv", list(cols), np.column_stack(list(cols.values())))
                kinds = ds.series_kinds.get(series_file, {})
                models = ds.series_models.get(series_file, {})
                out[key] = {
                    "dataset": ds.name,
                    "file": series_file,
                    "citation": ds.citation,
                    "kinds": {c: kinds.get("flow_mid_m3_s", "simulated") for c in cols if c != "time_s"},
                    "model": models.get("flow_mid_m3_s"),
                    "simulation": label,
                    "aligned_on": f"{file} (mid-vessel flow), shift {al.shift_s:.6g} s"
                    + ("" if al.shift_from is None else f" (fitted once, on {al.shift_from.removeprefix('file:')})"),
                    "placed": f"gauge pressure less reference_pressure_pa = {al.p_ref_pa:.6g} Pa",
                }
    return out


def add_timing(folder: Path, extra: dict) -> None:
    """Add entries to a run folder's ``timing.json`` (rewritten atomically)."""
    path = Path(folder) / TIMING_FILE
    data = json.loads(path.read_text())
    data.update(extra)
    with atomic_file(path) as fh:
        fh.write(json.dumps(data, indent=2, sort_keys=True) + "\n")


def read_metrics(folder: str | Path) -> dict[str, Any]:
    """The ``metrics.json`` of a finished experiment folder, checked: one line naming the file
    and what is wrong for a missing, truncated, binary or malformed file."""
    path = Path(folder) / METRICS_FILE
    try:
        doc = json.loads(path.read_bytes().decode("utf-8"))
    except FileNotFoundError:
        raise ConfigError(path, "file", str(path), "a finished run (pipeline run first)") from None
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise ConfigError(path, "syntax", str(exc)[:80], "the valid JSON pipeline run writes") from None
    except OSError as exc:
        raise ConfigError(path, "file", str(path), f"a readable file ({exc.strerror})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("metrics"), list):
        raise ConfigError(path, "metrics", type(doc).__name__, "an object with a list of metrics")
    for n, m in enumerate(doc["metrics"]):
        if not isinstance(m, dict) or not isinstance(m.get("id"), str):
            raise ConfigError(path, f"metrics #{n + 1}", m, "a metric with an id")
        value = m.get("value")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(path, f"metrics {m['id']} value", value, "a finite number")
        if m.get("passed") not in (True, False, None):
            raise ConfigError(path, f"metrics {m['id']} passed", m.get("passed"), "true, false or null")
        for key, types, what in _METRIC_FIELDS:
            if key in m and not isinstance(m[key], types):
                raise ConfigError(path, f"metrics {m['id']} {key}", m[key], what)
        if m.get("passed") is not None:  # a judged metric says what it was judged against
            for key in ("unit", "threshold", "threshold_unit"):
                if key not in m:
                    raise ConfigError(path, f"metrics {m['id']} {key}", MISSING, "what a judged metric carries")
    for key in ("experiment", "configurations"):
        if key not in doc:
            raise ConfigError(path, key, MISSING, f"the {key} of the run")
    if not isinstance(doc["experiment"], str) or not isinstance(doc["configurations"], dict):
        raise ConfigError(path, "experiment/configurations", MISSING, "a name and a table of configurations")
    return doc


#: the keys of a metric in metrics.json, their types and what they are (read_metrics)
_METRIC_FIELDS: tuple[tuple[str, type | tuple[type, ...], str], ...] = (
    ("unit", str, "a unit (a string)"),
    ("threshold_unit", (str, type(None)), "a unit (a string) or null"),
    ("threshold", (int, float, list, type(None)), "a number, an interval or null"),
    ("known_gap", (str, type(None)), "a string: why the model misses (or null)"),
    ("threshold_reason", (str, type(None)), "a string"),
    ("description", (str, type(None)), "a string"),
    ("role", str, "verification, consistency or validation"),
    ("simulation", (str, type(None)), "a simulation label"),
    ("reference", (dict, type(None)), "a table with value, unit, kind and source"),
    ("args", (dict, type(None)), "a table of extractor arguments"),
)


def check_metrics(folder: Path) -> list[dict[str, Any]]:
    """The metrics of a finished experiment folder that failed or whose verdict differs from
    what the experiment file declares (empty: all passed)."""
    return [m for m in read_metrics(folder)["metrics"] if m["passed"] is False or not m.get("as_declared", True)]


# -- reading a finished run (recordings, report) -------------------------------------------------
@dataclass
class SimulatedRun:
    """One simulation of the run, as written by ``pipeline simulate``."""

    label: str
    time_s: np.ndarray
    probes: dict[str, np.ndarray]
    r_m: np.ndarray
    vz_mid_m_s: np.ndarray  # (n_t, n_r)
    r_mid_m: np.ndarray  # (n_t, n_r): the physical radius of the profile nodes
    vr_mid_m_s: np.ndarray
    z_m: np.ndarray
    eta_zt_m: np.ndarray  # (n_t, n_z + 1)
    radius_m: float
    thickness_m: float
    period_s: float

    def last_cycle(self) -> np.ndarray:
        return last_period(self.time_s, self.period_s)

    def in_last_cycle(self, t_s: np.ndarray) -> np.ndarray:
        """Times of a measured cycle (read modulo the period) placed in the last simulated cycle [s]."""
        return self.time_s[-1] - self.period_s + np.mod(t_s, self.period_s)


@dataclass
class Reference:
    """A reported or measured number drawn beside a simulated series."""

    name: str
    value: float
    unit: str
    kind: str
    source: str
    simulation: str
    column: str


@dataclass
class MeasuredSeries:
    """A time series of a dataset drawn beside the simulations: measured, digitised,
    reconstructed, or computed by another model (kind "simulated", with its ``model``)."""

    name: str
    time_s: np.ndarray
    values: np.ndarray
    column: str
    kind: str
    source: str
    model: str | None = None
    simulation: str | None = None  # the simulation it is placed beside (its last cycle)

    @property
    def group(self) -> str:
        """ "reference" for the results of another model, "measured" otherwise."""
        return "reference" if self.kind == "simulated" else "measured"


@dataclass
class RunContent:
    """Everything a recording of one experiment run holds."""

    experiment: str
    run_id: str
    folder: Path
    metrics: dict
    simulations: dict[str, SimulatedRun]
    references: list[Reference] = field(default_factory=list)
    measured: list[MeasuredSeries] = field(default_factory=list)


def _period(folder: Path, cfg: dict) -> float:
    """The forcing's period, as the simulation wrote it (else the duration), or a
    :class:`ConfigError` naming ``summary.json`` when it is damaged."""
    path = folder / "summary.json"
    try:
        summary = json.loads(path.read_bytes().decode("utf-8"))
    except FileNotFoundError:
        raise ConfigError(path, "file", MISSING, "the summary.json a finished simulation writes") from None
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise ConfigError(path, "syntax", str(exc)[:80], "the valid JSON a finished simulation writes") from None
    periodicity = summary.get("periodicity") if isinstance(summary, dict) else None
    if not isinstance(periodicity, dict):
        raise ConfigError(path, "periodicity", MISSING, "the periodicity table a finished simulation writes")
    period = periodicity.get("period_s")
    if period is None:
        return _positive(folder / "config.resolved.toml", "[numerics] duration_s", cfg["numerics"].get("duration_s"))
    return _positive(path, "periodicity period_s", period)


def _positive(path: Path, fld: str, value: Any) -> float:
    """``value`` as a positive finite number, or a :class:`ConfigError` naming the file."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
        raise ConfigError(path, fld, value if value is not None else MISSING, "a positive number")
    return float(value)


def _check_layout(folder: Path) -> None:
    """Refuse, with one line saying how to redo it, a simulation folder of the CSV layout
    written before the Parquet/netCDF one."""
    if (folder / "probes.csv").is_file() and not (folder / PROBES_FILE).is_file():
        raise ConfigError(
            folder,
            "layout",
            "probes.csv, profiles_mid.csv, fields.npz (written before pipeline 0.2)",
            f"{PROBES_FILE}, {PROFILES_FILE} and {FIELDS_FILE}: run it again "
            f"(`pipeline run NAME`, or `pipeline simulate {folder / 'config.resolved.toml'} --out {folder}`)",
        )


def _read_fields(folder: Path, names: tuple[str, ...]) -> dict[str, np.ndarray]:
    """Variables of ``fields.nc`` as arrays (scipy's reader: no xarray needed here), or a
    :class:`ConfigError` naming the file."""
    from scipy.io import netcdf_file

    path = folder / FIELDS_FILE
    try:
        with netcdf_file(path, "r", mmap=False) as nc:
            return {k: np.array(nc.variables[k].data, dtype=float) for k in names}
    except (OSError, ValueError, KeyError, TypeError, IndexError) as exc:
        raise ConfigError(path, "file", type(exc).__name__, "the netCDF fields a finished run writes") from None


def read_simulation_tables(folder: str | Path) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """The probes and the long-form profiles of a simulation folder, checked: a
    :class:`ConfigError` naming the file that is missing, damaged or holds non-finite
    values (a finished run writes none)."""
    from .tables import read_table

    folder = Path(folder)
    _check_layout(folder)
    cols: dict[str, np.ndarray] = {}
    prof: dict[str, np.ndarray] = {}
    for name, target in ((PROBES_FILE, cols), (PROFILES_FILE, prof)):
        if not (folder / name).is_file():
            raise ConfigError(folder / name, "file", MISSING, f"the {name} a finished simulation writes")
        try:
            target.update(read_table(folder / name))
        except (OSError, ValueError) as exc:  # pyarrow's ArrowInvalid is a ValueError
            raise ConfigError(folder / name, "file", str(exc)[:80], "the Parquet table a finished run writes") from None
        for col, values in target.items():
            bad = ~np.isfinite(values)
            if bad.any():
                i = int(np.argmax(bad))
                raise ConfigError(
                    folder / name,
                    f"{col} (row {i + 1})",
                    float(values[i]),
                    "finite values (a finished run writes no NaN)",
                )
    for name, table, required in ((PROBES_FILE, cols, PROBES_REQUIRED), (PROFILES_FILE, prof, PROFILES_REQUIRED)):
        missing = [c for c in required if c not in table]
        if missing:
            raise ConfigError(folder / name, f"column {missing[0]}", MISSING, "the columns a finished run writes")
    t = cols["time_s"]
    if t.size < 1 or (t.size > 1 and not np.all(np.diff(t) > 0)):
        raise ConfigError(folder / PROBES_FILE, "time_s", "not increasing", "output times that increase")
    if prof["time_s"].size > 1 and not np.all(np.diff(prof["time_s"]) >= 0):
        raise ConfigError(folder / PROFILES_FILE, "time_s", "decreasing", "rows in the order of the output times")
    return cols, prof


#: the columns every simulation's tables hold (a network's vessels hold these too)
PROBES_REQUIRED = (
    "time_s",
    "eta_mid_m",
    "pressure_inlet_pa",
    "pressure_mid_pa",
    "pressure_outlet_pa",
    "flow_inlet_m3_s",
    "flow_mid_m3_s",
    "flow_outlet_m3_s",
)
PROFILES_REQUIRED = ("time_s", "r_m", "vz_m_s", "vr_m_s")


def _load_sims(folder: Path, label: str) -> dict[str, SimulatedRun]:
    """One simulation's runs by label: itself, or for a network each vessel as
    ``"<label>/<vessel>"`` (its folder ``vessels/<vessel>/``)."""
    if not (folder / "vessels").is_dir():
        return {label: _load_sim(folder, label)}
    if not (folder / "config.resolved.toml").is_file():
        raise ConfigError(
            folder / "config.resolved.toml", "file", MISSING, "the config.resolved.toml a finished simulation writes"
        )
    cfg = read_toml(folder / "config.resolved.toml", "the resolved configuration of a finished run")
    if not isinstance(cfg.get("vessel"), list):  # a single vessel's folder that holds a vessels/ of its own
        return {label: _load_sim(folder, label)}
    out = {}
    for t in cfg["vessel"]:
        name = t["name"]
        v = {"radius_m": t.get("radius_m", t.get("inlet_radius_m"))}
        v["wall_thickness_m"] = t.get("wall_thickness_m", t.get("inlet_wall_thickness_m"))
        out[f"{label}/{name}"] = _load_sim(folder / "vessels" / name, f"{label}/{name}", {**cfg, "vessel": v}, folder)
    return out


def _load_sim(folder: Path, label: str, cfg: dict | None = None, top: Path | None = None) -> SimulatedRun:
    """One simulation's files (or one vessel's of a network: ``cfg`` its configuration with
    that vessel's radius and thickness, ``top`` the network's folder), or a
    :class:`ConfigError` naming the file that is missing, damaged or holds non-finite values
    (a finished run writes none)."""
    _check_layout(folder)
    names = (PROBES_FILE, PROFILES_FILE, FIELDS_FILE) + (() if cfg is not None else ("config.resolved.toml",))
    for name in names:
        if not (folder / name).is_file():
            raise ConfigError(folder / name, "file", MISSING, f"the {name} a finished simulation of the run writes")
    if cfg is None:
        cfg_file = folder / "config.resolved.toml"
        cfg = read_toml(cfg_file, "the resolved configuration of a finished run")
        vessel = cfg.get("vessel")
        if not isinstance(vessel, (dict, list)):
            raise ConfigError(cfg_file, "[vessel]", MISSING, "the vessel table a finished simulation writes")
        if not isinstance(cfg.get("numerics"), dict):
            raise ConfigError(cfg_file, "[numerics]", MISSING, "the numerics table a finished simulation writes")
        if isinstance(vessel, dict):
            radius = _positive(cfg_file, "[vessel] radius_m", vessel.get("radius_m"))
            thickness = _positive(cfg_file, "[vessel] wall_thickness_m", vessel.get("wall_thickness_m"))
        else:  # a network ([[vessel]]): each vessel's geometry is read with its own folder
            radius = thickness = math.nan
    else:  # one vessel of a network: its geometry as the network's folder gave it
        radius = float(cfg["vessel"]["radius_m"])
        thickness = float(cfg["vessel"]["wall_thickness_m"])
    cols, prof = read_simulation_tables(folder)
    fields = _read_fields(folder, ("r_m", "z_m", "eta_zt_m"))
    t = cols["time_s"]
    nt = t.size
    r = fields["r_m"]
    if r.ndim != 1 or r.size < 2 or not np.all(np.diff(r) > 0) or fields["z_m"].ndim != 1:
        raise ConfigError(folder / FIELDS_FILE, "r_m/z_m", r.shape, "increasing radial and axial coordinates")
    if prof["vz_m_s"].size != nt * r.size:
        raise ConfigError(folder / PROFILES_FILE, "rows", prof["vz_m_s"].size, f"{nt} x {r.size} rows (times x radii)")
    if fields["eta_zt_m"].size != nt * fields["z_m"].size:
        raise ConfigError(
            folder / FIELDS_FILE, "eta_zt_m", fields["eta_zt_m"].shape, f"{nt} x {fields['z_m'].size} (times x nodes)"
        )
    cols["pressure_drop_pa"] = cols["pressure_inlet_pa"] - cols["pressure_outlet_pa"]
    return SimulatedRun(
        label=label,
        time_s=t,
        probes=cols,
        r_m=r,
        vz_mid_m_s=prof["vz_m_s"].reshape(nt, r.size),
        r_mid_m=prof["r_m"].reshape(nt, r.size),
        vr_mid_m_s=prof["vr_m_s"].reshape(nt, r.size),
        z_m=fields["z_m"],
        eta_zt_m=fields["eta_zt_m"].reshape(nt, -1),
        radius_m=radius,
        thickness_m=thickness,
        period_s=_period(top or folder, cfg),
    )


def open_fields(folder: str | Path):
    """The fields of a simulation folder as a labelled :class:`xarray.Dataset`: coordinates
    ``time_s``, ``field_time_s`` [s], ``z_m``, ``zc_m``, ``r_m`` [m]; variables
    ``eta_zt_m`` (time_s, z_m), ``eta_m``, ``pressure_pa`` (field_time_s, z_m),
    ``vz_m_s`` (field_time_s, r_m, zc_m), ``vr_m_s`` (field_time_s, r_m, z_m), each with its
    ``units`` attribute (docs/formats.md)."""
    import xarray as xr

    folder = Path(folder)
    _check_layout(folder)
    return xr.open_dataset(folder / FIELDS_FILE, engine="scipy")


def _measured_table(path: Path) -> dict[str, np.ndarray]:
    """A measured series the run placed beside its simulations, checked whole (a regular
    file, numeric rows, finite values, a time column)."""
    if not path.is_file():
        raise ConfigError(path, "file", MISSING, "the measured series a finished run writes")
    try:
        data = read_csv(path)
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise ConfigError(path, "rows", str(exc)[:80], "the numeric CSV a finished run writes") from None
    if "time_s" not in data or len(data) < 2:
        raise ConfigError(path, "columns", sorted(data), "time_s and at least one measured column")
    for col, values in data.items():
        if not np.all(np.isfinite(values)):
            raise ConfigError(path, col, "NaN or infinite", "finite values (a finished run writes no NaN)")
    if data["time_s"].size < 1:  # times of an aligned cycle are phases: not monotone after the wrap
        raise ConfigError(path, "rows", 0, "the rows of the measured series")
    return data


def load_run(folder: str | Path) -> RunContent:
    """Read a finished experiment folder (``runs/<experiment>``)."""
    folder = Path(folder)
    doc = read_metrics(folder)
    try:
        run_info = json.loads((folder / RUN_FILE).read_text())
    except FileNotFoundError:
        raise ConfigError(folder / RUN_FILE, "file", MISSING, "a finished run folder (run.json)") from None
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise ConfigError(folder / RUN_FILE, "syntax", str(exc)[:80], "the valid JSON pipeline run writes") from None
    if not isinstance(run_info, dict) or not isinstance(run_info.get("run_id"), str):
        raise ConfigError(folder / RUN_FILE, "run_id", MISSING, "the run id pipeline run writes")
    sims = {k: v for label in sorted(doc["configurations"]) for k, v in _load_sims(folder / label, label).items()}
    refs = []
    specs = {m["id"]: m for m in doc["metrics"]}
    for mid, m in specs.items():
        ref = m.get("reference")
        col = (m.get("args") or {}).get("column")
        # drawn beside a probe only when it is a value of that probe (same unit), not e.g. a lag
        if ref and col and m.get("simulation") in sims and ref["unit"] == m["unit"] == unit_of_column(col):
            refs.append(Reference(mid, ref["value"], ref["unit"], ref["kind"], ref["source"], m["simulation"], col))
    measured = []
    info = run_info.get("measured", {})
    if not isinstance(info, dict):
        raise ConfigError(folder / RUN_FILE, "measured", info, "a table of the measured series the metrics used")
    for key, meta in sorted(info.items()):
        if not isinstance(meta, dict) or not isinstance(meta.get("citation"), str):
            raise ConfigError(folder / RUN_FILE, f"measured {key}", meta, "a table with dataset, file and citation")
        if not isinstance(meta.setdefault("kinds", {}), dict):
            raise ConfigError(folder / RUN_FILE, f"measured {key} kinds", meta["kinds"], "a table of column kinds")
        data = _measured_table(folder / "measured" / f"{key}.csv")
        t = data["time_s"]
        for col in data:
            if col != "time_s":
                kind = meta["kinds"].get(col, "measured")
                measured.append(
                    MeasuredSeries(
                        f"{key}/{col}",
                        t,
                        np.asarray(data[col], float),
                        col,
                        kind,
                        meta["citation"],
                        meta.get("model"),
                        meta.get("simulation"),
                    )
                )
    return RunContent(doc["experiment"], run_info["run_id"], folder, doc, sims, refs, measured)
