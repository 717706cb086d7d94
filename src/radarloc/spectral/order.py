"""Model-order selection: how many exponentials are in the data (MDL and AIC).

Information-theoretic criteria of Wax & Kailath applied to the eigenvalues of the
forward-backward smoothed covariance matrix of the samples.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from ..errors import ValidationError
from ._common import as_samples, hankel

__all__ = ["estimate_order", "CRITERIA"]

#: Names accepted by :func:`estimate_order` (and by ``order=`` of the estimators).
CRITERIA: tuple[str, ...] = ("mdl", "aic")


def _criterion_values(
    lam: np.ndarray, snapshots: int, criterion: str, max_order: int
) -> np.ndarray:
    """MDL/AIC for k = 0 .. max_order, shape (B, max_order + 1); ``lam`` descending (B, p)."""
    p = lam.shape[-1]
    lam = np.maximum(lam, np.finfo(float).tiny)
    out = np.empty((lam.shape[0], max_order + 1))
    for k in range(max_order + 1):
        tail = lam[:, k:]
        m = p - k
        log_geo = np.log(tail).mean(axis=-1)
        log_ari = np.log(tail.mean(axis=-1))
        fit = -snapshots * m * (log_geo - log_ari)  # >= 0, the log-likelihood term
        free = k * (2 * p - k)
        if criterion == "mdl":
            out[:, k] = fit + 0.5 * free * np.log(snapshots)
        else:
            out[:, k] = 2.0 * fit + 2.0 * free
    return out


def estimate_order(
    x: object,
    *,
    criterion: Literal["mdl", "aic"] = "mdl",
    max_order: int | None = None,
    rows: int | None = None,
) -> np.ndarray:
    """Estimate the number of exponentials (or real sinusoids) in each frame.

    Parameters
    ----------
    x : array_like, shape (..., N)
        Samples; real input counts real sinusoids (a conjugate pair each).
    criterion : {'mdl', 'aic'}
        Minimum description length (consistent; the default) or Akaike's criterion (tends to
        overestimate at high SNR).
    max_order : int, optional
        Largest order considered; default ``rows - 2``.
    rows : int, optional
        Size ``M`` of the smoothing window (the covariance is ``M x M``); default ``N // 2``.

    Returns
    -------
    ndarray of int, shape (...)
        The order minimising the criterion.

    Notes
    -----
    With ``lambda_1 >= ... >= lambda_M`` the eigenvalues of the smoothed covariance from
    ``L = 2 (N - M + 1)`` forward-backward snapshots,

    .. math::

        \\mathrm{MDL}(k) = -L (M-k) \\log\\frac{g_k}{a_k} + \\tfrac12 k (2M-k) \\log L,
        \\qquad
        \\mathrm{AIC}(k) = -2 L (M-k) \\log\\frac{g_k}{a_k} + 2 k (2M-k),

    where ``g_k`` and ``a_k`` are the geometric and arithmetic means of the ``M - k``
    smallest eigenvalues. The smoothed snapshots are not independent, so the criteria are
    heuristics here; they are reliable for components that are resolved (apart by more than
    about ``1 / M`` cycles/sample) and well above the noise.

    References
    ----------
    M. Wax and T. Kailath, "Detection of signals by information theoretic criteria",
    IEEE Trans. ASSP 33(2), 1985, doi:10.1109/TASSP.1985.1164557.

    Examples
    --------
    >>> import numpy as np
    >>> from radarloc.spectral import estimate_order
    >>> rng = np.random.default_rng(0)
    >>> n = np.arange(128)
    >>> x = np.exp(2j * np.pi * 0.1 * n) + np.exp(2j * np.pi * 0.3 * n)
    >>> x = x + 0.05 * (rng.standard_normal(128) + 1j * rng.standard_normal(128))
    >>> int(estimate_order(x))
    2
    """
    if criterion not in CRITERIA:
        raise ValidationError(f"criterion={criterion!r} must be one of {CRITERIA}")
    xs = as_samples(x, min_samples=4)
    real = xs.dtype.kind == "f"
    n = xs.shape[-1]
    m = n // 2 if rows is None else int(rows)
    if not 2 <= m <= n - 1:
        raise ValidationError(f"rows={rows!r} must be between 2 and N - 1 = {n - 1}")
    kmax = m - 2 if max_order is None else int(max_order) * (2 if real else 1)
    if not 0 <= kmax <= m - 1:
        raise ValidationError(
            f"max_order={max_order!r} must be between 0 and {(m - 1) // (2 if real else 1)} "
            f"with rows={m}"
        )
    batch = xs.shape[:-1]
    flat = xs.reshape(-1, n).astype(np.complex128)
    h = hankel(flat, m)  # (B, M, L)
    hfb = np.concatenate([h, np.flip(h, axis=-2).conj()], axis=-1)
    s = np.linalg.svd(hfb, compute_uv=False)
    lam = s**2 / hfb.shape[-1]
    vals = _criterion_values(lam, hfb.shape[-1], criterion, kmax)
    k = np.argmin(vals, axis=-1)
    if real:
        k = (k + 1) // 2
    return k.reshape(batch).astype(np.int64)
