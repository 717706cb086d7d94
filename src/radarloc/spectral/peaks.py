"""FFT range profiles, peak picking, 3-point interpolation and CFAR detection.

All functions work on the last axis and broadcast over leading (frame) axes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.fft
import scipy.optimize
import scipy.signal

from .._signal import range_profile, window
from .._validation import as_float, as_int, is_int
from ..errors import ValidationError

__all__ = [
    "range_profile",
    "window",
    "find_peaks",
    "parabolic_interpolation",
    "cfar",
    "cfar_factor",
    "adaptive_threshold",
    "CFARResult",
]


_TINY = np.finfo(float).tiny


def _peak_mask(p: np.ndarray, circular: bool) -> np.ndarray:
    """Local maxima of each row of ``p`` (..., M >= 3): ``p > left`` and ``p >= right``.

    The end points against the other end (circular) or only against their one neighbour.
    """
    is_peak = np.empty(p.shape, bool)
    is_peak[..., 1:-1] = (p[..., 1:-1] > p[..., :-2]) & (p[..., 1:-1] >= p[..., 2:])
    if circular:
        is_peak[..., 0] = (p[..., 0] > p[..., -1]) & (p[..., 0] >= p[..., 1])
        is_peak[..., -1] = (p[..., -1] > p[..., -2]) & (p[..., -1] >= p[..., 0])
    else:
        is_peak[..., 0] = p[..., 0] >= p[..., 1]
        is_peak[..., -1] = p[..., -1] > p[..., -2]
    return is_peak


def find_peaks(
    power: object,
    k: int,
    *,
    circular: bool = True,
    threshold: object = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the ``k`` highest local maxima of each row, highest first.

    Parameters
    ----------
    power : array_like, shape (..., M)
        Real spectrum (power or magnitude); must be finite.
    k : int
        Peaks to return per row.
    circular : bool
        Treat the axis as periodic (an FFT spectrum); otherwise the end points are peaks
        only if higher than their one neighbour.
    threshold : array_like, optional
        Broadcastable to ``power``; local maxima not above it are not peaks.

    Returns
    -------
    index : ndarray of int, shape (..., k)
        Peak indices (0 where ``found`` is False).
    found : ndarray of bool, shape (..., k)
        False where a row has fewer than ``k`` peaks.
    """
    p = as_float("power", power)
    if p.ndim == 0 or p.shape[-1] < 3:
        raise ValidationError(f"power needs at least 3 values on its last axis, got {p.shape}")
    as_int("k", k)
    # neighbours by slicing (np.roll's general machinery cost 4x): is_peak = (p > left) &
    # (p >= right), the end points against the other end (circular) or only one side
    is_peak = _peak_mask(p, circular)
    if threshold is not None:
        is_peak &= p > as_float("threshold", threshold)
    kk = min(int(k), p.shape[-1])
    if p.ndim == 1:  # one row: sort only its peaks (the same order: value, then index)
        cand = np.flatnonzero(is_peak)
        top = cand[np.argsort(-p[cand], kind="stable")[:kk]]
        idx = np.zeros(kk, np.intp)
        idx[: top.size] = top
        found = np.arange(kk) < top.size
    else:
        key = np.where(is_peak, p, -np.inf)
        idx = np.argsort(-key, axis=-1, kind="stable")[..., :kk]
        found = np.take_along_axis(is_peak, idx, axis=-1)
    if kk < k:
        pad = [(0, 0)] * (p.ndim - 1) + [(0, k - kk)]
        idx, found = np.pad(idx, pad), np.pad(found, pad)
    return np.where(found, idx, 0), found


