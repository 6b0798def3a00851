"""The bad-input corpus: every command, every family of malformed input, each case one line
on stderr naming the file and the field, exit status 2 (or the documented code), no
traceback, and nothing left on disk that looks complete. The inputs are synthetic."""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import textwrap
from pathlib import Path

import numpy as np
import pytest
from helpers import SMALL_TUBE
from test_cli import BASE, TABLE

from pipeline import cli

ROOT = Path(__file__).resolve().parent.parent


def _cli(argv, capsys) -> tuple[int, str]:
    rc = cli.main([str(a) for a in argv])
    err = capsys.readouterr().err
    return rc, err


def _one_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def _config(tmp: Path, text: str = BASE, table: str | bytes = TABLE) -> Path:
    (tmp / "outlet.csv").write_bytes(table if isinstance(table, bytes) else table.encode())
    p = tmp / "sim.toml"
    p.write_text(text) if isinstance(text, str) else p.write_bytes(text)
    return p


def _set(text: str, section: str, key: str, value: str) -> str:
    """``text`` with ``key = value`` in ``[section]`` (replaced or added)."""
    out, cur, done = [], None, False
    for line in text.splitlines():
        if line.startswith("["):
            if cur == section and not done:
                out.append(f"{key} = {value}")
                done = True
            cur = line.strip("[] ")
        if cur == section and line.split("=")[0].strip() == key:
            out.append(f"{key} = {value}")
            done = True
            continue
        out.append(line)
    if not done:
        out += ([] if cur == section else [f"[{section}]"]) + [f"{key} = {value}"]
    return "\n".join(out) + "\n"


# -- 1. configuration values (pipeline simulate) -------------------------------------------------
CONFIG_VALUES = [
    # numbers that passed validation and then broke the solver
    ("vessel", "radius_m", "1e300"),
    ("vessel", "length_m", "1e300"),
    ("fluid", "density_kg_m3", "1e300"),
    ("inlet", "frequency_hz", "1e300"),
    ("numerics", "duration_s", "1e300"),
    ("numerics", "time_step_s", "0"),
    ("numerics", "output_interval_s", "0"),
    ("numerics", "axial_elements", str(2**63 - 1)),
    ("numerics", "radial_nodes", "1000000"),
    ("numerics", "time_step_s", "1e-9"),
    ("fluid", "viscosity_pa_s", "1e300"),
    ("numerics", "time_step_s", "1e300"),
    ("vessel", "young_modulus_pa", "1e-300"),
    ("vessel", "wall_thickness_m", "1e300"),
    ("numerics", "output_interval_s", "-1"),
    ("numerics", "field_interval_s", "1e-9"),
    # out of the domain
    ("vessel", "radius_m", "-0.011"),
    ("vessel", "radius_m", "nan"),
    ("vessel", "length_m", "inf"),
    ("vessel", "poisson_ratio", "0.7"),
    ("vessel", "wall_viscosity_pa_s", "-1.0"),
    ("vessel", "reference_pressure_pa", "-5.0"),
    ("vessel", "wall_density_kg_m3", "0"),
    ("fluid", "viscosity_pa_s", "-3.5e-3"),
    ("inlet", "frequency_hz", "-1.0"),
    ("inlet", "mean_pa", "1e300"),
    ("numerics", "duration_s", "-1.0"),
    ("numerics", "axial_elements", "7"),
    ("numerics", "radial_nodes", "2"),
    ("numerics", "periodic_tolerance", "2.0"),
    # wrong types and names
    ("vessel", "radius_m", '"0.011"'),
    ("vessel", "radius_m", "true"),
    ("numerics", "axial_elements", "16.5"),
    ("numerics", "start", '"sometime"'),
    ("numerics", "radial_basis", '"cubic"'),
    ("model", "corrections", '["gamma"]'),
    ("model", "corrections", '"delta"'),
    ("model", "scheme", '"euler"'),
    ("model", "pressure_law", '"cubic"'),
    ("model", "formulation", '"moving"'),
    ("model", "prestress_term", '"yes"'),
    ("inlet", "cos_pa", "1.0"),
    ("inlet", "kind", '"sine"'),
    ("inlet", "condition", '"suction"'),
    ("vessel", "colour", '"red"'),
]


@pytest.mark.parametrize("section, key, value", CONFIG_VALUES, ids=[f"{s}.{k}={v}" for s, k, v in CONFIG_VALUES])
def test_configuration_values(tmp_path, capsys, section, key, value):
    cfg = _config(tmp_path, _set(BASE, section, key, value))
    rc, err = _cli(["simulate", cfg, "--out", tmp_path / "out", "--quiet"], capsys)
    line = _one_line(err)
    assert rc == 2 and "sim.toml" in line and "expected" in line
    assert not (tmp_path / "out").exists()


