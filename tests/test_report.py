"""The report: structure, images, reproducibility, and a headless browser rendering it."""

import base64
import io
import json
import re
import shutil
import subprocess
from html import escape as html_escape
from pathlib import Path

import pytest
from conftest import USER_EXPERIMENTS

from pipeline.experiments import EXPERIMENTS_DIR
from pipeline.report import write_report
from pipeline.report.build import TIMESTAMP_MARK

SHIPPED = sorted(p.stem for p in EXPERIMENTS_DIR.glob("*.toml"))
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _png_ok(data: bytes) -> bool:
    import matplotlib.image as mpimg

    img = mpimg.imread(io.BytesIO(data), format="png")
    return img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100


def test_report_lists_every_experiment_and_metric(main_job):
    md = (main_job / "report" / "report.md").read_text()
    html = (main_job / "report" / "index.html").read_text()
    for name in SHIPPED:
        doc = json.loads((main_job / name / "metrics.json").read_text())
        assert f"## {doc['title']}" in md
        for m in doc["metrics"]:
            row = [line for line in md.splitlines() if line.startswith(f"| {name} | {m['id']} |")]
            assert len(row) == 1, m["id"]
            if m["compare"] != "none":
                assert str(m["threshold_unit"]) in row[0]
        assert f"img/{name}.png" in md
    assert "Verification of the solver" in md and "order in t" in md
    assert "Provenance" in md and "SHA-256" in md and f"pipeline run --runs {main_job}" in md
    assert "reconstructed" in md
    # the HTML is self-contained: every image inline, and decodable
    imgs = re.findall(r'src="data:image/png;base64,([^"]+)"', html)
    assert len(imgs) == md.count("](img/") >= 2 * len(SHIPPED) - 1  # a figure and an error panel each
    assert all(_png_ok(base64.b64decode(b)) for b in imgs)
    assert "http://" not in html and "https://" not in html
    # nothing hides the page: outside comments, every experiment's heading is there
    visible = re.sub(r"<!--.*?-->", "", html, flags=re.S)
    assert "<!--" not in visible
    for name in SHIPPED:
        title = json.loads((main_job / name / "metrics.json").read_text())["title"]
        assert re.search(r'<h2 id="[a-z0-9-]+">' + re.escape(html_escape(title)) + "</h2>", visible), title


def test_two_reports_of_the_same_runs_are_identical_but_for_the_marked_line(main_job, tmp_path):
    again = write_report(main_job, SHIPPED, tmp_path / "report2", timestamp="1970-01-01 00:00:00 UTC")

    def strip(text):
        return [line for line in text.splitlines() if TIMESTAMP_MARK not in line]

    a = (main_job / "report" / "report.md").read_text()
    b = (again / "report.md").read_text()
    assert sum(TIMESTAMP_MARK in line for line in a.splitlines()) == 1
    assert strip(a) == strip(b)
    for name in SHIPPED:
        png = f"img/{name}.png"
        assert (main_job / "report" / png).read_bytes() == (again / png).read_bytes()


