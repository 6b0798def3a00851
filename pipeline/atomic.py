"""Write results so that a failed or interrupted run never leaves a complete-looking file
or directory, and never destroys an earlier good result."""

from __future__ import annotations

import contextlib
import os
import re
import secrets
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from .errors import PipelineError

__all__ = [
    "atomic_directory",
    "atomic_file",
    "remove_stale",
    "folder_lock",
    "refuse_if_locked",
    "StagedDirectory",
    "check_output_folder",
    "remove_own_temporaries",
]


#: the temporary files and folders this process has made and not yet renamed into place or
#: removed (:func:`remove_own_temporaries`): a name is put here before the file is made
_OWN_TEMPORARIES: set[Path] = set()


def _temporary(final: Path, make) -> Path:
    """A new pid-tagged temporary beside ``final`` (``.<name>.tmp-<pid>-<random>``, the form
    :func:`remove_stale` knows), made by ``make(path)`` (which fails if it exists). Named
    here, not by :mod:`tempfile`, and noted before it is made: an interrupt that comes once
    it exists but before its maker returns (mkdtemp's last steps are Python code, where a
    signal handler runs) would otherwise leave it behind with no one knowing its name."""
    for _ in range(100):
        path = final.parent / f".{final.name}.tmp-{os.getpid()}-{secrets.token_hex(4)}"
        _OWN_TEMPORARIES.add(path)
        try:
            make(path)
            return path
        except OSError as exc:  # not made: another's of that name, or no room or permission
            _OWN_TEMPORARIES.discard(path)
            if not isinstance(exc, FileExistsError):
                raise
    raise FileExistsError(f"{final.parent}: no free temporary name for {final.name}")


def _settled_temporary(path: Path) -> None:
    """``path`` renamed into place or removed: no longer this process's to clean up."""
    _OWN_TEMPORARIES.discard(path)


def remove_own_temporaries() -> list[Path]:
    """Remove every temporary file and folder this process made and did not rename into
    place (the command calls it when an interrupt ends it: the interrupt may have come
    between the making of one and the code that would have removed it); what was removed."""
    removed = sorted(_OWN_TEMPORARIES)
    for path in removed:
        _remove(path)
    _OWN_TEMPORARIES.clear()
    return removed


def _remove(entry: Path) -> None:
    """Remove a temporary file or folder (a symbolic link itself, not what it points to)."""
    if entry.is_dir() and not entry.is_symlink():
        shutil.rmtree(entry, ignore_errors=True)
    else:
        with contextlib.suppress(FileNotFoundError):
            entry.unlink()


MARKER = ".pipeline-output"
_MARKER_HEAD = "written by the arterial-fsi pipeline; these entries are its own (the rest is kept by its next run):"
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
            _remove(entry)
            removed.append(entry)
    return removed


def refuse_if_locked(path: Path, what: str, name: str = ".pipeline.lock") -> None:
    """Refuse, with one line, to write into ``path`` while another pipeline process holds the
    lock of a folder that contains it (a ``pipeline run`` on the runs folder)."""
    import fcntl

    for folder in [Path(path).absolute(), *Path(path).absolute().parents]:
        lock = folder / name
        if not lock.is_file():
            continue
        try:
            fh = open(lock)
        except OSError:
            continue
        with fh:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                holder = fh.read().strip() or "another process"
                raise PipelineError(
                    f"{folder}: {holder} is writing here; wait for it to finish ({what} refused)"
                ) from None
            fcntl.flock(fh, fcntl.LOCK_UN)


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


def _marker_owned(folder: Path) -> set[str] | None:
    """The top-level entries of an earlier output folder that the pipeline wrote, as its
    marker lists them; None for a marker of the earlier form (no list: all of it was ours)."""
    try:
        lines = (folder / MARKER).read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError:
        return None
    if not lines or lines[0] != _MARKER_HEAD:
        return None
    return {line for line in lines[1:] if line}


def check_output_folder(final: Path) -> None:
    """Refuse, before anything is written, an output folder that is not ours to replace: a
    file, or a non-empty folder without the pipeline's marker (a folder of the user's own)."""
    final = Path(final)
    if final.exists() and (not final.is_dir() or (any(final.iterdir()) and not (final / MARKER).exists())):
        raise PipelineError(
            f"{final}: exists and was not written by the pipeline; expected a new, empty or earlier output folder"
        )


def _link_tree(src: Path, dst: Path) -> None:
    """Hard-link ``src`` (a file, a symlink or a folder, recursively) at ``dst``: the user's
    entry then stands in both folders, so no moment of the swap leaves it only in a folder
    that a later run would remove as stale."""
    if src.is_dir() and not src.is_symlink():
        dst.mkdir()
        shutil.copystat(src, dst)
        for entry in src.iterdir():
            _link_tree(entry, dst / entry.name)
    else:
        os.link(src, dst, follow_symlinks=False)


