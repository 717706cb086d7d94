"""FFT peak estimator: windowed, zero-padded periodogram peaks with 3-point interpolation."""

from __future__ import annotations

from typing import Literal

import numpy as np
import scipy.fft

from .._signal import _n_fft, _window
from ..errors import ValidationError
from ..results import SpectralResult
from ._common import (
    as_samples,
    check_fs,
    fit_amplitudes,
    pack,
    real_amplitudes,
    smooth_length,
)
from .order import resolve_orders
from .peaks import find_peaks, parabolic_interpolation

__all__ = ["fft_peaks"]


def fft_peaks(
    x: object,
    order: int | Literal["mdl", "aic"] = 1,
    *,
    window: object = "hann",
    n_fft: int | None = None,
    interpolation: Literal["parabolic", "log", "none"] = "log",
    fs: float = 1.0,
) -> SpectralResult:
    """The ``order`` strongest peaks of the windowed, zero-padded periodogram.

    Parameters
    ----------
    x : array_like, shape (..., N)
        Samples, real or complex.
    order : int or {'mdl', 'aic'}
        Number of peaks, or a criterion of :func:`estimate_order`.
    window : str or tuple
        Window for :func:`scipy.signal.get_window`; default Hann (as Laribi 2017).
    n_fft : int, optional
        FFT length; default the smallest ``2^a 3^b 5^c >= 4 N``.
    interpolation : {'log', 'parabolic', 'none'}
        3-point parabolic interpolation (Shishanov 2019 eq 24) on the log-magnitude (default, least
        biased) or on the magnitude, or none (grid frequency).
    fs : float
        Sample rate: frequencies come back in its unit.

    Returns
    -------
    SpectralResult
        Amplitudes are least-squares fits at the estimated frequencies (so the model and
        ``cost`` are meaningful); rows with fewer peaks than ``order`` have invalid slots.

    Notes
    -----
    Two components closer than the main-lobe width (about ``2 / N`` cycles/sample with a
    Hann window, ``1 / N`` without) merge into one peak; use a parametric estimator then.

    Examples
    --------
    >>> import numpy as np
    >>> from radarloc.spectral import fft_peaks
    >>> x = np.exp(2j * np.pi * 0.1234 * np.arange(256))
    >>> r = fft_peaks(x)
    >>> abs(float(r.frequencies[0]) - 0.1234) < 1e-4
    True
    """
    xs = as_samples(x, min_samples=3)
    fs = check_fs(fs)
    real = xs.dtype.kind == "f"
    n = xs.shape[-1]
    batch = xs.shape[:-1]
    flat = xs.reshape(-1, n)
    if interpolation not in ("log", "parabolic", "none"):
        raise ValidationError(
            f"interpolation={interpolation!r} must be 'log', 'parabolic' or 'none'"
        )
    orders, kmax = resolve_orders(flat, order, cap=n // 2 if real else n, method="fft")
    m = smooth_length(4 * n) if n_fft is None else _n_fft(n_fft, n)
    w = _window(window, n)
    spec = np.abs(scipy.fft.fft(flat * w, n=m, axis=-1)) / w.sum()
    if real:
        spec = spec[:, : m // 2 + 1]
    idx, found = find_peaks(spec, kmax, circular=not real)
    found &= np.arange(kmax) < orders[:, None]
    if interpolation == "none":
        pos = idx.astype(float)
    else:
        pos, _ = parabolic_interpolation(spec, idx, log=interpolation == "log", circular=not real)
    freqs = np.where(found, pos / m, 0.0)
    z = np.exp(2j * np.pi * freqs)
    if real:
        amps, cost = real_amplitudes(flat, z, found)
    else:
        amps, cost = fit_amplitudes(flat, z, found)
    return pack("fft", batch, freqs, amps, np.zeros_like(freqs), found, cost, fs=fs, real=real)
