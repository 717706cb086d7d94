"""Target height from ground multipath with one FMCW radar (Laribi 2017), exact and faithful.

- The two-ray geometry (:mod:`.two_ray`): :func:`echo_ranges`, :func:`exact_height`
  (``(ACB^2 - AB^2) / 4 h_s``), :func:`paper_height` (Laribi 2017 eq 6),
  :func:`ground_distance`, :func:`calibrate_sensor_height`.
- Laribi 2017's pipeline (:mod:`.laribi`), one step per function, chained by
  :func:`paper_height_finder`.
- radarloc's finder (:mod:`.fit`, its parts in ``_problem``, ``_search``, ``_uncertainty``),
  :func:`height_finder` = :func:`detect_targets` (:mod:`.detect`) + :func:`fit_multipath`
  (joint three-echo fit by variable projection, :mod:`.model`; exact heights with
  uncertainties).
- :func:`traversability`: drive over, drive under, or obstacle.

References
----------
.. [Laribi2017] A. Laribi, M. Hahn, J. Dickmann, C. Waldschmidt, "A novel target-height
   estimation approach using radar-wave multipath propagation for automotive
   applications," Adv. Radio Sci. 15, 2017.
"""

from .fit import detect_targets, fit_multipath, height_finder
from .laribi import (
    integrate_frames,
    paper_height_finder,
    pick_direct_and_indirect,
    range_spectrum,
    select_subbands,
    subband_signal,
    suppress_near_range,
)
from .traversability import LABELS, Traversability, traversability
from .two_ray import (
    ECHO_SCALE,
    calibrate_sensor_height,
    echo_ranges,
    exact_height,
    ground_distance,
    height_gradient,
    indirect_length,
    paper_height,
)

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
