"""A screenshot of a recording as a reviewer sees it, from the headless Rerun viewer.

The headless viewer sometimes saves its picture before the recording is loaded (empty panels)
or fails to start on a first try. :func:`screenshot` runs it, checks the picture — the
simulations are drawn in colour, the viewer's own chrome in greys, so a picture without
enough coloured pixels shows no data — and tries again, up to ``attempts`` times. The PNG is
written to a temporary name and renamed, so a failed attempt never leaves a picture that looks
complete.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from .errors import PipelineError

__all__ = ["screenshot", "viewer", "coloured_fraction"]

#: the fraction of coloured pixels below which a picture shows no data
MIN_COLOURED = 0.002


def viewer() -> str | None:
    """The ``rerun`` executable of the rerun-sdk package (None when absent)."""
    here = Path(sys.executable).parent / "rerun"
    return str(here) if here.exists() else shutil.which("rerun")


def coloured_fraction(png: Path) -> float:
    """The fraction of pixels with a saturated colour (the data, not the chrome) in the top
    third of the picture, where the blueprint puts the time series (drawn last on loading)."""
    import matplotlib.image as mpimg

    img = np.asarray(mpimg.imread(png))[..., :3].astype(float)
    img = img[int(0.04 * img.shape[0]) : img.shape[0] // 3]
    hi, lo = img.max(axis=-1), img.min(axis=-1)
    sat = np.where(hi > 0, (hi - lo) / np.maximum(hi, 1e-9), 0.0)
    return float(np.mean((sat > 0.35) & (hi > 0.25)))


def screenshot(
    recording: Path, out: Path, size: str = "1600x1000", attempts: int = 3, timeout_s: float = 120.0
) -> Path:
    """Save what the viewer shows of ``recording`` to ``out`` (PNG); raise
    :class:`PipelineError` when no attempt shows the data."""
    exe = viewer()
    if exe is None:
        raise PipelineError("the Rerun viewer (rerun) is not installed; install the project (`make install`)")
    recording, out = Path(recording), Path(out)
    if not recording.exists():
        raise PipelineError(f"{recording}: no recording (run `pipeline record` on its run folder first)")
    tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}.png")
    env = {**os.environ, "XDG_RUNTIME_DIR": os.environ.get("XDG_RUNTIME_DIR", "/tmp")}
    last = "no attempt"
    try:
        for _ in range(attempts):
            tmp.unlink(missing_ok=True)
            try:
                proc = subprocess.run(
                    [exe, "--headless", "--window-size", size, "--screenshot-to", str(tmp), str(recording)],
                    capture_output=True,
                    text=True,
                    timeout=timeout_s,
                    env=env,
                )
            except subprocess.TimeoutExpired:
                last = f"the viewer did not finish in {timeout_s:g} s"
                continue
            if proc.returncode != 0 or not tmp.exists():
                last = (proc.stderr.strip().splitlines() or [f"exit {proc.returncode}"])[-1][:200]
                continue
            frac = coloured_fraction(tmp)
            if frac < MIN_COLOURED:
                last = f"the picture shows no data yet ({100 * frac:.2f} % coloured pixels)"
                continue
            os.replace(tmp, out)
            return out
        raise PipelineError(f"{recording}: no screenshot after {attempts} attempts: {last}")
    finally:
        tmp.unlink(missing_ok=True)
