"""Compiled one-pass kernels for the closed forms of Shishanov 2019 (private).

Each kernel runs its numpy path's arithmetic in the same order, element by element, and
writes planar outputs (each coordinate of each candidate slot contiguous, see
:func:`planar_points`) so that LLVM vectorises the loop: the same bits as numpy (IEEE
division and square root are correctly rounded in SIMD lanes too), at memory speed. A
kernel returns the number of invalid inputs (not finite, or negative where a length must
be >= 0); the caller then takes the numpy path, which raises the error naming them.
"""

from __future__ import annotations

import numpy as np

from .. import _accel
from ..errors import ValidationError
from ..results import TrilaterationResult

__all__ = ["planar_points", "run"]


def planar_points(n: int, k: int = 1) -> np.ndarray:
    """Return an uninitialised float64 ``(n, k, 2)`` points array, each coordinate contiguous.

    A view of a ``(k, 2, n)`` buffer: the layout the compiled kernels write at memory speed
    (pass it as ``out=``). Indexing and arithmetic work as on any ``(n, k, 2)`` array.

    >>> planar_points(3, 2).shape
    (3, 2, 2)
    """
    return np.empty((int(k), 2, int(n))).transpose(2, 0, 1)


@_accel.kernel
def _max0(v):  # pragma: no cover - numba
    """Return ``np.maximum(v, 0.0)`` exactly.

    NaN stays NaN and -0.0 becomes +0.0 (Python's ``max`` keeps -0.0, whose square root is
    -0.0: a bit apart from numpy, found by the property test).
    """
    return v if (v > 0.0 or v != v) else 0.0


@_accel.kernel
def _focal(r0, a, x0, x1, x2):  # pragma: no cover - numba
    """circle_focal_roots for one element: (x_hi, y_hi, ok_hi, u_hi, ..._lo, scale)."""
    m = 0.5 * (x1 + x2)
    c = 0.5 * abs(x2 - x1)
    e = x0 - m
    k = (a * (1.0 / c)) ** 2  # a reciprocal (loop-invariant): one division fewer an element
    beta = k * e
    gamma = k * (e * e - r0 * r0 - c * c + a * a)
    disc = beta * beta - gamma
    scale = max(max(abs(r0), c), abs(a))
    real = disc >= -1e-12 * scale * scale
    sq = np.sqrt(_max0(disc))
    big = beta + (sq if beta >= 0 else -sq)
    small = gamma / big if big != 0 else 0.0
    u_hi = big if big >= small else small
    u_lo = small if big >= small else big
    x_hi = m + u_hi
    dx = abs(x_hi - x0)
    y2 = (r0 - dx) * (r0 + dx)
    ok_hi = real & (y2 >= -1e-12 * scale * scale)
    y_hi = np.sqrt(_max0(y2)) if ok_hi else np.nan
    x_lo = m + u_lo
    dx = abs(x_lo - x0)
    y2 = (r0 - dx) * (r0 + dx)
    ok_lo = real & (y2 >= -1e-12 * scale * scale)
    y_lo = np.sqrt(_max0(y2)) if ok_lo else np.nan
    return x_hi, y_hi, ok_hi, u_hi, x_lo, y_lo, ok_lo, u_lo, scale


@_accel.kernel
def _sign(v):  # pragma: no cover - numba
    return 1.0 if v > 0 else (-1.0 if v < 0 else 0.0)


@_accel.kernel
def _store(pts, valid, i, slot, x, y, ok):  # pragma: no cover - numba
    """make_result's rule: valid where ``ok`` and both coordinates finite, else NaN."""
    good = ok & (abs(x) < np.inf) & (abs(y) < np.inf)
    pts[slot, 0, i] = x if good else np.nan
    pts[slot, 1, i] = y if good else np.nan
    valid[slot, i] = good


@_accel.kernel
def _two_circles(r1, r2, x1, x2, check_sign, pts, valid):  # pragma: no cover - numba
    """Run two_circles (Shishanov 2019 eq 4) in one pass.

    Interleaved ``(x, y)`` stores were not vectorised and ran at a third of the planar
    layout's speed.
    """
    d = x2 - x1
    den = 2.0 * d
    mid = 0.5 * (x1 + x2)
    ad = abs(d)
    bad = 0
    for i in range(r1.shape[0]):
        a = r1[i]
        b = r2[i]
        bad += np.int64(not ((a >= 0.0) & (b >= 0.0) & (a < np.inf) & (b < np.inf)))
        x = ((a - b) * (a + b)) / den + mid
        dx = x - x1
        q = (a - dx) * (a + dx)
        s = max(max(a, b), ad)
        y = np.sqrt(q if q > 0.0 else 0.0)
        _store(pts, valid, i, 0, x, y, q >= -(1e-12 * s * s))
    return bad


@_accel.kernel
def _circle_hyperbola(r0, dr, x0, x1, x2, check_sign, pts, valid):  # pragma: no cover
    bad = 0
    side = _sign(x2 - x1)
    width = abs(x2 - x1) * (1 + 1e-12)
    for i in range(r0.shape[0]):
        r = r0[i]
        d = dr[i]
        bad += np.int64(not ((r >= 0.0) & (abs(r) < np.inf) & (abs(d) < np.inf)))
        x_hi, y_hi, ok_hi, u_hi, x_lo, y_lo, ok_lo, u_lo, scale = _focal(r, 0.5 * d, x0, x1, x2)
        if check_sign:
            sd = _sign(d)
            ok_hi = ok_hi & ((d == 0) | (side * u_hi * sd >= -1e-12 * scale))
            ok_lo = ok_lo & ((d != 0) & (side * u_lo * sd >= -1e-12 * scale))
        else:
            ok_lo = ok_lo & (d != 0)
        inside = abs(d) <= width
        _store(pts, valid, i, 0, x_hi, y_hi, ok_hi & inside)
        _store(pts, valid, i, 1, x_lo, y_lo, ok_lo & inside)
    return bad


