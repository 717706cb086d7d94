"""Simulation helpers shared by the paper reproductions."""

from __future__ import annotations

import numpy as np

from ..constants import C
from ..simulation import Scatterers, Scene, Sensor, sweep_sparameters
from ..spectral import sweep_delays
from ..waveform import SteppedFrequency

__all__ = ["sweep_paths", "stack_ranges"]


def sweep_paths(
    positions: object,
    sensors: object,
    sweep: SteppedFrequency,
    *,
    channels: list[tuple[int, int]],
    snr_db: float,
    frames: int = 1,
    order: object = "known",
    estimator: str = "prony",
    spreading: str = "radar",
    amplitudes: object = None,
    rng: object = None,
) -> np.ndarray:
    """Path lengths (frames, channels, K) estimated from simulated stepped-frequency sweeps.

    Point scatterers ``positions`` (N, 2) and ports ``sensors`` (M, 2) in one plane (z = 0);
    ``channels`` are (transmit port, receive port) pairs; ``estimator`` a spectral registry
    name with ``order`` echoes (``'known'``: N); ``snr_db`` per frequency point for the
    strongest echo; ``spreading`` as `Scene` (``'radar'``: ``1/(R_t R_r)``). Each row
    is sorted, NaN where the estimator found fewer echoes.
    """
    xy = np.atleast_2d(np.asarray(positions, float))
    pos3 = np.column_stack([xy, np.zeros(len(xy))])
    amp = np.ones(len(xy), complex) if amplitudes is None else np.asarray(amplitudes, complex)
    sens = [Sensor((float(x), float(y), 0.0)) for x, y in np.atleast_2d(sensors)]
    pts = Scatterers(pos3, amp, tuple(f"s{i + 1}" for i in range(len(xy))))
    scene = Scene(sens, pts, spreading=spreading)
    data = sweep_sparameters(scene, sweep, frames=frames, snr_db=snr_db, pairs=channels, rng=rng)
    k = len(xy) if order == "known" else order
    paths = np.stack(
        [
            sweep_delays(data.s[:, p], sweep, method=estimator, order=k).delays * C
            for p in range(len(channels))
        ],
        axis=1,
    )
    return np.sort(paths, axis=-1)


def stack_ranges(
    zs: object,
    points: object,
    sweep,
    *,
    snr_db: float,
    frames: int,
    rng: np.random.Generator,
    order: object = 1,
    amplitudes: object = None,
) -> np.ndarray:
    """Simulated one-way ranges (frames, sensors, K) of monostatic sensors on a baseline.

    Shishanov 2019's frame: sensors at ``x = zs`` on the baseline, reflection points ``(x, y)``;
    each
    sensor's ``S_ii`` through matrix pencil, no spreading loss, ranges sorted (NaN: not found).
    """
    zs = np.asarray(zs, float)
    return (
        sweep_paths(
            points,
            np.column_stack([zs, np.zeros(zs.size)]),
            sweep,
            channels=[(i, i) for i in range(zs.size)],
            snr_db=snr_db,
            frames=frames,
            order=order,
            estimator="matrix_pencil",
            spreading="none",
            amplitudes=amplitudes,
            rng=rng,
        )
        / 2.0
    )
