"""Cramer-Rao bounds for sinusoids in white complex Gaussian noise."""

from __future__ import annotations

import numpy as np

from .._validation import as_float
from ..errors import ValidationError

__all__ = ["crb_frequency", "crb_tones"]


def crb_frequency(n_samples: int, snr: object, *, fs: float = 1.0) -> np.ndarray:
    """Cramer-Rao bound on the variance of one tone's frequency (unknown amplitude and phase).

    Parameters
    ----------
    n_samples : int
        Number of samples ``N`` (>= 2).
    snr : array_like
        Per-sample SNR ``|a|^2 / sigma^2`` (linear, not dB), ``sigma^2`` the complex noise
        variance ``E|e[n]|^2``.
    fs : float
        Sample rate; the bound comes back in ``fs^2`` units (Hz^2 for fs in Hz).

    Returns
    -------
    ndarray
        ``var(f) >= 6 fs^2 / ((2 pi)^2 snr N (N^2 - 1))``.

    Notes
    -----
    Rife & Boorstyn (1974), eq. for the frequency of a complex tone
    ``a exp(2j pi f n) + e[n]``; the same as the single-tone case of :func:`crb_tones`.

    Examples
    --------
    >>> from radarloc.analysis import crb_frequency
    >>> float(crb_frequency(256, 100.0)) ** 0.5 < 1e-4
    True
    """
    if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)):
        raise ValidationError(f"n_samples={n_samples!r} must be an integer >= 2")
    n = int(n_samples)
    if n < 2:
        raise ValidationError(f"n_samples={n} must be >= 2")
    q = as_float("snr", snr, positive=True)
    fs = float(as_float("fs", fs, positive=True))
    return 6.0 * fs**2 / ((2 * np.pi) ** 2 * q * n * (n * n - 1.0))


def crb_tones(
    frequencies: object,
    amplitudes: object,
    n_samples: int,
    noise_var: object,
    *,
    fs: float = 1.0,
    full: bool = False,
) -> np.ndarray:
    """Cramer-Rao bound for ``K`` complex tones: exact Fisher information, any spacing.

    Parameters
    ----------
    frequencies : array_like, shape (..., K)
        Frequencies in the unit of ``fs``.
    amplitudes : array_like of complex, shape (..., K)
        Complex amplitudes.
    n_samples : int
        Number of samples ``N``.
    noise_var : array_like, shape (...)
        Complex noise variance ``sigma^2 = E|e|^2``.
    fs : float
        Sample rate.
    full : bool
        Return the whole ``3K x 3K`` bound on ``(f_1..f_K, Re a_1..Re a_K, Im a_1..Im a_K)``
        instead of the frequency variances.

    Returns
    -------
    ndarray, shape (..., K) or (..., 3K, 3K)
        Lower bounds on the variances of the frequency estimates (``fs^2`` units).

    Notes
    -----
    For ``mu[n] = sum_k a_k exp(2j pi f_k n / fs)`` in circular white noise the Fisher
    information is ``F = (2 / sigma^2) Re(J^H J)`` with ``J = d mu / d theta``
    (Kay, Fundamentals of Statistical Signal Processing I, eq 15.52).
    """
    f = as_float("frequencies", frequencies)
    a = np.asarray(amplitudes, dtype=np.complex128)
    if f.ndim == 0 or a.shape[-1:] != f.shape[-1:]:
        raise ValidationError(
            f"frequencies {f.shape} and amplitudes {a.shape} must share the last axis K"
        )
    if not np.isfinite(a).all() or (np.abs(a) == 0).any():
        raise ValidationError("amplitudes must be finite and non-zero")
    s2 = as_float("noise_var", noise_var, positive=True)
    fs = float(as_float("fs", fs, positive=True))
    n = np.arange(int(n_samples))
    f, a = np.broadcast_arrays(f, a)
    e = np.exp(2j * np.pi * (f / fs)[..., None, :] * n[:, None])  # (..., N, K)
    jf = 2j * np.pi * n[:, None] / fs * a[..., None, :] * e
    j = np.concatenate([jf, e, 1j * e], axis=-1)  # (..., N, 3K)
    fim = 2.0 * np.einsum("...ni,...nj->...ij", j.conj(), j).real / np.asarray(s2)[..., None, None]
    try:
        cov = np.linalg.inv(fim)
    except np.linalg.LinAlgError as exc:
        raise ValidationError("Fisher information is singular (coincident frequencies?)") from exc
    if full:
        return cov
    k = f.shape[-1]
    return np.diagonal(cov, axis1=-2, axis2=-1)[..., :k].copy()
