"""Detections per channel and candidate points from pairs of channels (private module)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .._validation import as_float, quiet_fp
from ..errors import ValidationError
from ..geometry import Circle, MeasurementModel, intersect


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


@quiet_fp
def _circles(a: Circle, b: Circle) -> tuple[np.ndarray, np.ndarray]:
    """Both intersections of two batches of circles, (..., 2, 2), and their validity.

    ``x = ((r_a - r_b)(r_a + r_b) + d^2) / 2d`` along the line of centres and ``h = sqrt((r_a
    - x)(r_a + x))`` across it (the factored forms keep the precision of near-equal radii);
    tangency within 1e-12 of the scale counts as one double point, as `intersect` does.
    """
    ra, rb = np.asarray(a.radius, float), np.asarray(b.radius, float)
    ca, cb = np.asarray(a.center, float), np.asarray(b.center, float)
    delta = cb - ca
    d = np.linalg.norm(delta, axis=-1)
    d_safe = np.where(d > 0, d, 1.0)
    u = delta / d_safe[..., None]
    x = ((ra - rb) * (ra + rb) + d * d) / (2 * d_safe)
    h2 = (ra - x) * (ra + x)
    scale = np.maximum(np.maximum(ra, rb), d)
    ok = (d > 0) & np.isfinite(h2) & (h2 >= -1e-12 * scale * scale)
    h = np.sqrt(np.maximum(h2, 0.0))
    base = ca + x[..., None] * u
    perp = np.stack([-u[..., 1], u[..., 0]], axis=-1)
    pts = np.stack([base + h[..., None] * perp, base - h[..., None] * perp], axis=-2)
    ok = np.stack([ok, ok & (h > 0)], axis=-1)  # a tangent pair gives one point
    return np.where(ok[..., None], pts, np.nan), ok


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
    ca, cb = model.conic(row_a, ga), model.conic(row_b, gb)
    if isinstance(ca, Circle) and isinstance(cb, Circle):
        pts, ok = _circles(ca, cb)  # closed form: ~10x the general quartic
    else:
        res = intersect(ca, cb)
        pts, ok = res.points, res.valid  # (Na, Nb, 4, 2), (Na, Nb, 4)
    if front:
        ok = ok & (np.nan_to_num(pts[..., 1], nan=-1.0) >= -1e-9)
    ia, ib, k = np.nonzero(ok)
    return pts[ia, ib, k], ia, ib
