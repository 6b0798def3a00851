"""The run folder: its format (file names, columns, units) and its one reader, which checks a
finished folder whole before any consumer uses it (the writer is :mod:`pipeline.run_writer`).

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
later stages add: ``recording.rrd``, ``recording.mcap``, ``figure.png``, ``judged.png``,
``network-<label>.png`` (the first network simulation of each tree).

Recordings, the report and ``pipeline check`` read a run folder only through
:func:`load_run` and :func:`read_metrics`. A simulation folder of the CSV layout written
before (``probes.csv`` without ``probes.parquet``) is refused with one line saying how to
redo it. The formats are in docs/formats.md.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import MISSING, ConfigError, read_toml
from .metrics import last_period
from .tables import read_csv
from .units import unit_of_column

__all__ = [
    "PROBES_FILE",
    "PROFILES_FILE",
    "FIELDS_FILE",
    "METRICS_FILE",
    "RUN_FILE",
    "TIMING_FILE",
    "RECORDING_FILES",
    "PROBES_REQUIRED",
    "PROFILES_REQUIRED",
    "export_tables",
    "read_simulation_tables",
    "open_fields",
    "read_metrics",
    "check_metrics",
    "check_recordings",
    "SimulatedRun",
    "Reference",
    "MeasuredSeries",
    "RunContent",
    "load_run",
    "shown_vessels",
]

METRICS_FILE = "metrics.json"
RUN_FILE = "run.json"
TIMING_FILE = "timing.json"

#: the files of a simulation folder that hold its results, and the CSV export of its tables
PROBES_FILE, PROFILES_FILE, FIELDS_FILE = "probes.parquet", "profiles_mid.parquet", "fields.nc"
CSV_EXPORTS = {PROBES_FILE: "probes.csv", PROFILES_FILE: "profiles_mid.csv"}
PROFILE_COLUMNS = ("time_s", "r_m", "vz_m_s", "vr_m_s")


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

    def judged_rows(self) -> list[dict]:
        """The judged numbers with a reference that no probe plot shows (a modulus, a lag, a
        calibrated E): id, value, reference, kind, source, unit, threshold band over the reference
        (for relative comparisons) — drawn over their reference in both recordings."""
        drawn = {r.name for r in self.references}
        out = []
        for m in self.metrics["metrics"]:
            ref = m.get("reference")
            if not ref or m["id"] in drawn or not ref.get("value"):
                continue
            band = None
            thr = m.get("threshold")
            if m["compare"] == "relative_error" and isinstance(thr, (int, float)):
                band = (1.0 - thr, 1.0 + thr)
            elif m["compare"] == "ratio_within" and isinstance(thr, list):
                band = (float(thr[0]), float(thr[1]))
            out.append(
                {
                    "id": m["id"],
                    "value": float(m["value"]),
                    "reference": float(ref["value"]),
                    "unit": m["unit"],
                    "kind": ref["kind"],
                    "source": ref["source"],
                    "band": band,
                    "passed": m["passed"],
                }
            )
        return out


#: the recordings `pipeline record` writes into an experiment folder (all three, or none)
RECORDING_FILES = ("recording.rrd", "recording.mcap", "foxglove-layout.json")
#: how a complete .rrd begins and where its footer's magic stands (Rerun 0.2x–0.4x: the
#: stream header, and a footer that ``rerun rrd verify`` needs; a cut file has none)
_RRD_MAGIC, _RRD_FOOTER = b"RRF2", b"RRF2FOOT"
_MCAP_MAGIC = b"\x89MCAP0\r\n"


def check_recordings(folder: str | Path) -> list[Path]:
    """The recordings of a finished experiment folder, checked: each present, each rrd and
    mcap file whole (its magic at both ends), the layout valid JSON; a
    :class:`ConfigError` naming the file otherwise (``pipeline record`` rebuilds them)."""
    folder = Path(folder)
    redo = f"the recordings `pipeline record {folder}` writes"
    out = []
    for name in RECORDING_FILES:
        path = folder / name
        if not path.is_file():
            raise ConfigError(path, "file", MISSING, redo)
        try:
            with path.open("rb") as fh:
                head = fh.read(8)
                fh.seek(0, os.SEEK_END)
                size = fh.tell()
                fh.seek(max(0, size - 64))
                tail = fh.read()
        except OSError as exc:
            raise ConfigError(path, "file", str(path), f"a readable file ({exc.strerror})") from None
        if name.endswith(".rrd") and not (head.startswith(_RRD_MAGIC) and _RRD_FOOTER in tail):
            raise ConfigError(path, "footer", "missing (a cut or damaged file)", redo)
        if name.endswith(".mcap") and not (head == _MCAP_MAGIC and tail.endswith(_MCAP_MAGIC)):
            raise ConfigError(path, "magic", "missing at the start or the end (a cut or damaged file)", redo)
        if name.endswith(".json"):
            try:
                json.loads(path.read_bytes().decode("utf-8"))
            except (UnicodeDecodeError, ValueError, RecursionError) as exc:
                raise ConfigError(path, "syntax", str(exc)[:80], redo) from None
        out.append(path)
    return out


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


def shown_vessels(doc: dict, run_info: dict, label: str) -> set[str]:
    """The vessels of network simulation ``label`` that its run judges: those its metrics name
    (``args.vessel``) and those a measured series is placed beside (``"<label>/<vessel>"``,
    ``"<label>/<vessel>@<site>"``)."""
    out = {
        str(m["args"]["vessel"])
        for m in doc.get("metrics", [])
        if m.get("simulation") == label and isinstance(m.get("args"), dict) and "vessel" in m["args"]
    }
    measured = run_info.get("measured")  # checked whole by load_run
    for meta in measured.values() if isinstance(measured, dict) else ():
        sim = meta.get("simulation") if isinstance(meta, dict) else None
        if isinstance(sim, str) and sim.startswith(label + "/"):
            out.add(sim[len(label) + 1 :].split("@")[0])
    return out


def _load_sims(folder: Path, label: str, shown: set[str] | None = None) -> dict[str, SimulatedRun]:
    """One simulation's runs by label: itself, or for a network each vessel as
    ``"<label>/<vessel>"`` (its folder ``vessels/<vessel>/``); with ``shown``, only those
    vessels and the root (a network's other vessels are read by
    :func:`pipeline.network_layout.load_network`, probes only)."""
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
        if shown is not None and name not in shown and t.get("parent") is not None:
            continue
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


def load_run(folder: str | Path, every_vessel: bool = False) -> RunContent:
    """Read a finished experiment folder (``runs/<experiment>``).

    Of a network simulation the runs are the vessels its metrics judge and the root
    (:func:`shown_vessels`): the recordings and the report draw the single-vessel product
    (profiles, loops, fields) for those, and the whole tree from every vessel's probes
    (``network_layout``). ``every_vessel`` reads every vessel's files (``pipeline check``)."""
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
    sims = {
        k: v
        for label in sorted(doc["configurations"])
        for k, v in _load_sims(
            folder / label, label, None if every_vessel else shown_vessels(doc, run_info, label)
        ).items()
    }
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