def parabolic_interpolation(
    values: object, index: object, *, log: bool = False, circular: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Fractional peak position from three samples around a maximum (Shishanov 2019 eq 24).

    Fits ``F(t) = a2 t^2 + a1 t + a0`` through the samples at ``index - 1, index, index + 1``
    and solves ``dF/dt = 0``:
    ``delta = (y[-1] - y[+1]) / (2 (y[-1] - 2 y[0] + y[+1]))``, ``|delta| <= 1/2``.

    Parameters
    ----------
    values : array_like, shape (..., M)
        Magnitude spectrum (non-negative).
    index : array_like of int, shape (..., k)
        Index of each peak (a local maximum) in ``values``.
    log : bool
        Fit the parabola to ``log(values)`` instead of the magnitude; exact for a Gaussian
        peak and much less biased for windowed spectra.
    circular : bool
        Periodic axis (FFT spectrum); otherwise peaks at the ends are not moved.

    Returns
    -------
    position : ndarray, shape (..., k)
        ``index + delta`` in (fractional) bins.
    peak : ndarray, shape (..., k)
        Value of the fitted parabola at its vertex (in the magnitude unit also when ``log``).

    Notes
    -----
    The parabola is not the shape of a spectral peak, so ``delta`` is biased, periodically in
    the true offset. Worst bias for one noise-free tone over offsets in ``[-1/2, 1/2]`` bin,
    in bins of the unpadded grid ``1/N`` (N = 64, measured by
    ``tests/test_peaks.py``):

    ============  =========  ==========  =========  ==========
    zero padding  boxcar     boxcar log  Hann       Hann log
    ============  =========  ==========  =========  ==========
    1x            0.23       0.17        0.053      0.016
    2x            0.013      0.010       0.0063     0.0016
    4x            0.0015     0.0011      0.00078    0.00019
    ============  =========  ==========  =========  ==========

    The magnitude fit also underestimates the peak height (scalloping is only partly
    recovered).
    """
    y = as_float("values", values, nonnegative=True)
    idx = np.asarray(index)
    if idx.dtype.kind not in "iu":
        raise ValidationError(f"index must be integers, got dtype {idx.dtype}")
    m = y.shape[-1]
    if m < 3:
        raise ValidationError(f"values needs at least 3 samples on its last axis, got {m}")
    if (idx < 0).any() or (idx >= m).any():
        raise ValidationError(f"index must lie in [0, {m}), got {idx!r}")
    im, ip = idx - 1, idx + 1
    edge = np.zeros(idx.shape, bool)
    if circular:
        im, ip = im % m, ip % m
    else:
        edge = (idx == 0) | (idx == m - 1)
        im, ip = np.maximum(im, 0), np.minimum(ip, m - 1)
    if y.ndim == 1:  # one spectrum: plain indexing (any shape of index)
        y0, ym, yp = y[idx], y[im], y[ip]
    else:
        y = np.broadcast_to(y, (*idx.shape[:-1], m)) if idx.ndim > 1 else y
        y0 = np.take_along_axis(y, idx, axis=-1)
        ym = np.take_along_axis(y, im, axis=-1)
        yp = np.take_along_axis(y, ip, axis=-1)
    delta, peak = _parabola(y0, ym, yp, edge, log)
    return idx + delta, peak


def _parabola(
    y0: np.ndarray, ym: np.ndarray, yp: np.ndarray, edge: np.ndarray, log: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Vertex offset and value of the parabola through ``(-1, ym), (0, y0), (1, yp)``.

    :func:`parabolic_interpolation`'s arithmetic on the gathered samples; ``edge`` marks
    peaks that are not moved.
    """
    if log:  # of the three samples only (the same values as the log of the spectrum)
        y0, ym, yp = (np.log(np.maximum(v, _TINY)) for v in (y0, ym, yp))
    den = ym - 2.0 * y0 + yp
    ok = (den < 0) & ~edge
    # finite samples and a nonzero divisor: no floating-point warnings to silence
    delta = np.where(ok, 0.5 * (ym - yp) / np.where(ok, den, -1.0), 0.0)
    delta = np.minimum(np.maximum(delta, -0.5), 0.5)  # np.clip's dispatch cost 3x
    peak = y0 - 0.25 * (ym - yp) * delta
    if log:
        peak = np.exp(peak)
    return delta, peak


@dataclass(frozen=True, eq=False)
class CFARResult:
    """Detections of :func:`cfar`.

    Attributes
    ----------
    detections : ndarray of bool, shape (..., M)
        Cells above the threshold.
    threshold : ndarray, shape (..., M)
        The adaptive threshold (power) per cell.
    noise : ndarray, shape (..., M)
        Noise-power estimate per cell (before the factor).
    factor : float
        Threshold multiplier that gives the requested ``pfa``.
    """

    detections: np.ndarray
    threshold: np.ndarray
    noise: np.ndarray
    factor: float


def cfar_factor(
    pfa: float, n_train: int, *, method: Literal["ca", "os"] = "ca", rank: int | None = None
) -> float:
    """Threshold multiplier for square-law-detected complex Gaussian noise.

    Parameters
    ----------
    pfa : float
        False-alarm probability per cell, in (0, 1).
    n_train : int
        Training cells ``N`` (both sides together).
    method : {'ca', 'os'}
        Cell averaging: ``alpha = N (pfa^(-1/N) - 1)`` on the mean of the training cells.
        Ordered statistic: ``alpha`` solving
        ``pfa = prod_{i=0}^{k-1} (N - i) / (N - i + alpha)`` on the ``k``-th smallest cell.
    rank : int, optional
        ``k`` for OS-CFAR (1-based); default ``round(3 N / 4)`` (Rohling 1983).

    Returns
    -------
    float
    """
    p = float(as_float("pfa", pfa))
    if not 0 < p < 1:
        raise ValidationError(f"pfa={pfa!r} must lie in (0, 1)")
    n = int(n_train)
    if n < 1:
        raise ValidationError(f"n_train={n_train!r} must be >= 1")
    if method == "ca":
        return n * (p ** (-1.0 / n) - 1.0)
    if method != "os":
        raise ValidationError(f"method={method!r} must be 'ca' or 'os'")
    k = _rank(rank, n)
    i = np.arange(k)

    def f(log_alpha: float) -> float:
        a = np.exp(log_alpha)
        return float(np.sum(np.log(n - i) - np.log(n - i + a)) - np.log(p))

    return float(np.exp(scipy.optimize.brentq(f, -30.0, 30.0, xtol=1e-13)))


def _rank(rank: object, n: int) -> int:
    k = max(1, round(0.75 * n)) if rank is None else rank
    if not is_int(k) or not 1 <= k <= n:
        raise ValidationError(f"rank={rank!r} must be an integer in [1, {n}]")
    return int(k)


def cfar(
    power: object,
    *,
    method: Literal["ca", "os"] = "ca",
    guard: int = 2,
    train: int = 8,
    pfa: float = 1e-6,
    rank: int | None = None,
    circular: bool = True,
) -> CFARResult:
    """Constant-false-alarm-rate detection on a power spectrum.

    Parameters
    ----------
    power : array_like, shape (..., M)
        Square-law power ``|X|^2`` (not magnitude, not dB), finite and >= 0.
    method : {'ca', 'os'}
        Cell-averaging or ordered-statistic CFAR.
    guard, train : int
        Guard and training cells on each side of the cell under test.
    pfa : float
        Design false-alarm probability per cell (for exponential noise power).
    rank : int, optional
        OS-CFAR rank (1-based) among the ``2 train`` training cells; default 3/4 of them.
    circular : bool
        Periodic axis; otherwise the window is reflected at the ends.

    Returns
    -------
    CFARResult

    Notes
    -----
    The factor assumes independent exponentially distributed cells, true for an
    unwindowed, unpadded FFT of white noise. Windowing and zero padding correlate
    neighbouring cells: keep ``guard`` at least the main-lobe half-width in cells.
    """
    p = as_float("power", power, nonnegative=True)
    if p.ndim == 0:
        raise ValidationError("power must have cells on its last axis")
    as_int("guard", guard, 0)
    as_int("train", train, 1)
    m = p.shape[-1]
    half = guard + train
    if 2 * half + 1 > m:
        raise ValidationError(
            f"guard={guard} + train={train} on each side need {2 * half + 1} cells, power has {m}"
        )
    n_train = 2 * train
    alpha = cfar_factor(pfa, n_train, method=method, rank=rank)
    mode = "wrap" if circular else "reflect"
    padded = np.pad(p, [(0, 0)] * (p.ndim - 1) + [(half, half)], mode=mode)
    win = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1, axis=-1)
    cells = np.concatenate([win[..., :train], win[..., -train:]], axis=-1)
    if method == "ca":
        noise = cells.mean(axis=-1)
    else:
        k = _rank(rank, n_train)
        noise = np.partition(cells, k - 1, axis=-1)[..., k - 1]
    thr = alpha * noise
    return CFARResult(detections=p > thr, threshold=thr, noise=noise, factor=alpha)


