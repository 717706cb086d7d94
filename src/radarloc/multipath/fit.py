"""Model-based multipath height: fit the three-echo pattern, exact flat-ground geometry.

Each target contributes ``a_1 e(AB) + a_2 e((AB + ACB)/2) + a_3 e(ACB)`` to the beat
signal, ``e(r)`` the beat tone of range ``r``; the amplitudes are free (unknown ground
reflection, antenna pattern and RCS), the two ranges per target are fitted jointly by
variable projection, and the height follows exactly from ``ACB^2 - AB^2 = 4 h_s h_t``.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import scipy.fft

from .. import _accel
from .._accel import gram_schmidt as _gram_schmidt
from .._accel import jacobi_svd as _jacobi_svd
from .._accel import solve_small as _solve
from .._validation import as_float, frozen
from ..constants import C
from ..errors import ValidationError
from ..results import HeightResult, HeightStatus
from ..spectral._common import as_samples, unit_peak
from ..spectral.peaks import _cached_window, _parabola, _peak_mask, _profile, median_last
from ..waveform import FMCW
from .finder import integrate_frames
from .geometry import _exact_height, _ground_distance

__all__ = ["fit_multipath", "height_finder", "detect_targets"]


def _tones(w: FMCW, ranges: np.ndarray, n: int) -> np.ndarray:
    """Beat tones of ranges (..., E) over ``n`` samples, shape (..., n, E).

    The exact beat phase ``f0 tau - S tau^2 / 2`` is included, so a fitted amplitude is the
    echo's own complex amplitude.
    """
    tau = 2.0 * ranges / C
    t = np.arange(n) / w.sample_rate
    phase = w.carrier * tau - 0.5 * w.slope * tau**2
    return np.exp(2j * np.pi * (phase[..., None, :] + w.slope * tau[..., None, :] * t[:, None]))


def _model_parts(
    w: FMCW, theta: np.ndarray, t_n: int, n: int, real: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Columns, their range derivatives and each column's weights for batched ``theta``.

    ``theta`` (S, 2T) = (AB..., ACB - AB...). Returns the complex tones ``e`` (S, n, 3T),
    ``de/drho`` (S, n, 3T) and ``alpha`` (3,): column ``c = 3 t + i`` lies at range
    ``AB_t + alpha_i dr_t``.
    """
    r1, dr = theta[:, :t_n], theta[:, t_n:]
    alpha = np.array([0.0, 0.5, 1.0])
    rho = (r1[..., None] + alpha * dr[..., None]).reshape(theta.shape[0], 3 * t_n)
    e = _tones(w, rho, n)  # (S, n, 3T)
    tau = 2.0 * rho / C
    ts = np.arange(n) / w.sample_rate
    # d phase / d rho of f0 tau - S tau^2 / 2 + S tau t, times 2j pi
    rate = (2.0 / C) * (w.carrier - w.slope * tau[:, None, :] + w.slope * ts[:, None])
    return e, 2j * np.pi * rate * e, alpha


