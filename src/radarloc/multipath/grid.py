"""The multipath fit's start: the best (AB, ACB - AB) of one target on a fine grid.

With free complex amplitudes the projected cost of three tones at normalised frequencies
``nu, nu + b/2, nu + b`` is ``|y|^2 - p^H G^-1 p``: ``p`` are DTFT values of ``y`` (one
zero-padded FFT) and the Gram ``G`` depends only on ``b`` (a Dirichlet kernel), so every
grid point costs a few multiplies. The best few local maxima are refined by a few LM steps.
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.fft

from .. import _accel
from ..constants import C
from ..waveform import FMCW
from . import _grid_kernel as _k
from .model import vp_lm

__all__ = ["grid_init", "grid_numpy", "inverse_grams"]


def grid_numpy(
    ext: np.ndarray, k1: np.ndarray, off: np.ndarray, ginv: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Grid gains ``p^H G^-1 p`` (K1, B) and their 8-neighbour local maxima (numpy path)."""
    p = [ext[k1[:, None] + off[None, :, i]] for i in range(3)]  # 3 x (K1, B)
    # p^H G^-1 p with G^-1 Hermitian: diagonal terms plus twice the real upper triangle
    gain = np.zeros(p[0].shape)
    for i in range(3):
        gain += ginv[:, i, i].real * (p[i].real ** 2 + p[i].imag ** 2)
        for j in range(i + 1, 3):
            gain += 2.0 * (p[i].conj() * (ginv[:, i, j] * p[j])).real
    pad = np.pad(gain, 1, constant_values=-np.inf)
    core = pad[1:-1, 1:-1]
    peak = np.ones_like(core, bool)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di or dj:
                peak &= core >= pad[1 + di : pad.shape[0] - 1 + di, 1 + dj : pad.shape[1] - 1 + dj]
    return gain, peak


@functools.lru_cache(maxsize=32)
def _grid_offsets(bmax: int) -> tuple[np.ndarray, np.ndarray]:
    """Grid spreads ``b`` (B,) and the three tones' offsets ``(0, b/2, b)`` (B, 3).

    ``b`` are the even padded bins up to ``bmax`` (both read-only).
    """
    b = np.arange(0, bmax + 1, 2)
    off = np.stack([np.zeros_like(b), b // 2, b], axis=-1)
    b.setflags(write=False)
    off.setflags(write=False)
    return b, off


@functools.lru_cache(maxsize=32)
def inverse_grams(n: int, m: int, bmax: int) -> np.ndarray:
    """Inverse Grams (B, 3, 3) of three tones at padded-bin offsets ``(0, b/2, b)``.

    ``G[i, k] = d[(o_k - o_i) mod m]`` with ``d[j] = sum_n exp(2j pi j n / m)`` (Dirichlet
    kernel): they depend on the waveform only, not on the data (read-only).
    """
    b = np.arange(0, bmax + 1, 2)
    d = np.fft.fft(np.ones(n), m).conj()
    off = np.stack([np.zeros_like(b), b // 2, b], axis=-1)
    gram = d[(off[:, None, :] - off[:, :, None]) % m]
    out = np.linalg.pinv(gram, rcond=1e-10, hermitian=True)
    out.setflags(write=False)
    return out


# LM steps refining each grid start before one is chosen (the joint fit then polishes it):
# 6 choose the same start as 10 in all of 3500 random frames (benchmarks/start_steps_study.py,
# 1-2 targets, 5-30 dB, down to 5 cm apart), 5 in all but one (then worse); with 3 targets or
# real samples 3 of 600 change, none farther from the truth
_START_STEPS = 6


def grid_init(
    y: np.ndarray, w: FMCW, guess: float, spread: float, n_start: int = 4
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Best ``(AB, ACB - AB)`` of one target on a fine grid, by FFT and closed-form Grams.

    With free complex amplitudes the projected cost of three tones at normalised frequencies
    ``nu, nu + b/2, nu + b`` is ``|y|^2 - p^H G^-1 p``: ``p`` are DTFT values of ``y`` (one
    16x zero-padded FFT) and the Gram ``G`` depends only on ``b`` (Dirichlet kernel). The
    grid spans +- 1.5 resolution cells around ``guess`` in ``AB`` and ``[0, spread]`` in
    ``ACB - AB`` with steps of 1/16 and 1/8 cell. The ``n_start`` best grid optima are
    refined (one batch); returns their ``(AB, ACB - AB)`` (S, 2), projected costs ``|y -
    V a|^2`` (S,) and least-squares amplitudes (S, 3).
    """
    n = y.shape[-1]
    m = 16 * n
    yf = scipy.fft.fft(y, m)  # p_i = e_i^H y for e_i = exp(2j pi nu_i n), nu_i = k_i / m
    per_m = (w.sample_rate / m) * C / (2.0 * w.slope)  # metres per padded bin (range_from_beat)
    k0 = int(round(guess / per_m))
    bmax = max(2, 2 * int(np.ceil(spread / per_m / 2)))
    # the guess is the group's strongest peak: direct, mixed or (rarely) double echo, so
    # AB lies from a whole spread below it to 1.5 cells (16 bins a cell) above
    k1 = np.arange(k0 - bmax - 24, k0 + 25) % m
    b, off = _grid_offsets(bmax)  # (B,), (B, 3)
    ginv = inverse_grams(n, m, bmax)
    if _accel.available():
        best = np.empty((2, n_start), np.int64)
        # bins k1[0] .. k1[-1] + bmax in order (k1 is consecutive modulo m): a slice unless
        # the window wraps around
        width = k1.size + bmax + 1
        lo_k = int(k1[0])
        sel = yf[lo_k : lo_k + width] if lo_k + width <= m else yf[(lo_k + np.arange(width)) % m]
        win = np.empty((2, sel.size))
        win[0], win[1] = sel.real, sel.imag
        found = _k._grid_compiled(
            win, off, ginv, np.empty((b.size, k1.size)), n_start, best[0], best[1]
        )
        ii, jj = best[0, :found], best[1, :found]
    else:
        # p_i = yf[k1 + off_i] (the spectrum extended circularly: no modulo per grid point)
        ext = np.concatenate([yf, yf[: bmax + 1]])
        gain, peak = grid_numpy(ext, k1, off, ginv)
        ii, jj = np.nonzero(peak)
        order = np.argsort(-gain[ii, jj], kind="stable")[:n_start]
        ii, jj = ii[order], jj[order]
    starts = np.empty((ii.size, 2))
    starts[:, 0], starts[:, 1] = k1[ii] * per_m, b[jj] * per_m
    # a start for the joint fit (which polishes to 1e-8 of a cell): all candidates at once
    lo, hi = np.zeros(2), np.array([np.inf, np.nextafter(1.5 * spread, 0)])
    theta, cost, amps = vp_lm(
        w, y, starts.reshape(-1, 2), 1, lo, hi, False, max_iter=_START_STEPS, xtol=1e-5,
        ftol=1e-9, need_jac=False,
    )[:3]
    return theta, cost, amps