def test_configuration_values_name_the_field_at_fault(tmp_path, capsys):
    for (section, key, value), field in (
        (("numerics", "output_interval_s", "-1"), "output_interval_s"),
        (("numerics", "time_step_s", "1e300"), "time_step_s"),
        (("numerics", "time_step_s", "1e-9"), "time_step_s"),
        (("vessel", "radius_m", "1e300"), "radius_m"),
    ):
        cfg = _config(tmp_path, _set(BASE, section, key, value))
        rc, err = _cli(["simulate", cfg, "--out", tmp_path / "out", "--quiet"], capsys)
        assert rc == 2 and f"[{section}] {field}" in _one_line(err)
    # the estimate of the work is in the message
    cfg = _config(tmp_path, _set(BASE, "numerics", "time_step_s", "1e-9"))
    _, err = _cli(["simulate", cfg, "--out", tmp_path / "out", "--quiet"], capsys)
    assert "unknown-steps" in err and "min" in err


# -- 2. files the configuration names ------------------------------------------------------------
TABLES = {
    "latin-1": ("time_s,pressure_pa\n0.0,0.0\n0.5,1\xe9\n1.0,0.0\n".encode("latin-1"), "UTF-8"),
    "binary": (bytes(range(256)) * 4, "UTF-8"),
    "empty": (b"", "header"),
    "header only": (b"time_s,pressure_pa\n", "rows"),
    "one row": (b"time_s,pressure_pa\n0.0,0.0\n", "rows"),
    "nan value": (b"time_s,pressure_pa\n0.0,0.0\n0.5,nan\n1.0,0.0\n", "pressure_pa"),
    "text cell": (b"time_s,pressure_pa\n0.0,0.0\n0.5,high\n1.0,0.0\n", "pressure_pa"),
    "times decrease": (b"time_s,pressure_pa\n0.0,0.0\n0.5,1.0\n0.4,0.0\n", "time_s"),
    "missing column": (b"time_s,p\n0.0,0.0\n1.0,0.0\n", "column pressure_pa"),
    "short line": (b"time_s,pressure_pa\n0.0,0.0\n0.5\n1.0,0.0\n", "line"),
    "periodic end differs": (b"time_s,pressure_pa\n0.0,0.0\n0.5,10.0\n1.0,5.0\n", "periodic"),
}


@pytest.mark.parametrize("name", sorted(TABLES))
def test_boundary_tables(tmp_path, capsys, name):
    table, fragment = TABLES[name]
    cfg = _config(tmp_path, BASE, table)
    rc, err = _cli(["simulate", cfg, "--out", tmp_path / "out", "--quiet"], capsys)
    line = _one_line(err)
    assert rc == 2 and "outlet.csv" in line and fragment in line
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "target, fragment",
    [("/dev/zero", "not a regular file"), ("missing.csv", "exists"), (".", "not a regular file")],
)
def test_boundary_table_paths(tmp_path, capsys, target, fragment):
    cfg = _config(tmp_path, BASE.replace('file = "outlet.csv"', f'file = "{target}"'))
    rc, err = _cli(["simulate", cfg, "--out", tmp_path / "out", "--quiet"], capsys)
    assert rc == 2 and fragment in _one_line(err)


CONFIG_FILES = {
    "syntax": (b"[vessel\nradius_m = 1\n", "valid TOML"),
    "latin-1": ("[vessel]\nradius_m = 0.011 # \xe9\n".encode("latin-1"), "UTF-8"),
    "binary": (bytes(range(256)), "UTF-8"),
    "empty": (b"", "expected"),
    "no duration": (BASE.replace("duration_s = 0.5\n", "").encode(), "duration_s"),
}


@pytest.mark.parametrize("name", sorted(CONFIG_FILES))
def test_configuration_files(tmp_path, capsys, name):
    data, fragment = CONFIG_FILES[name]
    cfg = _config(tmp_path, data)
    rc, err = _cli(["simulate", cfg, "--out", tmp_path / "out", "--quiet"], capsys)
    assert rc == 2 and fragment in _one_line(err)


def test_output_below_a_regular_file(tmp_path, capsys):
    cfg = _config(tmp_path)
    (tmp_path / "afile").write_text("x")
    rc, err = _cli(["simulate", cfg, "--out", tmp_path / "afile" / "out", "--quiet"], capsys)
    assert rc in (1, 2) and "afile" in _one_line(err)
    assert (tmp_path / "afile").read_text() == "x"


# -- 3. experiment files (pipeline run) ----------------------------------------------------------
SIM = SMALL_TUBE