def _vp_eval(
    w: FMCW, x: np.ndarray, theta: np.ndarray, t_n: int, real: bool, jac: bool
) -> tuple[np.ndarray, ...]:
    """Variable projection at batched ``theta`` (S, 2T): cost, amplitudes, residual, J.

    Amplitudes are the least-squares ones (pseudo-inverse, rcond 1e-10); ``J`` (S, m, 2T)
    is Kaufman's Jacobian ``-P_perp (dV/dtheta) a`` of the real-stacked residual (``[Re r,
    Im r]`` for complex data), the Gauss-Newton matrix of separable least squares and the
    Fisher information's form for the covariance.
    """
    n = x.shape[-1]
    if not real and _accel.available():
        rows = theta.shape[0]
        cost = np.empty(rows)
        amps = np.empty((rows, 3 * t_n), np.complex128)
        resid = np.empty((rows, n), np.complex128)
        stack = np.empty((rows, 2 * n))
        j_stack = np.empty((rows, 2 * n, 2 * t_n) if jac else (1, 1, 1))
        _vp_complex_rows(
            np.ascontiguousarray(x, np.complex128), np.ascontiguousarray(theta, float), t_n,
            float(w.carrier), float(w.slope), float(w.sample_rate), float(C),
            cost, amps, resid, stack, j_stack, bool(jac),
        )  # fmt: skip
        return cost, amps, resid, stack, (j_stack if jac else None)
    e, de, alpha = _model_parts(w, theta, t_n, n, real)
    v = np.concatenate([e.real, -e.imag], axis=-1) if real else e
    u, sv, vh = np.linalg.svd(v, full_matrices=False)
    keep = sv > 1e-10 * sv[:, :1]
    inv = np.where(keep, 1.0 / np.where(keep, sv, 1.0), 0.0)
    uk = u * keep[:, None, :]
    ukh = np.conj(np.swapaxes(uk, 1, 2))  # (S, k, n)
    uhx = ukh @ x  # (S, k)
    lin = ((np.conj(np.swapaxes(vh, 1, 2)) * inv[:, None, :]) @ uhx[..., None])[..., 0]
    resid = x - (uk @ uhx[..., None])[..., 0]
    stack = resid if real else np.concatenate([resid.real, resid.imag], axis=-1)
    cost = (stack * stack).sum(axis=-1)
    amps = lin[:, : 3 * t_n] + 1j * lin[:, 3 * t_n :] if real else lin
    if not jac:
        return cost, amps, resid, stack, None
    # d(model)/d theta_j: sum over the target's three columns of (d rho_c / d theta_j) e'_c A_c
    contrib = (de * amps[:, None, :]).reshape(theta.shape[0], n, t_n, 3)
    d_r1 = contrib.sum(axis=-1)  # (S, n, T)
    d_dr = (contrib * alpha).sum(axis=-1)
    dm = np.concatenate([d_r1, d_dr], axis=-1)  # (S, n, 2T)
    if real:
        dm = dm.real
    proj = dm - uk @ (ukh @ dm)
    jm = -proj
    j_stack = jm if real else np.concatenate([jm.real, jm.imag], axis=1)
    return cost, amps, resid, stack, j_stack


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
    )  # fmt: skip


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
    (:func:`radarloc._accel.tall_svd`'s parts) stay factored: the projection onto the kept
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
    different sums no longer wait for each other (a strict-order sum is one dependent
    chain: 2.5-4x the time). One target (P = 2, the grid starts' refinement) in registers.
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
        )  # fmt: skip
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
            )  # fmt: skip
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
            stop = moved < tol or abs(gain) <= ftol * cost[s] or lam > 1e10
            last = stop or it == max_iter - 1
            if ok and (need_jac or not last):  # the workspace holds the trial's columns
                _vp_jacobian(th, 0, t_n, carrier, slope, light, am, jc, ws, ur, rank)
            if stop:
                break


