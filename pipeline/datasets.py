"""Datasets: a folder per source under ``datasets/`` with a ``manifest.toml``, its CSV files
and their SHA-256 checksums, loaded into tidy pandas frames in SI units.

Manifest::

    [dataset]
    name = "..."                 # the folder name
    citation = "..."             # full reference
    doi = "..."                  # where one exists ("" otherwise)
    description = "..."

    [[files]]
    path = "reported.csv"        # inside the dataset folder
    sha256 = "..."               # verified on every load
    description = "..."
    [files.columns.<name>]       # one table per CSV column
    quantity = "..."
    unit = "Pa" | "row"          # "row": the row's own `unit` column gives it
    kind = "measured" | "reported" | "digitised" | "reconstructed" | "simulated" | "row"
    source = "..."               # table / figure / page (or "row": a `source` column)
    recipe = "..."               # required when kind = "reconstructed" (how it was made)
    model = "..."                # required when kind = "simulated": the other model, named
    canonical = "..."            # optional: the column's name inside the pipeline (SI unit
                                 # in the name, e.g. "pressure_mid_abs_pa" for "pressure_kpa")
    datum = "gauge" | "reference" | "difference"
                                 # required for a pressure column of a series (see below)

A pressure says what it is measured from (``datum``, :data:`pipeline.units.DATUMS`):
``"gauge"`` against atmosphere (a catheter, a cuff, a benchmark's "absolute" pressure),
``"reference"`` relative to the simulation's ``reference_pressure_pa`` (as the simulation
writes it), ``"difference"`` a difference of two pressures. A comparison with a simulated
pressure converts a gauge pressure with the simulation's ``reference_pressure_pa``; what it
cannot convert (a difference against a level, no datum) is refused. A facts file may carry
a ``datum`` column (blank where a row is no pressure); a fact compared with a simulated
pressure level needs one.

Two layouts: *facts* files (columns ``quantity, value, unit, kind, uncertainty, source``,
one reported number per row, ``note`` and ``datum`` optional) and *series* files (one quantity per column,
e.g. ``time_s, pressure_inlet_pa``). Loaders convert units at the edge (``pipeline.units``).
"""

from __future__ import annotations

import hashlib
import io
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from .errors import MISSING, ConfigError, read_toml, read_user_text
from .units import DATUMS, UNITS, is_pressure, same_dimension, split_column, to_si, units_of_dimension

__all__ = ["Dataset", "load_dataset", "DATASETS_DIR", "KINDS", "dataset_roots", "known_datasets"]

DATASETS_DIR = Path(__file__).resolve().parent.parent / "datasets"
#: the kinds of data: measured, printed in a paper, read off a figure, built by a recipe, or
#: computed by another model (a benchmark's reference solution)
KINDS = ("measured", "reported", "digitised", "reconstructed", "simulated")
FACT_COLUMNS = ("quantity", "value", "unit", "kind", "uncertainty", "source")


@dataclass
class Dataset:
    """A loaded dataset.

    Attributes
    ----------
    name : str
    citation, doi, description : str
    facts : DataFrame
        Columns ``quantity, value, unit, kind, uncertainty, source, note, file`` with value
        and uncertainty in SI and unit the SI unit.
    series : dict of str -> DataFrame
        Series files by file name, columns in SI (renamed to their canonical names).
    checksums : dict of str -> str
        SHA-256 of every file, as verified.
    series_kinds : dict of str -> dict of str -> str
        For every series file, the kind of each (canonical) column.
    series_models : dict of str -> dict of str -> str
        For every series file, the model that computed each simulated column.
    series_units : dict of str -> dict of str -> str
        For every series file, the SI unit of each (canonical) column.
    series_datums : dict of str -> dict of str -> str
        For every series file, the datum of each pressure column (:data:`~pipeline.units.DATUMS`).
    folder : Path
        Where it was loaded from.
    """

    name: str
    citation: str
    doi: str
    description: str
    facts: pd.DataFrame
    series: dict[str, pd.DataFrame] = field(default_factory=dict)
    checksums: dict[str, str] = field(default_factory=dict)
    series_kinds: dict[str, dict[str, str]] = field(default_factory=dict)
    series_models: dict[str, dict[str, str]] = field(default_factory=dict)
    series_units: dict[str, dict[str, str]] = field(default_factory=dict)
    series_datums: dict[str, dict[str, str]] = field(default_factory=dict)
    folder: Path | None = None

    def fact(self, quantity: str) -> float:
        """The SI value of a reported quantity; :class:`ConfigError` if absent."""
        rows = self.facts[self.facts["quantity"] == quantity] if len(self.facts) else self.facts
        if rows.empty:
            known = sorted(self.facts["quantity"]) if len(self.facts) else []
            raise ConfigError(f"dataset {self.name}", "quantity", quantity, f"one of {known}")
        return float(rows["value"].iloc[0])

    def fact_datum(self, quantity: str) -> str:
        """The datum of a reported pressure ("" when the facts file gives none)."""
        rows = self.facts[self.facts["quantity"] == quantity] if len(self.facts) else self.facts
        if rows.empty or "datum" not in rows:
            return ""
        return str(rows["datum"].iloc[0])


