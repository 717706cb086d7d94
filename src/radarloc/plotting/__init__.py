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
    "plot_range_doppler",
    "plot_spectrum",
    "plot_points",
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
    from .._signal import range_profile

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


def plot_association(result, sensors=None, *, truth=None, covariance=False, ax=None):
    """Sensors, associated points (real / ambiguous / ghost) and the truth, in the plane.

    ``sensors`` (S, 2) are drawn as triangles where given; the legend sits outside the axes.

    ``covariance=True`` adds the 2-sigma covariance ellipse of every real point.

    Returns
    -------
    dict
        ``{"sensors": PathCollection, "real": ..., "ambiguous": ..., "ghost": ...,
        "truth": ... or None, "covariance": [Line2D, ...]}``.
    """
    ax = _axes(ax)
    out = {"sensors": None}
    if sensors is not None:
        s = np.asarray(sensors, float)
        out["sensors"] = ax.scatter(s[:, 0], s[:, 1], marker="^", c="k", label="sensors")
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
    _legend_outside(ax)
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


_TRAV_COLOURS = {"drive_over": "C2", "drive_under": "C0", "obstacle": "C3", "unknown": "0.5"}


def _legend_outside(ax) -> None:
    """The legend right of the axes: it covers no data."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0,
                  fontsize="small")


def plot_objects(objects, *, truth=None, sensors=None, ground_clearance=None,
                 vehicle_height=None, view="auto", n_sigma=1.0, labels=True, ax=None):
    """An object list: side view (range, height) or plan view (cross-range, range).

    Parameters
    ----------
    objects : ObjectList
    truth : array_like, shape (T, 3), optional
        True positions, drawn as ``+``.
    sensors : array_like, shape (S, 3), optional
        Antenna positions, drawn as triangles.
    ground_clearance, vehicle_height : float, optional
        The vehicle's limits, drawn as horizontal lines in the side view (with the ground).
    view : {'auto', 'side', 'plan'}
        'auto': the side view when any height is measured, else the plan view (equal aspect).
    n_sigma : float
        Size of each object's covariance ellipse (0: none).
    labels : bool
        Write each object's index and label beside it.

    Returns
    -------
    dict
        ``{"objects": PathCollection, "ghosts": PathCollection or None, "truth": ...,
        "sensors": ..., "ellipses": [Line2D, ...], "lines": [Line2D, ...],
        "velocity": Quiver or None, "texts": [Text, ...]}``.

    Notes
    -----
    Filled squares are objects coloured by traversability, hollow ones ghosts (multipath
    images below the ground, phantoms). In the plan view, arrows show radial velocities.
    """
    if view not in ("auto", "side", "plan"):
        from ..errors import ValidationError

        raise ValidationError(f"view={view!r}; expected 'auto', 'side' or 'plan'")
    ax = _axes(ax)
    pos = np.asarray(objects.positions, float)
    side = view == "side" or (view == "auto" and np.isfinite(pos[:, 2]).any())
    (a, b), names = ((1, 2), ("range y (m)", "height z (m)")) if side else (
        (0, 1), ("cross-range x (m)", "range y (m)"))
    keep = np.isfinite(pos[:, a]) & np.isfinite(pos[:, b])
    ghost = np.asarray(objects.label) == "ghost"
    real = keep & ~ghost
    c = [_TRAV_COLOURS.get(str(t), "0.5") for t in objects.traversable[real]]
    out = {"objects": ax.scatter(pos[real, a], pos[real, b], c=c, marker="s", zorder=3)}
    for name in dict.fromkeys(str(t) for t in objects.traversable[real]):  # legend entries
        ax.scatter([], [], c=_TRAV_COLOURS.get(name, "0.5"), marker="s",
                   label=name.replace("_", " "))
    g = keep & ghost
    out["ghosts"] = (ax.scatter(pos[g, a], pos[g, b], facecolors="none", edgecolors="0.4",
                                marker="s", label="ghost") if g.any() else None)
    cov = np.asarray(objects.covariance, float)[:, [a, b]][:, :, [a, b]]
    out["ellipses"] = (plot_covariance(pos[real][:, [a, b]], cov[real], n_sigma=n_sigma, ax=ax,
                                       color="0.3") if n_sigma > 0 else [])
    if out["ellipses"]:
        out["ellipses"][0].set_label(f"{n_sigma:g} sigma")
    out["texts"] = []
    if labels:
        for i in np.nonzero(keep)[0]:
            out["texts"].append(ax.annotate(f"{i} {objects.label[i]}", (pos[i, a], pos[i, b]),
                                            xytext=(4, 4), textcoords="offset points",
                                            fontsize="x-small"))
    out["truth"] = None
    if truth is not None:
        t = np.asarray(truth, float).reshape(-1, 3)
        out["truth"] = ax.scatter(t[:, a], t[:, b], marker="+", c="k", s=80, label="truth")
    out["sensors"] = None
    if sensors is not None:
        sp = np.asarray(sensors, float).reshape(-1, 3)
        out["sensors"] = ax.scatter(sp[:, a], sp[:, b], marker="^", c="k", label="sensors")
    out["lines"], out["velocity"] = [], None
    if side:
        levels = ((0.0, "-", "ground"), (ground_clearance, "--", "ground clearance"),
                  (vehicle_height, ":", "vehicle height"))
        for level, style, name in levels:
            if level is not None:
                out["lines"].append(ax.axhline(level, color="k", ls=style, lw=0.8, label=name))
    else:
        v = np.asarray(objects.velocity, float)
        moving = real & np.isfinite(v)
        if moving.any():
            # radial: along the line of sight from the origin
            d = pos[moving][:, [0, 1]]
            d = d / np.linalg.norm(d, axis=-1, keepdims=True)
            out["velocity"] = ax.quiver(pos[moving, 0], pos[moving, 1], d[:, 0] * v[moving],
                                        d[:, 1] * v[moving], angles="xy", scale_units="xy",
                                        scale=1.0, color="C1", width=0.004,
                                        label="radial velocity (m/s = m)")
        ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(names[0])
    ax.set_ylabel(names[1])
    _legend_outside(ax)
    return out


def plot_range_doppler(detections, *, ax=None, db_range=60.0):
    """A frame's range-Doppler map (dB), its CFAR detections and the estimates.

    Parameters
    ----------
    detections : MIMODetections
        From :func:`radarloc.array.detect_mimo` (its map and threshold).
    db_range : float
        Dynamic range shown below the map's peak, dB.

    Returns
    -------
    dict
        ``{"image": AxesImage, "colorbar": Colorbar, "cfar": PathCollection,
        "estimates": PathCollection}``: the cells above the CFAR threshold and the refined
        (range, velocity) of each detection.
    """
    ax = _axes(ax)
    rd = detections.map
    p = 10 * np.log10(np.maximum(rd.power, 1e-300))
    top = float(p.max())
    r, v = np.asarray(rd.range, float), np.asarray(rd.velocity, float)
    dop = v if np.isfinite(v).all() else np.arange(v.size) - v.size // 2
    dr = r[1] - r[0] if r.size > 1 else 1.0
    dv = dop[1] - dop[0] if dop.size > 1 else 1.0
    extent = (r[0] - dr / 2, r[-1] + dr / 2, dop[0] - dv / 2, dop[-1] + dv / 2)
    img = ax.imshow(p, origin="lower", aspect="auto", extent=extent, vmin=top - db_range,
                    vmax=top, cmap="viridis", interpolation="nearest")
    cb = ax.figure.colorbar(img, ax=ax, label="power (dB, channels summed)")
    hit = np.argwhere(rd.power > detections.threshold)
    cfar = ax.scatter(r[hit[:, 1]], dop[hit[:, 0]], s=8, marker=".", c="w", edgecolors="k",
                      linewidths=0.3, label="above CFAR")
    vel = np.asarray(detections.velocity, float)
    y = vel if np.isfinite(v).all() else detections.cell[:, 0] - v.size // 2
    est = ax.scatter(detections.range, y, marker="o", facecolors="none", edgecolors="C3", s=60,
                     label="detections")
    ax.set_xlabel("range (m)")
    ax.set_ylabel("radial velocity (m/s)" if np.isfinite(v).all() else "Doppler bin")
    # above the map (the map is data everywhere, the colour bar is on its right)
    ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.02), ncol=2, borderaxespad=0.0,
              fontsize="small")
    return {"image": img, "colorbar": cb, "cfar": cfar, "estimates": est}


def plot_spectrum(result, *, samples=None, window="hann", ax=None):
    """A spectral estimator's components as stems (dB), over the samples' periodogram.

    Parameters
    ----------
    result : SpectralResult
        Every frame's valid components are drawn (frequency in the unit of its ``fs``).
    samples : array_like, shape (..., N), optional
        The samples it was estimated from: their windowed periodogram, frames averaged.

    Returns
    -------
    dict
        ``{"stems": StemContainer, "periodogram": Line2D or None}``.
    """
    from .._signal import range_profile

    ax = _axes(ax)
    f = np.asarray(result.frequencies, float)[np.asarray(result.valid, bool)]
    a = np.abs(np.asarray(result.amplitudes))[np.asarray(result.valid, bool)]
    out = {"periodogram": None}
    if samples is not None:
        x = np.asarray(samples)
        x = x.reshape(-1, x.shape[-1])
        m = 4 * x.shape[-1]
        spec = np.mean(np.abs(range_profile(x, window=window, n_fft=m)), axis=0)
        fr = np.arange(m) / m * result.fs
        if result.real:
            fr, spec = fr[: m // 2], 2 * spec[: m // 2]
        out["periodogram"] = ax.plot(fr, 20 * np.log10(np.maximum(spec, 1e-300)), color="0.6",
                                     lw=0.8, label=f"periodogram ({window})")[0]
    level = 20 * np.log10(np.maximum(a * (2 if result.real else 1), 1e-300))
    base = float(level.min() - 20) if level.size else -100.0
    out["stems"] = ax.stem(f, level, bottom=base, linefmt="C3-", markerfmt="C3o",
                           basefmt=" ", label=f"{result.method} components")
    ax.set_xlabel("frequency" + (" (Hz)" if result.fs != 1.0 else " (cycles per sample)"))
    ax.set_ylabel("amplitude (dB)")
    _legend_outside(ax)
    return out


def plot_points(result, *, sensors=None, n_sigma=1.0, ax=None):
    """Trilateration or intersection candidates, or a least-squares fix with its ellipse.

    Parameters
    ----------
    result : TrilaterationResult, IntersectionResult or MultilaterationResult
        Every batch element's valid points (2-D); a fix's covariance as an ellipse.
    sensors : array_like, shape (S, 2), optional

    Returns
    -------
    dict
        ``{"points": PathCollection, "ellipses": [Line2D, ...], "sensors": ... or None}``.
    """
    ax = _axes(ax)
    out = {"sensors": None, "ellipses": []}
    if hasattr(result, "position"):  # a least-squares fix
        p = np.asarray(result.position, float).reshape(-1, np.shape(result.position)[-1])[:, :2]
        c = np.asarray(result.covariance, float).reshape(-1, *np.shape(result.covariance)[-2:])
        out["points"] = ax.scatter(p[:, 0], p[:, 1], marker="s", c="C3", label="fix")
        if n_sigma > 0:
            out["ellipses"] = plot_covariance(p, c[:, :2, :2], n_sigma=n_sigma, ax=ax,
                                              color="C3")
            if out["ellipses"]:
                out["ellipses"][0].set_label(f"{n_sigma:g} sigma")
    else:
        pts = np.asarray(result.points, float)
        ok = np.asarray(result.valid, bool)
        p = pts[ok].reshape(-1, 2)
        name = getattr(result, "method", "intersection")
        out["points"] = ax.scatter(p[:, 0], p[:, 1], marker="o", facecolors="none",
                                   edgecolors="C0", label=f"{name} candidates")
    if sensors is not None:
        sp = np.asarray(sensors, float).reshape(-1, 2)
        out["sensors"] = ax.scatter(sp[:, 0], sp[:, 1], marker="^", c="k", label="sensors")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    _legend_outside(ax)
    return out
