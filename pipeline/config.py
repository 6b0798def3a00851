"""Simulation configuration: TOML in, validated frozen objects out, and back to TOML.

A configuration file has the sections ``[vessel]``, ``[fluid]``, ``[inlet]``, ``[outlet]``,
``[model]`` and ``[numerics]``; every key carries its SI unit in its name, unknown keys are
errors, and every error names the file, the key, the value and what was expected
(:class:`~pipeline.errors.ConfigError`). Tables of boundary pressure are CSV files with the
columns ``time_s`` and ``pressure_pa`` (lines starting with ``#`` are comments), relative to
the configuration file; a column may carry any unit of its dimension in its name
(``time_ms``, ``pressure_mmhg``, ``pressure_kpa``, ``flow_ml_s``), converted to SI on reading.
"""

from __future__ import annotations

import csv
import hashlib
import math
from dataclasses import MISSING as NO_DEFAULT
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import MISSING, ConfigError, read_toml, read_user_text
from .model import Fluid, FourierPressure, ModelOptions, Numerics, ParameterError, Problem, TablePressure, Vessel
from .model.boundary import DelayedWaveform, Waveform
from .model.ends import END_CONDITIONS, EndCondition, ResistanceEnd
from .model.parameters import SegmentVessel
from .model.problem import NETWORK_CORRECTIONS, PERIODIC_SOLUTIONS, STARTS, default_corrections
from .model.radial import RADIAL_BASES
from .model.resolution import default_numerics, prepare_defaults
from .units import UNITS, split_column, units_of_dimension

if TYPE_CHECKING:
    from .model.network import NetworkProblem

__all__ = [
    "SimulationConfig",
    "EndSpec",
    "load_config",
    "config_from_dict",
    "read_table",
    "read_pressure_table",
    "to_toml",
    "NetworkConfig",
    "network_config_from_dict",
    "load_any_config",
    "network_sections",
    "network_toml",
    "is_network",
]

_VESSEL_KEYS = {f.name for f in fields(Vessel)} - {"prestress_term"}
_FLUID_KEYS = {f.name for f in fields(Fluid)}
_NUMERICS_KEYS = {
    "axial_elements": "axial_cells",
    "radial_nodes": "radial_nodes",
    "time_step_s": "time_step_s",
    "duration_s": "duration_s",
    "output_interval_s": "output_interval_s",
    "field_interval_s": "field_interval_s",
    "field_start_s": "field_start_s",
    "start": "start",
    "periodic_tolerance": "periodic_tolerance",
    "radial_basis": "radial_basis",
}
_MODEL_KEYS = {
    "corrections",
    "scheme",
    "delta_boundary",
    "epsilon_boundary",
    "prestress_term",
    "pressure_law",
    "formulation",
}
SECTIONS = ("vessel", "fluid", "inlet", "outlet", "model", "numerics")


@dataclass(frozen=True)
class EndSpec:
    """How an end condition was given: the condition plus what is needed to write it back.

    Attributes
    ----------
    end : EndCondition
    kind : str or None
        "fourier" or "table" for a condition driven by a waveform, else None.
    file : Path or None
        Absolute path of a table.
    sha256 : str or None
        Checksum of the table.
    """

    end: EndCondition
    kind: str | None = None
    file: Path | None = None
    sha256: str | None = None

    @property
    def waveform(self) -> Waveform | None:
        return getattr(self.end, "waveform", None)


@dataclass(frozen=True)
class SimulationConfig:
    """A fully resolved simulation: problem, options and numerics (defaults filled in).

    Attributes
    ----------
    problem : Problem
    options : ModelOptions
    numerics : Numerics
    inlet, outlet : EndSpec
    source : Path or None
        The file it was read from.
    notes : tuple of str
        Warnings the configuration owes its user (:func:`start_note`), added to the run's.
    """

    problem: Problem
    options: ModelOptions
    numerics: Numerics
    inlet: EndSpec
    outlet: EndSpec
    source: Path | None = None
    notes: tuple[str, ...] = ()


def start_note(
    period_s: float | None, periodic: bool, viscous: bool, numerics: Numerics, given: dict
) -> tuple[str, ...]:
    """The warning a run owes its user when it starts from rest only because the given time
    step does not divide the forcing's period (the periodic start needs whole steps; the
    default step is chosen so that it does): empty otherwise."""
    if "start" in given or numerics.start != "rest" or not (periodic and viscous and period_s):
        return ()
    dt = numerics.time_step_s
    n = max(1, round(period_s / dt))
    return (
        f"starts from rest, not on its periodic state: the period T = {period_s:.6g} s is "
        f"{period_s / dt:.6g} time steps of time_step_s = {dt:.6g} s, not a whole number; set time_step_s "
        f'= T/N (e.g. {period_s / n:.6g} s) for the periodic start, or [numerics] start = "rest" to choose it',
    )


def _num(file, section, key, value, expected="a number"):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(file, f"[{section}] {key}", value, expected)
    return float(value)


def _check_keys(file, section: str, table: dict, allowed: set[str]) -> None:
    for k in table:
        if k not in allowed:
            raise ConfigError(file, f"[{section}] {k}", table[k], f"one of the keys {sorted(allowed)}")


