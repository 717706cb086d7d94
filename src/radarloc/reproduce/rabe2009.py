"""Rabe 2009 Figs 7 and 8 by simulation: the 8-scatterer scene and ghost counts vs scatterers."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import frozen
from ..association import (
    associate,
    detection_score,
    ghost_upper_bound,
    phantom_rejection,
    triangle_search,
    two_antenna_model,
)
from ..errors import ValidationError
from ..geometry import MeasurementModel
from ..waveform import SteppedFrequency
from ._common import sweep_paths

__all__ = [
    "FIG7_SCATTERERS",
    "RABE_SWEEP",
    "ANTENNAS",
    "TRIPLE",
    "sweep_detections",
    "fig7",
    "fig8",
    "Fig7Result",
    "Fig8Result",
]

#: Rabe 2009's set-up: antennas 1 m apart, 2 GHz (1-3 GHz; 401 points: 30 m unambiguous range).
ANTENNAS = np.array([[-0.5, 0.0], [0.5, 0.0]])
#: A third, central sensor for Shishanov 2019's method (three collinear transceivers).
TRIPLE = np.array([[0.0, 0.0], [-0.5, 0.0], [0.5, 0.0]])
RABE_SWEEP = SteppedFrequency(start=1e9, stop=3e9, points=401)

#: Our stand-in for Rabe 2009 Fig 7 (its coordinates are in the missing figure): 8 scatterers in
#: the 20 m x 10 m field with the features the text describes: s1-s3 radially within
#: d_ant / 2 of each other, s5-s7 far apart but at nearly equal ranges, s4 and s8 apart.
FIG7_SCATTERERS = np.array(
    [
        [-1.0, 3.0],
        [0.2, 3.25],
        [1.3, 3.05],
        [-6.0, 5.0],
        [-7.0, 7.3],
        [0.5, 10.0],
        [7.5, 6.7],
        [8.5, 2.0],
    ]
)


def sweep_detections(
    positions: np.ndarray,
    sensors: np.ndarray,
    *,
    channels: list[tuple[int, int]],
    snr_db: float = 35.0,
    order: object = "known",
    estimator: str = "prony",
    rng: object = None,
) -> list[np.ndarray]:
    """Simulate S-parameters of point scatterers and return path lengths per channel.

    ``channels`` are (transmit port, receive port) pairs; ``estimator`` is a spectral
    registry name (Rabe 2009 used Prony); ``order='known'`` gives it the true number of
    scatterers (as Rabe 2009, whose Prony step resolves "the number of targets"). Equal scatterer
    amplitudes, ``1/(R_t R_r)`` spreading, ``snr_db`` per frequency point for the strongest
    echo. One frame of :func:`~radarloc.reproduce._common.sweep_paths`, NaNs dropped.
    """
    paths = sweep_paths(
        positions,
        sensors,
        RABE_SWEEP,
        channels=channels,
        snr_db=snr_db,
        order=order,
        estimator=estimator,
        rng=rng,
    )[0]
    return [p[np.isfinite(p)] for p in paths]


def _both_layouts(truth, *, snr_db, rng, estimator):
    """Detections of Rabe 2009's two antennas (S11, S22, S21) and of three monostatic sensors."""
    two = sweep_detections(
        truth,
        ANTENNAS,
        channels=[(0, 0), (1, 1), (0, 1)],
        snr_db=snr_db,
        rng=rng,
        estimator=estimator,
    )
    three = sweep_detections(
        truth,
        TRIPLE,
        channels=[(0, 0), (1, 1), (2, 2)],
        snr_db=snr_db,
        rng=rng,
        estimator=estimator,
    )
    return two, three


def _triple_model() -> MeasurementModel:
    return MeasurementModel.monostatic(TRIPLE)


