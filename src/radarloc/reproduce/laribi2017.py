"""Laribi 2017 Table 1 by simulation: mean height error over the paper's grid of heights, ranges.

Laribi 2017's Table 1 entry is ``h_g - h_m``, the ground truth less the average of 10
measured heights, signed ("no absolute value was applied", Sect 4): the same here, with
the root-mean-square error beside it (what a reader compares with a sigma).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import frozen
from ..analysis import radar_snr
from ..errors import ValidationError
from ..multipath import height_finder, paper_height_finder
from ..simulation import AntennaPattern, GroundPlane, Scatterers, Scene, Sensor, fmcw_beat
from ..waveform import FMCW

__all__ = ["LARIBI_TABLE1", "Table1Result", "laribi_scenario", "laribi_table1"]

#: Laribi 2017 Table 1 as printed: mean height error ``h_g - h_m`` (m, signed: truth less the
#: average measured height); rows ranges 5, 4.5, ..., 2 m, columns target heights 0.29, 0.6,
#: 0.9, 1.2, 1.44 m (measured, 10 estimates a cell).
LARIBI_TABLE1 = {
    "heights": (0.29, 0.6, 0.9, 1.2, 1.44),
    "ranges": (5.0, 4.5, 4.0, 3.5, 3.0, 2.5, 2.0),
    "errors": (
        (0.0526, 0.0169, 0.0075, 0.0043, 0.0100),
        (0.0937, 0.0031, 0.0470, 0.0266, 0.0025),
        (0.0394, 0.0051, 0.0075, 0.0482, 0.0739),
        (0.0420, 0.0329, 0.0049, 0.0760, 0.0907),
        (0.0051, 0.0017, 0.0103, 0.0821, 0.6800),
        (0.0035, 0.0102, 0.0750, 0.0977, 0.7704),
        (0.0041, 0.0218, 0.5126, 0.4372, 0.8013),
    ),
}

SENSOR_HEIGHT = 0.56  # m, Laribi 2017 Sect 4
REFERENCE_RCS = 10.0  # m^2: the 10 dBsm corner reflector
REFERENCE_RANGE = 5.0  # m


@dataclass(frozen=True)
class LaribiScenario:
    """The simulated measurement set-up, with every assumption the paper does not state."""

    waveform: FMCW
    snr_db_at_5m: float
    ground: GroundPlane
    pattern: AntennaPattern
    frames: int
    radar: dict


def laribi_scenario() -> LaribiScenario:
    """001's radar (77 GHz, 3 GHz, sensor at 0.56 m) and our stated assumptions.

    - Chirp: 3 GHz in 64 us, 256 complex samples at 4 MHz (0.05 m resolution; Laribi 2017 gives
      only carrier and bandwidth).
    - SNR: radar equation for the 10 dBsm reflector at 5 m with a typical short-range
      radar: 10 dBm transmit, 12 dBi antennas, noise figure 14 dB, 6 dB losses, 4 MHz noise
      bandwidth (complex sampling) -> 22.7 dB per sample (before the 256-frame sum).
      Nearer targets get the radar equation's ``1/R^4`` more.
    - Ground: effective specular reflection coefficient -0.4 (smooth-ground Fresnel values
      for asphalt at these grazing angles are 0.6-0.8 in magnitude; 77 GHz roughness lowers
      the coherent part).
    - Antenna: Gaussian main lobe, 60 degrees 3-dB width, boresight horizontal.
    """
    w = FMCW(
        carrier=77e9, bandwidth=3e9, chirp_duration=64e-6, samples_per_chirp=256, sample_rate=4e6
    )
    radar = dict(
        transmit_power=0.01,
        tx_gain_db=12.0,
        rx_gain_db=12.0,
        noise_figure_db=14.0,
        losses_db=6.0,
        noise_bandwidth=w.sample_rate,
    )
    q = radar_snr(wavelength=w.wavelength, rcs=REFERENCE_RCS, range_tx=REFERENCE_RANGE, **radar)
    return LaribiScenario(
        waveform=w,
        snr_db_at_5m=float(10 * np.log10(q)),
        ground=GroundPlane(coefficient=-0.4),
        pattern=AntennaPattern("gaussian", np.deg2rad(60.0)),
        frames=256,
        radar=radar,
    )


@dataclass(frozen=True, eq=False)
class Table1Result:
    """Mean height errors on Laribi 2017's grid, as its Table 1 defines them.

    Attributes
    ----------
    heights, ranges : ndarray
        Target heights (columns) and slant ranges (rows), metres.
    paper_method, exact_method : ndarray, shape (ranges, heights)
        Mean error ``h - mean(estimates)`` (m, signed, positive where the estimates lie
        below the truth) of Laribi 2017's finder (eq 6) and of radarloc's exact finder.
    paper_rms, exact_rms : ndarray, shape (ranges, heights)
        Root-mean-square error of the same estimates, metres.
    paper_missing, exact_missing : ndarray of int, shape (ranges, heights)
        Estimates in a cell with no height (indirect echo not found); excluded from the mean.
    exact_std : ndarray, shape (ranges, heights)
        Mean reported one-sigma height uncertainty of the exact finder, metres.
    measured : ndarray, shape (ranges, heights)
        Laribi 2017's measured Table 1.
    snr_db_at_5m : float
        Per-sample SNR of the direct echo at 5 m.
    estimates : int
        Estimates per cell (each from ``frames`` summed frames).
    """

    heights: np.ndarray
    ranges: np.ndarray
    paper_method: np.ndarray
    exact_method: np.ndarray
    paper_rms: np.ndarray
    exact_rms: np.ndarray
    paper_missing: np.ndarray
    exact_missing: np.ndarray
    exact_std: np.ndarray
    measured: np.ndarray
    snr_db_at_5m: float
    estimates: int

    def format(self) -> str:
        """The three tables side by side, as the CLI prints them."""
        lines = [
            "Laribi 2017 Table 1 by simulation: mean height error h_g - h_m in m (signed, "
            "as the paper: truth",
            f"less the average estimate), {self.estimates} estimates a cell, SNR "
            f"{self.snr_db_at_5m:.1f} dB per sample at 5 m",
            "",
        ]
        head = "range m | " + " ".join(f"{h:>7.2f}" for h in self.heights)
        for title, tab, miss in (
            ("Laribi 2017 measured (paper's Table 1)", self.measured, None),
            ("001's method on simulated data (eq 6)", self.paper_method, self.paper_missing),
            ("radarloc exact (three-echo fit)", self.exact_method, self.exact_missing),
            ("radarloc exact: root-mean-square error", self.exact_rms, self.exact_missing),
        ):
            lines += [title, head, "-" * len(head)]
            for i, r in enumerate(self.ranges):
                cells = []
                for j in range(len(self.heights)):
                    v = tab[i, j]
                    c = f"{v:7.4f}" if np.isfinite(v) else "    n/a"
                    if miss is not None and miss[i, j]:
                        c += f"({miss[i, j]})"
                    cells.append(c)
                lines.append(f"{r:7.1f} | " + " ".join(cells))
            lines.append("")
        lines.append("(k): k estimates of the cell found no indirect echo and were left out.")
        return "\n".join(lines)

    def csv(self) -> str:
        """One row a cell: range, height, measured and simulated mean errors, RMS, misses, std.

        The ``*_m`` error columns are signed ``h_g - h_m`` (the paper's definition).
        """
        rows = [
            "range_m,height_m,measured_m,paper_method_m,exact_m,paper_rms_m,exact_rms_m,"
            "paper_missing,exact_missing,exact_std_m"
        ]
        for i, r in enumerate(self.ranges):
            for j, h in enumerate(self.heights):
                rows.append(
                    f"{r:g},{h:g},{self.measured[i, j]:.6g},{self.paper_method[i, j]:.6g},"
                    f"{self.exact_method[i, j]:.6g},{self.paper_rms[i, j]:.6g},"
                    f"{self.exact_rms[i, j]:.6g},{self.paper_missing[i, j]},"
                    f"{self.exact_missing[i, j]},{self.exact_std[i, j]:.6g}"
                )
        return "\n".join(rows) + "\n"

    def plot(self, ax=None):
        """A panel per target height: |mean error| (mm, log) against range.

        Each panel has Laribi 2017's measured error, its eq 6 and radarloc's exact height
        (both simulated, signed means as the paper prints them, drawn by magnitude), with
        one legend for all outside the panels. ``ax``: one axes per height, one axes (its
        figure takes the panels in its place), or None for a new figure. Returns
        ``{"axes": [...], "lines": {name: [Line2D per panel]}}``.
        """
        import matplotlib.pyplot as plt

        k = len(self.heights)
        if ax is None:
            fig, axes = plt.subplots(1, k, figsize=(2.4 * k + 1.6, 3.4), sharey=True,
                                     squeeze=False)
            axes = list(axes[0])
        elif np.ndim(ax) == 0:  # one axes: its figure takes the panels in its place
            fig = ax.figure
            fig.delaxes(ax)
            fig.set_size_inches(2.4 * k + 1.6, 3.4)
            axes = list(np.atleast_1d(fig.subplots(1, k, sharey=True)))
        else:
            axes = list(np.ravel(ax))
            if len(axes) != k:
                from ..errors import ValidationError

                raise ValidationError(f"ax: give {k} axes, one per height, got {len(axes)}")
        styles = (("Laribi 2017 measured", self.measured, "ks:", {}),
                  ("eq 6, simulated", self.paper_method, "--^", {"color": "C1"}),
                  ("exact, simulated", self.exact_method, "-o", {"color": "C0"}))
        lines = {name: [] for name, *_ in styles}
        for j, a in enumerate(axes):
            for name, values, fmt, kw in styles:
                y = np.abs(values[:, j]) * 1e3
                lines[name].append(a.plot(self.ranges, y, fmt, ms=4, label=name, **kw)[0])
            a.set_yscale("log")
            a.set_title(f"target at {self.heights[j]:g} m", fontsize="small")
            a.set_xlabel("range (m)")
        axes[0].set_ylabel("|mean of h_g - h| (mm)")
        axes[-1].legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.04, 1.0))
        axes[0].figure.suptitle("Laribi 2017 Table 1", fontsize="small")
        return {"axes": axes, "lines": lines}


def laribi_table1(
    *,
    estimates: int = 10,
    heights: object = None,
    ranges: object = None,
    snr_db: float | None = None,
    rng: object = None,
    progress=None,
) -> Table1Result:
    """Simulate Laribi 2017's measurement campaign and run both height finders on it.

    Parameters
    ----------
    estimates : int
        Estimates per cell (Laribi 2017: 10), each from 256 frames summed.
    heights, ranges : array_like, optional
        Subsets of the grid (default the paper's: 0.29-1.44 m, 5-2 m).
    snr_db : float, optional
        Per-sample SNR of the direct echo at 5 m, overriding the radar-equation value of
        :func:`laribi_scenario` (22.7 dB); nearer targets are stronger by ``1/R^4``.
    progress : callable, optional
        ``progress(done, total)`` after every cell.
    rng : None, int or numpy.random.Generator

    Returns
    -------
    Table1Result
    """
    if isinstance(estimates, bool) or not isinstance(estimates, int) or estimates < 1:
        raise ValidationError(f"estimates={estimates!r} must be an integer >= 1")
    sc = laribi_scenario()
    w = sc.waveform
    hs = np.array(LARIBI_TABLE1["heights"] if heights is None else heights, float)
    rs = np.array(LARIBI_TABLE1["ranges"] if ranges is None else ranges, float)
    gen = np.random.default_rng(rng)
    # noise level: the direct echo of the reference reflector at 5 m has snr_db_at_5m
    ref_amp = np.sqrt(REFERENCE_RCS) / REFERENCE_RANGE**2
    snr = sc.snr_db_at_5m if snr_db is None else float(snr_db)
    noise_std = ref_amp / 10 ** (snr / 20)
    sensor = Sensor((0.0, 0.0, SENSOR_HEIGHT), pattern=sc.pattern)
    shape = (rs.size, hs.size)
    out = {k: np.zeros(shape) for k in ("paper", "exact", "std", "paper_rms", "exact_rms")}
    miss = {k: np.zeros(shape, int) for k in ("paper", "exact")}
    for i, r in enumerate(rs):
        for j, h in enumerate(hs):
            d = np.sqrt(r**2 - (h - SENSOR_HEIGHT) ** 2)  # slant range r to the direct path
            scene = Scene(
                [sensor], Scatterers.point((0.0, d, h), rcs=REFERENCE_RCS), ground=sc.ground
            )
            errs = {"paper": [], "exact": [], "std": []}
            for _ in range(estimates):
                data = fmcw_beat(scene, w, frames=sc.frames, noise_std=noise_std, rng=gen)
                x = data.samples[:, 0]
                for name, res in (
                    ("paper", paper_height_finder(x, w, sensor_height=SENSOR_HEIGHT)),
                    ("exact", height_finder(x, w, sensor_height=SENSOR_HEIGHT)),
                ):
                    k = _nearest(res.direct, r)
                    hh = res.height[k] if k is not None else np.nan
                    if np.isfinite(hh):
                        errs[name].append(h - hh)  # signed: Laribi 2017's h_g - h_m
                        if name == "exact":
                            errs["std"].append(res.height_std[k])
                    else:
                        miss[name][i, j] += 1
            if progress is not None:
                progress(i * len(hs) + j + 1, len(rs) * len(hs))
            for name in ("paper", "exact", "std"):
                out[name][i, j] = np.mean(errs[name]) if errs[name] else np.nan
            for name in ("paper", "exact"):
                e = np.asarray(errs[name])
                out[f"{name}_rms"][i, j] = np.sqrt(np.mean(e**2)) if e.size else np.nan
    measured = np.full(shape, np.nan)
    for i, r in enumerate(rs):
        for j, h in enumerate(hs):
            if r in LARIBI_TABLE1["ranges"] and h in LARIBI_TABLE1["heights"]:
                ri = LARIBI_TABLE1["ranges"].index(r)
                hj = LARIBI_TABLE1["heights"].index(h)
                measured[i, j] = LARIBI_TABLE1["errors"][ri][hj]
    return Table1Result(
        heights=frozen(hs),
        ranges=frozen(rs),
        paper_method=frozen(out["paper"]),
        exact_method=frozen(out["exact"]),
        paper_rms=frozen(out["paper_rms"]),
        exact_rms=frozen(out["exact_rms"]),
        paper_missing=frozen(miss["paper"]),
        exact_missing=frozen(miss["exact"]),
        exact_std=frozen(out["std"]),
        measured=frozen(measured),
        snr_db_at_5m=sc.snr_db_at_5m,
        estimates=estimates,
    )


def _nearest(direct: np.ndarray, r: float) -> int | None:
    """Index of the target whose direct range is nearest ``r`` (within 0.5 m), else None."""
    if direct.size == 0:
        return None
    k = int(np.nanargmin(np.abs(direct - r))) if np.isfinite(direct).any() else None
    if k is None or abs(direct[k] - r) > 0.5:
        return None
    return k