def read_table(path: Path, label: str, column: str = "pressure_pa") -> tuple[np.ndarray, np.ndarray]:
    """Read a CSV of ``time_s`` and one value column [s, unit of the column]; raise
    :class:`ConfigError` on bad rows."""
    text = read_user_text(path, "a CSV file", label)
    numbered = [
        (i, ln) for i, ln in enumerate(text.splitlines(), start=1) if ln.strip() and not ln.lstrip().startswith("#")
    ]
    if not numbered:
        raise ConfigError(path, "header", None, f"a header with the columns time_s, {column}")
    line_no, rows = zip(
        *[(i, row) for (i, _), row in zip(numbered, csv.reader([ln for _, ln in numbered]), strict=True)], strict=True
    )
    header = [h.strip() for h in rows[0]]
    it, ft = _table_column(path, header, "time_s")
    ip, fp = _table_column(path, header, column)
    names = (header[it], header[ip])
    t: list[float] = []
    p: list[float] = []
    for n, row in zip(line_no[1:], rows[1:], strict=True):
        if len(row) != len(header):
            raise ConfigError(path, f"line {n}", ",".join(row), f"{len(header)} comma-separated fields")
        for col, idx, out in ((names[0], it, t), (names[1], ip, p)):
            try:
                x = float(row[idx])
            except ValueError:
                raise ConfigError(path, f"{col} (line {n})", row[idx].strip(), "a number") from None
            if not math.isfinite(x):
                raise ConfigError(path, f"{col} (line {n})", row[idx].strip(), "a finite number")
            out.append(x)
        if len(t) > 1 and t[-1] <= t[-2]:
            raise ConfigError(path, f"{names[0]} (line {n})", t[-1], f"a time after {t[-2]} (times must increase)")
    if len(t) < 2:
        raise ConfigError(path, "rows", len(t), f"at least two rows of {names[0]}, {names[1]}")
    return np.array(t) * ft, np.array(p) * fp


def _table_column(path: Path, header: list[str], column: str) -> tuple[int, float]:
    """(index, factor to SI) of the header's column for the SI column ``column``: the same
    name in any unit of its dimension (``pressure_pa`` as ``pressure_mmhg``, ``pressure_kpa``;
    ``time_s`` as ``time_ms``), converted on reading (:mod:`pipeline.units`)."""
    stem, si_unit = split_column(column)
    si = UNITS[si_unit or "-"][1]
    found = [(i, split_column(h)) for i, h in enumerate(header) if split_column(h)[0] == stem]
    if not found:
        raise ConfigError(
            path,
            f"column {column}",
            MISSING,
            f"a column {stem}_<unit> ({', '.join(units_of_dimension(si))}; found {header})",
        )
    if len(found) > 1:
        raise ConfigError(path, f"column {column}", [header[i] for i, _ in found], f"one column {stem}_<unit>")
    i, (_, unit) = found[0]
    if unit is None or UNITS[unit][1] != si:
        raise ConfigError(
            path,
            f"column {column}",
            header[i],
            f"{column}, or {stem}_<unit> in a unit of its dimension ({', '.join(units_of_dimension(si))})",
        )
    return i, UNITS[unit][0]


def read_pressure_table(path: Path, label: str) -> tuple[np.ndarray, np.ndarray]:
    """Read a CSV of ``time_s, pressure_pa`` [s, Pa] (see :func:`read_table`)."""
    return read_table(path, label, "pressure_pa")


def _waveform(file, base_dir: Path, section: str, table: dict, cls) -> EndSpec:
    """A condition driven by a waveform (``cls.value_suffix`` names its keys, e.g. ``mean_pa``
    or ``mean_m3_s``; ``cls.table_column`` its table column)."""
    suffix = cls.value_suffix
    kind = table.get("kind", MISSING)
    if kind == "fourier":
        keys = {"condition", "kind", "frequency_hz", f"mean_{suffix}", f"cos_{suffix}", f"sin_{suffix}", "delay_s"}
        _check_keys(file, section, table, keys)
        if "frequency_hz" not in table:
            raise ConfigError(file, f"[{section}] frequency_hz", MISSING, "a frequency > 0 Hz")
        coeffs = {}
        for key in (f"cos_{suffix}", f"sin_{suffix}"):
            vals = table.get(key, [])
            if not isinstance(vals, list):
                raise ConfigError(file, f"[{section}] {key}", vals, f"a list of values in {suffix}")
            coeffs[key] = tuple(_num(file, section, key, v, f"a list of finite values in {suffix}") for v in vals)
        try:
            wf = FourierPressure(
                frequency_hz=_num(file, section, "frequency_hz", table["frequency_hz"]),
                mean_pa=_num(file, section, f"mean_{suffix}", table.get(f"mean_{suffix}", 0.0)),
                cos_pa=coeffs[f"cos_{suffix}"],
                sin_pa=coeffs[f"sin_{suffix}"],
            )
        except ParameterError as exc:
            name = exc.name.replace("_pa", f"_{suffix}")
            raise ConfigError(file, f"[{section}] {name}", exc.value, exc.expected) from None
        if "delay_s" in table:
            delay = _num(file, section, "delay_s", table["delay_s"], "a delay >= 0 s")
            if delay < 0:
                raise ConfigError(file, f"[{section}] delay_s", delay, "a delay >= 0 s")
            return EndSpec(cls(DelayedWaveform(wf, delay), section), "fourier")
        return EndSpec(cls(wf, section), "fourier")
    if kind == "table":
        _check_keys(file, section, table, {"condition", "kind", "file", "periodic"})
        name = table.get("file", MISSING)
        if not isinstance(name, str):
            raise ConfigError(file, f"[{section}] file", name, "a CSV file name relative to the configuration")
        periodic = table.get("periodic", True)
        if not isinstance(periodic, bool):
            raise ConfigError(file, f"[{section}] periodic", periodic, "true or false")
        path = (base_dir / name).resolve()
        t, p = read_table(path, f"{file}: [{section}]", cls.table_column)
        try:
            table_wf = TablePressure(t, p, periodic, source=str(path), column=cls.table_column)
        except ParameterError as exc:
            raise ConfigError(path, exc.name.split(": ", 1)[-1], exc.value, exc.expected) from None
        return EndSpec(cls(table_wf, section), "table", path, hashlib.sha256(path.read_bytes()).hexdigest())
    raise ConfigError(file, f"[{section}] kind", kind, '"fourier" or "table"')


