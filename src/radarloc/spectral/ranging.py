"""Ranges from FMCW beat samples and delays from stepped-frequency (VNA) sweeps."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import frozen
from ..constants import C
from ..errors import ValidationError
from ..results import SpectralResult, short_repr
from ..waveform import FMCW, SteppedFrequency
from ._common import as_samples

__all__ = ["RangeResult", "beat_ranges", "sweep_delays"]


@dataclass(frozen=True, eq=False)
class RangeResult:
    """Echo delays and ranges estimated from one waveform's samples.

    Attributes
    ----------
    delays : ndarray, shape (..., K)
        Propagation delays (whole path), seconds; NaN where not ``valid``.
    ranges : ndarray, shape (..., K)
        Half path lengths ``c tau / 2`` (the one-way range for a monostatic echo), metres.
    amplitudes : ndarray of complex, shape (..., K)
        Complex echo amplitudes (FMCW: at the first sample; sweep: referred to 0 Hz).
    valid : ndarray of bool, shape (..., K)
    spectral : SpectralResult
        The estimator's own result (frequencies, damping, cost, iterations).
    """

    delays: np.ndarray
    ranges: np.ndarray
    amplitudes: np.ndarray
    valid: np.ndarray
    spectral: SpectralResult


def _run(x: np.ndarray, method: str, order: object, options: dict) -> SpectralResult:
    from .registry import estimate

    return estimate(x, method, order, **options)


def _result(tau: np.ndarray, amps: np.ndarray, res: SpectralResult) -> RangeResult:
    """Delays (s) -> frozen RangeResult with half-path ranges."""
    return RangeResult(
        delays=frozen(tau),
        ranges=frozen(C * tau / 2.0),
        amplitudes=frozen(amps),
        valid=res.valid,
        spectral=res,
    )


def beat_ranges(
    samples: object,
    waveform: FMCW,
    *,
    method: str = "relax",
    order: object = 1,
    **options: object,
) -> RangeResult:
    """Ranges of the echoes in FMCW beat samples (Laribi 2017 eq 7).

    Parameters
    ----------
    samples : array_like, shape (..., samples_per_chirp)
        Beat samples of one chirp per row (sum or average chirps first to integrate).
    waveform : FMCW
        The chirp that produced them (its sample rate and slope convert beat to range).
    method : str
        Spectral estimator name (see :data:`radarloc.spectral.ESTIMATORS`).
    order : int or str
        Number of echoes or an order criterion.
    **options
        Options of the estimator (``fs`` is set from the waveform).

    Returns
    -------
    RangeResult
    """
    if not isinstance(waveform, FMCW):
        raise ValidationError(f"waveform must be an FMCW, got {type(waveform).__name__}")
    x = as_samples(samples)
    if x.shape[-1] != waveform.samples_per_chirp:
        raise ValidationError(
            f"samples have {x.shape[-1]} samples on the last axis; the waveform has "
            f"samples_per_chirp={waveform.samples_per_chirp}"
        )
    if (x.dtype.kind == "f") == waveform.complex_beat:
        kind = "real" if x.dtype.kind == "f" else "complex"
        raise ValidationError(
            f"samples are {kind} but the waveform has complex_beat={waveform.complex_beat}"
        )
    if "fs" in options:
        raise ValidationError("fs is set by the waveform's sample_rate; do not pass it")
    res = _run(x, method, order, {**options, "fs": waveform.sample_rate})
    return _result(res.frequencies / waveform.slope, res.amplitudes, res)


def sweep_delays(
    s: object,
    sweep: SteppedFrequency,
    *,
    method: str = "prony",
    order: object = 1,
    **options: object,
) -> RangeResult:
    """Delays of the echoes in stepped-frequency S-parameters (Rabe 2009 Sect 3, "Prony TOF").

    Parameters
    ----------
    s : array_like of complex, shape (..., points)
        ``S(f_n) = sum_k a_k exp(-2j pi f_n tau_k)`` at the sweep's frequencies (a
        reflection ``S11``: round-trip delays; a transmission ``S21``: one-way path delays).
    sweep : SteppedFrequency
    method : str
        Spectral estimator name (default the modified Prony of Rabe 2009).
    order : int or str
        Number of echoes or an order criterion.
    **options
        Options of the estimator.

    Returns
    -------
    RangeResult
        Delays in ``[0, 1 / step)`` (the alias period); amplitudes ``a_k`` at 0 Hz;
        ``spectral.damping`` is in nepers per hertz (amplitude decay across the sweep).

    Notes
    -----
    ``conj(S(f_n)) = sum_k conj(a_k) exp(2j pi f_0 tau_k) exp(2j pi n df tau_k)``: a sum of
    exponentials in the frequency index whose normalised frequencies are ``df tau_k``.
    """
    if not isinstance(sweep, SteppedFrequency):
        raise ValidationError(f"sweep must be a SteppedFrequency, got {type(sweep).__name__}")
    x = as_samples(s, name="s")
    if x.shape[-1] != sweep.points:
        raise ValidationError(
            f"s has {x.shape[-1]} frequency points on the last axis; the sweep has "
            f"points={sweep.points}"
        )
    if x.dtype.kind != "c":
        raise ValidationError("s must be complex S-parameters (real and imaginary parts)")
    if "fs" in options:
        raise ValidationError("fs is set by the sweep; do not pass it")
    res = _run(x.conj(), method, order, {**options, "fs": 1.0 / sweep.step})
    tau = res.frequencies
    return _result(tau, res.amplitudes.conj() * np.exp(2j * np.pi * sweep.start * tau), res)


# results show their arrays by shape (a frame's arrays would fill the screen)
RangeResult.__repr__ = short_repr  # type: ignore[method-assign]
