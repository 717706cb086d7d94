"""'Two circles': two monostatic ranges from two transceivers (Shishanov 2019 eq 4)."""

from __future__ import annotations

import numpy as np

from .._validation import broadcast_shape, quiet_fp
from ..results import TrilaterationResult
from . import _fast
from ._baseline import lengths, make_result, parse_sensors, sqrt_or_nan

__all__ = ["two_circles"]


@quiet_fp
def two_circles(
    r1: object, r2: object, *, sensors: object, out: object = None
) -> TrilaterationResult:
    """Locate a target from its ranges to two transceivers on a straight baseline.

    Parameters
    ----------
    r1, r2 : array_like, shape (...)
        One-way ranges (half the round trip) from sensors 1 and 2, metres, >= 0.
    sensors : (x1, x2)
        Positions of the two transceivers along the baseline (the x axis), metres; scalars
        or arrays that broadcast with the ranges.
    out : (points, valid), optional
        Preallocated outputs for 1-D ranges of length ``n``: float64 ``(n, 1, 2)`` and bool
        ``(n, 1)``, writeable. The result then views them (they stay writeable, for the
        next call): streaming batches without allocating is what reaches the memory-copy
        floor (allocating fresh outputs halves the rate). Points in the planar layout
        of :func:`planar_points` (x and y each contiguous, as fresh results are) stream
        fastest with the compiled kernel; any other layout works, slower.

    Returns
    -------
    TrilaterationResult
        One candidate per element, ``points`` (..., 1, 2): ``x`` along the baseline and
        ``y >= 0``. Where the circles do not meet (noisy ranges with ``|r1 - r2| > d`` or
        ``r1 + r2 < d``) the candidate is NaN and ``valid`` False. A target on the
        baseline (tangent circles) gives ``y = 0``.

    Raises
    ------
    ValidationError
        Negative or non-finite ranges, or batch shapes that do not broadcast.
    DegenerateGeometryError
        Coincident sensors (zero baseline).

    Notes
    -----
    Subtracting the circle equations gives the abscissa without squaring the ranges'
    difference away (Shishanov 2019 eq 4 in a general frame; this form is ~40x more accurate than
    ``(r1^2 - r2^2) / 2d``):

    .. math:: x = \\frac{x_1 + x_2}{2} + \\frac{(r_1 - r_2)(r_1 + r_2)}{2 (x_2 - x_1)},
              \\qquad y = \\sqrt{(r_1 - (x - x_1))(r_1 + (x - x_1))}

    With the paper's frame ``x1 = 0``, ``x2 = d`` this is eq 4.

    Examples
    --------
    >>> from radarloc.geometry import two_circles
    >>> res = two_circles(5.0, 5.0, sensors=(0.0, 6.0))
    >>> res.points[0].tolist()
    [3.0, 4.0]
    """
    x1, x2 = parse_sensors(sensors, 2, "two_circles", [(0, 1)])
    return _fast.run(
        "two_circles", r1, r2, (x1, x2), lambda: _numpy_path(r1, r2, x1, x2), out=out
    )


def _numpy_path(r1, r2, x1, x2) -> TrilaterationResult:
    r1 = lengths("r1", r1)
    r2 = lengths("r2", r2)
    broadcast_shape(r1=r1, r2=r2, sensor1=x1, sensor2=x2)
    d = x2 - x1  # sensors are usually scalars: keep them small, let numpy broadcast
    x = r1 - r2
    x *= r1 + r2
    x /= 2.0 * d
    x += 0.5 * (x1 + x2)  # Shishanov 2019 eq 4
    dx = x - x1
    q = r1 - dx
    q *= r1 + dx
    scale = np.maximum(np.maximum(r1, r2), np.abs(d))
    y, ok = sqrt_or_nan(q, 1e-12 * scale * scale)
    return make_result([x], [y], [ok], "two_circles")
