"""Range and delay estimation: FFT peaks and super-resolution estimators, CFAR, model order.

Every estimator takes samples with frames on the leading axes and samples on the last,
``estimator(x, order, *, ..., fs=1.0) -> SpectralResult``, and is registered in
:data:`ESTIMATORS` under a lower-case name; :func:`estimate` dispatches by name.

=================  ==========================================================
``"fft"``          windowed, zero-padded periodogram peaks, 3-point interpolation
``"relax"``        RELAX cyclic least squares (Laribi 2017 Sect 3.1, Li & Stoica 1996)
``"matrix_pencil"`` SVD-truncated matrix pencil (Hua & Sarkar 1990)
``"esprit"``       LS-ESPRIT, forward-backward smoothing (Roy & Kailath 1989)
``"prony"``        modified (TLS, min-norm) Prony (Carriere & Moses 1992, Rabe 2009)
=================  ==========================================================

References
----------
.. [Shishanov2019] A. Shishanov, D. Bystrov, E. Hoare, A. Stove, M. Gashinova,
   M. Cherniakov, N. Tran, P. Clarke, "Height-finding for automotive THz radars,"
   IEEE Trans. Intell. Transp. Syst. 20(3), 2019. doi:10.1109/TITS.2018.2845542
.. [Laribi2017] A. Laribi, M. Hahn, J. Dickmann, C. Waldschmidt, "A novel target-height
   estimation approach using radar-wave multipath propagation for automotive
   applications," Adv. Radio Sci. 15, 2017.
.. [Rabe2009] H. Rabe, E. Denicke, G. Armbrecht, T. Musch, I. Rolfes, "Considerations on
   radar localization in multi-target environments," Adv. Radio Sci. 7, 2009.
"""

from __future__ import annotations

from .cfar2d import cfar_2d, peaks_2d
from .echoes import ECHO_FLAGS, EchoList, sweep_echoes
from .esprit import esprit
from .fft import fft_peaks
from .matrix_pencil import matrix_pencil
from .order import CRITERIA, estimate_order
from .peaks import (
    CFARResult,
    adaptive_threshold,
    cfar,
    cfar_factor,
    find_peaks,
    parabolic_interpolation,
    range_profile,
    window,
)
from .prony import prony
from .ranging import RangeResult, beat_ranges, sweep_delays
from .registry import ESTIMATORS, estimate
from .relax import relax

__all__ = [
    "ESTIMATORS",
    "estimate",
    "fft_peaks",
    "relax",
    "matrix_pencil",
    "esprit",
    "prony",
    "estimate_order",
    "CRITERIA",
    "range_profile",
    "window",
    "find_peaks",
    "parabolic_interpolation",
    "cfar",
    "cfar_factor",
    "cfar_2d",
    "peaks_2d",
    "CFARResult",
    "adaptive_threshold",
    "beat_ranges",
    "sweep_delays",
    "RangeResult",
    "sweep_echoes",
    "EchoList",
    "ECHO_FLAGS",
]
