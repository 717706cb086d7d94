"""One FMCW radar's frame into objects: heights' directions, velocities, movers, images.

The pipeline's FMCW stage (:meth:`radarloc.pipeline.Pipeline.run`) finds heights from one
level channel's chirp average (:mod:`radarloc.multipath`); the functions here add what the
radar's other channels and chirps measure: each object's direction from the virtual row
(:mod:`radarloc.array.angle`), and with the chirps' timing the range-Doppler detections of
:func:`radarloc.array.mimo.detect_mimo` (radial velocities, moving objects, the objects'
images below the ground).
"""

from __future__ import annotations

import time

import numpy as np
import scipy.special

from .constants import C
from .data import FMCWData

__all__ = ["detections", "in_view", "same_object", "chirp_weights", "azimuths", "elevations",
           "plan", "moving", "mover_height", "beamformed_height", "static_heights", "phantoms",
           "direction_objects"]  # fmt: skip


#: Range cells next to zero beat (and, for a complex beat, its wrap-around at the far end of
#: the range axis) hold the ADC's DC and the board's own leakage: no detection there is an
#: object (TI's firmware removes it with calibDcRangeSig).
LEAKAGE_CELLS = 2


def detections(data: FMCWData, frame: int, members):
    """:func:`~radarloc.array.mimo.detect_mimo` of a radar's channels, or None without timing.

    Detections within :data:`LEAKAGE_CELLS` range cells of zero beat are left out.
    """
    from .array.mimo import detect_mimo

    if data.chirp_interval is None or data.waveform.chirps_per_frame < 2:
        return None
    det = detect_mimo(data, frame=frame, channels=members)
    cells = det.map.power.shape[-1]
    b = det.cell[:, 1]
    keep = b >= LEAKAGE_CELLS
    if data.waveform.complex_beat:
        keep &= b < cells - LEAKAGE_CELLS
    return det if keep.all() else det.take(keep)


def in_view(res, data: FMCWData) -> np.ndarray:
    """Which of the height finder's objects ``res`` lie where the radar sees (bool (T,)).

    Not within :data:`LEAKAGE_CELLS` range cells of zero beat, nor, for a complex beat,
    of the range axis' far end (where the leakage's negative beat wraps to) or past it: a
    fit of tones places echoes anywhere, the sampled beat does not tell ranges past it.
    """
    w = data.waveform
    edge = LEAKAGE_CELLS * w.range_resolution
    ok = np.asarray(res.direct) >= edge
    if w.complex_beat:
        ok &= np.asarray(res.direct) < w.max_range - edge
    return ok


#: An object the height finder found in one channel is a phantom where the radar's other
#: channels hold less at its paths' cells than their noise exceeds this often.
PHANTOM_PFA = 1e-3

#: Other channels a radar needs for that test (with fewer, their sum of a weak real echo
#: is too close to their noise's).
PHANTOM_CHANNELS = 4


