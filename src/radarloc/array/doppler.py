"""Range-Doppler maps of the virtual channels of one FMCW radar (fast time, then slow time).

Chirp ``m`` of channel ``c`` of an echo at range ``R`` and radial velocity ``v`` (positive
receding) carries ``a_c exp(2j pi (f_b n / f_s + f_D (m T + t_c)))``: a beat ``f_b`` in fast
time (:meth:`radarloc.waveform.FMCW.beat_frequency`) and the Doppler frequency
``f_D = 2 v / lambda`` in slow time, sampled every ``T`` (the chirp interval) from the
channel's time-division slot ``t_c``. A range FFT over the samples of each chirp and a
Doppler FFT over the chirps put the echo in one cell; the slot offsets turn each channel's
phase by ``2 pi f_D t_c``, which :func:`tdm_compensate` removes before angles are measured.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.fft

from .._signal import as_samples
from .._validation import as_int, cached_call
from ..errors import ValidationError
from ..spectral import window as spectral_window

__all__ = ["RangeDopplerMap", "range_doppler", "velocity_axis", "tdm_compensate"]


@dataclass(frozen=True, eq=False)
class RangeDopplerMap:
    """Range-Doppler spectra of every channel of one frame.

    Attributes
    ----------
    cube : ndarray of complex, shape (P, D, R)
        Channel ``p``'s spectrum, Doppler bins (zero velocity in the middle: bin ``D // 2``)
        by range bins; a tone of amplitude ``a`` on a bin has ``|cube| = |a|``.
    power : ndarray, shape (D, R)
        ``|cube|^2`` summed over the channels (non-coherent integration).
    range : ndarray, shape (R,)
        Metres at each range bin (the monostatic range of the beat).
    velocity : ndarray, shape (D,)
        Radial velocity at each Doppler bin, m/s (positive receding); NaN when the chirp
        interval is unknown.
    noise : ndarray, shape (P,)
        Noise power of one cell of each channel, from the median cell of ``power``.
    """

    cube: np.ndarray
    power: np.ndarray
    range: np.ndarray
    velocity: np.ndarray
    noise: np.ndarray


def velocity_axis(n_doppler: int, *, wavelength: float, chirp_interval: float) -> np.ndarray:
    """Radial velocities (m/s) of ``n_doppler`` centred Doppler bins.

    Bin ``d`` is the Doppler frequency ``(d - D // 2) / (D T)``, so the unambiguous interval
    is ``|v| < lambda / (4 T)``.
    """
    d = np.arange(n_doppler) - n_doppler // 2
    return wavelength / 2 * d / (n_doppler * chirp_interval)


def range_doppler(
    x: object,
    *,
    window: object = "hann",
    doppler_window: object = "hann",
    n_range: int | None = None,
    n_doppler: int | None = None,
    remove_static: bool = False,
) -> np.ndarray:
    """Range-Doppler spectra, ``(..., chirps, samples) -> (..., n_doppler, n_range)``.

    Parameters
    ----------
    x : array_like, shape (..., M, N)
        Beat samples, ``M`` chirps of ``N`` samples (real or complex).
    window, doppler_window : str or tuple
        Windows of the range and Doppler FFTs (:func:`scipy.signal.get_window` names).
    n_range, n_doppler : int, optional
        FFT lengths (zero padding); default ``N`` and ``M``.
    remove_static : bool
        Subtract each sample's mean over the chirps first: what does not move (static
        clutter, the radar's own leakage) leaves the map, and with it every static object.

    Returns
    -------
    ndarray of complex, shape (..., n_doppler, n_range)
        Doppler axis centred (``fftshift``): zero velocity at bin ``n_doppler // 2``; each
        axis scaled by its window's sum (as :func:`radarloc.spectral.range_profile` does),
        so a tone's peak is its amplitude. A real beat keeps the positive range bins only
        (``n_range // 2``); single-precision samples give a single-precision map.
    """
    xs = as_samples(x, min_samples=1, keep_single=True)
    if xs.ndim < 2:
        raise ValidationError(f"x must have chirps and samples last, got shape {xs.shape}")
    if not isinstance(remove_static, bool):
        raise ValidationError(f"remove_static={remove_static!r} must be True or False")
    m, n = xs.shape[-2:]
    n_r = n if n_range is None else as_int("n_range", n_range, n)
    n_d = m if n_doppler is None else as_int("n_doppler", n_doppler, m)
    return _map(xs, window, doppler_window, n_r, n_d, remove_static)


def _map(xs: np.ndarray, window, doppler_window, n_r: int, n_d: int, remove_static: bool,
         single: bool = False):
    """:func:`range_doppler` of checked, finite samples (``FMCWData``'s are).

    ``single``: the map in single precision whatever the samples' (else single precision
    samples give a single precision map).
    """
    m, n = xs.shape[-2:]
    if remove_static:
        xs = xs - xs.mean(axis=-2, keepdims=True)
    low = single or xs.dtype in (np.float32, np.complex64)
    out = xs.astype(np.complex64 if low else np.complex128)  # a copy, rounded once
    out *= cached_call(_weights, window, doppler_window, m, n, n_d, low)
    spec = scipy.fft.fft2(out, s=(n_d, n_r), axes=(-2, -1), overwrite_x=True)
    return spec[..., : n_r // 2] if not np.iscomplexobj(xs) else spec


@functools.lru_cache(maxsize=16)
def _weights(window, doppler_window, m: int, n: int, n_d: int, single: bool) -> np.ndarray:
    """The map's weights of each chirp and sample (M, N), read-only.

    Both windows at once, each scaled by its sum (range_profile's scaling), for one 2-D
    FFT; the Doppler axis centred (fftshift's roll by ``n_d // 2``) by modulating the
    chirps with ``exp(2j pi m (n_d // 2) / n_d)``, +-1 for an even ``n_d`` (real weights).
    """
    wd, wr = spectral_window(doppler_window, m), spectral_window(window, n)
    k = np.arange(m)
    turn = (1.0 - 2.0 * (k % 2)) if n_d % 2 == 0 else np.exp(2j * np.pi * k * (n_d // 2) / n_d)
    w2 = np.outer(turn * wd / wd.sum(), wr / wr.sum())
    if single:
        w2 = w2.astype(np.complex64 if np.iscomplexobj(w2) else np.float32)
    w2.setflags(write=False)
    return w2


def tdm_compensate(amplitudes: object, doppler: object, offsets: object) -> np.ndarray:
    """Remove the Doppler phase of each channel's time-division slot.

    Parameters
    ----------
    amplitudes : array_like of complex, shape (..., P)
        Channel amplitudes of one echo (e.g. a range-Doppler cell of every channel).
    doppler : array_like, shape (...)
        The echo's Doppler frequency, Hz (``2 v / lambda``).
    offsets : array_like, shape (P,)
        Each channel's chirp start within a loop, seconds (``FMCWData.chirp_offset``).

    Returns
    -------
    ndarray of complex, shape (..., P)
        ``amplitudes * exp(-2j pi f_D t_p)``: the phases of simultaneous channels.

    Notes
    -----
    A Doppler frequency measured modulo ``1 / T`` (a velocity beyond the unambiguous
    interval) leaves a phase step of ``2 pi t_p / T`` between slots: the angle is then
    wrong, as in every TDM-MIMO radar without a velocity disambiguation.
    """
    a = np.asarray(amplitudes, complex)
    fd = np.asarray(doppler, float)[..., None]
    return a * np.exp(-2j * np.pi * fd * np.asarray(offsets, float))
