"""Faults at every moment (issue 23): an interrupted `pipeline run` leaves each earlier
experiment folder byte-identical or complete and new; a user's own files in an output folder
are kept; a folder that is not ours is refused before anything runs; deep nesting, a locked
runs folder, damaged or failed sweep points are one line with the documented exit code; a
recording on a disk with little room left is complete or absent, never damaged, and never
hangs."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import USER_EXPERIMENTS, user_run_args, user_run_command
from helpers import small_disk
from test_robustness import _alive, _children

from pipeline import cli
from pipeline.atomic import MARKER, folder_lock, remove_stale

ROOT = Path(__file__).resolve().parent.parent
BASE = ROOT / "experiments" / "simulations" / "texas-heart-latex-tube.toml"
TWO = USER_EXPERIMENTS
COMPLETE = (
    "metrics.json",
    "run.json",
    "timing.json",
    "figure.png",
    "recording.rrd",
    "recording.mcap",
    "foxglove-layout.json",
    MARKER,
)


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _small_config(tmp_path: Path, duration: float = 1.0) -> Path:
    cfg = tmp_path / "small.toml"
    text = BASE.read_text()
    assert "duration_s = 2.0" in text  # the shipped duration, shortened here
    cfg.write_text(text.replace("duration_s = 2.0", f"duration_s = {duration}"))
    for f in BASE.parent.glob("*.csv"):
        shutil.copy(f, tmp_path / f.name)
    return cfg


@pytest.fixture
def earlier_runs(user_finished_run, tmp_path):
    """A runs folder holding two complete, earlier experiment folders (the user's, conftest)."""
    runs = tmp_path / "runs"
    for name in TWO:
        shutil.copytree(user_finished_run / name, runs / name)
    return runs


def _complete_and_new(folder: Path, before: dict[str, bytes]) -> bool:
    now = _snapshot(folder)
    return all(f in now for f in COMPLETE) and now["run.json"] != before["run.json"]


#: (signal, moment): a stage of `pipeline run` over TWO as seen from outside it (a fraction of
#: a run's measured duration missed the stages whenever that run had met another load):
#: "started" (its lock on the runs folder taken: the first experiment loads and simulates),
#: "first simulated" (the second simulates while the first's recordings and figures are
#: written), "all simulated" (recordings and figures), "first swapped in" (the first folder
#: complete in its place; the second's swap and the report to come). Ctrl-C and SIGTERM take
#: one path (:func:`pipeline.children.terminate_as_interrupt`), so each stage is tried with one
#: of them; SIGKILL, which no handler sees, at two
MOMENTS = [
    (signal.SIGINT, "started"),
    (signal.SIGTERM, "all simulated"),
    (signal.SIGINT, "first swapped in"),
    (signal.SIGKILL, "first simulated"),
    (signal.SIGKILL, "first swapped in"),
]


def _wait_for(stage: str, proc: subprocess.Popen, runs: Path) -> bool:
    """Wait until the run reaches ``stage`` (MOMENTS): its lock file names it, or the line its
    stdout prints at that stage has come; False if it ended first."""
    if stage == "started":
        lock, deadline = runs / ".pipeline.lock", time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if lock.exists() and str(proc.pid) in lock.read_text():
                return True
            time.sleep(0.01)
        return False
    first, last = TWO[0], TWO[-1]
    want = {
        "first simulated": lambda line: line.startswith(f"{first}: ") and " metrics, " in line,
        "all simulated": lambda line: line.startswith(f"{last}: ") and " metrics, " in line,
        "first swapped in": lambda line: line.startswith(f"{first}: recording.rrd"),
    }[stage]
    assert proc.stdout is not None
    for raw in iter(proc.stdout.readline, b""):
        if want(raw.decode()):
            return True
    return False


def test_an_uninterrupted_run_replaces_each_earlier_folder_complete_and_new_and_keeps_the_users_files(
    earlier_runs, user_folder, capsys
):
    """Every earlier folder is replaced, complete and new; the files a user put into an
    experiment folder and into a simulation folder of it stay as they were. Two runs on one
    folder are refused, not interleaved: while another holds the runs folder, the run is
    refused with one line naming the holder and touches nothing; once let go, it goes, though
    killed runs left their lock file and staged folders there (as test_robustness's leave
    them), and removes those. (One run for these claims: each costs some seconds of processor
    time.)"""
    folder = earlier_runs / TWO[0]
    sim = next(p for p in folder.iterdir() if p.is_dir() and (p / "summary.json").exists())
    (folder / "notes.txt").write_text("reviewed")
    (folder / "screenshot.png").write_bytes(b"\x89PNG picture the user took")
    (sim / "mine.csv").write_text("a,b\n1,2\n")
    before = {n: _snapshot(earlier_runs / n) for n in TWO}
    with folder_lock(earlier_runs, "a test"):
        capsys.readouterr()
        assert cli.main(user_run_args(user_folder, earlier_runs)) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and "is writing here" in err and str(os.getpid()) in err, err
        assert {n: _snapshot(earlier_runs / n) for n in TWO} == before
    assert not [p for p in earlier_runs.iterdir() if ".tmp-" in p.name]  # nothing staged beside them
    # what a SIGKILLed run leaves: its lock file naming it, what it staged under its pid
    gone = subprocess.Popen(["true"])
    gone.wait()
    (earlier_runs / ".pipeline.lock").write_text(f"pipeline process {gone.pid}")
    for left in (f".{TWO[0]}.tmp-{gone.pid}-a1b2c3d4", f".report.tmp-{gone.pid}-e5f6a7b8"):
        (earlier_runs / left).mkdir()
        (earlier_runs / left / "metrics.json").write_text('{"metrics": [')
    # in this process (its forked workers inherit the imports): the interrupted runs below
    # are the ones that need a process of their own
    assert cli.main(user_run_args(user_folder, earlier_runs)) == 0
    assert not [p for p in earlier_runs.iterdir() if ".tmp-" in p.name or ".old-" in p.name]
    for n in TWO:
        assert _complete_and_new(earlier_runs / n, before[n])
    assert (folder / "notes.txt").read_text() == "reviewed"
    assert (folder / "screenshot.png").read_bytes() == b"\x89PNG picture the user took"
    assert (sim / "mine.csv").read_text() == "a,b\n1,2\n"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="signals as on Linux")
