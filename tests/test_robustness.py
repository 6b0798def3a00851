"""Faults and interruptions: no child of a sweep outlives it, whatever signal ends it; SIGTERM
ends with one line; two sweeps on one folder are refused; a failed write (a full disk, a
read-only folder) is one line and leaves every earlier result intact; an interrupt inside the
folder swap or as a temporary is made leaves no temporary. (`pipeline run` interrupted and
killed, its workers, the next run after a killed one and two runs on one folder:
test_faults.py, on a run over earlier results.)"""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from helpers import small_disk

from pipeline import cli

ROOT = Path(__file__).resolve().parent.parent
BASE = ROOT / "experiments" / "simulations" / "texas-heart-latex-tube.toml"


def _children(pid: int) -> list[int]:
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout.split()
    return [int(x) for x in out]


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


def _start(cmd: list[str]) -> subprocess.Popen:
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT)


def _armed_workers(proc: subprocess.Popen, n: int, timeout: float = 60.0) -> list[int]:
    """Wait until ``proc`` has ``n`` pool workers (spawned) that have run their initialiser
    (:func:`pipeline.children.worker_init`: it asks to die with the parent, then points the
    worker's stderr at /dev/null, which is what is watched here); their pids."""
    deadline = time.monotonic() + timeout
    workers: list[int] = []
    while time.monotonic() < deadline and proc.poll() is None:
        if len(workers) < n:  # the workers are started
            workers = [k for k in _children(proc.pid) if "spawn_main" in _cmdline(k)]
            time.sleep(0.05)
            continue
        try:  # and initialised
            if all(os.readlink(f"/proc/{k}/fd/2") == os.devnull for k in workers):
                return workers
        except OSError:
            workers = []
        time.sleep(0.01)
    return workers


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
    except OSError:
        return ""


#: a sweep that runs for some seconds (each point stepped over 20 cycles: a point on its periodic
#: orbit takes milliseconds, and these tests need the sweep still running when they act on it)
SLOW_SWEEP = (
    'stepped = true\n[sweep.grid]\n"vessel.young_modulus_pa" = [0.8e6, 0.9e6, 1.0e6, 1.1e6]\n'
    '"numerics.duration_s" = [20.0]\n'
)