EXPERIMENT = textwrap.dedent("""
    [experiment]
    title = "a synthetic experiment"
    question = "does a bad field give one clear line?"
    paper = "none"
    datasets = []
    periodic_tolerance = 1e-6

    [[simulations]]
    label = "tube"
    config = "simulations/tube.toml"

    [[metrics]]
    id = "eta_max"
    description = "largest displacement"
    role = "consistency"
    extract = "probe_max"
    simulation = "tube"
    args = { column = "eta_mid_m" }
    compare = "relative_error"
    reference = { value = 1e-4, unit = "m", source = "a synthetic number" }
    threshold = 1000.0
    threshold_unit = "-"
    threshold_reason = "a synthetic bound"
""")

EXPERIMENT_EDITS = {
    "threshold a string": ("threshold = 1000.0\n", 'threshold = "0.5x"\n', "threshold"),
    "list threshold for a relative error": ("threshold = 1000.0\n", "threshold = [0.1, 0.5]\n", "threshold"),
    "within with a scalar": ('compare = "relative_error"', 'compare = "within"', "threshold"),
    "reversed within": (
        'compare = "relative_error"\nreference = { value = 1e-4, unit = "m", source = "a synthetic number" }\n'
        'threshold = 1000.0\nthreshold_unit = "-"',
        'compare = "within"\nthreshold = [0.5, 0.1]\nthreshold_unit = "m"',
        "threshold",
    ),
    "threshold nan": ("threshold = 1000.0\n", "threshold = nan\n", "threshold"),
    "reference a string": (
        'reference = { value = 1e-4, unit = "m", source = "a synthetic number" }',
        'reference = "0.8 mm"',
        "reference",
    ),
    "zero reference": ("value = 1e-4", "value = 0.0", "reference"),
    # a length in mm is converted (units at the edge); a pressure for a length is refused
    "reference unit differs": ('unit = "m", source', 'unit = "Pa", source', "reference"),
    "column typo in args": ('column = "eta_mid_m"', 'column = "eta_mid"', "args"),
    "unknown argument": ('args = { column = "eta_mid_m" }', 'args = { column = "eta_mid_m", colour = 1 }', "args"),
    "unknown extractor": ('extract = "probe_max"', 'extract = "probe_maximum"', "extract"),
    "unknown comparison": ('compare = "relative_error"', 'compare = "roughly"', "compare"),
    "unknown role": ('role = "consistency"', 'role = "proof"', "role"),
    "no threshold reason": ('threshold_reason = "a synthetic bound"\n', "", "threshold_reason"),
    "unknown simulation": ('simulation = "tube"', 'simulation = "pipe"', "simulation"),
    "unknown dataset": ("datasets = []", 'datasets = ["no-such-data"]', "datasets"),
    "unknown top key": ("[experiment]", "[experimentt]", ""),
    "unknown figure": ('paper = "none"', 'paper = "none"\nfigure = "spiral"', "figure"),
    "sweep of unequal lists": (
        'config = "simulations/tube.toml"',
        'config = "simulations/tube.toml"\n[simulations.sweep]\n"inlet.mean_pa" = [1.0, 2.0]\n"outlet.mean_pa" = [1.0]',
        "sweep",
    ),
    "missing config": ('config = "simulations/tube.toml"', 'config = "simulations/pipe.toml"', "config"),
    "both tolerance and transient": ("periodic_tolerance = 1e-6", 'periodic_tolerance = 1e-6\ntransient = "x"', ""),
    "duplicate metric id": (
        'threshold_reason = "a synthetic bound"\n',
        'threshold_reason = "a synthetic bound"\n[[metrics]]\nid = "eta_max"\nrole = "consistency"\n'
        'extract = "probe_max"\nsimulation = "tube"\nargs = { column = "eta_mid_m" }\ncompare = "none"\n',
        "id",
    ),
    "bad override key": (
        'config = "simulations/tube.toml"',
        'config = "simulations/tube.toml"\n[simulations.set]\n"vessel.radius" = 0.01',
        "radius",
    ),
    # issue 23's corpus: tables that are not tables, strings for flags, ids that name paths
    "set not a table": ('config = "simulations/tube.toml"', 'config = "simulations/tube.toml"\nset = 3', "set"),
    "calibrated a string": (
        'config = "simulations/tube.toml"',
        'config = "simulations/tube.toml"\ncalibrated = "yes"',
        "calibrated",
    ),
    "empty metric id": ('id = "eta_max"', 'id = ""', "id"),
    "path-like metric id": ('id = "eta_max"', 'id = "../../etc/passwd"', "id"),
    "override value out of range": (
        'config = "simulations/tube.toml"',
        'config = "simulations/tube.toml"\n[simulations.set]\n"vessel.radius_m" = -1.0',
        "radius_m",
    ),
}


def _project(tmp: Path, experiment: str) -> Path:
    proj = tmp / "proj"
    (proj / "experiments" / "simulations").mkdir(parents=True)
    (proj / "experiments" / "simulations" / "tube.toml").write_text(SIM)
    (proj / "experiments" / "mine.toml").write_text(experiment)
    return proj


