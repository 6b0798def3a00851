"""Errors raised by the model for invalid input or a failed computation."""

from __future__ import annotations

__all__ = ["ModelError", "ParameterError", "SimulationError"]


class ModelError(ValueError):
    """Base class of the model's errors: a user's input or result is unusable."""


class ParameterError(ModelError):
    """A physical or numerical parameter outside its valid domain.

    Parameters
    ----------
    name : str
        The parameter's name, as a configuration key would spell it.
    value : object
        The offending value.
    expected : str
        What a valid value looks like.
    """

    def __init__(self, name: str, value: object, expected: str) -> None:
        self.name = name
        self.value = value
        self.expected = expected
        super().__init__(f"{name} = {value!r}: expected {expected}")

    def __reduce__(self):
        return (type(self), (self.name, self.value, self.expected))


class SimulationError(ModelError):
    """The solution turned non-finite or the run could not proceed."""