def dataset_roots(project_root: Path | str | None = None) -> list[Path]:
    """Where datasets are looked up, first match wins: ``<project_root>/datasets`` (a user's
    own folder, ``--root``), then the shipped ``datasets/``."""
    roots = []
    if project_root is not None and (Path(project_root) / "datasets").is_dir():
        roots.append((Path(project_root) / "datasets").resolve())
    if DATASETS_DIR.resolve() not in roots:
        roots.append(DATASETS_DIR.resolve())
    return roots


def known_datasets(roots: list[Path]) -> dict[str, Path]:
    """Dataset name -> the root folder holding it (the first of ``roots`` that does)."""
    out: dict[str, Path] = {}
    for root in roots:
        if root.is_dir():
            for d in sorted(root.iterdir()):
                if d.is_dir() and (d / "manifest.toml").exists():
                    out.setdefault(d.name, root)
    return out


def _inside(root: Path, path: Path, file: Path, fld: str) -> Path:
    p = path.resolve()
    if not p.is_relative_to(root.resolve()):
        raise ConfigError(file, fld, str(path), f"a path inside {root}")
    return p


def _unit(file, fld, unit) -> None:
    if unit not in UNITS and unit != "row":
        raise ConfigError(file, fld, unit, f'a known unit ({", ".join(UNITS)}) or "row"')


def _kind(file, fld, kind) -> None:
    if kind not in KINDS and kind != "row":
        raise ConfigError(file, fld, kind, f'one of {list(KINDS)} or "row"')


_DATUM_EXPECTED = (
    'how the pressure is measured: "gauge" (against atmosphere, as a catheter reads it), '
    '"reference" (relative to the simulation\'s reference_pressure_pa) or "difference" (of two pressures)'
)


def _datum(file, fld, datum) -> str:
    if datum == "absolute":
        raise ConfigError(
            file,
            fld,
            datum,
            '"gauge" for a pressure against atmosphere (an absolute pressure against vacuum: '
            "subtract the atmospheric pressure first)",
        )
    if datum not in DATUMS:
        raise ConfigError(file, fld, datum, _DATUM_EXPECTED)
    return str(datum)


def _column_unit(manifest: Path, fld: str, col: str, meta: dict) -> dict:
    """A column's unit: its ``unit`` key, else the unit its name ends with (``p_in_mmhg``:
    mmHg, :func:`pipeline.units.split_column`). The name, the key and the canonical name
    must agree in dimension (a pressure in mm is refused)."""
    named = split_column(col)[1]
    unit = meta.get("unit", named)
    if unit is None:
        return meta  # reported as missing by the caller
    if not isinstance(unit, str):
        raise ConfigError(manifest, f"{fld}.unit", unit, "a unit name")
    meta["unit"] = unit
    if unit in ("row", "-") or unit not in UNITS:
        return meta
    if named is not None and not same_dimension(named, unit):
        raise ConfigError(manifest, f"{fld}.unit", unit, f"a unit of the dimension its name {col} carries ({named})")
    canon = meta.get("canonical")
    if isinstance(canon, str):
        c_named = split_column(canon)[1]
        if c_named is not None and not same_dimension(c_named, unit):
            raise ConfigError(
                manifest,
                f"{fld}.unit",
                unit,
                f"a unit of {UNITS[c_named][1]} ({', '.join(units_of_dimension(UNITS[c_named][1]))}), "
                f"the dimension of its canonical name {canon}",
            )
    return meta


