"""Many targets: association of multi-channel detections and ghost rejection.

- :func:`phantom_rejection`: Shishanov 2019 Sect V (eqs 25-27), 'two circles' vs 'circle and
hyperbola'.
- :func:`triangle_search`: Rabe 2009 Fig 6, circles + ellipse, triangles, plausibility, marking.
- :func:`associate`: radarloc's gated, likelihood-scored global assignment, any channels.
- Theory (Rabe 2009 Sect 2): :func:`ghost_free_spacing` (eq 3), :func:`axis_ghost_condition`
  (eq 1), :func:`ghost_upper_bound` (eq 4).
- Metrics: :func:`detection_score` (precision, recall, F1), :func:`ospa`.

References
----------
.. [Shishanov2019] A. Shishanov, D. Bystrov, E. Hoare, A. Stove, M. Gashinova,
   M. Cherniakov, N. Tran, P. Clarke, "Height-finding for automotive THz radars,"
   IEEE Trans. Intell. Transp. Syst. 20(3), 2019. doi:10.1109/TITS.2018.2845542
.. [Rabe2009] H. Rabe, E. Denicke, G. Armbrecht, T. Musch, I. Rolfes, "Considerations on
   radar localization in multi-target environments," Adv. Radio Sci. 7, 2009.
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
