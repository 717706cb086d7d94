"""Compiled start grid of the multipath fit: gains of every grid point and the best maxima.

The kernel of :func:`radarloc.multipath.grid.grid_init`; its numpy twin is
:func:`radarloc.multipath.grid.grid_numpy` (tested equal, ``tests/test_accel.py``).
"""

from __future__ import annotations

import numpy as np

from .. import _accel

__all__: list[str] = []


@_accel.kernel
def _grid_row(p0r, p0i, p1r, p1i, p2r, p2i, q0, q1, q2, ginv, row):  # pragma: no cover
    """``row[a] = p^H G^-1 p`` with ``p_i = (p_ir + j p_ii)[a]`` (one ``b`` of the grid).

    Real arithmetic, ``Re(conj(p) (g q)) = p.re x.re + p.im x.im``; its own function on
    contiguous slices, so that the loop vectorises without aliasing doubts (indexing one
    window at three offsets does not). ``q_i = |p_i|^2`` (the window's powers, formed
    once for all ``b``); the off-diagonal weights carry the factor 2 (exact: a power of
    two), so the sum is the numpy path's, term by term.
    """
    g00, g11, g22 = ginv[0, 0].real, ginv[1, 1].real, ginv[2, 2].real
    g01r, g01i = 2.0 * ginv[0, 1].real, 2.0 * ginv[0, 1].imag
    g02r, g02i = 2.0 * ginv[0, 2].real, 2.0 * ginv[0, 2].imag
    g12r, g12i = 2.0 * ginv[1, 2].real, 2.0 * ginv[1, 2].imag
    for a in range(row.shape[0]):
        a0r, a0i, a1r, a1i, a2r, a2i = p0r[a], p0i[a], p1r[a], p1i[a], p2r[a], p2i[a]
        g = g00 * q0[a]
        g += a0r * (g01r * a1r - g01i * a1i) + a0i * (g01r * a1i + g01i * a1r)
        g += a0r * (g02r * a2r - g02i * a2i) + a0i * (g02r * a2i + g02i * a2r)
        g += g11 * q1[a]
        g += a1r * (g12r * a2r - g12i * a2i) + a1i * (g12r * a2i + g12i * a2r)
        g += g22 * q2[a]
        row[a] = g


@_accel.kernel
def _grid_compiled(win, off, ginv, gain, n_start, best_i, best_j):  # pragma: no cover
    """The numpy path's gains, then its ``n_start`` best 8-neighbour local maxima.

    ``win`` (2, A + bmax + 1) is the planar spectrum window from the first grid point
    (``p_i`` of point ``(a, b)`` is bin ``a + off[b, i]`` of it); ``gain`` is filled
    transposed, (B, A): for each ``b`` the loop over ``a`` reads contiguous bins and
    vectorises. Returns how many maxima were found; ``best_i``, ``best_j`` hold them, best
    first (ties in the numpy path's row-major order). A point is tested for being a local
    maximum only when it would enter the list; once the list is full, a row none of whose
    points reaches its last value is passed over after a count (which vectorises).
    """
    nb, na = gain.shape
    wr, wi = win[0], win[1]
    pw = np.empty(wr.shape[0])
    for k in range(wr.shape[0]):
        pw[k] = wr[k] * wr[k] + wi[k] * wi[k]
    for b in range(nb):
        o0, o1, o2 = off[b, 0], off[b, 1], off[b, 2]
        _grid_row(
            wr[o0 : o0 + na], wi[o0 : o0 + na], wr[o1 : o1 + na], wi[o1 : o1 + na],
            wr[o2 : o2 + na], wi[o2 : o2 + na], pw[o0 : o0 + na], pw[o1 : o1 + na],
            pw[o2 : o2 + na], ginv[b], gain[b],
        )
    found = 0
    vals = np.full(n_start, -np.inf)
    for b in range(nb):  # memory order; ties ranked in (a, b) order as the numpy path's
        if found == n_start:  # would any point of the row enter the list?
            thr = vals[n_start - 1]
            hits = 0
            for a in range(na):
                hits += gain[b, a] >= thr
            if hits == 0:
                continue
        for a in range(na):
            g = gain[b, a]
            if found == n_start:
                last = n_start - 1
                if not g >= vals[last]:
                    continue
                later = best_i[last] < a or (best_i[last] == a and best_j[last] < b)
                if g == vals[last] and later:
                    continue
            ok = True
            for db in range(-1, 2):
                j = b + db
                if j < 0 or j >= nb:
                    continue
                for da in range(-1, 2):
                    i = a + da
                    if (da != 0 or db != 0) and 0 <= i < na and not g >= gain[j, i]:
                        ok = False
            if not ok:
                continue
            q = min(found, n_start - 1)  # insertion position from the end
            while q > 0 and (
                vals[q - 1] < g
                or (
                    vals[q - 1] == g
                    and (best_i[q - 1] > a or (best_i[q - 1] == a and best_j[q - 1] > b))
                )
            ):
                if q < n_start:
                    vals[q] = vals[q - 1]
                    best_i[q] = best_i[q - 1]
                    best_j[q] = best_j[q - 1]
                q -= 1
            vals[q] = g
            best_i[q] = a
            best_j[q] = b
            found = min(found + 1, n_start)
    return found
