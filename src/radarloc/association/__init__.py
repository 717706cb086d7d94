"""Many targets: association of multi-channel detections and ghost rejection.

- :func:`phantom_rejection`: 000 Sect V (eqs 25-27), 'two circles' vs 'circle and hyperbola'.
- :func:`triangle_search`: 002 Fig 6, circles + ellipse, triangles, plausibility, marking.
- :func:`associate`: radarloc's gated, likelihood-scored global assignment, any channels.
- Theory (002 Sect 2): :func:`ghost_free_spacing` (eq 3), :func:`axis_ghost_condition`
  (eq 1), :func:`ghost_upper_bound` (eq 4).
- Metrics: :func:`detection_score` (precision, recall, F1), :func:`ospa`.
"""

from .global_ import associate
from .metrics import DetectionScore, detection_score, ospa
from .phantom import phantom_rejection
from .result import LABELS, AssociationResult
from .theory import axis_ghost_condition, ghost_free_spacing, ghost_upper_bound, is_ghost_free
from .triangles import triangle_search, two_antenna_model

__all__ = [
    "associate",
    "phantom_rejection",
    "triangle_search",
    "two_antenna_model",
    "AssociationResult",
    "LABELS",
    "ghost_free_spacing",
    "is_ghost_free",
    "axis_ghost_condition",
    "ghost_upper_bound",
    "detection_score",
    "DetectionScore",
    "ospa",
]
