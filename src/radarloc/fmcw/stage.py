"""One radar's frame into objects: the FMCW stage's steps in their order.

:func:`radar_objects` runs them on a :class:`~.frame.RadarFrame`: the height finder on the
radar's channel (chirps tapered where something moves), what the radar sees of its objects,
their directions, velocities and images, heights again from each still object's beam, the
plan view and elevation; it returns the radar's height objects and the echoes that are
objects of their own. :class:`~radarloc.pipeline.Pipeline` concatenates the radars'.
"""

from __future__ import annotations

import time

import numpy as np

from ..results import HeightStatus, ObjectList
from .beams import static_heights
from .directions import azimuths, elevations, plan
from .frame import RadarFrame, in_view
from .movers import mover_height, moving, phantoms

__all__ = ["radar_objects", "fuse_elevation"]


def radar_objects(fr: RadarFrame, finder, *, method: str, labels, deadline: float | None):
    """The objects of one radar's frame: ``(found, extra, res)``.

    ``finder(x, waveform, sensor_height=)`` is the height finder (its budget applied),
    ``method`` its name (``'exact'`` refits still objects on their beams), ``labels(h,
    h_std)`` the traversability of heights, ``deadline`` a :func:`time.perf_counter` time
    after which movers get no height of their own and beams are not refitted (None: none).
    ``found`` holds one object per height-finder target (fields as
    :class:`~radarloc.results.ObjectList`, labels and traversability still to be set by the
    caller: see :func:`label_found`), ``extra`` the echoes that are objects of their own or
    images (an ObjectList, or None), ``res`` the final :class:`~radarloc.results.HeightResult`.
    """
    data, h_s, sensor = fr.data, fr.sensor_height, fr.sensor
    res = finder(fr.chirps(), data.waveform, sensor_height=h_s)
    seen = in_view(res, data)
    res = res if seen.all() else res.take(seen)
    phantom = phantoms(fr, res)
    u, u_std, centre = azimuths(fr, res)

    def height(j):
        if deadline is not None and time.perf_counter() > deadline:
            return None  # the budget ran out: the mover's height is not searched
        return mover_height(fr, j, finder)

    v, u, u_std, more, borrowed = moving(fr, centre, res, u, u_std, height=height)
    if borrowed.any():  # no height the radar can tell: the object's echo alone
        res = res.lone_echoes(borrowed)
    # each object's height again from the level channels summed towards it
    if method == "exact":
        res = static_heights(fr, res, v[0], u, deadline=deadline)
    if more is not None:  # movers with heights get their traversability too
        z = more["positions"][:, 2]
        known = np.isfinite(z) & (more["label"] == "real")
        if known.any():
            more["traversable"][known] = labels(z[known],
                                                np.sqrt(more["covariance"][known, 2, 2])).label
        more = ObjectList(**more)
    x, y = plan(sensor, centre, res, u)
    h, h_std, bad = fuse_elevation(res.height, res.height_std, elevations(fr, res),
                                   h_s - sensor[2])
    fused = np.isfinite(h) & (h_std != res.height_std)
    found = {
        "x": x, "sx": res.direct * u_std, "y": y, "h": h, "h_std": h_std,
        "unresolved": (res.status == HeightStatus.UNRESOLVED) | bad, "phantom": phantom,
        "source": np.where(fused, f"height:{method}+elevation", f"height:{method}"),
        "velocity": v,
    }
    return found, more, res


def fuse_elevation(h, h_std, elevation, offset: float):
    """Multipath heights fused with elevation heights where the array measures both.

    ``h``, ``h_std`` are the multipath heights and sigmas; ``elevation`` is ``(z, z_std)``
    of :func:`~.directions.elevations` (None: no vertical aperture), in the positions'
    frame; ``offset`` turns it into height above the
    ground (the radar's stated height less its ``z``). Two estimates that agree (within 3
    sigma of their difference) are averaged by their inverse variances; two that disagree
    are neither trusted (``bad``: the object is unresolved). Returns ``(h, h_std, bad)``.
    """
    h, h_std = np.array(h, float), np.array(h_std, float)
    bad = np.zeros(h.shape, bool)
    if elevation is None:
        return h, h_std, bad
    z, z_std = elevation[0] + offset, elevation[1]
    both = np.isfinite(h) & np.isfinite(h_std) & (h_std > 0) & np.isfinite(z) & (z_std > 0)
    gap = np.abs(h - z)
    bad = both & (gap > 3 * np.hypot(h_std, z_std))
    ok = both & ~bad
    wm, we = 1 / np.where(ok, h_std, 1.0) ** 2, 1 / np.where(ok, z_std, 1.0) ** 2
    h = np.where(ok, (h * wm + z * we) / (wm + we), h)
    h_std = np.where(ok, 1 / np.sqrt(wm + we), h_std)
    return h, h_std, bad