def _end(file: Path | str, base_dir: Path, section: str, table: Any) -> EndSpec:
    """The end condition of ``[inlet]`` or ``[outlet]``, by its ``condition`` (default
    "pressure") from :data:`pipeline.model.ends.END_CONDITIONS`."""
    if not isinstance(table, dict):
        raise ConfigError(file, f"[{section}]", table, 'a table with condition = ... (default "pressure")')
    cond = table.get("condition", "pressure")
    cls = END_CONDITIONS.get(cond) if isinstance(cond, str) else None
    allowed = [n for n, c in END_CONDITIONS.items() if section in c.sides]
    if cls is None or section not in cls.sides:
        raise ConfigError(file, f"[{section}] condition", cond, f"one of {allowed} at the {section}")
    if "waveform" in {f.name for f in fields(cls)}:  # type: ignore[arg-type]
        return _waveform(file, base_dir, section, table, cls)
    params = [f for f in fields(cls) if f.name != "side"]  # type: ignore[arg-type]
    _check_keys(file, section, table, {f.name for f in params} | {"condition"})
    for f in params:
        if f.default is NO_DEFAULT and f.name not in table:
            raise ConfigError(file, f"[{section}] {f.name}", MISSING, f"this key of a {cond} {section}")
    values = {k: _num(file, section, k, v) for k, v in table.items() if k != "condition"}
    try:
        return EndSpec(cls(**values, side=section))  # type: ignore[call-arg]
    except ParameterError as exc:
        raise ConfigError(file, f"[{section}] {exc.name}", exc.value, exc.expected) from None


def end_sections(spec: EndSpec, table_name: str | None) -> dict[str, Any]:
    """The TOML section of an end condition, every default filled in."""
    end = spec.end
    out: dict[str, Any] = {"condition": end.name}
    w = spec.waveform
    if w is None:
        out.update({f.name: float(getattr(end, f.name)) for f in fields(end) if f.name != "side"})  # type: ignore[arg-type]
        return out
    suffix = type(end).value_suffix  # type: ignore[attr-defined]
    delay = None
    if isinstance(w, DelayedWaveform):
        delay, w = w.delay_s, w.base
    if isinstance(w, FourierPressure):
        out.update(
            {
                "kind": "fourier",
                "frequency_hz": float(w.frequency_hz),
                f"mean_{suffix}": float(w.mean_pa),
                f"cos_{suffix}": [float(x) for x in w.cos_pa],
                f"sin_{suffix}": [float(x) for x in w.sin_pa],
            }
        )
        if delay is not None:
            out["delay_s"] = float(delay)
    else:
        assert isinstance(w, TablePressure)
        out.update({"kind": "table", "file": table_name or str(spec.file), "periodic": bool(w.periodic)})
    return out


def _numerics_given(file, nt: dict) -> dict[str, Any]:
    """The [numerics] keys given (besides duration_s), checked, by their Numerics names."""
    given: dict[str, Any] = {}
    for key, attr in _NUMERICS_KEYS.items():
        if key in nt and key != "duration_s":
            val = nt[key]
            if key in ("axial_elements", "radial_nodes"):
                if isinstance(val, bool) or not isinstance(val, int):
                    raise ConfigError(file, f"[numerics] {key}", val, "an integer")
                given[attr] = val
            elif key == "start":
                if val not in STARTS:
                    raise ConfigError(file, "[numerics] start", val, f"one of {list(STARTS)}")
                given[attr] = val
            elif key == "radial_basis":
                if val not in RADIAL_BASES:
                    raise ConfigError(file, "[numerics] radial_basis", val, f"one of {list(RADIAL_BASES)}")
                given[attr] = val
            elif key == "periodic_tolerance":
                given[attr] = _num(file, "numerics", key, val, "a relative change in (0, 1)")
            else:
                given[attr] = _num(file, "numerics", key, val, "a time in s")
    return given


def _model_options(file, mt: dict, defaults: list[str]) -> ModelOptions:
    """The [model] options (checked keys already), ``corrections`` defaulting to ``defaults``."""
    corr = mt.get("corrections", defaults)
    if not isinstance(corr, list) or not all(isinstance(c, str) for c in corr):
        raise ConfigError(
            file, "[model] corrections", corr, 'a list such as ["delta", "epsilon"], ["epsilon-paper"] or []'
        )
    try:
        return ModelOptions(
            corrections=tuple(corr),
            scheme=mt.get("scheme", "second-order"),
            delta_boundary=mt.get("delta_boundary", "pressure"),
            epsilon_boundary=mt.get("epsilon_boundary", "static"),
            pressure_law=mt.get("pressure_law", "deformed"),
            formulation=mt.get("formulation", "expansion"),
        )
    except ParameterError as exc:
        raise ConfigError(file, f"[model] {exc.name}", exc.value, exc.expected) from None


