"""Where a radar's objects lie: directions from its virtual array, and the plan view.

Each object's direct echo is fitted apart from its ground paths on every channel's chirp
average (:func:`_direct_amplitudes`), and the virtual row gives its direction cosine
(:func:`azimuths`; with vertical aperture also its elevation, :func:`elevations`);
:func:`plan` turns slant range and direction into ``x`` and ``y``; without a height finder
every detection is an object by its direction alone (:func:`direction_objects`).
"""

from __future__ import annotations

import numpy as np

from .frame import RadarFrame, chirp_averages

__all__ = ["azimuths", "elevations", "plan", "direction_objects"]


def _direct_amplitudes(fr: RadarFrame, chans, res):
    """Each object's direct-echo amplitude on channels ``chans``, the ground paths apart.

    Every echo of every object (direct, mixed, ground-bounced) is fitted jointly on each
    channel's chirp average (the frame's taper over the chirps: :func:`~.frame.chirp_weights`);
    returns the direct echoes' amplitudes (T, C), calibrated, the noise variance of one, and
    which objects have a direct echo.
    """
    from ..array.angle import echo_amplitudes

    data = fr.data
    w = data.waveform
    t = len(res.direct)
    x = chirp_averages(fr, chans)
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


def azimuths(fr: RadarFrame, res) -> tuple:
    """Direction cosines ``u_x``, their sigmas and the phase centre's x offset (metres).

    From the radar's virtual row (:mod:`radarloc.array.angle`), on each channel's chirp
    average (the frame's taper over the chirps: :func:`~.frame.chirp_weights`).

    NaN for a radar without a horizontal row of two or more distinct virtual elements, for
    objects without a direct echo, and where a grating lobe makes the direction ambiguous.
    """
    from ..array.angle import azimuth, azimuth_row

    data, members, sensor = fr.data, fr.members, fr.sensor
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
    amps, noise_var, ok = _direct_amplitudes(fr, row, res)
    az = azimuth(amps, virtual[:, 0], data.waveform.phase_wavelength(), noise_var)
    bad = ~ok | az.ambiguous
    # the direction is seen from the virtual array's phase centre (half the mean of the
    # sums tx + rx), not from the channel that gave the heights
    centre = 0.5 * float(virtual[:, 0].mean())
    return np.where(bad, np.nan, az.u), np.where(bad, np.nan, az.u_std), centre


def elevations(fr: RadarFrame, res):
    """Heights from the elevation of each object's direct echo, where the array has it.

    On a virtual array with vertical aperture (IWR6843AOP) the direct echo's amplitudes on
    every channel, fitted apart from the ground paths (which arrive from below), give its
    direction cosines ``(u, w)`` (:func:`~radarloc.array.angle.direction_2d`): the height is
    the phase centre's plus ``R w`` for the direct path's slant range ``R``. Returns
    ``(z, z_std)`` (metres; NaN for an object without a direct echo or with a grating
    lobe), or None for an array without elevation.
    """
    from ..array.angle import direction_2d, has_elevation

    data, members = fr.data, fr.members
    t = len(res.direct)
    if len(members) < 3 or t == 0:
        return None
    pos, pairs = data.positions, data.pairs
    virtual = pos[pairs[members, 0]] + pos[pairs[members, 1]]
    if not has_elevation(virtual) or np.ptp(virtual[:, 0]) <= 0:
        return None
    amps, noise_var, ok = _direct_amplitudes(fr, members, res)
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


def direction_objects(fr: RadarFrame) -> dict:
    """Every MIMO detection as an object, without heights (``height='none'``).

    The frame's detections (:func:`~.frame.detections` of the radar's channels), from the
    radar's position. Each
    echo's slant range ``R``, direction cosines ``u`` (along the row) and ``w`` (up, where
    the array has vertical aperture) from the virtual array's phase centre give ``x = R u``
    and ``z = R w`` (NaN where not measured or ambiguous); ``y`` is the distance over the
    ground that is left, ``sqrt(R^2 - x^2 - z^2)``. Where the array has no elevation that
    is the distance of an object at the radar's own height, its sigma unknown (NaN); the
    radar cannot say more without a height finder. Returns the fields of an
    :class:`~radarloc.results.ObjectList`, labels ``'real'``, traversability unknown.
    """
    det, data, sensor = fr.det, fr.data, fr.sensor
    pos, pairs = data.positions, data.pairs
    chans = np.asarray(fr.members)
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
