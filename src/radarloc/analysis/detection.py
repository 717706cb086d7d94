"""Detection threshold and ranging accuracy (Shishanov 2019 Sect IV)."""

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
    "radar_snr",
]


def _probability(name: str, value: object) -> np.ndarray:
    p = as_float(name, value)
    if np.any((p <= 0) | (p >= 1)):
        raise ValidationError(f"{name} must be strictly between 0 and 1, got {value!r}")
    return p


def detection_snr(pd: object, pfa: object) -> np.ndarray:
    """Threshold SNR ``q`` for detection probability ``pd`` (Shishanov 2019 eq 23).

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
    return np.sqrt(2.0 * (np.log(pfa_) / np.log(pd_) - 1.0))  # Shishanov 2019 eq 23


def detection_probability(q: object, pfa: object) -> np.ndarray:
    """Detection probability at signal-to-noise ratio ``q`` (Shishanov 2019 eq 22).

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
    return pfa_ ** (1.0 / (1.0 + q_ * q_ / 2.0))  # Shishanov 2019 eq 22


def rms_bandwidth(bandwidth: object) -> np.ndarray:
    """RMS (Gabor) bandwidth of a flat spectrum of width ``B``: ``B / sqrt(12)``, Hz.

    The time-of-arrival Cramer-Rao bound uses this bandwidth. Paper Shishanov 2019 puts the swept
    bandwidth itself in ``Delta f_eff`` (its Fig 6 uses 4 GHz), which is ``sqrt(12)``
    times more optimistic than a flat spectrum allows.
    """
    return as_float("bandwidth", bandwidth, positive=True) / np.sqrt(12.0)


def toa_std(q: object, effective_bandwidth: object) -> np.ndarray:
    """Potential time-of-arrival accuracy ``1 / (q Delta omega_eff)`` (Shishanov 2019 Sect IV), s.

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
    """One-way range accuracy ``sigma_R = c sigma_tau / 2`` (Shishanov 2019 Sect IV), metres.

    A sum or difference of two independent ranges has ``sqrt(2) sigma_R``.

    Examples
    --------
    >>> from radarloc.analysis import detection_snr, range_std
    >>> round(float(range_std(detection_snr(0.9, 1e-6), 4e9)) * 1e3, 3)  # mm
    0.37
    """
    return C * toa_std(q, effective_bandwidth) / 2.0


BOLTZMANN = 1.380649e-23  # J/K (exact, SI 2019)


def radar_snr(
    *,
    transmit_power: float,
    wavelength: float,
    rcs: object,
    range_tx: object,
    range_rx: object = None,
    tx_gain_db: float = 0.0,
    rx_gain_db: float = 0.0,
    noise_figure_db: float = 0.0,
    noise_bandwidth: float,
    losses_db: float = 0.0,
    temperature: float = 290.0,
) -> np.ndarray:
    r"""Per-sample SNR of a point target from the radar equation (linear, not dB).

    .. math::

        \mathrm{SNR} = \frac{P_t G_t G_r \lambda^2 \sigma}
        {(4\pi)^3 R_t^2 R_r^2 \, k T_0 B_n F L}

    Parameters
    ----------
    transmit_power : float
        ``P_t``, watts.
    wavelength : float
        ``lambda``, metres.
    rcs : array_like
        ``sigma``, m^2 (10 dBsm = 10 m^2).
    range_tx, range_rx : array_like
        Transmitter-target and target-receiver distances, metres (``range_rx`` defaults to
        ``range_tx``: monostatic).
    tx_gain_db, rx_gain_db, noise_figure_db, losses_db : float
        Antenna gains (dBi), receiver noise figure and system losses (dB).
    noise_bandwidth : float
        ``B_n``, Hz: the sample rate for complex (I/Q) samples, half of it for real ones.
    temperature : float
        Reference noise temperature ``T_0``, K.

    Returns
    -------
    ndarray
        SNR per sample before any coherent integration.

    Examples
    --------
    >>> from radarloc.analysis import radar_snr
    >>> q = radar_snr(transmit_power=0.01, wavelength=299792458 / 78.5e9, rcs=10.0,
    ...               range_tx=5.0, tx_gain_db=12, rx_gain_db=12, noise_figure_db=14,
    ...               losses_db=6, noise_bandwidth=4e6)
    >>> round(10 * float(np.log10(q)), 1)
    22.7
    """
    pt = float(as_float("transmit_power", transmit_power, positive=True))
    lam = float(as_float("wavelength", wavelength, positive=True))
    sig = as_float("rcs", rcs, nonnegative=True)
    rt = as_float("range_tx", range_tx, positive=True)
    rr = rt if range_rx is None else as_float("range_rx", range_rx, positive=True)
    bn = float(as_float("noise_bandwidth", noise_bandwidth, positive=True))
    t0 = float(as_float("temperature", temperature, positive=True))
    db = 10 ** ((tx_gain_db + rx_gain_db - noise_figure_db - losses_db) / 10)
    return pt * db * lam**2 * sig / ((4 * np.pi) ** 3 * rt**2 * rr**2 * BOLTZMANN * t0 * bn)