def config_from_dict(data: dict, base_dir: Path | str = ".", source: Path | str | None = None) -> SimulationConfig:
    """Build a :class:`SimulationConfig` from parsed TOML (or an equivalent dict).

    Parameters
    ----------
    data : dict
        Sections as in the module docstring.
    base_dir : Path
        Directory that table file names are relative to.
    source : Path, optional
        File name used in error messages.
    """
    file = source if source is not None else "<config>"
    base = Path(base_dir)
    if is_network(data):
        raise ConfigError(
            file, "[[vessel]]", "a network", "a single-vessel configuration here ([vessel], [inlet], [outlet])"
        )
    for sec in data:
        if sec not in SECTIONS:
            raise ConfigError(file, f"[{sec}]", "...", f"one of the sections {list(SECTIONS)}")
    for sec in ("vessel", "inlet", "outlet", "numerics"):
        if sec not in data:
            raise ConfigError(file, f"[{sec}]", MISSING, "this section")
    sections = {}
    for sec in ("vessel", "fluid", "model", "numerics"):
        t = data.get(sec, {})
        if not isinstance(t, dict):
            raise ConfigError(file, f"[{sec}]", t, "a table of key = value")
        sections[sec] = t
    vt, ft, mt, nt = sections["vessel"], sections["fluid"], sections["model"], sections["numerics"]
    _check_keys(file, "vessel", vt, _VESSEL_KEYS)
    _check_keys(file, "fluid", ft, _FLUID_KEYS)
    _check_keys(file, "model", mt, _MODEL_KEYS)
    _check_keys(file, "numerics", nt, set(_NUMERICS_KEYS))

    def build(cls, sec, table):
        try:
            return cls(**{k: _num(file, sec, k, v) for k, v in table.items()})
        except ParameterError as exc:
            raise ConfigError(file, f"[{sec}] {exc.name}", exc.value, exc.expected) from None
        except TypeError:
            missing = sorted({f.name for f in fields(cls) if f.default is NO_DEFAULT} - set(table))
            raise ConfigError(file, f"[{sec}] {missing[0] if missing else '?'}", MISSING, "this key") from None

    vessel = build(Vessel, "vessel", vt)
    prestress = mt.get("prestress_term", True)
    if not isinstance(prestress, bool):
        raise ConfigError(file, "[model] prestress_term", prestress, "true or false")
    if not prestress:
        vessel = replace(vessel, prestress_term=False)
    fluid = build(Fluid, "fluid", ft)
    inlet = _end(file, base, "inlet", data["inlet"])
    outlet = _end(file, base, "outlet", data["outlet"])
    formulation = mt.get("formulation", "expansion")
    # the δ-expansion has no place in the free-boundary formulation (its nonlinearity is
    # solved): its default set is its own, measured (problem.default_corrections)
    options = _model_options(file, mt, list(default_corrections(formulation)))
    if "duration_s" not in nt:
        raise ConfigError(file, "[numerics] duration_s", MISSING, "the simulated time in s")
    given = _numerics_given(file, nt)
    duration = _num(file, "numerics", "duration_s", nt["duration_s"], "a time in s")
    try:
        problem = Problem(vessel, fluid, inlet.end, outlet.end)
    except ParameterError as exc:
        side = "inlet" if exc.name.startswith("inlet") else "outlet"
        raise ConfigError(file, f"[{side}] condition", exc.value, exc.expected) from None
    try:
        numerics = default_numerics(problem, duration, options.scheme, **given)
        numerics.validate()
        for spec in (inlet, outlet):
            spec.end.check_covers(duration)
    except ParameterError as exc:
        name = {v: k for k, v in _NUMERICS_KEYS.items()}.get(exc.name, exc.name)
        if ": " in name:  # a table's own field
            f, fld = name.split(": ", 1)
            raise ConfigError(f, fld, exc.value, exc.expected) from None
        raise ConfigError(file, f"[numerics] {name}", exc.value, exc.expected) from None
    notes: tuple[str, ...] = ()
    if options.scheme == "second-order":
        notes = start_note(problem.period_s, problem.periodic, fluid.viscosity_pa_s > 0, numerics, given)
    return SimulationConfig(problem, options, numerics, inlet, outlet, Path(source) if source else None, notes)


def load_config(path: str | Path) -> SimulationConfig:
    """Read and validate a simulation configuration file (TOML)."""
    p = Path(path)
    return config_from_dict(read_toml(p, "a readable TOML file"), p.parent, p)


# -- writing back ------------------------------------------------------------------------------
def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def to_toml(sections: dict[str, dict[str, Any]], header: str = "") -> str:
    """Write a dict of flat sections as TOML (the subset this project uses)."""
    out = [f"# {line}" for line in header.splitlines()] if header else []
    for sec, table in sections.items():
        out.append(f"\n[{sec}]" if out else f"[{sec}]")
        for k, v in table.items():
            out.append(f"{k} = {_toml_value(v)}")
    return "\n".join(out) + "\n"


def resolved_sections(cfg: SimulationConfig, table_names: dict[str, str] | None = None) -> dict[str, dict[str, Any]]:
    """The configuration with every default filled in, as TOML sections.

    Parameters
    ----------
    table_names : dict, optional
        File names to write for table boundaries (``{"inlet": "inlet.csv"}``), e.g. copies
        placed beside the written file; by default the absolute paths.
    """
    pr, num, opt = cfg.problem, cfg.numerics, cfg.options
    secs: dict[str, dict[str, Any]] = {
        "vessel": {f.name: float(getattr(pr.vessel, f.name)) for f in fields(Vessel) if f.name in _VESSEL_KEYS},
        "fluid": {f.name: float(getattr(pr.fluid, f.name)) for f in fields(Fluid)},
    }
    for name, spec in (("inlet", cfg.inlet), ("outlet", cfg.outlet)):
        secs[name] = end_sections(spec, (table_names or {}).get(name))
    secs["model"] = {
        "corrections": list(opt.corrections),
        "scheme": opt.scheme,
        "delta_boundary": opt.delta_boundary,
        "epsilon_boundary": opt.epsilon_boundary,
        "pressure_law": opt.pressure_law,
        "prestress_term": bool(pr.vessel.prestress_term),
        "formulation": opt.formulation,
    }
    secs["numerics"] = {
        "axial_elements": int(num.axial_cells),
        "radial_nodes": int(num.radial_nodes),
        "time_step_s": float(num.time_step_s),
        "duration_s": float(num.duration_s),
        "output_interval_s": float(num.output_interval_s),
        "field_interval_s": float(num.field_interval_s),
        "field_start_s": float(num.field_start_s),
        "start": num.start,
        "radial_basis": num.radial_basis,
    }
    if num.periodic_tolerance is not None:
        secs["numerics"]["periodic_tolerance"] = float(num.periodic_tolerance)
    return secs