#: facts that are positive by their nature (a size, a modulus, a density, a period); a
#: displacement or a radius *change* may have either sign
_POSITIVE = re.compile(r"(radius|diameter|thickness|length|young_modulus|density|period)(_at_[a-z0-9_]+)?$")


def _facts(csv_path: Path, frame: pd.DataFrame) -> pd.DataFrame:
    out: list[dict] = []
    for i, row in frame.iterrows():
        line = int(i) + 2  # header is line 1
        unit = str(row["unit"]).strip()
        if unit not in UNITS:
            raise ConfigError(csv_path, f"unit (line {line})", unit, f"a known unit ({', '.join(UNITS)})")
        kind = str(row["kind"]).strip()
        if kind not in KINDS:
            raise ConfigError(csv_path, f"kind (line {line})", kind, f"one of {list(KINDS)}")
        try:
            value = float(row["value"])
        except (TypeError, ValueError):
            raise ConfigError(csv_path, f"value (line {line})", row["value"], "a number") from None
        if not math.isfinite(value):
            raise ConfigError(csv_path, f"value (line {line})", row["value"], "a finite number")
        unc = row["uncertainty"]
        try:
            unc_v = float(unc) if pd.notna(unc) and str(unc).strip() != "" else math.nan
        except (TypeError, ValueError):
            raise ConfigError(
                csv_path, f"uncertainty (line {line})", unc, "a number, or blank (none reported)"
            ) from None
        if not (math.isnan(unc_v) or (math.isfinite(unc_v) and unc_v >= 0)):
            raise ConfigError(csv_path, f"uncertainty (line {line})", unc, "a finite uncertainty >= 0, or blank")
        quantity = str(row["quantity"]).strip()
        if any(o["quantity"] == quantity for o in out):
            raise ConfigError(csv_path, f"quantity (line {line})", quantity, "a quantity named once in the file")
        if not str(row["source"]).strip() or pd.isna(row["source"]):
            raise ConfigError(csv_path, f"source (line {line})", row["source"], "the table/figure/page it comes from")
        datum = "" if "datum" not in row or pd.isna(row.get("datum")) else str(row["datum"]).strip()
        if datum:
            if not is_pressure(unit):
                raise ConfigError(csv_path, f"datum (line {line})", datum, f"blank for a value in {unit} (no pressure)")
            _datum(csv_path, f"datum (line {line})", datum)
        if _POSITIVE.search(quantity) and not value > 0:
            raise ConfigError(csv_path, f"value (line {line})", row["value"], f"a positive {quantity}")
        v_si, u_si = to_si(value, unit)
        out.append(
            {
                "quantity": str(row["quantity"]).strip(),
                "value": v_si,
                "unit": u_si,
                "kind": kind,
                "uncertainty": to_si(unc_v, unit)[0],
                "source": str(row["source"]).strip(),
                "note": "" if "note" not in row or pd.isna(row.get("note")) else str(row["note"]),
                "datum": datum,
                "as_reported": f"{row['value']} {unit}",
            }
        )
    return pd.DataFrame(out)


_DATASET_KEYS = {"name", "title", "citation", "doi", "description", "licence", "license", "source", "url", "notes"}
_FILE_KEYS = {"path", "sha256", "description", "columns", "licence", "source"}
_COLUMN_KEYS = {"quantity", "unit", "kind", "source", "recipe", "model", "canonical", "datum"}


def _keys(file, where: str, table, allowed: set[str]) -> None:
    if not isinstance(table, dict):
        raise ConfigError(file, where, table, "a table")
    for k in table:
        if k not in allowed:
            raise ConfigError(file, f"{where} {k}", table[k], f"one of the keys {sorted(allowed)}")


def _numeric_column(path: Path, frame: pd.DataFrame, col: str) -> pd.Series:
    """A series column as finite floats, or the row that is not one."""
    values = pd.to_numeric(frame[col], errors="coerce")
    bad = ~np.isfinite(values.to_numpy(dtype=float))
    if bad.any():
        i = int(np.argmax(bad))
        raise ConfigError(path, f"{col} (line {i + 2})", frame[col].iloc[i], "a finite number in every row")
    return values.astype(float)


