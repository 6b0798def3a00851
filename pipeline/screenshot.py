"""A screenshot of a recording as a reviewer sees it, from the headless Rerun viewer.

``rerun --headless --screenshot-to`` saves its picture after a fixed number of frames, before
a larger recording has loaded (empty panels). :func:`screenshot` drives a headless viewer
through Rerun's viewer client instead and takes pictures until one shows the data — the
simulations are drawn in colour, the viewer's own chrome in greys, so a picture without enough
coloured pixels shows none; and until the viewer's start-up notices (toasts over the
top-right view) have expired. The PNG is written to a temporary name and renamed, so a failed
attempt never leaves a picture that looks complete.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import sys
from pathlib import Path

import numpy as np

from .errors import PipelineError

__all__ = ["screenshot", "viewer", "coloured_fraction", "notice_fraction"]

#: the fraction of coloured pixels below which a picture shows no data
MIN_COLOURED = 0.002
#: the viewer's notices (its listening address, the software-rasteriser warning, ...) are
#: toasts in the top-right corner, on this grey (the theme's toast background), for some
#: seconds after it starts; a picture with more of it there than this fraction is retaken
NOTICE_RGB = (33, 33, 33)
MAX_NOTICE = 0.02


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


def notice_fraction(png: Path) -> float:
    """The fraction of the picture's top-right corner (a sixth of the width, a third of the
    height below the top bar) on the viewer's toast background: its notices over the data."""
    import matplotlib.image as mpimg

    img = np.asarray(mpimg.imread(png))[..., :3]
    h, w = img.shape[:2]
    corner = np.round(img[int(0.04 * h) : h // 3, w - w // 6 :] * 255)
    return float(np.mean(np.all(corner == NOTICE_RGB, axis=-1)))


@contextlib.contextmanager
def _quiet_fds():
    """stdout and stderr of this process (and of what it spawns meanwhile) on /dev/null."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, null):
            os.close(fd)


#: where Vulkan loaders look for installable client drivers (the viewer renders with wgpu)
VULKAN_ICD_DIRS = ("/usr/share/vulkan/icd.d", "/etc/vulkan/icd.d", "/usr/local/share/vulkan/icd.d")


def vulkan_missing() -> str | None:
    """Why the headless viewer cannot render here (no Vulkan driver: on Debian the package
    mesa-vulkan-drivers), or None. ``VK_ICD_FILENAMES``/``VK_DRIVER_FILES`` name one."""
    import glob

    if os.environ.get("VK_ICD_FILENAMES") or os.environ.get("VK_DRIVER_FILES"):
        return None
    if any(glob.glob(f"{d}/*.json") for d in VULKAN_ICD_DIRS):
        return None
    return (
        "no Vulkan driver for the headless viewer (no driver file in "
        + ", ".join(VULKAN_ICD_DIRS)
        + "): on Debian install mesa-vulkan-drivers (apt-get install mesa-vulkan-drivers)"
    )


def screenshot(recording: Path, out: Path, timeout_s: float = 90.0) -> Path:
    """Save what the viewer shows of ``recording`` to ``out`` (PNG, 1920 × 1080); raise
    :class:`PipelineError` when no picture shows the data within ``timeout_s``.

    A headless viewer is spawned and driven through Rerun's viewer client: it opens the file,
    and pictures are taken a second apart until one shows the data, no start-up notice, and
    equals the one before: the viewer paints while it loads, and a large recording's later
    entities (the bifurcation's free-boundary colour scales) came a few seconds after the
    first series did."""
    import socket
    import time

    exe = viewer()
    if exe is None:
        raise PipelineError("the Rerun viewer (rerun) is not installed; install the project (`make install`)")
    recording, out = Path(recording), Path(out)
    if not recording.exists():
        raise PipelineError(f"{recording}: no recording (run `pipeline record` on its run folder first)")
    missing = vulkan_missing()
    if missing:
        raise PipelineError(missing)
    from rerun.experimental import ViewerClient

    with socket.socket() as sock:  # a free port for the viewer's gRPC server
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp")
    tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}.png")
    client = None
    last = "the viewer did not start"
    try:
        with _quiet_fds():  # the viewer inherits them: its log lines would bury the result
            client = ViewerClient.spawn(headless=True, port=port, hide_welcome_screen=True, executable_path=exe)
        client.open(str(recording.resolve()))
        deadline = time.monotonic() + timeout_s
        before = None  # the last picture that showed the data and no notice
        while time.monotonic() < deadline:
            try:
                picture = client.take_screenshot()
            except Exception as exc:  # the viewer answers each picture within 15 s, or says so
                if "deadline" not in str(exc).lower():
                    raise
                # a busy machine's software rasteriser: try again, within timeout_s
                last, before = "the viewer took longer than 15 s to paint a picture", None
                continue
            tmp.write_bytes(picture)
            frac = coloured_fraction(tmp)
            shown = None
            if frac >= MIN_COLOURED:
                # the data shows; wait for the viewer's start-up notices to expire (seconds)
                if notice_fraction(tmp) <= MAX_NOTICE:
                    if picture == before:  # an idle viewer paints the same bytes again
                        os.replace(tmp, out)
                        return out
                    shown = picture
                    last = "the picture still changed from one second to the next (the viewer loading)"
                else:
                    last = "the viewer's notices still cover the top-right corner"
            else:
                last = f"the picture shows no data yet ({100 * frac:.2f} % coloured pixels)"
            before = shown
            time.sleep(1.0)
        raise PipelineError(f"{recording}: no screenshot showing the data within {timeout_s:g} s: {last}")
    except PipelineError:
        raise
    except Exception as exc:  # the viewer could not start or answer (no graphics adapter, …)
        raise PipelineError(f"{recording}: the headless viewer failed: {str(exc).splitlines()[0][:200]}") from None
    finally:
        tmp.unlink(missing_ok=True)
        if client is not None:
            with contextlib.suppress(Exception):
                client.quit()
