"""Detections per channel and candidate points from pairs of channels (private module)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .._validation import as_float
from ..errors import ValidationError
from ..geometry import MeasurementModel, intersect


def as_detections(values: Sequence[object], model: MeasurementModel) -> list[np.ndarray]:
    """Validate per-channel detections: one 1-D array of path lengths per model row.

    NaN entries are dropped (a missed detection); negative or infinite values are errors.
    """
    if not isinstance(model, MeasurementModel):
        raise ValidationError(f"model must be a MeasurementModel, got {type(model).__name__}")
    if model.dim != 2:
        raise ValidationError("association works in the plane: the model must be 2-D")
    if len(values) != model.size:
        raise ValidationError(
            f"{len(values)} detection lists for {model.size} measurement rows; give one per row"
        )
    out = []
    for m, v in enumerate(values):
        a = as_float(f"detections[{m}]", v, allow_nan=True).reshape(-1)
        a = a[np.isfinite(a)]
        if (a < 0).any():
            raise ValidationError(f"detections[{m}] has negative path lengths {a[a < 0]}")
        out.append(a)
    return out


def pair_points(
    model: MeasurementModel,
    row_a: int,
    row_b: int,
    da: np.ndarray,
    db: np.ndarray,
    *,
    front: bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All intersection points of the curves of detections ``da`` (row a) x ``db`` (row b).

    Returns ``points (P, 2)``, ``ia (P,)``, ``ib (P,)`` (which detections made each point);
    with ``front`` only points with ``y >= 0`` are kept.
    """
    if da.size == 0 or db.size == 0:
        return np.zeros((0, 2)), np.zeros(0, int), np.zeros(0, int)
    ga, gb = np.meshgrid(da, db, indexing="ij")
    res = intersect(model.conic(row_a, ga), model.conic(row_b, gb))
    pts, ok = res.points, res.valid  # (Na, Nb, 4, 2), (Na, Nb, 4)
    if front:
        ok = ok & (np.nan_to_num(pts[..., 1], nan=-1.0) >= -1e-9)
    ia, ib, k = np.nonzero(ok)
    return pts[ia, ib, k], ia, ib
