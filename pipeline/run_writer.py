"""Writing run folders: a simulation's files as the run goes, a network's, and an
experiment's folder staged beside its final place (:mod:`pipeline.runfolder` owns the format
and reads it; this module writes it from the model's results, so it is the one that imports
the model and the configuration).

The files and their columns are in :mod:`pipeline.runfolder` and docs/formats.md.
"""

from __future__ import annotations

import json
import math
import platform
import shutil
import sys
import uuid
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import __version__
from .atomic import StagedDirectory, atomic_directory, atomic_file
from .config import NetworkConfig, SimulationConfig, network_sections, network_toml, resolved_sections, to_toml
from .metrics import last_period
from .model import SimulationResult
from .model import parameters as par
from .runfolder import (
    FIELDS_FILE,
    METRICS_FILE,
    PROBES_FILE,
    PROFILE_COLUMNS,
    PROFILES_FILE,
    TIMING_FILE,
    export_tables,
)
from .sites import resolve
from .tables import write_csv as _write_csv

if TYPE_CHECKING:  # pragma: no cover  (outcome imports the datasets, and so pandas)
    from .model import NetworkResult
    from .outcome import ExperimentRun

__all__ = [
    "FolderOutput",
    "run_simulation",
    "write_simulation",
    "write_network",
    "derived_quantities",
    "metrics_document",
    "write_experiment",
    "stage_experiment",
    "add_timing",
]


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


class FolderOutput:
    """The outputs of a run written to a simulation folder as the run goes (a
    :class:`pipeline.model.outputs.RunOutput`): ``probes.parquet`` and
    ``profiles_mid.parquet`` in row groups, ``fields.nc`` from its spills at the end.

    Parameters
    ----------
    folder : Path
        The folder (a temporary one: :func:`run_simulation` renames it when complete).
    in_memory : bool
        The run is already in memory (a finished result): ``fields.nc`` is written from its
        rows without spill files.
    """

    def __init__(self, folder: Path, in_memory: bool = False) -> None:
        self.folder = Path(folder)
        self.in_memory = in_memory
        self.field_steps: list[int] = []

    def begin(self, layout) -> None:
        from .netcdf import NetCDFStream
        from .tables import TableStream

        self.probes = TableStream(self.folder / PROBES_FILE, layout.columns)
        # the velocities' doubles barely compress (7 %): stored plain, at half the writing time
        self.profiles = TableStream(self.folder / PROFILES_FILE, PROFILE_COLUMNS, uncompressed=PROFILE_COLUMNS[2:])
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
            spill=not self.in_memory,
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
        self.rows_of_columns(
            [block.probes[:, i] for i in range(block.probes.shape[1])],
            block.vz_mid_m_s,
            block.vr_mid_m_s,
            block.r_mid_m,
            block.eta_zt_m,
        )

    def rows_of_columns(self, probes: list, vz_mid_m_s, vr_mid_m_s, r_mid_m, eta_zt_m) -> None:
        """:meth:`rows` of a block whose probes are given as their columns (``time_s`` first)."""
        self.probes.append_columns(probes)
        t = np.asarray(probes[0], dtype=float)
        nr = vz_mid_m_s.shape[1]
        # the profiles' long form (a time's radii in turn), by column
        self.profiles.append_columns([np.repeat(t, nr), r_mid_m, vz_mid_m_s, vr_mid_m_s])
        self.fields.append("time_s", t)
        self.fields.append("eta_zt_m", eta_zt_m)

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
    from .model.outputs import OutputLayout

    out = FolderOutput(tmp, in_memory=True)
    columns = tuple(result.probes)
    out.begin(OutputLayout(columns, result.r_m, result.z_m, result.zc_m))
    nt = result.time_s.size
    r_mid = np.broadcast_to(result.r_m, (nt, result.r_m.size)) if result.r_mid_m is None else result.r_mid_m
    out.rows_of_columns(
        [result.probes[c] for c in columns], result.vz_mid_m_s, result.vr_mid_m_s, r_mid, result.eta_zt_m
    )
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


def _copy_tables(ends: dict, tmp: Path) -> dict[str, str]:
    """Copy every end's table beside the resolved configuration: end key ("inlet",
    "aorta.outlet", ...) -> the copy's file name."""
    names = {}
    for key, spec in ends.items():
        if spec.file is not None:
            names[key] = f"{key.replace('.', '_')}.csv"
            shutil.copyfile(spec.file, tmp / names[key])
    return names


def _header(cfg: SimulationConfig | NetworkConfig) -> str:
    header = f"Resolved configuration written by pipeline {__version__}"
    return header + (f" from {cfg.source}" if cfg.source is not None else "")


def _versions() -> dict[str, Any]:
    """What every summary.json begins with: versions, and the command that wrote it."""
    return {
        "pipeline_version": __version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "command": " ".join(["pipeline"] + sys.argv[1:]) if sys.argv and "pipeline" in sys.argv[0] else None,
    }


