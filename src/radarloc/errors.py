"""Exceptions and warnings raised by radarloc.

Every error raised at radarloc's boundary is a :class:`RadarlocError`. Errors about the
caller's input are :class:`ValidationError`, which is also a :class:`ValueError`, so code that
already catches ``ValueError`` keeps working.
"""

from __future__ import annotations

__all__ = [
    "RadarlocError",
    "ValidationError",
    "DegenerateGeometryError",
    "RadarlocWarning",
    "ConvergenceWarning",
]


class RadarlocError(Exception):
    """Base class of every exception radarloc raises on purpose."""


class ValidationError(RadarlocError, ValueError):
    """An argument has the wrong shape, dtype, value or unit.

    The message names the argument, the value received and what was expected.
    """


class DegenerateGeometryError(ValidationError):
    """The sensor layout cannot locate anything (coincident sensors, zero baseline)."""


class RadarlocWarning(UserWarning):
    """Base class of radarloc's warnings."""


class ConvergenceWarning(RadarlocWarning):
    """An iterative solver stopped before reaching its tolerance."""
