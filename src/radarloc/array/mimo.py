"""Detections of one MIMO FMCW radar: range, radial velocity and azimuth from every channel.

The steps a TI-board user knows, with estimates refined to the Cramer-Rao bound:

1. a range-Doppler map of every virtual channel (:func:`radarloc.array.doppler.range_doppler`),
   integrated non-coherently over the channels;
2. 2-D CFAR (cell averaging or ordered statistic) and one peak per group of detections
   (:func:`radarloc.spectral.cfar_2d`, :func:`radarloc.spectral.peaks_2d`);
3. per peak, the beat and Doppler frequencies that maximise the channels' summed
   periodogram (Newton steps from the FFT cell, unwindowed: the maximum-likelihood estimate
   of one echo with a free amplitude per channel), the channels' amplitudes there, the TDM
   slot phases removed, and the direction from the virtual row: conventional beamforming
   (``'fft'``) or ESPRIT with forward-backward averaging on a uniform row (``'esprit'``,
   which separates echoes sharing a range-Doppler cell).
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.special

from .. import _accel
from .._validation import cached_call
from ..analysis.crlb import crb_direction, crb_frequency, crb_velocity
from ..constants import C
from ..data import FMCWData
from ..errors import ValidationError
from ..results import short_repr
from ..spectral import cfar_2d, esprit, matrix_pencil, peaks_2d, relax
from ..spectral import window as spectral_window
from . import _peak_kernel as _k
from .angle import _scan_grid, azimuth, azimuth_row, direction_2d, has_elevation, periodogram_peak
from .doppler import RangeDopplerMap, _map, tdm_compensate, velocity_axis

__all__ = ["MIMODetections", "detect_mimo", "ANGLE_METHODS"]

#: Direction estimators over the virtual row: the beamformer, and the super-resolution
#: estimators of radarloc.spectral on a uniform row's snapshot (undamped tones: forward-
#: backward averaging where the estimator has it).
_SUPER = {
    "esprit": lambda z, k: esprit(z, k, forward_backward=True),
    "matrix_pencil": lambda z, k: matrix_pencil(z, k, forward_backward=True),
    "relax": lambda z, k: relax(z, k),
}
ANGLE_METHODS = ("fft", *_SUPER)


@dataclass(frozen=True, eq=False)
class MIMODetections:
    """Echoes found in one frame of one MIMO radar, strongest first.

    Attributes
    ----------
    range, range_std : ndarray, shape (K,)
        Monostatic range (half the path), metres, and its Cramer-Rao sigma: the mean over
        the frame's samples (a moving object's range at the middle of the frame), its
        Doppler frequency taken out of the beat.
    velocity, velocity_std : ndarray, shape (K,)
        Radial velocity (m/s, positive receding) and its sigma; NaN without a chirp interval.
        Unfolded by the TDM slots' phases up to ``n lambda / 4T`` either way (``n`` the
        transmitters taking turns, ``T`` the chirp interval of one channel).
    u, u_std : ndarray, shape (K,)
        Direction cosine along the virtual row (``sin`` of the azimuth in the horizontal
        plane) seen from the row's phase centre (half the mean of the sums ``p_t + p_r``),
        and its sigma; NaN where the array cannot tell (one element, a grating lobe).
    snr_db : ndarray, shape (K,)
        SNR of the echo after integration over samples, chirps and channels, dB.
    cell : ndarray of int, shape (K, 2)
        ``(doppler_bin, range_bin)`` of the map the echo was detected in.
    ambiguous : ndarray of bool, shape (K,)
        The direction has a grating lobe within 1 dB, or the channels' TDM phases do not
        settle which alias of the Doppler frequency is the echo's (velocity and direction
        not vouched for).
    amplitudes : ndarray of complex, shape (K, P)
        Channel amplitudes of each echo, TDM slot phases removed and the data's
        ``channel_gain`` applied (ranges have its ``range_bias`` taken off).
    map : RangeDopplerMap
        The frame's map and its CFAR threshold, for plots (``details``).
    threshold : ndarray, shape (D, R)
        The CFAR threshold on ``map.power``.
    w, w_std : ndarray, shape (K,)
        Direction cosine along ``z`` (elevation) and its sigma, where the virtual array has
        vertical aperture (IWR6843AOP); NaN otherwise. There ``u`` comes from the whole
        array too (:func:`~radarloc.array.angle.direction_2d`). A cell that also holds an
        object's ground paths (which arrive from below the ground) biases ``w``: the
        pipeline fits the paths apart before it uses an elevation.
    """

    range: np.ndarray
    range_std: np.ndarray
    velocity: np.ndarray
    velocity_std: np.ndarray
    u: np.ndarray
    u_std: np.ndarray
    snr_db: np.ndarray
    cell: np.ndarray
    ambiguous: np.ndarray
    amplitudes: np.ndarray
    map: object
    threshold: np.ndarray
    w: np.ndarray | None = None
    w_std: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.range.shape[0])

    def take(self, keep: np.ndarray) -> MIMODetections:
        """The detections ``keep`` selects (a boolean mask or indices); the map unchanged."""
        idx = np.arange(len(self))[np.asarray(keep)]
        per = {f.name: getattr(self, f.name)[idx] for f in dataclasses.fields(self)
               if f.name not in ("map", "threshold") and getattr(self, f.name) is not None}
        return dataclasses.replace(self, **per)

    def plot(self, ax=None, **options):
        """:func:`radarloc.plotting.plot_range_doppler` of this frame (matplotlib needed)."""
        from ..plotting import plot_range_doppler

        return plot_range_doppler(self, ax=ax, **options)


MIMODetections.__repr__ = short_repr  # type: ignore[method-assign]


def _channel_power(cube: np.ndarray) -> np.ndarray:
    """The channels' summed power of a map (P, D, R) -> (D, R), double precision."""
    if _accel.available():
        return _k._channel_power(cube)
    return (cube.real**2 + cube.imag**2).sum(axis=0, dtype=float)


