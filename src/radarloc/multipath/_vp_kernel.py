"""Compiled variable projection of the multipath fit: the model, its factorisation, LM.

The kernels of :mod:`radarloc.multipath.model` for complex samples, row by row: the tones
of each start, their QR by reorthogonalised Gram-Schmidt and the SVD of ``R`` only where
``R`` is not certified well conditioned, the projected residual and Kaufman's Jacobian, and
the Levenberg-Marquardt loop around them. The numpy path (:func:`~radarloc.multipath.model.
vp_eval`, :func:`~radarloc.multipath.model.vp_lm`) is the reference they are tested against
(``tests/test_accel.py``); the stopping rule is shared (:func:`lm_stopped`).
"""

from __future__ import annotations

import numpy as np

from .. import _accel
from .._linalg_kernel import gram_schmidt as _gram_schmidt
from .._linalg_kernel import jacobi_svd as _jacobi_svd
from .._linalg_kernel import solve_small as _solve

__all__ = ["LM_MAX_DAMPING", "lm_stopped"]

#: Damping beyond which a Levenberg-Marquardt row gives up (its step is then negligible).
LM_MAX_DAMPING = 1e10


@_accel.kernel
def lm_stopped(moved, tol, gain, ftol, cost, lam):  # pragma: no cover - numba
    """The multipath LM's stopping rule, for both paths (scalars or arrays alike).

    A step below ``tol``, a cost change within ``ftol`` of the cost (either sign: at the
    optimum a step changes the cost by rounding only), or damping past
    :data:`LM_MAX_DAMPING`.
    """
    return (moved < tol) | (np.abs(gain) <= ftol * cost) | (lam > LM_MAX_DAMPING)


@_accel.kernel(reassoc=True)
def _project_out(qr, qi, ur, rank, vr, vi, cq, g, wv):  # pragma: no cover - numba
    """``v -= Q U_k U_k^H Q^H v`` in place (planar ``v``); ``g`` keeps ``U_k^H Q^H v``.

    ``Q`` in ``qr``, ``qi`` (rows), ``U_k`` the first ``rank`` columns of ``ur``;
    ``cq``, ``wv`` are scratch of the column count.
    """
    nc, n = qr.shape
    for i in range(nc):
        pr = 0.0
        pim = 0.0
        for k in range(n):
            pr += qr[i, k] * vr[k] + qi[i, k] * vi[k]
            pim += qr[i, k] * vi[k] - qi[i, k] * vr[k]
        cq[i] = complex(pr, pim)
    for j in range(rank):
        acc = 0j
        for i in range(nc):
            acc += ur[i, j].conjugate() * cq[i]
        g[j] = acc
    for i in range(nc):
        acc = 0j
        for j in range(rank):
            acc += ur[i, j] * g[j]
        wv[i] = acc
    for i in range(nc):
        w_r, w_i = wv[i].real, wv[i].imag
        for k in range(n):
            vr[k] -= w_r * qr[i, k] - w_i * qi[i, k]
            vi[k] -= w_r * qi[i, k] + w_i * qr[i, k]


#: Block length of the compiled tones: the phasors of a block are products ``v0 z^j``
#: with ``z^j`` by repeated products (rounding below 32 ulps, 1e-14), ``v0`` advanced by
#: ``z^_SEED`` (an exact exponential) from block to block.
_SEED = 32


@_accel.kernel
def _vp_workspace(n, t_n):  # pragma: no cover - numba
    """Scratch arrays of :func:`_vp_rows` for ``n`` samples and ``t_n`` targets."""
    nc = 3 * t_n
    return (
        np.empty(n), np.empty(n), np.empty(n),  # x (planar), sample times
        np.empty((nc, n)), np.empty((nc, n)),  # the columns, as rows
        np.empty((nc, n)), np.empty((nc, n)),  # their Q
        np.empty((nc, nc), np.complex128),  # R
        np.empty((2 * t_n, n)), np.empty((2 * t_n, n)),  # d model / d theta
        np.empty(n),  # per-sample range-derivative factor of one column
        np.empty(nc, np.complex128), np.empty(nc, np.complex128), np.empty(nc, np.complex128),
        np.empty(_SEED), np.empty(_SEED),  # z^j of one column
        np.eye(nc).astype(np.complex128), np.empty((nc, nc), np.complex128),  # I, R^-1
    )