@dataclass(frozen=True, eq=False)
class Fig7Result:
    """What each algorithm made of the Fig 7 scene."""

    truth: np.ndarray
    results: dict
    scores: dict

    def format(self) -> str:
        """A table: per algorithm, scatterers found, ghosts kept, F1."""
        lines = [
            "Rabe 2009 Fig 7 by simulation: 8 scatterers, antennas 1 m apart, 2 GHz, SNR 35 dB, "
            "Prony",
            "",
            f"{'algorithm':<34} {'found':>5} {'ghosts kept':>11} {'marked real':>11} {'F1':>5}",
        ]
        for name, (found, ghosts, marked, f1) in self.scores.items():
            lines.append(f"{name:<34} {found:>5} {ghosts:>11} {marked:>11} {f1:5.2f}")
        lines.append("")
        lines.append("found: true scatterers among the points an algorithm reports as real;")
        lines.append("ghosts kept: reported points that match no scatterer (0.2 m gate).")
        lines.append(
            f"Rabe 2009: at most {ghost_upper_bound(len(self.truth))} ghosts for {len(self.truth)} "
            "scatterers (eq 4), far fewer in its Fig 7; here, kept by each algorithm: above"
        )
        return "\n".join(lines)

    def csv(self) -> str:
        """One row per algorithm: found, ghosts kept, marked real, F1."""
        rows = ["algorithm,found,ghosts_kept,marked_real,f1"]
        rows += [f'"{n}",{a},{b},{c},{f:.4f}' for n, (a, b, c, f) in self.scores.items()]
        return "\n".join(rows) + "\n"

    def plot(self, ax=None):
        """The scene: scatterers and the points each algorithm reports as real."""
        if ax is None:
            import matplotlib.pyplot as plt

            ax = plt.figure().add_subplot()
        arts = [ax.plot(*self.truth.T, "k*", ms=12, label="scatterers")[0]]
        marks = "o^sDv"
        for i, (n, r) in enumerate(self.results.items()):
            p = r.reported()
            arts.append(ax.plot(*p.T, marks[i % 5], mfc="none", ms=6 + 2 * i, label=n)[0])
        arts.append(ax.plot(*ANTENNAS.T, "k^", label="antennas")[0])
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title("Rabe 2009 Fig 7 by simulation: reported targets", fontsize="small")
        ax.legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.02, 1.0))
        return arts


def _score(res, truth: np.ndarray, gate: float) -> tuple[int, int, int, float]:
    rep = res.reported()
    sc = detection_score(rep, truth, gate=gate)
    return sc.true_positives, sc.false_positives, int(len(rep)), sc.f1


def fig7(
    *, snr_db: float = 35.0, rng: object = 0, gate: float = 0.2, estimator: str = "prony"
) -> Fig7Result:
    """Rabe 2009's triangle search, Shishanov 2019's phantom rejection and ours on the Fig 7 scene.

    Every algorithm gets the same detections (``estimator`` on the simulated S-parameters;
    Rabe 2009 used Prony).
    """
    gen = np.random.default_rng(rng)
    truth = FIG7_SCATTERERS
    two, three = _both_layouts(truth, snr_db=snr_db, rng=gen, estimator=estimator)
    sigma = 0.01  # m of path length: a generous Prony accuracy at 35 dB, 2 GHz
    results = {
        "Rabe 2009 triangles (130 % limit)": triangle_search(two, ANTENNAS, limit="130%"),
        "Rabe 2009 triangles (eq 4 bound)": triangle_search(two, ANTENNAS, limit="bound"),
        "Shishanov 2019 phantom rejection (3 sensors)": phantom_rejection(
            [v / 2 for v in three], sensors=TRIPLE[:, 0], sigma_range=sigma / 2
        ),
        "radarloc global (2 antennas)": associate(two, two_antenna_model(ANTENNAS), sigma=sigma),
        "radarloc global (3 sensors)": associate(three, _triple_model(), sigma=sigma),
    }
    scores = {k: _score(v, truth, gate) for k, v in results.items()}
    return Fig7Result(truth=frozen(truth), results=results, scores=scores)


