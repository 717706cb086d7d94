"""Circle around the central sensor against a conic with foci at the side sensors (private).

Paper Shishanov 2019 eqs 11 and 13 are one expression (errata): with the circle ``(x - x0)^2 + y^2 =
r0^2`` and a conic of semi-axis ``a`` and focal half-distance ``c`` centred at ``m``, both
the hyperbola (``a = dR / 2``) and the ellipse (``a = R_sum / 2``) give, in ``u = x - m``
with ``e = x0 - m``,

.. math:: u^2 - 2 \\beta u + \\gamma = 0, \\quad \\beta = a^2 e / c^2, \\quad
          \\gamma = \\frac{a^2}{c^2} (e^2 - r_0^2 - c^2 + a^2)

whose two roots are the mirror pair ``+-`` of eqs 11/13 when the central sensor is at the
midpoint (``e = 0``).
"""

from __future__ import annotations

import numpy as np


def circle_focal_roots(r0, a, x0, x1, x2):
    """Both abscissae and ordinates of the circle/conic intersection (may be NaN)."""
    m = 0.5 * (x1 + x2)
    c = 0.5 * np.abs(x2 - x1)
    e = x0 - m
    k = (a * (1.0 / c)) ** 2  # a reciprocal (loop-invariant): one division fewer an element
    beta = k * e
    gamma = k * (e * e - r0 * r0 - c * c + a * a)
    disc = beta * beta - gamma
    scale = np.maximum(np.maximum(np.abs(r0), c), np.abs(a))
    real = disc >= -1e-12 * scale * scale
    sq = np.sqrt(np.maximum(disc, 0.0))
    # Citardauq: the larger root directly, the smaller one from the product of roots.
    big = beta + np.where(beta >= 0, sq, -sq)
    small = np.divide(gamma, big, out=np.zeros_like(big * 1.0), where=big != 0)
    u_hi = np.where(big >= small, big, small)
    u_lo = np.where(big >= small, small, big)
    out = []
    for u in (u_hi, u_lo):
        x = m + u
        dx = np.abs(x - x0)
        y2 = (r0 - dx) * (r0 + dx)
        ok = real & (y2 >= -1e-12 * scale * scale)
        y = np.where(ok, np.sqrt(np.maximum(y2, 0.0)), np.nan)
        out.append((x, y, ok, u))
    return out, scale
