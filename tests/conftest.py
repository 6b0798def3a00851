import fcntl
import os
import sys
import tempfile
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

# One verification cache for the session and every command it starts (computed once, by the
# first command that needs it), apart from the user's own cache.
_CACHE = tempfile.TemporaryDirectory(prefix="pipeline-cache-")
os.environ["PIPELINE_CACHE_DIR"] = _CACHE.name


@pytest.fixture(scope="session")
def main_job(tmp_path_factory):
    """`pipeline run` once for the whole session: every shipped experiment, its recordings
    and the report, into a temporary runs folder. With pytest-xdist (``-n``) the workers share
    one: the first to need it runs it under a file lock, the others wait for it and read it."""
    from pipeline import cli

    if not os.environ.get("PYTEST_XDIST_WORKER"):
        out = tmp_path_factory.mktemp("runs")
        assert cli.main(["run", "--runs", str(out), "--quiet"]) == 0
        return out
    shared = tmp_path_factory.getbasetemp().parent  # the same for every worker of this session
    out, done = shared / "main-job-runs", shared / "main-job.done"
    with open(shared / "main-job.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.exists():
            assert cli.main(["run", "--runs", str(out), "--quiet"]) == 0
            done.touch()
    return out