def test_the_corpus_experiment_runs(finished):
    """The corpus' experiment as written runs (the run of the `finished` fixture, which each
    edit below starts from): what refuses an edit is the edit."""
    proj, runs = finished
    doc = json.loads((runs / "mine" / "metrics.json").read_text())
    eta_max = [m for m in doc["metrics"] if m["id"] == "eta_max"]
    assert len(eta_max) == 1 and eta_max[0]["passed"] is True, doc["metrics"]


@pytest.mark.parametrize("array", ["simulations", "metrics"])
def test_experiment_arrays_that_are_not_tables(tmp_path, capsys, array):
    head, sims, metrics = (
        EXPERIMENT.partition("[[simulations]]")[0],
        *EXPERIMENT.split("[[simulations]]")[1].split("[[metrics]]"),
    )
    kept = "[[metrics]]" + metrics if array == "simulations" else "[[simulations]]" + sims
    proj = _project(tmp_path, f"{array} = [1, 2]\n" + head + kept)
    rc, err = _cli(["run", "mine", "--root", proj, "--runs", tmp_path / "runs", "--quiet"], capsys)
    line = _one_line(err)
    assert rc == 2 and "mine.toml" in line and f"[[{array}]] #1" in line and "a table" in line, line
    assert not (tmp_path / "runs" / "mine").exists()


@pytest.mark.parametrize("name", sorted(EXPERIMENT_EDITS))
def test_experiment_files(finished, tmp_path, capsys, name):
    old, new, fragment = EXPERIMENT_EDITS[name]
    assert old in EXPERIMENT, name
    proj = _project(tmp_path, EXPERIMENT.replace(old, new, 1))
    runs = tmp_path / "runs"
    shutil.copytree(finished[1], runs)  # an earlier, good result of the same experiment
    earlier = (runs / "mine" / "metrics.json").read_bytes()
    rc, err = _cli(["run", "mine", "--root", proj, "--runs", runs, "--quiet"], capsys)
    line = _one_line(err)
    assert rc == 2 and ("mine.toml" in line or "tube.toml" in line), line
    assert fragment in line, line
    assert (runs / "mine" / "metrics.json").read_bytes() == earlier  # the earlier result stands


# -- 4. finished run folders (check, report, record) ---------------------------------------------
@pytest.fixture(scope="module")
def finished(shared_once):
    """(project, runs folder) of one `pipeline run` of the corpus' experiment, made once for
    the session's workers (conftest.shared_once: a module's fixture is made again on each
    worker that runs one of its tests, and this one is a whole run); readers copy it."""

    def make(out: Path) -> None:
        proj = _project(out, EXPERIMENT)
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            rc = cli.main(["run", "mine", "--root", str(proj), "--runs", str(out / "runs"), "--quiet"])
        assert rc == 0, err.getvalue()

    out = shared_once("bad-input-finished", make)
    return out / "proj", out / "runs"


def _break_metrics_key(folder: Path):
    doc = json.loads((folder / "metrics.json").read_text())
    del doc["metrics"]
    (folder / "metrics.json").write_text(json.dumps(doc))


def _null_value(folder: Path):
    doc = json.loads((folder / "metrics.json").read_text())
    doc["metrics"][0]["value"] = None
    (folder / "metrics.json").write_text(json.dumps(doc))


def _nan_probe(folder: Path):
    from pipeline.tables import read_table, write_table

    p = folder / "tube" / "probes.parquet"
    cols = read_table(p)
    cols["eta_mid_m"][3] = np.nan
    write_table(p, cols)


def _old_layout(folder: Path):
    """A simulation folder as written before the Parquet/netCDF layout."""
    sim = folder / "tube"
    for name in ("probes.parquet", "profiles_mid.parquet", "fields.nc"):
        (sim / name).unlink()
    (sim / "probes.csv").write_text("time_s,eta_mid_m\n0.0,0.0\n")


RUN_FOLDER_DAMAGE = {
    "metrics.json without metrics": _break_metrics_key,
    "metrics.json binary": lambda f: (f / "metrics.json").write_bytes(bytes(range(256))),
    "metrics.json truncated": lambda f: (f / "metrics.json").write_text((f / "metrics.json").read_text()[:100]),
    "a metric value null": _null_value,
    "a simulation folder missing": lambda f: shutil.rmtree(f / "tube"),
    "probes.parquet truncated": lambda f: (f / "tube" / "probes.parquet").write_bytes(b"PAR1\x15\x04"),
    "probes.parquet with NaN": _nan_probe,
    "fields.nc truncated": lambda f: (f / "tube" / "fields.nc").write_bytes(b"CDF\x02\x00"),
    "simulation folder of the old CSV layout": _old_layout,
    "run.json without run_id": lambda f: (f / "run.json").write_text("{}"),
    "config.resolved.toml broken": lambda f: (f / "tube" / "config.resolved.toml").write_text("[vessel\n"),
}