@_accel.kernel
def _certified_inverse(r, rinv):  # pragma: no cover - numba
    """``R^-1`` of an upper triangle into ``rinv`` if ``||R||_F ||R^-1||_F < 1e9``, else False.

    That product bounds the 2-norm condition number from above, so a True certifies that
    every singular value of ``R`` is above ``1e-9`` of the largest: the rank decision of
    the SVD (1e-10 relative) keeps them all, and the projection and least-squares solution
    are ``Q Q^H`` and ``R^-1 Q^H x`` (to rounding what the SVD's give), without the SVD.
    """
    k = r.shape[0]
    nr = 0.0
    for i in range(k):
        if not abs(r[i, i]) > 0.0:
            return False
        for j in range(i, k):
            nr += r[i, j].real ** 2 + r[i, j].imag ** 2
    ni = 0.0
    for j in range(k):  # column j of R^-1 by back substitution (upper: rows up to j)
        for i in range(k - 1, j, -1):
            rinv[i, j] = 0j
        for i in range(j, -1, -1):
            acc = (1.0 + 0j) if i == j else 0j
            for c in range(i + 1, j + 1):
                acc -= r[i, c] * rinv[c, j]
            rinv[i, j] = acc / r[i, i]
            ni += rinv[i, j].real ** 2 + rinv[i, j].imag ** 2
    return nr * ni < 1e18


@_accel.kernel
def _vp_samples(x, fs, ws):  # pragma: no cover - numba
    """Put the samples (planar) and the sample times into the workspace ``ws``."""
    xr, xi, ts = ws[0], ws[1], ws[2]
    for k in range(x.shape[0]):
        xr[k] = x[k].real
        xi[k] = x[k].imag
        ts[k] = k / fs


@_accel.kernel(reassoc=True)
def _vp_point(
    theta, s, t_n, carrier, slope, fs, light, cost, amps, resid, stack, ws
):  # pragma: no cover - numba
    """Row ``s`` of :func:`_vp_rows` without the Jacobian: returns ``(ur, rank)`` for it.

    The samples are the workspace's (:func:`_vp_samples`); the columns and their
    factorisation stay in the workspace for :func:`_vp_jacobian` at the same point.
    """
    xr, xi, ts, er, ei, qr, qi, r, dr, di, wk, cq, g, wv, zpr, zpi, eye, rinv = ws
    n = xr.shape[0]
    nc = 3 * t_n
    for c in range(nc):
        t = c // 3
        rho = theta[s, t] + (0.5 * (c % 3)) * theta[s, t_n + t]
        tau = 2.0 * rho / light
        phase = carrier * tau - 0.5 * slope * tau**2
        # the tone: each block of _SEED samples is its first phasor times the per-sample
        # phasor's powers (independent products: the loop vectorises); block to block the
        # first phasor advances by an exact exponential (rounding grows by an ulp a block)
        z = np.exp(2j * np.pi * (slope * tau / fs))
        p = 1.0 + 0j
        for j in range(_SEED):
            zpr[j] = p.real
            zpi[j] = p.imag
            p = p * z
        v0 = np.exp(2j * np.pi * phase)
        step = np.exp(2j * np.pi * (slope * tau * (_SEED / fs)))
        for base in range(0, n, _SEED):
            vr, vi = v0.real, v0.imag
            for j in range(min(_SEED, n - base)):
                er[c, base + j] = vr * zpr[j] - vi * zpi[j]
                ei[c, base + j] = vr * zpi[j] + vi * zpr[j]
            v0 = v0 * step
    _gram_schmidt(er, ei, qr, qi, r)
    full = _certified_inverse(r, rinv)  # the usual case: no SVD needed
    if full:
        ur = eye
        rank = nc
    else:
        ur, sv, vh = _jacobi_svd(r)
        rank = 0
        for j in range(nc):
            if sv[j] > 1e-10 * sv[0]:
                rank += 1
    # the residual x - Q U_k U_k^H Q^H x, planar into ``stack``; g = U_k^H Q^H x
    for k in range(n):
        stack[s, k] = xr[k]
        stack[s, n + k] = xi[k]
    _project_out(qr, qi, ur, rank, stack[s, :n], stack[s, n:], cq, g, wv)
    for c in range(nc):  # least-squares amplitudes R^-1 g, or V_h^H S^-1 g
        acc = 0j
        if full:
            for j in range(c, nc):
                acc += rinv[c, j] * g[j]
        else:
            for j in range(rank):
                acc += vh[j, c].conjugate() * (g[j] / sv[j])
        amps[s, c] = acc
    total = 0.0
    for k in range(n):
        a_r = stack[s, k]
        a_i = stack[s, n + k]
        resid[s, k] = complex(a_r, a_i)
        total += a_r * a_r + a_i * a_i
    cost[s] = total
    return ur, rank


