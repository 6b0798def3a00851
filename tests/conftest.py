import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
ROOT = Path(__file__).resolve().parent.parent

# One verification cache for the session, every pytest-xdist worker and every command they
# start (computed once, by the first that needs it), apart from the user's own cache. The
# controller makes it; the workers it starts inherit its environment.
if os.environ.get("PYTEST_XDIST_WORKER") and os.environ.get("PIPELINE_TEST_CACHE"):
    os.environ["PIPELINE_CACHE_DIR"] = os.environ["PIPELINE_TEST_CACHE"]
else:
    _CACHE = tempfile.TemporaryDirectory(prefix="pipeline-cache-")
    os.environ["PIPELINE_CACHE_DIR"] = os.environ["PIPELINE_TEST_CACHE"] = _CACHE.name

# The forked recording and figure workers of a `pipeline run` in a test's process
# (pipeline.background: fork) start with that process's imports: loading the Rerun SDK and
# matplotlib here once a test process spares every such run its own (about 2 s of processor
# time a run; the suite runs a dozen). Not in the controller, which runs no test.
if os.environ.get("PYTEST_XDIST_WORKER") or "-n" not in sys.argv:
    import pipeline.recording.record  # noqa: F401
    import pipeline.report.plots  # noqa: F401

#: how long a test waits for the session's `pipeline run` of every shipped experiment [s]
MAIN_JOB_TIMEOUT_S = 1800


def _shared(config) -> Path:
    """The folder every worker of this session shares (the session's base temporary folder;
    a worker's own is inside it)."""
    base = config._tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


