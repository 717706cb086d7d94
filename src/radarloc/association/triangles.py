"""002's ghost-removing triangle search (Fig 6): two reflection circles, one ellipse."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np

from .._validation import as_positions
from ..errors import ValidationError
from ..geometry import MeasurementModel, intersect
from ._candidates import as_detections
from .result import AssociationResult, make_result
from .theory import ghost_upper_bound

__all__ = ["triangle_search", "two_antenna_model"]


def two_antenna_model(antennas: object) -> MeasurementModel:
    """The three channels of Rabe 2009: S11 (ant 1 round trip), S22 (ant 2), S21 (ant 1 -> 2)."""
    ant = as_positions("antennas", antennas, dims=(2,))
    if ant.shape != (2, 2):
        raise ValidationError(f"antennas must be two 2-D positions, shape (2, 2), got {ant.shape}")
    if np.allclose(ant[0], ant[1]):
        raise ValidationError("the two antennas coincide")
    return MeasurementModel.monostatic(ant) + MeasurementModel.bistatic(ant[[0]], ant[[1]])


def _front_points(res) -> np.ndarray:
    """Valid intersections with ``y >= 0`` (1 nm tolerance: points on the axis count)."""
    pts = np.where(res.valid[..., None], res.points, np.nan)
    return np.where(pts[..., 1:2] >= -1e-9, pts, np.nan)  # (..., 4, 2)


def triangle_search(
    detections: Sequence[object],
    antennas: object,
    *,
    limit: Literal["130%", "bound", "none"] = "130%",
) -> AssociationResult:
    """002's algorithm: intersections, nearest-neighbour triples, barycentres, plausibility.

    Parameters
    ----------
    detections : sequence of 3 array_like
        Path lengths detected in S11 (round trip at antenna 1), S22 (antenna 2) and S21
        (antenna 1 -> target -> antenna 2), metres (what `sweep_delays` times c gives).
    antennas : array_like, shape (2, 2)
        The two antenna positions (Rabe 2009: 1 m apart on the x axis).
    limit : {'130%', 'bound', 'none'}
        Plausibility step 4: keep the smallest triangles up to 130 % of the number of
        scatterers (Rabe 2009's final choice), or up to that number plus the eq 4 ghost bound, or
        all of them.

    Returns
    -------
    AssociationResult
        Barycentres of the kept triangles; ``'real'`` where at least one of its circles or
        its ellipse is used by no other kept triangle, else ``'ghost'``; ``score`` is minus
        the triangle perimeter; covariance NaN (the paper gives none).

    Notes
    -----
    Step 2: every circle-circle point ``P_ij`` (front half plane) is paired with the
    ellipse ``k`` whose intersections with circle ``i`` (``Q_ik``) and circle ``j``
    (``R_jk``) lie nearest to it, i.e. the smallest triangle ``P_ij Q_ik R_jk``. Step 3:
    its barycentre is the position. Step 4: ``N_s`` is the largest number of detections in
    one channel (Rabe 2009: "the number of targets detected by the Prony algorithm").
    """
    model = two_antenna_model(antennas)
    d1, d2, dt = as_detections(detections, model)
    if limit not in ("130%", "bound", "none"):
        raise ValidationError(f"limit={limit!r} must be '130%', 'bound' or 'none'")
    empty = make_result(
        np.zeros((0, 2)), np.zeros((0, 2, 2)), [], [], np.zeros((0, 3), int), "triangles"
    )
    if min(d1.size, d2.size, dt.size) == 0:
        return empty
    c1 = model.conic(0, d1)
    c2 = model.conic(1, d2)
    el = model.conic(2, dt)
    p = _front_points(intersect(model.conic(0, d1[:, None]), model.conic(1, d2[None, :])))
    q = _front_points(intersect(model.conic(0, d1[:, None]), model.conic(2, dt[None, :])))
    r = _front_points(intersect(model.conic(1, d2[:, None]), model.conic(2, dt[None, :])))
    del c1, c2, el
    tri = []
    for i in range(d1.size):
        for j in range(d2.size):
            for pp in p[i, j]:
                if not np.isfinite(pp).all():
                    continue
                best = None
                for k in range(dt.size):
                    dq = np.linalg.norm(q[i, k] - pp, axis=-1)
                    dr = np.linalg.norm(r[j, k] - pp, axis=-1)
                    if not (np.isfinite(dq).any() and np.isfinite(dr).any()):
                        continue
                    qq = q[i, k][np.nanargmin(np.where(np.isfinite(dq), dq, np.inf))]
                    rr = r[j, k][np.nanargmin(np.where(np.isfinite(dr), dr, np.inf))]
                    per = (
                        np.linalg.norm(pp - qq) + np.linalg.norm(qq - rr) + np.linalg.norm(rr - pp)
                    )
                    if best is None or per < best[0]:
                        best = (per, k, (pp + qq + rr) / 3)
                if best is not None:
                    tri.append((best[0], i, j, best[1], best[2]))
    if not tri:
        return empty
    tri.sort(key=lambda t: t[0])
    ns = max(d1.size, d2.size, dt.size)
    if limit == "130%":
        tri = tri[: int(np.ceil(1.3 * ns))]
    elif limit == "bound":
        tri = tri[: ns + ghost_upper_bound(ns)]
    used = np.array([[t[1], t[2], t[3]] for t in tri], np.int64)
    label = []
    for n, (a, b, c) in enumerate(used):
        others = np.delete(used, n, axis=0)
        unique = (a not in others[:, 0]) or (b not in others[:, 1]) or (c not in others[:, 2])
        label.append("real" if unique else "ghost")
    pos = np.array([t[4] for t in tri])
    return make_result(
        pos, np.full((len(tri), 2, 2), np.nan), label, [-t[0] for t in tri], used, "triangles"
    )