def _vp_lm(
    w: FMCW,
    x: np.ndarray,
    theta0: np.ndarray,
    t_n: int,
    lo: np.ndarray,
    hi: np.ndarray,
    real: bool,
    *,
    max_iter: int,
    xtol: float,
    ftol: float = 1e-15,
    need_jac: bool = True,
) -> tuple[np.ndarray, ...]:
    """Levenberg-Marquardt on the projected cost from each start in ``theta0`` (S, 2T).

    Steps are clipped to the bounds ``[lo, hi]``; damping follows Nielsen's gain-ratio
    rule. A row stops when its step is below ``xtol`` times the range resolution, when a
    step changes the cost by less than ``ftol`` of it, or when the damping has grown past
    1e10. Returns
    ``theta, cost, amps, resid, J`` per row (``J`` None unless ``need_jac``: the compiled
    path then forms no Jacobian it would not step with).
    """
    if not real and _accel.available():
        rows, p = theta0.shape
        n = x.shape[-1]
        theta = np.empty((rows, p))
        cost = np.empty(rows)
        amps = np.empty((rows, 3 * t_n), np.complex128)
        resid = np.empty((rows, n), np.complex128)
        jac = np.empty((rows, 2 * n, p))
        _vp_lm_complex(
            np.ascontiguousarray(x, np.complex128), np.ascontiguousarray(theta0, float), t_n,
            np.asarray(lo, float), np.asarray(hi, float), int(max_iter),
            float(xtol * w.range_resolution), float(ftol), float(w.carrier), float(w.slope),
            float(w.sample_rate), float(C), bool(need_jac), theta, cost, amps, resid, jac,
        )  # fmt: skip
        return theta, cost, amps, resid, (jac if need_jac else None)
    theta = np.clip(theta0, lo, hi).astype(float)
    cost, amps, resid, stack, jac = _vp_eval(w, x, theta, t_n, real, True)
    lam = np.full(theta.shape[0], 1e-3)
    nu = np.full(theta.shape[0], 2.0)
    live = np.arange(theta.shape[0])
    eye = np.eye(theta.shape[1])
    tol = xtol * w.range_resolution
    for _ in range(max_iter):
        if live.size == 0:
            break
        jl = jac[live]
        jlt = np.swapaxes(jl, 1, 2)
        jtj = jlt @ jl
        jtr = (jlt @ stack[live][..., None])[..., 0]
        diag = np.maximum(np.einsum("sii->si", jtj), 1e-300)
        lhs = jtj + (lam[live, None] * diag)[..., None] * eye
        try:
            step = -np.linalg.solve(lhs, jtr[..., None])[..., 0]
        except np.linalg.LinAlgError:
            step = -np.einsum("sij,sj->si", np.linalg.pinv(lhs), jtr)
        trial = np.clip(theta[live] + step, lo, hi)
        c_new, a_new, r_new, s_new, j_new = _vp_eval(w, x, trial, t_n, real, True)
        ok = c_new < cost[live]
        gain = cost[live] - c_new
        moved = np.abs(trial - theta[live]).max(axis=-1)
        # gain ratio against the linear model's predicted fall, for Nielsen's damping update
        st = trial - theta[live]
        pred = -2.0 * np.einsum("si,si->s", st, jtr) - np.einsum("si,sij,sj->s", st, jtj, st)
        rho = np.where(pred > 0, gain / np.where(pred > 0, pred, 1.0), 0.0)
        rows = live[ok]
        theta[rows], cost[rows], amps[rows] = trial[ok], c_new[ok], a_new[ok]
        resid[rows], stack[rows], jac[rows] = r_new[ok], s_new[ok], j_new[ok]
        shrink = np.maximum(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
        lam[live] = np.where(ok, lam[live] * shrink, lam[live] * nu[live])
        nu[live] = np.where(ok, 2.0, 2.0 * nu[live])
        # converged: a step below tolerance or a cost change within ftol (either sign: at
        # the optimum a step only changes the cost by rounding)
        flat = np.abs(gain) <= ftol * cost[live]
        stop = (moved < tol) | flat | (lam[live] > 1e10)
        live = live[~stop]
    return theta, cost, amps, resid, (jac if need_jac else None)


def _fit(
    w: FMCW,
    x: np.ndarray,
    theta0: np.ndarray,
    t_n: int,
    spread: float,
    real: bool,
    max_iter: int = 100,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Least-squares fit of ``theta`` = (AB..., dr...); (theta, amplitudes, residual, jac).

    ``max_iter=0`` evaluates the start.
    """
    lo = np.zeros(2 * t_n)
    hi = np.full(2 * t_n, np.inf)
    hi[t_n:] = np.nextafter(1.5 * spread, 0)
    theta, _, amps, resid, jac = _vp_lm(
        w, x, theta0[None, :], t_n, lo, hi, real, max_iter=max_iter, xtol=1e-8, ftol=1e-12
    )
    return theta[0], amps[0], resid[0], jac[0]


def _plausible(a: object, a_ref: float) -> bool:
    """Two-ray sanity of one target's (direct, mixed, double) amplitudes.

    No echo may exceed ``30 a_ref`` (``a_ref`` the strongest peak of the windowed profile):
    such echoes cancel each other, fitting noise with near-coincident tones. (Real echoes
    can exceed ``a_ref`` several times where the direct and ground paths interfere
    destructively, so the bound is loose.) And the mixed echo may not be much
    weaker than the two-ray model's ``|a_mid|^2 = 4 |a_direct| |a_double|`` predicts (a
    factor 10 in power is allowed for antenna patterns and noise): that pattern is a fit
    shifted by one echo.
    """
    a0, a1, a2 = map(abs, a.tolist() if isinstance(a, np.ndarray) else a)  # no numpy arithmetic
    lim = 30 * a_ref
    if a0 > lim or a1 > lim or a2 > lim:  # a NaN fails the test below
        return False
    return bool(a1**2 >= 0.1 * 4 * a0 * a2)


def _grid_numpy(
    ext: np.ndarray, k1: np.ndarray, off: np.ndarray, ginv: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Grid gains ``p^H G^-1 p`` (K1, B) and their 8-neighbour local maxima (numpy path)."""
    p = [ext[k1[:, None] + off[None, :, i]] for i in range(3)]  # 3 x (K1, B)
    # p^H G^-1 p with G^-1 Hermitian: diagonal terms plus twice the real upper triangle
    gain = np.zeros(p[0].shape)
    for i in range(3):
        gain += ginv[:, i, i].real * (p[i].real ** 2 + p[i].imag ** 2)
        for j in range(i + 1, 3):
            gain += 2.0 * (p[i].conj() * (ginv[:, i, j] * p[j])).real
    pad = np.pad(gain, 1, constant_values=-np.inf)
    core = pad[1:-1, 1:-1]
    peak = np.ones_like(core, bool)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di or dj:
                peak &= core >= pad[1 + di : pad.shape[0] - 1 + di, 1 + dj : pad.shape[1] - 1 + dj]
    return gain, peak


@_accel.kernel
def _grid_row(p0r, p0i, p1r, p1i, p2r, p2i, q0, q1, q2, ginv, row):  # pragma: no cover
    """``row[a] = p^H G^-1 p`` with ``p_i = (p_ir + j p_ii)[a]`` (one ``b`` of the grid).

    Real arithmetic, ``Re(conj(p) (g q)) = p.re x.re + p.im x.im``; its own function on
    contiguous slices, so that the loop vectorises without aliasing doubts (2.4x against
    indexing one window at three offsets). ``q_i = |p_i|^2`` (the window's powers, formed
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
        )  # fmt: skip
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


@functools.lru_cache(maxsize=32)
def _grid_offsets(bmax: int) -> tuple[np.ndarray, np.ndarray]:
    """Grid spreads ``b`` (B,) and the three tones' offsets ``(0, b/2, b)`` (B, 3).

    ``b`` are the even padded bins up to ``bmax`` (both read-only).
    """
    b = np.arange(0, bmax + 1, 2)
    off = np.stack([np.zeros_like(b), b // 2, b], axis=-1)
    b.setflags(write=False)
    off.setflags(write=False)
    return b, off


@functools.lru_cache(maxsize=32)
def _inverse_grams(n: int, m: int, bmax: int) -> np.ndarray:
    """Inverse Grams (B, 3, 3) of three tones at padded-bin offsets ``(0, b/2, b)``.

    ``G[i, k] = d[(o_k - o_i) mod m]`` with ``d[j] = sum_n exp(2j pi j n / m)`` (Dirichlet
    kernel): they depend on the waveform only, not on the data (read-only).
    """
    b = np.arange(0, bmax + 1, 2)
    d = np.fft.fft(np.ones(n), m).conj()
    off = np.stack([np.zeros_like(b), b // 2, b], axis=-1)
    gram = d[(off[:, None, :] - off[:, :, None]) % m]
    out = np.linalg.pinv(gram, rcond=1e-10, hermitian=True)
    out.setflags(write=False)
    return out


# LM steps refining each grid start before one is chosen (the joint fit then polishes it):
# 6 chose the same start as 10 in all of 3500 random frames (benchmarks/start_steps_study.py,
# 1-2 targets, 5-30 dB, down to 5 cm apart), 5 in all but one (then worse); with 3 targets or
# real samples 3 of 600 changed, none farther from the truth; ~0.4 ms a frame
_START_STEPS = 6


def _grid_init(
    y: np.ndarray, w: FMCW, guess: float, spread: float, n_start: int = 4
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Best ``(AB, ACB - AB)`` of one target on a fine grid, by FFT and closed-form Grams.

    With free complex amplitudes the projected cost of three tones at normalised frequencies
    ``nu, nu + b/2, nu + b`` is ``|y|^2 - p^H G^-1 p``: ``p`` are DTFT values of ``y`` (one
    16x zero-padded FFT) and the Gram ``G`` depends only on ``b`` (Dirichlet kernel). The
    grid spans +- 1.5 resolution cells around ``guess`` in ``AB`` and ``[0, spread]`` in
    ``ACB - AB`` with steps of 1/16 and 1/8 cell. The ``n_start`` best grid optima are
    refined (one batch); returns their ``(AB, ACB - AB)`` (S, 2), projected costs ``|y -
    V a|^2`` (S,) and least-squares amplitudes (S, 3).
    """
    n = y.shape[-1]
    m = 16 * n
    yf = scipy.fft.fft(y, m)  # p_i = e_i^H y for e_i = exp(2j pi nu_i n), nu_i = k_i / m
    per_m = (w.sample_rate / m) * C / (2.0 * w.slope)  # metres per padded bin (range_from_beat)
    k0 = int(round(guess / per_m))
    bmax = max(2, 2 * int(np.ceil(spread / per_m / 2)))
    # the guess is the group's strongest peak: direct, mixed or (rarely) double echo, so
    # AB lies from a whole spread below it to 1.5 cells (16 bins a cell) above
    k1 = np.arange(k0 - bmax - 24, k0 + 25) % m
    b, off = _grid_offsets(bmax)  # (B,), (B, 3)
    ginv = _inverse_grams(n, m, bmax)
    if _accel.available():
        best = np.empty((2, n_start), np.int64)
        # bins k1[0] .. k1[-1] + bmax in order (k1 is consecutive modulo m): a slice unless
        # the window wraps around
        width = k1.size + bmax + 1
        lo_k = int(k1[0])
        sel = yf[lo_k : lo_k + width] if lo_k + width <= m else yf[(lo_k + np.arange(width)) % m]
        win = np.empty((2, sel.size))
        win[0], win[1] = sel.real, sel.imag
        found = _grid_compiled(
            win, off, ginv, np.empty((b.size, k1.size)), n_start, best[0], best[1]
        )
        ii, jj = best[0, :found], best[1, :found]
    else:
        # p_i = yf[k1 + off_i] (the spectrum extended circularly: no modulo per grid point)
        ext = np.concatenate([yf, yf[: bmax + 1]])
        gain, peak = _grid_numpy(ext, k1, off, ginv)
        ii, jj = np.nonzero(peak)
        order = np.argsort(-gain[ii, jj], kind="stable")[:n_start]
        ii, jj = ii[order], jj[order]
    starts = np.empty((ii.size, 2))
    starts[:, 0], starts[:, 1] = k1[ii] * per_m, b[jj] * per_m
    # a start for the joint fit (which polishes to 1e-8 of a cell): all candidates at once
    lo, hi = np.zeros(2), np.array([np.inf, np.nextafter(1.5 * spread, 0)])
    theta, cost, amps = _vp_lm(
        w, y, starts.reshape(-1, 2), 1, lo, hi, False, max_iter=_START_STEPS, xtol=1e-5,
        ftol=1e-9, need_jac=False,
    )[:3]
    return theta, cost, amps


@functools.lru_cache(maxsize=32)
def _range_axis(w: FMCW, m: int) -> np.ndarray:
    """``w.range_axis(m)``, once per waveform and length (read-only)."""
    r = w.range_axis(m)
    r.setflags(write=False)
    return r


def detect_targets(
    x: object,
    waveform: FMCW,
    *,
    min_range: float = 0.4,
    pfa: float = 1e-4,
    max_spread: float = 1.0,
    dynamic_range_db: float = 30.0,
) -> np.ndarray:
    """Direct-echo range guesses, one per target: clusters of peaks above the threshold.

    Peaks of the Hann-windowed, 4x zero-padded profile above :func:`adaptive_threshold` and
    within ``dynamic_range_db`` of the strongest peak (Hann sidelobes are 31 dB down) are
    grouped when closer than ``max_spread`` metres (the spread ``ACB - AB`` of one target's
    echoes); each group's strongest peak is returned (the direct echo or one of the ground
    echoes; :func:`fit_multipath` searches the direct range below it).

    Parameters
    ----------
    x : array_like, shape (N,)
        One integrated chirp of beat samples.
    waveform : FMCW
    min_range, pfa, max_spread, dynamic_range_db
        Peaks nearer than ``min_range`` (metres) are ignored; ``pfa`` is the false-alarm
        probability per cell of the threshold.
    """
    if not isinstance(waveform, FMCW):
        raise ValidationError(f"waveform must be an FMCW, got {type(waveform).__name__}")
    xs = as_samples(x, min_samples=1)
    if xs.ndim != 1:
        raise ValidationError(f"x must be one chirp of samples (1-D), got shape {xs.shape}")
    q = float(as_float("pfa", pfa))
    if not 0 < q < 1:
        raise ValidationError(f"pfa={pfa!r} must lie in (0, 1)")
    _check_kind(xs, waveform)
    return _detect(
        xs,
        waveform,
        float(as_float("min_range", min_range, nonnegative=True)),
        q,
        float(as_float("max_spread", max_spread, nonnegative=True)),
        float(as_float("dynamic_range_db", dynamic_range_db, positive=True)),
    )[0]


def _hann_power(xs: np.ndarray, m: int) -> np.ndarray:
    """``|range_profile(xs, window='hann', n_fft=m)|^2`` of validated samples (a new array)."""
    prof = _profile(xs, _cached_window("hann", xs.shape[-1]), m)
    return prof.real**2 + prof.imag**2


def _detect(
    xs: np.ndarray, w: FMCW, min_range: float, pfa: float, max_spread: float, dyn: float
) -> tuple[np.ndarray, float]:
    """:func:`detect_targets` of validated samples (1-D, finite); also ``a_ref``.

    ``a_ref`` is the strongest magnitude of the Hann profile of ``xs`` scaled to a peak
    sample magnitude of 1 (what :func:`fit_multipath` compares amplitudes with).
    """
    if xs.size == 0 or (xs == xs[0]).all():  # a constant: nothing but zero range
        return np.zeros(0), 0.0
    xs = unit_peak(xs[None, :])[0][0]  # powers of huge or tiny samples overflow: peak 1
    m = 4 * xs.shape[-1]
    spec = _hann_power(xs, m)
    a_ref = math.sqrt(float(spec.max()))
    ranges = _range_axis(w, m)  # (non-negative beats only for a real one)
    if not w.complex_beat:
        spec = spec[: m // 2 + 1]
    spec[ranges < min_range] = 0.0
    # noise from the unpadded bins (padding correlates neighbours, the median does not care)
    cells = spec[::4][spec[::4] > 0]
    if cells.size == 0:
        return np.zeros(0), a_ref
    # adaptive_threshold (median noise) and the dynamic range below the strongest peak
    thr = max(
        float(-np.log(pfa) * (median_last(cells)[0] / np.log(2.0))),
        float(spec.max()) * 10 ** (-dyn / 10),
    )
    # local maxima above the threshold (find_peaks, not circular), the 64 highest
    idx = np.flatnonzero(_peak_mask(spec, False) & (spec > thr))
    k = min(64, spec.size // 3)
    if idx.size > k:
        idx = np.sort(idx[np.argsort(-spec[idx], kind="stable")[:k]])
    if idx.size == 0:
        return np.zeros(0), a_ref
    # parabolic_interpolation(spec, idx, log=True, circular=False)
    last = spec.size - 1
    delta, _ = _parabola(
        spec[idx],
        spec[np.maximum(idx - 1, 0)],
        spec[np.minimum(idx + 1, last)],
        (idx == 0) | (idx == last),
        True,
    )
    pos = idx + delta
    r = np.interp(pos, np.arange(ranges.size), ranges)
    pk = spec[idx].tolist()
    rs = r.tolist()
    out, lead, best, best_p = [], rs[0], rs[0], pk[0]
    for v, q in zip(rs[1:], pk[1:], strict=True):
        if v - lead <= max_spread:  # same group: keep its strongest peak (the first of ties)
            if q > best_p:
                best, best_p = v, q
        else:
            out.append(best)
            lead, best, best_p = v, v, q
    out.append(best)
    return np.array(out), a_ref


def fit_multipath(
    x: object,
    waveform: FMCW,
    *,
    sensor_height: float,
    direct_guess: object,
    max_spread: float = 1.0,
) -> HeightResult:
    """Fit each target's direct, mixed and double-bounce echoes jointly; exact heights.

    Parameters
    ----------
    x : array_like, shape (samples_per_chirp,)
        One integrated chirp of beat samples (complex, or real: then its analytic part is
        fitted after removing negative frequencies).
    waveform : FMCW
    sensor_height : float
        ``h_s``, metres.
    direct_guess : array_like, shape (T,)
        Strongest-peak ranges of the ``T`` targets (:func:`detect_targets`), metres: the
        direct range is searched from ``max_spread`` below to 1.5 cells above each.
    max_spread : float
        Largest ``ACB - AB`` searched, metres (``4 h_s h_max / (AB + ACB)``).

    Returns
    -------
    HeightResult
        ``method='exact'``; ``height_std`` from the Gauss-Newton covariance of the fit
        (noise estimated from the residual) propagated through the exact formula; status
        ``merged`` where the fitted spread is below a tenth of its own standard deviation.

    Notes
    -----
    Initialisation: for each target in turn (the others' current models subtracted) a grid
    over ``AB`` (see ``direct_guess``, 1/16 cell steps) and
    ``ACB - AB`` (0 to ``max_spread``, 1/8 cell steps) minimises the projected residual;
    the best few grid optima are refined (together, as one batch), and the cheapest whose
    amplitudes pass the two-ray sanity check (``_plausible``) is kept; then all targets are
    refined together with ``ACB >= AB``, each refinement Levenberg-Marquardt on the
    variable-projection cost with Kaufman's analytic Jacobian (the amplitudes projected out;
    earlier versions ran SciPy's trust-region solver on finite differences, the same optima
    at several times the cost). The check rules out fits a free model can
    prefer at low SNR (the pattern shifted by one echo, or near-cancelling huge
    amplitudes); a continuous fit
    of the constrained two-ray amplitudes ``(a, 2 a beta, a beta^2)`` was tried and slid into
    such degenerate solutions, so the amplitudes stay free. The
    residual's variance gives the noise level, so no SNR is needed.
    """
    w = waveform
    if not isinstance(w, FMCW):
        raise ValidationError(f"waveform must be an FMCW, got {type(w).__name__}")
    hs = float(as_float("sensor_height", sensor_height, positive=True))
    guess = as_float("direct_guess", direct_guess, nonnegative=True).reshape(-1)
    spread = float(as_float("max_spread", max_spread, positive=True))
    xs = np.asarray(x)
    if xs.shape != (w.samples_per_chirp,):
        raise ValidationError(
            f"x must be one chirp of {w.samples_per_chirp} samples, got shape {xs.shape}"
        )
    if not np.isfinite(xs).all():
        raise ValidationError("x must be finite")
    return _fit_targets(xs, w, hs, guess, spread, None)


@_accel.kernel
def _inverse_gram(jac, out):  # pragma: no cover - numba
    """``(J^T J)^-1`` of ``J`` (M, P) into ``out`` (P, P); False if singular or non-finite.

    ``J^T J`` by the LM's :func:`_gauss_newton_sums`, then Gaussian elimination with
    partial pivoting per unit column (``_accel.solve_small``):
    LAPACK's ``inv`` called once a frame cost ~30 us here, mostly cold code paths.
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


def _covariance(jac: np.ndarray, s2: float) -> np.ndarray:
    """``s2 (J^T J)^-1``, NaN where ``J^T J`` is singular (the Fisher information's inverse)."""
    p = jac.shape[1]
    if _accel.available():
        inv = np.empty((p, p))
        if _inverse_gram(np.ascontiguousarray(jac, float), inv):
            return s2 * inv
        return np.full((p, p), np.nan)
    try:
        return s2 * np.linalg.inv(jac.T @ jac)
    except np.linalg.LinAlgError:
        return np.full((p, p), np.nan)


def _fit_targets(
    xs: np.ndarray, w: FMCW, hs: float, guess: np.ndarray, spread: float, a_ref: float | None
) -> HeightResult:
    """:func:`fit_multipath` of validated arguments.

    ``a_ref`` is :func:`_detect`'s (the same profile of the same scaled samples, for a
    complex beat), or None: computed here.
    """
    n = xs.shape[0]
    real = not w.complex_beat
    # fitted at a peak magnitude of 1 (ranges and heights are scale-invariant; powers of
    # samples near the float range's ends would overflow), amplitudes scaled back
    xs, scale = unit_peak(xs[None, :])
    xs, unit = xs[0], float(scale[0])
    x_fit = xs.astype(np.float64 if real else np.complex128)
    if real:
        # grid search on the analytic signal (each real echo Re(A e) -> about the tone A e);
        # the final fit uses the exact real model
        spec = np.fft.fft(xs.astype(float))
        spec[n // 2 + 1 :] = 0.0
        spec[1 : (n + 1) // 2] *= 2.0
        xs = np.fft.ifft(spec)
    xs = xs.astype(np.complex128)
    t_n = guess.size
    if t_n == 0:
        empty = frozen(np.zeros(0))
        return HeightResult(
            empty,
            empty,
            empty,
            empty,
            empty,
            frozen(np.zeros((0, 3), complex)),
            frozen(np.zeros(0, np.int64)),
            "exact",
        )
    r1 = guess.copy()
    dr = np.zeros(t_n)
    if a_ref is None:
        a_ref = math.sqrt(float(_hann_power(xs, 4 * n).max()))
    # a second pass re-initialises each target against the others' first estimates; targets
    # whose echo groups lie more than 4 resolution cells apart barely interact (the joint
    # fit below removes what remains), so one pass does
    srt = sorted(guess.tolist())
    gap = min((b - a for a, b in zip(srt[:-1], srt[1:], strict=True)), default=np.inf)
    apart = t_n == 1 or gap > spread + 4 * w.range_resolution
    for _sweep in range(1 if apart else 2):
        for t in range(t_n):
            others = [k for k in range(t_n) if k != t]
            y = xs
            if others:
                # the residual of the others' projection (the VP evaluation: compiled)
                theta = np.concatenate((r1[others], dr[others]))[None, :]
                y = _vp_eval(w, xs, theta, len(others), False, False)[2][0]
            # the refined starts' own projected costs and amplitudes: plausible starts first
            # (two-ray amplitude pattern), then by cost
            starts, cost, amps = _grid_init(y, w, r1[t], spread)
            alist, clist = amps.tolist(), cost.tolist()  # a few numbers: Python's
            scored = [(not _plausible(alist[i], a_ref), clist[i], i) for i in range(len(clist))]
            r1[t], dr[t] = starts[min(scored)[2]]

    start = np.concatenate((r1, dr))
    theta, amps, resid, jac = _fit(w, x_fit, start, t_n, spread, real)
    alist = amps.tolist()
    if not all(_plausible(alist[3 * t : 3 * t + 3], a_ref) for t in range(t_n)):
        # the joint fit slid into near-cancelling echoes: keep the grid start
        theta, amps, resid, jac = _fit(w, x_fit, start, t_n, spread, real, max_iter=0)
    r1, dr = theta[:t_n], theta[t_n : 2 * t_n]
    n_lin = 6 * t_n  # real linear parameters
    dof = max((n if real else 2 * n) - theta.size - n_lin, 1)
    s2 = float(np.vdot(resid, resid).real) / dof
    cov = _covariance(jac, s2)
    acb = r1 + dr
    h = _exact_height(r1, acb, hs)
    # height_gradient's (g_AB, g_ACB) = (-AB, ACB) / (2 h_s); (AB, ACB) = (r1, r1 + dr):
    # d h / d(r1, dr) = (g_AB + g_ACB, g_ACB); target t's block of cov is rows and columns
    # t and t_n + t (theta has 2 t_n): diagonals of cov, all targets at once
    g1 = acb / (2 * hs)
    g0 = -r1 / (2 * hs) + g1
    diag = np.diagonal(cov)
    c00, c11 = diag[:t_n], diag[t_n:]
    c01, c10 = np.diagonal(cov, t_n), np.diagonal(cov, -t_n)
    with np.errstate(invalid="ignore", over="ignore"):  # non-finite blocks: NaN, not merged
        var = g0 * (c00 * g0 + c01 * g1) + g1 * (c10 * g0 + c11 * g1)
        finite = np.isfinite(c00) & np.isfinite(c01) & np.isfinite(c10) & np.isfinite(c11)
        h_std = np.where(finite, np.sqrt(np.maximum(var, 0.0)), np.nan)
        merged = np.isfinite(c11) & (dr < 0.1 * np.sqrt(np.maximum(c11, 0.0)))
    status = np.where(merged, int(HeightStatus.MERGED), int(HeightStatus.OK))
    return HeightResult(
        direct=frozen(r1),
        indirect=frozen(acb),
        height=frozen(h),
        height_std=frozen(h_std),
        ground_distance=frozen(_ground_distance(r1, h, hs)),
        amplitudes=frozen(amps.reshape(t_n, 3) * unit),
        status=frozen(status.astype(np.int64)),
        method="exact",
    )


def height_finder(
    samples: object,
    waveform: FMCW,
    *,
    sensor_height: float,
    min_range: float = 0.4,
    pfa: float = 1e-4,
    max_spread: float = 1.0,
) -> HeightResult:
    """Find targets and their heights: detect, fit three-echo patterns, exact geometry.

    Parameters
    ----------
    samples : array_like, shape (..., samples_per_chirp)
        Beat samples of one channel; every leading axis (frames, chirps) is integrated.
    waveform : FMCW
    sensor_height : float
        ``h_s`` above the ground, metres (see :func:`calibrate_sensor_height`).
    min_range, pfa, max_spread
        As :func:`detect_targets` and :func:`fit_multipath`.

    Returns
    -------
    HeightResult
        One entry per detected target, nearest first.

    Examples
    --------
    >>> import numpy as np
    >>> from radarloc.multipath import height_finder
    >>> from radarloc.simulation import Scene, Sensor, Scatterers, GroundPlane, fmcw_beat
    >>> from radarloc.waveform import FMCW
    >>> w = FMCW(carrier=77e9, bandwidth=3e9, chirp_duration=64e-6,
    ...          samples_per_chirp=256, sample_rate=4e6)
    >>> scene = Scene([Sensor((0, 0, 0.56))], Scatterers.point((0, 3.0, 0.9)),
    ...               ground=GroundPlane())
    >>> data = fmcw_beat(scene, w, frames=16, snr_db=20, rng=0)
    >>> r = height_finder(data.samples[:, 0], w, sensor_height=0.56)
    >>> abs(float(r.height[0]) - 0.9) < 0.01
    True
    """
    w = waveform
    if not isinstance(w, FMCW):
        raise ValidationError(f"waveform must be an FMCW, got {type(w).__name__}")
    x = integrate_frames(samples)
    if x.shape[-1] != w.samples_per_chirp:
        raise ValidationError(
            f"samples have {x.shape[-1]} per chirp; the waveform has {w.samples_per_chirp}"
        )
    _check_kind(x, w)
    if not np.isfinite(x).all():  # finite samples whose average overflows
        raise ValidationError("the frame average of samples must be finite")
    hs = float(as_float("sensor_height", sensor_height, positive=True))
    spread = float(as_float("max_spread", max_spread, positive=True))
    q = float(as_float("pfa", pfa))
    if not 0 < q < 1:
        raise ValidationError(f"pfa={pfa!r} must lie in (0, 1)")
    # detect_targets, then fit_multipath: their checks made here once, the profile's peak
    # passed on (a complex beat's fit compares amplitudes with the same profile)
    r_min = float(as_float("min_range", min_range, nonnegative=True))
    guess, a_ref = _detect(x, w, r_min, q, spread, 30.0)
    return _fit_targets(x, w, hs, guess, spread, a_ref if w.complex_beat else None)


def _check_kind(x: np.ndarray, w: FMCW) -> None:
    """Complex samples for a complex (I/Q) beat, real ones for a real beat."""
    if (x.dtype.kind == "c") != w.complex_beat:
        kind = "complex" if x.dtype.kind == "c" else "real"
        raise ValidationError(
            f"samples are {kind} but the waveform has complex_beat={w.complex_beat}"
        )
