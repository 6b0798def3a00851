"""Write results so that a failed or interrupted run never leaves a complete-looking file
or directory, and never destroys an earlier good result."""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from .errors import PipelineError

__all__ = ["atomic_directory", "atomic_file", "remove_stale", "folder_lock"]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


MARKER = ".pipeline-output"
_STALE = re.compile(r"^\.(?P<name>.+)\.(tmp|old)-(?P<pid>\d+)-")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale(folder: Path) -> list[Path]:
    """Remove the temporary files and folders a killed run left in ``folder`` (their names
    carry the pid that made them, and that process is gone); return what was removed."""
    removed: list[Path] = []
    if not folder.is_dir():
        return removed
    for entry in folder.iterdir():
        m = _STALE.match(entry.name)
        if m and int(m.group("pid")) != os.getpid() and not _alive(int(m.group("pid"))):
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry, ignore_errors=True)
            else:
                with contextlib.suppress(FileNotFoundError):
                    entry.unlink()
            removed.append(entry)
    return removed


@contextlib.contextmanager
def folder_lock(folder: Path, what: str, name: str = ".pipeline.lock") -> Iterator[None]:
    """Hold an exclusive lock on ``folder`` (a ``name`` file in it) for the duration; a second
    pipeline process on the same folder is refused with one line, not interleaved."""
    import fcntl

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    fh = open(path, "a+")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.seek(0)
        holder = fh.read().strip() or "another process"
        fh.close()
        raise PipelineError(f"{folder}: {holder} is writing here; wait for it to finish ({what} refused)") from None
    try:
        fh.seek(0)
        fh.truncate()
        fh.write(f"pipeline process {os.getpid()}")
        fh.flush()
        yield
    finally:
        fh.close()


@contextlib.contextmanager
def atomic_directory(final: Path) -> Iterator[Path]:
    """Yield a fresh temporary directory beside ``final``; on success it replaces ``final``.

    On an exception the temporary directory is removed and ``final`` is left untouched. An
    existing ``final`` is replaced only if it is empty or was written by this pipeline (it
    holds the marker file ``.pipeline-output``): ``--out`` pointing at a folder of the user's
    own is refused, never emptied.
    """
    final = Path(final)
    if final.exists() and (not final.is_dir() or (any(final.iterdir()) and not (final / MARKER).exists())):
        raise PipelineError(
            f"{final}: exists and was not written by the pipeline; expected a new, empty or earlier output folder"
        )
    final.parent.mkdir(parents=True, exist_ok=True)
    remove_stale(final.parent)
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.tmp-{os.getpid()}-", dir=final.parent))
    os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes it private; give it the usual permissions
    try:
        (tmp / MARKER).write_text("written by the arterial-fsi pipeline; replaced by its next run\n")
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    # the swap: the earlier result is moved aside, the new one into place, the earlier one
    # removed; if any step fails, the earlier result is put back and the new one dropped
    old = None
    try:
        if final.exists():
            old = final.parent / f".{final.name}.old-{os.getpid()}-"
            shutil.rmtree(old, ignore_errors=True)
            final.rename(old)
        try:
            tmp.rename(final)
        except BaseException:
            if old is not None and not final.exists():
                old.rename(final)
                old = None
            raise
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


@contextlib.contextmanager
def atomic_file(final: Path, mode: str = "w") -> Iterator:
    """Open a temporary file beside ``final`` for writing; rename it over ``final`` on success."""
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{final.name}.tmp-{os.getpid()}-", dir=final.parent)
    try:
        os.chmod(name, 0o666 & ~_umask())
        fh: IO = os.fdopen(fd, mode, encoding="utf-8", newline="") if "b" not in mode else os.fdopen(fd, mode)
        with fh:
            yield fh
        os.replace(name, final)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(name)
        raise
