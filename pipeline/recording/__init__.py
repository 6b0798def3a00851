"""Recordings of a finished experiment run for side-by-side review: Rerun (``.rrd``) and
MCAP (``.mcap``). ``pipeline record RUN_DIR`` builds them from the run folder's files;
``pipeline run`` from the same values in memory, which the files hold exactly, so both give
the same recordings."""

from .content import RunContent, content_of_run, load_run
from .record import record_run

__all__ = ["RunContent", "content_of_run", "load_run", "record_run"]