# -- networks ------------------------------------------------------------------------------------
#: the keys of one [[vessel]] of a network (besides its [vessel.inlet] and [vessel.outlet])
NETWORK_VESSEL_KEYS = (_VESSEL_KEYS - {"reference_pressure_pa"}) | {
    "name",
    "parent",
    "inlet_radius_m",
    "outlet_radius_m",
    "inlet_wall_thickness_m",
    "outlet_wall_thickness_m",
    "radial_nodes",
    "inlet",
    "outlet",
}
NETWORK_KEYS = {"reference_pressure_pa", "junction"}
NETWORK_SECTIONS = ("network", "vessel", "fluid", "model", "numerics")


@dataclass(frozen=True)
class NetworkConfig:
    """A fully resolved network simulation (defaults filled in).

    Attributes
    ----------
    problem : NetworkProblem
    options : ModelOptions
    numerics : Numerics
        Shared numerics (``axial_cells`` and ``radial_nodes`` are the largest vessel's;
        ``cells`` and ``radial`` have them all).
    cells : dict of str -> int
        Axial cells per vessel.
    ends : dict of str -> EndSpec
        ``"<vessel>.inlet"`` / ``"<vessel>.outlet"`` as given.
    reference_pressure_pa : float
    source : Path or None
    periodic_solution : str
        ``[numerics] periodic_solution``: "semi-discrete" (:mod:`~pipeline.model.network_orbit`;
        the default for the zeroth order started periodic, formulation "expansion") or
        "stepped" (the default otherwise, the only one with corrections or from rest).
    notes : tuple of str
        Warnings the configuration owes its user (:func:`start_note`).
    radial : dict of str -> int
        Radial nodes per vessel (empty: ``numerics.radial_nodes`` for every vessel).
    """

    problem: NetworkProblem
    options: ModelOptions
    numerics: Numerics
    cells: dict[str, int]
    ends: dict[str, EndSpec]
    reference_pressure_pa: float = 0.0
    source: Path | None = None
    periodic_solution: str = "stepped"
    notes: tuple[str, ...] = ()
    radial: dict[str, int] = field(default_factory=dict)

    @property
    def radial_nodes(self) -> dict[str, int]:
        """Radial nodes of every vessel."""
        return {s.name: int(self.radial.get(s.name, self.numerics.radial_nodes)) for s in self.problem.segments}


def is_network(data: dict) -> bool:
    """Whether parsed TOML describes a network (``[[vessel]]`` or ``[network]``)."""
    return isinstance(data.get("vessel"), list) or "network" in data


def _vessel_end(file, base: Path, name: str, side: str, table: Any) -> EndSpec:
    """A vessel's [vessel.inlet] or [vessel.outlet], errors naming the vessel."""
    try:
        return _end(file, base, side, table)
    except ConfigError as exc:
        prefix = f"[{side}]"
        if exc.file != str(file) or not exc.field.startswith(prefix):
            raise
        key = exc.field[len(prefix) :].strip()
        raise ConfigError(
            file, f"[[vessel]] {name!r}: {side}{'.' + key if key else ''}", exc.value, exc.expected
        ) from None


