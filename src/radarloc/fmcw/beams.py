"""Heights from beams: the radar's level channels summed towards one object.

:func:`beam_average` steers the virtual row to an object (direction, TDM slot phases,
calibration, its Doppler and range walk taken out), :func:`beamformed_height` fits the
height finder there (a mover's height), and :func:`static_heights` refits every still
object's height on its own beam, started at the one-channel fit.
"""

from __future__ import annotations

import time

import numpy as np

from ..constants import C
from ..data import FMCWData
from .frame import RadarFrame, chirp_averages, chirp_taper, moves

__all__ = ["beam_average", "beamformed_height", "static_heights"]


def beam_average(fr: RadarFrame, *, distance: float, velocity: float, u: float,
                 taper: bool):
    """The chirp average of the radar's beam steered to the object at ``distance`` (m).

    The radar's level channels (transmitter and receiver at one height, as the multipath
    model has them) on its virtual row are summed coherently towards the direction ``u``
    (NaN: no steering), with the TDM slot phases, the object's Doppler (``velocity``, m/s)
    and the channels' calibration taken out, so that it stands still in the chirp average
    with the gain of all those channels, its range walk over the frame taken out too;
    chirps any of them lost are left out, and
    ``taper`` applies a Hann taper over the chirps (with movers in the frame). Returns
    ``(x, f_D)``: the beam's chirps (chirps, N), for the height finder to average, and the
    Doppler frequency taken out (Hz); None where fewer than two channels are level or no
    chirp is left.
    """
    data, frame, lost = fr.data, fr.frame, fr.lost
    w = data.waveform
    ch, v = _level_row(data, fr.members)
    if ch.size < 2:
        return None
    m = w.chirps_per_frame
    lam = w.phase_wavelength(distance)
    fd = 2 * (velocity if np.isfinite(velocity) else 0.0) / lam
    steer = _steering(w, v, u, distance)
    if data.chirp_offset is not None:
        steer = steer * np.exp(-2j * np.pi * fd * data.chirp_offset[ch])[:, None]
    if data.channel_gain is not None:
        steer = steer * data.channel_gain[ch][:, None]
    dt = data.chirp_interval if data.chirp_interval is not None else 0.0
    slow = np.exp(-2j * np.pi * fd * dt * np.arange(m))
    x = np.einsum("cn,cmn->mn", steer / ch.size, data.samples[frame, ch]) * slow[:, None]
    if np.isfinite(velocity) and velocity != 0.0:
        # over the frame the object moves v M T: its beat moves with it (2 S v t / c at
        # chirp time t), a tone smeared over the frame that the height finder would read
        # as echoes a fraction of a cell apart (a height from nothing). Each chirp's beat
        # is moved back to the frame's middle
        t_m = dt * (np.arange(m) - (m - 1) / 2)
        t_n = np.arange(w.samples_per_chirp) / w.sample_rate
        x = x * np.exp(-2j * np.pi * (2 * w.slope * velocity / C) * np.outer(t_m, t_n))
    if lost is not None:
        x = x[~lost[ch].any(axis=0)]
    if x.shape[0] == 0:
        return None
    if taper and x.shape[0] >= 3:
        x = x * chirp_taper(x.shape[0])[:, None]
    return x, fd


def _level_row(data: FMCWData, members) -> tuple[np.ndarray, np.ndarray]:
    """The level channels of the radar's virtual row and their positions ``p_t + p_r``.

    Level: transmitter and receiver at one height, as the multipath model has them.
    """
    from ..array.angle import azimuth_row

    members = np.asarray(members)
    pt, pr = data.positions[data.pairs[members, 0]], data.positions[data.pairs[members, 1]]
    ch = members[azimuth_row(pt + pr)]
    pt, pr = data.positions[data.pairs[ch, 0]], data.positions[data.pairs[ch, 1]]
    level = np.abs(pt[:, 2] - pr[:, 2]) < 1e-5
    return ch[level], (pt + pr)[level]


def _steering(w, v: np.ndarray, u: float, distance: float) -> np.ndarray:
    """Weights (C, N) that align the row's channels (virtual positions ``v``) on ``u``.

    Ones where ``u`` is NaN (no steering).
    """
    steer = np.ones((v.shape[0], 1), complex)
    if np.isfinite(u):
        # each channel's echo arrives u (v - v_bar) / c early, so its phase turns with the
        # sweep's frequency at each sample, f_0 + S (t - tau) (FMCW.phase_wavelength's, not
        # averaged): aligned sample by sample (a true time delay), the channels' echoes
        # add at one range; one phase a channel would leave them a fraction of a cell
        # apart across the row, smeared in the sum. The ground paths arrive from a little
        # further round (their direction cosine smaller by about 2 h h_s / R^2) and stay
        # that much apart: aligned on the row's middle (v_bar the mean) they spread about
        # their own range, where aligned on one end all of them would shift, the fitted
        # height with them (up to 10 sigma at 20 dB a sample)
        t = np.arange(w.samples_per_chirp) / w.sample_rate
        f_t = w.carrier + w.slope * t - float(w.beat_frequency(distance))
        steer = np.exp(2j * np.pi * np.outer(u * (v[:, 0] - v[:, 0].mean()) / C, f_t))
    return steer


