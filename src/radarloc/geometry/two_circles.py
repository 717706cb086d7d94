"""'Two circles': two monostatic ranges from two transceivers (paper 000 eq 4)."""

from __future__ import annotations

import numpy as np

from .. import _accel
from .._validation import broadcast_shape, quiet_fp
from ..errors import ValidationError
from ..results import TrilaterationResult
from ._baseline import lengths, make_result, parse_sensors, sqrt_or_nan
from ._fast import planar_points

__all__ = ["two_circles"]


def _kernel(r1, r2, x1, x2, px, py, valid):  # pragma: no cover - compiled by numba
    """Run the numpy path's arithmetic, in its order, in one pass over 1-D ranges.

    ``px``, ``py`` and ``valid`` (n,) are written; returns the number of invalid inputs
    (negative or not finite), after which the caller takes the numpy path, which raises the
    error naming them. Branch-free with separate (planar) x and y outputs, so that LLVM
    vectorises it (division and square root are correctly rounded in SIMD lanes too: the
    same bits as numpy) and it streams at memory speed; interleaved ``(x, y)`` stores were
    not vectorised and ran at a third of that.
    """
    d = x2 - x1
    den = 2.0 * d
    mid = 0.5 * (x1 + x2)
    ad = abs(d)
    inf = np.inf
    bad = 0
    for i in range(r1.shape[0]):
        a = r1[i]
        b = r2[i]
        bad += np.int64(not ((a >= 0.0) & (b >= 0.0) & (a < inf) & (b < inf)))
        x = ((a - b) * (a + b)) / den + mid
        dx = x - x1
        q = (a - dx) * (a + dx)
        s = max(max(a, b), ad)
        y = np.sqrt(q if q > 0.0 else 0.0)
        ok = (q >= -(1e-12 * s * s)) & (abs(x) < inf) & (y < inf)
        px[i] = x if ok else np.nan
        py[i] = y if ok else np.nan
        valid[i] = ok
    return bad


_compiled = _accel.njit(_kernel)


def _check_out(out: object, n: int) -> tuple[np.ndarray, np.ndarray]:
    try:
        pts, valid = out  # type: ignore[misc]
    except (TypeError, ValueError):
        raise ValidationError("out must be a (points, valid) pair of arrays") from None
    for name, a, shape, dtype in (
        ("points", pts, (n, 1, 2), np.float64),
        ("valid", valid, (n, 1), np.bool_),
    ):
        if not (
            isinstance(a, np.ndarray)
            and a.shape == shape
            and a.dtype == dtype
            and a.flags.writeable
        ):
            got = f"{a.dtype} {a.shape}" if isinstance(a, np.ndarray) else type(a).__name__
            raise ValidationError(
                f"out {name} must be a writeable {np.dtype(dtype)} array of shape {shape}, "
                f"got {got}"
            )
    return pts, valid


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
        floor (shared/NOTES.md: fresh outputs halve the rate). Points in the planar layout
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
    difference away (000 eq 4 in a general frame; this form is ~40x more accurate than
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
    a, b = np.asarray(r1), np.asarray(r2)
    fast = (
        _compiled is not None
        and _accel.available()
        and a.ndim == 1
        and a.shape == b.shape
        and a.dtype == np.float64
        and b.dtype == np.float64
        and x1.ndim == 0
        and x2.ndim == 0
    )
    if out is not None:
        if a.ndim != 1 or a.shape != b.shape:
            raise ValidationError("out= needs 1-D r1 and r2 of equal length")
        pts, valid = _check_out(out, a.shape[0])
    elif fast:
        pts, valid = planar_points(a.shape[0]), np.empty((a.shape[0], 1), bool)
    if fast and _compiled(a, b, float(x1), float(x2), pts[:, 0, 0], pts[:, 0, 1], valid[:, 0]) == 0:
        return _result(pts, valid, out)
    res = _numpy_path(r1, r2, x1, x2)
    if out is None:
        return res
    pts[...] = res.points
    valid[...] = res.valid
    return _result(pts, valid, out)


def _result(pts: np.ndarray, valid: np.ndarray, out: object) -> TrilaterationResult:
    if out is None:  # fresh arrays: freeze them as make_result does
        pts.setflags(write=False)
        valid.setflags(write=False)
    return TrilaterationResult(points=pts, valid=valid, method="two_circles")


def _numpy_path(r1, r2, x1, x2) -> TrilaterationResult:
    r1 = lengths("r1", r1)
    r2 = lengths("r2", r2)
    broadcast_shape(r1=r1, r2=r2, sensor1=x1, sensor2=x2)
    d = x2 - x1  # sensors are usually scalars: keep them small, let numpy broadcast
    x = r1 - r2
    x *= r1 + r2
    x /= 2.0 * d
    x += 0.5 * (x1 + x2)  # 000 eq 4
    dx = x - x1
    q = r1 - dx
    q *= r1 + dx
    scale = np.maximum(np.maximum(r1, r2), np.abs(d))
    y, ok = sqrt_or_nan(q, 1e-12 * scale * scale)
    return make_result([x], [y], [ok], "two_circles")