def _carry_over(old: Path, new: Path) -> None:
    """Link into ``new`` every entry of ``old`` that the pipeline did not write (its marker
    lists what it did), also inside the folders both hold (a simulation's folder in an
    experiment's); refuse when ``new`` writes an entry of that name."""
    owned = _marker_owned(old)
    if owned is None:  # a folder of the earlier form: all of it was the pipeline's
        return
    for entry in sorted(old.iterdir()):
        target = new / entry.name
        if entry.name == MARKER:
            continue
        if entry.name not in owned:
            if target.exists() or target.is_symlink():
                raise PipelineError(
                    f"{entry}: was not written by the pipeline and this run writes an entry of that name; "
                    "move it away (nothing was replaced)"
                )
            _link_tree(entry, target)
        elif entry.is_dir() and not entry.is_symlink() and target.is_dir() and not target.is_symlink():
            _carry_over(entry, target)


class StagedDirectory:
    """A new output folder built beside its final place and swapped in whole.

    The folder is made at once (:attr:`path`, a pid-tagged temporary that a later run removes
    if this process dies); :meth:`commit` puts it in place of ``final``, :meth:`discard`
    drops it. Until ``commit``, ``final`` is never touched. An existing ``final`` is replaced
    only if it is empty or was written by this pipeline (its marker ``.pipeline-output``
    lists the entries it wrote); entries in it that the pipeline did not write (a user's
    notes, a screenshot), also inside its sub-folders, are kept in the new folder, and a run
    that would overwrite one of them is refused, changing nothing.
    """

    def __init__(self, final: Path) -> None:
        self.final = Path(final)
        check_output_folder(self.final)
        self.final.parent.mkdir(parents=True, exist_ok=True)
        remove_stale(self.final.parent)
        # the usual permissions (0o777 less the umask), as mkdir gives
        self.path = _temporary(self.final, lambda path: os.mkdir(path, 0o777))
        self._open = True
        #: whether the new folder is in ``final``'s place (an interrupt after that point still
        #: leaves it there, complete)
        self.committed = False

    def discard(self) -> None:
        """Drop the new folder; ``final`` stays as it was."""
        if self._open:
            shutil.rmtree(self.path, ignore_errors=True)
            self._open = False
            _settled_temporary(self.path)

    def commit(self) -> None:
        """Swap the new folder in: the earlier one is moved aside, the new one into place, the
        earlier one removed; if a step fails or an interrupt comes before the new folder is in
        place, the earlier result is put back and the new one dropped. Once the new folder is in
        place (:attr:`committed`), the earlier one is removed even if an interrupt comes while
        it is (then the interrupt goes on): nothing is left under a temporary name."""
        final, tmp = self.final, self.path
        old = None
        try:
            check_output_folder(final)
            ours = sorted(e.name for e in tmp.iterdir() if e.name != MARKER)
            if final.is_dir():
                _carry_over(final, tmp)
            (tmp / MARKER).write_text("\n".join([_MARKER_HEAD, *ours]) + "\n", encoding="utf-8")
            if final.exists():
                old = final.parent / f".{final.name}.old-{os.getpid()}-"
                shutil.rmtree(old, ignore_errors=True)
                final.rename(old)
            tmp.rename(final)
            _settled_temporary(tmp)
            self.committed = True
        except BaseException:
            if old is not None and not final.exists():
                old.rename(final)  # the earlier result back in its place
                old = None
            self.discard()
            raise
        finally:
            if old is not None and final.exists() and not tmp.exists():  # the new one is in place
                _remove_all(old)
        self._open = False


def _remove_all(folder: Path) -> None:
    """Remove ``folder``; an interrupt while it is removed waits for the removal, then goes on."""
    try:
        shutil.rmtree(folder, ignore_errors=True)
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise


@contextlib.contextmanager
def atomic_directory(final: Path) -> Iterator[Path]:
    """Yield a fresh temporary directory beside ``final``; on success it replaces ``final``
    (:class:`StagedDirectory`: the user's own entries in an earlier folder are kept).

    On an exception the temporary directory is removed and ``final`` is left untouched.
    """
    staged = StagedDirectory(final)
    try:
        yield staged.path
    except BaseException:
        staged.discard()
        raise
    staged.commit()


@contextlib.contextmanager
def atomic_file(final: Path, mode: str = "w") -> Iterator:
    """Open a temporary file beside ``final`` for writing; rename it over ``final`` on success."""
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    fds: list[int] = []  # the usual permissions (0o666 less the umask), as open gives
    name = _temporary(final, lambda path: fds.append(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)))
    try:
        fd = fds[0]
        fh: IO = os.fdopen(fd, mode, encoding="utf-8", newline="") if "b" not in mode else os.fdopen(fd, mode)
        with fh:
            yield fh
        os.replace(name, final)
        _settled_temporary(name)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(name)
        _settled_temporary(name)
        raise
