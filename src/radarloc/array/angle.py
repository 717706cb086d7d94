"""Azimuth of an echo from the virtual channels of one MIMO radar (FFT-style beamforming).

A far-field echo from the direction ``u`` (unit vector) reaches the channel of transmitter
``t`` and receiver ``r`` with the round-trip delay ``(2 R - u . (p_t + p_r)) / c``, so its
beat phase ``2 pi f tau`` carries ``-k u . v`` with ``v = p_t + p_r`` the channel's virtual
position and ``k = 2 pi f / c``. On a row of virtual elements along ``x``, the channel
amplitudes of one range cell are ``y_c = a exp(-j k v_c u_x) + noise``; the conventional
beamformer ``|sum_c y_c exp(+j k v_c u)|^2`` peaks at ``u = u_x``, the direction cosine
(``sin`` of the azimuth for an object in the horizontal plane; ``x = R u_x`` in general).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..analysis.crlb import crb_direction
from ..errors import ValidationError

__all__ = ["AzimuthResult", "azimuth", "echo_amplitudes", "azimuth_row", "periodogram_peak"]


@dataclass(frozen=True, eq=False)
class AzimuthResult:
    """Direction cosines along the array row, one per echo.

    Attributes
    ----------
    u : ndarray, shape (K,)
        ``u_x`` in [-1, 1] (NaN where the array cannot tell: a single element).
    u_std : ndarray, shape (K,)
        Cramer-Rao standard deviation of ``u`` for one source in white noise at the
        measured SNR.
    ambiguous : ndarray of bool, shape (K,)
        A grating lobe (an element spacing over half a wavelength) reaches the peak's
        height within 1 dB: the direction is not unique.
    """

    u: np.ndarray
    u_std: np.ndarray
    ambiguous: np.ndarray


def periodogram_peak(
    y: np.ndarray, t: np.ndarray, f0: float, step: float, iters: int = 6
) -> float:
    """The frequency nearest ``f0`` maximising ``sum_c |sum_n y[c, n] exp(-2j pi f t_n)|^2``.

    Newton steps from ``f0`` (half a ``step`` uphill where the objective is not concave),
    each at most ``step`` and taken only where the objective rises, so the estimate stays on
    the peak it starts on: the maximum-likelihood frequency
    of one tone with a free complex amplitude per row of ``y`` (C, N), sampled at ``t``
    (N,), in the reciprocal unit of ``t``.
    """
    w = 2 * np.pi * np.asarray(t, float)

    basis = np.stack([np.ones_like(w), -1j * w, -(w**2)], axis=-1)  # d/df of exp(-j w f)

    def parts(f: float) -> tuple[float, float, float]:
        x0, x1, x2 = (y @ (basis * np.exp(-1j * w * f)[:, None])).T
        j = float(np.sum(np.abs(x0) ** 2))
        g = 2 * float(np.real(np.sum(np.conj(x0) * x1)))
        h = 2 * float(np.real(np.sum(np.abs(x1) ** 2 + np.conj(x0) * x2)))
        return j, g, h

    f = float(f0)
    j, g, h = parts(f)
    for _ in range(iters):
        # off the peak's concave cap, a plain step uphill
        df = float(np.clip(-g / h, -step, step)) if h < 0 else float(np.sign(g)) * step / 2
        j1, g1, h1 = parts(f + df)
        if j1 < j:
            break
        f, j, g, h = f + df, j1, g1, h1
        if abs(df) <= 1e-7 * step:  # far below any bound at a radar's SNR
            break
    return f


def echo_amplitudes(x: np.ndarray, beat: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """Each channel's least-squares amplitudes of tones at ``beat`` (Hz): (C, N) -> (K, C).

    All tones are fitted together, so echoes sharing a range cell (a direct echo and its
    ground bounces, which reach the array from other elevations) are told apart. Returns
    the amplitudes and, per tone, the factor ``(E^H E)^-1_kk`` that turns the per-sample
    noise variance into the variance of its amplitude.
    """
    n = x.shape[-1]
    e = np.exp(2j * np.pi * np.outer(np.arange(n) / fs, np.asarray(beat, float)))  # (N, K)
    gram_inv = np.linalg.pinv(e.conj().T @ e)
    return gram_inv @ (e.conj().T @ x.T), np.real(np.diag(gram_inv))


def azimuth_row(virtual: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """Indices of the virtual elements on the most populated horizontal row (same ``z``)."""
    z = np.round(np.asarray(virtual)[:, 2] / tol) * tol
    vals, counts = np.unique(z, return_counts=True)
    return np.nonzero(z == vals[np.argmax(counts)])[0]


def azimuth(amps: np.ndarray, xs: np.ndarray, wavelength: float, noise_var: float) -> AzimuthResult:
    """Direction cosines of echoes from their channel amplitudes on one row of elements.

    Parameters
    ----------
    amps : ndarray of complex, shape (K, C)
        Channel amplitudes of each echo (:func:`echo_amplitudes`).
    xs : ndarray, shape (C,)
        Virtual positions ``p_t + p_r`` of the channels along the row, metres.
    wavelength : float
        Metres, at the centre of the sampled sweep.
    noise_var : float
        Noise variance of each amplitude (the per-sample noise variance over ``N``).

    Returns
    -------
    AzimuthResult

    Notes
    -----
    The beamformer is scanned on a grid of ``u`` fine enough for the aperture (eight points a
    beamwidth), refined by a parabola through the peak's three cells, then by Newton steps
    on the beamformer itself (:func:`periodogram_peak`). The bound for one
    source, ``var(u) = 1 / (2 k^2 sum_c |a|^2 / s2 (v_c - mean v)^2)``, is the deterministic
    Cramer-Rao bound of a linear array (Stoica & Nehorai 1989).
    """
    amps = np.atleast_2d(np.asarray(amps, complex))
    xs = np.asarray(xs, float)
    if amps.shape[-1] != xs.size:
        raise ValidationError(f"{amps.shape[-1]} channel amplitudes for {xs.size} positions")
    k_echo = amps.shape[0]
    nan = np.full(k_echo, np.nan)
    span = xs.max() - xs.min() if xs.size else 0.0
    if xs.size < 2 or span <= 0:
        return AzimuthResult(nan, nan, np.zeros(k_echo, bool))
    k = 2 * np.pi / wavelength
    m = int(np.clip(16 * span / wavelength, 64, 8192))  # 8 points a beamwidth (lambda / span)
    grid = np.linspace(-1.0, 1.0, m)
    steer = np.exp(1j * k * np.outer(grid, xs))  # (M, C)
    power = np.abs(amps @ steer.T) ** 2  # (K, M)
    i = np.argmax(power, axis=-1)
    inner = np.clip(i, 1, m - 2)
    p0, p1, p2 = (power[np.arange(k_echo), inner + d] for d in (-1, 0, 1))
    denom = p0 - 2 * p1 + p2
    shift = np.where(denom < 0, 0.5 * (p0 - p2) / np.where(denom < 0, denom, -1.0), 0.0)
    du = grid[1] - grid[0]
    u = np.clip(grid[inner] + np.clip(shift, -0.5, 0.5) * du, -1.0, 1.0)
    # the parabola is biased by a fraction of a grid cell; the beamformer's own maximum is
    # the maximum-likelihood direction of one source: Newton steps on it in f = -u / lambda
    for e in range(k_echo):
        f = periodogram_peak(amps[e : e + 1], xs, -u[e] / wavelength, du / wavelength)
        u[e] = np.clip(-f * wavelength, -1.0, 1.0)
    # a second lobe within 1 dB, a beamwidth or more away: grating lobes
    width = wavelength / (2 * span)
    far = np.abs(grid[None, :] - u[:, None]) > 2 * width
    second = np.max(np.where(far, power, 0.0), axis=-1)
    ambiguous = second > 10 ** (-0.1) * power[np.arange(k_echo), i]
    snr = np.abs(amps) ** 2 / max(noise_var, 1e-300)  # (K, C)
    u_std = np.sqrt(crb_direction(xs, snr, wavelength=wavelength))
    return AzimuthResult(u, u_std, ambiguous)