def network_config_from_dict(data: dict, base_dir: Path | str = ".", source: Path | str | None = None) -> NetworkConfig:
    """Build a :class:`NetworkConfig` from parsed TOML with ``[network]`` and ``[[vessel]]``
    (README.md, "A network of vessels"); every error names the file, the vessel and the key."""
    # here, not at the top: a single vessel's run does not import the network's problem
    from .model.junction import JUNCTION_LAWS
    from .model.network import NAME_PATTERN, NetworkProblem, Segment

    file = source if source is not None else "<config>"
    base = Path(base_dir)
    for sec in data:
        if sec not in NETWORK_SECTIONS:
            hint = (
                "on a network the root's [vessel.inlet] and each leaf's [vessel.outlet]"
                if sec in ("inlet", "outlet")
                else f"one of the sections {list(NETWORK_SECTIONS)}"
            )
            raise ConfigError(file, f"[{sec}]", "...", hint)
    vessels = data.get("vessel", MISSING)
    if not isinstance(vessels, list):
        raise ConfigError(
            file,
            "[vessel]",
            "a single [vessel] table" if isinstance(vessels, dict) else vessels,
            "[[vessel]] tables on a network (a single vessel has [vessel], [inlet], [outlet] and no [network])",
        )
    if "numerics" not in data:
        raise ConfigError(file, "[numerics]", MISSING, "this section")
    sections = {}
    for sec in ("network", "fluid", "model", "numerics"):
        t = data.get(sec, {})
        if not isinstance(t, dict):
            raise ConfigError(file, f"[{sec}]", t, "a table of key = value")
        sections[sec] = t
    nw, ft, mt, nt = sections["network"], sections["fluid"], sections["model"], sections["numerics"]
    _check_keys(file, "network", nw, NETWORK_KEYS)
    _check_keys(file, "fluid", ft, _FLUID_KEYS)
    _check_keys(file, "model", mt, _MODEL_KEYS)
    _check_keys(file, "numerics", nt, set(_NUMERICS_KEYS) | {"periodic_solution"})
    p_ref = _num(file, "network", "reference_pressure_pa", nw.get("reference_pressure_pa", 0.0), "a pressure in Pa")
    junction = nw.get("junction", "pressure")
    if junction not in JUNCTION_LAWS:
        raise ConfigError(file, "[network] junction", junction, f"one of {list(JUNCTION_LAWS)}")
    prestress = mt.get("prestress_term", True)
    if not isinstance(prestress, bool):
        raise ConfigError(file, "[model] prestress_term", prestress, "true or false")
    try:
        fluid = Fluid(**{k: _num(file, "fluid", k, v) for k, v in ft.items()})
    except ParameterError as exc:
        raise ConfigError(file, f"[fluid] {exc.name}", exc.value, exc.expected) from None
    segments, ends = [], {}
    own_nodes: dict[str, int] = {}  # [[vessel]] radial_nodes
    seen: set[str] = set()
    for i, vt in enumerate(vessels):
        if not isinstance(vt, dict):
            raise ConfigError(file, f"[[vessel]] number {i + 1}", vt, "a table of key = value")
        name = vt.get("name", MISSING)
        label = f"[[vessel]] {name!r}" if isinstance(name, str) else f"[[vessel]] number {i + 1}"
        if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
            raise ConfigError(file, f"{label}: name", name, "a vessel name of [a-z0-9_-]+")
        if name in seen:
            raise ConfigError(file, f"{label}: name", name, "a name no other vessel has")
        seen.add(name)
        for k in vt:
            if k not in NETWORK_VESSEL_KEYS:
                raise ConfigError(file, f"{label}: {k}", vt[k], f"one of the keys {sorted(NETWORK_VESSEL_KEYS)}")
        parent = vt.get("parent")
        if parent is not None and not isinstance(parent, str):
            raise ConfigError(file, f"{label}: parent", parent, "the name of another vessel")
        if "radial_nodes" in vt:
            nr = vt["radial_nodes"]
            if isinstance(nr, bool) or not isinstance(nr, int):
                raise ConfigError(file, f"{label}: radial_nodes", nr, "an integer")
            own_nodes[name] = nr
        params = {k: v for k, v in vt.items() if k in _VESSEL_KEYS}
        taper = {}
        for key in ("radius_m", "wall_thickness_m"):
            ends_given = [k for k in (f"inlet_{key}", f"outlet_{key}") if k in vt]
            if key in vt and ends_given:
                raise ConfigError(
                    file, f"{label}: {ends_given[0]}", vt[ends_given[0]], f"no {ends_given[0]} beside {key}"
                )
            if ends_given:
                for k in (f"inlet_{key}", f"outlet_{key}"):
                    if k not in vt:
                        raise ConfigError(
                            file, f"{label}: {k}", MISSING, f"both inlet_{key} and outlet_{key} (a linear taper)"
                        )
                    val = _num(file, label, k, vt[k], "a length in m")
                    if not val > 0:
                        raise ConfigError(file, f"{label}: {k}", vt[k], "a length > 0 m")
                params[key] = vt[f"inlet_{key}"]
                taper[key] = float(vt[f"outlet_{key}"])
            elif key not in vt:
                raise ConfigError(file, f"{label}: {key}", MISSING, f"{key}, or inlet_{key} and outlet_{key}")
        try:
            vessel = SegmentVessel(
                **{k: _num(file, label, k, v) for k, v in params.items()},
                reference_pressure_pa=p_ref,
                prestress_term=prestress,
            )
        except ParameterError as exc:
            key = (
                {"radius_m": "inlet_radius_m", "wall_thickness_m": "inlet_wall_thickness_m"}.get(exc.name, exc.name)
                if taper
                else exc.name
            )
            key = exc.name if exc.name not in taper else key
            raise ConfigError(file, f"{label}: {key}", exc.value, exc.expected) from None
        except TypeError:
            missing = sorted({f.name for f in fields(SegmentVessel) if f.default is NO_DEFAULT} - set(params))
            raise ConfigError(file, f"{label}: {missing[0] if missing else '?'}", MISSING, "this key") from None
        end_specs = {}
        for side in ("inlet", "outlet"):
            if side in vt:
                end_specs[side] = _vessel_end(file, base, name, side, vt[side])
                ends[f"{name}.{side}"] = end_specs[side]
        try:
            segments.append(
                Segment(
                    name,
                    vessel,
                    parent,
                    outlet_radius_m=taper.get("radius_m"),
                    outlet_wall_thickness_m=taper.get("wall_thickness_m"),
                    inlet=end_specs["inlet"].end if "inlet" in end_specs else None,
                    outlet=end_specs["outlet"].end if "outlet" in end_specs else None,
                )
            )
        except ParameterError as exc:
            raise ConfigError(file, f"{label}: {exc.name.split(': ', 1)[-1]}", exc.value, exc.expected) from None
    try:
        problem = NetworkProblem(tuple(segments), fluid, junction)
    except ParameterError as exc:
        where = exc.name.replace("vessel ", "[[vessel]] ", 1) if exc.name.startswith("vessel ") else exc.name
        raise ConfigError(file, where, exc.value, exc.expected) from None
    formulation = mt.get("formulation", "expansion")
    options = _model_options(file, mt, list(default_corrections(formulation)))
    corr, formulation = list(options.corrections), options.formulation
    free = formulation == "free-boundary"
    if free and corr not in ([], ["epsilon"]):
        raise ConfigError(
            file,
            "[model] corrections",
            corr,
            '[] or ["epsilon"] with formulation = "free-boundary" on a network ("epsilon-paper", (4.26), has no '
            "correction pressure, so its flow cannot be conserved at a junction)",
        )
    if free and junction != "pressure":
        raise ConfigError(
            file,
            "[network] junction",
            junction,
            '"pressure" with formulation = "free-boundary" (its momentum equation (4.17) carries no convective '
            "inertia, so no dynamic pressure: its junction pressure is the static one; its epsilon-correction's "
            "total-pressure junction is not built)",
        )
    if any(c not in NETWORK_CORRECTIONS for c in corr):
        raise ConfigError(
            file,
            "[model] corrections",
            corr,
            'a list of "delta" and "epsilon" on a network (the paper\'s "epsilon-paper" obeys no junction law)',
        )
    if options.formulation not in ("expansion", "free-boundary"):
        raise ConfigError(file, "[model] formulation", formulation, '"expansion" or "free-boundary" on a network')
    if options.scheme != "second-order":
        raise ConfigError(file, "[model] scheme", options.scheme, '"second-order" on a network')
    if junction == "total-pressure" and "epsilon" not in corr:
        raise ConfigError(
            file,
            "[network] junction",
            junction,
            '"pressure", or [model] corrections with "epsilon" (the order that carries the convective inertia a '
            "total pressure needs)",
        )
    if "duration_s" not in nt:
        raise ConfigError(file, "[numerics] duration_s", MISSING, "the simulated time in s")
    duration = _num(file, "numerics", "duration_s", nt["duration_s"], "a time in s")
    given = _numerics_given(file, nt)
    if "periodic_tolerance" in given and not free:
        raise ConfigError(
            file,
            "[numerics] periodic_tolerance",
            given["periodic_tolerance"],
            'none on a network with the expansion (start = "periodic" starts on the orbit)',
        )
    try:
        numerics, cells, radial = _network_numerics(problem, duration, given, own_nodes)
        for name, n in own_nodes.items():  # before the shared numerics, whose count is the largest
            try:
                replace(numerics, radial_nodes=n).validate()
            except ParameterError as exc:
                if exc.name == "radial_nodes":
                    raise ConfigError(file, f"[[vessel]] {name!r}: radial_nodes", exc.value, exc.expected) from None
        numerics.validate()
        for spec in ends.values():
            spec.end.check_covers(duration)
    except ParameterError as exc:
        name = {v: k for k, v in _NUMERICS_KEYS.items()}.get(exc.name, exc.name)
        if ": " in name:
            f, fld = name.split(": ", 1)
            raise ConfigError(f, fld, exc.value, exc.expected) from None
        raise ConfigError(file, f"[numerics] {name}", exc.value, exc.expected) from None
    if free and own_nodes:
        name = next(iter(own_nodes))
        raise ConfigError(
            file,
            f"[[vessel]] {name!r}: radial_nodes",
            own_nodes[name],
            'no radial_nodes per vessel with formulation = "free-boundary" (its vessels share one radial basis: '
            "[numerics] radial_nodes, by default the most any vessel needs)",
        )
    if free:
        radial = dict.fromkeys(radial, int(numerics.radial_nodes))
    if free and numerics.radial_basis != "spectral":
        raise ConfigError(
            file, "[numerics] radial_basis", numerics.radial_basis, '"spectral" with formulation = "free-boundary"'
        )
    if free and numerics.start == "periodic" and numerics.periodic_tolerance is None:
        raise ConfigError(
            file,
            "[numerics] periodic_tolerance",
            MISSING,
            'a tolerance with formulation = "free-boundary" and start = "periodic" (its periodic state is found by '
            'shooting from the expansion\'s orbit to it), or start = "rest"',
        )
    # the default: the zeroth order started periodic has its periodic solution exact in time
    # (docs/model.md, "Semi-discrete periodic solution"); everything else steps
    exact_in_time = numerics.start == "periodic" and not options.corrections and not free
    solution = nt.get("periodic_solution", "semi-discrete" if exact_in_time else "stepped")
    if solution not in PERIODIC_SOLUTIONS:
        raise ConfigError(file, "[numerics] periodic_solution", solution, f"one of {list(PERIODIC_SOLUTIONS)}")
    if solution == "semi-discrete" and (numerics.start != "periodic" or options.corrections or free):
        raise ConfigError(
            file,
            "[numerics] periodic_solution",
            solution,
            '"stepped", or start = "periodic" with [model] corrections = [] and formulation = "expansion" (the '
            "semi-discrete periodic solution is the zeroth order's)",
        )
    notes = start_note(problem.period_s, problem.periodic, problem.fluid.viscosity_pa_s > 0, numerics, given)
    return NetworkConfig(
        problem,
        options,
        numerics,
        cells,
        ends,
        p_ref,
        Path(source) if source else None,
        periodic_solution=solution,
        notes=notes,
        radial=radial,
    )


