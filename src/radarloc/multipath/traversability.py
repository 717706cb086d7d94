"""Can the vehicle drive over it, under it, or must it stop? Labels from height and its sigma."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.special

from .._validation import as_float, broadcast, frozen
from ..errors import ValidationError

__all__ = ["Traversability", "traversability", "LABELS"]

#: Labels returned by :func:`traversability`.
LABELS: tuple[str, ...] = ("drive_over", "drive_under", "obstacle", "unknown")


@dataclass(frozen=True, eq=False)
class Traversability:
    """Per-object verdict.

    Attributes
    ----------
    label : ndarray of str, shape (...)
        ``'drive_over'``, ``'drive_under'``, ``'obstacle'``, or ``'unknown'`` (no height).
    p_over, p_under, p_obstacle : ndarray, shape (...)
        Probabilities that the object is below the ground clearance, above the vehicle
        height, or in between (Gaussian height error), summing to 1 (NaN when unknown).
    """

    label: np.ndarray
    p_over: np.ndarray
    p_under: np.ndarray
    p_obstacle: np.ndarray


def _phi(z: np.ndarray) -> np.ndarray:
    return 0.5 * scipy.special.erfc(-z / np.sqrt(2.0))


def check_limits(ground_clearance: object, vehicle_height: object) -> tuple[float, float]:
    """Validated ``(ground_clearance, vehicle_height)``, metres: ``0 <= clearance < height``."""
    gc = float(as_float("ground_clearance", ground_clearance, nonnegative=True))
    vh = float(as_float("vehicle_height", vehicle_height, positive=True))
    if not vh > gc:
        raise ValidationError(
            f"vehicle_height={vehicle_height!r} must exceed ground_clearance={ground_clearance!r}"
        )
    return gc, vh


#: :func:`traversability`'s default ``confidence``.
CONFIDENCE = 0.95


def traversability(
    height: object,
    height_std: object,
    *,
    ground_clearance: float,
    vehicle_height: float,
    confidence: float = CONFIDENCE,
) -> Traversability:
    """Label objects as drive-over, drive-under or obstacle, as safely as the errors allow.

    Parameters
    ----------
    height : array_like
        Estimated height of each object's reflection, metres (NaN: unknown). For a curb or
        a bump this is its top; for a beam or bridge, its lowest edge.
    height_std : array_like
        One-sigma uncertainty, metres (0 for a height taken as exact; NaN and ``inf``, a
        height nothing vouches for, are treated as unknown).
    ground_clearance : float
        Tallest object the vehicle can pass over, metres.
    vehicle_height : float
        Height the vehicle needs below an overhead object, metres (> ``ground_clearance``).
    confidence : float
        Probability a verdict needs before the vehicle may pass; otherwise ``'obstacle'``.

    Returns
    -------
    Traversability

    Notes
    -----
    ``p_over = Phi((clearance - h) / sigma)``, ``p_under = Phi((h - vehicle_height) / sigma)``,
    ``p_obstacle = 1 - p_over - p_under``. Passing (over or under) is the risky decision, so
    it needs ``confidence``; everything else, including an uncertain height, stops the car.

    Examples
    --------
    >>> from radarloc.multipath import traversability
    >>> t = traversability([0.10, 0.50, 3.0, 0.17], [0.01, 0.02, 0.05, 0.03],
    ...                    ground_clearance=0.15, vehicle_height=2.2)
    >>> t.label.tolist()
    ['drive_over', 'obstacle', 'drive_under', 'obstacle']
    """
    h = as_float("height", height, allow_nan=True)
    s = as_float("height_std", height_std, nonnegative=True, allow_nan=True, allow_inf=True)
    h, s = broadcast(height=h, height_std=s)
    gc, vh = check_limits(ground_clearance, vehicle_height)
    q = float(as_float("confidence", confidence))
    if not 0.5 < q < 1:
        raise ValidationError(f"confidence={confidence!r} must lie in (0.5, 1)")
    return label_traversability(h, s, gc, vh, q)


def label_traversability(
    h: np.ndarray, s: np.ndarray, gc: float, vh: float, q: float
) -> Traversability:
    """:func:`traversability` of validated arguments: float arrays of one shape, numbers.

    The internal API for a caller that has checked its limits once (the pipeline, per
    frame); no argument is validated here.
    """
    known = np.isfinite(h) & np.isfinite(s)
    pos = s > 0
    s_safe = np.where(pos, s, 1.0)
    # zero sigma: the height is exact, so over / under are certain or impossible (a height
    # exactly on a limit passes neither); unknown heights come out NaN. Both tails in one
    # evaluation of Phi (the arrays of a frame are a few objects: calls are the cost)
    z = np.empty((2, *h.shape))
    z[0], z[1] = gc - h, h - vh
    tails = _phi(z / s_safe)
    p_over = np.where(known, np.where(pos, tails[0], h < gc), np.nan)
    p_under = np.where(known, np.where(pos, tails[1], h > vh), np.nan)
    p_obs = np.minimum(np.maximum(1.0 - p_over - p_under, 0.0), 1.0)  # NaN stays NaN
    label = np.full(h.shape, "obstacle", dtype="<U11")
    label[p_over >= q] = "drive_over"  # (NaN, unknown, compares False)
    label[p_under >= q] = "drive_under"
    label[~known] = "unknown"
    return Traversability(frozen(label), frozen(p_over), frozen(p_under), frozen(p_obs))
