"""Shared pieces of the closed-form methods on a straight baseline (private)."""

from __future__ import annotations

import numpy as np

from .._validation import as_float
from ..errors import DegenerateGeometryError, ValidationError
from ..results import TrilaterationResult

__all__ = ["parse_sensors", "lengths", "make_result", "sqrt_or_nan"]


def parse_sensors(sensors: object, n: int, method: str, distinct: list[tuple[int, int]]):
    """Split ``sensors`` into ``n`` arrays of positions along the baseline (metres)."""
    if sensors is None:
        raise ValidationError(f"{method} needs sensors= (positions of {n} sensors on the baseline)")
    try:
        items = list(sensors)  # type: ignore[call-overload]
    except TypeError:
        items = []
    if len(items) != n:
        raise ValidationError(
            f"{method} takes sensors= with {n} positions along the baseline, got {sensors!r}"
        )
    out = [as_float(f"sensors[{i}]", s) for i, s in enumerate(items)]
    for i, j in distinct:
        same = out[i] == out[j]
        if np.any(same):
            raise DegenerateGeometryError(
                f"{method}: sensors[{i}] and sensors[{j}] coincide at "
                f"{np.broadcast_to(out[i], same.shape)[same].ravel()[0]!r} m; a zero baseline "
                "cannot locate anything"
            )
    return out


def lengths(name: str, value: object, *, signed: bool = False) -> np.ndarray:
    """Measured lengths (metres): finite, and >= 0 unless ``signed``."""
    return as_float(name, value, nonnegative=not signed)


def sqrt_or_nan(v: np.ndarray, tol: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Square root where ``v >= -tol`` (clipping the rounding error to zero), else NaN."""
    ok = v >= -tol
    y = np.sqrt(np.maximum(v, 0.0))
    if not np.all(ok):
        y = np.where(ok, y, np.nan)
    return y, ok


def make_result(xs: list, ys: list, valids: list, method: str) -> TrilaterationResult:
    """Stack candidate coordinates (each (...)) into a TrilaterationResult.

    Writes straight into fresh output arrays (no stacking temporaries) and freezes them
    in place: the arrays are new, so no defensive copy is needed.
    """
    shape = np.broadcast_shapes(*(np.shape(a) for a in (*xs, *ys, *valids)))
    k = len(xs)
    pts = np.empty((*shape, k, 2))
    v = np.empty((*shape, k), bool)
    for i, (x, y, ok) in enumerate(zip(xs, ys, valids, strict=True)):
        good = np.logical_and(ok, np.isfinite(x))
        good &= np.isfinite(y)
        pts[..., i, 0] = x
        pts[..., i, 1] = y
        v[..., i] = good
    if not v.all():
        pts[~v] = np.nan
    pts.setflags(write=False)
    v.setflags(write=False)
    return TrilaterationResult(points=pts, valid=v, method=method)
