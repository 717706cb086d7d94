"""Compiled hypothesis building of :func:`radarloc.association.associate` (circle seeds).

From the detections to one start per distinct detection set: the two seed channels'
circle intersections (``_candidates._circles``, the same arithmetic), the other channels
gated around the predicted path lengths (nearest detection, sorted search), the support
test, and for each distinct set of used detections the start whose predictions fit them
best. The numpy path (:func:`radarloc.association.global_._hypotheses_numpy`) does the
same in some thirty array calls, whose overhead was ~40 % of a frame's association (four
targets, three channels); here it is a loop over the few dozen points. Results are the
numpy path's bit for bit (the same operations in the same order; a test compares them).
"""

from __future__ import annotations

import math

import numpy as np

from .. import _accel

__all__ = ["hypotheses"]


@_accel.kernel
def _predict_row(px, py, anchors, weights, r):  # pragma: no cover - numba
    """``MeasurementModel.predict`` of row ``r`` at ``(px, py)`` (its order of operations)."""
    acc = 0.0
    for j in range(2):
        dx = px - anchors[r, j, 0]
        dy = py - anchors[r, j, 1]
        t = weights[r, j] * math.sqrt(dx * dx + dy * dy)
        acc = t if j == 0 else acc + t
    return acc


@_accel.kernel
def _build(
    det, off, a, b, ca0, ca1, div_a, cb0, cb1, div_b, anchors, weights, gate_w, sig, need,
    front, base, used_out, start_out, lengths_out, sigmas_out,
):  # pragma: no cover - numba
    """Fill the outputs (H rows, in the numpy path's order); returns H."""
    m_n = anchors.shape[0]
    na = off[a + 1] - off[a]
    nb = off[b + 1] - off[b]
    p_max = na * nb * 2
    px = np.empty(p_max)
    py = np.empty(p_max)
    used = np.empty((p_max, m_n), np.int64)
    dx, dy = cb0 - ca0, cb1 - ca1
    d = math.sqrt(dx * dx + dy * dy)
    if d == 0.0:  # concentric: no intersection points
        return 0
    ux, uy = dx / d, dy / d
    n_p = 0
    for i in range(na):  # _circles, then the front test, in np.nonzero's (i, j, k) order
        ra = det[off[a] + i] / div_a
        for j in range(nb):
            rb = det[off[b] + j] / div_b
            x = ((ra - rb) * (ra + rb) + d * d) / (2 * d)
            h2 = (ra - x) * (ra + x)
            scale = max(max(ra, rb), d)
            if not (math.isfinite(h2) and h2 >= -1e-12 * scale * scale):
                continue
            h = math.sqrt(max(h2, 0.0))
            bx, by = ca0 + x * ux, ca1 + x * uy
            for k in range(2):
                if k == 1 and not h > 0:  # a tangent pair gives one point
                    break
                sign = 1.0 if k == 0 else -1.0
                qx = bx + sign * (h * -uy)
                qy = by + sign * (h * ux)
                if front and not qy >= -1e-9:
                    continue
                px[n_p], py[n_p] = qx, qy
                for r in range(m_n):
                    used[n_p, r] = -1
                used[n_p, a], used[n_p, b] = i, j
                n_p += 1
    pred = np.empty((n_p, m_n))
    for q in range(n_p):
        for r in range(m_n):
            pred[q, r] = _predict_row(px[q], py[q], anchors, weights, r)
    for r in range(m_n):  # gate every other channel around the predicted path length
        size = off[r + 1] - off[r]
        if r == a or r == b or size == 0:
            continue
        srt = det[off[r] : off[r + 1]]  # sorted (and strictly increasing) by _collapse
        for q in range(n_p):
            v = pred[q, r]
            if size > 1:
                lo, hi = 0, size  # np.searchsorted(srt, v), side 'left'
                while lo < hi:
                    mid = (lo + hi) // 2
                    if srt[mid] < v:
                        lo = mid + 1
                    else:
                        hi = mid
                k = min(max(lo, 1), size - 1)
                pick = k - 1 if abs(srt[k - 1] - v) <= abs(srt[k] - v) else k
            else:
                pick = 0
            if abs(srt[pick] - v) <= gate_w[r]:
                used[q, r] = pick
    # the support test; each kept point's detections, squared misfit and unique-row key
    keep = np.empty(n_p, np.int64)
    n_k = 0
    for q in range(n_p):
        s = 0
        for r in range(m_n):
            s += used[q, r] >= 0
        if s >= need:
            keep[n_k] = q
            n_k += 1
    if n_k == 0:
        return 0
    err = np.empty(n_k)
    key = np.empty(n_k, np.int64)
    for t in range(n_k):
        q = keep[t]
        e = 0.0
        kv = 0
        for r in range(m_n):
            u = used[q, r]
            term = 0.0
            if u >= 0:
                dl = pred[q, r] - det[off[r] + u]
                term = dl * dl
            e = term if r == 0 else e + term
            kv = kv * base + (u + 1)
        err[t] = e
        key[t] = kv
    # distinct detection sets in key (lexicographic) order; of each, the best-fitting start
    # (ties: the first), as np.unique + np.lexsort((err, inv)) choose
    order = np.argsort(key, kind="mergesort")
    n_h = 0
    t0 = 0
    while t0 < n_k:
        t1 = t0
        best = order[t0]
        while t1 + 1 < n_k and key[order[t1 + 1]] == key[order[t0]]:
            t1 += 1
            if err[order[t1]] < err[best]:
                best = order[t1]
        q = keep[best]
        start_out[n_h, 0], start_out[n_h, 1] = px[q], py[q]
        for r in range(m_n):
            u = used[q, r]
            used_out[n_h, r] = u
            lengths_out[n_h, r] = det[off[r] + u] if u >= 0 else pred[q, r]
            sigmas_out[n_h, r] = sig[r] if u >= 0 else 1e9
        n_h += 1
        t0 = t1 + 1
    return n_h


