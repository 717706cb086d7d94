"""Compiled box sums of the 2-D CA-CFAR and the 3 x 3 peak test of a range-Doppler map.

The kernels of :func:`radarloc.spectral.cfar_2d` (cell averaging) and
:func:`radarloc.spectral.peaks_2d`; their numpy paths are those functions' own (tested
equal, ``tests/test_accel.py``). A frame's map is small, so numpy's cost is its many
passes and calls: here each box sum is one pass of running sums each way, and the peak
test one pass over the map.
"""

from __future__ import annotations

import numpy as np

from .. import _accel

__all__: list[str] = []


@_accel.kernel
def _edge(i, n, wrap):  # pragma: no cover
    """Index ``i`` of an axis of ``n`` cells: periodic, or mirrored without the edge cell."""
    if wrap:
        return i % n
    if i < 0:
        return -i
    if i >= n:
        return 2 * (n - 1) - i
    return i


@_accel.kernel
def _column_box(p, h, wrap):  # pragma: no cover
    """``sum_{|i| <= h} p[d + i, r]`` (edges as :func:`_edge`): a running sum down the rows.

    Each row is the last one's plus the row entering less the row leaving, all ``r`` at
    once (vectorised).
    """
    d_n, r_n = p.shape
    out = np.zeros((d_n, r_n))
    for i in range(2 * h + 1):
        src = p[_edge(i - h, d_n, wrap)]
        for r in range(r_n):
            out[0, r] += src[r]
    for d in range(1, d_n):
        enter, leave = p[_edge(d + h, d_n, wrap)], p[_edge(d - h - 1, d_n, wrap)]
        for r in range(r_n):
            out[d, r] = out[d - 1, r] + enter[r] - leave[r]
    return out


@_accel.kernel
def _row_box(col, h, wrap, out):  # pragma: no cover
    """``out[d, r] = sum_{|j| <= h} col[d, r + j]``: a running sum along each row."""
    d_n, r_n = col.shape
    for d in range(d_n):
        s = 0.0
        for j in range(-h, h + 1):
            s += col[d, _edge(j, r_n, wrap)]
        out[d, 0] = s
        for r in range(1, r_n):
            s += col[d, _edge(r + h, r_n, wrap)] - col[d, _edge(r - h - 1, r_n, wrap)]
            out[d, r] = s


@_accel.kernel
def _training_sums(p, o0, o1, g0, g1, wrap0, wrap1):  # pragma: no cover
    """Sum of ``p`` (D, R) over the ``(2 o0 + 1) x (2 o1 + 1)`` box less the guard box.

    Each box as running sums along the Doppler axis, then along range (``2 h + 1 <= n``
    each; rounding as the numpy path's ``uniform_filter``, which sums the same way).
    """
    d_n, r_n = p.shape
    outer = np.empty((d_n, r_n))
    guard = np.empty((d_n, r_n))
    _row_box(_column_box(p, o0, wrap0), o1, wrap1, outer)
    _row_box(_column_box(p, g0, wrap0), g1, wrap1, guard)
    for d in range(d_n):
        for r in range(r_n):
            outer[d, r] -= guard[d, r]
    return outer


@_accel.kernel
def _local_peaks(p, det, wrap0, wrap1):  # pragma: no cover
    """Detections larger than each of their 8 neighbours (ties to the first in scan order).

    A neighbour across an edge that does not wrap does not exist.
    """
    d_n, r_n = p.shape
    top = np.zeros((d_n, r_n), np.bool_)
    for d in range(d_n):
        for r in range(r_n):
            if not det[d, r]:
                continue
            v = p[d, r]
            ok = True
            for dy in range(-1, 2):
                i = d + dy
                if wrap0:
                    i = i % d_n
                elif i < 0 or i >= d_n:
                    continue
                for dx in range(-1, 2):
                    if dy == 0 and dx == 0:
                        continue
                    j = r + dx
                    if wrap1:
                        j = j % r_n
                    elif j < 0 or j >= r_n:
                        continue
                    nb = p[i, j]
                    later = dy > 0 or (dy == 0 and dx > 0)
                    if not (v > nb or (v == nb and later)):
                        ok = False
            top[d, r] = ok
    return top
