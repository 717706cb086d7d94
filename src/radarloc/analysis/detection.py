"""Detection threshold and ranging accuracy (paper 000 Sect IV)."""

from __future__ import annotations

import numpy as np

from .._validation import as_float, broadcast
from ..constants import C
from ..errors import ValidationError

__all__ = [
    "detection_snr",
    "detection_probability",
    "rms_bandwidth",
    "toa_std",
    "range_std",
]


def _probability(name: str, value: object) -> np.ndarray:
    p = as_float(name, value)
    if np.any((p <= 0) | (p >= 1)):
        raise ValidationError(f"{name} must be strictly between 0 and 1, got {value!r}")
    return p


def detection_snr(pd: object, pfa: object) -> np.ndarray:
    """Threshold signal-to-noise ratio ``q`` for detection probability ``pd`` (000 eq 23).

    For a signal of random amplitude and phase (Swerling-like, Kay 1998),
    :math:`P_D = P_{FA}^{1/(1 + q^2/2)}` (eq 22), so

    .. math:: q = \\sqrt{2 (\\ln P_{FA} / \\ln P_D - 1)}.

    Parameters
    ----------
    pd, pfa : array_like
        Detection and false-alarm probabilities, each in (0, 1), ``pd > pfa``.

    Returns
    -------
    ndarray
        ``q = sqrt(2 E / N0)`` (an amplitude ratio, not dB).

    Examples
    --------
    >>> from radarloc.analysis import detection_snr
    >>> round(float(detection_snr(0.9, 1e-6)), 2)
    16.13
    """
    pd_, pfa_ = broadcast(pd=_probability("pd", pd), pfa=_probability("pfa", pfa))
    if np.any(pd_ <= pfa_):
        raise ValidationError(f"pd must exceed pfa, got pd={pd!r}, pfa={pfa!r}")
    return np.sqrt(2.0 * (np.log(pfa_) / np.log(pd_) - 1.0))  # 000 eq 23


def detection_probability(q: object, pfa: object) -> np.ndarray:
    """Detection probability at signal-to-noise ratio ``q`` (000 eq 22).

    The inverse of :func:`detection_snr`.

    Parameters
    ----------
    q : array_like
        ``sqrt(2 E / N0)``, >= 0.
    pfa : array_like
        False-alarm probability in (0, 1).
    """
    q_ = as_float("q", q, nonnegative=True)
    pfa_ = _probability("pfa", pfa)
    return pfa_ ** (1.0 / (1.0 + q_ * q_ / 2.0))  # 000 eq 22


def rms_bandwidth(bandwidth: object) -> np.ndarray:
    """RMS (Gabor) bandwidth of a flat spectrum of width ``B``: ``B / sqrt(12)``, Hz.

    The time-of-arrival Cramer-Rao bound uses this bandwidth. Paper 000 puts the swept
    bandwidth itself in ``Delta f_eff`` (its Fig 6 uses 4 GHz), which is ``sqrt(12)``
    times more optimistic than a flat spectrum allows.
    """
    return as_float("bandwidth", bandwidth, positive=True) / np.sqrt(12.0)


def toa_std(q: object, effective_bandwidth: object) -> np.ndarray:
    """Potential time-of-arrival accuracy ``1 / (q Delta omega_eff)`` (000 Sect IV), s.

    Parameters
    ----------
    q : array_like
        ``sqrt(2 E / N0)`` (e.g. from :func:`detection_snr`), > 0.
    effective_bandwidth : array_like
        ``Delta f_eff = Delta omega_eff / 2 pi``, Hz, > 0 (see :func:`rms_bandwidth`).
    """
    q_ = as_float("q", q, positive=True)
    bw = as_float("effective_bandwidth", effective_bandwidth, positive=True)
    return 1.0 / (q_ * 2.0 * np.pi * bw)


def range_std(q: object, effective_bandwidth: object) -> np.ndarray:
    """One-way range accuracy ``sigma_R = c sigma_tau / 2`` (000 Sect IV), metres.

    A sum or difference of two independent ranges has ``sqrt(2) sigma_R``.

    Examples
    --------
    >>> from radarloc.analysis import detection_snr, range_std
    >>> round(float(range_std(detection_snr(0.9, 1e-6), 4e9)) * 1e3, 3)  # mm
    0.37
    """
    return C * toa_std(q, effective_bandwidth) / 2.0