@_accel.kernel(reassoc=True)
def _vp_jacobian(
    theta, s, t_n, carrier, slope, light, amps, jac, ws, ur, rank
):  # pragma: no cover - numba
    """Kaufman's Jacobian of row ``s`` into ``jac[s]``, at the point :func:`_vp_point` left.

    d model / d theta: column c's range derivative is j w_c(t) e_c A_c, with
    w_c(t) = 2 pi (2 / c)(f0 - S tau_c + S t); AB moves all three, dr column i by i / 2;
    then projected out of the columns' span.
    """
    xr, xi, ts, er, ei, qr, qi, r, dr, di, wk, cq, g, wv, zpr, zpi, eye, rinv = ws
    n = xr.shape[0]
    nc = 3 * t_n
    for jj in range(2 * t_n):
        for k in range(n):
            dr[jj, k] = 0.0
            di[jj, k] = 0.0
    for c in range(nc):
        t = c // 3
        tau = 2.0 * (theta[s, t] + (0.5 * (c % 3)) * theta[s, t_n + t]) / light
        for k in range(n):
            wk[k] = 2.0 * np.pi * ((2.0 / light) * (carrier - slope * tau + slope * ts[k]))
        a_r, a_i = amps[s, c].real, amps[s, c].imag
        half = 0.5 * (c % 3)
        for k in range(n):
            pr = er[c, k] * a_r - ei[c, k] * a_i
            pim = er[c, k] * a_i + ei[c, k] * a_r
            qre = -wk[k] * pim  # j w (pr + j pim)
            qim = wk[k] * pr
            dr[t, k] += qre
            di[t, k] += qim
            dr[t_n + t, k] += half * qre
            di[t_n + t, k] += half * qim
    for jj in range(2 * t_n):
        _project_out(qr, qi, ur, rank, dr[jj], di[jj], cq, g, wv)
        for k in range(n):
            jac[s, k, jj] = -dr[jj, k]
            jac[s, n + k, jj] = -di[jj, k]


@_accel.kernel(reassoc=True)
def _vp_rows(
    x, theta, t_n, carrier, slope, fs, light, cost, amps, resid, stack, jac, ws
):  # pragma: no cover - numba
    """:func:`_vp_eval` for complex samples, row by row, in one compiled pass.

    Real and imaginary parts in separate rows (planar: the loops over samples vectorise).
    The columns' QR by reorthogonalised Gram-Schmidt and the SVD of ``R = U_r S V_h``
    (:func:`radarloc._linalg_kernel.tall_svd`'s parts) stay factored: the projection onto the kept
    left singular vectors is ``Q U_k U_k^H Q^H``, applied through the few columns of ``Q``;
    the numpy path's SVD to rounding. ``ws`` is :func:`_vp_workspace` (an LM loop keeps one
    for all its evaluations).
    """
    _vp_samples(x, fs, ws)
    for s in range(theta.shape[0]):
        ur, rank = _vp_point(theta, s, t_n, carrier, slope, fs, light, cost, amps, resid, stack, ws)
        _vp_jacobian(theta, s, t_n, carrier, slope, light, amps, jac, ws, ur, rank)


@_accel.kernel(reassoc=True)
def _vp_complex_rows(
    x, theta, t_n, carrier, slope, fs, light, cost, amps, resid, stack, jac, need_jac
):  # pragma: no cover - numba
    """:func:`_vp_rows` with its own workspace (the entry point from Python).

    Without ``need_jac`` no Jacobian is formed (``jac`` is not touched).
    """
    ws = _vp_workspace(x.shape[0], t_n)
    if need_jac:
        _vp_rows(x, theta, t_n, carrier, slope, fs, light, cost, amps, resid, stack, jac, ws)
        return
    _vp_samples(x, fs, ws)
    for s in range(theta.shape[0]):
        _vp_point(theta, s, t_n, carrier, slope, fs, light, cost, amps, resid, stack, ws)


@_accel.kernel
def _gauss_newton_sums(jac, r, jtj, jtr):  # pragma: no cover - numba
    """``jtj = J^T J`` and ``jtr = J^T r`` of ``J`` (M, P), each sum in row order.

    All the sums advance together, one pass over the rows: every sum keeps its own order
    (the same values as P (P + 3) / 2 separate loops, bit for bit), but the additions of
    different sums do not wait for each other (a strict-order sum is one dependent chain,
    several times slower). One target (P = 2, the grid starts' refinement) in registers.
    """
    m_n, p = jac.shape
    if p == 2:
        a00 = a01 = a11 = r0 = r1 = 0.0
        for m in range(m_n):
            j0, j1, rm = jac[m, 0], jac[m, 1], r[m]
            r0 += j0 * rm
            r1 += j1 * rm
            a00 += j0 * j0
            a01 += j0 * j1
            a11 += j1 * j1
        jtr[0], jtr[1] = r0, r1
        jtj[0, 0], jtj[0, 1], jtj[1, 0], jtj[1, 1] = a00, a01, a01, a11
        return
    for i in range(p):
        jtr[i] = 0.0
        for j in range(p):
            jtj[i, j] = 0.0
    for m in range(m_n):
        rm = r[m]
        for i in range(p):
            ji = jac[m, i]
            jtr[i] += ji * rm
            for j in range(i, p):
                jtj[i, j] += ji * jac[m, j]
    for i in range(p):
        for j in range(i + 1, p):
            jtj[j, i] = jtj[i, j]