@pytest.mark.parametrize("command", ["check", "record", "report"])
@pytest.mark.parametrize("damage", sorted(RUN_FOLDER_DAMAGE))
def test_damaged_run_folders(finished, tmp_path, capsys, command, damage):
    proj, runs = finished
    copy = tmp_path / "runs"
    shutil.copytree(runs, copy)
    RUN_FOLDER_DAMAGE[damage](copy / "mine")
    before = sorted(p.name for p in (copy / "mine").iterdir())
    if command == "record":
        argv = ["record", copy / "mine", "--quiet"]
    else:
        argv = [command, "mine", "--root", proj, "--runs", copy] + (["--quiet"] if command == "report" else [])
    rc, err = _cli(argv, capsys)
    # check, like record and report, reads the folder whole before it gives a verdict (issue 23)
    line = _one_line(err)
    assert rc == 2, line
    assert "mine" in line and "expected" in line, line
    assert sorted(p.name for p in (copy / "mine").iterdir()) == before  # nothing added, nothing lost


# -- 5. datasets (pipeline run, pipeline dataset-checksums) ---------------------------------------
def _series_dataset(root: Path, csv_text: str, manifest_extra: str = "") -> Path:
    ds = root / "bench"
    ds.mkdir(parents=True)
    (ds / "bench.csv").write_text(csv_text)
    (ds / "manifest.toml").write_text(
        textwrap.dedent(f"""
        [dataset]
        name = "bench"
        title = "a synthetic bench series"
        citation = "synthetic, written by the test"
        description = "SYNTHETIC: a bench series written by the test, not a measurement"
        {manifest_extra}
        [[files]]
        path = "bench.csv"
        sha256 = ""
        [files.columns.time_s]
        quantity = "time"
        unit = "s"
        kind = "measured"
        source = "synthetic"
        canonical = "time_s"
        [files.columns.d_mm]
        quantity = "diameter at mid-tube"
        unit = "mm"
        kind = "measured"
        source = "synthetic"
        canonical = "diameter_mid_m"
        """)
    )
    return ds


DATASETS = {
    "empty file": ("", "header"),
    "NaN cell": ("time_s,d_mm\n0.0,22.0\n0.5,nan\n1.0,22.0\n", "d_mm"),
    "empty cell": ("time_s,d_mm\n0.0,22.0\n0.5,\n1.0,22.0\n", "d_mm"),
    "text cell": ("time_s,d_mm\n0.0,22.0\n0.5,wide\n1.0,22.0\n", "d_mm"),
    "duplicate times": ("time_s,d_mm\n0.0,22.0\n0.5,23.0\n0.5,23.0\n1.0,22.0\n", "time_s"),
    "times decrease": ("time_s,d_mm\n0.0,22.0\n0.5,23.0\n0.4,23.0\n", "time_s"),
    "one row": ("time_s,d_mm\n0.0,22.0\n", "rows"),
    "header only": ("time_s,d_mm\n", "rows"),
    "no time column": ("t,d_mm\n0.0,22.0\n1.0,22.0\n", "column t"),
}


@pytest.mark.parametrize("name", sorted(DATASETS))
def test_series_datasets(tmp_path, capsys, name):
    text, fragment = DATASETS[name]
    _series_dataset(tmp_path / "data", text)
    rc, err = _cli(["dataset-checksums", "bench", "--root", tmp_path / "data"], capsys)
    assert rc == 0, err  # the checksums of whatever is there
    from pipeline.datasets import load_dataset

    with pytest.raises(Exception) as info:
        load_dataset("bench", tmp_path / "data")
    from pipeline.errors import PipelineError

    assert isinstance(info.value, PipelineError), repr(info.value)
    assert "bench" in str(info.value) and fragment in str(info.value)


MANIFESTS = {
    "syntax": ("[dataset\n", "valid TOML"),
    "unknown key": (None, "colour"),
    "missing file": (None, "missing.csv"),
    "dataset not a table": ('dataset = "bench"\n[[files]]\npath = "bench.csv"\nsha256 = ""\n', "[dataset]"),
    "files not tables": ('files = ["bench.csv"]\n[dataset]\nname = "bench"\n', "[[files]]"),
}


@pytest.mark.parametrize("name", sorted(MANIFESTS))
def test_dataset_manifests(tmp_path, capsys, name):
    text, fragment = MANIFESTS[name]
    ds = _series_dataset(tmp_path / "data", "time_s,d_mm\n0.0,22.0\n1.0,22.0\n")
    manifest = ds / "manifest.toml"
    if name in ("syntax", "dataset not a table", "files not tables"):
        manifest.write_text(text)
    elif name == "unknown key":
        manifest.write_text(manifest.read_text().replace('citation = "', 'colour = "red"\ncitation = "'))
    else:
        manifest.write_text(manifest.read_text().replace('path = "bench.csv"', 'path = "missing.csv"'))
    rc, err = _cli(["dataset-checksums", "bench", "--root", tmp_path / "data"], capsys)
    assert rc == 2 and fragment in _one_line(err)