@dataclass(frozen=True, eq=False)
class Fig8Result:
    """Mean ghosts kept and F1 vs number of scatterers, per algorithm."""

    sizes: np.ndarray
    ghosts: dict
    f1: dict
    bound: np.ndarray
    trials: int
    estimator: str = "esprit"

    def format(self) -> str:
        """Ghost counts and F1 per size, with Rabe 2009's eq 4 bound."""
        names = list(self.ghosts)
        short = {n: n.split("(")[0].strip()[:18] for n in names}
        lines = [
            f"Rabe 2009 Fig 8 by simulation: mean ghosts kept and F1, {self.trials} random scenes "
            "a "
            f"size (x in [-10, 10] m, y in [0.5, 10] m), {self.estimator} ranges",
            "",
            "N_s  eq4 | " + " | ".join(f"{short[n]:>18}" for n in names),
            "         | " + " | ".join(f"{'ghosts    F1':>18}" for _ in names),
        ]
        for i, n_s in enumerate(self.sizes):
            cells = [f"{self.ghosts[n][i]:8.2f} {self.f1[n][i]:9.3f}" for n in names]
            lines.append(f"{n_s:3d} {self.bound[i]:4d} | " + " | ".join(cells))
        lines.append("")
        lines += [f"{short[n]}: {n}" for n in names]
        return "\n".join(lines)

    def csv(self) -> str:
        """One row per size: N_s, eq 4 bound, then ghosts and F1 of each algorithm."""
        names = list(self.ghosts)
        head = ["n_scatterers", "eq4_bound"]
        for n in names:
            head += [f'"{n} ghosts"', f'"{n} f1"']
        rows = [",".join(head)]
        for i, n_s in enumerate(self.sizes):
            cells = [str(n_s), str(self.bound[i])]
            for n in names:
                cells += [f"{self.ghosts[n][i]:.4f}", f"{self.f1[n][i]:.4f}"]
            rows.append(",".join(cells))
        return "\n".join(rows) + "\n"

    def plot(self, ax=None):
        """Mean ghosts kept vs number of scatterers per algorithm, with Rabe 2009's eq 4 bound."""
        if ax is None:
            import matplotlib.pyplot as plt

            ax = plt.figure().add_subplot()
        arts = [ax.plot(self.sizes, self.bound, "k--", label="Rabe 2009 eq 4 bound")[0]]
        for n in self.ghosts:
            arts.append(ax.plot(self.sizes, self.ghosts[n], "-o", ms=3, label=n)[0])
        ax.set_xlabel("number of scatterers")
        ax.set_ylabel("mean ghosts reported")
        ax.set_yscale("symlog", linthresh=0.1)
        ax.set_title(
            f"Rabe 2009 Fig 8 by simulation ({self.trials} scenes a size)", fontsize="small"
        )
        ax.legend(fontsize="x-small")
        return arts


def fig8(
    *,
    sizes: object = range(2, 16),
    trials: int = 200,
    snr_db: float = 35.0,
    rng: object = 0,
    gate: float = 0.2,
    estimator: str = "esprit",
    progress=None,
) -> Fig8Result:
    """Random scenes of each size through every algorithm (Rabe 2009 Fig 8 and the issue's bar).

    All algorithms get the same detections from ``estimator`` (default ESPRIT: with 15
    scatterers Prony's path lengths have a 2 cm 95th percentile and miss 1-2 % of echoes,
    which caps every association; see docs/association.md). ``progress(done, total)`` is
    called after every size.
    """
    ns_all = np.array(list(sizes), int)
    if ns_all.size == 0 or (ns_all < 1).any():
        raise ValidationError(f"sizes={sizes!r} must be positive integers")
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise ValidationError(f"trials={trials!r} must be an integer >= 1")
    gen = np.random.default_rng(rng)
    names = [
        "Rabe 2009 triangles (130 % limit)",
        "Shishanov 2019 phantom rejection (3 sensors)",
        "radarloc global (2 antennas)",
        "radarloc global (3 sensors)",
    ]
    ghosts = {n: np.zeros(ns_all.size) for n in names}
    f1 = {n: np.zeros(ns_all.size) for n in names}
    model2, model3 = two_antenna_model(ANTENNAS), _triple_model()
    sigma = 0.01
    for i, ns in enumerate(ns_all):
        for _ in range(trials):
            truth = np.column_stack([gen.uniform(-10, 10, ns), gen.uniform(0.5, 10, ns)])
            two, three = _both_layouts(truth, snr_db=snr_db, rng=gen, estimator=estimator)
            res = {
                names[0]: triangle_search(two, ANTENNAS, limit="130%"),
                names[1]: phantom_rejection(
                    [v / 2 for v in three], sensors=TRIPLE[:, 0], sigma_range=sigma / 2
                ),
                names[2]: associate(two, model2, sigma=sigma),
                names[3]: associate(three, model3, sigma=sigma),
            }
            for n, r in res.items():
                sc = detection_score(r.reported(), truth, gate=gate)
                ghosts[n][i] += sc.false_positives / trials
                f1[n][i] += sc.f1 / trials
        if progress is not None:
            progress(i + 1, ns_all.size)
    bound = np.array([ghost_upper_bound(int(n)) for n in ns_all])
    return Fig8Result(
        sizes=frozen(ns_all),
        ghosts=ghosts,
        f1=f1,
        bound=frozen(bound),
        trials=trials,
        estimator=estimator,
    )
