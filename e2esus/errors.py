"""Exception classes of e2esus.

Every error caused by user input carries the file (or ``"<model>"`` for models
built in Python), the offending key and, where it helps, the offending value,
so that the command line can print it as a single line.
"""

from __future__ import annotations

__all__ = ["E2esusError", "ModelError", "ChannelError", "ParameterError", "BackendError"]


class E2esusError(Exception):
    """Base class of all errors raised by e2esus."""


class ModelError(E2esusError, ValueError):
    """Invalid model description.

    Parameters
    ----------
    source : str
        The model file (path as given) or ``"<model>"`` for a model built in Python.
    key : str
        Dotted key of the offending entry, e.g. ``"elements[2].length"``.
    message : str
        What is wrong, including the offending value.
    """

    def __init__(self, source: str, key: str, message: str):
        self.source = str(source)
        self.key = str(key)
        self.message = str(message)
        super().__init__(f"{self.source}: {self.key}: {self.message}")


class ParameterError(ModelError):
    """Unknown, missing, non-numeric or non-physical parameter value."""


class ChannelError(ModelError, KeyError):
    """Unknown input or output channel name."""

    def __str__(self) -> str:  # KeyError would add quotes
        return f"{self.source}: {self.key}: {self.message}"


class BackendError(E2esusError, RuntimeError):
    """A numeric backend could not be built or evaluated."""
