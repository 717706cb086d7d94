"""Optional compiled kernels (numba). Every kernel has a pure-numpy path with the same results.

numba is an optional dependency (the ``fast`` extra). Set ``RADARLOC_NO_NUMBA=1`` to use
the numpy paths even where it is installed; the tests run both.
"""

from __future__ import annotations

import os

import numpy as np

__all__ = ["available", "njit", "solve_small"]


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
