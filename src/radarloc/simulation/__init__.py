"""Simulation: scenes (sensors, scatterers, ground) and the signals they produce.

``Scene`` holds :class:`Sensor` objects (position, role, :class:`AntennaPattern`),
:class:`Scatterers` (points, or the distributed :func:`pedestrian`, :func:`curb` and
:func:`beam`) and an optional :class:`GroundPlane`. :func:`echo_paths` lists every echo
(direct and the three ground-multipath paths of Laribi 2017) with its length and amplitude;
:func:`fmcw_beat` and :func:`sweep_sparameters` synthesise FMCW beat samples and
stepped-frequency S-parameters with white noise at a stated SNR and an explicit ``rng``.

References
----------
.. [Laribi2017] A. Laribi, M. Hahn, J. Dickmann, C. Waldschmidt, "A novel target-height
   estimation approach using radar-wave multipath propagation for automotive
   applications," Adv. Radio Sci. 15, 2017.
.. [Rabe2009] H. Rabe, E. Denicke, G. Armbrecht, T. Musch, I. Rolfes, "Considerations on
   radar localization in multi-target environments," Adv. Radio Sci. 7, 2009.
"""

from .paths import PATH_KINDS, Echoes, echo_paths
from .scene import (
    MANNEQUIN_HEIGHTS_000,
    AntennaPattern,
    GroundPlane,
    Scatterers,
    Scene,
    Sensor,
    beam,
    curb,
    pedestrian,
)
from .synthesis import check_samples_size, fmcw_beat, noise_variance, sweep_sparameters

__all__ = [
    "AntennaPattern",
    "Sensor",
    "Scatterers",
    "GroundPlane",
    "Scene",
    "pedestrian",
    "curb",
    "beam",
    "MANNEQUIN_HEIGHTS_000",
    "Echoes",
    "PATH_KINDS",
    "echo_paths",
    "fmcw_beat",
    "sweep_sparameters",
    "noise_variance",
    "check_samples_size",
]
