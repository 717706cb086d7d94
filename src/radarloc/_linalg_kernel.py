"""Small dense linear algebra for the compiled kernels: solves, Jacobi SVD, Gram-Schmidt.

Kernels cannot call LAPACK on complex matrices of a few columns without its per-call cost,
so these few routines are written out; each is tested against numpy's LAPACK
(``tests/test_accel.py``) and compiled by :func:`radarloc._accel.kernel` like every kernel.
"""

from __future__ import annotations

import numpy as np

from ._accel import kernel

__all__ = ["solve_small", "jacobi_svd", "gram_schmidt", "tall_svd"]


@kernel
def solve_small(a, b):  # pragma: no cover - numba
    """Solve a small dense system by Gaussian elimination with partial pivoting: (x, ok).

    ``ok`` is False for a singular or non-finite system (the caller falls back).
    """
    n = b.shape[0]
    a = a.copy()
    x = b.copy()
    for col in range(n):
        piv = col
        for r in range(col + 1, n):
            if abs(a[r, col]) > abs(a[piv, col]):
                piv = r
        if not abs(a[piv, col]) > 0.0:
            return x, False
        if piv != col:
            for c2 in range(n):
                a[col, c2], a[piv, c2] = a[piv, c2], a[col, c2]
            x[col], x[piv] = x[piv], x[col]
        for r in range(col + 1, n):
            fac = a[r, col] / a[col, col]
            if fac != 0.0:
                for c2 in range(col, n):
                    a[r, c2] -= fac * a[col, c2]
                x[r] -= fac * x[col]
    for col in range(n - 1, -1, -1):
        s = x[col]
        for c2 in range(col + 1, n):
            s -= a[col, c2] * x[c2]
        x[col] = s / a[col, col]
    ok = True
    for i in range(n):
        if not np.isfinite(x[i]):
            ok = False
    return x, ok


@kernel
def jacobi_svd(r):  # pragma: no cover - numba
    """SVD ``r = u diag(s) vh`` of a small square complex matrix by one-sided Jacobi.

    Hestenes' method: plane rotations of column pairs until all are orthogonal to 1e-15;
    the singular values are then the column norms, accurate to relative precision (also
    the tiny ones a rank decision compares). Descending ``s``; the left vectors of zero
    singular values are zero.
    """
    k = r.shape[0]
    w = np.empty((k, k), np.complex128)  # w[c] is column c of the rotated matrix
    v = np.zeros((k, k), np.complex128)  # v[c] is column c of V
    for c in range(k):
        v[c, c] = 1.0
        for i in range(k):
            w[c, i] = r[i, c]
    for _ in range(60):
        rotated = False
        for p in range(k - 1):
            for c in range(p + 1, k):
                al = 0.0
                be = 0.0
                ga = 0j
                for i in range(k):
                    al += w[p, i].real ** 2 + w[p, i].imag ** 2
                    be += w[c, i].real ** 2 + w[c, i].imag ** 2
                    ga += w[p, i].conjugate() * w[c, i]
                g = abs(ga)
                if not g > 1e-15 * np.sqrt(al * be):
                    continue
                rotated = True
                # column c times ph correlates with column p by the real g; then the real
                # rotation with t = tan(theta) the smaller root of t^2 + 2 zeta t - 1 = 0
                ph = ga.conjugate() / g
                zeta = (be - al) / (2.0 * g)
                t = 1.0 / (abs(zeta) + np.sqrt(1.0 + zeta * zeta))
                if zeta < 0.0:
                    t = -t
                cs = 1.0 / np.sqrt(1.0 + t * t)
                sn = cs * t
                for i in range(k):
                    x = w[p, i]
                    y = w[c, i] * ph
                    w[p, i] = cs * x - sn * y
                    w[c, i] = sn * x + cs * y
                    x = v[p, i]
                    y = v[c, i] * ph
                    v[p, i] = cs * x - sn * y
                    v[c, i] = sn * x + cs * y
        if not rotated:
            break
    norms = np.empty(k)
    for c in range(k):
        acc = 0.0
        for i in range(k):
            acc += w[c, i].real ** 2 + w[c, i].imag ** 2
        norms[c] = np.sqrt(acc)
    order = np.argsort(-norms)
    s = np.empty(k)
    u = np.zeros((k, k), np.complex128)
    vh = np.empty((k, k), np.complex128)
    for jj in range(k):
        c = order[jj]
        s[jj] = norms[c]
        for i in range(k):
            vh[jj, i] = v[c, i].conjugate()
            if norms[c] > 0.0:
                u[i, jj] = w[c, i] / norms[c]
    return u, s, vh