@_accel.kernel
def _vp_lm_complex(
    x, theta0, t_n, lo, hi, max_iter, tol, ftol, carrier, slope, fs, light, need_jac,
    theta, cost, amps, resid, jac,
):  # pragma: no cover - numba
    """:func:`_vp_lm` for complex samples, one start after another, compiled.

    The same Levenberg-Marquardt (Nielsen damping, clipped steps, the same stopping rules)
    on each row; the rows are independent in the numpy path too. A trial's Jacobian is
    formed only once the trial is accepted and another step follows (or ``need_jac``:
    the caller keeps the final one); a rejected trial needs its cost only.
    """
    p = theta0.shape[1]
    n2 = jac.shape[1]
    t_try = np.empty((1, p))
    c_try = np.empty(1)
    a_try = np.empty((1, amps.shape[1]), np.complex128)
    r_try = np.empty((1, resid.shape[1]), np.complex128)
    s_try = np.empty((1, n2))
    stack = np.empty((1, n2))
    jtj = np.empty((p, p))
    jtr = np.empty(p)
    lhs = np.empty((p, p))
    ws = _vp_workspace(x.shape[0], t_n)
    _vp_samples(x, fs, ws)
    for s in range(theta0.shape[0]):
        for i in range(p):
            theta[s, i] = min(max(theta0[s, i], lo[i]), hi[i])
        th, am, jc = theta[s : s + 1], amps[s : s + 1], jac[s : s + 1]
        ur, rank = _vp_point(
            th, 0, t_n, carrier, slope, fs, light, cost[s : s + 1], am, resid[s : s + 1],
            stack, ws,
        )
        if max_iter > 0 or need_jac:
            _vp_jacobian(th, 0, t_n, carrier, slope, light, am, jc, ws, ur, rank)
        lam = 1e-3
        nu = 2.0
        fresh = True  # theta moved: the sums are rebuilt (a rejected trial changes lam only)
        for it in range(max_iter):
            if fresh:
                _gauss_newton_sums(jac[s], stack[0], jtj, jtr)
            for i in range(p):
                for j in range(p):
                    lhs[i, j] = jtj[i, j]
                lhs[i, i] += lam * max(jtj[i, i], 1e-300)
            step, ok_solve = _solve(lhs, jtr)
            if not ok_solve:
                step = np.linalg.pinv(lhs) @ jtr
            moved = 0.0
            for i in range(p):
                t_try[0, i] = min(max(theta[s, i] - step[i], lo[i]), hi[i])
                moved = max(moved, abs(t_try[0, i] - theta[s, i]))
            ur, rank = _vp_point(
                t_try, 0, t_n, carrier, slope, fs, light, c_try, a_try, r_try, s_try, ws
            )
            ok = c_try[0] < cost[s]
            gain = cost[s] - c_try[0]
            pred = 0.0
            for i in range(p):
                st = t_try[0, i] - theta[s, i]
                pred -= 2.0 * st * jtr[i]
                for j in range(p):
                    pred -= st * jtj[i, j] * (t_try[0, j] - theta[s, j])
            rho = gain / pred if pred > 0 else 0.0
            fresh = ok
            if ok:
                theta[s] = t_try[0]
                cost[s] = c_try[0]
                amps[s] = a_try[0]
                resid[s] = r_try[0]
                stack[0] = s_try[0]
                lam *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
                nu = 2.0
            else:
                lam *= nu
                nu *= 2.0
            stop = lm_stopped(moved, tol, gain, ftol, cost[s], lam)
            last = stop or it == max_iter - 1
            if ok and (need_jac or not last):  # the workspace holds the trial's columns
                _vp_jacobian(th, 0, t_n, carrier, slope, light, am, jc, ws, ur, rank)
            if stop:
                break


@_accel.kernel
def _inverse_gram(jac, out):  # pragma: no cover - numba
    """``(J^T J)^-1`` of ``J`` (M, P) into ``out`` (P, P); False if singular or non-finite.

    ``J^T J`` by the LM's :func:`_gauss_newton_sums`, then Gaussian elimination with
    partial pivoting per unit column (``_linalg_kernel.solve_small``): a 4 x 4 system is too
    small for LAPACK's call overhead, which would cost more than the whole inverse.
    """
    m_n, p = jac.shape
    g = np.empty((p, p))
    _gauss_newton_sums(jac, np.zeros(m_n), g, np.empty(p))  # J^T J (the LM's own sums)
    e = np.zeros(p)
    for c in range(p):
        for i in range(p):
            e[i] = 0.0
        e[c] = 1.0
        x, ok = _solve(g, e)
        if not ok:
            return False
        for i in range(p):
            out[i, c] = x[i]
    return True