def beamformed_height(fr: RadarFrame, finder, *, distance: float, velocity: float, u: float,
                      taper: bool):
    """The height of the object at ``distance`` (m) from the radar's beam steered to it.

    ``finder`` (the pipeline's height finder) fits :func:`beam_average`'s chirp average
    (the arguments are its). Returns ``(h, h_std, ground_distance, paths)`` of the fitted
    object within a range cell of ``distance`` (``paths``: its direct, mixed and
    ground-bounced ranges, the Doppler shift taken out, from the row's middle), None where
    there is none, it is unresolved, or fewer than two channels are level.
    """
    from ..results import HeightStatus

    w = fr.data.waveform
    beam = beam_average(fr, distance=distance, velocity=velocity, u=u, taper=taper)
    if beam is None:
        return None
    x, fd = beam
    res = finder(x, w, sensor_height=fr.sensor_height)
    if not len(res.direct):
        return None
    i = int(np.argmin(np.abs(res.direct - distance)))
    ok = abs(res.direct[i] - distance) <= w.range_resolution
    if not ok or res.status[i] == HeightStatus.UNRESOLVED or not np.isfinite(res.height[i]):
        return None
    # the fit reads the beat as range: a mover's Doppler frequency is in it too
    shift = fd * C / (2 * w.slope)
    paths = res.paths()[i]
    return (float(res.height[i]), float(res.height_std[i]), float(res.ground_distance[i]),
            paths - shift)


#: Objects whose paths lie within this many range cells (beyond the spread) of one being
#: refitted on its beam are refitted with it; the others are held where their one-channel
#: fit put them (their echoes barely move the object's).
NEAR_CELLS = 4.0


def static_heights(fr: RadarFrame, res, velocity, u, *, spread: float = 1.0,
                   deadline: float | None = None):
    """``res`` (the exact height finder's objects of one channel) with heights from beams.

    Each still object (``velocity`` under half a Doppler bin, or NaN) with a direction
    ``u`` (finite) and a resolved height is fitted again on the radar's level channels
    summed towards it (chirp averages with the frame's taper, :func:`~.frame.chirp_weights`), each
    aligned sample by sample (:func:`_steering`): the gain of all of them, a fraction of
    the one channel's errors. The beam holds the frame's other
    objects too, smeared across the row (aligned for another direction), so nothing is
    detected or searched there: the object and those within :data:`NEAR_CELLS` cells of
    its paths are started at their one-channel fits and fitted jointly
    (:func:`~radarloc.multipath.fit.refit_multipath`), the others' echoes projected out at
    their fitted ranges. Where the beam's fit keeps the object within a range cell and
    resolved, its height, ground distance, paths and amplitudes are the beam's, its sigma
    the larger of the two fits' (the beam's weighs no rival hypotheses, the one channel's
    search did); elsewhere the one channel's stay. A radar with one level channel, or a
    real beat, keeps ``res``; so do the objects not reached by ``deadline`` (a
    :func:`time.perf_counter` time; None: none).
    """
    import dataclasses

    from ..multipath.fit import refit_multipath
    from ..multipath.model import project_out
    from ..results import HeightStatus

    data, lost, h_s = fr.data, fr.lost, fr.sensor_height
    w = data.waveform
    t = len(res.direct)
    ch, v = _level_row(data, fr.members)
    if not t or ch.size < 2 or not w.complex_beat:
        return res
    if lost is not None and lost[ch].all(axis=1).any():
        return res  # a channel without a chirp in this frame
    # every channel's chirp average once (the still objects' Doppler is none), tapered as
    # the one channel's (``weights``: chirp_weights)
    avg = chirp_averages(fr, ch)
    if data.channel_gain is not None:
        avg = avg * data.channel_gain[ch][:, None]
    names = ("direct", "indirect", "height", "height_std", "ground_distance", "amplitudes")
    cols = {k: np.array(getattr(res, k)) for k in names}
    seeds = np.isfinite(res.direct) & np.isfinite(res.indirect)
    # (a NaN velocity, none measured, is still)
    still = ~moves(data, velocity) if data.chirp_interval is not None else np.ones(t, bool)
    reach = spread + NEAR_CELLS * w.range_resolution
    changed = False
    for i in range(t):
        if deadline is not None and time.perf_counter() > deadline:
            break
        if (not np.isfinite(u[i]) or not still[i] or not seeds[i]
                or not np.isfinite(res.height[i])
                or res.status[i] == HeightStatus.UNRESOLVED):
            continue
        steer = _steering(w, v, float(u[i]), float(res.direct[i]))
        beam = np.sum(steer * avg, axis=0) / ch.size
        near = (seeds & (res.direct <= res.indirect[i] + reach)
                & (res.indirect >= res.direct[i] - reach))
        far = seeds & ~near
        others = None
        if far.any():
            beam = project_out(w, beam, res.direct[far], res.indirect[far] - res.direct[far])
            others = (res.direct[far], res.indirect[far])
        fit = refit_multipath(beam, w, sensor_height=h_s, direct=res.direct[near],
                              indirect=res.indirect[near], max_spread=spread,
                              others=others)
        if not len(fit.direct):
            continue
        j = int(np.argmin(np.abs(fit.direct - res.direct[i])))
        if (abs(fit.direct[j] - res.direct[i]) > w.range_resolution
                or fit.status[j] == HeightStatus.UNRESOLVED or not np.isfinite(fit.height[j])
                or not np.isfinite(fit.height_std[j])):
            continue
        cols["height"][i] = fit.height[j]
        cols["height_std"][i] = max(float(fit.height_std[j]), float(res.height_std[i]))
        cols["ground_distance"][i] = fit.ground_distance[j]
        cols["direct"][i], cols["indirect"][i] = fit.direct[j], fit.indirect[j]
        cols["amplitudes"][i] = fit.amplitudes[j]
        changed = True
    return dataclasses.replace(res, **cols) if changed else res
