"""Detections per channel and candidate points from pairs of channels (private module)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .._validation import as_float, quiet_fp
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
    if isinstance(values, (str, bytes)) or not hasattr(values, "__len__"):
        raise ValidationError(
            f"detections must be a sequence of one array per measurement row, got {values!r}"
        )
    if len(values) != model.size:
        raise ValidationError(
            f"{len(values)} detection lists for {model.size} measurement rows; give one per row"
        )
    out = []
    for m, v in enumerate(values):
        if v is None:
            raise ValidationError(f"detections[{m}] is None; give an empty array for no detection")
        a = as_float(f"detections[{m}]", v, allow_nan=True)
        if a.ndim > 1:
            raise ValidationError(
                f"detections[{m}] must be 1-D (one channel's path lengths), got shape {a.shape}"
            )
        a = a.reshape(-1)
        a = a[np.isfinite(a)]
        if (a < 0).any():
            raise ValidationError(f"detections[{m}] has negative path lengths {a[a < 0]}")
        out.append(a)
    return out


def _circle_row(model: MeasurementModel, row: int) -> tuple[np.ndarray, float] | None:
    """``(centre, divisor)`` of a circle row (the radius is ``length / divisor``), or None.

    The rows `MeasurementModel.conic` makes a `Circle` of, without building one.
    """
    (a1, a2), (c1, c2) = model.anchors[row], model.weights[row]
    if c2 == 0.0 or np.array_equal(a1, a2):
        return a1, float(c1 + c2)
    return None


@quiet_fp
def _circles(
    ca: np.ndarray, ra: np.ndarray, cb: np.ndarray, rb: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Both intersections of circles about two fixed centres, (..., 2, 2), and validity.

    Centres ``ca``, ``cb`` (2,) and radii ``ra``, ``rb`` (broadcast together), finite and
    >= 0. ``x = ((r_a - r_b)(r_a + r_b) + d^2) / 2d`` along the line of centres and ``h =
    sqrt((r_a - x)(r_a + x))`` across it (the factored forms keep the precision of
    near-equal radii); tangency within 1e-12 of the scale counts as one double point, as
    `intersect` does. Invalid points are NaN.
    """
    dx, dy = float(cb[0] - ca[0]), float(cb[1] - ca[1])
    d = math.sqrt(dx * dx + dy * dy)
    x = ((ra - rb) * (ra + rb) + d * d) / (2 * d if d > 0 else 1.0)
    shape = x.shape
    pts = np.full((*shape, 2, 2), np.nan)
    ok = np.zeros((*shape, 2), bool)
    if d == 0:  # concentric: no intersection points
        return pts, ok
    ux, uy = dx / d, dy / d
    h2 = (ra - x) * (ra + x)
    scale = np.maximum(np.maximum(ra, rb), d)
    good = np.isfinite(h2) & (h2 >= -1e-12 * scale * scale)
    h = np.sqrt(np.maximum(h2, 0.0))
    bx, by = ca[0] + x * ux, ca[1] + x * uy  # the foot on the line of centres
    ok[..., 0] = good
    ok[..., 1] = good & (h > 0)  # a tangent pair gives one point
    for k, sign in ((0, 1.0), (1, -1.0)):  # base +- h perp, perp = (-uy, ux)
        sel = ok[..., k]
        pts[..., k, 0] = np.where(sel, bx + sign * (h * -uy), np.nan)
        pts[..., k, 1] = np.where(sel, by + sign * (h * ux), np.nan)
    return pts, ok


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
    circ_a, circ_b = _circle_row(model, row_a), _circle_row(model, row_b)
    if circ_a is not None and circ_b is not None:
        # the closed form of two circles, not the general quartic (detections are finite, >= 0)
        (cen_a, div_a), (cen_b, div_b) = circ_a, circ_b
        pts, ok = _circles(cen_a, (da / div_a)[:, None], cen_b, (db / div_b)[None, :])
    else:
        ga, gb = np.meshgrid(da, db, indexing="ij")
        ca, cb = model.conic(row_a, ga), model.conic(row_b, gb)
        res = intersect(ca, cb)
        pts, ok = res.points, res.valid  # (Na, Nb, 4, 2), (Na, Nb, 4)
    if front:  # invalid points are NaN: not in front
        ok = ok & (pts[..., 1] >= -1e-9)
    ia, ib, k = np.nonzero(ok)
    return pts[ia, ib, k], ia, ib
