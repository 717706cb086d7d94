"""What moves, and whose echo is whose: velocities, movers, ground images, phantoms.

The range-Doppler detections of a radar's frame are matched to the height finder's objects
(:func:`moving`): an echo on an object's paths that moves and lies as it does
(:func:`same_object`) is its own (its velocity) or its image below the ground; any other is
an object of its own, a mover's height from its own beam (:func:`mover_height`). An object
of one channel's noise that the radar's other channels lack is a phantom (:func:`phantoms`).
"""

from __future__ import annotations

import numpy as np
import scipy.special

from .beams import beamformed_height
from .directions import plan
from .frame import RadarFrame, _half_bin, moves

__all__ = ["phantoms", "same_object", "moving", "mover_height"]


#: An object the height finder found in one channel is a phantom where the radar's other
#: channels hold less at its paths' cells than their noise exceeds this often.
PHANTOM_PFA = 1e-3


#: Other channels a radar needs for that test (with fewer, their sum of a weak real echo
#: is too close to their noise's).
PHANTOM_CHANNELS = 4


def phantoms(fr: RadarFrame, res) -> np.ndarray:
    """The height finder's objects (fitted on the frame's channel) the other channels lack.

    The height finder reads one channel's chirp average at a false-alarm probability of
    1e-4 a cell, which a profile of a few hundred cells exceeds in a few frames in a hundred
    at low SNR: the noise then makes an object, a credible fit with a sigma of its own. A
    real echo is in every channel. For each object the map's power of the other channels
    (``det.map.cube`` of the frame's detections, over the radar's channels) is taken at its
    direct, mixed and ground paths' range bins and their neighbours, in the zero-Doppler row
    and its neighbours; where even the largest is below what their summed noise (the
    Gamma(P - 1) distribution of P - 1 exponential powers) exceeds with probability
    :data:`PHANTOM_PFA`, the object is a phantom. A real echo the height finder detects
    (9 dB or more over the noise of one channel) gives the others about ``P - 1`` times
    that. Returns a bool mask; all False without a map or with fewer than
    :data:`PHANTOM_CHANNELS` other channels.
    """
    det, members, p = fr.det, np.asarray(fr.members), fr.channel
    t = len(res.direct)
    out = np.zeros(t, bool)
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
    every = res.paths()
    for i in range(t):
        paths = every[i]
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


def same_object(fr: RadarFrame, j: int, cand: np.ndarray, rel: float) -> np.ndarray:
    """Which detections ``cand`` (indices) move and lie as detection ``j`` does.

    An object's ground-bounced paths close at its radial velocity less a fraction ``rel``
    of it (their extra length over the range) and arrive from its direction (their
    direction cosine smaller by about as much): an echo whose velocity or direction differs
    by more than three sigmas of the difference, that fraction and one Doppler bin (two
    direction-cosine sigmas' floor where a sigma is missing) is another object's. Returns
    a bool mask over ``cand``; directions are compared only where both are measured and
    unambiguous.
    """
    det, data = fr.det, fr.data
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


