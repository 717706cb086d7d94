"""Shared pieces of the closed-form methods on a straight baseline (private)."""

from __future__ import annotations

import numpy as np

from .._validation import as_float, frozen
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
    return np.where(ok, np.sqrt(np.maximum(v, 0.0)), np.nan), ok


def make_result(xs: list, ys: list, valids: list, method: str) -> TrilaterationResult:
    """Stack candidate coordinates (each (...)) into a TrilaterationResult."""
    x = np.stack(np.broadcast_arrays(*xs), axis=-1)
    y = np.stack(np.broadcast_arrays(*ys), axis=-1)
    v = np.stack(np.broadcast_arrays(*valids), axis=-1) & np.isfinite(x) & np.isfinite(y)
    pts = np.stack([x, y], axis=-1)
    pts = np.where(v[..., None], pts, np.nan)
    return TrilaterationResult(points=frozen(pts), valid=frozen(v), method=method)