@pytest.fixture(scope="session")
def shared_once(request):
    """``shared_once(name, make)``: the folder ``<session>/<name>`` made by ``make(folder)``
    once for the whole session, by the first pytest-xdist worker that asks (the others wait
    for it, then read it): a module-scoped fixture would be made again on every worker that
    runs one of the module's tests. Readers must not change it (copy what they change)."""
    import fcntl

    shared = _shared(request.config)

    def once(name: str, make) -> Path:
        folder = shared / name
        with open(shared / f"{name}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            if not (shared / f"{name}.done").exists():
                if folder.exists():  # a worker that failed while making it
                    import shutil

                    shutil.rmtree(folder)
                folder.mkdir()
                make(folder)
                (shared / f"{name}.done").touch()
        return folder

    return once


#: the two small experiments of a user's folder (tests/helpers.user_project): every stage of a
#: `pipeline run` (simulation, recordings, figure, folder swap, report) at a fraction of the
#: shipped experiments' cost
USER_EXPERIMENTS = ["bench-a", "bench-b"]


def user_run_args(project: Path, runs: Path, quiet: bool = True) -> list[str]:
    """`pipeline run` of USER_EXPERIMENTS from the user's folder ``project`` into ``runs``."""
    return ["run", *USER_EXPERIMENTS, "--root", str(project), "--runs", str(runs)] + (["--quiet"] if quiet else [])


def user_run_command(project: Path, runs: Path, quiet: bool = True) -> list[str]:
    """The same as a process of its own (``python -m pipeline``)."""
    return [sys.executable, "-m", "pipeline", *user_run_args(project, runs, quiet)]


@pytest.fixture(scope="session")
def user_folder(shared_once) -> Path:
    """A user's folder with USER_EXPERIMENTS and a dataset of its own, outside the checkout
    (one for the session's workers; readers copy what they change)."""
    from helpers import user_project

    return shared_once("user-project", lambda folder: user_project(folder / "mine")) / "mine"


@pytest.fixture(scope="session")
def user_finished_run(user_folder, shared_once) -> Path:
    """A runs folder where USER_EXPERIMENTS have run, once for the session. Early in the
    session, unlike the shipped experiments' run (:func:`main_job`), so the tests that only
    need some finished run (recordings, a screenshot, interrupts) need not wait for that one.
    Run in the test process: its forked workers inherit the Rerun SDK and matplotlib imported
    here (measured on the test that first asks for it: 10.7-10.8 -> 7.9-8.3 s of processor
    time, with the session's verification status, 3 interleaved pairs); the command as a
    process of its own is :func:`main_job`'s run, whole, and the fault tests', interrupted."""
    import contextlib
    import io

    def make(folder: Path) -> None:
        from pipeline import cli

        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            code = cli.main(user_run_args(user_folder, folder / "runs"))
        assert code == 0, err.getvalue()

    return shared_once("user-finished-run", make) / "runs"


@pytest.hookimpl(trylast=True)  # after -k/-m deselection
def pytest_collection_modifyitems(session, config, items):
    """The tests that read the shipped experiments' runs go last, and that run (``pipeline
    run`` of every shipped experiment, the expensive fixture of the suite) starts now in the
    background, once for all workers: the other tests run beside it instead of waiting."""
    users = [it for it in items if "main_job" in getattr(it, "fixturenames", ())]
    if not users:
        return
    items[:] = [it for it in items if it not in users] + users
    shared = _shared(config)
    out, rc, log = shared / "main-job-runs", shared / "main-job.rc", shared / "main-job.log"
    try:  # the first worker to get here starts it; the others find it started
        fd = os.open(shared / "main-job.started", os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return
    wrapper = (
        "import subprocess, sys, os\n"
        f"r = subprocess.call([sys.executable, '-m', 'pipeline', 'run', '--runs', {str(out)!r}, '--quiet'],"
        f" stdout=open({str(log)!r}, 'w'), stderr=subprocess.STDOUT, cwd={str(ROOT)!r})\n"
        f"open({str(rc)!r} + '.tmp', 'w').write(str(r)); os.replace({str(rc)!r} + '.tmp', {str(rc)!r})\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", wrapper], start_new_session=True, cwd=ROOT)
    os.write(fd, str(proc.pid).encode())
    os.close(fd)


def pytest_sessionfinish(session, exitstatus):
    """The controller (or a run without workers) ends a background job still running."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        return
    started = _shared(session.config) / "main-job.started"
    try:
        pid = int(started.read_text())
        os.killpg(pid, signal.SIGTERM)
    except (OSError, ValueError):
        pass  # never started, or finished


@pytest.fixture(scope="session")
def main_job(request):
    """`pipeline run` once for the whole session: every shipped experiment, its recordings
    and the report, into a temporary runs folder (started in the background at collection,
    :func:`pytest_collection_modifyitems`; with pytest-xdist the workers share it)."""
    shared = _shared(request.config)
    out, rc, log = shared / "main-job-runs", shared / "main-job.rc", shared / "main-job.log"
    if not (shared / "main-job.started").exists():
        pytest.fail("the session's pipeline run was not started at collection")
    t0 = time.monotonic()
    while not rc.exists():
        if time.monotonic() - t0 > MAIN_JOB_TIMEOUT_S:
            pytest.fail(f"the session's pipeline run did not finish in {MAIN_JOB_TIMEOUT_S} s")
        time.sleep(0.2)
    code = rc.read_text().strip()
    if code != "0":
        pytest.fail(f"the session's pipeline run exited {code}:\n{log.read_text()[-3000:]}")
    return out


#: where to append each test's processor time (``PIPELINE_TEST_CPU_LOG=path``): on a shared
#: machine the wall time of a test stretches with the others' load, its CPU time does not
_CPU_LOG = os.environ.get("PIPELINE_TEST_CPU_LOG")


if _CPU_LOG:
    import resource

    def _cpu() -> float:
        own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
        return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_protocol(item, nextitem):
        """Each test's processor time (setup, call and teardown; its own process and the
        children it waited for) as a line ``<cpu s>\\t<wall s>\\t<node id>`` in the log."""
        c0, w0 = _cpu(), time.monotonic()
        yield
        with open(_CPU_LOG, "a") as fh:
            fh.write(f"{_cpu() - c0:.3f}\t{time.monotonic() - w0:.3f}\t{item.nodeid}\n")
