"""General intersection of two conics in the plane (Shishanov 2019 eqs 5-8, made robust)."""

from __future__ import annotations

import numpy as np

from .._validation import quiet_fp
from ..errors import ValidationError
from ..results import IntersectionResult, IntersectStatus
from ._poly import polymul, polyroots, polysub, polyval
from .conics import Conic, _circle_coefficients, _focal_coefficients

__all__ = ["intersect"]

# A rotation of the working frame away from the line of centres. Any angle that is not a
# multiple of pi/4 works: it keeps mirror-symmetric intersection pairs at distinct ordinates.
_GENERIC_ANGLE = 0.5 * (np.sqrt(5.0) - 1.0)
_ACCEPT = 1e-9  # residual tolerance, in units of the problem's length scale
_MERGE = 1e-7  # two candidates closer than this (scaled) are one (tangent) point


def _to_frame(points: np.ndarray, origin: np.ndarray, rot: np.ndarray, scale: np.ndarray):
    # rot: (..., 2, 2) with columns the frame axes; P' = rot^T (P - o) / s
    return np.einsum("...ji,...j->...i", rot, points - origin) / scale[..., None]


def _frame_conic(conic: Conic, origin, rot, scale):
    a1 = _to_frame(conic.anchor1, origin, rot, scale)
    a2 = _to_frame(conic.anchor2, origin, rot, scale)
    level = conic.level / scale
    if conic.weights[1] == 0.0:
        coef = _circle_coefficients(a1, level)
    else:
        coef = _focal_coefficients(a1, a2, level)
    return a1, a2, level, coef


def _residual_and_grad(p, a1, a2, level, weights):
    c1, c2 = weights
    d1 = p - a1[..., None, :]
    n1 = np.linalg.norm(d1, axis=-1)
    res = c1 * n1 - level[..., None]
    grad = c1 * d1 / np.where(n1 > 0, n1, 1.0)[..., None]
    if c2 != 0.0:
        d2 = p - a2[..., None, :]
        n2 = np.linalg.norm(d2, axis=-1)
        res = res + c2 * n2
        grad = grad + c2 * d2 / np.where(n2 > 0, n2, 1.0)[..., None]
    return res, grad


def _conic_value(coef, x, y):
    A, B, C, D, E, F = (coef[..., i, None] for i in range(6))
    return A * x * x + B * x * y + C * y * y + D * x + E * y + F