# -- 6. sweeps ------------------------------------------------------------------------------------
SWEEP = textwrap.dedent("""
    [sweep]
    base = "{base}"
    metrics = ["eta_max"]
    [sweep.grid]
    "vessel.young_modulus_pa" = [5e5, 1e6]
""")

SWEEP_EDITS = {
    "zero time step in a grid": (
        '"vessel.young_modulus_pa" = [5e5, 1e6]',
        '"numerics.time_step_s" = [0.0, 0.01]',
        "time_step_s",
    ),
    "radius out of range": ('"vessel.young_modulus_pa" = [5e5, 1e6]', '"vessel.radius_m" = [-1.0, 0.01]', "radius_m"),
    "empty grid": ('"vessel.young_modulus_pa" = [5e5, 1e6]', '"vessel.young_modulus_pa" = []', "young_modulus_pa"),
    "unknown metric": ('metrics = ["eta_max"]', 'metrics = ["eta_maximum"]', "metrics"),
    "unknown key": ('metrics = ["eta_max"]', 'metrics = ["eta_max"]\nmethod = "guess"', "method"),
    "negative seed": (
        '[sweep.grid]\n"vessel.young_modulus_pa" = [5e5, 1e6]',
        '[sweep.sample]\nmethod = "sobol"\nn = 4\nseed = -1\n'
        '[sweep.sample.ranges]\n"vessel.young_modulus_pa" = [5e5, 1e6]',
        "seed",
    ),
    "huge sample": (
        '[sweep.grid]\n"vessel.young_modulus_pa" = [5e5, 1e6]',
        '[sweep.sample]\nmethod = "sobol"\nn = 1000000000\nseed = 1\n'
        '[sweep.sample.ranges]\n"vessel.young_modulus_pa" = [5e5, 1e6]',
        "n",
    ),
    "base a folder": ('base = "{base}"', 'base = "."', "base"),
    "base not TOML": ('base = "{base}"', 'base = "broken.toml"', "TOML"),
    "base binary": ('base = "{base}"', 'base = "binary.toml"', "UTF-8"),
    "syntax": ("[sweep]", "[sweep", "TOML"),
}


@pytest.mark.parametrize("name", sorted(SWEEP_EDITS))
def test_sweep_files(tmp_path, capsys, name):
    old, new, fragment = SWEEP_EDITS[name]
    proj = _project(tmp_path, EXPERIMENT)
    spec = tmp_path / "sweep.toml"
    spec.write_text(SWEEP.replace(old, new, 1).format(base=proj / "experiments" / "mine.toml"))
    (tmp_path / "broken.toml").write_text("[vessel\n")
    (tmp_path / "binary.toml").write_bytes(bytes(range(256)))
    out = tmp_path / "out"
    rc, err = _cli(["sweep", spec, "--out", out, "--quiet"], capsys)
    line = _one_line(err)
    assert rc == 2 and fragment in line, line
    assert not out.exists()  # validated whole before the output folder is made


@pytest.mark.parametrize(
    "extra, fragment",
    [
        (["--workers", "-3"], "workers"),
        (["--scheduler", "tcp://"], "scheduler"),
        (["--scheduler", "carrier-pigeon"], "scheduler"),
    ],
)
def test_sweep_options(tmp_path, capsys, extra, fragment):
    proj = _project(tmp_path, EXPERIMENT)
    spec = tmp_path / "sweep.toml"
    spec.write_text(SWEEP.format(base=proj / "experiments" / "mine.toml"))
    out = tmp_path / "out"
    rc, err = _cli(["sweep", spec, "--out", out, "--quiet", *extra], capsys)
    assert rc == 2 and fragment in _one_line(err)
    assert not out.exists()


@pytest.mark.parametrize("state", ["a file", "a corrupt sweep.json", "another sweep's folder"])
def test_sweep_output_folders(tmp_path, capsys, state):
    proj = _project(tmp_path, EXPERIMENT)
    spec = tmp_path / "sweep.toml"
    spec.write_text(SWEEP.format(base=proj / "experiments" / "mine.toml"))
    out = tmp_path / "out"
    if state == "a file":
        out.write_text("x")
    else:
        out.mkdir()
        (out / "sweep.json").write_text("{not json" if state == "a corrupt sweep.json" else '{"fingerprint": "0"}')
    before = out.read_bytes() if out.is_file() else (out / "sweep.json").read_bytes()
    rc, err = _cli(["sweep", spec, "--out", out, "--quiet"], capsys)
    assert rc == 2 and "out" in _one_line(err)
    assert (out.read_bytes() if out.is_file() else (out / "sweep.json").read_bytes()) == before


