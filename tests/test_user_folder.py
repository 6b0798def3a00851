"""A user's own folder outside the checkout: experiments and datasets found by ``--root``,
``check`` and ``report`` without names acting on what has run, and provenance saying which
files git tracks."""

import json
import shutil
from pathlib import Path

from pipeline import cli


def test_a_users_folder_runs_checks_and_reports_what_has_run(user_folder, user_finished_run, tmp_path, capsys):
    """The user's folder (conftest.user_folder, helpers.user_project) as `--root`: its
    experiments run with its dataset (the session's run of them, conftest.user_finished_run:
    a whole run is some seconds of processor time, and that one is a user's own); `check` and
    `report` without names act on what has run in a runs folder, here bench-a alone."""
    runs = tmp_path / "runs"
    root = ["--root", str(user_folder), "--runs", str(runs)]
    # nothing has run: report and check say so in one line
    assert cli.main(["report", *root]) == 2
    assert "no finished run" in capsys.readouterr().err
    assert cli.main(["check", *root]) == 2
    assert "no finished run" in capsys.readouterr().err
    shutil.copytree(user_finished_run / "bench-a", runs / "bench-a")
    # the user's dataset is found beside the shipped ones (units from the column names)
    doc = json.loads((runs / "bench-a" / "metrics.json").read_text())
    m = doc["metrics"][0]
    assert m["compared_with"]["dataset"] == "my-catheter" and "reference_pressure_pa = 10654.7 Pa" in m["notes"][0]
    # provenance: files outside any repository are said to be
    files = doc["provenance"]["files"]
    assert files and all(v == "outside a git repository" for v in files.values()), files
    assert any(k.endswith("bench-a.toml") for k in files) and any(k.endswith("cath.csv") for k in files)
    assert all(str(user_folder) in k for k in files if k.endswith((".toml", ".csv"))), files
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