def median_last(p: np.ndarray) -> np.ndarray:
    """``np.median(p, axis=-1, keepdims=True)`` of finite values (..., M).

    One partition, without np.median's general machinery (5x on the few hundred cells of a
    chirp's profile); the same values (the mean of the two middle ones for even ``M``).
    """
    m = p.shape[-1]
    h = m // 2
    if m == 0:  # NaN, as np.median says (with its warning)
        return np.median(p, axis=-1, keepdims=True)
    if m % 2:
        return np.partition(p, h, axis=-1)[..., h : h + 1]
    part = np.partition(p, (h - 1, h), axis=-1)
    return (part[..., h - 1 : h] + part[..., h : h + 1]) / 2.0


def adaptive_threshold(power: object, *, pfa: float = 1e-6) -> np.ndarray:
    """A whole-profile threshold from the median noise level (our reading of Laribi 2017 Sect 3.2).

    Laribi 2017 selects the target sub-band "by adaptively thresholding the PSD magnitude" without
    saying how. Here the noise power is estimated robustly as ``median(power) / ln 2`` (the
    median of exponential noise power is ``sigma^2 ln 2``; a few targets barely move it) and
    the threshold is ``-sigma^2 ln(pfa)``, the level exceeded by noise alone with
    probability ``pfa``.

    Parameters
    ----------
    power : array_like, shape (..., M)
        Square-law power spectrum.
    pfa : float
        False-alarm probability per cell.

    Returns
    -------
    ndarray, shape (..., 1)
        Threshold per frame (broadcasts against ``power``).
    """
    p = as_float("power", power, nonnegative=True)
    if p.ndim == 0:
        raise ValidationError("power must have cells on its last axis")
    q = float(as_float("pfa", pfa))
    if not 0 < q < 1:
        raise ValidationError(f"pfa={pfa!r} must lie in (0, 1)")
    med = median_last(p)
    sigma2 = med / np.log(2.0)
    return -np.log(q) * sigma2
