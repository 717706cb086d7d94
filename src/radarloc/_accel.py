"""Optional compiled kernels (numba). Every kernel has a pure-numpy path with the same results.

numba is an optional dependency (the ``fast`` extra). Set ``RADARLOC_NO_NUMBA=1`` to use
the numpy paths even where it is installed; the tests run both.
"""

from __future__ import annotations

import os

import numpy as np

__all__ = ["available", "njit", "qr_svd", "solve_small", "tall_svd"]


def _load():
    if os.environ.get("RADARLOC_NO_NUMBA", "") not in ("", "0"):
        return None
    try:
        import numba
    except ImportError:  # pragma: no cover - the test extra installs numba
        return None
    return numba


_numba = _load()
#: Switch read at every call (tests turn it off to exercise the numpy paths).
enabled = _numba is not None


def available() -> bool:
    """True when compiled kernels are used (numba importable and not disabled)."""
    return enabled and _numba is not None


def njit(fn, *, cache: bool = False, reassoc: bool = False):
    """Compile ``fn`` with numba on first use (no parallelism, IEEE arithmetic), or None.

    ``cache=True`` keeps the machine code in ``__pycache__`` beside the source (numba's
    cache, invalidated when the file changes): for kernels whose compilation takes seconds.
    ``reassoc=True`` lets the compiler reorder sums (LLVM's ``reassoc`` flag, nothing else
    of fast-math: no finite-math or reciprocal assumptions), so that reductions such as
    ``s += x[t] * y[t]`` vectorise (3x on RELAX's Gram sums). The result differs from the
    sequential sum by rounding only (lane-wise partial sums, if anything more accurate);
    kernels that must match their numpy path bit for bit keep strict order.
    """
    if _numba is None:
        return None
    # error_model="numpy": IEEE division (inf/NaN), no Python zero-division check in the loop
    opts = dict(nogil=True, fastmath={"reassoc"} if reassoc else False, error_model="numpy")
    if cache:
        try:
            return _numba.njit(cache=True, **opts)(fn)
        except RuntimeError:  # no writable cache location (read-only install, no home)
            pass
    return _numba.njit(cache=False, **opts)(fn)


def _solve_small(a, b):  # pragma: no cover - numba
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


#: Compiled :func:`_solve_small` for the kernels (None without numba).
solve_small = njit(_solve_small, cache=True)


def _jacobi_svd(r):  # pragma: no cover - numba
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


def _gram_schmidt(at, qt, r):  # pragma: no cover - numba
    """Thin QR of the columns ``at[c]`` (k, m): ``at[c] = sum_i r[i, c] qt[i]``, in place.

    Classical Gram-Schmidt with reorthogonalisation ("twice is enough"; a further pass
    while a pass still removes more than half of what was left, Kahan-Parlett), so the
    rows of ``qt`` are orthonormal to rounding also for nearly dependent columns. A column
    in the span of the earlier ones leaves a residual of rounding size: its row of ``qt``
    is that residual normalised (still orthogonal) and ``r[c, c]`` is at the rounding
    level, which the SVD of ``r`` then reports as a tiny singular value; an exactly zero
    residual gives a zero row and ``r[c, c] = 0``. About half the cost of LAPACK's
    Householder QR for the few columns of the multipath kernels.
    """
    k, m = at.shape
    for c in range(k):
        for t in range(m):
            qt[c, t] = at[c, t]
        for i in range(k):
            r[i, c] = 0j
        before = 0.0
        for t in range(m):
            before += qt[c, t].real ** 2 + qt[c, t].imag ** 2
        after = before
        for _pass in range(4):
            if c == 0:
                break
            for i in range(c):
                acc = 0j
                for t in range(m):
                    acc += qt[i, t].conjugate() * qt[c, t]
                r[i, c] += acc
                for t in range(m):
                    qt[c, t] -= acc * qt[i, t]
            after = 0.0
            for t in range(m):
                after += qt[c, t].real ** 2 + qt[c, t].imag ** 2
            if _pass >= 1 and not after < 0.25 * before:
                break
            before = after
        nrm = np.sqrt(after)
        r[c, c] = nrm
        inv = 1.0 / nrm if nrm > 0.0 else 0.0
        for t in range(m):
            qt[c, t] *= inv


def _qr_svd(at, qt, r):  # pragma: no cover - numba
    """SVD of the tall matrix with columns ``at[c]`` kept factored: ``(ur, s, vh)``.

    ``A = Q R`` (:func:`_gram_schmidt`, ``Q`` in ``qt`` as rows), ``R = ur diag(s) vh``
    (:func:`_jacobi_svd`): ``A``'s left singular vectors are ``Q ur``, never formed by the
    kernels (a projection onto the kept ones is ``Q ur_k ur_k^H Q^H``).
    """
    _gram_schmidt(at, qt, r)
    return _jacobi_svd(r)


def _tall_svd(a):  # pragma: no cover - numba
    """Thin SVD of a tall complex matrix (m, k), m >= k: ``(u (m, k), s (k,), vh (k, k))``.

    :func:`_qr_svd` with ``u = Q ur`` formed: the singular values and the subspaces of
    LAPACK's SVD to rounding (tested), at a fraction of zgesdd's cost for a few columns.
    """
    m, k = a.shape
    at = np.empty((k, m), np.complex128)
    for i in range(m):
        for c in range(k):
            at[c, i] = a[i, c]
    qt = np.empty((k, m), np.complex128)
    r = np.empty((k, k), np.complex128)
    ur, s, vh = _qr_svd(at, qt, r)
    u = np.zeros((m, k), np.complex128)
    for i in range(m):
        for jj in range(k):
            acc = 0j
            for c in range(k):
                acc += qt[c, i] * ur[c, jj]
            u[i, jj] = acc
    return u, s, vh


#: Compiled :func:`_tall_svd` and :func:`_qr_svd` for the kernels (None without numba).
tall_svd = None
qr_svd = None
if _numba is not None:
    _jacobi_svd = njit(_jacobi_svd, cache=True)
    _gram_schmidt = njit(_gram_schmidt, cache=True, reassoc=True)
    _qr_svd = njit(_qr_svd, cache=True)
    qr_svd = _qr_svd
    tall_svd = njit(_tall_svd, cache=True)
