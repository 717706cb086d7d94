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

import functools
from dataclasses import dataclass

import numpy as np

from .. import _accel
from ..analysis.crlb import crb_direction
from ..errors import ValidationError
from . import _peak_kernel as _k

__all__ = [
    "AzimuthResult", "azimuth", "echo_amplitudes", "azimuth_row", "periodogram_peak",
    "DirectionResult", "direction_2d", "has_elevation",
]


@dataclass(frozen=True, eq=False)
class AzimuthResult:
    """Direction cosines along the array row, one per echo.

    Attributes
    ----------
    u : ndarray, shape (K,)
        ``u_x`` in [-1, 1] (NaN where the array cannot tell: a single element).
    u_std : ndarray, shape (K,)
        Cramer-Rao standard deviation of ``u`` for one source in white noise at the
        measured SNR; half the beamwidth where the channels are not one plane wave
        (several scatterers in the echo's cell: their directions within a beam are not
        told apart; :data:`COHERENT`).
    ambiguous : ndarray of bool, shape (K,)
        A grating lobe (an element spacing over half a wavelength) reaches the peak's
        height within 1 dB: the direction is not unique.
    """

    u: np.ndarray
    u_std: np.ndarray
    ambiguous: np.ndarray


def periodogram_peak(
    y: np.ndarray, t: np.ndarray, f0: object, step: float, iters: int = 6
) -> float | np.ndarray:
    """The frequency nearest ``f0`` maximising ``sum_c |sum_n y[c, n] exp(-2j pi f t_n)|^2``.

    Newton steps from ``f0`` (half a ``step`` uphill where the objective is not concave),
    each at most ``step`` and taken only where the objective rises, so the estimate stays on
    the peak it starts on: the maximum-likelihood frequency
    of one tone with a free complex amplitude per row of ``y`` (..., C, N), sampled at ``t``
    (N,), in the reciprocal unit of ``t``. Leading axes of ``y`` and ``f0`` are a batch
    (broadcast against each other), each member stepped on its own: an array of that shape
    is returned, a float for one ``y`` (C, N) and a scalar ``f0``.
    """
    y = np.asarray(y)
    w = 2 * np.pi * np.asarray(t, float)
    f0 = np.asarray(f0, float)
    batch = y.shape[:-2]
    if f0.shape != batch:
        batch = np.broadcast_shapes(batch, f0.shape)
        y, f0 = np.broadcast_to(y, batch + y.shape[-2:]), np.broadcast_to(f0, batch)
    yb = y.reshape(-1, *y.shape[-2:])  # (K, C, N)
    f = f0.reshape(-1).copy()
    if _accel.available():
        _k._newton_peaks(np.ascontiguousarray(yb, np.complex128), w, f, float(step), int(iters))
    else:
        _newton_numpy(yb, w, f, step, iters)
    return float(f[0]) if not batch else f.reshape(batch)