def _check_series(path: Path, manifest: Path, where: str, columns: dict, cols: dict) -> None:
    """A series has its time column, strictly increasing, and at least two rows."""
    if "time_s" not in columns:
        raise ConfigError(manifest, f"{where} columns", sorted(cols), 'a column whose canonical name is "time_s"')
    t = columns["time_s"].to_numpy()
    if t.size < 2:
        raise ConfigError(path, "rows", int(t.size), "at least two rows of a series")
    steps = np.diff(t)
    if (steps <= 0).any():
        i = int(np.argmax(steps <= 0)) + 1
        raise ConfigError(
            path, f"time_s (line {i + 2})", float(t[i]), f"a time after {float(t[i - 1])} s (times increase)"
        )


def load_dataset(name: str, root: Path | str = DATASETS_DIR) -> Dataset:
    """Load ``root/name`` (manifest, checksums, units, kinds), or raise :class:`ConfigError`."""
    root = Path(root)
    folder = _inside(root, root / name, root, "dataset")
    manifest = folder / "manifest.toml"
    data = read_toml(manifest, "a dataset folder with a manifest.toml")
    _keys(manifest, "", data, {"dataset", "files"})
    head = data.get("dataset", {})
    _keys(manifest, "[dataset]", head, _DATASET_KEYS)
    for key in ("name", "citation", "description"):
        if not isinstance(head.get(key), str) or not head.get(key):
            raise ConfigError(manifest, f"[dataset] {key}", head.get(key, MISSING), "a non-empty string")
    facts, series, sums, kinds, models = [], {}, {}, {}, {}
    units: dict[str, dict[str, str]] = {}
    datums: dict[str, dict[str, str]] = {}
    files = data.get("files", [])
    if not isinstance(files, list):
        raise ConfigError(manifest, "[[files]]", files, "an array of tables [[files]]")
    if not files:
        raise ConfigError(manifest, "[[files]]", MISSING, "at least one file")
    for n, spec in enumerate(files):
        where = f"[[files]] #{n + 1}"
        if not isinstance(spec, dict):
            raise ConfigError(manifest, where, spec, "a table with path, sha256 and columns")
        rel = spec.get("path")
        if not isinstance(rel, str):
            raise ConfigError(manifest, f"{where} path", rel if rel is not None else MISSING, "a file name")
        path = _inside(folder, folder / rel, manifest, f"{where} path")
        if not path.exists():
            raise ConfigError(manifest, f"{where} path", rel, "an existing file in the dataset folder")
        # a regular UTF-8 text file of bounded size, or one clear line (a FIFO would block the read)
        text = read_user_text(path, "a CSV file of the dataset")
        digest = hashlib.sha256(text.encode("utf-8")).hexdigest()
        if spec.get("sha256") != digest:
            raise ConfigError(
                manifest, f"{where} sha256", spec.get("sha256", MISSING), f"{digest} (the file's checksum)"
            )
        sums[rel] = digest
        _keys(manifest, where, spec, _FILE_KEYS)
        cols = spec.get("columns", {})
        if not isinstance(cols, dict):
            raise ConfigError(manifest, f"{where} columns", cols, "a table of column descriptions")
        try:
            frame = pd.read_csv(io.StringIO(text.removeprefix("\ufeff")), comment="#", skipinitialspace=True)
        except pd.errors.EmptyDataError:
            raise ConfigError(path, "header", MISSING, "a CSV file with a header line and rows") from None
        except (pd.errors.ParserError, ValueError) as exc:
            raise ConfigError(
                path, "rows", str(exc).splitlines()[0][:120], "comma-separated rows of the header's columns"
            ) from None
        for col in frame.columns:
            if col not in cols:
                raise ConfigError(
                    manifest, f"{where} columns.{col}", MISSING, f"a description of column {col} of {rel}"
                )
        for col, meta in cols.items():
            fld = f"{where} columns.{col}"
            if col not in frame.columns:
                raise ConfigError(
                    path, f"column {col}", MISSING, f"the column the manifest describes (found {list(frame.columns)})"
                )
            _keys(manifest, fld, meta, _COLUMN_KEYS)
            meta = _column_unit(manifest, fld, col, dict(meta))
            cols[col] = meta
            for key in ("quantity", "unit", "kind", "source"):
                if key not in meta:
                    raise ConfigError(manifest, f"{fld}.{key}", MISSING, f"the column's {key}")
            _unit(manifest, f"{fld}.unit", meta["unit"])
            _kind(manifest, f"{fld}.kind", meta["kind"])
            if meta["kind"] == "reconstructed" and not meta.get("recipe"):
                raise ConfigError(manifest, f"{fld}.recipe", MISSING, "the recipe of a reconstructed column")
            if meta["kind"] == "simulated" and not meta.get("model"):
                raise ConfigError(manifest, f"{fld}.model", MISSING, "the model that computed a simulated column")
        if set(FACT_COLUMNS) <= set(frame.columns):
            f = _facts(path, frame)
            f["file"] = rel
            facts.append(f)
        else:
            renamed, units[rel], datums[rel] = {}, {}, {}
            for col, meta in cols.items():
                if meta["unit"] == "row":
                    raise ConfigError(
                        manifest, f"{where} columns.{col}.unit", "row", "a unit (series files have no unit column)"
                    )
                factor, si = UNITS[meta["unit"]]
                canon = meta.get("canonical", col)
                renamed[canon] = _numeric_column(path, frame, col) * factor
                units[rel][canon] = si
                if is_pressure(meta["unit"]):
                    datums[rel][canon] = _datum(manifest, f"{where} columns.{col}.datum", meta.get("datum", MISSING))
                elif "datum" in meta:
                    raise ConfigError(
                        manifest,
                        f"{where} columns.{col}.datum",
                        meta["datum"],
                        f"no datum for a column in {meta['unit']}",
                    )
            _check_series(path, manifest, where, renamed, cols)
            series[rel] = pd.DataFrame(renamed)
            kinds[rel] = {meta.get("canonical", col): meta["kind"] for col, meta in cols.items()}
            models[rel] = {meta.get("canonical", col): meta["model"] for col, meta in cols.items() if "model" in meta}
    all_facts = (
        pd.concat(facts, ignore_index=True) if facts else pd.DataFrame(columns=[*FACT_COLUMNS, "note", "datum", "file"])
    )
    return Dataset(
        head["name"],
        head["citation"],
        head.get("doi", ""),
        head["description"],
        all_facts,
        series,
        sums,
        kinds,
        models,
        units,
        datums,
        folder,
    )


