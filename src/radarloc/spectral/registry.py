"""The spectral estimators by name, and :func:`estimate`, which runs one of them."""

from __future__ import annotations

from collections.abc import Callable

from ..errors import ValidationError
from ..results import SpectralResult
from .esprit import esprit
from .fft import fft_peaks
from .matrix_pencil import matrix_pencil
from .prony import prony
from .relax import relax

__all__ = ["ESTIMATORS", "estimate"]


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
