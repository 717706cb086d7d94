"""Model-order selection: how many exponentials are in the data (MDL and AIC).

Information criteria on least-squares fits of ``k = 0, 1, ..., max_order`` components
(matrix-pencil poles from one SVD, least-squares amplitudes), with the penalty of Djuric
for sinusoids in white Gaussian noise.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from .._signal import unit_peak
from ..errors import ValidationError
from ._common import (
    CRITERIA,
    as_samples,
    check_order,
    fit_amplitudes,
    hankel,
    order_names,
    principal_right,
)

__all__ = ["estimate_order", "order_criterion", "CRITERIA", "order_names"]

#: Names accepted by :func:`estimate_order` (and by ``order=`` of the estimators).


def order_criterion(
    x: object,
    *,
    criterion: Literal["mdl", "aic"] = "mdl",
    max_order: int | None = None,
) -> np.ndarray:
    """Values of the criterion for ``k = 0 .. max_order`` components, shape (..., max_order + 1).

    See :func:`estimate_order` for the parameters and the formulas.
    """
    if criterion not in CRITERIA:
        raise ValidationError(f"criterion={criterion!r} must be one of {CRITERIA}")
    xs = as_samples(x, min_samples=4)
    real = xs.dtype.kind == "f"
    per = 2 if real else 1
    n = xs.shape[-1]
    lp = n // 3
    cap = max((lp - 1) // per, 0)
    if max_order is None:
        kmax = min(cap, 16)
    else:
        if isinstance(max_order, bool) or not isinstance(max_order, (int, np.integer)):
            raise ValidationError(f"max_order={max_order!r} must be an integer")
        kmax = int(max_order)
        if not 0 <= kmax <= cap:
            raise ValidationError(f"max_order={kmax} must be between 0 and {cap} for {n} samples")
    batch = xs.shape[:-1]
    flat = xs.reshape(-1, n)
    b = flat.shape[0]
    # fitted at a peak magnitude of 1; the scale's constant is added back to the
    # log-likelihood below
    flat, scale = unit_peak(flat)
    y = hankel(flat.astype(np.complex128), n - lp)
    # the top per * kmax right singular vectors (truncated SVD for long signals): the
    # subspaces of every order k are nested in them
    wall = principal_right(y, per * kmax, what="the model-order estimate") if kmax else None
    energy = np.einsum("bn,bn->b", flat.conj(), flat).real
    cost = np.empty((b, kmax + 1))
    cost[:, 0] = energy
    for k in range(1, kmax + 1):
        p = per * k
        w = wall[:, :, :p]
        z = np.linalg.eigvals(np.linalg.pinv(w[:, :-1, :]) @ w[:, 1:, :])
        v = np.isfinite(z)
        _, cost[:, k] = fit_amplitudes(flat, np.where(v, z, 0.0), v)
    sigma2 = np.maximum(cost / n, np.finfo(float).tiny * np.maximum(energy, 1.0)[:, None] + 1e-300)
    # -2 log-likelihood: 2 N ln sigma^2 (complex) or N ln sigma^2 (real), up to a constant
    nll = (n if real else 2 * n) * (np.log(sigma2) + 2.0 * np.log(scale)[:, None])
    k = np.arange(kmax + 1)
    if criterion == "mdl":
        pen = 5.0 * k * np.log(n)  # 2 x (1/2 ln N per amplitude/phase, 3/2 ln N per frequency)
    else:
        pen = 6.0 * k  # 2 x 3 real parameters per component
    return (nll + pen).reshape(*batch, kmax + 1)


def estimate_order(
    x: object,
    *,
    criterion: Literal["mdl", "aic"] = "mdl",
    max_order: int | None = None,
) -> np.ndarray:
    """Estimate the number of exponentials (or real sinusoids) in each frame.

    Parameters
    ----------
    x : array_like, shape (..., N)
        Samples; real input counts real sinusoids (a conjugate pair each).
    criterion : {'mdl', 'aic'}
        Minimum description length (consistent; the default) or Akaike's criterion (more
        components at high SNR).
    max_order : int, optional
        Largest order considered; default ``min(16, N // 3 - 1)`` (halved for real data).

    Returns
    -------
    ndarray of int, shape (...)
        The order minimising the criterion.

    Notes
    -----
    With ``sigma_k^2`` the mean squared residual of a least-squares fit of ``k`` components
    (matrix-pencil poles, pencil ``N // 3``; least-squares amplitudes) and ``N`` samples of
    complex data,

    .. math::

        \\mathrm{MDL}(k) = 2 N \\ln \\sigma_k^2 + 5 k \\ln N, \\qquad
        \\mathrm{AIC}(k) = 2 N \\ln \\sigma_k^2 + 6 k

    (``N ln sigma^2`` for real data). The MDL penalty charges ``(1/2) ln N`` per amplitude
    and phase and ``(3/2) ln N`` per frequency, as Djuric derived for sinusoids (their
    frequencies are determined to ``N^{-3/2}``). Eigenvalue-based criteria (Wax & Kailath)
    on a smoothed covariance overestimate the order of single-snapshot data (15-30 % of
    frames at 20 dB with N = 64): too few smoothed snapshots for the noise eigenvalues to be
    equal.

    References
    ----------
    P. M. Djuric, "A model selection rule for sinusoids in white Gaussian noise", IEEE Trans.
    SP 44(7), 1996, doi:10.1109/78.510633.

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
    vals = order_criterion(x, criterion=criterion, max_order=max_order)
    return np.argmin(vals, axis=-1).astype(np.int64)


def resolve_orders(
    flat: np.ndarray, order: object, *, cap: int, method: str
) -> tuple[np.ndarray, int]:
    """Per-frame model orders from ``order`` (an int or a criterion name), and their max.

    Orders count real sinusoids for real data and exponentials otherwise.
    """
    n = flat.shape[-1]
    if isinstance(order, str):
        if order not in CRITERIA:
            raise ValidationError(
                f"order={order!r} must be a positive integer or one of {order_names(method)}"
            )
        orders = np.minimum(estimate_order(flat, criterion=order).reshape(-1), cap)  # type: ignore[arg-type]
        return orders, max(int(orders.max(initial=0)), 1)
    k = check_order(order, n_samples=n, max_order=cap, method=method)
    return np.full(flat.shape[0], k), k
