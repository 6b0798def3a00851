"""The report's figure files of an experiment folder and the rules for taking them as drawn,
without matplotlib: the report and ``pipeline run`` import this, and import the drawing
(:mod:`pipeline.report.plots`, :mod:`pipeline.report.network_figure`, about 1.5 s of
matplotlib) only when a figure must be drawn."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

from ..runfolder import RunContent

__all__ = [
    "FIGURE_FILE",
    "JUDGED_FILE",
    "network_file",
    "save_png",
    "drawn_png",
    "is_fresh",
    "taken_or_drawn",
    "has_references",
]

#: the report figure of a run, drawn into its folder (by the worker of ``pipeline run``)
FIGURE_FILE = "figure.png"
#: the error panel of the judged metrics, drawn beside figure.png
#: (:func:`pipeline.report.plots.judged_figure`)
JUDGED_FILE = "judged.png"


def network_file(label: str) -> str:
    """The name of a network simulation's figure in its experiment folder."""
    return f"network-{label}.png"


def save_png(fig, path: Path) -> None:
    """Write a matplotlib figure as PNG: its titles placed without measuring its tick labels
    again (:func:`pipeline.report.figure_text.fix_titles`), without the software tag (a figure's
    bytes do not depend on the matplotlib version's name), at zlib level 3 (the default 6
    takes about 1.7 times as long to encode for files 1-3 % smaller; the pixels are the same)."""
    from .figure_text import fix_titles

    fix_titles(fig)
    fig.savefig(path, format="png", metadata={"Software": None}, pil_kwargs={"compress_level": 3})


def drawn_png(draw: Callable[[Path], object], final: Path) -> bool:
    """Run ``draw(tmp)`` on a temporary name beside ``final`` and rename it into place, so a
    half-written picture never stands there; False (and no file) when ``draw`` returns False."""
    import os
    import tempfile

    fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.tmp-{os.getpid()}-", dir=final.parent)
    os.close(fd)
    try:
        if draw(Path(tmp)) is False:
            os.unlink(tmp)
            return False
        os.chmod(tmp, 0o644)
        os.replace(tmp, final)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return True


def is_fresh(drawn: Path, folder: Path) -> bool:
    """Whether a picture in a run folder was drawn after the run's metrics (by the worker of
    `pipeline run`), so the report can take it as it is."""
    try:
        return drawn.stat().st_mtime >= (folder / "metrics.json").stat().st_mtime
    except OSError:
        return False


def taken_or_drawn(drawn: Path, folder: Path, target: Path, draw: Callable[[Path], object]) -> bool:
    """The report's copy ``target`` of a picture of the run folder ``folder``: ``drawn`` as
    the worker drew it while it is fresh (:func:`is_fresh`), else ``draw(target)``; False when
    ``draw`` returns False (nothing to draw)."""
    if is_fresh(drawn, folder):
        shutil.copyfile(drawn, target)
        return True
    return draw(target) is not False


def has_references(content: RunContent) -> bool:
    """Whether the run compared its simulations with another model's results."""
    return any(ms.group == "reference" for ms in content.measured)