@quiet_fp
def intersect(a: Conic, b: Conic) -> IntersectionResult:
    """Intersect two conics (circles, ellipses, hyperbola branches) anywhere in the plane.

    Parameters
    ----------
    a, b : Conic
        `Circle`, `Ellipse` or `Hyperbola`, with broadcastable batch shapes. Foci and
        centres may be anywhere, not only on one line.

    Returns
    -------
    IntersectionResult
        ``points`` (..., 4, 2) in metres (NaN where not valid), ``valid`` (..., 4) and a
        per-element ``status``: ``OK``, ``TANGENT`` (touching curves: the touching point is
        returned once, as valid), ``NO_INTERSECTION`` (apart, nested or near-miss),
        ``COINCIDENT`` (same curve, infinitely many points: no point returned) or
        ``EMPTY_CONIC`` (an ellipse sum below its focal distance, a hyperbola difference
        above it).

    Raises
    ------
    ValidationError
        If ``a`` or ``b`` is not a `Conic` or their batch shapes do not broadcast.

    Notes
    -----
    Each conic is written as ``A x^2 + B xy + C y^2 + D x + E y + F = 0`` (Shishanov 2019 eq 5).
    Paper
    Shishanov 2019 eliminates ``x^2`` and substitutes (eqs 6-8), which divides by zero whenever
    ``C_2 + y C_4`` vanishes. Here both conics are read as quadratics in ``x`` with
    coefficients ``a_i``, ``b_i(y)``, ``c_i(y)``, and their Sylvester resultant

    .. math:: R(y) = (a_1 c_2 - a_2 c_1)^2 - (a_1 b_2 - a_2 b_1)(b_1 c_2 - b_2 c_1)

    is the quartic of eq 8 without the division. It is formed in a translated, scaled
    frame rotated by a generic angle from the line of centres (so that no two intersection
    points share an ordinate and neither conic is degenerate in ``x``), solved by batched
    companion-matrix eigenvalues, and every root is then polished by Newton's method on the
    *unsquared* distance equations and accepted only if both residuals are below
    ``1e-9`` times the problem's length scale. Squaring introduces spurious points (the
    other hyperbola branch); the residual test rejects them, so a returned point is always
    a true intersection.

    Examples
    --------
    >>> import numpy as np
    >>> from radarloc.geometry import Circle, intersect
    >>> res = intersect(Circle([0, 0], 5.0), Circle([6, 0], 5.0))
    >>> np.round(res.points[res.valid], 9).tolist()
    [[3.0, -4.0], [3.0, 4.0]]
    """
    for name, c in (("a", a), ("b", b)):
        if not isinstance(c, Conic):
            raise ValidationError(f"{name} must be a Circle, Ellipse or Hyperbola, got {c!r}")
    try:
        shape = np.broadcast_shapes(a.batch_shape, b.batch_shape)
    except ValueError as exc:
        raise ValidationError(
            f"batch shapes of a {a.batch_shape} and b {b.batch_shape} do not broadcast"
        ) from exc

    origin, rot, scale = _frame(a, b, shape)
    fa = _frame_conic(a, origin, rot, scale)
    fb = _frame_conic(b, origin, rot, scale)
    pa, pb = fa[3], fb[3]
    na = np.linalg.norm(pa, axis=-1, keepdims=True)
    nb = np.linalg.norm(pb, axis=-1, keepdims=True)
    null = (na[..., 0] < 1e-300) | (nb[..., 0] < 1e-300)  # a conic with no equation left
    pa = np.divide(pa, na, out=np.zeros_like(pa), where=na >= 1e-300)
    pb = np.divide(pb, nb, out=np.zeros_like(pb), where=nb >= 1e-300)

    # Quadratics in x: a_i x^2 + (B_i y + D_i) x + (C_i y^2 + E_i y + F_i).
    a1, a2 = pa[..., 0:1], pb[..., 0:1]
    b1, b2 = pa[..., [1, 3]], pb[..., [1, 3]]
    c1, c2 = pa[..., [2, 4, 5]], pb[..., [2, 4, 5]]
    p = polysub(a1 * c2, a2 * c1)  # degree 2
    q = polysub(a1 * b2, a2 * b1)  # degree 1
    r = polysub(polymul(b1, c2), polymul(b2, c1))  # degree 3
    res_poly = polysub(polymul(p, p), polymul(q, r))  # degree 4 (Shishanov 2019 eq 8)

    coincident = (np.abs(pa - pb).max(-1) < 1e-12) | (np.abs(pa + pb).max(-1) < 1e-12)
    identically_zero = np.abs(res_poly).max(-1) < 1e-13
    empty = np.broadcast_to(a.is_empty(), shape) | np.broadcast_to(b.is_empty(), shape) | null

    yr = polyroots(res_poly)  # (..., 4) complex
    y0 = yr.real
    ok = np.isfinite(y0) & (np.abs(yr.imag) <= 1e-5 * (1.0 + np.abs(y0)))
    y0 = np.where(ok, y0, 0.0)

    x0 = _abscissae(p, q, a1, b1, c1, pa, pb, y0)
    cand = np.stack([x0, y0], axis=-1)  # (..., 4, 2)

    start = cand.copy()
    cand = _polish(cand, fa, fb, a.weights, b.weights)
    moved = np.linalg.norm(cand - start, axis=-1) > 1e-3
    cand = np.where(moved[..., None], start, cand)
    ra, _ = _residual_and_grad(cand, fa[0], fa[1], fa[2], a.weights)
    rb, _ = _residual_and_grad(cand, fb[0], fb[1], fb[2], b.weights)
    valid = ok & (np.abs(ra) <= _ACCEPT) & (np.abs(rb) <= _ACCEPT)
    valid &= ~(coincident | identically_zero | empty)[..., None]

    # Merge duplicates (double roots at tangency).
    merged = np.zeros(shape, dtype=bool)
    for i in range(1, 4):
        for j in range(i):
            dup = valid[..., i] & valid[..., j]
            dup &= np.linalg.norm(cand[..., i, :] - cand[..., j, :], axis=-1) < _MERGE
            valid[..., i] &= ~dup
            merged |= dup

    _, ga = _residual_and_grad(cand, fa[0], fa[1], fa[2], a.weights)
    _, gb = _residual_and_grad(cand, fb[0], fb[1], fb[2], b.weights)
    cross = np.abs(ga[..., 0] * gb[..., 1] - ga[..., 1] * gb[..., 0])
    tangent = merged & np.any(valid & (cross < 1e-4), axis=-1)

    # A merged pair is a tangency only where the curves are parallel there (a hyperbola with
    # zero difference is a double line: its double roots are transversal crossings).
    # Back to the user's frame.
    world = origin[..., None, :] + scale[..., None, None] * np.einsum(
        "...ij,...kj->...ki", rot, cand
    )
    world = np.where(valid[..., None], world, np.nan)
    # Valid first, sorted by x then y.
    key = np.where(valid, 0.0, 1.0)
    # Sort keys rounded to 1e-9 of the scale, so rounding noise cannot swap equal abscissae.
    kx = np.round(np.nan_to_num(world[..., 0]) / scale[..., None], 9)
    ky = np.round(np.nan_to_num(world[..., 1]) / scale[..., None], 9)
    order = np.lexsort((ky, kx, key), axis=-1)
    world = np.take_along_axis(world, order[..., None], axis=-2)
    valid = np.take_along_axis(valid, order, axis=-1)

    status = np.full(shape, IntersectStatus.OK, dtype=np.int8)
    status[tangent] = IntersectStatus.TANGENT
    status[~valid.any(axis=-1)] = IntersectStatus.NO_INTERSECTION
    status[coincident | identically_zero] = IntersectStatus.COINCIDENT
    status[empty] = IntersectStatus.EMPTY_CONIC
    world.setflags(write=False)
    valid.setflags(write=False)
    status.setflags(write=False)
    return IntersectionResult(points=world, valid=valid, status=status)


