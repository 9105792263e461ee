"""The exceptions of the stiction package."""

from __future__ import annotations

from typing import Optional


class StictionError(Exception):
    """Base class of every error raised by stiction."""


class InputError(StictionError, ValueError):
    """Bad input: a scenario, experiment, model or sweep that is refused, with the same text as
    the command line's (which exits with status 2 for it).

    Attributes:
        message: the whole text, starting with the file's name as given.
        key: the key it names (``"drive.tm"``, ``"structure[2].te"``), or None when the text
            names none (a syntax error without a key, say).
        constraint: the text after the file's name and the key: what the value must be and what
            it was (``"must be in (0, 1e3] s, got -1"``).
    """

    def __init__(self, message: str, key: Optional[str] = None, constraint: Optional[str] = None):
        super().__init__(message)
        self.message = message
        self.key = key
        self.constraint = constraint if constraint is not None else message

    def __reduce__(self):
        return (type(self), (self.message, self.key, self.constraint))


class RunError(StictionError, RuntimeError):
    """A run that failed with valid input (a simulation that diverged, a metric that overflowed);
    the command line exits with status 1 for it."""

    def __init__(self, message: str):
        super().__init__(message)
        self.message = message