#: Cells of a map's median noise estimate at least (:func:`detect_mimo`).
MEDIAN_CELLS = 1024


def _enbw(window: object, n: int) -> float:
    """``n sum w^2 / (sum w)^2``, a window-normalised FFT cell's noise power.

    In units of the noise power of an unwindowed, ``1 / n``-normalised cell.
    """
    return cached_call(_enbw_of, window, n)


@functools.lru_cache(maxsize=32)
def _enbw_of(window: object, n: int) -> float:
    w = spectral_window(window, n)
    return float(n * np.sum(w**2) / np.sum(w) ** 2)


def _virtual_array(positions: np.ndarray, pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    """``(virtual (C, 3), the azimuth row's indices, elevation?)`` of a radar's channels.

    ``virtual = p_t + p_r``; elevation where the array spans heights and is x-wide. The same
    radar frame after frame: cached, read-only.
    """
    pos, pr = np.asarray(positions, float), np.asarray(pairs, np.int64)
    return _virtual_array_of(pos.tobytes(), pos.shape, pr.tobytes(), pr.shape)


@functools.lru_cache(maxsize=16)
def _virtual_array_of(pos: bytes, pos_shape: tuple, pairs: bytes, pairs_shape: tuple):
    p = np.frombuffer(pos).reshape(pos_shape)
    pr = np.frombuffer(pairs, np.int64).reshape(pairs_shape)
    virtual = p[pr[:, 0]] + p[pr[:, 1]]
    row = azimuth_row(virtual)
    elevation = has_elevation(virtual) and np.ptp(virtual[:, 0]) > 0
    virtual.setflags(write=False)
    row.setflags(write=False)
    return virtual, row, bool(elevation)


@functools.lru_cache(maxsize=64)
def _gamma_median(p: int) -> float:
    """The median of a sum of ``p`` unit exponential powers (the Gamma(p) distribution)."""
    return float(scipy.special.gammaincinv(p, 0.5))


def detect_mimo(
    data: FMCWData,
    *,
    frame: int = 0,
    channels: object = None,
    window: object = "hann",
    doppler_window: object = "hann",
    remove_static: bool = False,
    method: Literal["ca", "os"] = "ca",
    guard: int | tuple[int, int] | None = None,
    train: int | tuple[int, int] | None = None,
    pfa: float = 1e-6,
    angle: Literal["fft", "esprit", "matrix_pencil", "relax"] = "fft",
    max_detections: int = 64,
) -> MIMODetections:
    """Range, radial velocity and direction of every echo CFAR finds in one frame.

    Parameters
    ----------
    data : FMCWData
        One radar's channels (``pairs`` into ``positions``); ``chirp_interval`` and
        ``chirp_offset`` give velocities and the TDM phase correction.
    frame : int
    channels : array_like of int, optional
        The channels (indices into ``pairs``) of the radar; default all.
    window, doppler_window : str or tuple
        Windows of the range and Doppler FFTs of the map (detection only: the refined
        estimates use every sample with equal weight).
    remove_static : bool
        Remove what does not move first (:func:`~radarloc.array.doppler.range_doppler`).
    method, guard, train, pfa
        The 2-D CFAR (:func:`radarloc.spectral.cfar_2d`); by default guard 2 and training
        4 Doppler cells (fewer where the frame has fewer than 13 chirps), guard 2 and
        training 8 range cells.
    angle : {'fft', 'esprit', 'matrix_pencil', 'relax'}
        Conventional beamforming over the virtual row, or a super-resolution estimator of
        :mod:`radarloc.spectral` (order by MDL, forward-backward averaging for ESPRIT and the
        matrix pencil) on a uniform row of 4 or more elements, one detection per direction
        found (a ValidationError for an array without such a row, or with vertical
        aperture, whose directions are the 2-D beamformer's).
    max_detections : int
        The strongest peaks kept.

    Returns
    -------
    MIMODetections

    Notes
    -----
    The sigmas are Cramer-Rao bounds at the measured SNR: for the beat
    :func:`~radarloc.analysis.crb_frequency` over the ``N`` samples of a chirp with the
    SNR of all chirps and channels, for the Doppler frequency the same over the ``M`` chirps
    (:func:`~radarloc.analysis.crb_velocity`), for the direction
    :func:`~radarloc.analysis.crb_direction`. The noise is the map's median cell.
    Chirps a recording lost are zeros here: they lower the SNR and raise Doppler sidelobes.
    """
    if not isinstance(data, FMCWData):
        raise ValidationError(f"data must be FMCWData, got {type(data).__name__}")
    if angle not in ANGLE_METHODS:
        raise ValidationError(f"angle={angle!r}; expected one of {ANGLE_METHODS}")
    w = data.waveform
    nf, p_all, m, n = data.samples.shape
    if not (isinstance(frame, (int, np.integer)) and 0 <= frame < nf):
        raise ValidationError(f"frame={frame!r}; data hold frames 0..{nf - 1}")
    ch = np.arange(p_all) if channels is None else np.asarray(channels, int).reshape(-1)
    if ch.size == 0 or ch.min() < 0 or ch.max() >= p_all:
        raise ValidationError(f"channels={channels!r} must index the {p_all} channels")
    if not (isinstance(max_detections, (int, np.integer)) and max_detections >= 1):
        raise ValidationError(f"max_detections={max_detections!r} must be an integer >= 1")
    everyone = ch.size == p_all and bool((ch == np.arange(p_all)).all())
    x = data.samples[frame] if everyone else data.samples[frame, ch]  # a view when it can
    if not np.iscomplexobj(x):
        x = x.astype(float)
    if not isinstance(remove_static, bool):
        raise ValidationError(f"remove_static={remove_static!r} must be True or False")
    # FMCWData's samples are checked (finite, numeric): the map is made without again. It
    # finds echoes and where to start their estimates, which use the samples themselves:
    # single precision is enough for it (its noise is 80 dB over rounding)
    cube = _map(x, window, doppler_window, n, m, remove_static, single=True)
    power = _channel_power(cube)
    d_bins, r_bins = power.shape
    lam = w.phase_wavelength()
    dt = data.chirp_interval
    offsets = np.zeros(ch.size) if dt is None else data.chirp_offset[ch]
    vel_axis = (np.full(d_bins, np.nan) if dt is None
                else velocity_axis(d_bins, wavelength=lam, chirp_interval=dt))

    if guard is None and train is None:  # (2, 2) and (4, 8), shrunk to fit a short frame
        h = (min(6, (d_bins - 1) // 2), min(10, (r_bins - 1) // 2))
        guard = (min(2, h[0] // 3), min(2, h[1] // 5))
        train = (h[0] - guard[0], h[1] - guard[1])
    guard = (2, 2) if guard is None else guard
    train = (4, 8) if train is None else train
    res = cfar_2d(power, method=method, guard=guard, train=train, pfa=pfa)
    peaks = peaks_2d(power, res.detections)[:max_detections]
    # a cell's noise power per channel from the map's median cell (echoes barely move it):
    # the sum of P channels' exponential noise powers has the Gamma(P) distribution
    # (every other cell each way of a large map: the median of thousands of cells is within
    # about 1 % of the whole map's)
    cells = power[::2, ::2] if power.size >= 4 * MEDIAN_CELLS else power
    med = float(np.median(cells)) / _gamma_median(ch.size)
    noise = np.full(ch.size, med)
    rd = RangeDopplerMap(cube, power, w.range_axis()[:r_bins], vel_axis, noise)
    # per-sample noise variance of the channels (the map's cells are window-normalised)
    var = float(noise.mean()) * n * m / (_enbw(window, n) * _enbw(doppler_window, m))
    if remove_static:
        x = x - x.mean(axis=-2, keepdims=True)
    virtual, row, elevation = _virtual_array(data.positions, data.pairs[ch])
    xs = virtual[row, 0]
    if angle != "fft" and (elevation or xs.size < 4 or _uniform_step(xs) is None):
        why = ("has vertical aperture (its directions come from the 2-D beamformer)"
               if elevation else f"has {xs.size} elements on its row" if xs.size < 4
               else "has no uniform row")
        raise ValidationError(
            f"angle={angle!r} needs one uniform row of 4 or more virtual elements; this "
            f"radar's array {why}: use angle='fft'"
        )
    t_m, t_n = np.arange(m), np.arange(n)
    k_p = len(peaks)
    dd, rr = peaks[:, 0].astype(int), peaks[:, 1].astype(int)
    # start at the windowed map's peak, a parabola through the log power each way
    fd_c = (dd + _vertices(power, dd, rr, 0, True) - d_bins // 2) / d_bins  # cycles/chirp
    fb_c = (rr + _vertices(power, dd, rr, 1, False)) / n
    # slow time at the FFT beat, fast time at the refined Doppler (separable for one echo);
    # every peak at once: one product over the samples, then over the chirps
    y_slow = np.moveaxis((x.reshape(-1, n) @ np.exp(-2j * np.pi * np.outer(t_n, fb_c)))
                         .reshape(ch.size, m, k_p), -1, 0)  # (K, C, M)
    # cycles a loop are known modulo 1 (whole turns between loops are not seen): the one in
    # [-0.5, 0.5), which the beat's range-Doppler coupling below takes (folds are TDM's)
    fd = (periodogram_peak(y_slow, t_m, fd_c, 0.5 / m) + 0.5) % 1.0 - 0.5
    y_fast = np.moveaxis(np.exp(-2j * np.pi * np.outer(fd, t_m)) @ x, 1, 0)  # (K, C, N)
    fb = periodogram_peak(y_fast, t_n, fb_c, 0.5 / n)
    e = np.exp(-2j * np.pi * np.outer(fb, t_n))  # (K, N)
    amps = np.einsum("kcn,kn->kc", y_fast, e) / (m * n)  # least-squares amplitudes, one echo
    if data.channel_gain is not None:  # the calibration (TI's compRangeBiasAndRxChanPhase)
        amps = amps * data.channel_gain[ch]
    fold, doubt = np.zeros(k_p), np.zeros(k_p, bool)
    # (antennas all at one place, as a capture read without a board puts them, say nothing
    # of the folds: the channels' phases are then the array's, unknown, not the Doppler's)
    if dt is not None and k_p and xs.size >= 2 and np.ptp(offsets[row]) > 0 and np.ptp(xs) > 0:
        fold, doubt = _doppler_folds(amps[:, row], offsets[row] / dt, fd, xs, lam, var / (m * n))
    fd_hz = (fd + fold) / dt if dt is not None else np.zeros(k_p)
    amps = tdm_compensate(amps, fd_hz, offsets)
    snr_sample = (np.abs(amps) ** 2).sum(axis=-1) / max(var, 1e-300)  # all channels, a sample
    # the beat carries the Doppler frequency too (range-Doppler coupling)
    r_beat = w.range_from_beat(fb * w.sample_rate - fd_hz) if k_p else np.zeros(0)
    rng_m = r_beat - data.range_bias
    # phases turn with the carrier at the mean sample less the beat (FMCW docs)
    lam_e = np.asarray(w.phase_wavelength(np.maximum(r_beat, 0.0)), float).reshape(-1)
    rng_std = np.sqrt(crb_frequency(n, snr_sample * m, fs=w.sample_rate)) * C / (2 * w.slope)
    if dt is not None and m >= 2:
        vel = lam_e / 2 * fd_hz
        # the bound scales with the wavelength squared: one evaluation, each its own
        vel_std = lam_e * np.sqrt(crb_velocity(m, snr_sample * n, wavelength=1.0,
                                               chirp_interval=dt))
    else:
        vel, vel_std = np.full(k_p, np.nan), np.full(k_p, np.nan)
    noise_amp = var / (m * n)
    snr_db = 10 * np.log10(np.maximum(snr_sample * m * n, 1e-300))
    found = _directions_of(amps, virtual, row, elevation, angle, lam, lam_e, noise_amp)
    return _detections(found, rng_m, rng_std, vel, vel_std, snr_db, dd, rr, doubt, amps, rd,
                       res.threshold, ch.size)


#: A Doppler alias fits the channels' TDM phases better than every other by this many
#: noise powers of an amplitude, or the fold is in doubt (the MDL's 10: a likelihood
#: ratio of about 150).
FOLD_MARGIN = 10.0


def _doppler_folds(z: np.ndarray, slot: np.ndarray, fd: np.ndarray, xs: np.ndarray, lam: float,
                   noise_amp: float) -> tuple[np.ndarray, np.ndarray]:
    """Which alias of each echo's Doppler frequency its channels' TDM phases fit.

    The chirps of one channel measure the Doppler frequency ``fd`` (cycles a loop, (K,))
    only modulo one; each channel also fires ``slot`` (C,) of a loop later, so an alias
    ``fd + k`` turns the channels by ``exp(-2j pi (fd + k) slot)``, and only the true one
    leaves the row's amplitudes ``z`` (K, C) a plane wave. Of the ``n`` aliases in
    ``[-n / 2, n / 2)`` (``n`` the distinct slots: the velocities ``n`` times as far either
    way), the one whose compensated amplitudes give the largest beamformer peak over the
    row ``xs`` is taken. Returns ``(k, doubt)``: ``doubt`` where the best exceeds the next
    by less than :data:`FOLD_MARGIN` noise powers (``noise_amp`` that of one amplitude).
    """
    n_slots = len(set(np.round(np.asarray(slot) * 1e6).tolist()))
    steer = _scan_grid(xs, lam)[1]  # (G, C)
    fold, doubt = np.zeros(len(fd)), np.zeros(len(fd), bool)
    for i, f in enumerate(np.asarray(fd, float).tolist()):
        ks = [k for k in range(-n_slots, n_slots + 1) if -n_slots / 2 <= f + k < n_slots / 2]
        a = z[i] * np.exp(-2j * np.pi * np.outer(f + np.array(ks, float), slot))  # (Q, C)
        peak = np.max(np.abs(a @ steer.T) ** 2, axis=-1)  # (Q,)
        order = np.argsort(-peak)
        fold[i] = ks[order[0]]
        if len(ks) > 1:  # the unexplained energy's drop, in noise powers of one amplitude
            gain = (peak[order[0]] - peak[order[1]]) / xs.size / max(noise_amp, 1e-300)
            doubt[i] = gain < FOLD_MARGIN
    return fold, doubt


def _vertices(power: np.ndarray, dd: np.ndarray, rr: np.ndarray, axis: int,
              circular: bool) -> np.ndarray:
    """Offsets (bins, within +-1/2) of parabolas' vertices through the log power each way.

    At the cells ``(dd, rr)`` of ``power`` (D, R), along ``axis``; zero at an end of an
    axis that does not wrap, and where the three cells are not concave.
    """
    n = power.shape[axis]
    i = dd if axis == 0 else rr
    inside = np.ones(i.size, bool) if circular else (i > 0) & (i < n - 1)

    def log_at(step: int) -> np.ndarray:
        j = (i + step) % n
        return np.log(np.maximum(power[j, rr] if axis == 0 else power[dd, j], 1e-300))

    a, b, c = log_at(-1), log_at(0), log_at(1)
    den = a - 2 * b + c
    ok = inside & (den < 0)
    return np.where(ok, np.clip(0.5 * (a - c) / np.where(ok, den, -1.0), -0.5, 0.5), 0.0)


def _uniform_step(xs: np.ndarray) -> float | None:
    """The element spacing of a row whose sorted positions are uniform (to 1 um), else None."""
    s = np.sort(xs)
    d = np.diff(s)
    if d.size == 0 or d[0] <= 0 or np.ptp(d) > 1e-6:
        return None
    return float(d[0])


def _directions(z: np.ndarray, xs: np.ndarray, lam: float, noise_amp: float, angle: str):
    """``(u, u_std, ambiguous)`` of each direction in a row's amplitudes ``z`` (C,).

    By the super-resolution estimator ``angle`` on the uniform row ``xs`` (4 or more
    elements: :func:`detect_mimo` checks); the beamformer's one direction where it finds
    none.
    """
    step = _uniform_step(xs)
    order = np.argsort(xs)
    kmax = max(1, xs.size // 3)
    res = _SUPER[angle](z[order], "mdl" if kmax > 1 else 1)
    f = res.frequencies[res.valid][:kmax]
    amps = res.amplitudes[res.valid][:kmax]
    # a component 20 dB under the strongest is the array's model error (near field,
    # element gains), not an echo: sidelobes of a uniform row are at -13 dB
    keep = np.abs(amps) >= 0.1 * np.abs(amps).max() if amps.size else amps.astype(bool)
    f, amps = f[keep], amps[keep]
    if f.size:
        # element c at x_c: phase -k x_c u, so the tone over the sorted row is
        # f = -step u / lambda cycles per element
        f = (f + 0.5) % 1.0 - 0.5
        u = -f * lam / step
        ok = np.abs(u) <= 1
        out = []
        for ui, ai in zip(u[ok], amps[ok], strict=True):
            var = crb_direction(xs, np.abs(ai) ** 2 / max(noise_amp, 1e-300), wavelength=lam)
            out.append((float(ui), float(np.sqrt(var)), bool(step > lam / 2 * (1 + 1e-6))))
        if out:
            return out
    az = azimuth(z[None, :], xs, lam, noise_amp)
    return [(float(az.u[0]), float(az.u_std[0]), bool(az.ambiguous[0]))]


def _directions_of(amps, virtual, row, elevation: bool, angle: str, lam: float, lam_e,
                   noise_amp: float) -> list:
    """Each peak's directions ``[(u, u_std, ambiguous, w, w_std), ...]`` from its amplitudes.

    A 2-D array: azimuth and elevation together from every channel; else the virtual row's
    beamformer (``angle='fft'``) or a super-resolution estimator (one or more directions).
    """
    k_p = amps.shape[0]
    xs = virtual[row, 0]
    if elevation:  # a 2-D array: azimuth and elevation together, from every channel
        found = []
        for i in range(k_p):
            d2 = direction_2d(amps[i : i + 1], virtual[:, [0, 2]], lam_e[i], noise_amp)
            su, sw = np.sqrt(np.diag(d2.covariance[0]))
            found.append([(float(d2.u[0]), float(su), bool(d2.ambiguous[0]), float(d2.w[0]),
                           float(sw))])
    elif angle == "fft":
        # the beamformer's maximum is a spatial frequency (cycles a metre): one scan of
        # every peak at the radar's wavelength, each direction cosine at its own
        az = azimuth(amps[:, row], xs, lam, noise_amp)
        scale = lam_e / lam
        found = [[(float(np.clip(az.u[i] * scale[i], -1, 1)), float(az.u_std[i] * scale[i]),
                   bool(az.ambiguous[i]), np.nan, np.nan)] for i in range(k_p)]
    else:
        found = [[(*t, np.nan, np.nan) for t in _directions(amps[i, row], xs, lam_e[i],
                                                             noise_amp, angle)]
                 for i in range(k_p)]
    return found


def _detections(found, rng_m, rng_std, vel, vel_std, snr_db, dd, rr, doubt, amps, rd, threshold,
                n_ch: int) -> MIMODetections:
    """The peaks' estimates as :class:`MIMODetections`: one row per direction found."""
    k_p = len(found)
    out = []
    for i in range(k_p):
        for u, u_std, amb, el, el_std in found[i]:
            out.append((rng_m[i], rng_std[i], vel[i], vel_std[i], u, u_std, snr_db[i], dd[i],
                        rr[i], amb or bool(doubt[i]), amps[i], el, el_std))
    k = len(out)
    cols = list(zip(*out, strict=True)) if k else [()] * 13

    def col(i, dtype=float):
        return np.asarray(cols[i], dtype) if k else np.zeros(0, dtype)

    return MIMODetections(
        range=col(0), range_std=col(1), velocity=col(2), velocity_std=col(3),
        u=col(4), u_std=col(5), snr_db=col(6),
        cell=np.column_stack([col(7, int), col(8, int)]) if k else np.zeros((0, 2), int),
        ambiguous=col(9, bool),
        amplitudes=np.asarray(cols[10], complex) if k else np.zeros((0, n_ch), complex),
        map=rd, threshold=threshold, w=col(11), w_std=col(12),
    )
