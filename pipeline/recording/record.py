"""Write both recordings of a finished run folder, atomically (all or none)."""

from __future__ import annotations

import os
import re
import tempfile
import time
from pathlib import Path

from .content import load_run
from .foxglove_layout import write_layout
from .mcap_writer import write_mcap
from .network_view import networks_of
from .rerun_writer import write_rrd

__all__ = ["record_run"]


def _temporary(final: Path) -> str:
    fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.tmp-{os.getpid()}-", dir=final.parent)
    os.close(fd)
    mask = os.umask(0)
    os.umask(mask)
    os.chmod(tmp, 0o666 & ~mask)  # mkstemp makes it private
    return tmp


def _written(final: Path, tmp: str, write) -> object:
    try:
        return write(tmp)
    except RuntimeError as exc:  # the Rerun SDK reports an OS failure of its writer this way
        m = re.search(r"os error (\d+)", str(exc))
        if m is None:
            raise
        code = int(m.group(1))
        raise OSError(code, os.strerror(code), str(final)) from None


def record_run(folder: str | Path) -> dict:
    """Write ``recording.rrd``, ``recording.mcap`` and its Foxglove layout
    ``foxglove-layout.json`` into ``folder``; return timings and counts.

    The three files are written to temporary names and renamed only when all three are
    complete, so an interrupted or failed recording (a full disk) never leaves a truncated
    file at a final name, nor one recording of this run beside one of an earlier run.
    """
    import rerun

    from ..atomic import remove_stale

    folder = Path(folder)
    remove_stale(folder)
    t0 = time.perf_counter()
    content = load_run(folder)
    networks = networks_of(content)  # read once for both recordings
    extra = {"rerun_sdk": rerun.__version__}
    finals = [folder / "recording.rrd", folder / "recording.mcap", folder / "foxglove-layout.json"]
    temps: list[str] = []
    try:
        for final in finals:
            temps.append(_temporary(final))
        t1 = time.perf_counter()
        _written(finals[0], temps[0], lambda p: write_rrd(content, p, extra, networks))
        t2 = time.perf_counter()
        counts = _written(finals[1], temps[1], lambda p: write_mcap(content, p, extra, networks))
        _written(finals[2], temps[2], lambda p: write_layout(content, p))
        t3 = time.perf_counter()
        for tmp, final in zip(temps, finals, strict=True):
            os.replace(tmp, final)  # a rename needs no room on the disk
    except BaseException:
        for tmp in temps:
            if os.path.exists(tmp):
                os.unlink(tmp)
        raise
    return {"load_s": t1 - t0, "rrd_s": t2 - t1, "mcap_s": t3 - t2, "mcap_counts": counts}
