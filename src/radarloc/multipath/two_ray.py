"""Flat-ground two-ray geometry of Laribi 2017 Sect 2: echo ranges and heights, exact and eq 6.

Ranges here are on the FMCW range axis (half the round-trip path, Laribi 2017 eq 7). For a sensor
``A`` at height ``h_s``, a point target ``B`` at ``h_t`` and ground distance ``d``:
``AB = sqrt(d^2 + (h_t - h_s)^2)`` (eq 1), ``ACB = sqrt(d^2 + (h_t + h_s)^2)`` (eq 3), and
the four echoes sit at ``AB`` (direct), ``(AB + ACB) / 2`` (the two mixed echoes) and
``ACB`` (double bounce) (errata of Laribi 2017).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from .._validation import as_float, broadcast
from ..errors import ValidationError
from ..limits import RANGES

__all__ = [
    "Echo",
    "ECHO_SCALE",
    "echo_ranges",
    "exact_height",
    "paper_height",
    "ground_distance",
    "indirect_length",
    "calibrate_sensor_height",
    "height_gradient",
]

#: Which echo a "second peak" is: ``'mixed'`` at ``(AB + ACB) / 2``, ``'double'`` at ``ACB``.
Echo = Literal["mixed", "double"]

#: Factor from the observed range offset of that echo to ``dr = ACB - AB`` (Laribi 2017 eq 4).
ECHO_SCALE: dict[str, float] = {"mixed": 2.0, "double": 1.0}


def as_height(name: str, value: object) -> np.ndarray:
    """A height above the ground (metres): positive and within the physical range of lengths.

    Scalars or arrays (batched geometry); :data:`radarloc.limits.RANGES` ``'length'`` bounds
    it, so that arithmetic on it cannot overflow or lose every digit of a range beside it.
    """
    h = as_float(name, value, positive=True)
    high = RANGES["length"][1]
    if h.size and not float(h.max()) <= high:
        raise ValidationError(f"{name}={float(h.max()):g} m must be at most {high:g} m")
    return h


def _echo(echo: object) -> float:
    try:
        return ECHO_SCALE[echo]  # type: ignore[index]
    except (KeyError, TypeError):
        raise ValidationError(f"echo={echo!r} must be 'mixed' or 'double'") from None


def echo_ranges(
    ground_distance: object, target_height: object, sensor_height: object
) -> np.ndarray:
    """Ranges of the direct, mixed and double-bounce echoes, shape (..., 3), metres.

    Parameters
    ----------
    ground_distance : array_like
        Horizontal distance ``d`` from the sensor to the target, m (> 0).
    target_height, sensor_height : array_like
        Heights above the ground, m (``h_s > 0``, ``h_t >= 0``).

    Examples
    --------
    >>> from radarloc.multipath import echo_ranges
    >>> echo_ranges(4.0, 0.9, 0.56).round(4).tolist()
    [4.0144, 4.1363, 4.2581]
    """
    d = as_float("ground_distance", ground_distance, positive=True)
    ht = as_float("target_height", target_height, nonnegative=True)
    hs = as_height("sensor_height", sensor_height)
    d, ht, hs = broadcast(ground_distance=d, target_height=ht, sensor_height=hs)
    ab = np.hypot(d, ht - hs)  # Laribi 2017 eq 1
    acb = np.hypot(d, ht + hs)  # Laribi 2017 eq 3
    return np.stack([ab, 0.5 * (ab + acb), acb], axis=-1)


def indirect_length(direct: object, peak: object, *, echo: Echo = "double") -> np.ndarray:
    """``ACB`` from the direct range and the range of an indirect peak of kind ``echo``."""
    scale = _echo(echo)
    ab = as_float("direct", direct, allow_nan=True)
    pk = as_float("peak", peak, allow_nan=True)
    return ab + scale * (pk - ab)


def exact_height(direct: object, indirect: object, sensor_height: object) -> np.ndarray:
    """Target height from ``AB`` and ``ACB`` with no approximation (errata of Laribi 2017).

    ``ACB^2 - AB^2 = (h_t + h_s)^2 - (h_t - h_s)^2 = 4 h_s h_t``, so
    ``h_t = (ACB^2 - AB^2) / (4 h_s)``.

    Parameters
    ----------
    direct, indirect : array_like
        ``AB`` and ``ACB`` in metres (NaN propagates: a missing indirect echo gives NaN).
    sensor_height : array_like
        ``h_s`` in metres, > 0.

    Returns
    -------
    ndarray
        ``h_t`` in metres; negative values mean the measurements are inconsistent with a
        target above the ground (``ACB < AB``), and are returned as they are.

    Examples
    --------
    >>> from radarloc.multipath import echo_ranges, exact_height
    >>> ab, _, acb = echo_ranges(2.0, 1.44, 0.56)
    >>> round(float(exact_height(ab, acb, 0.56)), 12)
    1.44
    """
    ab = as_float("direct", direct, allow_nan=True)
    acb = as_float("indirect", indirect, allow_nan=True)
    hs = as_height("sensor_height", sensor_height)
    return _exact_height(ab, acb, hs)


def _exact_height(ab, acb, hs):
    """:func:`exact_height` of validated arrays (the fit's hot path)."""
    return (acb - ab) * (acb + ab) / (4.0 * hs)


def paper_height(direct: object, indirect: object, sensor_height: object) -> np.ndarray:
    """Laribi 2017 eq 6: ``h_t ~ dr R / (2 h_s)`` with ``dr = ACB - AB`` and ``R = AB``.

    A Taylor approximation (eqs 2-5) valid for ``|h_t +- h_s| << d``; it underestimates
    high targets at short range (Laribi 2017 Table 1). Use :func:`exact_height` instead.
    """
    ab = as_float("direct", direct, allow_nan=True)
    acb = as_float("indirect", indirect, allow_nan=True)
    hs = as_height("sensor_height", sensor_height)
    return (acb - ab) * ab / (2.0 * hs)


def ground_distance(direct: object, target_height: object, sensor_height: object) -> np.ndarray:
    """``d = sqrt(AB^2 - (h_t - h_s)^2)`` (Laribi 2017 eq 1 solved for d), metres, or NaN."""
    ab = as_float("direct", direct, allow_nan=True)
    ht = as_float("target_height", target_height, allow_nan=True)
    hs = as_height("sensor_height", sensor_height)
    return _ground_distance(ab, ht, hs)


def _ground_distance(ab, ht, hs):
    """:func:`ground_distance` of validated arrays."""
    d2 = ab**2 - (ht - hs) ** 2
    return np.where(d2 >= 0, np.sqrt(np.maximum(d2, 0.0)), np.nan)  # NaN d2: NaN, quietly


def height_gradient(direct: object, indirect: object, sensor_height: object) -> np.ndarray:
    """``(dh/dAB, dh/dACB)`` of :func:`exact_height`, shape (..., 2)."""
    ab = as_float("direct", direct, allow_nan=True)
    acb = as_float("indirect", indirect, allow_nan=True)
    hs = as_height("sensor_height", sensor_height)
    return _height_gradient(ab, acb, hs)


def _height_gradient(ab, acb, hs):
    """:func:`height_gradient` of validated arrays."""
    return np.stack(broadcast(d_direct=-ab / (2 * hs), d_indirect=acb / (2 * hs)), axis=-1)


def calibrate_sensor_height(direct: object, indirect: object, target_height: object) -> np.ndarray:
    """Sensor height from one reference target of known height: ``(ACB^2 - AB^2) / (4 h_t)``.

    Raises
    ------
    ValidationError
        If ``target_height`` is not > 0 (a target on the ground carries no height offset).
    """
    ab = as_float("direct", direct, allow_nan=True)
    acb = as_float("indirect", indirect, allow_nan=True)
    ht = as_float("target_height", target_height, positive=True)
    return (acb - ab) * (acb + ab) / (4.0 * ht)
