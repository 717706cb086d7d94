"""Modified Prony (Carriere & Moses 1992): SVD-truncated total-least-squares linear prediction."""

from __future__ import annotations

from typing import Literal

import numpy as np

from ..errors import ValidationError
from ..results import SpectralResult
from ._common import as_samples, check_fs, finish_poles, hankel, resolve_orders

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
        Samples: FMCW beat samples, or stepped-frequency samples as 002 uses it (the poles
        are then ``exp(-2j pi df tau)``; see :func:`radarloc.spectral.sweep_delays`).
    order : int or {'mdl', 'aic'}
        Number of components ``K``, or a criterion of :func:`estimate_order`.
    prediction_order : int, optional
        Linear-prediction order ``L``, ``K <= L <= N - K - 1``; default ``N // 2``. ``L > K``
        gives ``L - K`` extraneous poles, which the min-norm solution keeps inside the unit
        circle of the backward polynomial, so they are told apart from the signal poles.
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
    >>> np.round(r.frequencies, 9).tolist(), np.round(r.damping, 9).tolist()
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
        lp = n // 2 if prediction_order is None else prediction_order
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
        _, _, vh = np.linalg.svd(d, full_matrices=True)
        vn = np.swapaxes(vh[:, p:, :], -1, -2).conj()  # null-space basis, (B, L + 1, L + 1 - p)
        c = vn[:, 0, :].conj()  # u = Vn c / |c|^2 has u_0 = 1 and minimum norm
        c2 = np.einsum("bj,bj->b", c.conj(), c).real
        ok = c2 > 1e-30
        u = np.einsum("bij,bj->bi", vn, c) / np.where(ok, c2, 1.0)[:, None]
        u[~ok] = 0.0  # no null vector with u_0 != 0 (e.g. all-zero data): no poles
        u[:, 0] = 1.0
        # zeros of sum_i u_i w^(L - i): eigenvalues of the companion matrix (batched)
        comp = np.zeros((u.shape[0], lp, lp), np.complex128)
        comp[:, 0, :] = -u[:, 1:]
        comp[:, np.arange(1, lp), np.arange(lp - 1)] = 1.0
        w = np.linalg.eigvals(comp)
        pick = np.argsort(-np.abs(w), axis=-1)[:, :p]
        w = np.take_along_axis(w, pick, axis=-1)
        small = np.abs(w) < 1e-12
        return np.where(small, np.nan, 1.0 / np.where(small, 1.0, w))

    return finish_poles("prony", flat, batch, orders, kmax, poles, fs=fs)
