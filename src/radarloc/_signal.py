"""Samples as every stage takes them (the package's internal API for signals).

The spectral estimators, the multipath height finder, the readers and the figures share
these: one place for what counts as samples, for scaling frames so their powers cannot over-
or underflow, and for the windowed FFT (:func:`range_profile`, which
:mod:`radarloc.spectral` exports).
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.fft
import scipy.signal

from ._validation import as_int, cached_call, is_int
from .errors import ValidationError

__all__ = ["as_samples", "unit_peak", "window", "range_profile"]


def as_samples(
    x: object, *, min_samples: int = 2, name: str = "x", keep_single: bool = False
) -> np.ndarray:
    """Validate signal samples (samples on the last axis) and return them as an array.

    Real input stays real (float64); anything else becomes complex128. With
    ``keep_single``, float32 and complex64 input stays in single precision.

    Raises
    ------
    ValidationError
        Non-numeric, 0-d, too short or non-finite samples.
    """
    try:
        arr = np.asarray(x)
    except Exception as exc:
        raise ValidationError(f"{name} must be an array of samples; got {x!r}") from exc
    if arr.dtype == object or arr.dtype.kind not in "iufc":
        raise ValidationError(f"{name} must hold numbers, got dtype {arr.dtype}")
    if arr.ndim == 0:
        raise ValidationError(f"{name} must have samples on its last axis, got a scalar {x!r}")
    if arr.shape[-1] < min_samples:
        raise ValidationError(
            f"{name} has {arr.shape[-1]} samples on its last axis (shape {arr.shape}); "
            f"this estimator needs at least {min_samples}"
        )
    if arr.size and not np.isfinite(arr).all():
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise ValidationError(f"{name} must be finite; found {arr[bad]!r} at index {bad}")
    if keep_single and arr.dtype in (np.float32, np.complex64):
        return arr
    if arr.dtype.kind == "c":
        return arr.astype(np.complex128, copy=False)
    return arr.astype(np.float64, copy=False)


def unit_peak(flat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Frames (B, N) scaled to a peak magnitude of 1, and each frame's scale (B,).

    Estimates are scale-invariant, while powers of samples near the ends of the float range
    over- or underflow (a 1e-300 or a 1e300 tone is lost). Real and imaginary parts are
    divided separately: numpy's complex division by a subnormal peak overflows in its
    intermediate reciprocal (a tone scaled by 1e-310 became NaN).
    """
    peak = np.abs(flat).max(axis=-1, initial=0.0)
    scale = np.where((peak > 0) & np.isfinite(peak), peak, 1.0)
    s = scale[:, None]
    if flat.dtype.kind == "c":
        out = np.empty(flat.shape, np.complex128)
        out.real = flat.real / s
        out.imag = flat.imag / s
        return out, scale
    return flat / s, scale


@functools.lru_cache(maxsize=64)
def _cached_window(name: object, n: int) -> np.ndarray:
    """``scipy.signal.get_window`` once per (window, length), read-only.

    SciPy's argument handling costs several times the FFT the window weights.
    """
    w = scipy.signal.get_window(name, n, fftbins=True)
    w.setflags(write=False)
    return w


def window(name: object, n: int) -> np.ndarray:
    """The ``n``-point window :func:`range_profile` applies (periodic, read-only).

    ``name`` is anything :func:`scipy.signal.get_window` takes ('hann', ('kaiser', 8.0));
    a ValidationError names it otherwise.
    """
    return _window(name, as_int("n", n, 1))


def _window(name: object, n: int) -> np.ndarray:
    try:
        return cached_call(_cached_window, name, n)
    except (ValueError, TypeError) as exc:
        raise ValidationError(
            f"window={name!r} is not a window scipy.signal.get_window knows "
            "(e.g. 'boxcar', 'hann', 'hamming', 'blackmanharris', ('kaiser', 8.0))"
        ) from exc


def _n_fft(n_fft: object, n: int) -> int:
    return n if n_fft is None else as_int("n_fft", n_fft, n)


def range_profile(
    x: object, *, window: object = "hann", n_fft: int | None = None, axis: int = -1
) -> np.ndarray:
    """Windowed, zero-padded FFT of each frame, scaled so a tone's peak is its amplitude.

    Parameters
    ----------
    x : array_like, shape (..., N)
        Beat samples (real or complex) or frequency samples.
    window : str or tuple
        Any window of :func:`scipy.signal.get_window` ('boxcar' for none; Laribi 2017 uses 'hann').
    n_fft : int, optional
        FFT length (zero padding); default ``N``.
    axis : int
        The axis of the samples (the last by default; e.g. the chirps' axis for Doppler).

    Returns
    -------
    ndarray of complex, shape (..., n_fft)
        Single precision for single-precision ``x``, double otherwise.
        ``X[k] = sum_n w[n] x[n] exp(-2j pi k n / n_fft) / sum_n w[n]``: a tone
        ``a exp(2j pi f n)`` on a bin gives ``|X| = |a|`` there (coherent gain removed).
        Bin ``k`` is the frequency ``k / n_fft`` cycles/sample.

    Examples
    --------
    >>> import numpy as np
    >>> from radarloc.spectral import range_profile
    >>> x = 2.0 * np.exp(2j * np.pi * 0.25 * np.arange(64))
    >>> p = range_profile(x, n_fft=128)
    >>> int(np.argmax(abs(p))), round(float(abs(p).max()), 6)
    (32, 2.0)
    """
    xs = as_samples(x, min_samples=1, keep_single=True)
    if not (is_int(axis) and -xs.ndim <= axis < xs.ndim):
        raise ValidationError(f"axis={axis!r} is not an axis of x (shape {xs.shape})")
    n = xs.shape[axis]
    return _profile(xs, _window(window, n), _n_fft(n_fft, n), axis)


def _profile(xs: np.ndarray, w: np.ndarray, m: int, axis: int = -1) -> np.ndarray:
    """:func:`range_profile` of validated samples, window, FFT length and axis.

    Single-precision samples give a single-precision spectrum (half the memory; scipy.fft
    transforms them natively, where numpy.fft's single precision is slower than its double).
    """
    w = w / w.sum()
    if xs.dtype in (np.float32, np.complex64):
        w = w.astype(np.float32)
    shape = [1] * xs.ndim
    shape[axis] = w.size
    return scipy.fft.fft(xs * w.reshape(shape), n=m, axis=axis)
