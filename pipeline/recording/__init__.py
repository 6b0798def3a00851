"""Recordings of a finished experiment run for side-by-side review: Rerun (``.rrd``) and
MCAP (``.mcap``), built from the run folder's files (``pipeline record RUN_DIR`` rebuilds
exactly what ``pipeline run`` wrote). ``record_run`` is imported on first use, so that
importing the package (e.g. for :func:`load_run`) does not import the Rerun SDK."""

from .content import RunContent, load_run

__all__ = ["RunContent", "load_run", "record_run"]


def __getattr__(name: str):
    if name == "record_run":
        from .record import record_run

        return record_run
    raise AttributeError(name)
