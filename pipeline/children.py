"""Worker processes that never outlive their parent, and signals that end a run cleanly.

A worker of ``pipeline run`` (recordings, figures) or ``pipeline sweep`` (simulations) is
started with :func:`worker_init`: it asks the kernel to kill it when its parent dies
(Linux ``prctl(PR_SET_PDEATHSIG)``; elsewhere a watchdog thread notices the parent's pid
change), and it lets go of the caller's stdout and stderr, so that a caller waiting for
``pipeline run`` to close its pipes (CI, ``subprocess.communicate``) is never held by an
orphan — whatever signal ended the parent, SIGKILL included.

:func:`terminate_as_interrupt` makes SIGTERM (what ``timeout``, CI cancellation and systemd
send) behave as Ctrl-C: an exception that unwinds the stack, so that temporary files are
removed, worker pools shut down and the command exits with one line.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import threading

__all__ = ["worker_init", "die_with_parent", "terminate_as_interrupt", "Interrupted"]

_PR_SET_PDEATHSIG = 1


class Interrupted(KeyboardInterrupt):
    """The run was ended by a signal (SIGINT or SIGTERM)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _watch_parent(parent: int) -> None:
    import time

    while True:
        if os.getppid() != parent:
            os._exit(1)
        time.sleep(0.5)


def die_with_parent() -> bool:
    """Ask the kernel to kill this process when its parent dies (Linux); True when armed.
    For a ``preexec_fn`` of a helper child (the scheduler probe) as for the workers."""
    if not sys.platform.startswith("linux"):
        return False
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None, use_errno=True)
        return bool(libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0)
    return False


def worker_init(parent_pid: int | None = None) -> None:
    """Initialiser of every worker process (see the module docstring)."""
    parent = parent_pid if parent_pid is not None else os.getppid()
    armed = die_with_parent()
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)
    if not armed:
        threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    # the caller's pipes: the worker writes nothing there (errors travel with the results)
    devnull = os.open(os.devnull, os.O_WRONLY)
    for fd in (1, 2):
        with contextlib.suppress(OSError):
            os.dup2(devnull, fd)
    os.close(devnull)
    # a worker is ended by its parent, not by the terminal's Ctrl-C; and the parent's SIGTERM
    # ends it at once: a forked worker inherits the parent's handler that turns SIGTERM into
    # an exception, which the pool's loop would catch and report while the worker finished
    # its job (measured: a `pipeline run` answered an interrupt in about 3 s instead of < 1 s)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _raise(signum, frame) -> None:
    raise Interrupted(signum)


def terminate_as_interrupt() -> None:
    """SIGTERM raises :class:`Interrupted` in the main thread, as SIGINT does."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _raise)
        signal.signal(signal.SIGINT, _raise)
