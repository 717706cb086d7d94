"""ESPRIT (Roy & Kailath 1989) on the forward-backward smoothed covariance of one snapshot."""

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

__all__ = ["esprit"]


def esprit(
    x: object,
    order: int | Literal["mdl", "aic"] = 1,
    *,
    rows: int | None = None,
    forward_backward: bool = True,
    fs: float = 1.0,
) -> SpectralResult:
    """Least-squares ESPRIT estimate of ``K`` complex exponentials.

    Parameters
    ----------
    x : array_like, shape (..., N)
        Samples (real input: ``K`` real sinusoids, ``2 K`` exponentials).
    order : int or {'mdl', 'aic'}
        Number of components, or a criterion of :func:`estimate_order`.
    rows : int, optional
        Subarray (smoothing window) length ``M``, ``K < M <= N - K + 1``; default
        ``2 N // 3``.
    forward_backward : bool
        Average forward and backward (conjugate-reversed) snapshots. Better for undamped
        tones; it biases damped ones towards the unit circle, so set False for damped data.
    fs : float
        Sample rate of the returned frequencies.

    Returns
    -------
    SpectralResult

    Notes
    -----
    The ``N - M + 1`` overlapping length-``M`` windows of ``x`` are snapshots of a
    "uniform array" whose steering vectors ``(1, z, ..., z^{M-1})`` are shift invariant. The
    ``K`` principal left singular vectors ``U_s`` of the snapshot matrix (= eigenvectors of
    the smoothed covariance) span them, and the poles are the eigenvalues of
    ``Phi = pinv(U_s[:-1]) U_s[1:]``.

    References
    ----------
    R. Roy and T. Kailath, "ESPRIT - estimation of signal parameters via rotational
    invariance techniques", IEEE Trans. ASSP 37(7), 1989, doi:10.1109/29.32276.

    Examples
    --------
    >>> import numpy as np
    >>> from radarloc.spectral import esprit
    >>> n = np.arange(48)
    >>> x = np.exp(2j * np.pi * 0.11 * n) + np.exp(2j * np.pi * 0.37 * n)
    >>> np.round(np.sort(esprit(x, 2).frequencies), 9).tolist()
    [0.11, 0.37]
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
    orders, kmax = resolve_orders(flat, order, cap=(n // 2) // per, method="esprit")

    def poles(frames: np.ndarray, p: int) -> np.ndarray:
        m = (2 * n) // 3 if rows is None else rows
        if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or not p < m <= n - p + 1:
            raise ValidationError(
                f"rows={m!r} must be an integer in ({p}, {n - p + 1}] for {p} poles "
                f"from {n} samples"
            )
        h = hankel(frames.astype(np.complex128), int(m))  # (B, M, N - M + 1)
        cols = h.shape[-1] * (2 if forward_backward else 1)
        check_svd_size("esprit", h.shape[0], cols, h.shape[-2], p, n=n)  # before the copy
        if forward_backward:
            h = np.concatenate([h, np.flip(h, axis=-2).conj()], axis=-1)
        # principal left singular vectors = principal right ones of h^H (truncated SVD for
        # long signals, as matrix pencil)
        hh = np.conj(np.swapaxes(h, -1, -2))
        return shift_invariant_poles(principal_right(hh, p, what="esprit").conj())

    return finish_poles("esprit", flat, batch, orders, kmax, poles, fs=fs)
