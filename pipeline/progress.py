"""A one-line progress display on a terminal; silent when the stream is not a terminal."""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["Progress"]


class Progress:
    """Callable progress reporter: ``Progress("simulate")(fraction)``.

    Parameters
    ----------
    label : str
        What is running.
    stream : file, optional
        Defaults to standard error; nothing is printed unless it is a terminal.
    min_seconds : float
        Nothing is shown for runs shorter than this.
    """

    def __init__(self, label: str, stream: TextIO | None = None, min_seconds: float = 2.0) -> None:
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self.start = time.monotonic()
        self.min_seconds = min_seconds
        self.shown = False

    def __call__(self, fraction: float) -> None:
        if not self.enabled:
            return
        elapsed = time.monotonic() - self.start
        if elapsed < self.min_seconds and not self.shown:
            return
        self.shown = True
        left = elapsed * (1 - fraction) / fraction if fraction > 0 else float("nan")
        self.stream.write(f"\r{self.label}: {100 * fraction:5.1f}%  {elapsed:6.1f} s elapsed, ~{left:6.1f} s left ")
        self.stream.flush()

    def close(self) -> None:
        """End the progress line."""
        if self.enabled and self.shown:
            self.stream.write("\n")
            self.stream.flush()
