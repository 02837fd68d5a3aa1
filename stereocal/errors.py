"""Exceptions raised by stereocal.

Every problem with caller input is reported as a subclass of
:class:`StereocalError`, itself a :class:`ValueError`, with a message that names
the offending argument and what was wrong with it.
"""

from __future__ import annotations

__all__ = [
    "StereocalError",
    "InputError",
    "DegenerateConfigurationError",
    "IllConditionedError",
    "ConvergenceError",
    "DataFileError",
]


class StereocalError(ValueError):
    """Base class of every error stereocal raises on bad input."""


class InputError(StereocalError):
    """An argument has the wrong shape, type or non-finite values."""


class DegenerateConfigurationError(StereocalError):
    """The points cannot determine the requested model (too few, coplanar, duplicated)."""


class IllConditionedError(DegenerateConfigurationError):
    """A least-squares problem is too ill-conditioned (or under-determined) to trust."""


class ConvergenceError(StereocalError):
    """An iterative solver did not converge for some of the input points."""


class DataFileError(StereocalError):
    """A CSV or JSON file is missing, unreadable or malformed."""
