"""Monte Carlo studies a sweep can run: one trial function per study, behind a registry.

A study declares its parameters (name -> default, SI units in the name), the per-trial
samples its trial function returns, the metrics made from them and, where one exists, the
theory (Cramer-Rao / first-order) value at each grid point. Every trial function takes
``(params, rng, n)`` and returns ``{sample: ndarray (n,)}``; NaN marks a trial that gave no
answer (curves that do not meet, a target not found), counted by the ``*_failed`` metric.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..errors import ValidationError

__all__ = ["Study", "STUDIES", "register_study"]


@dataclass(frozen=True)
class Study:
    """A Monte Carlo study.

    Attributes
    ----------
    name : str
    params : dict
        Parameter name -> default value (every sweepable parameter; units in the name).
    trial : callable
        ``trial(params, rng, n) -> {sample: ndarray (n,)}``.
    metrics : dict
        Metric name -> ``(kind, sample)`` with kind ``'mean'`` (bias, mean count), ``'rms'``
        (root mean square: RMSE of an error sample) or ``'failed'`` (fraction NaN).
    theory : callable, optional
        ``theory(params) -> {metric: float}``, the analytic value of some metrics.
    doc : str
    units : dict
        Metric (or theory) name -> ``(units, long_name)``, the CF attributes its variable
        carries in the sweep's dataset (UDUNITS strings: ``'m'``, ``'1'``).
    """

    name: str
    params: dict
    trial: Callable
    metrics: dict
    theory: Callable | None = None
    doc: str = ""
    samples: tuple = field(default=())
    choices: dict = field(default_factory=dict)
    units: dict = field(default_factory=dict)

    def resolve(self, given: dict) -> dict:
        """Defaults overlaid with ``given``; unknown names are an error that lists the known."""
        unknown = sorted(set(given) - set(self.params))
        if unknown:
            raise ValidationError(
                f"study {self.name!r} has no parameter {', '.join(map(repr, unknown))}; "
                f"its parameters are {sorted(self.params)}"
            )
        return {**self.params, **given}

    def check(self, name: str, value: object, where: str = "") -> None:
        """Refuse a value of the wrong kind for parameter ``name`` before any trial runs.

        The kind is the default's: a string from ``choices`` (if listed), an integer, a
        finite real number (never a boolean), or for a default of None a number or None.
        ``where`` names the value in the message (``grid.spacing_m[3]``).
        """
        default = self.params[name]
        where = where or name
        if name in self.choices:
            if not isinstance(value, str) or value not in self.choices[name]:
                raise ValidationError(
                    f"{where} = {value!r} must be one of {list(self.choices[name])}"
                )
            return
        if isinstance(default, str):
            if not isinstance(value, str):
                raise ValidationError(f"{where} = {value!r} must be a string")
            return
        if default is None and value is None:
            return
        number = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
            value, (bool, np.bool_)
        )
        if not number or not np.isfinite(value):
            raise ValidationError(f"{where} = {value!r} must be a finite number")
        if isinstance(default, int) and not isinstance(default, bool) and value != int(value):
            raise ValidationError(f"{where} = {value!r} must be an integer")


STUDIES: dict[str, Study] = {}


def register_study(study: Study) -> Study:
    """Add a study to :data:`STUDIES` (a user's own study, too) and return it."""
    samples = sorted({s for _, s in study.metrics.values()})
    object.__setattr__(study, "samples", tuple(samples))
    STUDIES[study.name] = study
    return study


# --- Shishanov 2019: closed-form trilateration with Gaussian range noise (Figs 6, 9-11)
# ----------------


def _trilateration_sigma(p: dict) -> float:
    from ..analysis import detection_snr, range_std, rms_bandwidth

    q = float(detection_snr(p["pd"], p["pfa"])) if p["q"] is None else float(p["q"])
    bw = float(p["bandwidth_hz"])
    if p["bandwidth_model"] == "000":
        return float(range_std(q, bw))
    if p["bandwidth_model"] == "flat":
        return float(range_std(q, rms_bandwidth(bw)))
    raise ValidationError(
        f"bandwidth_model={p['bandwidth_model']!r}: expected '000' (Shishanov 2019's "
        "Delta f_eff = B) or "
        "'flat' (RMS bandwidth of a flat sweep, B / sqrt 12)"
    )


def _trilateration_setup(p: dict):
    from ..analysis import paper_sensors
    from ..geometry import get_method

    m = get_method(str(p["method"]))
    sensors = np.asarray(paper_sensors(m.name, float(p["spacing_m"])))
    target = np.array([float(p["cross_range_m"]), float(p["target_range_m"])])
    return m, sensors, target


def _trilateration_trial(p: dict, rng: np.random.Generator, n: int) -> dict:
    from ..geometry import solve_from_ranges

    m, sensors, target = _trilateration_setup(p)
    sigma = _trilateration_sigma(p)
    r_true = np.hypot(target[0] - sensors, target[1])
    r = np.abs(r_true + sigma * rng.standard_normal((n, sensors.size)))
    est = solve_from_ranges(m.name, r, sensors=tuple(sensors)).best()
    err = est - target
    return {"err_x": err[:, 0], "err_y": err[:, 1], "err": np.hypot(err[:, 0], err[:, 1])}


def _trilateration_theory(p: dict) -> dict:
    from ..analysis import method_covariance

    m, sensors, target = _trilateration_setup(p)
    cov = method_covariance(
        m.name, target, sensors=tuple(sensors), sigma_range=_trilateration_sigma(p)
    )
    sx, sy = np.sqrt(np.diag(cov))
    return {"crlb_x": float(sx), "crlb_y": float(sy), "crlb": float(np.hypot(sx, sy))}


register_study(
    Study(
        name="trilateration",
        params={
            "method": "two_circles",
            "spacing_m": 0.1,
            "target_range_m": 5.0,
            "cross_range_m": 0.0,
            "bandwidth_hz": 4e9,
            "bandwidth_model": "000",
            "pd": 0.9,
            "pfa": 1e-6,
            "q": None,
        },
        trial=_trilateration_trial,
        choices={
            "method": ("two_circles", "circle_hyperbola", "circle_ellipse", "two_hyperbolas"),
            "bandwidth_model": ("000", "flat"),
        },
        metrics={
            "bias_x": ("mean", "err_x"),
            "bias_y": ("mean", "err_y"),
            "rmse_x": ("rms", "err_x"),
            "rmse_y": ("rms", "err_y"),
            "rmse": ("rms", "err"),
            "failed": ("failed", "err"),
        },
        theory=_trilateration_theory,
        units={
            "bias_x": ("m", "mean cross-range error"),
            "bias_y": ("m", "mean range error"),
            "rmse_x": ("m", "RMS cross-range error"),
            "rmse_y": ("m", "RMS range error"),
            "rmse": ("m", "RMS position error"),
            "failed": ("1", "fraction of trials without a position"),
            "crlb_x": ("m", "first-order cross-range standard deviation"),
            "crlb_y": ("m", "first-order range standard deviation"),
            "crlb": ("m", "first-order position standard deviation"),
        },
        doc="Shishanov 2019's closed forms with Gaussian range noise at sigma_R (eqs 17-23); the "
        "first-"
        "order propagation (crlb_*) is its theory. Sensors in Shishanov 2019's frame for "
        "spacing_m.",
    )
)


# --- Rabe 2009 / radarloc: ghosts and F1 of association on random scenes (Fig 8) -----------------


def _association_trial(p: dict, rng: np.random.Generator, n: int) -> dict:
    from ..association import (
        associate,
        detection_score,
        phantom_rejection,
        triangle_search,
        two_antenna_model,
    )
    from ..geometry import MeasurementModel

    k = int(p["scatterers"])
    d = float(p["antenna_spacing_m"])
    sigma = float(p["sigma_m"])
    ants = np.array([[-d / 2, 0.0], [d / 2, 0.0]])
    trip = np.array([[0.0, 0.0], [-d / 2, 0.0], [d / 2, 0.0]])
    method = str(p["method"])
    if method not in ("global2", "global3", "triangles", "phantom"):
        raise ValidationError(
            f"method={method!r}: expected 'global2', 'global3', 'triangles' or 'phantom'"
        )
    ghosts, f1, found = np.zeros(n), np.zeros(n), np.zeros(n)
    for i in range(n):
        truth = np.column_stack(
            [
                rng.uniform(-p["half_width_m"], p["half_width_m"], k),
                rng.uniform(0.5, p["depth_m"], k),
            ]
        )

        def paths(tx, rx, truth=truth):
            return np.sort(
                np.hypot(*(truth - tx).T)
                + np.hypot(*(truth - rx).T)
                + sigma * rng.standard_normal(k)
            )

        if method in ("global3", "phantom"):
            det = [paths(s, s) for s in trip]
            if method == "global3":
                res = associate(det, MeasurementModel.monostatic(trip), sigma=sigma)
            else:
                res = phantom_rejection(
                    [v / 2 for v in det], sensors=trip[:, 0], sigma_range=sigma / 2
                )
        else:
            det = [paths(ants[0], ants[0]), paths(ants[1], ants[1]), paths(ants[0], ants[1])]
            if method == "global2":
                res = associate(det, two_antenna_model(ants), sigma=sigma)
            else:
                res = triangle_search(det, ants, limit="130%")
        sc = detection_score(res.reported(), truth, gate=float(p["gate_m"]))
        ghosts[i], f1[i], found[i] = sc.false_positives, sc.f1, sc.true_positives
    return {"ghosts": ghosts, "f1": f1, "found": found}


register_study(
    Study(
        name="association",
        params={
            "method": "global2",
            "scatterers": 8,
            "antenna_spacing_m": 1.0,
            "sigma_m": 0.01,
            "half_width_m": 10.0,
            "depth_m": 10.0,
            "gate_m": 0.2,
        },
        trial=_association_trial,
        choices={"method": ("global2", "global3", "triangles", "phantom")},
        metrics={
            "ghosts": ("mean", "ghosts"),
            "f1": ("mean", "f1"),
            "found": ("mean", "found"),
        },
        units={
            "ghosts": ("1", "ghosts reported per scene"),
            "f1": ("1", "F1 score of the reported objects"),
            "found": ("1", "scatterers found per scene"),
        },
        doc="Random point scenes (Rabe 2009 Fig 8's field), path lengths with Gaussian noise "
        "sigma_m; "
        "methods: global2 / global3 (radarloc, 2 antennas / 3 sensors), triangles (Rabe 2009), "
        "phantom (Shishanov 2019). Metrics per scene: ghosts reported, F1, scatterers found.",
    )
)


# --- Laribi 2017: multipath height of one target from simulated FMCW beats
# -------------------------


def _height_trial(p: dict, rng: np.random.Generator, n: int) -> dict:
    from ..multipath import height_finder
    from ..simulation import AntennaPattern, GroundPlane, Scatterers, Scene, Sensor, fmcw_beat
    from ..waveform import FMCW

    hs = float(p["sensor_height_m"])
    w = FMCW(
        carrier=77e9,
        bandwidth=float(p["bandwidth_hz"]),
        chirp_duration=64e-6,
        samples_per_chirp=int(p["samples"]),
        sample_rate=int(p["samples"]) / 64e-6,
        chirps_per_frame=1,
        complex_beat=True,
    )
    scene = Scene(
        [Sensor((0.0, 0.0, hs), pattern=AntennaPattern("gaussian", np.deg2rad(60.0)))],
        Scatterers.point((0.0, float(p["ground_range_m"]), float(p["height_m"]))),
        ground=GroundPlane(coefficient=float(p["ground_coefficient"])),
    )
    data = fmcw_beat(scene, w, frames=n, snr_db=float(p["snr_db"]), rng=rng)
    err = np.full(n, np.nan)
    for i in range(n):
        res = height_finder(data.samples[i, 0, 0], w, sensor_height=hs)
        if len(res):
            k = int(np.argmin(abs(res.ground_distance - float(p["ground_range_m"]))))
            err[i] = res.height[k] - float(p["height_m"])
    return {"height_err": err}


register_study(
    Study(
        name="height",
        params={
            "height_m": 1.0,
            "ground_range_m": 8.0,
            "sensor_height_m": 0.56,
            "snr_db": 20.0,
            "bandwidth_hz": 3e9,
            "samples": 256,
            "ground_coefficient": -0.4,
        },
        trial=_height_trial,
        metrics={
            "height_bias": ("mean", "height_err"),
            "height_rmse": ("rms", "height_err"),
            "failed": ("failed", "height_err"),
        },
        units={
            "height_bias": ("m", "mean height error"),
            "height_rmse": ("m", "RMS height error"),
            "failed": ("1", "fraction of trials without a height"),
        },
        doc="001's single 77 GHz radar over flat ground: one point target, exact multipath "
        "height (radarloc's three-echo fit), per-sample SNR of the direct echo.",
    )
)
