"""A user's own folder outside the checkout: experiments and datasets found by ``--root``,
``check`` and ``report`` without names acting on what has run, and provenance saying which
files git tracks."""

import hashlib
import json
import math
import textwrap
from pathlib import Path

import pytest
from test_bad_input import SIM as CORPUS_SIM

from pipeline import cli

# the bad-input corpus' small tube, with a reference pressure (the catheter's series is gauge)
SIM = CORPUS_SIM.replace(
    "wall_viscosity_pa_s = 1000.0", "wall_viscosity_pa_s = 1000.0\nreference_pressure_pa = 10654.7"
)


_SERIES = 'dataset = "my-catheter", file = "cath.csv", series_column = "pressure_mid_pa", '


def _experiment(name: str, metric: str = "range_rms") -> str:
    return textwrap.dedent(f"""
        [experiment]
        title = "{name}: a user's bench"
        question = "is my catheter's pressure the model's?"
        paper = "none"
        datasets = ["my-catheter"]
        periodic_tolerance = 1e-6

        [[simulations]]
        label = "tube"
        config = "simulations/tube.toml"

        [[metrics]]
        id = "pressure_shape"
        description = "RMS error of the mid-tube pressure over its pulsatile range"
        role = "consistency"
        extract = "series_error"
        simulation = "tube"
        args = {{ column = "pressure_mid_pa", {_SERIES}metric = "{metric}" }}
        compare = "none"
        """)


@pytest.fixture(scope="module")
def user_folder(tmp_path_factory):
    """A folder with experiments/ and datasets/ of its own (synthetic numbers, marked so)."""
    proj = tmp_path_factory.mktemp("user") / "mine"
    (proj / "experiments" / "simulations").mkdir(parents=True)
    (proj / "experiments" / "simulations" / "tube.toml").write_text(SIM)
    (proj / "experiments" / "bench-a.toml").write_text(_experiment("bench-a"))
    (proj / "experiments" / "bench-b.toml").write_text(_experiment("bench-b", "amplitude"))
    ds = proj / "datasets" / "my-catheter"
    ds.mkdir(parents=True)
    rows = ["# SYNTHETIC (a test): not a measurement", "time_s,p_mmhg"]
    rows += [f"{i / 20},{80 + 15 * (1 - math.cos(2 * math.pi * i / 20)):.6f}" for i in range(20)]
    (ds / "cath.csv").write_text("\n".join(rows) + "\n")
    sha = hashlib.sha256((ds / "cath.csv").read_bytes()).hexdigest()
    (ds / "manifest.toml").write_text(
        textwrap.dedent(f"""
        [dataset]
        name = "my-catheter"
        citation = "none: synthetic numbers of the test suite"
        description = "a synthetic catheter pressure (gauge), for the tests"

        [[files]]
        path = "cath.csv"
        sha256 = "{sha}"

        [files.columns.time_s]
        quantity = "time"
        kind = "reconstructed"
        recipe = "synthetic"
        source = "tests/test_user_folder.py"

        [files.columns.p_mmhg]
        quantity = "mid-tube pressure against atmosphere"
        kind = "reconstructed"
        recipe = "synthetic"
        source = "tests/test_user_folder.py"
        canonical = "pressure_mid_pa"
        datum = "gauge"
        """)
    )
    return proj


def test_a_users_folder_runs_checks_and_reports_what_has_run(user_folder, tmp_path, capsys):
    runs = tmp_path / "runs"
    root = ["--root", str(user_folder), "--runs", str(runs)]
    # nothing has run: report and check say so in one line
    assert cli.main(["report", *root]) == 2
    assert "no finished run" in capsys.readouterr().err
    # the user's dataset is found beside the shipped ones (units from the column names)
    assert cli.main(["run", "bench-a", *root, "--quiet"]) == 0
    doc = json.loads((runs / "bench-a" / "metrics.json").read_text())
    m = doc["metrics"][0]
    assert m["compared_with"]["dataset"] == "my-catheter" and "reference_pressure_pa = 10654.7 Pa" in m["notes"][0]
    # provenance: files outside any repository are said to be
    files = doc["provenance"]["files"]
    assert files and all(v == "outside a git repository" for v in files.values()), files
    assert any(k.endswith("bench-a.toml") for k in files) and any(k.endswith("cath.csv") for k in files)
    capsys.readouterr()
    # only bench-a has run: check and report without names act on it (bench-b is not an error)
    assert cli.main(["check", *root]) == 0
    out = capsys.readouterr().out
    assert "in 1 experiment(s)" in out
    assert cli.main(["report", *root, "--quiet"]) == 0
    md = (runs / "report" / "report.md").read_text()
    assert "bench-a: a user's bench" in md and "bench-b" not in md
    assert "not tracked unchanged by git" in md and "outside a git repository" in md


def test_a_shipped_run_lists_its_files_as_tracked():
    from pipeline.validation import files_status

    root = Path(__file__).resolve().parent.parent
    status = files_status([root / "experiments" / "texas-heart-latex-tube.toml", Path(__file__)])
    assert set(status) == {"experiments/texas-heart-latex-tube.toml", "tests/test_user_folder.py"}
    assert all(v in ("tracked, unchanged", "tracked, modified", "untracked") for v in status.values())
