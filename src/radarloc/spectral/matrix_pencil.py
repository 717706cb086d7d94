"""Matrix pencil (Hua & Sarkar 1990): poles of damped exponentials from an SVD-truncated pencil."""

from __future__ import annotations

from typing import Literal

import numpy as np

from ..errors import ValidationError
from ..results import SpectralResult
from ._common import (
    as_samples,
    check_fs,
    check_svd_size,
    finish_poles,
    hankel,
    principal_right,
    shift_invariant_poles,
)
from .order import resolve_orders

__all__ = ["matrix_pencil"]


def _pencil_length(pencil: object, n: int, p: int) -> int:
    lp = n // 3 if pencil is None else pencil
    if isinstance(lp, bool) or not isinstance(lp, (int, np.integer)):
        raise ValidationError(f"pencil={pencil!r} must be an integer")
    if not p <= lp <= n - p:
        raise ValidationError(
            f"pencil={lp} must lie in [{p}, {n - p}] for {p} poles from {n} samples"
        )
    return int(lp)


def matrix_pencil(
    x: object,
    order: int | Literal["mdl", "aic"] = 1,
    *,
    pencil: int | None = None,
    forward_backward: bool = False,
    fs: float = 1.0,
) -> SpectralResult:
    """Matrix-pencil estimate of ``K`` (damped) complex exponentials.

    Parameters
    ----------
    x : array_like, shape (..., N)
        Samples (real input: ``K`` real sinusoids, fitted with ``2 K`` poles).
    order : int or {'mdl', 'aic'}
        Number of components, or a criterion of :func:`estimate_order`.
    pencil : int, optional
        Pencil parameter ``L``, ``K <= L <= N - K``; default ``N // 3``, inside the band
        ``N/3 <= L <= 2N/3`` where Hua & Sarkar found the variance lowest.
    forward_backward : bool
        Stack the backward (conjugate-reversed) data's Hankel rows under the forward ones.
        For undamped tones (poles on the unit circle, as delays of a stepped sweep) the two
        share the signal subspace and the noise averages: closely spaced pairs come nearer the
        Cramer-Rao bound. It pulls damped poles towards the unit circle, so it is off by
        default.
    fs : float
        Sample rate: frequencies (and damping) come back in its unit.

    Returns
    -------
    SpectralResult
        Frequencies, least-squares amplitudes and damping ``-ln|z|``.

    Notes
    -----
    The ``(N - L) x (L + 1)`` Hankel matrix ``Y[i, j] = x[i + j]`` is ``Z_L diag(a) Z_R^T``
    with Vandermonde ``Z_R[j, k] = z_k^j``. Its ``K`` principal right singular vectors span
    the column space of ``Z_R`` (up to conjugation), so with ``W`` that basis and ``W_``,
    ``W^`` it without its last and its first row, the poles are the eigenvalues of
    ``pinv(W_) W^`` (the SVD-truncated "TLS" pencil of Hua & Sarkar, their eq 23).

    References
    ----------
    Y. Hua and T. K. Sarkar, "Matrix pencil method for estimating parameters of
    exponentially damped/undamped sinusoids in noise", IEEE Trans. ASSP 38(5), 1990,
    doi:10.1109/29.56027.

    Examples
    --------
    >>> import numpy as np
    >>> from radarloc.spectral import matrix_pencil
    >>> n = np.arange(32)
    >>> x = np.exp((-0.01 + 2j * np.pi * 0.3) * n)
    >>> r = matrix_pencil(x)
    >>> round(float(r.frequencies[0]), 9), round(float(r.damping[0]), 9)
    (0.3, 0.01)
    """
    xs = as_samples(x, min_samples=3)
    fs = check_fs(fs)
    if not isinstance(forward_backward, bool):
        raise ValidationError(f"forward_backward={forward_backward!r} must be True or False")
    real = xs.dtype.kind == "f"
    n = xs.shape[-1]
    batch = xs.shape[:-1]
    flat = xs.reshape(-1, n)
    per = 2 if real else 1
    orders, kmax = resolve_orders(flat, order, cap=(n // 2) // per, method="matrix_pencil")

    def poles(frames: np.ndarray, p: int) -> np.ndarray:
        lp = _pencil_length(pencil, n, p)
        y = hankel(frames.astype(np.complex128), n - lp)  # (B, N - L, L + 1)
        if forward_backward:  # backward rows: conj(x[N-1-n]) has the same unit-circle poles
            check_svd_size("matrix_pencil", y.shape[0], 2 * y.shape[1], y.shape[2], p, n=n)
            y = np.concatenate([y, np.flip(y, axis=(-2, -1)).conj()], axis=-2)
        return shift_invariant_poles(principal_right(y, p, what="matrix_pencil"))

    return finish_poles("matrix_pencil", flat, batch, orders, kmax, poles, fs=fs)
