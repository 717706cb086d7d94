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

from collections.abc import Callable

from ..errors import ValidationError
from ..results import SpectralResult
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

#: Registry of spectral estimators, keyed by lower-case name.
ESTIMATORS: dict[str, Callable[..., SpectralResult]] = {
    "fft": fft_peaks,
    "relax": relax,
    "matrix_pencil": matrix_pencil,
    "esprit": esprit,
    "prony": prony,
}


def estimate(
    x: object, method: str = "relax", order: object = 1, **options: object
) -> SpectralResult:
    """Run the estimator registered as ``method`` on ``x``.

    Parameters
    ----------
    x : array_like, shape (..., N)
        Samples.
    method : str
        A key of :data:`ESTIMATORS`.
    order : int or str
        Number of components or an order criterion (see the estimator).
    **options
        Keyword options of that estimator.

    Returns
    -------
    SpectralResult

    Examples
    --------
    >>> import numpy as np
    >>> from radarloc.spectral import estimate
    >>> x = np.exp(2j * np.pi * 0.25 * np.arange(32))
    >>> [round(float(estimate(x, m).frequencies[0]), 6) for m in ("fft", "relax", "esprit")]
    [0.25, 0.25, 0.25]
    """
    try:
        fn = ESTIMATORS[method]
    except (KeyError, TypeError):
        raise ValidationError(
            f"method={method!r} is not a spectral estimator; choose one of {sorted(ESTIMATORS)}"
        ) from None
    return fn(x, order, **options)
