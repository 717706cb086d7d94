"""Simulation helpers shared by the paper reproductions."""

from __future__ import annotations

import numpy as np

from ..constants import C
from ..simulation import Scatterers, Scene, Sensor, sweep_sparameters
from ..spectral import sweep_delays
from ..waveform import SteppedFrequency

__all__ = ["sweep_paths"]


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
