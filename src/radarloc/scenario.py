"""The built-in scene of ``radarloc run``: what a parking pilot sees, with known truth.

- Three 300 GHz transceivers stacked vertically on the bumper (Shishanov 2019's layout: 0.45, 0.63,
  0.81 m), a 2-18 GHz stepped-frequency sweep, looking at a pedestrian (three reflection
  points) and a pole.
- A 77 GHz FMCW radar at 0.56 m (Laribi 2017) over asphalt, looking at a curb edge and a ceiling
  beam (heights from ground multipath).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .data import FMCWData, SweepData
from .simulation import GroundPlane, Scatterers, Scene, Sensor, fmcw_beat, sweep_sparameters
from .waveform import FMCW, SteppedFrequency

__all__ = ["BuiltinScene", "builtin_scene", "builtin_pipelines"]


@dataclass(frozen=True, eq=False)
class BuiltinScene:
    """Simulated data of the built-in scene and its truth."""

    sweep_data: SweepData
    fmcw_data: FMCWData
    truth: dict


def builtin_scene(*, rng: object = 0) -> BuiltinScene:
    """Simulate one frame of the built-in scene (see the module docstring)."""
    gen = np.random.default_rng(rng)
    stack = [Sensor((0.0, 0.0, h)) for h in (0.45, 0.63, 0.81)]
    ped = np.array([[0.0, 5.0, 0.95], [0.0, 5.05, 1.30], [0.0, 5.0, 1.60]])
    pole = np.array([[0.0, 7.5, 1.10]])
    pts = Scatterers(
        np.vstack([ped, pole]),
        np.ones(4),
        ("pedestrian:knee", "pedestrian:chest", "pedestrian:head", "pole"),
    )
    sweep = SteppedFrequency(start=2e9, stop=18e9, points=1601)  # Shishanov 2019: 16 GHz bandwidth
    sweep_data = sweep_sparameters(
        Scene(stack, pts), sweep, snr_db=40.0, pairs=[(0, 0), (1, 1), (2, 2)], rng=gen
    )
    radar = Sensor((0.0, 0.0, 0.56))
    targets = Scatterers.point((0.0, 3.0, 0.15), rcs=1.0, label="curb") + Scatterers.point(
        (0.0, 6.0, 2.4), rcs=10.0, label="ceiling beam"
    )
    w = FMCW(
        carrier=77e9,
        bandwidth=3e9,
        chirp_duration=64e-6,
        samples_per_chirp=256,
        sample_rate=4e6,
        chirps_per_frame=16,
    )
    fmcw_data = fmcw_beat(
        Scene([radar], targets, ground=GroundPlane(permittivity=4 - 0.3j)), w, snr_db=25.0, rng=gen
    )
    truth = {
        "stack": {"labels": pts.labels, "positions": pts.positions},
        "radar": {"labels": targets.labels, "positions": targets.positions},
    }
    return BuiltinScene(sweep_data=sweep_data, fmcw_data=fmcw_data, truth=truth)


def builtin_pipelines():
    """The two pipelines `radarloc run` applies to the built-in scene: ``(stack, radar)``.

    The stack's sweeps go through RELAX with the CFAR stopping rule (components are added
    while the residual's periodogram holds a detection at 1e-6 false alarms a cell) and
    1 mm path sigma; the 77 GHz radar through the exact multipath height finder; both label
    traversability for 0.18 m ground clearance and a 2.1 m high vehicle. (Matrix pencil with
    the MDL order finds the same objects to 0.2 mm, far more slowly.)
    """
    from .pipeline import Pipeline

    stack = Pipeline(
        estimator="relax",
        order="cfar",
        sigma=0.001,
        ground_clearance=0.18,
        vehicle_height=2.1,
    )
    radar = Pipeline(ground_clearance=0.18, vehicle_height=2.1)
    return stack, radar
