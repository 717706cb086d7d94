"""Which range groups hold a target: the detector in front of the multipath fit.

Peaks of the Hann-windowed, 4x zero-padded range profile above the median-noise threshold
(Laribi 2017 Sect 3.2 thresholds the PSD "adaptively"; :func:`~radarloc.spectral.
adaptive_threshold` is our reading) and within a dynamic range of the strongest peak, located
by log-parabolic interpolation (Shishanov 2019 eq 24) and grouped by the spread one target's
echoes can have. Built on the public functions of :mod:`radarloc.spectral`.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .._signal import as_samples, unit_peak
from .._validation import as_float
from ..errors import ValidationError
from ..spectral import adaptive_threshold, find_peaks, parabolic_interpolation, range_profile
from ..waveform import FMCW

__all__ = ["detect", "detect_targets", "check_kind", "hann_power", "profile", "threshold"]


@functools.lru_cache(maxsize=32)
def _range_axis(w: FMCW, m: int) -> np.ndarray:
    """``w.range_axis(m)``, once per waveform and length (read-only)."""
    r = w.range_axis(m)
    r.setflags(write=False)
    return r


def detect_targets(
    x: object,
    waveform: FMCW,
    *,
    min_range: float = 0.4,
    pfa: float = 1e-4,
    max_spread: float = 1.0,
    dynamic_range_db: float = 30.0,
) -> np.ndarray:
    """Direct-echo range guesses, one per target: clusters of peaks above the threshold.

    Peaks of the Hann-windowed, 4x zero-padded profile above :func:`adaptive_threshold` and
    within ``dynamic_range_db`` of the strongest peak (Hann sidelobes are 31 dB down) are
    grouped when closer than ``max_spread`` metres (the spread ``ACB - AB`` of one target's
    echoes); each group's strongest peak is returned (the direct echo or one of the ground
    echoes; :func:`fit_multipath` searches the direct range below it).

    Parameters
    ----------
    x : array_like, shape (N,)
        One integrated chirp of beat samples.
    waveform : FMCW
    min_range, pfa, max_spread, dynamic_range_db
        Peaks nearer than ``min_range`` (metres) are ignored; ``pfa`` is the false-alarm
        probability per cell of the threshold.
    """
    if not isinstance(waveform, FMCW):
        raise ValidationError(f"waveform must be an FMCW, got {type(waveform).__name__}")
    xs = as_samples(x, min_samples=1)
    if xs.ndim != 1:
        raise ValidationError(f"x must be one chirp of samples (1-D), got shape {xs.shape}")
    q = float(as_float("pfa", pfa))
    if not 0 < q < 1:
        raise ValidationError(f"pfa={pfa!r} must lie in (0, 1)")
    check_kind(xs, waveform)
    return detect(
        xs,
        waveform,
        float(as_float("min_range", min_range, nonnegative=True)),
        q,
        float(as_float("max_spread", max_spread, nonnegative=True)),
        float(as_float("dynamic_range_db", dynamic_range_db, positive=True)),
    )[0]


def hann_power(xs: np.ndarray, m: int) -> np.ndarray:
    """``|range_profile(xs, window='hann', n_fft=m)|^2`` (a new array)."""
    prof = range_profile(xs, window="hann", n_fft=m)
    return prof.real**2 + prof.imag**2


def profile(xs: np.ndarray, w: FMCW, min_range: float) -> tuple[np.ndarray, np.ndarray, float]:
    """The detector's profile of validated samples already scaled to a unit peak.

    Returns the Hann power profile (4x zero padded; non-negative beats only for a real
    beat) with the bins nearer than ``min_range`` zeroed (for a complex beat also those
    within ``min_range`` of the range axis' far end: the negative beats just below zero,
    where the DC's and the leakage's skirts wrap to), its ranges, and ``a_ref``, the
    strongest magnitude of the whole profile (what the fit compares amplitudes with).
    """
    m = 4 * xs.shape[-1]
    spec = hann_power(xs, m)
    a_ref = math.sqrt(float(spec.max()))
    ranges = _range_axis(w, m)  # (non-negative beats only for a real one)
    if not w.complex_beat:
        spec = spec[: m // 2 + 1]
    spec[ranges < min_range] = 0.0
    if w.complex_beat:
        spec[ranges > w.max_range - min_range] = 0.0
    return spec, ranges, a_ref


def threshold(spec: np.ndarray, pfa: float, dyn: float) -> float | None:
    """Detection level of a profile: median noise at ``pfa``, and ``dyn`` dB below its peak.

    None where the profile has no cell to estimate the noise from.
    """
    # noise from the unpadded bins (padding correlates neighbours, the median does not care)
    cells = spec[::4][spec[::4] > 0]
    if cells.size == 0:
        return None
    return max(
        float(adaptive_threshold(cells, pfa=pfa)[0]), float(spec.max()) * 10 ** (-dyn / 10)
    )


def detect(
    xs: np.ndarray, w: FMCW, min_range: float, pfa: float, max_spread: float, dyn: float,
    *, with_threshold: bool = False,
) -> tuple:
    """:func:`detect_targets` of validated samples (1-D, finite); also ``a_ref``.

    ``a_ref`` is the strongest magnitude of the Hann profile of ``xs`` scaled to a peak
    sample magnitude of 1 (what :func:`fit_multipath` compares amplitudes with). With
    ``with_threshold``, the detection level (that profile's power) comes third.
    """
    if xs.size == 0 or (xs == xs[0]).all():  # a constant: nothing but zero range
        return (np.zeros(0), 0.0, None, []) if with_threshold else (np.zeros(0), 0.0)
    xs = unit_peak(xs[None, :])[0][0]  # powers of huge or tiny samples overflow: peak 1
    spec, ranges, a_ref = profile(xs, w, min_range)
    thr = threshold(spec, pfa, dyn)
    groups = peak_groups(spec, ranges, thr, max_spread) if thr is not None else []
    out = np.array([g[0][0] for g in groups])
    if with_threshold:
        return out, a_ref, thr, groups
    return out, a_ref


def peak_groups(
    spec: np.ndarray, ranges: np.ndarray, thr: float, max_spread: float
) -> list[list[tuple[float, float]]]:
    """Peaks above ``thr``, grouped while each lies within ``max_spread`` of its group's first.

    Each group is its ``(range, power)`` peaks, strongest first (ties: the nearer first).
    """
    idx, found = find_peaks(spec, min(64, spec.size // 3), circular=False, threshold=thr)
    idx = np.sort(idx[found])
    if idx.size == 0:
        return []
    pos, _ = parabolic_interpolation(spec, idx, log=True, circular=False)
    r = np.interp(pos, np.arange(ranges.size), ranges)
    groups: list[list[tuple[float, float]]] = []
    lead = None
    for v, q in zip(r.tolist(), spec[idx].tolist(), strict=True):
        if lead is not None and v - lead <= max_spread:
            groups[-1].append((v, q))
        else:
            groups.append([(v, q)])
            lead = v
    # strongest first; the sort is stable, so of equal peaks the nearer comes first
    return [sorted(g, key=lambda p: -p[1]) for g in groups]


def check_kind(x: np.ndarray, w: FMCW) -> None:
    """Complex samples for a complex (I/Q) beat, real ones for a real beat."""
    if (x.dtype.kind == "c") != w.complex_beat:
        kind = "complex" if x.dtype.kind == "c" else "real"
        raise ValidationError(
            f"samples are {kind} but the waveform has complex_beat={w.complex_beat}"
        )
