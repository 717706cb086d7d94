"""Samples as every stage takes them (the package's internal API for signals).

The spectral estimators, the multipath height finder and the readers share these: one
place for what counts as samples, and for scaling frames so their powers cannot over- or
underflow.
"""

from __future__ import annotations

import numpy as np

from .errors import ValidationError

__all__ = ["as_samples", "unit_peak"]


def as_samples(
    x: object, *, min_samples: int = 2, name: str = "x", keep_single: bool = False
) -> np.ndarray:
    """Validate signal samples (samples on the last axis) and return them as an array.

    Real input stays real (float64); anything else becomes complex128. With
    ``keep_single``, float32 and complex64 input stays in single precision.

    Raises
    ------
    ValidationError
        Non-numeric, 0-d, too short or non-finite samples.
    """
    try:
        arr = np.asarray(x)
    except Exception as exc:
        raise ValidationError(f"{name} must be an array of samples; got {x!r}") from exc
    if arr.dtype == object or arr.dtype.kind not in "iufc":
        raise ValidationError(f"{name} must hold numbers, got dtype {arr.dtype}")
    if arr.ndim == 0:
        raise ValidationError(f"{name} must have samples on its last axis, got a scalar {x!r}")
    if arr.shape[-1] < min_samples:
        raise ValidationError(
            f"{name} has {arr.shape[-1]} samples on its last axis (shape {arr.shape}); "
            f"this estimator needs at least {min_samples}"
        )
    if arr.size and not np.isfinite(arr).all():
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise ValidationError(f"{name} must be finite; found {arr[bad]!r} at index {bad}")
    if keep_single and arr.dtype in (np.float32, np.complex64):
        return arr
    if arr.dtype.kind == "c":
        return arr.astype(np.complex128, copy=False)
    return arr.astype(np.float64, copy=False)


def unit_peak(flat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Frames (B, N) scaled to a peak magnitude of 1, and each frame's scale (B,).

    Estimates are scale-invariant, while powers of samples near the ends of the float range
    over- or underflow (a 1e-300 or a 1e300 tone is lost). Real and imaginary parts are
    divided separately: numpy's complex division by a subnormal peak overflows in its
    intermediate reciprocal (a tone scaled by 1e-310 became NaN).
    """
    peak = np.abs(flat).max(axis=-1, initial=0.0)
    scale = np.where((peak > 0) & np.isfinite(peak), peak, 1.0)
    s = scale[:, None]
    if flat.dtype.kind == "c":
        out = np.empty(flat.shape, np.complex128)
        out.real = flat.real / s
        out.imag = flat.imag / s
        return out, scale
    return flat / s, scale
