"""Shishanov 2019 Tables I-II: the mannequin's reflection points by two methods, simulated."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import frozen
from ..errors import ValidationError
from ._common import stack_ranges as _stack_ranges

__all__ = ["MannequinTable", "mannequin_table"]


#: Shishanov 2019 Tables I-II: heights (m) of the mannequin's reflection points by 'two circles'.
TABLE1_HEIGHTS = (0.386, 0.579)
TABLE2_HEIGHTS = (0.246, 0.319, 0.465, 0.523, 0.559)
#: Our assumptions where Shishanov 2019 is silent: the stack's central sensor at 0.405 m (its
#: 'circle and hyperbola' pairs of Table II mirror about 0.405 m, as eq 11's +- does about
#: the central sensor), 0.36 m baseline as Fig 12, the mannequin at 6 m with its
#: reflection points at different depths (the paper: "no direct correlation between the distance
#: to the reflecting point and its height").
MANNEQUIN_CENTRE = 0.405
#: Shishanov 2019's 'circle and hyperbola' pairs (m), per reflection point: the root near the 'two
#: circles' height first, then its mirror (Table I's first point measured 35.6 / 45.2 cm).
PAPER_CIRCLE_HYPERBOLA = {
    "I": ((0.356, 0.452), (0.579, 0.231)),
    "II": ((0.246, 0.564), (0.319, 0.491), (0.465, 0.345), (0.523, 0.287), (0.559, 0.261)),
}
MANNEQUIN_DEPTHS = {2: (0.0, 0.05), 5: (0.09, 0.05, 0.0, 0.03, 0.12)}


@dataclass(frozen=True, eq=False)
class MannequinTable:
    """One of Shishanov 2019's Tables I-II by simulation: reflection-point heights by each method.

    Attributes
    ----------
    table : str
        ``'I'`` or ``'II'``.
    truth : ndarray, shape (K,)
        Simulated reflection-point heights (Shishanov 2019's 'two circles' values), metres.
    two_circles : ndarray, shape (K,)
        Height of the 000-phantom-rejection point nearest each truth (NaN: none within 5 cm).
    circle_hyperbola : ndarray, shape (K, 2)
        Both roots of eq 11 for the detections of that point: the true one and its mirror
        about the central sensor (Shishanov 2019's tables list both).
    radarloc : ndarray, shape (K,)
        Height from radarloc's global association (NaN: none within 5 cm).
    ghosts_000, ghosts_radarloc : int
        Points each method labelled real that match no reflection point.
    candidates : int
        'two circles' candidates before rejection (``N1 N2``).
    """

    table: str
    truth: np.ndarray
    two_circles: np.ndarray
    circle_hyperbola: np.ndarray
    radarloc: np.ndarray
    ghosts_000: int
    ghosts_radarloc: int
    candidates: int
    caption: str

    def format(self) -> str:
        """The paper's table layout in cm, with the truth and radarloc's row added."""

        def cells(v):
            return " ".join(f"{x * 100:7.1f}" if np.isfinite(x) else f"{'-':>7}" for x in v)

        k = self.truth.size
        paper = np.array(PAPER_CIRCLE_HYPERBOLA[self.table])
        lines = [
            f"Shishanov 2019 Table {self.table} by simulation (heights in cm): {self.caption}",
            "",
            f"{'reflection point':<28} " + " ".join(f"{i + 1:>7}" for i in range(k)),
            f"{'simulated (Shishanov 2019 measured)':<28} {cells(self.truth)}",
            f"{'two circles (Shishanov 2019 rejection)':<28} {cells(self.two_circles)}",
            f"{'circle and hyperbola':<28} {cells(self.circle_hyperbola[:, 0])}",
            f"{'  (its mirror root)':<28} {cells(self.circle_hyperbola[:, 1])}",
            f"{'Shishanov 2019 circle and hyperbola':<28} {cells(paper[:, 0])}",
            f"{'  (Shishanov 2019 mirror root)':<28} {cells(paper[:, 1])}",
            f"{'radarloc global':<28} {cells(self.radarloc)}",
            "",
            f"{self.candidates} 'two circles' candidates; ghosts labelled real: Shishanov 2019 "
            "rejection "
            f"{self.ghosts_000}, radarloc {self.ghosts_radarloc}",
        ]
        return "\n".join(lines)

    def csv(self) -> str:
        """Columns: point, truth, two circles, both circle-hyperbola roots, radarloc (m)."""
        rows = ["point,truth_m,two_circles_m,circle_hyperbola_m,mirror_m,radarloc_m"]
        for i in range(self.truth.size):
            v = (
                self.truth[i],
                self.two_circles[i],
                *self.circle_hyperbola[i],
                self.radarloc[i],
            )
            rows.append(f"{i + 1}," + ",".join(f"{x:.6g}" for x in v))
        return "\n".join(rows) + "\n"

    def plot(self, ax=None):
        """Estimated vs true height per method (matplotlib); returns the artists."""
        if ax is None:
            import matplotlib.pyplot as plt

            ax = plt.figure().add_subplot()
        t = self.truth
        arts = [
            ax.plot([t.min(), t.max()], [t.min(), t.max()], "k:", label="truth")[0],
            ax.plot(t, self.two_circles, "o", label="two circles (Shishanov 2019)")[0],
            ax.plot(t, self.circle_hyperbola[:, 0], "s", mfc="none", label="circle & hyperbola")[0],
            ax.plot(t, self.circle_hyperbola[:, 1], "x", label="its mirror root")[0],
            ax.plot(t, self.radarloc, "+", ms=12, label="radarloc global")[0],
        ]
        ax.set_xlabel("true height m")
        ax.set_ylabel("estimated height m")
        ax.set_title(f"Shishanov 2019 Table {self.table}", fontsize="small")
        ax.legend(fontsize="small")
        return arts


def mannequin_table(
    table: str = "II",
    *,
    snr_db: float = 30.0,
    rng: object = 0,
    distance: float = 6.0,
    sigma_range: float = 1e-5,
) -> MannequinTable:
    """Shishanov 2019 Tables I-II in spirit: a mannequin's reflection points through both methods.

    Three transceivers at ``MANNEQUIN_CENTRE`` and +-0.18 m, 2-18 GHz in 10 MHz steps,
    ``snr_db`` per frequency point for each point, matrix-pencil ranges with the MDL order,
    then Shishanov 2019's phantom rejection ('two circles' confirmed by 'circle and hyperbola') and
    radarloc's global association on the same detections, both told ``sigma_range``
    (default 10 um: about 3 x the 3-4 um RMS range error measured on these sweeps).
    """
    from ..association import associate, phantom_rejection
    from ..geometry import MeasurementModel, circle_hyperbola
    from ..waveform import SteppedFrequency

    if table not in ("I", "II"):
        raise ValidationError(f"table={table!r} must be 'I' or 'II'")
    gen = np.random.default_rng(rng)
    h = np.array(TABLE1_HEIGHTS if table == "I" else TABLE2_HEIGHTS)
    pts = np.column_stack([h, distance + np.array(MANNEQUIN_DEPTHS[h.size])])
    zs = (MANNEQUIN_CENTRE, MANNEQUIN_CENTRE - 0.18, MANNEQUIN_CENTRE + 0.18)
    sweep = SteppedFrequency(start=2e9, stop=18e9, points=1601)
    r = _stack_ranges(zs, pts, sweep, snr_db=snr_db, frames=1, rng=gen, order="mdl")[0]
    dets = [v[np.isfinite(v)] for v in r]
    sigma = float(sigma_range)
    ph = phantom_rejection(dets, sensors=zs, sigma_range=sigma)
    model = MeasurementModel.monostatic(np.column_stack([zs, np.zeros(3)]))
    glob = associate([2 * v for v in dets], model, sigma=2 * sigma)

    def nearest(res):
        real = res.positions[res.label == "real"]
        out = np.full(h.size, np.nan)
        used = np.full(h.size, -1)
        for i, p in enumerate(pts):
            if len(real):
                dist = np.hypot(real[:, 0] - p[0], real[:, 1] - p[1])
                j = int(np.argmin(dist))
                if dist[j] < 0.05:
                    out[i], used[i] = real[j, 0], np.flatnonzero(res.label == "real")[j]
        ghosts = int(len(real) - np.unique(used[used >= 0]).size)
        return out, used, ghosts

    two, used_ph, g000 = nearest(ph)
    ours, _, gours = nearest(glob)
    ch = np.full((h.size, 2), np.nan)
    for i, j in enumerate(used_ph):
        if j >= 0 and ph.used[j, 0] >= 0:
            c, a, b = ph.used[j]
            res = circle_hyperbola(
                dets[0][c], dets[1][a] - dets[2][b], sensors=zs, check_sign=False
            )
            roots = res.points[res.valid][:, 0]
            roots = roots[np.argsort(np.abs(roots - h[i]))]
            ch[i, : roots.size] = roots[:2]
    return MannequinTable(
        table=table,
        truth=frozen(h),
        two_circles=frozen(two),
        circle_hyperbola=frozen(ch),
        radarloc=frozen(ours),
        ghosts_000=g000,
        ghosts_radarloc=gours,
        candidates=int(dets[1].size * dets[2].size),
        caption=f"mannequin at {distance:g} m, stack at {zs[1]:.3f}/{zs[0]:.3f}/{zs[2]:.3f} m, "
        f"16 GHz, {snr_db:g} dB per point, matrix pencil + MDL",
    )
