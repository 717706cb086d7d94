"""Plots (matplotlib, imported lazily). Each function takes ``ax=None`` and returns what it drew.

The core never imports this package.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "plot_range_profile",
    "plot_association",
    "plot_objects",
    "plot_conics",
    "plot_covariance",
    "plot_height_finder",
]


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


def plot_association(result, sensors, *, truth=None, covariance=False, ax=None):
    """Sensors, associated points (real / ambiguous / ghost) and the truth, in the plane.

    ``covariance=True`` adds the 2-sigma covariance ellipse of every real point.

    Returns
    -------
    dict
        ``{"sensors": PathCollection, "real": ..., "ambiguous": ..., "ghost": ...,
        "truth": ... or None, "covariance": [Line2D, ...]}``.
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
    out["covariance"] = []
    if covariance:
        real = result.label == "real"
        out["covariance"] = plot_covariance(
            result.positions[real], result.covariance[real], n_sigma=2.0, ax=ax
        )
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best", fontsize="small")
    return out


def plot_covariance(positions, covariance, *, n_sigma=1.0, ax=None, **style):
    """Covariance ellipses ``n_sigma`` around 2-D points; returns one line per finite one.

    ``covariance`` is (P, 2, 2) in m^2 (NaN or non-positive-definite ones are skipped).
    """
    ax = _axes(ax)
    t = np.linspace(0, 2 * np.pi, 90)
    circle = np.stack([np.cos(t), np.sin(t)])
    out = []
    for p, c in zip(np.asarray(positions, float), np.asarray(covariance, float), strict=True):
        if not (np.isfinite(p).all() and np.isfinite(c).all()):
            continue
        w, v = np.linalg.eigh(c)
        if w.min() < 0:
            continue
        pts = p[:, None] + n_sigma * (v * np.sqrt(w)) @ circle
        out.append(ax.plot(pts[0], pts[1], **{"color": "C3", "lw": 0.8, **style})[0])
    return out


def plot_conics(conics, *, extent, n=400, ax=None, **style):
    """Circles, ellipses and hyperbolas (radarloc.geometry conics) as their zero contours.

    Parameters
    ----------
    conics : sequence of Conic
        Each a single curve (no batch).
    extent : (xmin, xmax, ymin, ymax)
        Region to draw, metres.

    Returns
    -------
    list
        One contour set per conic.
    """
    ax = _axes(ax)
    x0, x1, y0, y1 = (float(v) for v in extent)
    xx, yy = np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, n))
    pts = np.stack([xx, yy], axis=-1)
    out = []
    for i, c in enumerate(conics):
        colour = style.get("colors", f"C{i % 10}")
        out.append(
            ax.contour(
                xx,
                yy,
                c.residual(pts),
                levels=[0.0],
                colors=colour,
                linewidths=style.get("linewidths", 0.8),
            )
        )
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    return out


def plot_height_finder(samples, waveform, result, *, ax=None):
    """Show the height finder's stages on the range profile.

    Each target's direct echo (AB), its ground-bounce echoes ((AB + ACB) / 2 and ACB, as
    half round trips) and the height found, annotated.

    Parameters
    ----------
    samples : array_like, shape (N,)
        One chirp (or the frames' average) of the beat signal.
    waveform : FMCW
    result : HeightResult
        From :func:`radarloc.multipath.height_finder` or ``paper_height_finder``.

    Returns
    -------
    dict
        ``{"profile": Line2D, "direct": [...], "indirect": [...], "labels": [...]}``.
    """
    ax = _axes(ax)
    x = np.asarray(samples)
    drawn = plot_range_profile(x.reshape(-1, x.shape[-1]).mean(axis=0), waveform, ax=ax)
    out = {"profile": drawn["profile"], "direct": [], "indirect": [], "labels": []}
    top = ax.get_ylim()[1]
    for t in range(len(result)):
        d, i = result.direct[t], result.indirect[t]
        if np.isfinite(d):
            out["direct"].append(ax.axvline(d, color="C3", lw=1.0))
        if np.isfinite(i):
            out["indirect"].append(ax.axvline(i, color="C2", lw=1.0, ls="--"))
            out["indirect"].append(ax.axvline((d + i) / 2, color="C2", lw=0.6, ls=":"))
        h = result.height[t]
        txt = f"h = {h:.2f} m" if np.isfinite(h) else "no indirect echo"
        out["labels"].append(
            ax.text(d, top, txt, rotation=90, va="top", ha="right", fontsize="small")
        )
    ax.set_title("height finder: direct (solid), ground-bounce (dashed, dotted)", fontsize="small")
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