@kernel(reassoc=True)  # sums in any order: the dot products over samples vectorise
def gram_schmidt(ar, ai, qr, qi, r):  # pragma: no cover - numba
    """Thin QR of complex columns held planar: ``a[c] = sum_i r[i, c] q[i]``, in place.

    Column ``c`` is ``ar[c] + 1j ai[c]`` ((k, m) each, the columns as rows so that the
    loops over ``m`` vectorise); ``qr``, ``qi`` receive ``Q`` the same way, ``r`` (k, k,
    complex) the triangle. Classical Gram-Schmidt with reorthogonalisation ("twice is
    enough"; a further pass while a pass still removes more than three quarters of what
    was left, after Kahan and Parlett), so the rows of ``Q`` are orthonormal to rounding
    also for nearly dependent columns. A column in the span of the earlier ones leaves a
    residual of rounding size: its row of ``Q`` is that residual normalised (still
    orthogonal) and ``r[c, c]`` is at the rounding level, which the SVD of ``r`` then
    reports as a tiny singular value; an exactly zero residual gives a zero row and
    ``r[c, c] = 0``. A fraction of LAPACK's Householder QR's cost for the few columns of
    the multipath kernels.
    """
    k, m = ar.shape
    for c in range(k):
        for t in range(m):
            qr[c, t] = ar[c, t]
            qi[c, t] = ai[c, t]
        for i in range(k):
            r[i, c] = 0j
        before = 0.0
        for t in range(m):
            before += qr[c, t] * qr[c, t] + qi[c, t] * qi[c, t]
        after = before
        for _pass in range(4):
            if c == 0:
                break
            for i in range(c):
                pr = 0.0  # q_i^H q_c
                pim = 0.0
                for t in range(m):
                    pr += qr[i, t] * qr[c, t] + qi[i, t] * qi[c, t]
                    pim += qr[i, t] * qi[c, t] - qi[i, t] * qr[c, t]
                r[i, c] += complex(pr, pim)
                for t in range(m):
                    b_r = qr[i, t]
                    b_i = qi[i, t]
                    qr[c, t] -= pr * b_r - pim * b_i
                    qi[c, t] -= pr * b_i + pim * b_r
            after = 0.0
            for t in range(m):
                after += qr[c, t] * qr[c, t] + qi[c, t] * qi[c, t]
            if _pass >= 1 and not after < 0.25 * before:
                break
            before = after
        nrm = np.sqrt(after)
        r[c, c] = nrm
        inv = 1.0 / nrm if nrm > 0.0 else 0.0
        for t in range(m):
            qr[c, t] *= inv
            qi[c, t] *= inv


@kernel
def tall_svd(a):  # pragma: no cover - numba
    """Thin SVD of a tall complex matrix (m, k), m >= k: ``(u (m, k), s (k,), vh (k, k))``.

    :func:`gram_schmidt`, then :func:`jacobi_svd` of the triangle, ``u = Q u_r``: the
    singular values and the subspaces of LAPACK's SVD to rounding (tested), at a fraction
    of zgesdd's cost for a few columns. The multipath kernels use the two parts without
    forming ``u``.
    """
    m, k = a.shape
    ar = np.empty((k, m))
    ai = np.empty((k, m))
    for i in range(m):
        for c in range(k):
            ar[c, i] = a[i, c].real
            ai[c, i] = a[i, c].imag
    qr = np.empty((k, m))
    qi = np.empty((k, m))
    r = np.empty((k, k), np.complex128)
    gram_schmidt(ar, ai, qr, qi, r)
    ur, s, vh = jacobi_svd(r)
    u = np.zeros((m, k), np.complex128)
    for i in range(m):
        for jj in range(k):
            acc = 0j
            for c in range(k):
                acc += complex(qr[c, i], qi[c, i]) * ur[c, jj]
            u[i, jj] = acc
    return u, s, vh
