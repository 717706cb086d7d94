"""Cramer-Rao bounds for sinusoids in white complex Gaussian noise."""

from __future__ import annotations

import numpy as np

from .._validation import as_float
from ..errors import ValidationError

__all__ = ["crb_frequency", "crb_tones", "crb_velocity", "crb_direction"]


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


def crb_velocity(
    n_chirps: int, snr: object, *, wavelength: float, chirp_interval: float
) -> np.ndarray:
    """Cramer-Rao bound on the variance of a radial velocity measured over ``n_chirps``.

    Parameters
    ----------
    n_chirps : int
        Chirps ``M`` of one channel in the frame (>= 2).
    snr : array_like
        SNR of one chirp's echo amplitude, ``|a|^2 / sigma^2`` (linear): the per-sample SNR
        times the samples of a chirp and the channels combined, for an estimate from the
        range-FFT cell of the object.
    wavelength : float
        Metres.
    chirp_interval : float
        Seconds from one chirp of a channel to its next.

    Returns
    -------
    ndarray
        ``var(v) >= (lambda / 2)^2 var(f_D)``, m^2/s^2, with ``var(f_D)`` the bound of
        :func:`crb_frequency` for ``M`` slow-time samples at the rate ``1 / chirp_interval``.

    Notes
    -----
    The echo of an object at radial velocity ``v`` turns its phase by
    ``4 pi v T / lambda`` from one chirp to the next (the Doppler frequency
    ``f_D = 2 v / lambda``), so the chirp amplitudes of its range cell are one tone in
    slow time.
    """
    lam = float(as_float("wavelength", wavelength, positive=True))
    dt = float(as_float("chirp_interval", chirp_interval, positive=True))
    return (lam / 2) ** 2 * crb_frequency(n_chirps, snr, fs=1.0 / dt)


def crb_direction(positions: object, snr: object, *, wavelength: float) -> np.ndarray:
    """Cramer-Rao bound on the variance of one source's direction cosine along a linear array.

    Parameters
    ----------
    positions : array_like, shape (C,)
        Virtual element positions ``p_t + p_r`` along the array (metres): the two-way
        phase of element ``c`` is ``-k v_c u`` with ``k = 2 pi / lambda``.
    snr : array_like, shape (..., C) or (...)
        Per-element SNR ``|a_c|^2 / sigma^2`` (linear); a shape without the element axis
        means the same SNR at every element.
    wavelength : float
        Metres.

    Returns
    -------
    ndarray, shape (...)
        ``var(u) >= 1 / (2 k^2 sum_c snr_c (v_c - vbar)^2)``, ``vbar`` the SNR-weighted mean
        position (an unknown amplitude and phase take the mean out).

    Notes
    -----
    The deterministic (conditional) bound of one source (Stoica & Nehorai 1989), from the
    Fisher information ``2 k^2 sum_c |a_c|^2 (v_c - vbar)^2 / sigma^2``. Unitless.

    References
    ----------
    P. Stoica and A. Nehorai, "MUSIC, maximum likelihood, and Cramer-Rao bound," IEEE Trans.
    ASSP 37(5), 1989, doi:10.1109/29.17564.

    Examples
    --------
    >>> import numpy as np
    >>> from radarloc.analysis import crb_direction
    >>> lam = 3.9e-3
    >>> v = np.arange(8) * lam / 2
    >>> float(np.sqrt(crb_direction(v, 100.0, wavelength=lam)))  # doctest: +ELLIPSIS
    0.0034...
    """
    v = np.asarray(as_float("positions", positions), float).reshape(-1)
    lam = float(as_float("wavelength", wavelength, positive=True))
    q = np.asarray(as_float("snr", snr, nonnegative=True), float)
    if q.ndim == 0 or q.shape[-1] != v.size:
        q = np.broadcast_to(q[..., None], q.shape + (v.size,))
    total = q.sum(axis=-1)
    vbar = (q * v).sum(axis=-1) / np.where(total > 0, total, 1.0)
    info = 2 * (2 * np.pi / lam) ** 2 * (q * (v - vbar[..., None]) ** 2).sum(axis=-1)
    return np.divide(1.0, info, out=np.full(np.shape(info), np.inf), where=info > 0)
