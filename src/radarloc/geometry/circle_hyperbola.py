"""'Circle and hyperbola': central range plus a range difference (Shishanov 2019 eqs 9-11)."""

from __future__ import annotations

import numpy as np

from .._validation import broadcast, quiet_fp
from ..results import TrilaterationResult
from . import _fast
from ._baseline import lengths, make_result, parse_sensors
from ._circle_focal import circle_focal_roots

__all__ = ["circle_hyperbola"]


@quiet_fp
def circle_hyperbola(
    r0: object, delta_r: object, *, sensors: object, check_sign: bool = True, out: object = None
) -> TrilaterationResult:
    """Locate a target from the central range and the side sensors' range difference.

    Parameters
    ----------
    r0 : array_like, shape (...)
        One-way range from the central sensor, metres, >= 0 (the circle).
    delta_r : array_like, shape (...)
        Range difference ``R1 - R2`` between side sensors 1 and 2, metres (the hyperbola
        with foci at the side sensors; with the central sensor transmitting it is the
        difference of the two bistatic paths).
    sensors : (x0, x1, x2)
        Positions along the baseline of the central sensor and side sensors 1 and 2,
        metres (scalars or broadcastable arrays). The paper's frame is ``(0, -d, d)``.
    check_sign : bool, keyword-only
        If True (default), a candidate is valid only on the hyperbola branch the sign of
        ``delta_r`` selects. If False, both roots of eq 11's ``+-`` are valid, as in the
        paper's point set G2 (Shishanov 2019 eq 25), where the mirror images are the phantoms.
    out : (points, valid), optional
        Preallocated outputs for 1-D inputs of length ``n``: float64 ``(n, 2, 2)`` and bool
        ``(n, 2)``; the result views them. :func:`planar_points` ``(n, 2)`` is the layout
        the compiled kernel (``fast`` extra) streams at memory speed.

    Returns
    -------
    TrilaterationResult
        Two candidate slots, ``points`` (..., 2, 2): slot 0 has the larger abscissa. NaN
        and ``valid`` False where the curves do not meet in ``y >= 0``.

    Raises
    ------
    ValidationError
        Negative or non-finite ``r0``, non-finite ``delta_r``, mismatched batch shapes.
    DegenerateGeometryError
        Coincident side sensors.

    Notes
    -----
    The hyperbola's squared equation holds on both branches; eq 11's ``+-`` is this
    ambiguity. The branch is ``sign(R1 - R2) = sign((x2 - x1)(x - m))`` with ``m`` the
    midpoint of the side sensors, since ``R1^2 - R2^2 = 2 (x2 - x1)(x - m)``. See
    :mod:`radarloc.geometry._circle_focal` for the quadratic (Shishanov 2019 eq 11 is its
    ``x0 = m`` case).

    Examples
    --------
    >>> import numpy as np
    >>> from radarloc.geometry import circle_hyperbola
    >>> p = np.array([0.1, 5.0]); s = (0.0, -0.2, 0.2)
    >>> r = [np.hypot(p[0] - x, p[1]) for x in s]
    >>> res = circle_hyperbola(r[0], r[1] - r[2], sensors=s)
    >>> np.round(res.best(), 12).tolist()
    [0.1, 5.0]
    """
    x0, x1, x2 = parse_sensors(sensors, 3, "circle_hyperbola", [(1, 2)])
    return _fast.run(
        "circle_hyperbola",
        r0,
        delta_r,
        (x0, x1, x2),
        lambda: _numpy_path(r0, delta_r, x0, x1, x2, check_sign),
        out=out,
        check_sign=check_sign,
    )


def _numpy_path(r0, delta_r, x0, x1, x2, check_sign) -> TrilaterationResult:
    r0 = lengths("r0", r0)
    dr = lengths("delta_r", delta_r, signed=True)
    r0, dr, x0, x1, x2 = broadcast(r0=r0, delta_r=dr, sensor0=x0, sensor1=x1, sensor2=x2)
    a = 0.5 * dr
    roots, scale = circle_focal_roots(r0, a, x0, x1, x2)
    xs, ys, oks = [], [], []
    side = np.sign(x2 - x1)
    for k, (x, y, ok, u) in enumerate(roots):
        if check_sign:
            # Branch test; dr == 0 is the bisector, a double root: keep one copy.
            branch = np.where(dr == 0, k == 0, side * u * np.sign(dr) >= -1e-12 * scale)
            ok = ok & branch
        elif k == 1:
            ok = ok & (dr != 0)
        xs.append(x)
        ys.append(y)
        oks.append(ok & (np.abs(dr) <= np.abs(x2 - x1) * (1 + 1e-12)))
    return make_result(xs, ys, oks, "circle_hyperbola")
