"""000 theory figures and 002 Fig 3, computed from radarloc.analysis (tables, CSV, PNG)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..analysis import (
    ambiguity_area,
    detection_snr,
    height_resolution,
    range_std,
    rmse_vs_baseline,
    rmse_vs_cross_range,
)
from ..constants import METHODS, C

__all__ = ["Curves", "fig2", "fig6", "fig11", "fig12", "rabe_fig3"]


@dataclass(frozen=True, eq=False)
class Curves:
    """One figure: x values, named curves, axis labels and a caption of the assumptions."""

    name: str
    x: np.ndarray
    curves: dict
    xlabel: str
    ylabel: str
    caption: str
    log_y: bool = True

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
        return "\n".join(lines)

    def plot(self, ax=None):
        """Draw the curves (matplotlib); returns the lines."""
        if ax is None:
            import matplotlib.pyplot as plt

            ax = plt.figure().add_subplot()
        lines = [ax.plot(self.x, v, label=n)[0] for n, v in self.curves.items()]
        if self.log_y:
            ax.set_yscale("log")
        ax.set_xlabel(self.xlabel)
        ax.set_ylabel(self.ylabel)
        ax.set_title(self.name, fontsize="small")
        ax.legend(fontsize="small")
        return lines


def _sigma_r(bandwidth: float) -> float:
    return float(range_std(detection_snr(0.9, 1e-6), bandwidth))


def fig2() -> Curves:
    """000 Fig 2: height resolution vs range for a 1.8 m pedestrian, sensor at 0.6 m.

    ``h_2 = 1.2 m`` above the sensor; 4, 8 and 16 GHz; eq 2 and the exact form (NaN where no
    lower point is resolvable). 000's conclusion: beyond 50 m it takes >= 8 GHz.
    """
    r = np.linspace(1.0, 100.0, 100)
    curves = {}
    for b in (4e9, 8e9, 16e9):
        curves[f"eq 2, {b / 1e9:g} GHz"] = height_resolution(r, 1.2, bandwidth=b)
        curves[f"exact, {b / 1e9:g} GHz"] = height_resolution(r, 1.2, bandwidth=b, exact=True)
    return Curves(
        "000 Fig 2",
        r,
        curves,
        "ground range m",
        "height resolution m",
        "pedestrian 1.8 m, sensor 0.6 m (h2 = 1.2 m)",
        log_y=False,
    )


def fig6(*, bandwidth: float = 16e9) -> Curves:
    """000 Fig 6: position RMSE vs sensor spacing, four methods, target at 5 m.

    Range error at the detection threshold (Pd 0.9, Pfa 1e-6, 000 eqs 22-23) for
    ``bandwidth``; 'circle and ellipse' 1 cm off the perpendicular (it is singular on it).
    """
    d = np.linspace(0.02, 0.5, 49)
    s = _sigma_r(bandwidth)
    curves = {
        m: rmse_vs_baseline(m, d, sigma_range=s, cross_range=0.01 if m == "circle_ellipse" else 0.0)
        for m in METHODS
    }
    return Curves(
        "000 Fig 6",
        d,
        curves,
        "spacing d m",
        "RMSE m",
        f"target at 5 m, sigma_R = {s * 1e3:.3f} mm ({bandwidth / 1e9:g} GHz)",
    )


def fig11(*, bandwidth: float = 16e9, spacing: float = 0.2) -> Curves:
    """000 Fig 11: per-coordinate RMSE vs cross-range (height).

    'two circles' and 'circle and hyperbola', target at 5 m, spacing 0.2 m.
    """
    x = np.linspace(-1.0, 1.0, 41)
    s = _sigma_r(bandwidth)
    curves = {}
    for m in ("two_circles", "circle_hyperbola"):
        e = rmse_vs_cross_range(m, x, sigma_range=s, spacing=spacing)
        curves[f"{m} sigma_x"] = e[:, 0]
        curves[f"{m} sigma_y"] = e[:, 1]
    return Curves(
        "000 Fig 11",
        x,
        curves,
        "cross-range x m",
        "RMSE m",
        f"target at 5 m, spacing {spacing} m, sigma_R = {s * 1e3:.3f} mm",
    )


def rabe_fig3(*, n: int = 41) -> Curves:
    """002 Fig 3: ambiguity area (in lambda_c^2) vs position.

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
        "002 Fig 3",
        x,
        curves,
        "x lambda_c",
        "area lambda_c^2",
        "antennas at +-20 lambda_c, 2 dr_amb = 0.1 lambda_c, with the ellipse",
    )


def fig12(*, snr_db: float = 30.0, samples: int = 20, rng: object = 0) -> Curves:
    """000 Fig 12 by simulation: estimated vs true height of a corner reflector at 5 m.

    Three transceivers on a vertical 0.36 m baseline (-0.18, 0, +0.18 m about the central
    one), a 2-18 GHz sweep (16 GHz, 9.4 mm resolution), ``snr_db`` per frequency point,
    matrix-pencil ranges; each point is the mean of ``samples`` estimates (000: 20). Heights
    are relative to the central sensor.
    """
    from ..geometry import circle_hyperbola, two_circles
    from ..simulation import Scatterers, Scene, Sensor, sweep_sparameters
    from ..spectral import sweep_delays
    from ..waveform import SteppedFrequency

    gen = np.random.default_rng(rng)
    sweep = SteppedFrequency(start=2e9, stop=18e9, points=1601)
    zs = (0.0, -0.18, 0.18)  # central, lower, upper
    stack = [Sensor((0.0, 0.0, z)) for z in zs]
    heights = np.linspace(-0.3, 0.6, 10)
    est2, est_ch = np.zeros(heights.size), np.zeros(heights.size)
    for i, h in enumerate(heights):
        scene = Scene(stack, Scatterers.point((0.0, 5.0, h)), spreading="none")
        data = sweep_sparameters(
            scene, sweep, frames=samples, snr_db=snr_db, pairs=[(0, 0), (1, 1), (2, 2)], rng=gen
        )
        r = np.stack(
            [
                sweep_delays(data.s[:, p], sweep, method="matrix_pencil").ranges[:, 0]
                for p in range(3)
            ],
            axis=-1,
        )  # (samples, 3) one-way ranges
        est2[i] = np.nanmean(two_circles(r[:, 1], r[:, 2], sensors=zs[1:]).best()[:, 0])
        ch = circle_hyperbola(r[:, 0], r[:, 1] - r[:, 2], sensors=zs)
        est_ch[i] = np.nanmean(ch.best()[:, 0])
    return Curves(
        "000 Fig 12",
        heights,
        {"theory (true height)": heights, "two circles": est2, "circle and hyperbola": est_ch},
        "true height m",
        "estimated height m",
        f"corner reflector at 5 m, 0.36 m baseline, 16 GHz, {snr_db:g} dB, mean of {samples}",
        log_y=False,
    )
