"""Recordings of a finished experiment run for side-by-side review: Rerun (``.rrd``) and
MCAP (``.mcap``), both built from the run folder's files (so ``pipeline record RUN_DIR``
rebuilds exactly what ``pipeline run`` wrote)."""

from .content import RunContent, load_run
from .record import record_run

__all__ = ["RunContent", "load_run", "record_run"]
