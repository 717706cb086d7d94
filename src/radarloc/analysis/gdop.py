"""Geometric dilution of precision over a grid."""

from __future__ import annotations

import numpy as np

from .._validation import as_float
from ..errors import ValidationError
from ..geometry.measurement import MeasurementModel

__all__ = ["gdop", "gdop_map"]


def gdop(model: MeasurementModel, points: object) -> np.ndarray:
    """GDOP ``sqrt(trace((J^T J)^-1))`` at ``points`` (..., D) for unit measurement noise.

    Multiply by the measurement standard deviation to get the position RMSE of
    `multilaterate`; infinite where the geometry is singular.
    """
    if not isinstance(model, MeasurementModel):
        raise ValidationError(f"model must be a MeasurementModel, got {type(model).__name__}")
    p = as_float("points", points)
    J = model.jacobian(p)
    F = np.swapaxes(J, -1, -2) @ J
    sv = np.linalg.svd(F, compute_uv=False)
    ok = sv[..., -1] > 1e-12 * sv[..., 0]
    inv = np.linalg.inv(np.where(ok[..., None, None], F, np.eye(model.dim)))
    return np.where(ok, np.sqrt(np.trace(inv, axis1=-2, axis2=-1)), np.inf)


def gdop_map(model: MeasurementModel, x: object, y: object) -> np.ndarray:
    """GDOP on the grid ``x`` (nx,) by ``y`` (ny,) of a 2-D model, shape (ny, nx)."""
    xs = as_float("x", x, ndim=1)
    ys = as_float("y", y, ndim=1)
    if model.dim != 2:
        raise ValidationError("gdop_map needs a 2-D MeasurementModel")
    X, Y = np.meshgrid(xs, ys)
    return gdop(model, np.stack([X, Y], axis=-1))