@pytest.mark.skipif(not Path("/proc").exists() or not sys.platform.startswith("linux"), reason="needs /proc (Linux)")
def test_a_killed_sweep_leaves_no_process(tmp_path):
    body = SLOW_SWEEP
    s = tmp_path / "s.toml"
    s.write_text(f'[sweep]\nbase = "{BASE}"\n' + body)
    for sig in (signal.SIGTERM, signal.SIGKILL):
        out = tmp_path / f"o{sig}"
        cmd = [sys.executable, "-m", "pipeline", "sweep", str(s), "--out", str(out), "--workers", "2", "--quiet"]
        proc = _start(cmd)
        assert len(_armed_workers(proc, 2)) == 2
        kids = _children(proc.pid)  # the workers, and the pool's resource tracker
        proc.send_signal(sig)
        proc.communicate(timeout=30)
        grandkids = [g for k in kids for g in _children(k)]
        deadline = time.monotonic() + 5
        while any(_alive(k) for k in kids + grandkids) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not any(_alive(k) for k in kids + grandkids), (sig, kids, grandkids)
        if sig == signal.SIGTERM:
            assert proc.returncode == 143


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_output_folder_is_one_line(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        assert cli.main(["simulate", str(BASE), "--out", str(ro / "out")]) == 1
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and "Permission denied" in err and str(ro) in err
    finally:
        ro.chmod(0o700)


@pytest.fixture
def tiny_disk(tmp_path):
    """A 400 kB filesystem (tmpfs; needs root), unmounted after the test."""
    with small_disk(tmp_path / "tiny", "400k") as mnt:
        yield mnt


def _small_config(tmp_path: Path, duration: float) -> Path:
    cfg = tmp_path / f"c{duration}.toml"
    cfg.write_text(BASE.read_text().replace("duration_s = 2.0", f"duration_s = {duration}"))
    return cfg


def _errors(stderr: str) -> str:
    """stderr without the run's regime warnings (the small configuration is outside it)."""
    return "\n".join(line for line in stderr.strip().splitlines() if ": warning: " not in line)


def test_a_full_disk_is_one_line_and_keeps_the_earlier_result(tmp_path, tiny_disk, capsys):
    out = tiny_disk / "out"
    assert cli.main(["simulate", str(_small_config(tmp_path, 1.0)), "--out", str(out), "--quiet"]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    # a longer run does not fit beside the earlier one
    code = cli.main(["simulate", str(_small_config(tmp_path, 40.0)), "--out", str(out)])
    err = _errors(capsys.readouterr().err)
    assert code == 1 and "\n" not in err and "No space left on device" in err, err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert not [p for p in tiny_disk.iterdir() if ".tmp-" in p.name or ".old-" in p.name]


def test_a_rename_that_fails_keeps_the_earlier_result(tmp_path, capsys, monkeypatch):
    """The final rename fails (injected): the earlier result stays byte for byte, no
    temporary folder remains, and the command exits 1 with one line."""
    import errno

    out = tmp_path / "out"
    cfg = _small_config(tmp_path, 1.0)
    assert cli.main(["simulate", str(cfg), "--out", str(out), "--quiet"]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def broken(self, target):
        raise OSError(errno.EIO, "Input/output error", str(target))

    monkeypatch.setattr(Path, "rename", broken)
    code = cli.main(["simulate", str(cfg), "--out", str(out)])
    monkeypatch.undo()
    err = _errors(capsys.readouterr().err)
    assert code == 1 and "\n" not in err and "Input/output error" in err, err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert not [p for p in tmp_path.iterdir() if ".tmp-" in p.name or ".old-" in p.name]


@pytest.mark.parametrize("when", ["between the renames", "while the earlier folder is removed"])
def test_an_interrupt_in_the_swap_leaves_one_complete_folder_and_no_temporary(tmp_path, monkeypatch, when):
    """Ctrl-C inside StagedDirectory.commit (injected): before the new folder is in place the
    earlier one is put back; once it is, the earlier one is removed all the same and the stage
    says it is committed (the run's line names it); nothing is left under a temporary name."""
    from pipeline import atomic
    from pipeline.atomic import StagedDirectory

    final = tmp_path / "exp"
    final.mkdir()
    (final / "a.txt").write_text("earlier")
    (final / atomic.MARKER).write_text("x\na.txt\n")
    stage = StagedDirectory(final)
    (stage.path / "a.txt").write_text("new")
    real_rename, real_rmtree, hit = Path.rename, shutil.rmtree, []

    def rename(self, target):
        if when == "between the renames" and ".tmp-" in self.name and not hit:
            hit.append(self)
            raise KeyboardInterrupt
        return real_rename(self, target)

    def rmtree(path, *args, **kwargs):
        if when != "between the renames" and ".old-" in Path(path).name and Path(path).exists() and not hit:
            hit.append(path)
            raise KeyboardInterrupt
        return real_rmtree(path, *args, **kwargs)

    monkeypatch.setattr(Path, "rename", rename)
    monkeypatch.setattr(atomic.shutil, "rmtree", rmtree)
    with pytest.raises(KeyboardInterrupt):
        stage.commit()
    monkeypatch.undo()
    assert hit, "the interrupt was injected"
    assert (final / "a.txt").read_text() == ("earlier" if when == "between the renames" else "new")
    assert stage.committed == (when != "between the renames")
    assert [p.name for p in tmp_path.iterdir()] == ["exp"]


@pytest.mark.parametrize("when", ["once the folder is made", "once the stage is made", "once the file is made"])
def test_an_interrupt_as_a_temporary_is_made_leaves_none(tmp_path, monkeypatch, capsys, when):
    """Ctrl-C (injected) just after a command has made a temporary folder or file, before the
    code that would remove it on an interrupt holds it (inside its maker, or as the stage is
    returned to the caller): the command ends with its one line and exit 130, and nothing is
    left under a temporary name (found by the interrupted runs of test_faults, whose report's
    folder stayed)."""
    from pipeline import atomic

    out = tmp_path / "out"
    real_mkdir, real_open, real_init, hit = os.mkdir, os.open, atomic.StagedDirectory.__init__, []

    def mkdir(path, *args, **kwargs):
        real_mkdir(path, *args, **kwargs)
        if when == "once the folder is made" and ".tmp-" in os.fspath(path) and not hit:
            hit.append(path)
            raise KeyboardInterrupt

    def open_(path, flags, *args, **kwargs):
        fd = real_open(path, flags, *args, **kwargs)
        if when == "once the file is made" and ".tmp-" in os.fspath(path) and flags & os.O_CREAT and not hit:
            hit.append(path)
            raise KeyboardInterrupt
        return fd

    def init(self, final):
        real_init(self, final)
        if when == "once the stage is made" and not hit:
            hit.append(self.path)
            raise KeyboardInterrupt

    monkeypatch.setattr(os, "mkdir", mkdir)
    monkeypatch.setattr(os, "open", open_)
    monkeypatch.setattr(atomic.StagedDirectory, "__init__", init)
    if when == "once the file is made":  # a dataset's manifest is rewritten through atomic_file
        shutil.copytree(ROOT / "datasets" / "texas-heart-mock-loop", out / "texas-heart-mock-loop")
        argv = ["dataset-checksums", "texas-heart-mock-loop", "--root", str(out)]
    else:
        argv = ["simulate", str(_small_config(tmp_path, 0.1)), "--out", str(out), "--quiet"]
    capsys.readouterr()
    code = cli.main(argv)
    monkeypatch.undo()
    err = capsys.readouterr().err.strip()
    assert hit, "the interrupt was injected"
    assert code == 130 and "\n" not in err and "interrupted" in err, (code, err)
    left = [p for p in tmp_path.rglob("*") if ".tmp-" in p.name]
    assert not left, left


@pytest.mark.skipif(not Path("/proc").exists() or not sys.platform.startswith("linux"), reason="needs /proc (Linux)")
def test_a_killed_sweep_worker_is_one_line_and_the_finished_points_stay(tmp_path):
    body = SLOW_SWEEP
    s = tmp_path / "s.toml"
    s.write_text(f'[sweep]\nbase = "{BASE}"\n' + body)
    out = tmp_path / "o"
    proc = _start([sys.executable, "-m", "pipeline", "sweep", str(s), "--out", str(out), "--workers", "2", "--quiet"])
    workers = _armed_workers(proc, 2)
    assert len(workers) == 2, workers
    os.kill(workers[0], signal.SIGKILL)
    _, err = proc.communicate(timeout=60)
    lines = err.decode().strip().splitlines()
    assert proc.returncode == 1 and len(lines) == 1 and "worker process of the sweep died" in lines[0], lines
    assert "Traceback" not in err.decode()
    assert (out / "sweep.json").exists()  # resumable: the folder stands, with the points finished so far


def _fill(mount: Path) -> None:
    """Fill a filesystem to the last byte (a filler file written until ENOSPC, unbuffered)."""
    fd = os.open(mount / "filler", os.O_WRONLY | os.O_CREAT)
    try:
        for size in (1 << 20, 1 << 12, 1):
            while True:
                try:
                    if os.write(fd, b"\0" * size) < size:
                        break
                except OSError:
                    break
    finally:
        os.close(fd)


def _earlier_files(mnt: Path, tmp_path: Path, writer: str, main_job: Path | None) -> tuple[Path, list[str]]:
    """Put the earlier files of ``writer`` on the disk ``mnt``; (their folder, the command
    that writes there again)."""
    import shutil

    if writer == "sweep":
        spec = tmp_path / "s.toml"
        spec.write_text(
            f'[sweep]\nbase = "{BASE}"\n[sweep.grid]\n"vessel.young_modulus_pa" = [0.9e6, 1.1e6]\n'
            '"numerics.duration_s" = [1.0]\n'
        )
        folder = mnt / "sweep"
        argv = ["sweep", str(spec), "--out", str(folder), "--workers", "1", "--quiet"]
        assert cli.main(argv) == 0  # the earlier, finished sweep; its rerun rewrites the tables
        return folder, argv
    if writer == "dataset-checksums":
        shutil.copytree(ROOT / "datasets" / "texas-heart-mock-loop", mnt / "data" / "texas-heart-mock-loop")
        manifest = mnt / "data" / "texas-heart-mock-loop" / "manifest.toml"
        manifest.write_text(manifest.read_text().replace('sha256 = "1', 'sha256 = "0', 1))  # an edit to record
        folder = mnt / "data"
        return folder, ["dataset-checksums", "texas-heart-mock-loop", "--root", str(folder)]
    assert main_job is not None
    runs = mnt / "runs"
    shutil.copytree(
        main_job / "armentano-human-femoral",
        runs / "armentano-human-femoral",
        ignore=shutil.ignore_patterns("*.rrd", "*.mcap", "screenshot.png"),
    )
    if writer == "record":
        return runs, ["record", str(runs / "armentano-human-femoral"), "--quiet"]
    return runs, ["report", "armentano-human-femoral", "--runs", str(runs), "--quiet"]


def _write_on_a_full_disk(tmp_path: Path, capsys, writer: str, main_job: Path | None = None) -> None:
    with small_disk(tmp_path / "disk", "16m") as mnt:
        folder, argv = _earlier_files(mnt, tmp_path, writer, main_job)
        before = {p.relative_to(folder): p.read_bytes() for p in folder.rglob("*") if p.is_file()}
        _fill(mnt)
        capsys.readouterr()
        code = cli.main(argv)
        err = capsys.readouterr().err.strip()
        (mnt / "filler").unlink()
        assert code == 1 and "\n" not in err and "No space left on device" in err, (code, err)
        after = {p.relative_to(folder): p.read_bytes() for p in folder.rglob("*") if p.is_file()}
        assert after == before
        assert not [p for p in mnt.rglob("*") if ".tmp-" in p.name or ".old-" in p.name]


@pytest.mark.parametrize("writer", ["dataset-checksums", "sweep"])
def test_a_write_on_a_full_disk_keeps_every_earlier_file(tmp_path, capsys, writer):
    """Each writer on a disk that fills (a tmpfs filled to the last byte after the earlier
    files were put there): one line, exit 1, every file at a final name the earlier one."""
    _write_on_a_full_disk(tmp_path, capsys, writer)


@pytest.mark.parametrize("writer", ["record", "report"])
def test_a_run_folders_write_on_a_full_disk_keeps_every_earlier_file(main_job, tmp_path, capsys, writer):
    """The same for the writers of a finished run folder (a copy of the session's run of
    armentano-human-femoral; apart from the others, which need not wait for that run)."""
    _write_on_a_full_disk(tmp_path, capsys, writer, main_job)


def test_two_sweeps_on_one_folder_are_refused_not_interleaved(tmp_path, capsys):
    body = SLOW_SWEEP
    s = tmp_path / "s.toml"
    s.write_text(f'[sweep]\nbase = "{BASE}"\n' + body)
    out = tmp_path / "o"
    proc = _start([sys.executable, "-m", "pipeline", "sweep", str(s), "--out", str(out), "--workers", "1", "--quiet"])
    try:
        deadline = time.monotonic() + 60
        while not (out / "sweep.json").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert cli.main(["sweep", str(s), "--out", str(out), "--workers", "1", "--quiet"]) == 2
        assert "is writing here" in capsys.readouterr().err
    finally:
        proc.kill()
        proc.communicate()


def test_a_fresh_sweep_stopped_by_a_full_disk_resumes_once_there_is_room(tmp_path, capsys):
    """A new sweep whose disk fills after some points: one line, exit 1, no result table at its
    final name; the folder it leaves is resumed (not refused) once room is made, and the
    finished sweep has every point."""
    spec = tmp_path / "s.toml"
    spec.write_text(
        f'[sweep]\nbase = "{BASE}"\n[sweep.grid]\n'
        '"vessel.young_modulus_pa" = [0.8e6, 0.9e6, 1.0e6, 1.1e6, 1.2e6, 1.3e6, 1.4e6, 1.5e6]\n'
        '"numerics.duration_s" = [1.0]\n'
    )
    with small_disk(tmp_path / "disk", "120k") as mnt:
        st = os.statvfs(mnt)
        (mnt / "filler").write_bytes(b"\0" * (st.f_bavail * st.f_frsize - 20 * 1024))  # about 9 points' room
        folder = mnt / "sweep"
        argv = ["sweep", str(spec), "--out", str(folder), "--workers", "1", "--quiet"]
        capsys.readouterr()
        assert cli.main(argv) == 1
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and "No space left on device" in err, err
        assert not (folder / "results.csv").exists() and not (folder / "results.parquet").exists()
        done = len(list((folder / "points").glob("*.json")))
        assert 0 < done < 8  # some points finished before the disk filled
        (mnt / "filler").unlink()
        assert cli.main(argv) == 0  # resumed in the folder it left
        import pandas as pd

        table = pd.read_csv(folder / "results.csv")
        assert len(table) == 8 and (table["status"] == "ok").all()