@_accel.kernel
def _circle_ellipse(r0, rs, x0, x1, x2, check_sign, pts, valid):  # pragma: no cover
    bad = 0
    width = abs(x2 - x1) * (1 - 1e-12)
    for i in range(r0.shape[0]):
        r = r0[i]
        s = rs[i]
        bad += np.int64(not ((r >= 0.0) & (s >= 0.0) & (abs(r) < np.inf) & (abs(s) < np.inf)))
        x_hi, y_hi, ok_hi, u_hi, x_lo, y_lo, ok_lo, u_lo, scale = _focal(r, 0.5 * s, x0, x1, x2)
        feasible = s >= width
        dup = abs(u_hi - u_lo) <= 1e-12 * scale
        _store(pts, valid, i, 0, x_hi, y_hi, ok_hi & feasible)
        _store(pts, valid, i, 1, x_lo, y_lo, ok_lo & feasible & (not dup))
    return bad


@_accel.kernel
def _two_hyperbolas(d1s, d2s, x0, x1, x2, check_sign, pts, valid):  # pragma: no cover
    bad = 0
    s1 = x1 - x0
    s2 = x2 - x0
    for i in range(d1s.shape[0]):
        d1 = d1s[i]
        d2 = d2s[i]
        bad += np.int64(not ((abs(d1) < np.inf) & (abs(d2) < np.inf)))
        det = 4.0 * (s1 * d2 - d1 * s2)
        scale = max(max(abs(s1), abs(s2)), max(abs(d1), abs(d2)))
        regular = abs(det) > 1e-14 * scale * scale
        sdet = det if regular else 1.0
        xi = 2.0 * (d1 * (d2 * d2 - s2 * s2) - d2 * (d1 * d1 - s1 * s1)) / sdet
        r0 = 2.0 * (s2 * (d1 * d1 - s1 * s1) - s1 * (d2 * d2 - s2 * s2)) / sdet
        tol = 1e-12 * max(scale, abs(r0))
        ok = regular & (r0 >= -tol) & (r0 + d1 >= -tol) & (r0 + d2 >= -tol)
        y2 = (r0 - abs(xi)) * (r0 + abs(xi))
        ok = ok & (y2 >= -1e-12 * max(r0 * r0, scale * scale))
        y = np.sqrt(_max0(y2)) if ok else np.nan
        _store(pts, valid, i, 0, x0 + xi, y, ok)
    return bad


#: Method -> (kernel's name in this module, candidate slots). By name: the module's globals
#: become the compiled dispatchers when the kernels activate (``_accel.kernel``).
_KERNELS = {
    "two_circles": ("_two_circles", 1),
    "circle_hyperbola": ("_circle_hyperbola", 2),
    "circle_ellipse": ("_circle_ellipse", 2),
    "two_hyperbolas": ("_two_hyperbolas", 1),
}


def check_out(out: object, n: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Validate an ``out=(points, valid)`` pair for ``n`` elements and ``k`` slots."""
    try:
        pts, valid = out  # type: ignore[misc]
    except (TypeError, ValueError):
        raise ValidationError("out must be a (points, valid) pair of arrays") from None
    for name, a, shape, dtype in (
        ("points", pts, (n, k, 2), np.float64),
        ("valid", valid, (n, k), np.bool_),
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


def run(
    method: str,
    a: object,
    b: object,
    sensors: tuple,
    numpy_path,
    *,
    out: object = None,
    check_sign: bool = True,
) -> TrilaterationResult:
    """Run ``method``'s kernel where it applies, else its numpy path.

    The kernel needs 1-D float64 inputs of equal length and scalar sensors; ``out`` (any
    layout; planar streams fastest) is written either way.
    """
    slots = 1 if method in ("two_circles", "two_hyperbolas") else 2
    name, k = _KERNELS.get(method, (None, slots))
    av, bv = np.asarray(a), np.asarray(b)
    one_d = av.ndim == 1 and av.shape == bv.shape
    if out is not None:
        if not one_d:
            raise ValidationError(f"out= needs 1-D inputs of equal length for {method}")
        pts, valid = check_out(out, av.shape[0], k)
    fast = (
        name is not None
        and _accel.available()
        and one_d
        and av.dtype == np.float64
        and bv.dtype == np.float64
        and all(np.ndim(s) == 0 for s in sensors)
    )
    if fast:
        if out is None:
            pts, valid = planar_points(av.shape[0], k), np.empty((k, av.shape[0]), bool).T
        xs = [float(s) for s in sensors]
        if globals()[name](av, bv, *xs, bool(check_sign), pts.transpose(1, 2, 0), valid.T) == 0:
            if out is None:
                pts.setflags(write=False)
                valid.setflags(write=False)
            return TrilaterationResult(points=pts, valid=valid, method=method)
    res = numpy_path()
    if out is None:
        return res
    pts[...] = res.points
    valid[...] = res.valid
    return TrilaterationResult(points=pts, valid=valid, method=method)