def moving(fr: RadarFrame, centre: float, res, u, u_std, height=None):
    """Radial velocities of a radar's objects, and the echoes the height finder has not.

    The frame's detections (:func:`~.frame.detections`; None: no velocities) are matched;
    ``height(j)``, where given, the height of a moving echo's object (:func:`mover_height`).
    Echoes within a
    range cell of an object's direct, mixed or ground-bounced path, moving and lying as the
    one nearest its direct path does (:func:`same_object`), are that object's: that one
    gives its velocity, the others are its image below the ground (``'ghost'``, ``z =
    -h``). Any other echo is an object of its own (``source 'mimo'``, ``z`` unknown unless
    ``height`` finds one: moving objects smear in the chirp average that heights are found
    in; ``y`` then the slant range less ``x``, the object at the radar's height). An object
    without a direction ``u`` from the chirp average (``u_std`` its sigma; the direct echo
    fitted apart from the ground paths there) takes its echo's, with the ground paths'
    spread in its sigma.

    Returns
    -------
    ``((velocity, sigma, snr_db), u, u_std, extra, borrowed)``: ``extra`` None or a dict of
    the :class:`~radarloc.results.ObjectList` fields of the echoes that are objects of
    their own or images; ``borrowed`` (T,) marks the objects whose height rests on another
    object's echo (one that moves or lies otherwise on its ground paths, which no object of
    ``res`` explains): the radar cannot tell their ground paths.
    """
    det, data, sensor, h_s = fr.det, fr.data, fr.sensor, fr.sensor_height
    t = len(res.direct)
    none = np.full((3, t), np.nan)  # velocity, its sigma, SNR (dB)
    u, u_std = np.array(u, float), np.array(u_std, float)
    if det is None:
        return none, u, u_std, None, np.zeros(t, bool)
    cell = data.waveform.range_resolution

    def spread(r):
        # an echo's cell also holds its ground paths, whose direction cosine along the row
        # is smaller by about their extra length over the range, (ACB - AB) / AB ~
        # 2 h h_s / R^2, for a height h up to 3 m: a relative spread of u not in the bound
        return 2 * 3.0 * h_s / np.maximum(r, cell) ** 2

    used = np.zeros(len(det), bool)
    foreign = {}  # object -> echoes of other objects on its ground paths
    rows, ghosts = [], []
    every = res.paths()
    for i in range(t):
        paths = every[i]
        gap = np.abs(det.range[:, None] - paths[None, :])  # (detections, paths)
        mine = np.nonzero(~used & (np.nanmin(gap, axis=1, initial=np.inf) <= cell))[0]
        if not mine.size:
            continue
        # every path of an object has its velocity: the echo nearest its direct path gives
        # it; echoes of its other paths are its image below the ground, and an image moves
        # and lies as its object does: an echo that does not is an object of its own
        near = mine[np.argmin(np.nan_to_num(gap[mine, 0], nan=np.inf))]
        mine = mine[same_object(fr, near, mine, spread(det.range[near]))]
        used[mine] = True
        if np.isfinite(res.height[i]):  # echoes on its ground paths that are not its own
            foreign[i] = np.nonzero(~used & (np.nanmin(gap[:, 1:], axis=1) <= cell))[0]
        # the ground paths in the echo's cell close at other rates: the radial velocity of
        # a path to the antennas' image below the ground is smaller by (ACB - AB) / AB
        rel = (res.indirect[i] - res.direct[i]) / res.direct[i]
        rel = rel if np.isfinite(rel) else spread(det.range[near])
        none[:, i] = (det.velocity[near], np.hypot(det.velocity_std[near],
                      det.velocity[near] * rel), det.snr_db[near])
        # the echo's direction, its sigma widened for the ground paths that share its cell,
        # for a mover (half a Doppler bin or more: it smears in the chirp average, whose
        # sigma does not say so) or where the chirp average's is worse or missing
        su = np.hypot(det.u_std[near], det.u[near] * spread(det.range[near]))
        mover = bool(moves(data, det.velocity[near]))
        if not det.ambiguous[near] and (mover or not su >= u_std[i]):  # NaN: none measured
            u[i], u_std[i] = det.u[near], su
        ghosts += [(i, j) for j in mine if j != near or not gap[j, 0] <= cell]
    # a height whose ground paths lie on an echo that moves or lies otherwise, and that no
    # other object the height finder fitted explains, rests on another object's echo
    borrowed = np.zeros(t, bool)
    for i, js in foreign.items():
        for j in js:
            gaps = np.abs(every - det.range[j])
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
        found = height(j) if height is not None and moves(data, det.velocity[j]) else None
        if found is not None:
            h, h_std, _, paths = found
            heights[j] = h_std
            # over the ground from the fitted direct path (the mover's Doppler out of its
            # beat) and the height: its sigma carries the height's through (h - h_s) / ground
            ground = np.sqrt(max(paths[0] ** 2 - (h - h_s) ** 2, 0.0))
            y = sensor[1] + np.sqrt(max(ground**2 - np.nan_to_num(dx) ** 2, 0.0))
            rows.append((sensor[0] + centre + dx, y, h, j, "real",
                         abs(h - h_s) / max(ground, cell) * h_std))
            near = (np.abs(det.range[:, None] - paths[1:]) <= cell).any(axis=1)
            img = np.nonzero(~used & near)[0]  # its images below the ground
            img = img[same_object(fr, j, img, spread(r))]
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
                         else "mimo:multipath" for r in rows], "<U24"),
        details={"detections": det},
        velocity=det.velocity[idx],
        velocity_std=np.hypot(det.velocity_std[idx], det.velocity[idx] * spread(det.range[idx])),
        snr_db=det.snr_db[idx],
        slant_range=det.range[idx],
    )
    return none, u, u_std, extra, borrowed


def mover_height(fr: RadarFrame, j: int, finder):
    """The height of a moving echo's object from ground multipath, or None.

    :func:`~.beams.beamformed_height` at the echo's range, velocity and direction, the chirps
    tapered (what does not move at its speed leaks 80 dB down). Returns ``(h, h_std,
    ground_distance, paths)`` (``paths``: its direct, mixed and ground-bounced ranges).
    """
    det = fr.det
    u = det.u[j] if np.isfinite(det.u[j]) and not det.ambiguous[j] else np.nan
    return beamformed_height(fr, finder, distance=det.range[j], velocity=det.velocity[j], u=u,
                             taper=True)
