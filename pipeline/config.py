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
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from .errors import MISSING, ConfigError, read_toml, read_user_text
from .model import Fluid, FourierPressure, ModelOptions, Numerics, ParameterError, Problem, TablePressure, Vessel
from .model.boundary import DelayedWaveform, Waveform
from .model.ends import END_CONDITIONS, EndCondition
from .model.problem import STARTS
from .model.radial import RADIAL_BASES
from .model.resolution import default_numerics
from .units import UNITS, split_column, units_of_dimension

__all__ = [
    "SimulationConfig",
    "EndSpec",
    "load_config",
    "config_from_dict",
    "read_table",
    "read_pressure_table",
    "to_toml",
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
    """

    problem: Problem
    options: ModelOptions
    numerics: Numerics
    inlet: EndSpec
    outlet: EndSpec
    source: Path | None = None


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
    # solved): there the default is the ε-correction alone
    corr = mt.get("corrections", ["epsilon"] if formulation == "free-boundary" else ["delta", "epsilon"])
    if not isinstance(corr, list) or not all(isinstance(c, str) for c in corr):
        raise ConfigError(
            file, "[model] corrections", corr, 'a list such as ["delta", "epsilon"], ["epsilon-paper"] or []'
        )
    try:
        options = ModelOptions(
            corrections=tuple(corr),
            scheme=mt.get("scheme", "second-order"),
            delta_boundary=mt.get("delta_boundary", "pressure"),
            epsilon_boundary=mt.get("epsilon_boundary", "static"),
            pressure_law=mt.get("pressure_law", "deformed"),
            formulation=formulation,
        )
    except ParameterError as exc:
        raise ConfigError(file, f"[model] {exc.name}", exc.value, exc.expected) from None
    if "duration_s" not in nt:
        raise ConfigError(file, "[numerics] duration_s", MISSING, "the simulated time in s")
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
    return SimulationConfig(problem, options, numerics, inlet, outlet, Path(source) if source else None)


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
