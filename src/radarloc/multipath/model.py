"""The multipath model and its least-squares fit: variable projection with LM.

Each target contributes ``a_1 e(AB) + a_2 e((AB + ACB)/2) + a_3 e(ACB)`` to the beat
signal, ``e(r)`` the beat tone of range ``r`` (Laribi 2017 eqs 1-6, with the exact echo
ranges): the amplitudes enter linearly and are projected out (Golub and Pereyra's
variable projection), the ranges ``theta = (AB..., ACB - AB...)`` are fitted by
Levenberg-Marquardt on the projected cost with Kaufman's Jacobian. For complex samples the
compiled kernels of :mod:`radarloc.multipath._vp_kernel` run the same computation.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .. import _accel
from ..constants import C
from ..waveform import FMCW
from . import _vp_kernel as _k

__all__ = ["covariance", "fit", "vp_eval", "vp_lm", "Projection", "project_out"]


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


class Projection(NamedTuple):
    """:func:`vp_eval`'s answer at each of S parameter rows."""

    #: (S,) residual energy.
    cost: np.ndarray
    #: (S, 3T) the least-squares echo amplitudes (direct, mixed, double of each target).
    amplitudes: np.ndarray
    #: (S, N) the residual, the data less their projection on the targets' echoes.
    residual: np.ndarray
    #: (S, m) the residual stacked real (``[Re r, Im r]`` for complex data).
    stacked: np.ndarray
    #: (S, m, 2T) Kaufman's Jacobian, or None where not asked for.
    jacobian: np.ndarray | None


def vp_eval(
    w: FMCW, x: np.ndarray, theta: np.ndarray, t_n: int, *, real: bool = False,
    jac: bool = False,
) -> Projection:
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
        _k._vp_complex_rows(
            np.ascontiguousarray(x, np.complex128), np.ascontiguousarray(theta, float), t_n,
            float(w.carrier), float(w.slope), float(w.sample_rate), float(C),
            cost, amps, resid, stack, j_stack, bool(jac),
        )
        return Projection(cost, amps, resid, stack, j_stack if jac else None)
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
        return Projection(cost, amps, resid, stack, None)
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
    return Projection(cost, amps, resid, stack, j_stack)


def project_out(w: FMCW, x: np.ndarray, direct: np.ndarray, spread: np.ndarray) -> np.ndarray:
    """``x`` (N,) less its projection on the echoes of targets at ``direct``, ``spread``.

    Each target's three echoes (``AB``, ``AB + dr / 2``, ``AB + dr``; metres, (T,) each) with
    their least-squares amplitudes: what the other targets leave of the data, for one to be
    searched or refitted against.
    """
    theta = np.concatenate((np.asarray(direct, float), np.asarray(spread, float)))[None, :]
    return vp_eval(w, x, theta, theta.shape[1] // 2).residual[0]


def vp_lm(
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
    :data:`~radarloc.multipath._vp_kernel.LM_MAX_DAMPING` (:func:`lm_stopped`, the rule the
    compiled path shares). Returns ``theta, cost, amps, resid, J`` per row (``J`` None
    unless ``need_jac``: the compiled path then forms no Jacobian it would not step with).
    """
    if not real and _accel.available():
        rows, p = theta0.shape
        n = x.shape[-1]
        theta = np.empty((rows, p))
        cost = np.empty(rows)
        amps = np.empty((rows, 3 * t_n), np.complex128)
        resid = np.empty((rows, n), np.complex128)
        jac = np.empty((rows, 2 * n, p))
        _k._vp_lm_complex(
            np.ascontiguousarray(x, np.complex128), np.ascontiguousarray(theta0, float), t_n,
            np.asarray(lo, float), np.asarray(hi, float), int(max_iter),
            float(xtol * w.range_resolution), float(ftol), float(w.carrier), float(w.slope),
            float(w.sample_rate), float(C), bool(need_jac), theta, cost, amps, resid, jac,
        )
        return theta, cost, amps, resid, (jac if need_jac else None)
    theta = np.clip(theta0, lo, hi).astype(float)
    cost, amps, resid, stack, jac = vp_eval(w, x, theta, t_n, real=real, jac=True)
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
        c_new, a_new, r_new, s_new, j_new = vp_eval(w, x, trial, t_n, real=real, jac=True)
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
        stop = _accel.plain(_k.lm_stopped)(moved, tol, gain, ftol, cost[live], lam[live])
        live = live[~stop]
    return theta, cost, amps, resid, (jac if need_jac else None)


def fit(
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
    theta, _, amps, resid, jac = vp_lm(
        w, x, theta0[None, :], t_n, lo, hi, real, max_iter=max_iter, xtol=1e-8, ftol=1e-12
    )
    return theta[0], amps[0], resid[0], jac[0]


def covariance(jac: np.ndarray, s2: float) -> np.ndarray:
    """``s2 (J^T J)^-1``, NaN where ``J^T J`` is singular (the Fisher information's inverse)."""
    p = jac.shape[1]
    if _accel.available():
        inv = np.empty((p, p))
        if _k._inverse_gram(np.ascontiguousarray(jac, float), inv):
            return s2 * inv
        return np.full((p, p), np.nan)
    try:
        return s2 * np.linalg.inv(jac.T @ jac)
    except np.linalg.LinAlgError:
        return np.full((p, p), np.nan)
