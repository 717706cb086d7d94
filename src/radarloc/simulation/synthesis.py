"""Signal synthesis: FMCW beat samples and stepped-frequency S-parameters of a scene."""

from __future__ import annotations

import numpy as np

from .._validation import as_float, as_int
from ..data import FMCWData, SweepData
from ..errors import ValidationError
from ..limits import check_bytes, check_count, check_range
from ..waveform import FMCW, SteppedFrequency
from .paths import Echoes, echo_paths
from .scene import Scene

__all__ = ["fmcw_beat", "sweep_sparameters", "noise_variance"]


def noise_variance(
    echoes: Echoes, *, snr_db: float | None, noise_std: float | None, real: bool
) -> float:
    """Noise variance per sample from a per-sample SNR of the strongest echo, or absolute.

    ``snr_db`` is ``10 log10(P_s / sigma^2)`` per sample, ``P_s`` the power of the strongest
    echo over all channels (``|A|^2`` for a complex exponential, ``|A|^2 / 2`` for a real
    sinusoid) and ``sigma^2 = E|e|^2`` the noise power of one sample. After an ``N``-point
    FFT (no window) that echo's peak stands ``snr_db + 10 log10 N`` dB above the noise, and
    averaging ``M`` chirps adds ``10 log10 M`` dB more.
    """
    if snr_db is not None and noise_std is not None:
        raise ValidationError("give snr_db or noise_std, not both")
    if noise_std is not None:
        return float(as_float("noise_std", noise_std, nonnegative=True)) ** 2
    if snr_db is None:
        return 0.0
    q = check_range("snr_db", snr_db)
    peak = float(np.max(np.abs(echoes.amplitudes), initial=0.0)) ** 2
    if peak == 0:
        raise ValidationError("snr_db needs at least one echo with non-zero amplitude")
    return (0.5 * peak if real else peak) / 10 ** (q / 10)


def check_samples_size(what: str, frames: int, channels: int, per_channel: int, real: bool):
    """Refuse a simulation whose samples (and noise) would exceed the memory limit.

    ``per_channel`` samples a frame and channel; the noise takes about twice the samples'
    memory while it is drawn. ``what`` names the request in the message.
    """
    n = float(frames) * channels * per_channel * (8 if real else 16)
    check_bytes(f"{what}: {frames} frames x {channels} channels x {per_channel} samples", 3 * n)


def _noise(rng: np.random.Generator, shape: tuple[int, ...], var: float, real: bool) -> np.ndarray:
    if real:
        return np.sqrt(var) * rng.standard_normal(shape)
    return np.sqrt(var / 2) * (rng.standard_normal(shape) + 1j * rng.standard_normal(shape))


