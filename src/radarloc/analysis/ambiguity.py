"""Ambiguity area of a two-antenna fix (Rabe 2009 Sect 2.1, Figs 2-3)."""

from __future__ import annotations

from typing import Literal

import numpy as np

from .._validation import as_float, as_positions
from ..errors import DegenerateGeometryError, ValidationError

__all__ = ["ambiguity_area"]


def ambiguity_area(
    points: object,
    *,
    antennas: object,
    width: float,
    with_ellipse: bool = True,
    method: Literal["exact", "linear"] = "exact",
    n: int = 96,
) -> np.ndarray:
    """Area of the region where a target may lie given a radial uncertainty (Rabe 2009 Sect 2.1).

    Each antenna's reflection puts the target in an annulus of total width ``width``
    (``2 Delta r_amb``) around its range; the transmission puts the path sum
    ``|P - A1| + |P - A2|`` in a band of the same width.

    Parameters
    ----------
    points : array_like, shape (..., 2)
        True target positions, metres, in front of the antennas.
    antennas : array_like, shape (2, 2)
        The two antenna positions, metres.
    width : float
        Total width ``2 Delta r_amb`` of each band, metres (Rabe 2009 Fig 3: 0.1 lambda_c).
    with_ellipse : bool
        Include the transmission ellipse (green hexagon of Rabe 2009 Fig 2) or use the two
        circles only (the rhombus).
    method : {'exact', 'linear'}
        ``'linear'``: the paper's approximation, the bands as straight strips: a
        parallelogram of area ``w^2 / |sin phi|`` (``phi`` the angle between the circles
        at the target), or ``3/4`` of it with the ellipse. ``'exact'``: the true region,
        integrated in range coordinates (below), valid near the baseline too.
    n : int
        Quadrature points per axis for ``'exact'``.

    Returns
    -------
    ndarray, shape (...)
        Area in m^2 (only the front half plane counts, as in Rabe 2009).

    Notes
    -----
    With ranges ``r1, r2`` as coordinates, the area element is
    ``dA = r1 r2 / (D h) dr1 dr2`` (``D`` the antenna distance, ``h`` the distance from
    the antenna line), and the region is the square ``|r_k - r_k^0| <= w/2`` cut by the
    ellipse band ``|r1 + r2 - t| <= w/2`` and by the triangle inequality. A midpoint rule
    on an ``n x n`` grid integrates it (relative error ~1/n at the band edges).
    """
    p = as_positions("points", points, dims=(2,))
    ant = as_float("antennas", antennas)
    if ant.shape != (2, 2):
        raise ValidationError(f"antennas must have shape (2, 2), got {ant.shape}")
    D = float(np.linalg.norm(ant[1] - ant[0]))
    if D == 0:
        raise DegenerateGeometryError("the two antennas coincide")
    w = float(as_float("width", width, positive=True))
    if method not in ("exact", "linear"):
        raise ValidationError(f"method={method!r} must be 'exact' or 'linear'")
    d1, d2 = p - ant[0], p - ant[1]
    r1, r2 = np.linalg.norm(d1, axis=-1), np.linalg.norm(d2, axis=-1)
    if method == "linear":
        u1, u2 = d1 / r1[..., None], d2 / r2[..., None]
        sin = np.abs(u1[..., 0] * u2[..., 1] - u1[..., 1] * u2[..., 0])
        area = w * w / np.where(sin > 0, sin, np.nan)
        return 0.75 * area if with_ellipse else area
    t = (np.arange(n) + 0.5) / n - 0.5  # midpoints in (-1/2, 1/2)
    a = r1[..., None, None] + w * t[:, None]
    b = r2[..., None, None] + w * t[None, :]
    xp = (a * a - b * b + D * D) / (2 * D)
    h2 = a * a - xp * xp
    ok = (h2 > 0) & (a > 0) & (b > 0)
    if with_ellipse:
        ok &= np.abs(a + b - (r1 + r2)[..., None, None]) <= w / 2
    h = np.sqrt(np.where(ok, h2, 1.0))
    dens = np.where(ok, a * b / (D * h), 0.0)
    return dens.sum(axis=(-1, -2)) * (w / n) ** 2