@pytest.mark.parametrize(
    "extra, fragment", [(["--workers", "0"], "workers"), (["--scheduler", "tcp://localhost"], "scheduler")]
)
def test_calibration_by_simulation_options(capsys, extra, fragment):
    rc, err = _cli(["calibrate", "texas-heart-latex-tube", "--simulated", *extra], capsys)
    assert rc == 2 and fragment in _one_line(err)


def test_corpus_size():
    """The corpus holds at least a hundred cases over every command."""
    n = (
        len(CONFIG_VALUES)
        + len(TABLES)
        + 3
        + len(CONFIG_FILES)
        + 1
        + len(EXPERIMENT_EDITS)
        + 3 * len(RUN_FOLDER_DAMAGE)
        + len(DATASETS)
        + len(MANIFESTS)
        + len(SWEEP_EDITS)
        + 3
        + 3
        + 2
        + len(NETWORK_EDITS)
    )
    assert n >= 100, n
    assert os.environ.get("PYTEST_XDIST_WORKER") is None or n


# -- 9. network configurations (pipeline simulate) -------------------------------------------------
NETWORK = textwrap.dedent(
    """
    [fluid]
    density_kg_m3 = 1060.0
    viscosity_pa_s = 4.0e-3
    [network]
    reference_pressure_pa = 9466.7
    [model]
    corrections = []
    [numerics]
    duration_s = 0.2
    time_step_s = 0.01
    axial_elements = 4
    radial_nodes = 6
    [[vessel]]
    name = "aorta"
    radius_m = 0.0086
    length_m = 0.086
    wall_thickness_m = 0.001032
    young_modulus_pa = 5.0e5
    [vessel.inlet]
    condition = "flow"
    kind = "fourier"
    frequency_hz = 5.0
    mean_m3_s = 1e-5
    cos_m3_s = [-1e-5]
    [[vessel]]
    name = "left"
    parent = "aorta"
    radius_m = 0.006
    length_m = 0.085
    wall_thickness_m = 0.00072
    young_modulus_pa = 7.0e5
    [vessel.outlet]
    condition = "resistance"
    resistance_pa_s_m3 = 1e8
    [[vessel]]
    name = "right"
    parent = "aorta"
    radius_m = 0.006
    length_m = 0.085
    wall_thickness_m = 0.00072
    young_modulus_pa = 7.0e5
    [vessel.outlet]
    condition = "resistance"
    resistance_pa_s_m3 = 1e8
    """
)