@pytest.mark.parametrize("sig,stage", MOMENTS, ids=[f"{s.name}-{m.replace(' ', '-')}" for s, m in MOMENTS])
def test_an_interrupted_run_leaves_each_earlier_folder_identical_or_complete(earlier_runs, user_folder, sig, stage):
    """An interrupt at one stage of a `pipeline run` over two finished experiments (each
    moment its own test, so that they run side by side): every folder is the earlier one byte
    for byte, or complete and new; the line says which. Whatever signal ends it, the caller's
    pipes close and no worker outlives it (the two record and draw what it has staged from
    the first simulation on); what a SIGKILL leaves under temporary names is what the next
    run removes first (:func:`pipeline.atomic.remove_stale`; the uninterrupted run above
    goes in a folder left so)."""
    before = {n: _snapshot(earlier_runs / n) for n in TWO}
    # not --quiet: the lines it prints as it goes mark the stages; unbuffered, as on a terminal
    proc = subprocess.Popen(
        user_run_command(user_folder, earlier_runs, quiet=False),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=ROOT,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    assert _wait_for(stage, proc, earlier_runs), f"the run ended before {stage!r}: {proc.communicate()}"
    kids = _children(proc.pid)
    assert stage == "started" or len(kids) >= 2, ("its recording and figure workers should be running", kids)
    proc.send_signal(sig)
    # a hang fails here, and so does a worker that outlives the run holding the pipes (it
    # inherits them); how fast it answers is a speed figure (benchmarks), not a test
    _, err = proc.communicate(timeout=120)
    deadline = time.monotonic() + 5
    while any(_alive(k) for k in kids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(_alive(k) for k in kids), kids
    text = err.decode().strip()
    if sig != signal.SIGKILL and proc.returncode != 0:
        # one line for the interruption (besides the runs' regime warnings, printed as they finish)
        lines = [line for line in text.splitlines() if ": warning: " not in line]
        assert len(lines) == 1 and "left untouched" in text, (sig, stage, proc.returncode, text)
        assert lines[0].startswith(f"pipeline run: {'SIGTERM' if sig == signal.SIGTERM else 'interrupted'}; ")
        assert proc.returncode == 128 + sig
    for n in TWO:
        now = _snapshot(earlier_runs / n)
        assert now == before[n] or _complete_and_new(earlier_runs / n, before[n]), (sig, stage, n)
        if sig != signal.SIGKILL and now != before[n] and proc.returncode != 0:
            assert n in text, "the line names the experiments finished and kept"
    left = [p for p in earlier_runs.iterdir() if ".tmp-" in p.name or ".old-" in p.name]
    if sig == signal.SIGKILL:
        # nothing could clean up after it: the first experiment's staged folder, at least, stays
        assert stage != "first simulated" or any(p.name.startswith(f".{TWO[0]}.tmp-{proc.pid}-") for p in left), left
        remove_stale(earlier_runs)
        left = [p for p in earlier_runs.iterdir() if ".tmp-" in p.name or ".old-" in p.name]
    assert not left, left


def test_a_users_files_in_an_output_folder_are_kept(tmp_path, capsys):
    cfg = _small_config(tmp_path)
    out = tmp_path / "out"
    assert cli.main(["simulate", str(cfg), "--out", str(out), "--quiet"]) == 0
    (out / "notes.txt").write_text("my notes")
    (out / "analysis").mkdir()
    (out / "analysis" / "fit.py").write_text("print(1)")
    first = (out / "summary.json").read_bytes()
    assert cli.main(["simulate", str(cfg), "--out", str(out), "--quiet"]) == 0
    assert (out / "notes.txt").read_text() == "my notes"
    assert (out / "analysis" / "fit.py").read_text() == "print(1)"
    assert (out / "summary.json").exists() and (out / "summary.json").read_bytes() != b""
    assert first  # the run's own files are replaced, the user's kept
    # a user file where the run would write one of its own: refused, nothing changed
    marker = (out / MARKER).read_text().splitlines()
    (out / MARKER).write_text("\n".join(x for x in marker if x != "summary.json") + "\n")
    snap = _snapshot(out)
    capsys.readouterr()
    assert cli.main(["simulate", str(cfg), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "summary.json" in err and "move it away" in err, err
    assert _snapshot(out) == snap
    assert not [p for p in tmp_path.iterdir() if ".tmp-" in p.name]


def test_a_user_folder_at_a_later_experiments_name_is_refused_before_anything_runs(earlier_runs, user_folder, capsys):
    user = earlier_runs / TWO[1]
    shutil.rmtree(user)
    user.mkdir()
    (user / "thesis.tex").write_text("\\chapter{}")
    before = _snapshot(earlier_runs)
    capsys.readouterr()
    assert cli.main(user_run_args(user_folder, earlier_runs)) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and str(user) in err, err
    assert _snapshot(earlier_runs) == before


@pytest.mark.parametrize("kind", ["arrays", "tables"])
def test_deeply_nested_toml_is_one_line(tmp_path, capsys, kind):
    cfg = tmp_path / "deep.toml"
    deep = "[" * 5000 + "]" * 5000 if kind == "arrays" else "{a = " * 3000 + "1" + "}" * 3000
    cfg.write_text(f"x = {deep}\n")
    capsys.readouterr()
    assert cli.main(["simulate", str(cfg), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "deep.toml" in err and "nested" in err, err
    assert not (tmp_path / "out").exists()


def test_simulate_into_a_runs_folder_being_written_is_refused(tmp_path, capsys):
    cfg = _small_config(tmp_path)
    runs = tmp_path / "runs"
    with folder_lock(runs, "pipeline run"):
        capsys.readouterr()
        assert cli.main(["simulate", str(cfg), "--out", str(runs / "latex" / "sim"), "--quiet"]) == 2
        err = capsys.readouterr().err.strip()
    assert "\n" not in err and "is writing here" in err, err
    assert not (runs / "latex").exists()


def _sweep(tmp_path: Path) -> tuple[Path, Path]:
    spec = tmp_path / "s.toml"
    spec.write_text(
        f'[sweep]\nbase = "{BASE}"\nmetrics = ["eta_mid_m.max"]\n[sweep.grid]\n'
        '"vessel.young_modulus_pa" = [0.9e6, 1.1e6]\n"numerics.duration_s" = [1.0]\n'
    )
    return spec, tmp_path / "sweep"


def test_a_damaged_point_is_recomputed_and_a_sweep_where_every_point_failed_exits_1(tmp_path, capsys):
    spec, out = _sweep(tmp_path)
    argv = ["sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet"]
    assert cli.main(argv) == 0
    points = sorted((out / "points").glob("*.json"))
    good = json.loads(points[0].read_text())
    points[0].write_text(points[0].read_text()[:20])  # truncated
    capsys.readouterr()
    assert cli.main(["sweep", str(spec), "--out", str(out), "--workers", "1"]) == 0
    err = capsys.readouterr().err
    assert "damaged" in err and points[0].name in err, err
    again = json.loads(points[0].read_text())
    assert again["status"] == "ok" and again["metrics"] == good["metrics"]
    for p in points:  # as if every point had failed
        rec = json.loads(p.read_text())
        p.write_text(json.dumps({**rec, "status": "failed", "error": "SimulationError: test", "metrics": {}}))
    capsys.readouterr()
    assert cli.main(argv) == 1
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "every point of the sweep failed" in err, err


@pytest.mark.parametrize("metric,section", [("eta_mid_m.maxx", None), ("eta_mid_m.max", "extra")])
def test_a_sweep_metric_typo_or_an_unknown_section_is_one_line(tmp_path, capsys, metric, section):
    spec, out = _sweep(tmp_path)
    text = spec.read_text().replace("eta_mid_m.max", metric)
    if section:
        text += f"[{section}]\nx = 1\n"
    spec.write_text(text)
    capsys.readouterr()
    assert cli.main(["sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and (metric in err if section is None else f"[{section}]" in err), err
    assert not out.exists()


def _fill_leaving(mount: Path, room: int) -> None:
    """Fill a filesystem until only ``room`` bytes are left (a filler file, unbuffered)."""
    st = os.statvfs(mount)
    free = st.f_bavail * st.f_frsize
    fd = os.open(mount / "filler", os.O_WRONLY | os.O_CREAT)
    try:
        left = max(0, free - room)
        while left > 0:
            n = os.write(fd, b"\0" * min(left, 1 << 20))
            left -= n
    except OSError:
        pass
    finally:
        os.close(fd)


@pytest.mark.parametrize("room_kb", [0, 64, 128, 256, 512, 2048])
def test_a_recording_on_a_nearly_full_disk_is_complete_or_absent(main_job, tmp_path, room_kb, capfd):
    """`pipeline record` with little room left: exit 0 with recordings that verify, or exit 1
    with one line and every earlier file unchanged; never a damaged file at its final name.
    (In this process: the recordings are built in memory and written by Python, so a full disk
    is an OSError here as in a command of its own; capfd sees what either side prints.)"""
    with small_disk(tmp_path / "disk", "24m") as mnt:
        folder = mnt / "armentano-human-femoral"
        shutil.copytree(main_job / "armentano-human-femoral", folder, ignore=shutil.ignore_patterns("screenshot.png"))
        for f in ("recording.rrd", "recording.mcap", "foxglove-layout.json"):
            (folder / f).unlink()
        before = _snapshot(folder)
        _fill_leaving(mnt, room_kb * 1024)
        capfd.readouterr()
        code = cli.main(["record", str(folder), "--quiet"])
        err = capfd.readouterr().err.strip()
        (mnt / "filler").unlink()
        if code == 0:
            rrd = folder / "recording.rrd"
            rerun = Path(sys.executable).parent / "rerun"
            check = subprocess.run([str(rerun), "rrd", "verify", str(rrd)], capture_output=True, timeout=120)
            assert check.returncode == 0, check.stderr.decode()[-400:]
            assert (folder / "recording.mcap").stat().st_size > 0
        else:
            assert code == 1 and "\n" not in err and "No space left on device" in err, (code, err)
            assert _snapshot(folder) == before
        assert not [p for p in folder.rglob("*") if ".tmp-" in p.name]


def test_a_fifo_or_a_bom_in_a_dataset(tmp_path):
    """A FIFO given as a dataset file is one line, not a hang; a UTF-8 byte-order mark is
    read as the text it precedes (the same facts as the file without it). Both in this
    process: the FIFO is read in a thread, and a reader stuck on it is let go by opening it
    for writing, so that a hang fails the test instead of stopping it (no process needed)."""
    import threading

    from pipeline.datasets import load_dataset
    from pipeline.errors import ConfigError

    data = tmp_path / "data"
    shutil.copytree(ROOT / "datasets" / "texas-heart-mock-loop", data / "texas-heart-mock-loop")
    folder = data / "texas-heart-mock-loop"
    csv = next(folder.glob("*.csv"))
    csv.write_bytes(b"\xef\xbb\xbf" + csv.read_bytes())
    assert cli.main(["dataset-checksums", "texas-heart-mock-loop", "--root", str(data)]) == 0
    with_bom = load_dataset("texas-heart-mock-loop", data).facts
    assert with_bom.equals(load_dataset("texas-heart-mock-loop", ROOT / "datasets").facts), with_bom.columns
    csv.unlink()
    os.mkfifo(csv)
    outcome: list[BaseException | None] = []

    def load() -> None:
        try:
            load_dataset("texas-heart-mock-loop", data)
            outcome.append(None)
        except BaseException as exc:  # handed to the test's thread
            outcome.append(exc)

    reader = threading.Thread(target=load, daemon=True)
    reader.start()
    reader.join(timeout=30)  # milliseconds when it works
    hung = reader.is_alive()
    if hung:  # a writer lets a reader blocked in open() go (it then reads an empty file)
        os.close(os.open(csv, os.O_WRONLY | os.O_NONBLOCK))
        reader.join(timeout=60)
    assert not hung, "reading the FIFO hung"
    err = str(outcome[0])
    assert isinstance(outcome[0], ConfigError), outcome
    assert "\n" not in err and csv.name in err and "regular file" in err, err


def test_an_experiment_of_too_many_simulations_is_refused(tmp_path, capsys):
    from pipeline.experiments import MAX_SIMULATIONS

    exp = ROOT / "experiments" / "texas-heart-latex-tube.toml"
    text = exp.read_text()
    proj = tmp_path / "proj"
    shutil.copytree(ROOT / "experiments" / "simulations", proj / "experiments" / "simulations")
    values = ", ".join(str(0.9e6 + i) for i in range(MAX_SIMULATIONS + 1))
    head, sep, rest = text.partition("[[simulations]]")
    block, sep2, tail = rest.partition("[[metrics]]")
    block += f'[simulations.sweep]\n"vessel.young_modulus_pa" = [{values}]\n'
    (proj / "experiments" / "big.toml").write_text(head + sep + block + sep2 + tail)
    capsys.readouterr()
    assert cli.main(["run", "big", "--root", str(proj), "--runs", str(tmp_path / "runs"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "big.toml" in err and f"at most {MAX_SIMULATIONS}" in err, err
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())


def _edited_dataset(tmp_path: Path, old: str, new: str) -> Path:
    data = tmp_path / "data"
    shutil.copytree(ROOT / "datasets" / "texas-heart-mock-loop", data / "texas-heart-mock-loop")
    facts = next(f for f in (data / "texas-heart-mock-loop").glob("*.csv") if old in f.read_text())
    facts.write_text(facts.read_text().replace(old, new, 1))
    assert cli.main(["dataset-checksums", "texas-heart-mock-loop", "--root", str(data)]) == 0
    return data


@pytest.mark.parametrize(
    "old,new",
    [
        ("radius,0.011,m", "radius,0,m"),
        ("wall_thickness,0.0009,m", "wall_thickness,-0.0009,m"),
        ("young_modulus,1.0587e6,Pa", "young_modulus,0,Pa"),
        ("length,0.34,m", "length,0.0,m"),
    ],
)
def test_a_fact_that_must_be_positive(tmp_path, old, new):
    from pipeline.datasets import load_dataset
    from pipeline.errors import ConfigError

    data = _edited_dataset(tmp_path, old, new)
    with pytest.raises(ConfigError, match="a positive"):
        load_dataset("texas-heart-mock-loop", data)


@pytest.mark.parametrize("diameter", ["2.22", "2.10"])
def test_equal_or_reversed_calibration_diameters_are_one_line(tmp_path, diameter):
    from pipeline.datasets import load_dataset
    from pipeline.errors import ConfigError
    from pipeline.experiments import load_experiment
    from pipeline.extract import EXTRACTORS
    from pipeline.validation import calibrate

    data = _edited_dataset(
        tmp_path, "diameter_at_peak_systolic_pressure,2.38", f"diameter_at_peak_systolic_pressure,{diameter}"
    )
    exp = load_experiment(ROOT / "experiments" / "texas-heart-latex-tube.toml", EXTRACTORS)
    ds = load_dataset("texas-heart-mock-loop", data)
    with pytest.raises(ConfigError, match="larger diameter at a higher pressure"):
        calibrate(exp, {"texas-heart-mock-loop": ds})


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_a_killed_command_leaves_no_scheduler_probe_behind(tmp_path):
    import socket

    silent = socket.socket()
    silent.bind(("127.0.0.1", 0))
    silent.listen(4)  # accepts and never answers
    port = silent.getsockname()[1]
    spec, out = _sweep(tmp_path)
    cmd = [sys.executable, "-m", "pipeline", "sweep", str(spec), "--out", str(out)]
    proc = subprocess.Popen([*cmd, "--scheduler", f"tcp://127.0.0.1:{port}"], cwd=ROOT)
    try:
        deadline = time.monotonic() + 60
        kids: list[str] = []
        while time.monotonic() < deadline and not kids:
            kids = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True).stdout.split()
            time.sleep(0.05)
        assert kids, "the probe should have started"
        proc.kill()
        proc.wait(timeout=10)
        time.sleep(1.0)
        alive = [k for k in kids if Path(f"/proc/{k}").exists() and "Z" not in Path(f"/proc/{k}/stat").read_text()]
        assert not alive, alive
    finally:
        silent.close()
        if proc.poll() is None:
            proc.kill()


# -- damaged finished run folders: record, report and check read them whole and refuse ---------
def _sim_folder(folder: Path) -> Path:
    return next(p for p in sorted(folder.iterdir()) if p.is_dir() and (p / "summary.json").exists())


def _parquet(path: Path, edit) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    pq.write_table(pa.table(edit({n: table.column(n).to_numpy() for n in table.column_names})), path)


def _json(path: Path, edit) -> None:
    path.write_text(json.dumps(edit(json.loads(path.read_text()))))


def _measured(folder: Path) -> Path:
    return sorted((folder / "measured").glob("*.csv"))[0]


def _cut_last_row(text: str) -> str:
    """A file cut inside its last row, before the row's last comma (as a full disk cuts it)."""
    body = text.rstrip("\n")
    return body[: body.rindex(",")]


def _nan_first_value(text: str) -> str:
    head, first, *rest = text.split("\n")
    return "\n".join([head, "NaN," + first.split(",", 1)[1], *rest])


def _drop(d: dict, key: str) -> dict:
    d.pop(key)
    return d


def _first_judged(doc: dict, edit) -> dict:
    m = next(m for m in doc["metrics"] if m["passed"] is not None)
    edit(m)
    return doc


DAMAGES = {
    "probes missing a column": (
        "probes.parquet",
        lambda f: _parquet(_sim_folder(f) / "probes.parquet", lambda c: _drop(c, "eta_mid_m")),
    ),
    "probe times reversed": (
        "probes.parquet",
        lambda f: _parquet(_sim_folder(f) / "probes.parquet", lambda c: {k: v[::-1].copy() for k, v in c.items()}),
    ),
    "profiles without r": (
        "profiles_mid.parquet",
        lambda f: _parquet(_sim_folder(f) / "profiles_mid.parquet", lambda c: _drop(c, "r_m")),
    ),
    "fields not netCDF": ("fields.nc", lambda f: (_sim_folder(f) / "fields.nc").write_bytes(b"\x00garbage" * 50)),
    "config without [vessel]": (
        "config.resolved.toml",
        lambda f: (_sim_folder(f) / "config.resolved.toml").write_text(
            (_sim_folder(f) / "config.resolved.toml").read_text().replace("[vessel]", "[vessels]")
        ),
    ),
    "string radius": (
        "config.resolved.toml",
        lambda f: (_sim_folder(f) / "config.resolved.toml").write_text(
            __import__("re").sub(
                r"\nradius_m = [^\n]+",
                '\nradius_m = "wide"',
                (_sim_folder(f) / "config.resolved.toml").read_text(),
                count=1,
            )
        ),
    ),
    "binary summary": ("summary.json", lambda f: (_sim_folder(f) / "summary.json").write_bytes(b"\xff\xfe\x00\x01")),
    "truncated summary": (
        "summary.json",
        lambda f: (_sim_folder(f) / "summary.json").write_text((_sim_folder(f) / "summary.json").read_text()[:40]),
    ),
    "period a string": (
        "summary.json",
        lambda f: _json(
            _sim_folder(f) / "summary.json", lambda d: {**d, "periodicity": {**d["periodicity"], "period_s": "one"}}
        ),
    ),
    "period negative": (
        "summary.json",
        lambda f: _json(
            _sim_folder(f) / "summary.json", lambda d: {**d, "periodicity": {**d["periodicity"], "period_s": -1.0}}
        ),
    ),
    "measured truncated": ("measured", lambda f: _measured(f).write_text(_cut_last_row(_measured(f).read_text()))),
    "measured NaN": (
        "measured",
        lambda f: _measured(f).write_text(_nan_first_value(_measured(f).read_text())),
    ),
    "measured binary": ("measured", lambda f: _measured(f).write_bytes(b"\x00\x01\x02\xff" * 30)),
    "measured missing": ("measured", lambda f: _measured(f).unlink()),
    "metric without unit": (
        "metrics.json",
        lambda f: _json(f / "metrics.json", lambda d: _first_judged(d, lambda m: m.pop("unit"))),
    ),
    "metric without threshold": (
        "metrics.json",
        lambda f: _json(f / "metrics.json", lambda d: _first_judged(d, lambda m: m.pop("threshold"))),
    ),
    "known gap not a string": (
        "metrics.json",
        lambda f: _json(f / "metrics.json", lambda d: _first_judged(d, lambda m: m.update(known_gap=3))),
    ),
    "measured list wrong": ("run.json", lambda f: _json(f / "run.json", lambda d: {**d, "measured": [1, 2]})),
}


#: damaged recordings: refused by screenshot (record rebuilds them; check and report do not read them)
RECORDING_DAMAGES = {
    "rrd cut": ("recording.rrd", lambda f: _cut(f / "recording.rrd")),
    "rrd missing": ("recording.rrd", lambda f: (f / "recording.rrd").unlink()),
    "mcap cut": ("recording.mcap", lambda f: _cut(f / "recording.mcap")),
    "layout not JSON": ("foxglove-layout.json", lambda f: (f / "foxglove-layout.json").write_text("{cut")),
}


def _cut(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


#: every damage of the folder under every command that reads it through the run folder (a
#: screenshot: one damage of each file, as it reads the folder as record does) and the
#: recordings' under screenshot
CASES = (
    [(d, c) for d in sorted(DAMAGES) for c in ("record", "check", "report")]
    + [(d, "screenshot") for d in sorted({where: d for d, (where, _) in sorted(DAMAGES.items())}.values())]
    + [(d, "screenshot") for d in sorted(RECORDING_DAMAGES)]
)


@pytest.mark.parametrize("damage,command", CASES)
def test_a_damaged_run_folder_is_refused_and_nothing_changes(main_job, tmp_path, capsys, damage, command):
    where, damage_it = {**DAMAGES, **RECORDING_DAMAGES}[damage]
    # the carotid places measured series beside its simulations (the 3D solution, aligned)
    name = "boileau-common-carotid" if where == "measured" else "armentano-human-femoral"
    runs = tmp_path / "runs"
    shutil.copytree(main_job / name, runs / name, ignore=shutil.ignore_patterns("screenshot.png"))
    assert (runs / name / "measured").is_dir() or where != "measured"
    damage_it(runs / name)
    before = _snapshot(runs)
    argv = {
        "record": ["record", str(runs / name), "--quiet"],
        "report": ["report", name, "--runs", str(runs), "--quiet"],
        "check": ["check", name, "--runs", str(runs)],
        "screenshot": ["screenshot", str(runs / name), "--out", str(tmp_path / "shot.png"), "--quiet"],
    }[command]
    capsys.readouterr()
    code = cli.main(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2 and "\n" not in err and "Traceback" not in err, (code, err)
    assert where in err, err
    assert _snapshot(runs) == before
