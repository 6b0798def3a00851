"""User-facing errors of the pipeline: one clear line, exit status 2."""

from __future__ import annotations

from pathlib import Path

__all__ = ["PipelineError", "ConfigError", "EXIT_USER_ERROR", "read_toml"]

EXIT_USER_ERROR = 2


class PipelineError(Exception):
    """An error caused by the user's input; the CLI prints it on one line and exits 2."""

    exit_code = EXIT_USER_ERROR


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
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise ConfigError(p, "file", str(p), f"{what} ({exc.strerror})") from None
    try:
        return tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(p, "syntax", str(exc), "valid TOML") from None
