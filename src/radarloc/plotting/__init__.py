"""Plots (matplotlib, imported lazily). Each function takes ``ax=None`` and returns what it drew.

The core never imports this package.
"""

from __future__ import annotations

import numpy as np

__all__ = ["plot_range_profile", "plot_association", "plot_objects"]


def _axes(ax):
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    return plt.figure().add_subplot()


def plot_range_profile(samples, waveform, *, estimate=None, window="hann", n_fft=None, ax=None):
    """Windowed FFT range profile in dB with an estimator's ranges as vertical lines.

    Parameters
    ----------
    samples : array_like, shape (samples_per_chirp,)
    waveform : FMCW
    estimate : RangeResult, optional
        From :func:`radarloc.spectral.beat_ranges`; its ranges are marked.

    Returns
    -------
    dict
        ``{"profile": Line2D, "estimates": [Line2D, ...]}``.
    """
    from ..spectral import range_profile

    ax = _axes(ax)
    x = np.asarray(samples)
    m = n_fft or 4 * x.shape[-1]
    spec = np.abs(range_profile(x, window=window, n_fft=m))
    r = waveform.range_axis(m)
    spec = spec[: r.size]
    (line,) = ax.plot(r, 20 * np.log10(np.maximum(spec, 1e-300)), lw=1, label="FFT profile")
    marks = []
    if estimate is not None:
        for v in estimate.ranges[estimate.valid]:
            marks.append(ax.axvline(v, color="C3", lw=0.8, ls="--"))
    ax.set_xlabel("range (m)")
    ax.set_ylabel("amplitude (dB)")
    return {"profile": line, "estimates": marks}


def plot_association(result, sensors, *, truth=None, ax=None):
    """Sensors, associated points (real / ambiguous / ghost) and the truth, in the plane.

    Returns
    -------
    dict
        ``{"sensors": PathCollection, "real": ..., "ambiguous": ..., "ghost": ...,
        "truth": ... or None}``.
    """
    ax = _axes(ax)
    s = np.asarray(sensors, float)
    out = {"sensors": ax.scatter(s[:, 0], s[:, 1], marker="^", c="k", label="sensors")}
    styles = {"real": ("s", "C3"), "ambiguous": ("D", "C1"), "ghost": ("x", "C2")}
    for lab, (mk, col) in styles.items():
        p = result.positions[result.label == lab]
        out[lab] = ax.scatter(p[:, 0], p[:, 1], marker=mk, c=col, label=lab) if len(p) else None
    out["truth"] = None
    if truth is not None:
        t = np.asarray(truth, float)
        out["truth"] = ax.scatter(t[:, 0], t[:, 1], marker="+", c="k", s=80, label="truth")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best", fontsize="small")
    return out


def plot_objects(objects, *, truth=None, ax=None):
    """Object list in the (range, height) plane, or in plan view without heights.

    Points are coloured by traversability.

    Returns
    -------
    dict
        ``{"objects": PathCollection, "truth": PathCollection or None}``.
    """
    ax = _axes(ax)
    colours = {"drive_over": "C2", "drive_under": "C0", "obstacle": "C3", "unknown": "0.5"}
    pos = objects.positions
    # (range, height) when heights are measured, else the plan view (cross-range, range)
    if np.isfinite(pos[:, 2]).any():
        (a, b), labels = (1, 2), ("range y (m)", "height z (m)")
    else:
        (a, b), labels = (0, 1), ("cross-range x (m)", "range y (m)")
    keep = np.isfinite(pos[:, a]) & np.isfinite(pos[:, b])
    c = [colours.get(str(t), "0.5") for t in objects.traversable[keep]]
    out = {"objects": ax.scatter(pos[keep, a], pos[keep, b], c=c, marker="s")}
    for name in dict.fromkeys(str(t) for t in objects.traversable[keep]):  # legend entries
        ax.scatter([], [], c=colours.get(name, "0.5"), marker="s", label=name.replace("_", " "))
    out["truth"] = None
    if truth is not None:
        t = np.asarray(truth, float)
        out["truth"] = ax.scatter(t[:, a], t[:, b], marker="+", c="k", s=80, label="truth")
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.legend(loc="best", fontsize="small")
    return out
