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
    and the report, into a temporary runs folder."""
    from pipeline import cli

    out = tmp_path_factory.mktemp("runs")
    assert cli.main(["run", "--runs", str(out), "--quiet"]) == 0
    return out
