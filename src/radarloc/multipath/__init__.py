"""Target height from ground multipath with one FMCW radar (Laribi 2017), exact and faithful.

- Geometry: :func:`echo_ranges`, :func:`exact_height` (``(ACB^2 - AB^2) / 4 h_s``),
  :func:`paper_height` (Laribi 2017 eq 6), :func:`ground_distance`, :func:`calibrate_sensor_height`.
- Laribi 2017's pipeline, one step per function, chained by :func:`paper_height_finder`.
- radarloc's finder, :func:`height_finder` = :func:`detect_targets` +
  :func:`fit_multipath` (joint three-echo fit, exact heights with uncertainties).
- :func:`traversability`: drive over, drive under, or obstacle.

References
----------
.. [Laribi2017] A. Laribi, M. Hahn, J. Dickmann, C. Waldschmidt, "A novel target-height
   estimation approach using radar-wave multipath propagation for automotive
   applications," Adv. Radio Sci. 15, 2017.
"""

from .finder import (
    integrate_frames,
    paper_height_finder,
    pick_direct_and_indirect,
    range_spectrum,
    select_subbands,
    subband_signal,
    suppress_near_range,
)
from .fit import detect_targets, fit_multipath, height_finder
from .geometry import (
    ECHO_SCALE,
    calibrate_sensor_height,
    echo_ranges,
    exact_height,
    ground_distance,
    height_gradient,
    indirect_length,
    paper_height,
)
from .traversability import LABELS, Traversability, traversability

__all__ = [
    "ECHO_SCALE",
    "echo_ranges",
    "exact_height",
    "paper_height",
    "ground_distance",
    "height_gradient",
    "indirect_length",
    "calibrate_sensor_height",
    "integrate_frames",
    "range_spectrum",
    "suppress_near_range",
    "select_subbands",
    "subband_signal",
    "pick_direct_and_indirect",
    "paper_height_finder",
    "detect_targets",
    "fit_multipath",
    "height_finder",
    "traversability",
    "Traversability",
    "LABELS",
]
