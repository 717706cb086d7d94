"""The foundation demo: three sensors, a few targets, every method (no I/O here)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .analysis import detection_snr, method_covariance, position_rmse, range_std
from .geometry import METHODS, MeasurementModel, multilaterate, solve_from_ranges

__all__ = ["DemoRow", "trilateration_demo"]

#: Sensor positions along the (vertical) baseline, metres: Shishanov 2019 Fig 11's 20 cm spacing.
DEMO_SENSORS = (-0.2, 0.0, 0.2)
#: Targets as (height above the central sensor x, distance y), metres.
DEMO_TARGETS = ((0.35, 3.0), (-0.30, 5.0), (0.10, 8.0), (0.90, 12.0))


@dataclass(frozen=True)
class DemoRow:
    """One line of the demo table."""

    target: int
    truth: tuple[float, float]
    method: str
    estimate: tuple[float, float]
    error: float
    predicted_rmse: float


def trilateration_demo(*, rng: object = 0, bandwidth: float = 4e9) -> list[DemoRow]:
    """Simulate noisy ranges from three transceivers and locate each target every way.

    The range noise is the Shishanov 2019 Sect IV potential accuracy at the detection threshold
    (``Pd = 0.9``, ``Pfa = 1e-6``, so ``q = 16.13``) with ``bandwidth`` as the effective
    bandwidth: 0.37 mm at 4 GHz.

    Parameters
    ----------
    rng : int or numpy.random.Generator
        Seed or generator for the range noise.
    bandwidth : float
        Effective bandwidth, Hz.

    Returns
    -------
    list of DemoRow
        One row per target and method (the four closed forms and ``multilaterate``).
    """
    gen = np.random.default_rng(rng)
    sigma = float(range_std(detection_snr(0.9, 1e-6), bandwidth))
    s = np.asarray(DEMO_SENSORS)
    truth = np.asarray(DEMO_TARGETS)
    ranges = np.hypot(truth[:, None, 0] - s, truth[:, None, 1])  # (T, 3)
    noisy = ranges + gen.normal(0.0, sigma, ranges.shape)
    central_first = (s[1], s[0], s[2])
    by_method: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for name, m in METHODS.items():
        if m.n_sensors == 2:
            sensors, r = (s[0], s[2]), noisy[:, [0, 2]]
        else:
            sensors, r = central_first, noisy[:, [1, 0, 2]]
        res = solve_from_ranges(name, r, sensors=sensors)
        # Among several valid candidates take the one nearest the measured ranges' cue:
        # the sign of R_low - R_high says which side of the centre the target is on.
        pts = res.points
        side = np.sign(noisy[:, 0] - noisy[:, 2])[:, None]
        score = np.where(res.valid, -side * np.nan_to_num(pts[..., 0]), np.inf)
        best = np.take_along_axis(pts, np.argmin(score, axis=-1)[:, None, None], axis=1)[:, 0]
        cov = method_covariance(name, truth, sensors=sensors, sigma_range=sigma)
        by_method[name] = (best, position_rmse(cov))
    model = MeasurementModel.ranges(np.c_[s, np.zeros(3)])
    fused = multilaterate(noisy, model, sigma=sigma)
    by_method["multilaterate"] = (fused.position, position_rmse(fused.covariance))
    rows = []
    for t in range(len(truth)):
        for name, (est, rmse) in by_method.items():
            rows.append(
                DemoRow(
                    target=t,
                    truth=(float(truth[t, 0]), float(truth[t, 1])),
                    method=name,
                    estimate=(float(est[t, 0]), float(est[t, 1])),
                    error=float(np.hypot(*(est[t] - truth[t]))),
                    predicted_rmse=float(rmse[t]),
                )
            )
    return rows