def _newton_numpy(yb: np.ndarray, w: np.ndarray, out: np.ndarray, step: float, iters: int):
    """:func:`periodogram_peak`'s steps on ``yb`` (K, C, N) from ``out`` (K,), in place."""
    basis = np.stack([np.ones_like(w), -1j * w, -(w**2)], axis=-1)  # d/df of exp(-j w f)

    def parts(f: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x = (yb * np.exp(-1j * np.outer(f, w))[:, None, :]) @ basis  # (K, C, 3)
        x0, x1, x2 = x[..., 0], x[..., 1], x[..., 2]
        j = np.sum(x0.real**2 + x0.imag**2, axis=-1)
        g = 2 * np.sum(np.real(np.conj(x0) * x1), axis=-1)
        h = 2 * np.sum(x1.real**2 + x1.imag**2 + np.real(np.conj(x0) * x2), axis=-1)
        return j, g, h

    f = out
    j, g, h = parts(f)
    active = np.ones(f.size, bool)
    for _ in range(iters):
        # off the peak's concave cap, a plain step uphill
        cap = h < 0
        df = np.where(cap, np.clip(-g / np.where(cap, h, -1.0), -step, step),
                      np.sign(g) * step / 2)
        j1, g1, h1 = parts(f + df)
        up = active & (j1 >= j)
        f, j, g, h = (np.where(up, a, b) for a, b in ((f + df, f), (j1, j), (g1, g), (h1, h)))
        # (a step far below any bound at a radar's SNR ends it too)
        active = up & (np.abs(df) > 1e-7 * step)
        if not active.any():
            break
    out[:] = f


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


def _scan_grid(xs: np.ndarray, wavelength: float) -> tuple[np.ndarray, np.ndarray]:
    """Direction cosines ``u`` (M,) to scan a row at ``xs`` (C,) with, and their steering (M, C).

    Eight points a beamwidth (``lambda / span``), 64 to 8192 of them over [-1, 1];
    ``steer[m, c] = exp(j k u_m x_c)`` undoes an echo's phases from ``u_m``. Read-only:
    one radar's row is scanned frame after frame with the same grid.
    """
    return _grid_of(tuple(np.asarray(xs, float).tolist()), float(wavelength))


@functools.lru_cache(maxsize=32)
def _grid_of(xs: tuple[float, ...], wavelength: float) -> tuple[np.ndarray, np.ndarray]:
    x = np.array(xs)
    span = float(x.max() - x.min())
    grid = np.linspace(-1.0, 1.0, int(np.clip(16 * span / wavelength, 64, 8192)))
    steer = np.exp(2j * np.pi / wavelength * np.outer(grid, x))
    grid.setflags(write=False)
    steer.setflags(write=False)
    return grid, steer


#: Channels that keep less than this share of their power on one plane wave hold more than
#: one scatterer (real arrays' calibration errors of a few degrees keep 0.95-0.99 of it on
#: a point echo; OpenRadar's room frame: people 0.96-0.99, furniture cells 0.57-0.75).
COHERENT = 0.9
#: ... and the power off the plane wave must exceed what noise leaves there this rarely.
COHERENT_PFA = 1e-3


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
    grid, steer = _scan_grid(xs, wavelength)
    m = grid.size
    power = np.abs(amps @ steer.T) ** 2  # (K, M)
    i = np.argmax(power, axis=-1)
    inner = np.minimum(np.maximum(i, 1), m - 2)
    p0, p1, p2 = (power[np.arange(k_echo), inner + d] for d in (-1, 0, 1))
    denom = p0 - 2 * p1 + p2
    shift = np.where(denom < 0, 0.5 * (p0 - p2) / np.where(denom < 0, denom, -1.0), 0.0)
    du = grid[1] - grid[0]
    u = np.clip(grid[inner] + np.clip(shift, -0.5, 0.5) * du, -1.0, 1.0)
    # the parabola is biased by a fraction of a grid cell; the beamformer's own maximum is
    # the maximum-likelihood direction of one source: Newton steps on it in f = -u / lambda
    f = periodogram_peak(amps[:, None, :], xs, -u / wavelength, du / wavelength)
    u = np.clip(-f * wavelength, -1.0, 1.0)
    # a second lobe within 1 dB, a beamwidth or more away: grating lobes
    width = wavelength / (2 * span)
    far = np.abs(grid[None, :] - u[:, None]) > 2 * width
    second = np.max(np.where(far, power, 0.0), axis=-1)
    ambiguous = second > 10 ** (-0.1) * power[np.arange(k_echo), i]
    snr = np.abs(amps) ** 2 / max(noise_var, 1e-300)  # (K, C)
    u_std = np.sqrt(crb_direction(xs, snr, wavelength=wavelength))
    # the bound is one point's: channels that are not one plane wave (beyond their noise
    # and the array's calibration) hold several scatterers, whose directions a beam does
    # not tell apart
    s = np.exp(-2j * np.pi * np.outer(u, xs) / wavelength)
    total = np.sum(np.abs(amps) ** 2, axis=-1)
    on = np.abs(np.sum(np.conj(s) * amps, axis=-1)) ** 2 / xs.size
    off = 2 * (total - on) / max(noise_var, 1e-300)  # chi-square, 2 (C - 1) dof, in noise
    spread = (on < COHERENT * total) & (off > _chi2_level(2 * (xs.size - 1)))
    u_std = np.where(spread, np.maximum(u_std, width), u_std)
    return AzimuthResult(u, u_std, ambiguous)


@functools.lru_cache(maxsize=64)
def _chi2_level(dof: int) -> float:
    """What a chi-square of ``dof`` degrees of freedom exceeds with :data:`COHERENT_PFA`."""
    import scipy.special

    return 2.0 * float(scipy.special.gammainccinv(dof / 2, COHERENT_PFA))


@dataclass(frozen=True, eq=False)
class DirectionResult:
    """Direction cosines along ``x`` (azimuth) and ``z`` (elevation), one pair per echo.

    Attributes
    ----------
    u, w : ndarray, shape (K,)
        Direction cosines along the array's ``x`` and ``z``.
    covariance : ndarray, shape (K, 2, 2)
        Cramer-Rao covariance of ``(u, w)`` for one source at the measured SNR.
    ambiguous : ndarray of bool, shape (K,)
        A grating lobe reaches the peak's height within 1 dB.
    """

    u: np.ndarray
    w: np.ndarray
    covariance: np.ndarray
    ambiguous: np.ndarray


def has_elevation(virtual: np.ndarray, tol: float = 1e-6) -> bool:
    """True when virtual positions (C, 3) span two or more heights (``z``), each row x-wide."""
    z = np.round(np.asarray(virtual)[:, 2] / tol)
    return np.unique(z).size >= 2


def direction_2d(
    amps: np.ndarray, positions: np.ndarray, wavelength: float, noise_var: float
) -> DirectionResult:
    """Azimuth and elevation direction cosines from the channels of a 2-D virtual array.

    Parameters
    ----------
    amps : ndarray of complex, shape (K, C)
        Channel amplitudes of each echo.
    positions : ndarray, shape (C, 2)
        Virtual ``(x, z)`` positions ``p_t + p_r`` of the channels, metres.
    wavelength : float
    noise_var : float
        Noise variance of each amplitude.

    Returns
    -------
    DirectionResult

    Notes
    -----
    The beamformer ``|sum_c a_c exp(j k (u x_c + w z_c))|^2`` is scanned on a grid over the
    unit disc (eight points a beamwidth each way), then refined by Newton steps on each
    cosine in turn (:func:`periodogram_peak`) until neither moves (coordinate ascent: the
    2-D maximum, the maximum-likelihood direction of one source). The bound inverts the
    2 x 2 Fisher matrix ``2 k^2 sum_c snr_c (p_c - pbar)(p_c - pbar)^T``.
    """
    amps = np.atleast_2d(np.asarray(amps, complex))
    pos = np.asarray(positions, float).reshape(-1, 2)
    if amps.shape[-1] != pos.shape[0]:
        raise ValidationError(f"{amps.shape[-1]} channel amplitudes for {pos.shape[0]} positions")
    k_echo = amps.shape[0]
    k = 2 * np.pi / wavelength
    span = np.ptp(pos, axis=0)
    if (span <= 0).any():
        raise ValidationError(f"positions span {span.tolist()} m: a 2-D array needs both")
    m = [int(np.clip(16 * s / wavelength, 32, 1024)) for s in span]
    gu, gw = np.linspace(-1, 1, m[0]), np.linspace(-1, 1, m[1])
    su = np.exp(1j * k * np.outer(gu, pos[:, 0]))  # (Mu, C)
    sw = np.exp(1j * k * np.outer(gw, pos[:, 1]))  # (Mw, C)
    power = np.abs(np.einsum("kc,uc,wc->kuw", amps, su, sw)) ** 2
    inside = (gu[:, None] ** 2 + gw[None, :] ** 2) <= 1.0
    power = np.where(inside[None], power, -1.0)
    flat = power.reshape(k_echo, -1)
    best = np.argmax(flat, axis=-1)
    iu, iw = np.unravel_index(best, inside.shape)
    u, w = gu[iu].copy(), gw[iw].copy()
    du, dw = gu[1] - gu[0], gw[1] - gw[0]
    for e in range(k_echo):
        for _ in range(50):  # alternate: each cosine with the other's phases applied
            u0, w0 = u[e], w[e]
            yu = amps[e : e + 1] * np.exp(1j * k * w[e] * pos[:, 1])
            u[e] = -wavelength * periodogram_peak(yu, pos[:, 0], -u[e] / wavelength,
                                                   du / wavelength)
            yw = amps[e : e + 1] * np.exp(1j * k * u[e] * pos[:, 0])
            w[e] = -wavelength * periodogram_peak(yw, pos[:, 1], -w[e] / wavelength,
                                                   dw / wavelength)
            if max(abs(u[e] - u0), abs(w[e] - w0)) < 1e-10:
                break
    # a second lobe within 1 dB, two beamwidths or more away: grating lobes
    far = ((gu[:, None, None] - u) ** 2 / (wavelength / span[0]) ** 2
           + (gw[None, :, None] - w) ** 2 / (wavelength / span[1]) ** 2) > 4  # (Mu, Mw, K)
    second = np.max(np.where(np.moveaxis(far, -1, 0), power, 0.0).reshape(k_echo, -1), axis=-1)
    ambiguous = second > 10 ** (-0.1) * flat[np.arange(k_echo), best]
    snr = np.abs(amps) ** 2 / max(noise_var, 1e-300)  # (K, C)
    cov = np.full((k_echo, 2, 2), np.nan)
    for e in range(k_echo):
        q = snr[e]
        c = pos - (q[:, None] * pos).sum(axis=0) / max(q.sum(), 1e-300)
        fim = 2 * k**2 * (q[:, None, None] * c[:, :, None] * c[:, None, :]).sum(axis=0)
        if np.linalg.cond(fim) < 1e12:
            cov[e] = np.linalg.inv(fim)
    return DirectionResult(np.clip(u, -1, 1), np.clip(w, -1, 1), cov, ambiguous)
