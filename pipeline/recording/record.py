"""Write both recordings of a finished run folder, atomically."""

from __future__ import annotations

import os
import re
import tempfile
import time
from pathlib import Path

from .content import load_run
from .foxglove_layout import write_layout
from .mcap_writer import write_mcap
from .rerun_writer import write_rrd

__all__ = ["record_run"]


def _atomic(final: Path, write) -> object:
    fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.tmp-{os.getpid()}-", dir=final.parent)
    os.close(fd)
    mask = os.umask(0)
    os.umask(mask)
    os.chmod(tmp, 0o666 & ~mask)  # mkstemp makes it private
    try:
        try:
            out = write(tmp)
        except RuntimeError as exc:  # the Rerun SDK reports an OS failure of its writer this way
            m = re.search(r"os error (\d+)", str(exc))
            if m is None:
                raise
            code = int(m.group(1))
            raise OSError(code, os.strerror(code), str(final)) from None
        os.replace(tmp, final)
        return out
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def record_run(folder: str | Path) -> dict:
    """Write ``recording.rrd``, ``recording.mcap`` and its Foxglove layout
    ``foxglove-layout.json`` into ``folder``; return timings and counts.

    Each file is written to a temporary name and renamed when complete, so an interrupted or
    failed recording never leaves a truncated file at the final name nor replaces a good one.
    """
    import rerun

    from ..atomic import remove_stale

    folder = Path(folder)
    remove_stale(folder)
    t0 = time.perf_counter()
    content = load_run(folder)
    extra = {"rerun_sdk": rerun.__version__}
    t1 = time.perf_counter()
    _atomic(folder / "recording.rrd", lambda p: write_rrd(content, p, extra))
    t2 = time.perf_counter()
    counts = _atomic(folder / "recording.mcap", lambda p: write_mcap(content, p, extra))
    _atomic(folder / "foxglove-layout.json", lambda p: write_layout(content, p))
    t3 = time.perf_counter()
    return {"load_s": t1 - t0, "rrd_s": t2 - t1, "mcap_s": t3 - t2, "mcap_counts": counts}