def hypotheses(
    det: list[np.ndarray],
    circles: tuple,
    a: int,
    b: int,
    anchors: np.ndarray,
    weights: np.ndarray,
    gate_w: np.ndarray,
    sig: np.ndarray,
    need: int,
    front: bool,
) -> tuple[np.ndarray, ...] | None:
    """``(used, start, lengths, sigmas)`` of the distinct hypotheses, or None.

    ``circles`` are the seed rows' ``(centre, divisor)`` (``_candidates._circle_row``);
    ``gate_w`` the gate half-widths per channel (metres), ``sig`` the sigmas. None where
    numba is unavailable or the detection-set keys would overflow (the numpy path then).
    """
    if not _accel.available():
        return None
    m = len(det)
    sizes = [d.size for d in det]
    base = max(sizes) + 1  # _unique_rows' base: the largest index + 2
    if base**m >= 2**62:
        return None
    off = np.zeros(m + 1, np.int64)
    off[1:] = np.cumsum(sizes)
    flat = np.concatenate(det) if m else np.zeros(0)
    p_max = sizes[a] * sizes[b] * 2
    used = np.empty((p_max, m), np.int64)
    start = np.empty((p_max, 2))
    lengths = np.empty((p_max, m))
    sigmas = np.empty((p_max, m))
    (cen_a, div_a), (cen_b, div_b) = circles
    h = _build(
        np.ascontiguousarray(flat, float), off, int(a), int(b), float(cen_a[0]),
        float(cen_a[1]), float(div_a), float(cen_b[0]), float(cen_b[1]), float(div_b),
        np.ascontiguousarray(anchors, float), np.ascontiguousarray(weights, float),
        np.ascontiguousarray(gate_w, float), np.ascontiguousarray(sig, float), int(need),
        bool(front), int(base), used, start, lengths, sigmas,
    )
    return used[:h], start[:h], lengths[:h], sigmas[:h]