def test_the_reports_figures_are_drawn_afresh_byte_for_byte_on_a_new_and_on_a_reused_figure(main_job, tmp_path):
    """The report copies the figures the workers of `pipeline run` drew into each experiment
    folder (figure.png, judged.png, network-<label>.png). Drawn again here from the folders,
    each is the report's picture byte for byte: the figures are deterministic, the copies are
    of this run, and a figure drawn on the one figure a process reuses (plots._experiment_canvas,
    plots._judged_axes) is the one a new figure draws, whatever was drawn on it before.

    The order makes the last claim: the first experiment is drawn here on a new figure and
    matches the worker's copy, which the worker drew on its reused figure after other
    experiments (the one figure worker draws every folder in order: BackgroundRecorder.submit);
    the next ones are drawn here on the reused figure after other experiments than in the
    worker (other simulations, limits, legends and numbers of bars)."""
    from pipeline.network_layout import load_networks
    from pipeline.report import plots
    from pipeline.report.network_figure import network_figure, pictured
    from pipeline.runfolder import load_run

    img = main_job / "report" / "img"

    def same(draw, name: str, suffix: str) -> None:
        draw(load_run(main_job / name), tmp_path / "drawn.png")
        assert (tmp_path / "drawn.png").read_bytes() == (img / f"{name}{suffix}.png").read_bytes(), (name, suffix)

    plots._experiment_canvas.cache_clear()
    plots._judged_axes.cache_clear()
    # a new figure here; in the worker, the figure reused after armentano-human-femoral's (the
    # shipped experiments before it include two drawn on the experiment figure)
    first, then = "elastic-vs-viscoelastic", "texas-heart-latex-tube"
    assert SHIPPED.index(first) >= 2
    same(plots.experiment_figure, first, "")
    same(plots.judged_figure, first, "-judged")
    # reused here after elastic-vs-viscoelastic; in its worker, after other experiments
    same(plots.experiment_figure, then, "")
    same(plots.judged_figure, then, "-judged")
    name = "boileau-aortic-bifurcation"  # a network figure (drawn on a new figure each time)
    folder = main_job / name
    content = load_run(folder)
    nets = load_networks(folder, content.simulations)
    drawn = pictured(nets, content.metrics["configurations"])
    # one figure for the bifurcation's one tree, its zeroth order's; the others not drawn again
    assert list(drawn) == ["zeroth"] and sorted(drawn["zeroth"]) == sorted(nets) and len(nets) > 1
    assert sorted(p.name for p in folder.glob("network-*.png")) == [f"network-{label}.png" for label in drawn]
    label = next(iter(drawn))
    network_figure(nets[label], tmp_path / "net.png", nets[label].last_cycle())
    assert (tmp_path / "net.png").read_bytes() == (img / f"{name}-network-{label}.png").read_bytes()


@pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed")
def test_headless_chromium_renders_the_page(main_job, tmp_path):
    shot = tmp_path / "page.png"
    proc = subprocess.run(
        [
            CHROMIUM,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            f"--user-data-dir={tmp_path / 'profile'}",
            "--window-size=1280,4000",
            f"--screenshot={shot}",
            (main_job / "report" / "index.html").as_uri(),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert shot.exists() and _png_ok(shot.read_bytes())


def test_report_reads_as_prose(main_job):
    """Thresholds as a reader says them, comparisons in words, numbered captions, each
    citation once, differences with their units."""
    md = (main_job / "report" / "report.md").read_text()
    row = next(line for line in md.splitlines() if line.startswith("| texas-heart-latex-tube | max_displacement_mid |"))
    assert "≤ 1 %" in row and "relative error" in row and "relative_error" not in row
    assert "ratio_within" not in md and "less_than" not in md
    assert md.count("Figure 1.") >= 1 and f"*Figure {len(SHIPPED)}.*" in md
    assert "## References" in md
    citation = json.loads((main_job / "texas-heart-latex-tube" / "metrics.json").read_text())["datasets"]
    cite = citation["texas-heart-mock-loop"]["citation"]
    assert md.count(f"| {cite} |") == 1  # listed once, referred to by number
    diff = next(line for line in md.splitlines() if line.startswith("| max_displacement_mid | 0.0008 m |"))
    assert " m (" in diff.split("|")[5]  # the difference carries its unit


def test_named_run_rebuilds_the_report_from_every_finished_run(user_folder, user_finished_run, tmp_path):
    """A run of one experiment into a runs folder where others have run rebuilds the report
    from every finished run, not only the one just made, and its line to rebuild the page
    names every experiment on it (a user's folder of two, run early in the session, rather
    than a copy of the shipped set's runs, whose report the tests above read)."""
    from pipeline import cli

    runs = tmp_path / "runs"
    shutil.copytree(user_finished_run, runs, ignore=shutil.ignore_patterns("*.rrd", "*.mcap"))
    first, other = USER_EXPERIMENTS
    assert cli.main(["run", first, "--root", str(user_folder), "--runs", str(runs), "--quiet"]) == 0
    md = (runs / "report" / "report.md").read_text()
    assert f"img/{first}.png" in md and f"img/{other}.png" in md
    assert f"pipeline run {first} {other} --root {user_folder} --runs {runs}   # these experiments" in md


def test_a_named_run_into_a_fresh_folder_is_named_in_the_report(tmp_path):
    """A named run into a fresh runs folder: the report's line to rebuild the page names that
    experiment and that folder (apart from the test above, which waits for the session's run
    of every experiment)."""
    from pipeline import cli

    sub = tmp_path / "sub"
    assert cli.main(["run", "armentano-human-femoral", "--runs", str(sub), "--quiet"]) == 0
    md = (sub / "report" / "report.md").read_text()
    assert f"pipeline run armentano-human-femoral --runs {sub}" in md and "make run" not in md


def test_report_says_why(main_job):
    """Every metric's description, threshold reason and known-gap reason stand in the report;
    the benchmark's reference is named with who computed it; a table of contents links every
    section; no source path outside the repository; no empty kinds."""
    md = (main_job / "report" / "report.md").read_text()
    html = (main_job / "report" / "index.html").read_text()
    for name in SHIPPED:
        for m in json.loads((main_job / name / "metrics.json").read_text())["metrics"]:
            for key in ("description", "threshold_reason", "known_gap"):
                if m.get(key):
                    assert m[key].replace("|", "\\|") in md, (name, m["id"], key)
    rows = [line for line in md.splitlines() if line.startswith("| boileau-common-carotid | P_rms_zeroth |")]
    assert len(rows) == 1 and "simulated: 3D fluid-structure solution, Boileau et al. 2015" in rows[0], rows
    assert "reference_3d.csv of boileau-2015-common-carotid" in rows[0]
    anchors = re.findall(r'<h2 id="([a-z0-9-]+)">', html)
    assert len(anchors) == len(set(anchors)) >= len(SHIPPED) + 3
    for a in anchors:
        assert f'href="#{a}"' in html and f"](#{a})" in md, a
    assert "shared/" not in md and "(kinds: )" not in md
    assert "| experiment | file | git status |" in md  # the files each run used, with their git status


def test_the_verification_status_is_cached_by_the_model_code(tmp_path, monkeypatch):
    """The cache returns what was computed for the same code, recomputes when the file is
    damaged or the code changed, and a cache folder that cannot be written is not an error."""
    from pipeline.report import verification as ver

    calls = []

    def fake():
        calls.append(1)
        return {"orders": {"n": len(calls)}}

    monkeypatch.setattr(ver, "compute_status", fake)
    monkeypatch.setenv("PIPELINE_CACHE_DIR", str(tmp_path / "cache"))
    ver._verification_status.cache_clear()
    assert ver.verification_status() == {"orders": {"n": 1}}
    ver._verification_status.cache_clear()
    assert ver.verification_status() == {"orders": {"n": 1}} and len(calls) == 1  # from the file
    ver.cache_file().write_text("{not json")
    ver._verification_status.cache_clear()
    assert ver.verification_status() == {"orders": {"n": 2}}  # damaged: recomputed
    monkeypatch.setattr(ver, "code_key", lambda: "another code")
    ver._verification_status.cache_clear()
    assert ver.verification_status() == {"orders": {"n": 3}}  # another code: another entry
    (tmp_path / "cache").chmod(0o500)
    monkeypatch.setenv("PIPELINE_CACHE_DIR", str(tmp_path / "cache" / "sub"))
    ver._verification_status.cache_clear()
    assert ver.verification_status() == {"orders": {"n": 4}}  # not writable (as a user): computed anyway
    assert ver.verification_status(cached=False) == {"orders": {"n": 5}}
    ver._verification_status.cache_clear()


def test_the_reproduce_line_names_the_users_folders(tmp_path):
    """A report of experiments from a user's project folder, into a runs folder of its own,
    says how to rebuild it with both options; the shipped set in the checkout's runs/ is make run."""
    from pipeline.report.build import _reproduce

    checkout = Path(__file__).resolve().parent.parent
    mine = {"mine": {"experiment_file": str(tmp_path / "proj" / "experiments" / "mine.toml")}}
    line = _reproduce(["mine"], ["a", "b"], tmp_path / "runs", mine)
    assert line.startswith(f".venv/bin/pipeline run mine --root {tmp_path / 'proj'} --runs {tmp_path / 'runs'}")
    shipped = {"a": {"experiment_file": "experiments/a.toml"}, "b": {"experiment_file": "experiments/b.toml"}}
    assert _reproduce(["a", "b"], ["a", "b"], checkout / "runs", shipped).startswith("make run")
