"""One FMCW radar's frame into objects: heights' directions, velocities, movers, images.

The pipeline's FMCW stage (:meth:`radarloc.pipeline.Pipeline.run`) finds heights from one
level channel's chirp average (:mod:`radarloc.multipath`); this package adds what the
radar's other channels and chirps measure. By role:

- :mod:`.frame`: :class:`RadarFrame`, one radar's channels in one frame (its detections,
  lost chirps, chirp taper), and the rules about the frame (the leakage cells, what the
  radar sees);
- :mod:`.directions`: each object's direction from the virtual row, the plan view;
- :mod:`.movers`: radial velocities, which echo is whose (images below the ground),
  movers, phantoms of one channel's noise;
- :mod:`.beams`: heights again from the level channels summed towards each object;
- :mod:`.stage`: the steps in their order for one radar (:func:`radar_objects`).

A change to how heights are found on a radar's frame is made in :mod:`.stage` or
:mod:`.beams`, reading :mod:`.frame` and :mod:`radarloc.multipath`.
"""

from .beams import beam_average, beamformed_height, static_heights
from .directions import azimuths, direction_objects, elevations, plan
from .frame import LEAKAGE_CELLS, RadarFrame, chirp_weights, detections, in_view
from .movers import mover_height, moving, phantoms, same_object
from .stage import fuse_elevation, radar_objects

__all__ = ["RadarFrame", "LEAKAGE_CELLS", "detections", "in_view", "chirp_weights",
           "azimuths", "elevations", "plan", "direction_objects", "same_object", "moving",
           "mover_height", "phantoms", "beam_average", "beamformed_height", "static_heights",
           "radar_objects", "fuse_elevation"]