def update_checksums(name: str, root: Path | str = DATASETS_DIR) -> dict[str, str]:
    """Rewrite the ``sha256`` of every file of a dataset's manifest (after a deliberate edit).

    Returns the new checksums by file. The manifest is rewritten in place; nothing else is
    touched.
    """
    import re

    root = Path(root)
    folder = _inside(root, root / name, root, "dataset")
    manifest = folder / "manifest.toml"
    data = read_toml(manifest, "a dataset folder with a manifest.toml")
    text = read_user_text(manifest, "a dataset manifest")
    _keys(manifest, "", data, {"dataset", "files"})
    _keys(manifest, "[dataset]", data.get("dataset", {}), _DATASET_KEYS)
    sums = {}
    files = data.get("files", [])
    if not isinstance(files, list) or not files:
        raise ConfigError(manifest, "[[files]]", MISSING, "at least one [[files]] table")
    for n, spec in enumerate(files):
        rel = spec.get("path") if isinstance(spec, dict) else None
        if not isinstance(rel, str):
            raise ConfigError(manifest, f"[[files]] #{n + 1} path", MISSING if rel is None else rel, "a file name")
        path = _inside(folder, folder / rel, manifest, "path")
        if not path.is_file():
            raise ConfigError(manifest, f"[[files]] #{n + 1} path", rel, "an existing file in the dataset folder")
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        pattern = re.compile(r'(path = "' + re.escape(rel) + r'"\s*\nsha256 = ")[0-9a-f]*(")')
        text, n = pattern.subn(r"\g<1>" + digest + r"\g<2>", text)
        if n != 1:
            raise ConfigError(manifest, f"[[files]] {rel}", MISSING, 'a "sha256 = ..." line right after its path')
        sums[rel] = digest
    from .atomic import atomic_file

    with atomic_file(manifest) as fh:  # a failed write leaves the old manifest whole
        fh.write(text)
    return sums