def _network_numerics(
    problem: NetworkProblem, duration: float, given: dict, own_nodes: dict[str, int] | None = None
) -> tuple[Numerics, dict[str, int], dict[str, int]]:
    """The shared numerics (the finest time step any vessel needs by
    :func:`~pipeline.model.resolution.default_numerics`, and the most radial nodes), each
    vessel's own axial cells and its own radial nodes: ``own_nodes`` (its [[vessel]]
    radial_nodes), else [numerics] radial_nodes, else its own physics' (its Womersley numbers
    at the root's forcing); with formulation = "free-boundary" the caller refuses differing
    counts given per vessel, and a shared count is the largest of them."""
    root_inlet = problem.root.inlet
    assert root_inlet is not None
    own_nodes = own_nodes or {}
    singles = {s.name: Problem(s.vessel, problem.fluid, root_inlet, ResistanceEnd(1.0)) for s in problem.segments}
    prepare_defaults(list(singles.values()))
    per = {name: default_numerics(single, duration, "second-order", **given) for name, single in singles.items()}
    radial = {name: int(own_nodes.get(name, n.radial_nodes)) for name, n in per.items()}
    shared = dict(given)
    shared.setdefault("time_step_s", min(n.time_step_s for n in per.values()))
    shared["radial_nodes"] = max(radial.values())
    root = Problem(problem.root.vessel, problem.fluid, root_inlet, ResistanceEnd(1.0))
    cells = {name: int(n.axial_cells) for name, n in per.items()}
    shared["axial_cells"] = max(cells.values())
    num = default_numerics(root, duration, "second-order", **shared)
    if "start" not in given:
        k = problem.period_s / num.time_step_s if problem.period_s else 0.5
        whole = abs(k - round(k)) < 1e-6 * max(1.0, k) and round(k) >= 1
        start = "periodic" if problem.periodic and whole and problem.fluid.viscosity_pa_s > 0 else "rest"
        num = replace(num, start=start)
    return num, cells, radial


