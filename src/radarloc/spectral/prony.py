"""Modified Prony (Carriere & Moses 1992): SVD-truncated total-least-squares linear prediction."""

from __future__ import annotations

from typing import Literal

import numpy as np

from .._validation import quiet_fp
from ..errors import ValidationError
from ..results import SpectralResult
from ._common import as_samples, check_fs, finish_poles, hankel, principal_right
from .order import resolve_orders

#: Default prediction order cap (the polynomial search costs O(L log L + K L) a frame).
MAX_DEFAULT_ORDER = 4096
#: Above this prediction order the signal roots are searched for near the unit circle
#: (:func:`signal_roots`) instead of taking every root's eigenvalue (:func:`companion_roots`).
roots_by_search_above = 64

__all__ = ["prony"]


def prony(
    x: object,
    order: int | Literal["mdl", "aic"] = 1,
    *,
    prediction_order: int | None = None,
    fs: float = 1.0,
) -> SpectralResult:
    """Modified-Prony estimate of ``K`` (damped) complex exponentials.

    Parameters
    ----------
    x : array_like, shape (..., N)
        Samples: FMCW beat samples, or stepped-frequency samples as Rabe 2009 uses it (the poles
        are then ``exp(-2j pi df tau)``; see :func:`radarloc.spectral.sweep_delays`).
    order : int or {'mdl', 'aic'}
        Number of components ``K``, or a criterion of :func:`estimate_order`.
    prediction_order : int, optional
        Linear-prediction order ``L``, ``K <= L <= N - K - 1``; default
        ``min(N // 2, 4096)``. ``L > K`` gives ``L - K`` extraneous poles, which the
        min-norm solution keeps inside the unit circle of the backward polynomial, so they
        are told apart from the signal poles.
    fs : float
        Sample rate of the returned frequencies and damping.

    Returns
    -------
    SpectralResult

    Notes
    -----
    Every row of the ``(N - L) x (L + 1)`` Hankel matrix ``D[n] = (x[n], ..., x[n + L])``
    obeys ``D u = 0`` for the coefficients ``u`` of a polynomial ``sum_i u_i z^i`` that
    vanishes at the ``K`` signal poles. Noise makes ``D`` full rank; truncating its SVD to
    rank ``K`` (the "total least squares" step of Carriere & Moses) leaves an
    ``L + 1 - K``-dimensional null space, and ``u`` is its minimum-norm vector with
    ``u_0 = 1``. The zeros of ``sum_i u_i w^{L - i}`` are then ``w_k = 1 / z_k`` for the
    signal and lie strictly inside the unit circle for the extraneous ones (Kumaresan &
    Tufts), so the ``K`` zeros of largest modulus give the signal poles, damped or not.
    Amplitudes come from the least-squares fit of the Vandermonde model.

    References
    ----------
    R. Carriere and R. L. Moses, "High resolution radar target modeling using a modified
    Prony estimator", IEEE Trans. AP 40(1), 1992, doi:10.1109/8.123348.
    R. Kumaresan and D. W. Tufts, "Estimating the parameters of exponentially damped
    sinusoids and pole-zero modeling in noise", IEEE Trans. ASSP 30(6), 1982,
    doi:10.1109/TASSP.1982.1163974.

    Examples
    --------
    >>> import numpy as np
    >>> from radarloc.spectral import prony
    >>> n = np.arange(40)
    >>> x = 2 * np.exp((-0.02 + 2j * np.pi * 0.15) * n) + np.exp(2j * np.pi * 0.6 * n)
    >>> r = prony(x, 2)
    >>> np.round(r.frequencies, 9).tolist(), (np.round(r.damping, 9) + 0.0).tolist()
    ([0.15, 0.6], [0.02, 0.0])
    """
    xs = as_samples(x, min_samples=3)
    fs = check_fs(fs)
    real = xs.dtype.kind == "f"
    n = xs.shape[-1]
    batch = xs.shape[:-1]
    flat = xs.reshape(-1, n)
    per = 2 if real else 1
    orders, kmax = resolve_orders(flat, order, cap=((n - 1) // 2) // per, method="prony")

    def poles(frames: np.ndarray, p: int) -> np.ndarray:
        lp = min(n // 2, MAX_DEFAULT_ORDER) if prediction_order is None else prediction_order
        if (
            isinstance(lp, bool)
            or not isinstance(lp, (int, np.integer))
            or not p <= lp <= n - p - 1
        ):
            raise ValidationError(
                f"prediction_order={lp!r} must be an integer in [{p}, {n - p - 1}] for "
                f"{p} poles from {n} samples"
            )
        lp = int(lp)
        d = hankel(frames.astype(np.complex128), n - lp)  # (B, N - L, L + 1)
        # The minimum-norm u with u_0 = 1 in the noise subspace is its projection of e_0,
        # u = (e_0 - V_s V_s^H e_0) / (1 - |V_s^H e_0|^2), from the p principal right
        # singular vectors V_s alone (truncated SVD for long signals, as matrix pencil).
        # (B, L + 1, p): conj, as D v = s u for rows of D
        vs = principal_right(d, p, what="prony").conj()
        g = vs[:, 0, :].conj()  # V_s^H e_0
        c2 = 1.0 - np.einsum("bj,bj->b", g.conj(), g).real
        ok = c2 > 1e-12
        u = -np.einsum("bij,bj->bi", vs, g)
        u[:, 0] += 1.0
        u = u / np.where(ok, c2, 1.0)[:, None]
        u[~ok] = 0.0  # no null vector with u_0 != 0 (e.g. all-zero data): no poles
        u[:, 0] = 1.0
        if lp > roots_by_search_above:
            return signal_roots(u, p)
        return companion_roots(u, p)

    return finish_poles("prony", flat, batch, orders, kmax, poles, fs=fs)


def companion_roots(u: np.ndarray, p: int) -> np.ndarray:
    """Signal poles of the min-norm polynomials ``u`` (B, L + 1), all roots by eigenvalues.

    The zeros ``w`` of ``sum_i u_i w^(L - i)`` are the eigenvalues of its companion matrix;
    the ``p`` of largest magnitude are the signal zeros and the poles are ``1 / w``
    (``O(L^3)``: slow beyond a few hundred, where :func:`signal_roots` takes over).
    """
    lp = u.shape[-1] - 1
    comp = np.zeros((u.shape[0], lp, lp), np.complex128)
    comp[:, 0, :] = -u[:, 1:]
    comp[:, np.arange(1, lp), np.arange(lp - 1)] = 1.0
    w = np.linalg.eigvals(comp)
    pick = np.argsort(-np.abs(w), axis=-1)[:, :p]
    w = np.take_along_axis(w, pick, axis=-1)
    small = np.abs(w) < 1e-12
    return np.where(small, np.nan, 1.0 / np.where(small, 1.0, w))


@quiet_fp  # a diverging Newton start overflows; such frames fall back to eig
def signal_roots(u: np.ndarray, p: int, *, pad: int = 8, iters: int = 30) -> np.ndarray:
    """The same ``p`` poles as :func:`companion_roots`, found near the unit circle.

    The poles are the roots of ``Q(z) = sum_i u_i z^i`` of smallest magnitude: the signal
    poles near the unit circle, the min-norm method pushing the ``L - p`` extraneous ones
    outside it. ``|Q|`` on a ``pad (L + 1)``-point FFT grid of the circle gives the ``p``
    deepest minima; Newton's method on ``Q`` polishes each (``O(L log L + p L)`` a frame).
    A frame whose polished roots are not distinct or leave the annulus ``0.5 < |z| < 1.5``
    falls back to the eigenvalues.
    """
    b, m = u.shape
    n_fft = pad * m
    q = np.abs(np.fft.ifft(u, n_fft, axis=-1))  # |Q(e^{j 2 pi k / n_fft})| / n_fft
    left, right = np.roll(q, 1, axis=-1), np.roll(q, -1, axis=-1)
    dips = np.where((q <= left) & (q < right), q, np.inf)
    k = np.argsort(dips, axis=-1)[:, :p]
    z = np.exp(2j * np.pi * k / n_fft)
    coef = u[:, ::-1]  # highest power first, for Horner
    dcoef = coef[:, :-1] * np.arange(m - 1, 0, -1)
    for _ in range(iters):
        qz = _horner(coef, z)
        dq = _horner(dcoef, z)
        step = np.where(np.abs(dq) > 0, qz / np.where(dq == 0, 1.0, dq), 0.0)
        z = z - step
        if np.all(np.abs(step) <= 1e-14 * np.abs(z)):
            break
    bad = ~np.all(np.isfinite(z) & (np.abs(z) > 0.5) & (np.abs(z) < 1.5), axis=-1)
    if p > 1:
        zs = np.sort_complex(z)
        bad |= np.any(np.abs(np.diff(zs, axis=-1)) < 1e-9, axis=-1)  # two starts, one root
    # Roots closer than a grid cell make one dip: a start is then spent on a shallower dip
    # (an extraneous root) and the cluster's partner is missed. The p poles are the p roots
    # of least modulus, so no other root may lie inside the outermost found (the argument
    # principle on a circle just outside it); where one does, the eigenvalues decide.
    ok = ~bad
    if ok.any():
        rho = np.abs(z[ok]).max(axis=-1) * (1.0 + 2.0 * np.pi / n_fft)
        bad[ok] = zeros_inside(u[ok], rho, 4 * n_fft) != p
    if bad.any():
        z[bad] = companion_roots(u[bad], p)
    return z


def zeros_inside(u: np.ndarray, rho: np.ndarray, m: int) -> np.ndarray:
    """Number of zeros of ``Q(z) = sum_i u_i z^i`` (rows of ``u``) inside ``|z| < rho``.

    The winding number of ``Q`` along the circle ``|z| = rho`` sampled at ``m`` points
    (the argument principle); ``m`` must resolve the phase of zeros near the circle. The
    coefficients of ``Q(rho w)`` are divided by ``max(1, rho^L)`` so that no power of
    ``rho`` overflows (a scale does not move the zeros).
    """
    lp = u.shape[-1] - 1
    i = np.arange(lp + 1)
    lr = np.log(rho)[:, None]
    a = u * np.exp(i * lr - np.maximum(lp * lr, 0.0))
    v = np.fft.ifft(a, m, axis=-1)  # Q(rho e^{2 pi j k / m}) / m, up to the scale
    turn = np.angle(np.roll(v, -1, axis=-1) / np.where(v == 0, 1.0, v))
    return np.rint(turn.sum(axis=-1) / (2.0 * np.pi)).astype(int)


def _horner(coef: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Evaluate polynomials ``coef`` (B, D + 1), highest power first, at ``z`` (B, p)."""
    out = np.zeros_like(z)
    for j in range(coef.shape[-1]):
        out = out * z + coef[:, j : j + 1]
    return out
