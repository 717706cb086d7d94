"""'Circle and ellipse': central range and the side sensors' range sum (Shishanov 2019 eqs 9-13)."""

from __future__ import annotations

import numpy as np

from .._validation import broadcast, quiet_fp
from ..results import TrilaterationResult
from . import _fast
from ._baseline import lengths, make_result, parse_sensors
from ._circle_focal import circle_focal_roots

__all__ = ["circle_ellipse"]


@quiet_fp
def circle_ellipse(
    r0: object, r_sum: object, *, sensors: object, out: object = None
) -> TrilaterationResult:
    """Locate a target from the central range and the sum of the side sensors' ranges.

    Parameters
    ----------
    r0 : array_like, shape (...)
        One-way range from the central sensor, metres, >= 0 (the circle).
    r_sum : array_like, shape (...)
        Sum ``R1 + R2`` of the ranges from side sensors 1 and 2 (the ellipse with foci at
        the side sensors, e.g. a bistatic path between them), metres, >= 0.
    sensors : (x0, x1, x2)
        Positions along the baseline of the central sensor and side sensors 1 and 2,
        metres. The paper's frame is ``(0, -d, d)``.
    out : (points, valid), optional
        Preallocated outputs for 1-D inputs of length ``n``: float64 ``(n, 2, 2)`` and bool
        ``(n, 2)``; the result views them. :func:`planar_points` ``(n, 2)`` is the layout
        the compiled kernel (``fast`` extra) streams at memory speed.

    Returns
    -------
    TrilaterationResult
        Two candidate slots, ``points`` (..., 2, 2), slot 0 with the larger abscissa. With
        the central sensor at the midpoint both are genuine solutions (the two mirror
        images about the centre satisfy every measurement): this method alone cannot tell
        them apart. NaN and ``valid`` False where the curves do not meet in ``y >= 0`` or
        the sum is below the side sensors' distance (empty ellipse).

    Raises
    ------
    ValidationError
        Negative or non-finite lengths, mismatched batch shapes.
    DegenerateGeometryError
        Coincident side sensors.

    Notes
    -----
    Shishanov 2019 eq 13 (printed as the 'circle and hyperbola' solution, see the errata) is eq 11
    with ``a = R_sum / 2``; the shared quadratic is in :mod:`radarloc.geometry._circle_focal`.

    Examples
    --------
    >>> import numpy as np
    >>> from radarloc.geometry import circle_ellipse
    >>> p = np.array([0.1, 5.0]); s = (0.0, -0.2, 0.2)
    >>> r = [np.hypot(p[0] - x, p[1]) for x in s]
    >>> np.round(circle_ellipse(r[0], r[1] + r[2], sensors=s).points, 6).tolist()
    [[0.1, 5.0], [-0.1, 5.0]]
    """
    x0, x1, x2 = parse_sensors(sensors, 3, "circle_ellipse", [(1, 2)])
    return _fast.run(
        "circle_ellipse",
        r0,
        r_sum,
        (x0, x1, x2),
        lambda: _numpy_path(r0, r_sum, x0, x1, x2),
        out=out,
    )


def _numpy_path(r0, r_sum, x0, x1, x2) -> TrilaterationResult:
    r0 = lengths("r0", r0)
    rs = lengths("r_sum", r_sum)
    r0, rs, x0, x1, x2 = broadcast(r0=r0, r_sum=rs, sensor0=x0, sensor1=x1, sensor2=x2)
    roots, scale = circle_focal_roots(r0, 0.5 * rs, x0, x1, x2)
    feasible = rs >= np.abs(x2 - x1) * (1 - 1e-12)
    xs = [r[0] for r in roots]
    ys = [r[1] for r in roots]
    # A double root (the target on the perpendicular through the central sensor) is one point.
    dup = np.abs(roots[0][3] - roots[1][3]) <= 1e-12 * scale
    oks = [roots[0][2] & feasible, roots[1][2] & feasible & ~dup]
    return make_result(xs, ys, oks, "circle_ellipse")
