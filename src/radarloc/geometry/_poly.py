"""Batched polynomial helpers (private): coefficients on the last axis, highest first."""

from __future__ import annotations

import numpy as np

__all__ = ["polymul", "polysub", "polyval", "polyroots"]


def polymul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Product of batched polynomials ``a`` (..., m) and ``b`` (..., n) -> (..., m + n - 1)."""
    m, n = a.shape[-1], b.shape[-1]
    shape = np.broadcast_shapes(a.shape[:-1], b.shape[:-1])
    out = np.zeros(shape + (m + n - 1,))
    for i in range(m):
        out[..., i : i + n] += a[..., i : i + 1] * b
    return out


def polysub(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Difference of batched polynomials, padding the shorter one at the high end."""
    m, n = a.shape[-1], b.shape[-1]
    k = max(m, n)
    pad = lambda p, q: np.concatenate([np.zeros(p.shape[:-1] + (k - q,)), p], axis=-1)  # noqa: E731
    return pad(a, m) - pad(b, n)


def polyval(p: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Evaluate batched polynomials ``p`` (..., n) at ``x`` (...) by Horner's rule."""
    out = np.zeros(np.broadcast_shapes(p.shape[:-1], np.shape(x)), dtype=np.result_type(p, x))
    for i in range(p.shape[-1]):
        out = out * x + p[..., i]
    return out


def polyroots(p: np.ndarray, *, rtol: float = 1e-13) -> np.ndarray:
    """Complex roots of batched polynomials, padded with NaN.

    Leading coefficients below ``rtol`` times the largest one are treated as zero (the
    degree drops, as when two conics share a point at infinity). Roots come from batched
    companion-matrix eigenvalues, grouped by effective degree.

    Parameters
    ----------
    p : ndarray, shape (..., n + 1)
        Real coefficients, highest degree first.

    Returns
    -------
    ndarray of complex, shape (..., n)
        Roots; NaN in slots beyond the effective degree and for identically-zero polynomials.
    """
    n = p.shape[-1] - 1
    batch = p.shape[:-1]
    flat = p.reshape(-1, n + 1)
    scale = np.max(np.abs(flat), axis=-1, keepdims=True)
    q = np.divide(flat, scale, out=np.zeros_like(flat), where=scale > 0)
    big = np.abs(q) > rtol
    # Effective degree: index of the first significant coefficient.
    first = np.where(big.any(axis=-1), np.argmax(big, axis=-1), n + 1)
    deg = n - first
    roots = np.full((flat.shape[0], n), np.nan + 0j)
    for d in range(1, n + 1):
        sel = np.nonzero(deg == d)[0]
        if sel.size == 0:
            continue
        c = q[sel, n - d :]
        c = c[:, 1:] / c[:, :1]
        comp = np.zeros((sel.size, d, d))
        comp[:, 0, :] = -c
        if d > 1:
            idx = np.arange(d - 1)
            comp[:, idx + 1, idx] = 1.0
        roots[sel, :d] = np.linalg.eigvals(comp)
    return roots.reshape(batch + (n,))