def network_sections(cfg: NetworkConfig, table_names: dict[str, str] | None = None) -> dict[str, Any]:
    """The network configuration with every default filled in: flat sections and the list
    ``vessel`` of tables (each with its ``inlet``/``outlet`` tables), for :func:`network_toml`."""
    pr, num, opt = cfg.problem, cfg.numerics, cfg.options
    out: dict[str, Any] = {
        "network": {"reference_pressure_pa": float(cfg.reference_pressure_pa), "junction": pr.junction},
        "fluid": {f.name: float(getattr(pr.fluid, f.name)) for f in fields(Fluid)},
        "model": {
            "corrections": list(opt.corrections),
            "scheme": opt.scheme,
            "delta_boundary": opt.delta_boundary,
            "epsilon_boundary": opt.epsilon_boundary,
            "pressure_law": opt.pressure_law,
            "prestress_term": bool(pr.root.vessel.prestress_term),
            "formulation": opt.formulation,
        },
        "numerics": {
            "radial_nodes": int(num.radial_nodes),
            "time_step_s": float(num.time_step_s),
            "duration_s": float(num.duration_s),
            "output_interval_s": float(num.output_interval_s),
            "field_interval_s": float(num.field_interval_s),
            "field_start_s": float(num.field_start_s),
            "start": num.start,
            "radial_basis": num.radial_basis,
            "periodic_solution": cfg.periodic_solution,
        },
    }
    radial = cfg.radial_nodes
    shared_nodes = len(set(radial.values())) == 1
    if not shared_nodes:  # each vessel's own, in its [[vessel]] table
        del out["numerics"]["radial_nodes"]
    if num.periodic_tolerance is not None:
        out["numerics"]["periodic_tolerance"] = float(num.periodic_tolerance)
    if len(set(cfg.cells.values())) == 1:
        out["numerics"]["axial_elements"] = int(next(iter(cfg.cells.values())))
    vessels = []
    for s in pr.segments:
        v = s.vessel
        t: dict[str, Any] = {"name": s.name}
        if s.parent is not None:
            t["parent"] = s.parent
        for key in _VESSEL_KEYS - {"reference_pressure_pa"}:
            t[key] = float(getattr(v, key))
        if s.outlet_radius_m is not None or s.outlet_wall_thickness_m is not None:
            for key, out_v in (("radius_m", s.radius_out_m), ("wall_thickness_m", s.thickness_out_m)):
                t[f"inlet_{key}"] = t.pop(key)
                t[f"outlet_{key}"] = float(out_v)
        if not shared_nodes:
            t["radial_nodes"] = int(radial[s.name])
        t = dict(sorted(t.items(), key=lambda kv: (kv[0] != "name", kv[0] != "parent", kv[0])))
        for side in ("inlet", "outlet"):
            spec = cfg.ends.get(f"{s.name}.{side}")
            if spec is not None:
                t[side] = end_sections(spec, (table_names or {}).get(f"{s.name}.{side}"))
        vessels.append(t)
    out["vessel"] = vessels
    return out


def network_toml(sections: dict[str, Any], header: str = "") -> str:
    """Write :func:`network_sections` as TOML: flat sections, then ``[[vessel]]`` tables with
    their ``[vessel.inlet]``/``[vessel.outlet]``."""
    flat = {k: v for k, v in sections.items() if k != "vessel"}
    out = [to_toml(flat, header).rstrip("\n")]
    for t in sections.get("vessel", []):
        out.append("\n[[vessel]]")
        out.extend(f"{k} = {_toml_value(v)}" for k, v in t.items() if not isinstance(v, dict))
        for side in ("inlet", "outlet"):
            if side in t:
                out.append(f"[vessel.{side}]")
                out.extend(f"{k} = {_toml_value(v)}" for k, v in t[side].items())
    return "\n".join(out) + "\n"


def load_any_config(path: str | Path) -> SimulationConfig | NetworkConfig:
    """Read a single-vessel or a network configuration (TOML)."""
    p = Path(path)
    data = read_toml(p, "a readable TOML file")
    if is_network(data):
        return network_config_from_dict(data, p.parent, p)
    return config_from_dict(data, p.parent, p)