def _write_metadata(result: SimulationResult, cfg: SimulationConfig, tmp: Path) -> None:
    """``config.resolved.toml`` (with copies of its tables) and ``summary.json``."""
    ends = {"inlet": cfg.inlet, "outlet": cfg.outlet}
    names = _copy_tables(ends, tmp)
    sections = resolved_sections(cfg, names)
    (tmp / "config.resolved.toml").write_text(to_toml(sections, _header(cfg)), encoding="utf-8")
    summary = {
        **_versions(),
        "derived": {
            k: (v if math.isfinite(v) else None)
            for k, v in derived_quantities(cfg, result.regime.get("pressure_scale_pa")).items()
        },
        "numerics": sections["numerics"],
        "steps": result.steps,
        "wall_time_s": result.wall_time_s,
        "periodicity": result.periodicity,
        "regime": result.regime,
        "verification": getattr(result, "verification", {}),
        "formulation": cfg.options.formulation,
        "warnings": result.warnings,
        "tables_sha256": {k: spec.sha256 for k, spec in ends.items() if spec.sha256},
        "files": {"probes": PROBES_FILE, "profiles": PROFILES_FILE, "fields": FIELDS_FILE},
    }
    (tmp / "summary.json").write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n", encoding="utf-8")


def write_network(result: NetworkResult, cfg: NetworkConfig, out_dir: str | Path, csv: bool = False) -> Path:
    """Write a network run: ``vessels/<name>/`` with one vessel's files (probes, with
    ``eta_inlet_m`` and ``eta_outlet_m`` besides the single vessel's columns, profiles and
    fields; their CSV export with ``csv``), and at the top the resolved configuration, its
    tables and summary.json with the network's description (``network``: the junction law and
    every vessel's parent, children, cells, radial nodes, length, radii, end conditions and
    regime)."""
    out = Path(out_dir)
    with atomic_directory(out) as tmp:
        for name, vr in result.vessels.items():
            folder = tmp / "vessels" / name
            folder.mkdir(parents=True)
            _write_result(vr, folder)  # type: ignore[arg-type]
            if csv:
                export_tables(folder)
        names = _copy_tables(cfg.ends, tmp)
        sections = network_sections(cfg, names)
        (tmp / "config.resolved.toml").write_text(network_toml(sections, _header(cfg)), encoding="utf-8")
        pr = cfg.problem
        vessels = []
        for s in pr.segments:
            vessels.append(
                {
                    "name": s.name,
                    "parent": s.parent,
                    "children": list(pr.children[s.name]),
                    "cells": int(cfg.cells[s.name]),
                    "radial_nodes": int(cfg.radial_nodes[s.name]),
                    "length_m": s.vessel.length_m,
                    "inlet_radius_m": s.vessel.radius_m,
                    "outlet_radius_m": s.radius_out_m,
                    "inlet_condition": None if s.inlet is None else s.inlet.name,
                    "outlet_condition": None if s.outlet is None else s.outlet.name,
                    "wave_speed_m_s": par.wave_speed_m_s(s.vessel, pr.fluid),
                    "regime": result.vessels[s.name].regime,
                    "verification": result.vessels[s.name].verification,
                }
            )
        summary = {
            **_versions(),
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
            "verification": result.verification,
            "formulation": cfg.options.formulation,
            "warnings": result.warnings,
            "tables_sha256": {k: spec.sha256 for k, spec in cfg.ends.items() if spec.sha256},
            "files": {
                "vessels": "vessels/<name>/",
                "probes": PROBES_FILE,
                "profiles": PROFILES_FILE,
                "fields": FIELDS_FILE,
            },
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
        from .model import NetworkResult  # on first use: a single vessel's run does not import the network's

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
    from .model import make_simulation

    if isinstance(cfg, NetworkConfig):
        from .model import make_network_simulation  # on first use: the network's modules

        res = make_network_simulation(
            cfg.problem, cfg.numerics, cfg.cells, cfg.options, cfg.periodic_solution, cfg.radial_nodes
        ).run(progress=progress)
        res.warnings[:0] = cfg.notes
        write_network(res, cfg, out_dir, csv)
        return res

    out = Path(out_dir)
    with atomic_directory(out) as tmp:
        sim = make_simulation(cfg.problem, cfg.numerics, cfg.options)
        result = sim.run(progress=progress, output=FolderOutput(tmp))
        result.warnings[:0] = cfg.notes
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
    if isinstance(res, SimulationResult):
        return res.regime
    return {name: v.regime for name, v in res.vessels.items()}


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
                # the file's flow column, at whichever site it was recorded (a junction's is
                # the parent's outlet flow)
                flow = next((c for c in (f"flow_{s}_m3_s" for s in ("mid", "outlet", "inlet")) if c in kinds), "")
                out[key] = {
                    "dataset": ds.name,
                    "file": series_file,
                    "citation": ds.citation,
                    "kinds": {c: kinds.get(flow, "simulated") for c in cols if c != "time_s"},
                    "model": models.get(flow),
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