def _frame(a: Conic, b: Conic, shape: tuple) -> tuple:
    """``(origin, rot, scale)`` of the common frame the two conics are solved in.

    Centred between them, scaled to their extent, and turned to the line of centres (else
    either conic's focal axis) plus a generic angle, so that no root lies on a degenerate
    direction.
    """
    ca, cb = a.center, b.center
    ca, cb = np.broadcast_to(ca, shape + (2,)), np.broadcast_to(cb, shape + (2,))
    origin = 0.5 * (ca + cb)
    pts_all = np.stack(
        [np.broadcast_to(x, shape + (2,)) for x in (a.anchor1, a.anchor2, b.anchor1, b.anchor2)],
        axis=-2,
    )
    spread = np.max(np.linalg.norm(pts_all - origin[..., None, :], axis=-1), axis=-1)
    levels = np.maximum(
        np.abs(np.broadcast_to(a.level, shape)), np.abs(np.broadcast_to(b.level, shape))
    )
    scale = np.maximum(spread, levels)
    scale = np.where(scale > 0, scale, 1.0)

    # Frame angle: line of centres, else the focal axis of either conic, else 0.
    axis = cb - ca
    for alt in (a.anchor2 - a.anchor1, b.anchor2 - b.anchor1):
        small = np.linalg.norm(axis, axis=-1) <= 1e-12 * scale
        axis = np.where(small[..., None], np.broadcast_to(alt, shape + (2,)), axis)
    theta = np.arctan2(axis[..., 1], axis[..., 0]) + _GENERIC_ANGLE
    cos, sin = np.cos(theta), np.sin(theta)
    rot = np.stack([np.stack([cos, -sin], -1), np.stack([sin, cos], -1)], -2)

    return origin, rot, scale


def _abscissae(p, q, a1, b1, c1, pa, pb, y0) -> np.ndarray:
    """Each root ordinate's abscissa: the common root of both conics' quadratics in ``x``.

    From the linear elimination ``-p(y) / q(y)``, or from either root of conic a's own
    quadratic, whichever leaves the smaller algebraic residual on both.
    """
    pv, qv = polyval(p[..., None, :], y0), polyval(q[..., None, :], y0)
    x_lin = np.divide(-pv, qv, out=np.zeros_like(pv), where=np.abs(qv) > 1e-14)
    bb = polyval(b1[..., None, :], y0)
    cc = polyval(c1[..., None, :], y0)
    aa = np.broadcast_to(a1, bb.shape)
    disc = np.sqrt(np.maximum(bb * bb - 4 * aa * cc, 0.0))
    den = np.where(np.abs(aa) > 1e-14, 2 * aa, 1.0)
    xs = np.stack([x_lin, (-bb + disc) / den, (-bb - disc) / den], axis=-1)
    alg = np.abs(_conic_value(pa[..., None, :], xs, y0[..., None])) + np.abs(
        _conic_value(pb[..., None, :], xs, y0[..., None])
    )
    alg = np.where(np.isfinite(alg), alg, np.inf)
    x0 = np.take_along_axis(xs, np.argmin(alg, axis=-1)[..., None], axis=-1)[..., 0]
    return x0


def _polish(cand, fa, fb, wa, wb) -> np.ndarray:
    """Newton polish of candidate points on the unsquared equations (damped Gauss-Newton).

    Eight steps of the 2 x 2 closed form; near-singular (tangent) points take a gradient
    step on ``|ra|^2 + |rb|^2`` instead.
    """
    for _ in range(8):
        ra, ga = _residual_and_grad(cand, fa[0], fa[1], fa[2], wa)
        rb, gb = _residual_and_grad(cand, fb[0], fb[1], fb[2], wb)
        j00, j01, j10, j11 = ga[..., 0], ga[..., 1], gb[..., 0], gb[..., 1]
        det = j00 * j11 - j01 * j10
        good = np.abs(det) > 1e-10
        sdet = np.where(good, det, 1.0)
        dx = np.where(good, -(j11 * ra - j01 * rb) / sdet, 0.0)
        dy = np.where(good, -(-j10 * ra + j00 * rb) / sdet, 0.0)
        # Near-singular (tangent) points: a gradient step on |ra|^2 + |rb|^2 instead.
        gx = ra * j00 + rb * j10
        gy = ra * j01 + rb * j11
        gn = gx * gx + gy * gy
        t = np.divide(ra * ra + rb * rb, 2 * gn, out=np.zeros_like(gn), where=gn > 1e-300)
        dx = np.where(good, dx, -t * gx)
        dy = np.where(good, dy, -t * gy)
        step = np.stack([dx, dy], axis=-1)
        step = np.where(np.isfinite(step), step, 0.0)
        cand = cand + step
    return cand
