"""A user's own folder outside the checkout: experiments and datasets found by ``--root``,
``check`` and ``report`` without names acting on what has run, and provenance saying which
files git tracks."""

import json
from pathlib import Path

import pytest
from helpers import user_project

from pipeline import cli


@pytest.fixture(scope="module")
def user_folder(tmp_path_factory):
    """A folder with experiments/ and datasets/ of its own (synthetic numbers, marked so)."""
    return user_project(tmp_path_factory.mktemp("user") / "mine")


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