def _edit(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


NETWORK_EDITS = [
    # (name, edit, what the line names)
    (
        "cycle",
        lambda t: _edit(
            _edit(t, 'name = "left"\nparent = "aorta"', 'name = "left"\nparent = "right"'),
            'name = "right"\nparent = "aorta"',
            'name = "right"\nparent = "left"',
        ),
        "parent",
    ),
    ("unknown-parent", lambda t: _edit(t, 'parent = "aorta"', 'parent = "aortaa"'), "'left': parent"),
    ("no-root", lambda t: _edit(t, 'name = "aorta"\n', 'name = "aorta"\nparent = "left"\n'), "root"),
    ("two-roots", lambda t: _edit(t, 'name = "right"\nparent = "aorta"\n', 'name = "right"\n'), "'right'"),
    ("duplicate-name", lambda t: _edit(t, 'name = "right"', 'name = "left"'), "'left': name"),
    (
        "inlet-off-root",
        lambda t: _edit(
            t,
            '[vessel.outlet]\ncondition = "resistance"\nresistance_pa_s_m3 = 1e8\n[[vessel]]',
            '[vessel.inlet]\ncondition = "flow"\nkind = "fourier"\nfrequency_hz = 5.0\n'
            '[vessel.outlet]\ncondition = "resistance"\nresistance_pa_s_m3 = 1e8\n[[vessel]]',
        ),
        "'left': inlet",
    ),
    ("leaf-without-outlet", lambda t: t[: t.rindex("[vessel.outlet]")], "'right': outlet"),
    (
        "outlet-on-inner",
        lambda t: _edit(
            t,
            '[[vessel]]\nname = "left"',
            '[vessel.outlet]\ncondition = "resistance"\nresistance_pa_s_m3 = 1e8\n[[vessel]]\nname = "left"',
        ),
        "'aorta': outlet",
    ),
    (
        "taper-to-zero",
        lambda t: _edit(
            t,
            'name = "left"\nparent = "aorta"\nradius_m = 0.006',
            'name = "left"\nparent = "aorta"\ninlet_radius_m = 0.006\noutlet_radius_m = 0.0',
        ),
        "'left': outlet_radius_m",
    ),
    (
        "taper-half-given",
        lambda t: _edit(
            t,
            'name = "left"\nparent = "aorta"\nradius_m = 0.006',
            'name = "left"\nparent = "aorta"\ninlet_radius_m = 0.006',
        ),
        "'left': outlet_radius_m",
    ),
    (
        "taper-beside-radius",
        lambda t: _edit(
            t, 'name = "left"\nparent = "aorta"\n', 'name = "left"\nparent = "aorta"\noutlet_radius_m = 0.004\n'
        ),
        "'left': outlet_radius_m",
    ),
    ("mixed-single-sections", lambda t: t + '[inlet]\ncondition = "flow"\n', "[inlet]"),
    ("mixed-vessel-table", lambda t: t[: t.index("[[vessel]]")] + "[vessel]\nradius_m = 0.01\n", "[vessel]"),
    ("bad-name", lambda t: _edit(t, 'name = "right"', 'name = "Right Iliac"'), "name"),
    ("unknown-vessel-key", lambda t: _edit(t, 'name = "right"\n', 'name = "right"\ncolour = "red"\n'), "colour"),
    (
        "bad-vessel-value",
        lambda t: _edit(t, "young_modulus_pa = 7.0e5\n[vessel.outlet]", "young_modulus_pa = -7.0e5\n[vessel.outlet]"),
        "'left': young_modulus_pa",
    ),
    (
        "bad-outlet-value",
        lambda t: _edit(t, "resistance_pa_s_m3 = 1e8", "resistance_pa_s_m3 = -1e8"),
        "'left': outlet.resistance_pa_s_m3",
    ),
    ("bad-inlet-kind", lambda t: _edit(t, 'kind = "fourier"', 'kind = "sine"'), "'aorta': inlet.kind"),
    ("corrections", lambda t: _edit(t, "corrections = []", 'corrections = ["epsilon-paper"]'), "[model] corrections"),
    (
        "total-pressure",
        lambda t: _edit(
            t, "reference_pressure_pa = 9466.7", 'reference_pressure_pa = 9466.7\njunction = "total-pressure"'
        ),
        "[network] junction",
    ),
    (
        "junction-law",
        lambda t: _edit(t, "reference_pressure_pa = 9466.7", 'reference_pressure_pa = 9466.7\njunction = "momentum"'),
        "[network] junction",
    ),
    (
        "network-key",
        lambda t: _edit(t, "reference_pressure_pa = 9466.7", "reference_pressure_pa = 9466.7\nroot = 1"),
        "[network] root",
    ),
    (
        "free-boundary-epsilon-paper",
        lambda t: _edit(t, "corrections = []", 'corrections = ["epsilon-paper"]\nformulation = "free-boundary"'),
        "[model] corrections",
    ),
    (
        "free-boundary-total-pressure",
        lambda t: _edit(
            _edit(t, "corrections = []", 'corrections = []\nformulation = "free-boundary"'),
            "reference_pressure_pa = 9466.7",
            'reference_pressure_pa = 9466.7\njunction = "total-pressure"',
        ),
        "[network] junction",
    ),
    (
        "free-boundary-periodic-without-tolerance",
        lambda t: _edit(t, "corrections = []", 'corrections = []\nformulation = "free-boundary"'),
        "[numerics] periodic_tolerance",
    ),
    (
        "free-boundary-p1",
        lambda t: _edit(
            _edit(t, "corrections = []", 'corrections = []\nformulation = "free-boundary"'),
            "radial_nodes = 6",
            'radial_nodes = 6\nradial_basis = "p1"\nstart = "rest"',
        ),
        "[numerics] radial_basis",
    ),
    (
        "expansion-periodic-tolerance",
        lambda t: _edit(t, "radial_nodes = 6", "radial_nodes = 6\nperiodic_tolerance = 1e-8"),
        "[numerics] periodic_tolerance",
    ),
]


@pytest.mark.parametrize("name, edit, fragment", NETWORK_EDITS, ids=[n for n, _, _ in NETWORK_EDITS])
def test_network_configurations(tmp_path, capsys, name, edit, fragment):
    cfg = tmp_path / "net.toml"
    cfg.write_text(edit(NETWORK))
    rc, err = _cli(["simulate", cfg, "--out", tmp_path / "out", "--quiet"], capsys)
    line = _one_line(err)
    assert rc == 2 and "net.toml" in line and fragment in line and "expected" in line, line
    assert not (tmp_path / "out").exists()


def test_the_network_corpus_base_runs(tmp_path, capsys):
    cfg = tmp_path / "net.toml"
    cfg.write_text(NETWORK)
    rc, err = _cli(["simulate", cfg, "--out", tmp_path / "out", "--quiet"], capsys)
    assert rc == 0, err
    assert (tmp_path / "out" / "vessels" / "left" / "probes.parquet").exists()