def phantoms(det, res, members, p: int) -> np.ndarray:
    """The height finder's objects (fitted on channel ``p``) the radar's other channels lack.

    The height finder reads one channel's chirp average at a false-alarm probability of
    1e-4 a cell, which a profile of a few hundred cells exceeds in a few frames in a hundred
    at low SNR: the noise then makes an object, a credible fit with a sigma of its own. A
    real echo is in every channel. For each object the map's power of the other channels
    (``det.map.cube``, ``members`` its channels) is taken at its direct, mixed and ground
    paths' range bins and their neighbours, in the zero-Doppler row and its neighbours; where
    even the largest is below what their summed noise (the Gamma(P - 1) distribution of P - 1
    exponential powers) exceeds with probability :data:`PHANTOM_PFA`, the object is a
    phantom. A real echo the height finder detects (9 dB or more over the noise of one
    channel) gives the others about ``P - 1`` times that. Returns a bool mask; all False
    without a map or with fewer than :data:`PHANTOM_CHANNELS` other channels.
    """
    t = len(res.direct)
    out = np.zeros(t, bool)
    members = np.asarray(members)
    if det is None or not t:
        return out
    others = np.nonzero(members != p)[0]
    if others.size < PHANTOM_CHANNELS or others.size == members.size:
        return out
    rd = det.map
    cube = rd.cube
    d_n, r_n = cube.shape[-2:]
    rows = (np.arange(-1, 2) + d_n // 2) % d_n
    step = float(rd.range[1] - rd.range[0]) if len(rd.range) > 1 else 1.0
    level = float(np.sum(rd.noise[others])) / others.size * float(
        scipy.special.gammaincinv(others.size, 1.0 - PHANTOM_PFA))
    for i in range(t):
        paths = np.array([res.direct[i], (res.direct[i] + res.indirect[i]) / 2, res.indirect[i]])
        paths = paths[np.isfinite(paths)]
        if not paths.size:
            continue
        bins = np.unique((np.rint(paths / step).astype(int)[:, None] + np.arange(-1, 2)).ravel())
        bins = bins[(bins >= 0) & (bins < r_n)]
        if not bins.size:
            continue
        cells = cube[np.ix_(others, rows, bins)]
        power = (cells.real.astype(float) ** 2 + cells.imag.astype(float) ** 2).sum(axis=0)
        out[i] = power.max() < level
    return out


def same_object(det, j: int, cand: np.ndarray, data: FMCWData, rel: float) -> np.ndarray:
    """Which detections ``cand`` (indices) move and lie as detection ``j`` does.

    An object's ground-bounced paths close at its radial velocity less a fraction ``rel``
    of it (their extra length over the range) and arrive from its direction (their
    direction cosine smaller by about as much): an echo whose velocity or direction differs
    by more than three sigmas of the difference, that fraction and one Doppler bin (two
    direction-cosine sigmas' floor where a sigma is missing) is another object's. Returns
    a bool mask over ``cand``; directions are compared only where both are measured and
    unambiguous.
    """
    cand = np.asarray(cand, int)
    v0, s0 = det.velocity[j], det.velocity_std[j]
    dv = np.abs(det.velocity[cand] - v0)
    tol_v = 3 * np.hypot(det.velocity_std[cand], s0) + abs(v0) * rel + 2 * _half_bin(data)
    ok = ~(dv > np.nan_to_num(tol_v, nan=np.inf))
    u0, su0 = det.u[j], det.u_std[j]
    both = np.isfinite(det.u[cand]) & np.isfinite(u0) & ~det.ambiguous[cand] & ~det.ambiguous[j]
    du = np.abs(det.u[cand] - u0)
    tol_u = 3 * np.hypot(det.u_std[cand], su0) + abs(u0) * rel
    return ok & ~(both & (du > np.nan_to_num(tol_u, nan=np.inf)))


def _half_bin(data: FMCWData) -> float:
    """Half a Doppler bin, m/s."""
    w = data.waveform
    return w.wavelength / (4 * w.chirps_per_frame * data.chirp_interval)


def chirp_weights(det, data: FMCWData, chirps: int) -> np.ndarray | None:
    """Weights (mean 1) for averaging ``chirps`` chirps, or None for the plain mean.

    A mover's echo turns its phase from chirp to chirp; the plain mean leaks it into the
    average at the level of a rectangular window's sidelobes (-13 dB and slowly falling),
    where the height finder reads it as more echoes. With a mover in the frame (half a
    Doppler bin or more), a Hann taper over the chirps keeps its leakage 80 dB down at ten
    bins, for 1.8 dB of the static echoes' SNR.
    """
    if det is None or chirps < 3 or not (np.abs(det.velocity) >= _half_bin(data)).any():
        return None
    w = np.hanning(chirps + 2)[1:-1]
    return w / w.mean()


def _chirp_averages(data: FMCWData, frame: int, chans, lost, weights) -> np.ndarray:
    """Each channel's chirp average (C, N) over the chirps it kept.

    ``weights`` (:func:`chirp_weights`, None: the plain mean) fall on the kept chirps of the
    first channel, as they did on those of the channel the heights came from.
    """
    x = data.samples[frame, chans]  # (C, chirps, N)
    keep = np.ones(x.shape[:2]) if lost is None else (~lost[chans]).astype(float)
    if weights is not None:
        taper = np.zeros(x.shape[1])
        taper[np.nonzero(keep[0])[0][: len(weights)]] = weights
        keep = keep * taper[None, :]
    return np.einsum("cm,cmn->cn", keep / np.maximum(keep.sum(axis=1, keepdims=True), 1e-300), x)


def _direct_amplitudes(data: FMCWData, frame: int, lost, chans, res, weights):
    """Each object's direct-echo amplitude on channels ``chans``, the ground paths apart.

    Every echo of every object (direct, mixed, ground-bounced) is fitted jointly on each
    channel's chirp average (``weights`` over the chirps: :func:`chirp_weights`); returns
    the direct echoes' amplitudes (T, C), calibrated, the noise variance of one, and which
    objects have a direct echo.
    """
    from .array.angle import echo_amplitudes

    w = data.waveform
    t = len(res.direct)
    x = _chirp_averages(data, frame, chans, lost, weights)
    n = w.samples_per_chirp
    cells = np.abs(np.fft.fft(x[0])) ** 2
    var = float(np.median(cells) / np.log(2.0)) / n  # per chirp-averaged sample
    ok = np.isfinite(res.direct)
    ab = np.where(ok, res.direct, 0.0)
    acb = np.where(ok & np.isfinite(res.indirect), res.indirect, ab)
    beat = w.beat_frequency(np.concatenate([ab, (ab + acb) / 2, acb]))
    amps, factor = echo_amplitudes(x, beat, w.sample_rate)
    amps, noise_var = amps[:t], var * float(factor[:t].max())
    if data.channel_gain is not None:  # the channels' calibration
        amps = amps * data.channel_gain[chans]
    return amps, noise_var, ok


def azimuths(data: FMCWData, frame: int, lost, members, sensor, res, weights=None) -> tuple:
    """Direction cosines ``u_x``, their sigmas and the phase centre's x offset (metres).

    From the radar's virtual row (:mod:`radarloc.array.angle`), on each channel's chirp
    average (``weights`` over the chirps: :func:`chirp_weights`).

    NaN for a radar without a horizontal row of two or more distinct virtual elements, for
    objects without a direct echo, and where a grating lobe makes the direction ambiguous.
    """
    from .array.angle import azimuth, azimuth_row

    t = len(res.direct)
    nan = (np.full(t, np.nan), np.full(t, np.nan), 0.0)
    if len(members) < 2 or t == 0:
        return nan
    pos, pairs = data.positions, data.pairs
    virtual = pos[pairs[members, 0]] + pos[pairs[members, 1]] - 2 * sensor
    on_row = azimuth_row(virtual)
    row, virtual = members[on_row], virtual[on_row]
    if len(row) < 2 or np.ptp(virtual[:, 0]) <= 0:
        return nan
    amps, noise_var, ok = _direct_amplitudes(data, frame, lost, row, res, weights)
    az = azimuth(amps, virtual[:, 0], data.waveform.phase_wavelength(), noise_var)
    bad = ~ok | az.ambiguous
    # the direction is seen from the virtual array's phase centre (half the mean of the
    # sums tx + rx), not from the channel that gave the heights
    centre = 0.5 * float(virtual[:, 0].mean())
    return np.where(bad, np.nan, az.u), np.where(bad, np.nan, az.u_std), centre


def elevations(data: FMCWData, frame: int, lost, members, sensor, res, weights=None):
    """Heights from the elevation of each object's direct echo, where the array has it.

    On a virtual array with vertical aperture (IWR6843AOP) the direct echo's amplitudes on
    every channel, fitted apart from the ground paths (which arrive from below), give its
    direction cosines ``(u, w)`` (:func:`~radarloc.array.angle.direction_2d`): the height is
    the phase centre's plus ``R w`` for the direct path's slant range ``R``. Returns
    ``(z, z_std)`` (metres; NaN for an object without a direct echo or with a grating
    lobe), or None for an array without elevation.
    """
    from .array.angle import direction_2d, has_elevation

    t = len(res.direct)
    if len(members) < 3 or t == 0:
        return None
    pos, pairs = data.positions, data.pairs
    virtual = pos[pairs[members, 0]] + pos[pairs[members, 1]]
    if not has_elevation(virtual) or np.ptp(virtual[:, 0]) <= 0:
        return None
    amps, noise_var, ok = _direct_amplitudes(data, frame, lost, members, res, weights)
    d2 = direction_2d(amps, virtual[:, [0, 2]], data.waveform.phase_wavelength(), noise_var)
    centre_z = 0.5 * float(virtual[:, 2].mean())
    bad = ~ok | d2.ambiguous
    z = centre_z + res.direct * d2.w
    z_std = res.direct * np.sqrt(d2.covariance[:, 1, 1])
    return np.where(bad, np.nan, z), np.where(bad, np.nan, z_std)


def plan(sensor, centre: float, res, u) -> tuple[np.ndarray, np.ndarray]:
    """Cross-range and range over the ground of a radar's objects from their directions ``u``.

    ``x = R u`` for the direct path's slant range ``R`` from the virtual array's phase centre.
    """
    slant = res.direct * u
    ground = np.sqrt(np.maximum(res.ground_distance**2 - np.nan_to_num(slant) ** 2, 0))
    return sensor[0] + centre + slant, sensor[1] + ground


def moving(det, data: FMCWData, sensor, h_s: float, centre: float, res, u, u_std,
           height=None):
    """Radial velocities of a radar's objects, and the echoes the height finder has not.

    ``det`` are the radar's detections (:func:`detections`; None: no velocities);
    ``height(j)``, where given, the height of a moving echo's object (:func:`mover_height`).
    Echoes within a
    range cell of an object's direct, mixed or ground-bounced path, moving and lying as the
    one nearest its direct path does (:func:`same_object`), are that object's: that one
    gives its velocity, the others are its image below the ground (``'ghost'``, ``z =
    -h``). Any other echo is an object of its own (``source 'mimo'``, ``z`` unknown unless
    ``height`` finds one: moving objects smear in the chirp average that heights are found
    in; ``y`` then the slant range less ``x``, the object at the radar's height); ``h_s`` is
    the radar's height above the ground. An object without a direction ``u`` from the chirp
    average (``u_std`` its sigma; the direct echo fitted apart from the ground paths there)
    takes its echo's, with the ground paths' spread in its sigma.

    Returns
    -------
    ``((velocity, sigma, snr_db), u, u_std, extra, borrowed)``: ``extra`` None or a dict of
    the :class:`~radarloc.results.ObjectList` fields of the echoes that are objects of
    their own or images; ``borrowed`` (T,) marks the objects whose height rests on another
    object's echo (one that moves or lies otherwise on its ground paths, which no object of
    ``res`` explains): the radar cannot tell their ground paths.
    """
    t = len(res.direct)
    none = np.full((3, t), np.nan)  # velocity, its sigma, SNR (dB)
    u, u_std = np.array(u, float), np.array(u_std, float)
    if det is None:
        return none, u, u_std, None, np.zeros(t, bool)
    cell = data.waveform.range_resolution
    half_bin = _half_bin(data)

    def spread(r):
        # an echo's cell also holds its ground paths, whose direction cosine along the row
        # is smaller by about their extra length over the range, (ACB - AB) / AB ~
        # 2 h h_s / R^2, for a height h up to 3 m: a relative spread of u not in the bound
        return 2 * 3.0 * h_s / np.maximum(r, cell) ** 2

    used = np.zeros(len(det), bool)
    foreign = {}  # object -> echoes of other objects on its ground paths
    rows, ghosts = [], []
    for i in range(t):
        paths = np.array([res.direct[i], (res.direct[i] + res.indirect[i]) / 2, res.indirect[i]])
        gap = np.abs(det.range[:, None] - paths[None, :])  # (detections, paths)
        mine = np.nonzero(~used & (np.nanmin(gap, axis=1, initial=np.inf) <= cell))[0]
        if not mine.size:
            continue
        # every path of an object has its velocity: the echo nearest its direct path gives
        # it; echoes of its other paths are its image below the ground, and an image moves
        # and lies as its object does: an echo that does not is an object of its own
        near = mine[np.argmin(np.nan_to_num(gap[mine, 0], nan=np.inf))]
        mine = mine[same_object(det, near, mine, data, spread(det.range[near]))]
        used[mine] = True
        if np.isfinite(res.height[i]):  # echoes on its ground paths that are not its own
            foreign[i] = np.nonzero(~used & (np.nanmin(gap[:, 1:], axis=1) <= cell))[0]
        # the ground paths in the echo's cell close at other rates: the radial velocity of
        # a path to the antennas' image below the ground is smaller by (ACB - AB) / AB
        rel = (res.indirect[i] - res.direct[i]) / res.direct[i]
        rel = rel if np.isfinite(rel) else spread(det.range[near])
        none[:, i] = (det.velocity[near], np.hypot(det.velocity_std[near],
                      det.velocity[near] * rel), det.snr_db[near])  # fmt: skip
        # the echo's direction, its sigma widened for the ground paths that share its cell,
        # for a mover (half a Doppler bin or more: it smears in the chirp average, whose
        # sigma does not say so) or where the chirp average's is worse or missing
        su = np.hypot(det.u_std[near], det.u[near] * spread(det.range[near]))
        moves = abs(det.velocity[near]) >= half_bin
        if not det.ambiguous[near] and (moves or not su >= u_std[i]):  # NaN: none measured
            u[i], u_std[i] = det.u[near], su
        ghosts += [(i, j) for j in mine if j != near or not gap[j, 0] <= cell]
    # a height whose ground paths lie on an echo that moves or lies otherwise, and that no
    # other object the height finder fitted explains, rests on another object's echo
    borrowed = np.zeros(t, bool)
    for i, js in foreign.items():
        for j in js:
            gaps = np.abs(np.column_stack([res.direct, (res.direct + res.indirect) / 2,
                                           res.indirect]) - det.range[j])  # fmt: skip
            gaps[i] = np.inf
            borrowed[i] |= not (np.nanmin(gaps, initial=np.inf) <= cell)
    xs, ys = plan(sensor, centre, res, u)
    ghosts = [(xs[i], ys[i], np.nan if borrowed[i] else -res.height[i], j) for i, j in ghosts]
    # an echo of no object: a mover's height from its own Doppler-compensated average
    # (``height``), else none: ``y`` is then what is left of its slant range past ``x``
    # (the object at the radar's own height), ``z`` unknown
    heights = {}
    for j in np.argsort(-det.snr_db):
        if used[j]:
            continue
        used[j] = True
        r = det.range[j]
        dx = r * det.u[j] if np.isfinite(det.u[j]) and not det.ambiguous[j] else np.nan
        found = height(j) if height is not None and abs(det.velocity[j]) >= half_bin else None
        if found is not None:
            h, h_std, _, paths = found
            heights[j] = h_std
            # over the ground from the fitted direct path (the mover's Doppler out of its
            # beat) and the height: its sigma carries the height's through (h - h_s) / ground
            ground = np.sqrt(max(paths[0] ** 2 - (h - h_s) ** 2, 0.0))
            y = sensor[1] + np.sqrt(max(ground**2 - np.nan_to_num(dx) ** 2, 0.0))
            rows.append((sensor[0] + centre + dx, y, h, j, "real",
                         abs(h - h_s) / max(ground, cell) * h_std))  # fmt: skip
            near = (np.abs(det.range[:, None] - paths[1:]) <= cell).any(axis=1)
            img = np.nonzero(~used & near)[0]  # its images below the ground
            img = img[same_object(det, j, img, data, spread(r))]
            used[img] = True
            rows += [(sensor[0] + centre + dx, y, -h, i, "ghost", 0.0) for i in img]
            continue
        flat = np.sqrt(max(r**2 - np.nan_to_num(dx) ** 2, 0.0))
        rows.append((sensor[0] + centre + dx, sensor[1] + flat, np.nan, j, "real", 0.0))
    rows += [(x, y, z, j, "ghost", 0.0) for x, y, z, j in ghosts]
    if not rows:
        return none, u, u_std, None, borrowed
    k = len(rows)
    idx = np.array([r[3] for r in rows], int)
    pos = np.array([r[:3] for r in rows], float)
    cov = np.full((k, 3, 3), np.nan)
    su = np.hypot(det.u_std[idx], det.u[idx] * spread(det.range[idx]))
    cov[:, 0, 0] = (det.range[idx] * su) ** 2
    cov[:, 1, 1] = det.range_std[idx] ** 2 + np.array([r[5] for r in rows]) ** 2
    for n, r in enumerate(rows):
        if r[4] == "real" and r[3] in heights:
            cov[n, 2, 2] = heights[r[3]] ** 2
    extra = dict(
        positions=pos,
        covariance=cov,
        label=np.array([r[4] for r in rows], "<U9"),
        score=np.zeros(k),
        traversable=np.full(k, "unknown", "<U11"),
        source=np.array([("mimo:height" if r[3] in heights else "mimo") if r[4] == "real"
                         else "mimo:multipath" for r in rows], "<U24"),  # fmt: skip
        details={"detections": det},
        velocity=det.velocity[idx],
        velocity_std=np.hypot(det.velocity_std[idx], det.velocity[idx] * spread(det.range[idx])),
        snr_db=det.snr_db[idx],
        slant_range=det.range[idx],
    )
    return none, u, u_std, extra, borrowed


def mover_height(det, j: int, data: FMCWData, frame: int, members, finder, h_s: float,
                 lost=None):  # fmt: skip
    """The height of a moving echo's object from ground multipath, or None.

    :func:`beamformed_height` at the echo's range, velocity and direction, the chirps
    tapered (what does not move at its speed leaks 80 dB down). Returns ``(h, h_std,
    ground_distance, paths)`` (``paths``: its direct, mixed and ground-bounced ranges).
    """
    u = det.u[j] if np.isfinite(det.u[j]) and not det.ambiguous[j] else np.nan
    return beamformed_height(data, frame, members, finder, h_s, distance=det.range[j],
                             velocity=det.velocity[j], u=u, taper=True, lost=lost)  # fmt: skip


def beam_average(data: FMCWData, frame: int, members, *, distance: float, velocity: float,
                 u: float, taper: bool, lost=None):  # fmt: skip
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
    w = data.waveform
    ch, v = _level_row(data, members)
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
        t = np.hanning(x.shape[0] + 2)[1:-1]
        x = x * (t / t.mean())[:, None]
    return x, fd


def _level_row(data: FMCWData, members) -> tuple[np.ndarray, np.ndarray]:
    """The level channels of the radar's virtual row and their positions ``p_t + p_r``.

    Level: transmitter and receiver at one height, as the multipath model has them.
    """
    from .array.angle import azimuth_row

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


def beamformed_height(
    data: FMCWData, frame: int, members, finder, h_s: float, *, distance: float,
    velocity: float, u: float, taper: bool, lost=None,
):  # fmt: skip
    """The height of the object at ``distance`` (m) from the radar's beam steered to it.

    ``finder`` (the pipeline's height finder) fits :func:`beam_average`'s chirp average
    (the arguments are its). Returns ``(h, h_std, ground_distance, paths)`` of the fitted
    object within a range cell of ``distance`` (``paths``: its direct, mixed and
    ground-bounced ranges, the Doppler shift taken out, from the row's middle), None where
    there is none, it is unresolved, or fewer than two channels are level.
    """
    from .results import HeightStatus

    w = data.waveform
    beam = beam_average(data, frame, members, distance=distance, velocity=velocity, u=u,
                        taper=taper, lost=lost)  # fmt: skip
    if beam is None:
        return None
    x, fd = beam
    res = finder(x, w, sensor_height=h_s)
    if not len(res.direct):
        return None
    i = int(np.argmin(np.abs(res.direct - distance)))
    ok = abs(res.direct[i] - distance) <= w.range_resolution
    if not ok or res.status[i] == HeightStatus.UNRESOLVED or not np.isfinite(res.height[i]):
        return None
    # the fit reads the beat as range: a mover's Doppler frequency is in it too
    shift = fd * C / (2 * w.slope)
    paths = np.array([res.direct[i], (res.direct[i] + res.indirect[i]) / 2, res.indirect[i]])
    return (float(res.height[i]), float(res.height_std[i]), float(res.ground_distance[i]),
            paths - shift)  # fmt: skip


#: Objects whose paths lie within this many range cells (beyond the spread) of one being
#: refitted on its beam are refitted with it; the others are held where their one-channel
#: fit put them (their echoes barely move the object's).
NEAR_CELLS = 4.0


def static_heights(data: FMCWData, frame: int, members, h_s: float, res, velocity, u,
                   *, weights=None, lost=None, spread: float = 1.0,
                   deadline: float | None = None):  # fmt: skip
    """``res`` (the exact height finder's objects of one channel) with heights from beams.

    Each still object (``velocity`` under half a Doppler bin, or NaN) with a direction
    ``u`` (finite) and a resolved height is fitted again on the radar's level channels
    summed towards it (chirp averages weighted by ``weights``, :func:`chirp_weights`), each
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

    from .multipath.fit import refit_multipath
    from .multipath.model import vp_eval
    from .results import HeightStatus

    w = data.waveform
    t = len(res.direct)
    ch, v = _level_row(data, members)
    if not t or ch.size < 2 or not w.complex_beat:
        return res
    if lost is not None and lost[ch].all(axis=1).any():
        return res  # a channel without a chirp in this frame
    # every channel's chirp average once (the still objects' Doppler is none), tapered as
    # the one channel's (``weights``: chirp_weights)
    avg = _chirp_averages(data, frame, ch, lost, weights)
    if data.channel_gain is not None:
        avg = avg * data.channel_gain[ch][:, None]
    names = ("direct", "indirect", "height", "height_std", "ground_distance", "amplitudes")
    cols = {k: np.array(getattr(res, k)) for k in names}
    seeds = np.isfinite(res.direct) & np.isfinite(res.indirect)
    speed = np.abs(np.asarray(velocity, float))  # NaN: none measured (no chirp timing)
    still = ~(speed >= _half_bin(data)) if data.chirp_interval is not None else np.ones(t, bool)
    reach = spread + NEAR_CELLS * w.range_resolution
    changed = False
    for i in range(t):
        if deadline is not None and time.perf_counter() > deadline:
            break
        if (not np.isfinite(u[i]) or not still[i] or not seeds[i]
                or not np.isfinite(res.height[i])
                or res.status[i] == HeightStatus.UNRESOLVED):  # fmt: skip
            continue
        steer = _steering(w, v, float(u[i]), float(res.direct[i]))
        beam = np.sum(steer * avg, axis=0) / ch.size
        near = (seeds & (res.direct <= res.indirect[i] + reach)
                & (res.indirect >= res.direct[i] - reach))  # fmt: skip
        far = seeds & ~near
        others = None
        if far.any():
            theta = np.concatenate((res.direct[far], res.indirect[far] - res.direct[far]))
            beam = vp_eval(w, beam, theta[None, :], int(far.sum()), False, False)[2][0]
            others = (res.direct[far], res.indirect[far])
        fit = refit_multipath(beam, w, sensor_height=h_s, direct=res.direct[near],
                              indirect=res.indirect[near], max_spread=spread,
                              others=others)  # fmt: skip
        if not len(fit.direct):
            continue
        j = int(np.argmin(np.abs(fit.direct - res.direct[i])))
        if (abs(fit.direct[j] - res.direct[i]) > w.range_resolution
                or fit.status[j] == HeightStatus.UNRESOLVED or not np.isfinite(fit.height[j])
                or not np.isfinite(fit.height_std[j])):  # fmt: skip
            continue
        cols["height"][i] = fit.height[j]
        cols["height_std"][i] = max(float(fit.height_std[j]), float(res.height_std[i]))
        cols["ground_distance"][i] = fit.ground_distance[j]
        cols["direct"][i], cols["indirect"][i] = fit.direct[j], fit.indirect[j]
        cols["amplitudes"][i] = fit.amplitudes[j]
        changed = True
    return dataclasses.replace(res, **cols) if changed else res


def direction_objects(det, data: FMCWData, sensor, members) -> dict:
    """Every MIMO detection as an object, without heights (``height='none'``).

    ``det`` are a radar's detections (:func:`detections` of its channels ``members``),
    ``sensor`` its position. Each
    echo's slant range ``R``, direction cosines ``u`` (along the row) and ``w`` (up, where
    the array has vertical aperture) from the virtual array's phase centre give ``x = R u``
    and ``z = R w`` (NaN where not measured or ambiguous); ``y`` is the distance over the
    ground that is left, ``sqrt(R^2 - x^2 - z^2)``. Where the array has no elevation that
    is the distance of an object at the radar's own height, its sigma unknown (NaN); the
    radar cannot say more without a height finder. Returns the fields of an
    :class:`~radarloc.results.ObjectList`, labels ``'real'``, traversability unknown.
    """
    pos, pairs = data.positions, data.pairs
    chans = np.asarray(members)
    virtual = pos[pairs[chans, 0]] + pos[pairs[chans, 1]]
    centre = 0.5 * virtual.mean(axis=0) - np.asarray(sensor, float)
    k = len(det.range)
    r = np.asarray(det.range, float)
    u = np.where(np.isfinite(det.u) & ~det.ambiguous, det.u, np.nan)
    w = np.full(k, np.nan) if det.w is None else np.where(~det.ambiguous, det.w, np.nan)
    x = sensor[0] + centre[0] + r * u
    z = sensor[2] + centre[2] + r * w
    flat = r**2 - np.nan_to_num(r * u) ** 2 - np.nan_to_num(r * w) ** 2
    y = sensor[1] + np.sqrt(np.maximum(flat, 0.0))
    cov = np.full((k, 3, 3), np.nan)
    cov[:, 0, 0] = (r * det.u_std) ** 2
    if det.w_std is not None:
        cov[:, 2, 2] = (r * det.w_std) ** 2
    cov[:, 1, 1] = np.where(np.isfinite(w), det.range_std**2, np.nan)
    return {
        "positions": np.column_stack([x, y, z]),
        "covariance": cov,
        "label": np.full(k, "real", "<U9"),
        "score": np.zeros(k),
        "traversable": np.full(k, "unknown", "<U11"),
        "source": np.full(k, "mimo", "<U24"),
        "velocity": det.velocity,
        "velocity_std": det.velocity_std,
        "snr_db": det.snr_db,
        "slant_range": det.range,
    }
