"""RELAX's numpy path: tones, a component's samples, and the joint polish of all of them.

Shared by :mod:`.relax` (the cyclic estimator) and :mod:`._relax_restarts` (its subspace
restarts).
"""

from __future__ import annotations

import numpy as np

from ._relax_tones import _F_TOL


def _phasors(f: np.ndarray, n: int, sign: float = 1.0) -> np.ndarray:
    """``exp(sign 2j pi f k)`` for ``k = 0 .. n-1``, shape (*f.shape, n), by repeated products.

    A cumulative product costs a fraction of ``n`` complex exponentials; its relative error
    grows like ``k`` ulps (1e-12 at 4096 samples), far below any estimate's spread.
    """
    out = np.empty((*f.shape, n), np.complex128)
    out[..., 0] = 1.0
    if n > 1:
        out[..., 1:] = np.exp(sign * 2j * np.pi * f)[..., None]
        np.cumprod(out, axis=-1, out=out)
    return out


def _polish(
    y: np.ndarray, f: np.ndarray, a: np.ndarray, real: bool, iters: int = 30
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint Levenberg-Marquardt on all (f, a) of each row: the cost eq 9, all at once.

    RELAX's cyclic updates are coordinate descent on eq 9; for components closer than the
    resolution they crawl (hundreds of cycles). A joint Gauss-Newton step from the cyclic
    estimate goes to the same least-squares minimum quadratically. Steps only ever lower
    the cost, so the result is never worse than the cyclic one. Rows stop on their own when
    the frequency step is below 1e-13 cycles/sample or a trial changes the cost by rounding
    only (1e-14 relative, either sign): those rows are returned as settled (a stationary
    point of eq 9 in all parameters jointly), the others (damping past 1e8, or ``iters``
    used up) are not.
    """
    f, a = f.copy(), a.copy()
    b, k = f.shape
    n = np.arange(y.shape[-1])
    lam = np.full(b, 1e-3)
    r = y - _component(f, a, y.shape[-1], real)
    cost = np.einsum("bn,bn->b", r.conj(), r).real
    live = np.arange(b)
    settled = np.zeros(b, bool)
    eye = np.eye(3 * k)
    for _ in range(iters):
        fl, al, rl = f[live], a[live], r[live]
        e = _phasors(fl, y.shape[-1])  # (B', K, N)
        jac = np.concatenate([2j * np.pi * n * al[..., None] * e, e, 1j * e], axis=1)
        if real:
            jr, rr = 2.0 * jac.real, rl.real
        else:
            jr = np.concatenate([jac.real, jac.imag], axis=-1)
            rr = np.concatenate([rl.real, rl.imag], axis=-1)
        jtj = np.einsum("bin,bjn->bij", jr, jr)
        jtr = np.einsum("bin,bn->bi", jr, rr)
        diag = np.maximum(np.einsum("bii->bi", jtj), 1e-300)
        lhs = jtj + (lam[live, None] * diag)[..., None] * eye
        try:
            step = np.linalg.solve(lhs, jtr[..., None])[..., 0]
        except np.linalg.LinAlgError:  # coincident or vanished components: least norm
            step = np.einsum("bij,bj->bi", np.linalg.pinv(lhs), jtr)
        f_new = fl + step[:, :k]
        a_new = al + step[:, k : 2 * k] + 1j * step[:, 2 * k :]
        r_new = y[live] - _component(f_new, a_new, y.shape[-1], real)
        c_new = np.einsum("bn,bn->b", r_new.conj(), r_new).real
        ok = c_new < cost[live]
        gain = cost[live] - c_new
        f[live] = np.where(ok[:, None], f_new, fl)
        a[live] = np.where(ok[:, None], a_new, al)
        r[live] = np.where(ok[:, None], r_new, rl)
        cost[live] = np.where(ok, c_new, cost[live])
        lam[live] = np.where(ok, lam[live] / 10, lam[live] * 10)
        small = np.abs(step[:, :k]).max(axis=-1) < _F_TOL
        # either sign: at the minimum a trial is rejected by rounding (waiting for the
        # damping cap took up to 11 more trials)
        flat_cost = np.abs(gain) <= 1e-14 * cost[live]
        settled[live] = small | flat_cost
        stop = small | flat_cost | (lam[live] > 1e8)
        live = live[~stop]
        if live.size == 0:
            break
    return f, a, settled


def _component(f: np.ndarray, a: np.ndarray, n: int, real: bool) -> np.ndarray:
    """Signals ``a exp(2j pi f n)`` summed over the last axis of (B, k) parameters."""
    if f.shape[-1] == 0:
        return np.zeros((f.shape[0], n), np.float64 if real else np.complex128)
    s = np.einsum("bk,bkn->bn", a, _phasors(f, n))
    return 2.0 * s.real if real else s
