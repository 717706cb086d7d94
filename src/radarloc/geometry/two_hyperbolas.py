"""'Two hyperbolas': two range differences against the central sensor (Shishanov 2019 eqs 14-16)."""

from __future__ import annotations

import numpy as np

from .._validation import broadcast, quiet_fp
from ..results import TrilaterationResult
from . import _fast
from ._baseline import lengths, make_result, parse_sensors

__all__ = ["two_hyperbolas"]


@quiet_fp
def two_hyperbolas(
    delta_r1: object, delta_r2: object, *, sensors: object, out: object = None
) -> TrilaterationResult:
    """Locate a target from two range differences (pure TDOA, no absolute range).

    Parameters
    ----------
    delta_r1, delta_r2 : array_like, shape (...)
        Range differences ``R1 - R0`` and ``R2 - R0`` of side sensors 1 and 2 against the
        central sensor, metres (any sign).
    sensors : (x0, x1, x2)
        Positions along the baseline of the central sensor and side sensors 1 and 2,
        metres. The paper's frame is ``(0, -d, d)``.
    out : (points, valid), optional
        Preallocated outputs for 1-D inputs of length ``n``: float64 ``(n, 1, 2)`` and bool
        ``(n, 1)``; the result views them. :func:`planar_points` ``(n)`` is the layout the
        compiled kernel (``fast`` extra) streams at memory speed.

    Returns
    -------
    TrilaterationResult
        One candidate, ``points`` (..., 1, 2); NaN and ``valid`` False where the two
        branches do not meet in ``y >= 0`` or the geometry is singular (target on the
        baseline line).

    Raises
    ------
    ValidationError
        Non-finite differences, mismatched batch shapes.
    DegenerateGeometryError
        Any two sensors coincide.

    Notes
    -----
    Eq 16 squares both hyperbolas and gives up to four candidates whose signs must be
    checked. Solving instead for ``x`` and the central range ``R0`` avoids the squaring:
    with ``s_i = x_i - x0`` and ``xi = x - x0``, ``R_i^2 - R0^2 = s_i^2 - 2 s_i xi`` and
    ``R_i = R0 + dR_i`` give two *linear* equations

    .. math:: -2 s_i \\xi - 2\\, \\Delta R_i R_0 = \\Delta R_i^2 - s_i^2, \\quad i = 1, 2,

    whose unique solution is the only intersection of the two branches in ``y >= 0``
    (it must have ``R0 >= 0``, ``R0 + dR_i >= 0`` and ``R0 >= |xi|``); ``y = sqrt(R0^2 -
    xi^2)``. This is the one candidate of eq 16 that survives the sign check.

    Examples
    --------
    >>> import numpy as np
    >>> from radarloc.geometry import two_hyperbolas
    >>> p = np.array([0.1, 5.0]); s = (0.0, -0.2, 0.2)
    >>> r = [np.hypot(p[0] - x, p[1]) for x in s]
    >>> np.round(two_hyperbolas(r[1] - r[0], r[2] - r[0], sensors=s).best(), 9).tolist()
    [0.1, 5.0]
    """
    x0, x1, x2 = parse_sensors(sensors, 3, "two_hyperbolas", [(0, 1), (0, 2), (1, 2)])
    return _fast.run(
        "two_hyperbolas",
        delta_r1,
        delta_r2,
        (x0, x1, x2),
        lambda: _numpy_path(delta_r1, delta_r2, x0, x1, x2),
        out=out,
    )


def _numpy_path(delta_r1, delta_r2, x0, x1, x2) -> TrilaterationResult:
    d1 = lengths("delta_r1", delta_r1, signed=True)
    d2 = lengths("delta_r2", delta_r2, signed=True)
    d1, d2, x0, x1, x2 = broadcast(delta_r1=d1, delta_r2=d2, sensor0=x0, sensor1=x1, sensor2=x2)
    s1, s2 = x1 - x0, x2 - x0
    det = 4.0 * (s1 * d2 - d1 * s2)
    scale = np.maximum(np.maximum(np.abs(s1), np.abs(s2)), np.maximum(np.abs(d1), np.abs(d2)))
    regular = np.abs(det) > 1e-14 * scale * scale
    sdet = np.where(regular, det, 1.0)
    xi = 2.0 * (d1 * (d2 * d2 - s2 * s2) - d2 * (d1 * d1 - s1 * s1)) / sdet
    r0 = 2.0 * (s2 * (d1 * d1 - s1 * s1) - s1 * (d2 * d2 - s2 * s2)) / sdet
    tol = 1e-12 * np.maximum(scale, np.abs(r0))
    ok = regular & (r0 >= -tol) & (r0 + d1 >= -tol) & (r0 + d2 >= -tol)
    y2 = (r0 - np.abs(xi)) * (r0 + np.abs(xi))
    ok &= y2 >= -1e-12 * np.maximum(r0 * r0, scale * scale)
    y = np.where(ok, np.sqrt(np.maximum(y2, 0.0)), np.nan)
    return make_result([x0 + xi], [y], [ok], "two_hyperbolas")