def fmcw_beat(
    scene: Scene,
    waveform: FMCW,
    *,
    frames: int = 1,
    snr_db: float | None = None,
    noise_std: float | None = None,
    pairs: object = None,
    rng: object = None,
    chirp_interval: float | None = None,
    chirp_offset: object = None,
) -> FMCWData:
    """Beat samples of every channel of ``scene`` for an FMCW chirp sequence (Laribi 2017 Sect 2-3).

    Parameters
    ----------
    scene : Scene
    waveform : FMCW
        Real or complex (I/Q) beat, ``chirps_per_frame`` chirps per frame.
    frames : int
        Independent noise realisations of the (static) scene.
    snr_db : float, optional
        Per-sample SNR of the strongest echo (see :func:`noise_variance`); no noise when
        both ``snr_db`` and ``noise_std`` are None.
    noise_std : float, optional
        Absolute noise standard deviation per sample instead (``sqrt(E|e|^2)``).
    pairs : array_like of int, shape (P, 2), optional
        ``(transmitter, receiver)`` channels; default every pair.
    rng : None, int or numpy.random.Generator
        Seed or generator for the noise.
    chirp_interval : float, optional
        Seconds from one chirp of a channel to its next (a TDM-MIMO loop: transmitters x
        chirp period); needed when a scatterer moves. The data carry it.
    chirp_offset : array_like, shape (P,), optional
        Each channel's chirp start within the interval (its TDM slot), seconds; zeros by
        default.

    Returns
    -------
    FMCWData
        ``samples`` of shape (frames, P, chirps, samples_per_chirp); ``truth`` holds the
        :class:`Echoes` (of the scene at time 0 when it moves).

    Notes
    -----
    Dechirping the echo of path length ``L`` (delay ``tau = L / c``) of a chirp
    ``exp(2j pi (f0 t + S t^2 / 2))`` gives
    ``A exp(2j pi (f0 tau + S tau t - S tau^2 / 2))``, ``t = n / fs``: a beat at
    ``S tau = S L / c``, which :meth:`FMCW.range_from_beat` maps to ``L / 2`` (the range
    for a monostatic echo, half the path for a bistatic one). A real beat is the real part.
    A static scene gives every chirp of a frame the same echoes. When scatterers move, the
    paths are computed at the start of each chirp of each channel (chirp ``m`` of channel
    ``p`` at ``m T + t_p``, every frame the same times) and, within the chirp, change at
    the rate they have over one sample span (``tau`` linear in ``t``: the Doppler shift in
    fast time and the range migration from chirp to chirp both follow).

    Examples
    --------
    >>> from radarloc.simulation import Scene, Sensor, Scatterers, fmcw_beat
    >>> from radarloc.waveform import FMCW
    >>> w = FMCW(carrier=77e9, bandwidth=3e9, chirp_duration=64e-6,
    ...          samples_per_chirp=256, sample_rate=4e6)
    >>> scene = Scene([Sensor((0, 0, 0.5))], Scatterers.point((0, 4.0, 0.5)))
    >>> fmcw_beat(scene, w, frames=2, snr_db=20, rng=0).samples.shape
    (2, 1, 1, 256)
    """
    if not isinstance(waveform, FMCW):
        raise ValidationError(f"waveform must be an FMCW, got {type(waveform).__name__}")
    nf = check_count("frames", as_int("frames", frames))
    gen = np.random.default_rng(rng)
    echoes = echo_paths(scene, pairs)
    real = not waveform.complex_beat
    per = waveform.chirps_per_frame * waveform.samples_per_chirp
    check_samples_size("fmcw_beat", nf, echoes.pairs.shape[0], per, real)
    var = noise_variance(echoes, snr_db=snr_db, noise_std=noise_std, real=real)
    p = echoes.pairs.shape[0]
    tau = np.where(echoes.exists, echoes.delays, 0.0).reshape(p, -1)  # (P, E)
    amp = np.where(echoes.exists, echoes.amplitudes, 0.0).reshape(p, -1)
    t = np.arange(waveform.samples_per_chirp) / waveform.sample_rate
    s, f0 = waveform.slope, waveform.carrier
    clean = np.zeros((p, waveform.samples_per_chirp), np.complex128)
    step = max(1, 2**22 // max(t.size * p, 1))
    for e0 in range(0, tau.shape[1], step):
        tt, aa = tau[:, e0 : e0 + step, None], amp[:, e0 : e0 + step, None]
        phase = f0 * tt + s * tt * t - 0.5 * s * tt**2
        clean += (aa * np.exp(2j * np.pi * phase)).sum(axis=1)
    timing = {}
    if chirp_interval is not None or chirp_offset is not None or scene.scatterers.moving:
        if chirp_interval is None:
            raise ValidationError(
                "moving scatterers need chirp_interval (seconds from a channel's chirp to its "
                "next)"
            )
        offsets = np.zeros(p) if chirp_offset is None else np.asarray(chirp_offset, float)
        timing = {"chirp_interval": chirp_interval, "chirp_offset": offsets}
        # checked as the data check them, before any work
        FMCWData(np.zeros((1, p, waveform.chirps_per_frame, waveform.samples_per_chirp),
                          complex if not real else float), waveform, echoes.pairs,
                 scene.positions, **timing)
    if scene.scatterers.moving:
        clean = _moving_beat(scene, waveform, echoes.pairs, float(chirp_interval), offsets)
        if real:
            clean = clean.real
        shape = clean.shape
        samples = np.broadcast_to(clean[None], (nf, *shape))
    else:
        if real:
            clean = clean.real
        shape = (p, waveform.chirps_per_frame, waveform.samples_per_chirp)
        samples = np.broadcast_to(clean[:, None, :], (nf, *shape))
    if var > 0:
        samples = samples + _noise(gen, (nf, *shape), var, real)
    return FMCWData(samples, waveform, echoes.pairs, scene.positions, truth=echoes, **timing)


def _moving_beat(scene: Scene, w: FMCW, pairs: np.ndarray, interval: float,
                 offsets: np.ndarray) -> np.ndarray:
    """Complex beats (P, chirps, N) of a scene whose scatterers move (see fmcw_beat)."""
    import dataclasses

    p, m, n = pairs.shape[0], w.chirps_per_frame, w.samples_per_chirp
    t = np.arange(n) / w.sample_rate
    span = max(t[-1], 1.0 / w.sample_rate)
    s, f0 = w.slope, w.carrier
    out = np.zeros((p, m, n), np.complex128)
    for slot in np.unique(offsets):
        chans = np.nonzero(offsets == slot)[0]
        for k in range(m):
            t0 = k * interval + slot
            ends = []
            for tt in (t0, t0 + span):
                moved = dataclasses.replace(scene, scatterers=scene.scatterers.at(tt))
                e = echo_paths(moved, pairs[chans])
                ends.append((np.where(e.exists, e.delays, 0.0).reshape(len(chans), -1),
                             np.where(e.exists, e.amplitudes, 0.0).reshape(len(chans), -1)))
            (tau0, amp), (tau1, _) = ends
            tau = tau0[..., None] + (tau1 - tau0)[..., None] * (t / span)  # (C, E, N)
            phase = f0 * tau + s * tau * t - 0.5 * s * tau**2
            out[chans, k] = (amp[..., None] * np.exp(2j * np.pi * phase)).sum(axis=1)
    return out


def sweep_sparameters(
    scene: Scene,
    sweep: SteppedFrequency,
    *,
    frames: int = 1,
    snr_db: float | None = None,
    noise_std: float | None = None,
    pairs: object = None,
    rng: object = None,
) -> SweepData:
    """Stepped-frequency S-parameters of every channel (Rabe 2009: S11, S22 and S21).

    Parameters
    ----------
    scene : Scene
        Each sensor is a VNA port.
    sweep : SteppedFrequency
    frames, snr_db, noise_std, pairs, rng
        As :func:`fmcw_beat` (the SNR is per frequency point).

    Returns
    -------
    SweepData
        ``s`` of shape (frames, P, points): ``S(f) = sum_e A_e exp(-2j pi f L_e / c)``.

    Notes
    -----
    Antenna responses, cables and the scatterers' frequency dependence are not modelled
    (an ideal, calibrated measurement); spreading loss is frequency independent.
    """
    if not isinstance(sweep, SteppedFrequency):
        raise ValidationError(f"sweep must be a SteppedFrequency, got {type(sweep).__name__}")
    nf = check_count("frames", as_int("frames", frames))
    gen = np.random.default_rng(rng)
    echoes = echo_paths(scene, pairs)
    check_samples_size("sweep_sparameters", nf, echoes.pairs.shape[0], sweep.points, False)
    var = noise_variance(echoes, snr_db=snr_db, noise_std=noise_std, real=False)
    p = echoes.pairs.shape[0]
    tau = np.where(echoes.exists, echoes.delays, 0.0).reshape(p, -1)
    amp = np.where(echoes.exists, echoes.amplitudes, 0.0).reshape(p, -1)
    f = sweep.frequencies
    clean = np.zeros((p, f.size), np.complex128)
    step = max(1, 2**22 // max(f.size * p, 1))
    for e0 in range(0, tau.shape[1], step):
        tt, aa = tau[:, e0 : e0 + step, None], amp[:, e0 : e0 + step, None]
        clean += (aa * np.exp(-2j * np.pi * f * tt)).sum(axis=1)
    shape = (nf, p, f.size)
    s = np.broadcast_to(clean[None], shape)
    if var > 0:
        s = s + _noise(gen, shape, var, False)
    return SweepData(s, sweep, echoes.pairs, scene.positions, truth=echoes)
