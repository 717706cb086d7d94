"""Compiled Levenberg-Marquardt of :func:`radarloc.geometry.multilaterate` (independent errors).

The numpy path iterates the whole batch with a dozen array calls an iteration; a frame's
association refines a handful of hypotheses, where those calls' overhead is all the
time. Here each position runs the same iteration on its own (the
numpy path's positions are independent too: their own damping, their own convergence):
the same predictions, Jacobian, damping and acceptance rules, a Gaussian elimination for
the D x D system where numpy calls LAPACK (equal to rounding), the pseudo-inverse where
that system is singular.
"""

from __future__ import annotations

import numpy as np

from .. import _accel
from .._linalg_kernel import jacobi_svd as _jacobi_svd
from .._linalg_kernel import solve_small as _solve

__all__ = ["lm_positions"]


@_accel.kernel
def _predict(p, anchors, weights, out):  # pragma: no cover - numba
    """``out[m] = sum_j c_mj |p - A_mj|`` (MeasurementModel.predict for one point)."""
    m_n, _, d_n = anchors.shape
    for m in range(m_n):
        acc = 0.0
        for j in range(2):
            s = 0.0
            for d in range(d_n):
                t = p[d] - anchors[m, j, d]
                s += t * t
            acc += weights[m, j] * np.sqrt(s)
        out[m] = acc


@_accel.kernel
def _jacobian(p, anchors, weights, sd, jac):  # pragma: no cover - numba
    """Whitened Jacobian rows ``sum_j c_mj u_mj / sd_m`` (u: unit vector from the anchor)."""
    m_n, _, d_n = anchors.shape
    for m in range(m_n):
        for d in range(d_n):
            jac[m, d] = 0.0
        for j in range(2):
            s = 0.0
            for d in range(d_n):
                t = p[d] - anchors[m, j, d]
                s += t * t
            n = np.sqrt(s)
            if n > 0:
                for d in range(d_n):
                    jac[m, d] += weights[m, j] * ((p[d] - anchors[m, j, d]) / n)
        for d in range(d_n):
            jac[m, d] = jac[m, d] / sd[m]


@_accel.kernel
def _cost(z, sd, pred, e):  # pragma: no cover - numba
    c = 0.0
    for m in range(z.shape[0]):
        e[m] = (z[m] - pred[m]) / sd[m]
        c += e[m] * e[m]
    return c


@_accel.kernel
def _positions(
    z, sd, p, anchors, weights, max_iter, xtol, cost_out, conv, n_iter, resid, cov
):  # pragma: no cover - numba
    """Refine each row of ``p`` (B, D) in place; costs, convergence and iterations out.

    Then the numpy path's tail at the final position: the residuals ``z - h(p)`` (B, M)
    and the covariance ``(J^T W J)^-1`` (B, D, D), NaN where ``J^T W J`` is singular (its
    smallest singular value below 1e-12 of the largest).
    """
    b_n, m_n = z.shape
    d_n = p.shape[1]
    pred = np.empty(m_n)
    e = np.empty(m_n)
    e_new = np.empty(m_n)
    jac = np.empty((m_n, d_n))
    jtj = np.empty((d_n, d_n))
    lhs = np.empty((d_n, d_n))
    g = np.empty(d_n)
    trial = np.empty(d_n)
    for b in range(b_n):
        pb, zb, sb = p[b], z[b], sd[b]
        _predict(pb, anchors, weights, pred)
        cost = _cost(zb, sb, pred, e)
        lam = 1e-3
        done = False
        for _ in range(max_iter):
            _jacobian(pb, anchors, weights, sb, jac)
            for i in range(d_n):
                acc = 0.0
                for m in range(m_n):
                    acc += jac[m, i] * e[m]
                g[i] = acc
                for j in range(d_n):
                    acc = 0.0
                    for m in range(m_n):
                        acc += jac[m, i] * jac[m, j]
                    jtj[i, j] = acc
            tr = 0.0
            for i in range(d_n):
                tr += jtj[i, i]
            for i in range(d_n):
                for j in range(d_n):
                    lhs[i, j] = jtj[i, j]
                lhs[i, i] += lam * (jtj[i, i] + 1e-12 * tr)
            step, ok = _solve(lhs, g)
            if not ok:
                if np.isfinite(lhs).all():  # singular: least norm, as the numpy path's pinv
                    step = np.linalg.pinv(lhs) @ g
                else:  # the numpy path zeroes a non-finite step
                    step[:] = 0.0
            for i in range(d_n):
                if not np.isfinite(step[i]):
                    step[i] = 0.0
                trial[i] = pb[i] + step[i]
            _predict(trial, anchors, weights, pred)
            new_cost = _cost(zb, sb, pred, e_new)
            sn = 0.0
            pn = 0.0
            for i in range(d_n):
                sn += step[i] * step[i]
                pn += pb[i] * pb[i]
            small = np.sqrt(sn) <= xtol * (1.0 + np.sqrt(pn))
            if new_cost <= cost:
                for i in range(d_n):
                    pb[i] = trial[i]
                for m in range(m_n):
                    e[m] = e_new[m]
                cost = new_cost
                lam = max(lam / 10.0, 1e-12)
            else:
                lam = min(lam * 10.0, 1e12)
            n_iter[b] += 1
            if small or cost <= 1e-30:
                done = True
                break
        cost_out[b] = cost
        conv[b] = done
        _predict(pb, anchors, weights, pred)
        for m in range(m_n):
            resid[b, m] = zb[m] - pred[m]
        _jacobian(pb, anchors, weights, sb, jac)
        for i in range(d_n):
            for j in range(d_n):
                acc = 0.0
                for m in range(m_n):
                    acc += jac[m, i] * jac[m, j]
                jtj[i, j] = acc
        if not np.isfinite(jtj).all():
            cov[b] = np.nan
            continue
        # the rank by a one-sided Jacobi SVD and the inverse by elimination, column by
        # column (D <= 3: LAPACK's calls cost several times the whole fit here)
        sv = _jacobi_svd(jtj.astype(np.complex128))[1]
        if not sv[d_n - 1] > 1e-12 * sv[0]:
            cov[b] = np.nan
            continue
        for i in range(d_n):
            for j in range(d_n):
                g[j] = 1.0 if i == j else 0.0
            col, ok = _solve(jtj, g)
            for j in range(d_n):
                cov[b, j, i] = col[j] if ok else np.nan


def lm_positions(
    z: np.ndarray,
    sd: np.ndarray,
    p: np.ndarray,
    anchors: np.ndarray,
    weights: np.ndarray,
    *,
    max_iter: int,
    xtol: float,
) -> tuple[np.ndarray, ...] | None:
    """Refine positions ``p`` (B, D) from lengths ``z`` (B, M) with sigmas ``sd`` (B, M).

    Returns ``(position, cost, converged, n_iter, residuals, covariance)`` as the numpy
    path computes them (to rounding), or None where numba is unavailable.
    """
    if not _accel.available():
        return None
    p = np.array(p, dtype=float, order="C")
    b = p.shape[0]
    cost = np.empty(b)
    conv = np.zeros(b, bool)
    n_iter = np.zeros(b, np.int64)
    resid = np.empty(z.shape)
    d = p.shape[1]
    cov = np.empty((b, d, d))
    _positions(
        np.ascontiguousarray(z, float), np.ascontiguousarray(sd, float), p,
        np.ascontiguousarray(anchors, float), np.ascontiguousarray(weights, float),
        int(max_iter), float(xtol), cost, conv, n_iter, resid, cov,
    )
    return p, cost, conv, n_iter, resid, cov
