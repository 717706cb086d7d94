"""Shishanov 2019 figures and tables (theory, simulation), Rabe 2009 Fig 3: tables, CSV, PNG."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..analysis import (
    ambiguity_area,
    detection_snr,
    height_resolution,
    range_std,
    rms_bandwidth,
    rmse_vs_baseline,
    rmse_vs_cross_range,
)
from ..constants import METHODS, C
from ._common import stack_ranges as _stack_ranges
from .shishanov2019_tables import (
    MANNEQUIN_CENTRE,
    PAPER_CIRCLE_HYPERBOLA,
    MannequinTable,
    mannequin_table,
)

__all__ = [
    "Curves",
    "fig2",
    "fig6",
    "fig9",
    "fig10",
    "fig11",
    "fig12",
    "rabe_fig3",
    "mannequin_table",
    "MannequinTable",
    "MANNEQUIN_CENTRE",
    "PAPER_CIRCLE_HYPERBOLA",
]


@dataclass(frozen=True, eq=False)
class Curves:
    """One figure: x values, named curves, axis labels, a caption of the assumptions and notes.

    ``notes`` are lines that put the paper's stated numbers beside ours.
    """

    name: str
    x: np.ndarray
    curves: dict
    xlabel: str
    ylabel: str
    caption: str
    log_y: bool = True
    notes: tuple = ()

    def csv(self) -> str:
        """Columns: x, then one per curve."""
        names = list(self.curves)
        rows = [",".join([self.xlabel, *names])]
        for i, xv in enumerate(self.x):
            rows.append(",".join([f"{xv:.6g}", *(f"{self.curves[n][i]:.6g}" for n in names)]))
        return "\n".join(rows) + "\n"

    def format(self, every: int = 1) -> str:
        """A text table of the curves (every ``every``-th point)."""
        names = list(self.curves)
        lines = [
            f"{self.name}: {self.caption}",
            "",
            f"{self.xlabel:>14} " + " ".join(f"{n[:16]:>16}" for n in names),
        ]
        for i in range(0, self.x.size, every):
            lines.append(
                f"{self.x[i]:14.4g} " + " ".join(f"{self.curves[n][i]:16.4g}" for n in names)
            )
        if self.notes:
            lines += ["", *self.notes]
        return "\n".join(lines)

    def plot(self, ax=None):
        """Draw the curves (matplotlib); returns the lines.

        Lengths on a log axis are drawn in millimetres; every curve has its own marker and
        line width (thicker underneath), so curves that coincide stay visible; the legend
        sits outside the axes.
        """
        if ax is None:
            import matplotlib.pyplot as plt

            ax = plt.figure(figsize=(8, 4.5)).add_subplot()
        (ylab, yunit), (xlab, xunit) = _split_unit(self.ylabel), _split_unit(self.xlabel)
        scale = 1.0
        if yunit == "m" and self.log_y:
            scale, yunit = 1e3, "mm"
        lines, colours = [], {}
        marks = "osD^vPX<>"
        for i, (n, v) in enumerate(self.curves.items()):
            head, _, kind = n.rpartition(" ")
            style = {"lw": max(2.6 - 0.45 * i, 0.8), "ms": max(8.0 - 0.8 * i, 3.0),
                     "mfc": "none", "zorder": 2 + i}
            if kind in _KIND_STYLE:  # "<curve> 000|crb|sim": one colour, a style per kind
                c = colours.setdefault(head, f"C{len(colours)}")
                mark = marks[len(colours) % len(marks)] if kind == "sim" else ""
                fmt = _KIND_STYLE[kind] + mark
                lines.append(ax.plot(self.x, v * scale, fmt, color=c, label=n, **style)[0])
            else:
                lines.append(ax.plot(self.x, v * scale, "-" + marks[i % len(marks)], label=n,
                                     color=f"C{i % 10}", **style)[0])
        if self.log_y:
            ax.set_yscale("log")
        ax.set_xlabel(f"{xlab} ({xunit})" if xunit else xlab)
        ax.set_ylabel(f"{ylab} ({yunit})" if yunit else ylab)
        ax.set_title(self.name, fontsize="small")
        ax.legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.02, 1.0))
        return lines


#: Units the reproductions' axis labels end with ("RMSE m").
_UNITS = ("m", "GHz", "lambda_c", "lambda_c^2", "mm", "dB")


def _split_unit(label: str) -> tuple[str, str | None]:
    """``'RMSE m'`` -> ``('RMSE', 'm')``; a label without a unit word stays whole."""
    head, _, unit = label.rpartition(" ")
    return (head, unit) if head and unit in _UNITS else (label, None)


_KIND_STYLE = {"000": ":", "crb": "-", "sim": "o"}


def _sigma_r(bandwidth: float) -> float:
    return float(range_std(detection_snr(0.9, 1e-6), bandwidth))


def fig2() -> Curves:
    """Shishanov 2019 Fig 2: height resolution vs range for a 1.8 m pedestrian, sensor at 0.6 m.

    ``h_2 = 1.2 m`` above the sensor; 4, 8 and 16 GHz; eq 2 and the exact form (NaN where no
    lower point is resolvable). Shishanov 2019's conclusion: beyond 50 m it takes >= 8 GHz.
    """
    r = np.linspace(1.0, 100.0, 100)
    curves = {}
    for b in (4e9, 8e9, 16e9):
        curves[f"eq 2, {b / 1e9:g} GHz"] = height_resolution(r, 1.2, bandwidth=b)
        curves[f"exact, {b / 1e9:g} GHz"] = height_resolution(r, 1.2, bandwidth=b, exact=True)
    i50 = int(np.argmin(abs(r - 50.0)))
    res = {b: C / (2 * b) * 100 for b in (4e9, 8e9, 16e9)}
    ok = [
        f"{k.split(', ')[1]}"
        for k, v in curves.items()
        if k.startswith("exact") and np.isfinite(v[i50])
    ]
    notes = (
        "range resolution c/2B: Shishanov 2019 says 3.75 / 1.9 / <1 cm; ours "
        + " / ".join(f"{v:.2f}" for v in res.values())
        + " cm (4 / 8 / 16 GHz)",
        "Shishanov 2019 (eq 2): over 50 m it takes 8 GHz or more; ours, eq 2 at 50 m: "
        + ", ".join(
            f"{b / 1e9:g} GHz {curves[f'eq 2, {b / 1e9:g} GHz'][i50]:.2f} m" for b in (4e9, 8e9)
        )
        + "; exact geometry resolves at 50 m only with "
        + (", ".join(ok) if ok else "none"),
    )
    return Curves(
        "Shishanov 2019 Fig 2",
        r,
        curves,
        "ground range m",
        "height resolution m",
        "pedestrian 1.8 m, sensor 0.6 m (h2 = 1.2 m)",
        log_y=False,
        notes=notes,
    )


def fig6(*, bandwidth: float = 4e9) -> Curves:
    """Shishanov 2019 Fig 6: position RMSE vs sensor spacing, four methods, target at 5 m.

    Range error at the detection threshold (Pd 0.9, Pfa 1e-6, Shishanov 2019 eqs 22-23) for
    ``bandwidth``; 'circle and ellipse' 1 cm off the perpendicular (it is singular on it).
    """
    d = np.linspace(0.02, 0.5, 49)
    s = _sigma_r(bandwidth)
    curves = {
        m: rmse_vs_baseline(m, d, sigma_range=s, cross_range=0.01 if m == "circle_ellipse" else 0.0)
        for m in METHODS
    }
    i = int(np.argmin(abs(d - 0.1)))
    order = sorted(METHODS, key=lambda m: curves[m][i])
    notes = (
        "q_out (Pd 0.9, Pfa 1e-6, eq 23): Shishanov 2019 says 16.13; ours "
        f"{float(detection_snr(0.9, 1e-6)):.2f}",
        "Shishanov 2019: 'circle and ellipse' and 'two hyperbolas' much worse than the other two "
        "at small "
        "baselines; ours at d = 0.1 m, best first: "
        + ", ".join(f"{m} {curves[m][i] * 1e3:.3g} mm" for m in order),
    )
    return Curves(
        "Shishanov 2019 Fig 6",
        d,
        curves,
        "spacing d m",
        "RMSE m",
        f"target at 5 m, sigma_R = {s * 1e3:.3f} mm ({bandwidth / 1e9:g} GHz)",
        notes=notes,
    )


def fig11(*, bandwidth: float = 4e9, spacing: float = 0.2) -> Curves:
    """Shishanov 2019 Fig 11: per-coordinate RMSE vs cross-range (height).

    'two circles' and 'circle and hyperbola', target at 5 m, spacing 0.2 m (Shishanov 2019:
    "baseline
    40 cm, distance between the positions 20 cm", 4 GHz), abscissa from -5 to 5 m.
    """
    x = np.linspace(-5.0, 5.0, 41)
    s = _sigma_r(bandwidth)
    curves = {}
    for m in ("two_circles", "circle_hyperbola"):
        e = rmse_vs_cross_range(m, x, sigma_range=s, spacing=spacing)
        curves[f"{m} sigma_x"] = e[:, 0]
        curves[f"{m} sigma_y"] = e[:, 1]
    c = curves["two_circles sigma_x"]
    notes = (
        "Shishanov 2019: errors grow by sqrt(2) (the slant range) from 0 to +-5 m and are smallest "
        f"broadside; ours, two circles sigma_x(5 m) / sigma_x(0) = {c[-1] / c[x.size // 2]:.2f}, "
        f"minimum at x = {x[int(np.argmin(c))]:g} m",
    )
    return Curves(
        "Shishanov 2019 Fig 11",
        x,
        curves,
        "cross-range x m",
        "RMSE m",
        f"target at 5 m, spacing {spacing} m, sigma_R = {s * 1e3:.3f} mm",
        notes=notes,
    )


def rabe_fig3(*, n: int = 41) -> Curves:
    """Rabe 2009 Fig 3: ambiguity area (in lambda_c^2) vs position.

    Antennas at +-20 lambda_c, 2 Delta r_amb = 0.1 lambda_c; rows of the map at
    y = 5, 10, 20, 40 lambda_c.
    """
    lam = C / 2e9  # any wavelength: everything scales with it
    ants = np.array([[-20 * lam, 0.0], [20 * lam, 0.0]])
    x = np.linspace(0.0, 40.0, n)
    curves = {}
    for y in (5.0, 10.0, 20.0, 40.0):
        pts = np.stack([x * lam, np.full(n, y * lam)], axis=-1)
        curves[f"y = {y:g} lambda"] = ambiguity_area(pts, antennas=ants, width=0.1 * lam) / lam**2
    return Curves(
        "Rabe 2009 Fig 3",
        x,
        curves,
        "x lambda_c",
        "area lambda_c^2",
        "antennas at +-20 lambda_c, 2 dr_amb = 0.1 lambda_c, with the ellipse",
    )


def _snr_for_q(q: float, points: int) -> float:
    """Per-point SNR (dB) whose coherent integration over ``points`` gives the paper's ``q_out``.

    ``q_out^2 = 2 E / N0 = 2 N rho`` for ``N`` points of per-point SNR ``rho`` (then the
    delay CRB equals Shishanov 2019's ``sigma_tau = 1 / (q_out dw_eff)`` with ``dw_eff = 2 pi B /
    sqrt(12)``; checked by Monte Carlo in the tests).
    """
    return float(10 * np.log10(q * q / (2 * points)))


def _mc_methods(r: np.ndarray, d: float) -> dict:
    """Per-coordinate RMSE of 'two circles' and 'circle and hyperbola' from (frames, 3) ranges.

    Sensors at ``(0, -d, d)`` (central first); the truth is subtracted by the caller.
    """
    from ..geometry import circle_hyperbola, two_circles

    p2 = two_circles(r[:, 1], r[:, 2], sensors=(-d, d)).best()
    ph = circle_hyperbola(r[:, 0], r[:, 1] - r[:, 2], sensors=(0.0, -d, d)).best()
    return {"two_circles": p2, "circle_hyperbola": ph}


def _theory_xy(method: str, d: float, sigma: float, target: tuple) -> np.ndarray:
    from ..analysis import method_covariance, paper_sensors

    cov = method_covariance(
        method, list(target), sensors=paper_sensors(method, d), sigma_range=sigma
    )
    return np.sqrt(np.diag(cov))


_SHORT = {"two_circles": "2c", "circle_hyperbola": "ch"}


def _rmse_study(
    name: str,
    xs: np.ndarray,
    setups,
    *,
    samples: int,
    rng: object,
    xlabel: str,
    caption: str,
    notes=None,
    progress=None,
) -> Curves:
    """Theory and signal-level Monte Carlo per-coordinate RMSE at each x (Shishanov 2019 Figs 9-10).

    ``setups(x)`` gives ``(spacing, sweep)``; the target is at 5 m on the perpendicular;
    ranges from matrix pencil on simulated sweeps at Shishanov 2019's ``q_out``. Two theories:
    Shishanov 2019's
    ``sigma_R`` (the swept bandwidth as ``Delta f_eff``) and the Cramer-Rao bound of the flat
    sweep (its RMS bandwidth, ``sqrt(12)`` times larger errors), which the simulation can reach.
    """
    gen = np.random.default_rng(rng)
    q = float(detection_snr(0.9, 1e-6))
    target = (0.0, 5.0)
    curves = {
        f"{_SHORT[m]} {c} {kind}": np.full(xs.size, np.nan)
        for m in _SHORT
        for c in "xy"
        for kind in ("000", "crb", "sim")
    }
    for i, xv in enumerate(xs):
        d, sweep = setups(xv)
        r = _stack_ranges(
            (0.0, -d, d),
            [target],
            sweep,
            snr_db=_snr_for_q(q, sweep.points),
            frames=samples,
            rng=gen,
        )[..., 0]
        est = _mc_methods(r, d)
        s000 = _sigma_r(sweep.bandwidth)
        scrb = float(range_std(q, rms_bandwidth(sweep.bandwidth)))
        for m in _SHORT:
            mc = np.sqrt(np.nanmean((est[m] - np.array(target)) ** 2, axis=0))
            for kind, v in (
                ("000", _theory_xy(m, d, s000, target)),
                ("crb", _theory_xy(m, d, scrb, target)),
                ("sim", mc),
            ):
                for j, c in enumerate("xy"):
                    curves[f"{_SHORT[m]} {c} {kind}"][i] = v[j]
        if progress is not None:
            progress(i + 1, xs.size)
    caption += (
        "; 2c = two circles, ch = circle and hyperbola; 000 = Shishanov 2019's sigma_R "
        "(Delta f_eff = B), "
        "crb = flat-sweep bound (B / sqrt 12), sim = matrix pencil on simulated sweeps"
    )
    return Curves(
        name, xs, curves, xlabel, "RMSE m", caption, notes=() if notes is None else notes(curves)
    )


def fig9(*, bandwidth: float = 4e9, samples: int = 100, rng: object = 0, progress=None) -> Curves:
    """Shishanov 2019 Fig 9: per-coordinate RMSE vs sensor spacing, theory and simulation.

    'two circles' and 'circle and hyperbola', target at 5 m, ``bandwidth`` (Shishanov 2019: 4 GHz
    from
    2 GHz, 20 MHz steps), Shishanov 2019's ``q_out`` (Pd 0.9, Pfa 1e-6), ``samples`` sweeps a point
    (Shishanov 2019: 100 measurements). The simulation replaces Shishanov 2019's aluminium bars
    with point
    targets: matrix-pencil ranges from simulated S-parameters.
    """
    from ..waveform import SteppedFrequency

    sweep = SteppedFrequency(start=2e9, stop=2e9 + bandwidth, points=int(bandwidth / 20e6) + 1)
    s = _sigma_r(bandwidth)
    d = np.array([0.02, 0.03, 0.05, 0.075, 0.1, 0.15, 0.2, 0.25, 0.3])
    return _rmse_study(
        "Shishanov 2019 Fig 9",
        d,
        lambda di: (di, sweep),
        samples=samples,
        rng=rng,
        xlabel="spacing d m",
        progress=progress,
        caption=f"target at 5 m, {bandwidth / 1e9:g} GHz, sigma_R = {s * 1e3:.2f} mm, "
        f"{samples} sweeps a point",
        notes=lambda c: (
            "Shishanov 2019 (measured, 4 GHz): sigma_x 2-3 cm at 5-10 cm baseline, 2-4 x the "
            "3.75 cm "
            "resolution below 5 cm; ours (simulated, two circles) sigma_x "
            + ", ".join(f"{c['2c x sim'][i] * 100:.1f} cm at d = {d[i]:g} m" for i in (0, 2, 4)),
            "crb / 000 = sqrt(12) = 3.46: Shishanov 2019's theory puts the swept bandwidth in "
            "Delta f_eff; "
            "the simulation follows the flat-sweep bound",
        ),
    )


def fig10(*, spacing: float = 0.2, samples: int = 100, rng: object = 0, progress=None) -> Curves:
    """Shishanov 2019 Fig 10: per-coordinate RMSE vs bandwidth, theory and simulation.

    Spacing ``spacing`` (Shishanov 2019: 20 cm), target at 5 m, sweeps from 2 GHz in 20 MHz steps,
    Shishanov 2019's ``q_out``; as :func:`fig9` otherwise.
    """
    from ..waveform import SteppedFrequency

    b = np.array([1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0])

    def setup(b_ghz):
        bw = b_ghz * 1e9
        sweep = SteppedFrequency(start=2e9, stop=2e9 + bw, points=int(bw / 20e6) + 1)
        return spacing, sweep

    cur = _rmse_study(
        "Shishanov 2019 Fig 10",
        b,
        setup,
        samples=samples,
        rng=rng,
        xlabel="bandwidth GHz",
        progress=progress,
        caption=f"target at 5 m, spacing {spacing} m, {samples} sweeps a point",
        notes=lambda c: (
            "Shishanov 2019: more than 4 GHz gives acceptable accuracy; ours (simulated, two "
            "circles) sigma_x "
            + ", ".join(f"{c['2c x sim'][i] * 100:.2f} cm at {b[i]:g} GHz" for i in (0, 3, 7)),
        ),
    )
    return cur


def fig12(*, snr_db: float = 30.0, samples: int = 20, rng: object = 0, progress=None) -> Curves:
    """Shishanov 2019 Fig 12 by simulation: estimated vs true height of a corner reflector at 5 m.

    Three transceivers on a vertical 0.36 m baseline (-0.18, 0, +0.18 m about the central
    one), a 2-18 GHz sweep (16 GHz, 9.4 mm resolution), ``snr_db`` per frequency point,
    matrix-pencil ranges; each point is the mean of ``samples`` estimates (Shishanov 2019: 20).
    Heights
    are relative to the central sensor.
    """
    from ..waveform import SteppedFrequency

    gen = np.random.default_rng(rng)
    sweep = SteppedFrequency(start=2e9, stop=18e9, points=1601)
    heights = np.linspace(-0.3, 0.6, 10)
    est2, est_ch = np.zeros(heights.size), np.zeros(heights.size)
    for i, h in enumerate(heights):
        r = _stack_ranges(
            (0.0, -0.18, 0.18), [(h, 5.0)], sweep, snr_db=snr_db, frames=samples, rng=gen
        )[..., 0]
        est = _mc_methods(r, 0.18)
        est2[i] = np.nanmean(est["two_circles"][:, 0])
        est_ch[i] = np.nanmean(est["circle_hyperbola"][:, 0])
        if progress is not None:
            progress(i + 1, heights.size)
    return Curves(
        "Shishanov 2019 Fig 12",
        heights,
        {"theory (true height)": heights, "two circles": est2, "circle and hyperbola": est_ch},
        "true height m",
        "estimated height m",
        f"corner reflector at 5 m, 0.36 m baseline, 16 GHz, {snr_db:g} dB, mean of {samples}",
        log_y=False,
        notes=(
            "Shishanov 2019: good agreement between theory and measurement; ours, largest "
            "|mean - truth|: "
            f"two circles {np.nanmax(abs(est2 - heights)) * 1e3:.3g} mm, circle and hyperbola "
            f"{np.nanmax(abs(est_ch - heights)) * 1e3:.3g} mm",
        ),
    )
