"""User-facing errors of the pipeline: one clear line, exit status 2."""

from __future__ import annotations

from pathlib import Path

__all__ = ["PipelineError", "SystemFailure", "ConfigError", "EXIT_USER_ERROR", "read_toml", "read_user_text"]

EXIT_USER_ERROR = 2


class PipelineError(Exception):
    """An error caused by the user's input; the CLI prints it on one line and exits 2."""

    exit_code = EXIT_USER_ERROR


class SystemFailure(PipelineError):
    """The system failed under a run (a worker process killed, …): one line, exit status 1."""

    exit_code = 1


class ConfigError(PipelineError):
    """A configuration or data file holds something unusable.

    Parameters
    ----------
    file : str or Path
        The file at fault.
    field : str
        The key or column (``[section] key``, ``column (row n)``).
    value : object
        The offending value (``None`` when missing).
    expected : str
        What was expected instead.
    """

    def __init__(self, file: str | Path, field: str, value: object, expected: str) -> None:
        self.file, self.field, self.value, self.expected = str(file), field, value, expected
        shown = "missing" if value is _MISSING else f"= {value!r}"
        super().__init__(f"{file}: {field} {shown}: expected {expected}")

    def __reduce__(self):
        # picklable with its arguments, so that it crosses from a worker process intact
        return (type(self), (self.file, self.field, self.value, self.expected))


class _Missing:
    def __repr__(self) -> str:
        return "<missing>"

    def __reduce__(self) -> str:
        return "_MISSING"  # the one instance, also after pickling


_MISSING = _Missing()
MISSING = _MISSING


def read_toml(path: str | Path, what: str) -> dict:
    """Parse a TOML file, or raise :class:`ConfigError` naming it (``what``: the kind of file
    expected, e.g. "an experiment TOML file")."""
    import tomllib

    p = Path(path)
    text = read_user_text(p, what)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(p, "syntax", str(exc), "valid TOML") from None
    except RecursionError:  # tomllib recurses once per level of nesting
        raise ConfigError(p, "syntax", "arrays or tables nested too deeply", "TOML nested a few levels") from None


#: the largest text file the pipeline reads (a configuration, a table, a manifest) [bytes]
MAX_TEXT_BYTES = 64 * 2**20


def read_user_text(path: str | Path, what: str, label: str | Path | None = None) -> str:
    """The UTF-8 text of a regular file of at most :data:`MAX_TEXT_BYTES`, or a
    :class:`ConfigError` naming it: missing, not a regular file (a folder, ``/dev/zero``),
    too large, unreadable, or not UTF-8 (``label``: who names the file, for a missing one)."""
    import stat

    p = Path(path)
    try:
        st = p.stat()
    except OSError as exc:
        raise ConfigError(label or p, "file", str(p), f"{what} that exists ({exc.strerror})") from None
    if not stat.S_ISREG(st.st_mode):
        raise ConfigError(p, "file", "not a regular file", what)
    if st.st_size > MAX_TEXT_BYTES:
        raise ConfigError(p, "file", f"{st.st_size} bytes", f"{what} of at most {MAX_TEXT_BYTES // 2**20} MiB")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise ConfigError(p, "file", str(p), f"a readable {what} ({exc.strerror})") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(p, f"byte {exc.start}", f"0x{data[exc.start]:02x}", f"UTF-8 text ({what})") from None
