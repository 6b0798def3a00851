import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))


@pytest.fixture(scope="session")
def main_job(tmp_path_factory):
    """`pipeline run` once for the whole session: every shipped experiment, its recordings
    and the report, into a temporary runs folder."""
    from pipeline import cli

    out = tmp_path_factory.mktemp("runs")
    assert cli.main(["run", "--runs", str(out), "--quiet"]) == 0
    return out
