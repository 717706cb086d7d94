"""First-order error propagation from range errors to position errors (Shishanov 2019 Sect IV)."""

from __future__ import annotations

import numpy as np

from .._validation import as_float, as_positions, quiet_fp
from ..errors import ValidationError
from ..geometry.measurement import MeasurementModel
from ..geometry.methods import get_method

__all__ = [
    "propagate",
    "paper_sensors",
    "method_jacobian",
    "measurement_covariance",
    "method_covariance",
    "multilateration_covariance",
    "position_rmse",
    "rmse_vs_baseline",
    "rmse_vs_cross_range",
]


@quiet_fp
def propagate(jacobian: object, covariance: object) -> np.ndarray:
    """``J C J^T``: first-order covariance of ``f(xi)`` from that of ``xi``.

    Parameters
    ----------
    jacobian : array_like, shape (..., P, Q)
        ``d f / d xi``.
    covariance : array_like, shape (..., Q, Q)
        Covariance of ``xi``.
    """
    J = as_float("jacobian", jacobian, allow_nan=True)
    C = as_float("covariance", covariance, allow_nan=True)
    if J.ndim < 2 or C.ndim < 2 or C.shape[-1] != C.shape[-2] or J.shape[-1] != C.shape[-1]:
        raise ValidationError(
            f"jacobian (..., P, Q) and covariance (..., Q, Q) do not match: {J.shape}, {C.shape}"
        )
    return J @ C @ np.swapaxes(J, -1, -2)


def paper_sensors(method: str, spacing: float) -> tuple[float, ...]:
    """Sensor positions of Shishanov 2019's frames for a given spacing ``d`` (metres).

    Three positions at ``-d, 0, +d``: the three-sensor methods use ``(0, -d, d)`` (central
    first); 'two circles' uses the two side positions ``(-d, d)`` as in Shishanov 2019 Sect V.
    """
    d = float(spacing)
    if not d > 0:
        raise ValidationError(f"spacing={spacing!r} must be > 0 m")
    return (-d, d) if get_method(method).n_sensors == 2 else (0.0, -d, d)


@quiet_fp
def method_jacobian(method: str, points: object, *, sensors: object) -> np.ndarray:
    """Exact first-order Jacobian ``d(x, y) / d(xi1, xi2)`` of a closed-form method.

    Parameters
    ----------
    method : str
        Registry name of the method.
    points : array_like, shape (..., 2)
        True target positions in the baseline frame, metres (``y > 0``).
    sensors : sequence of float
        Sensor positions along the baseline, as for the method.

    Returns
    -------
    ndarray, shape (..., 2, 2)
        Row ``i`` is the gradient of coordinate ``i``; column ``k`` is measurement ``k``.

    Notes
    -----
    Each method solves ``xi = f(P)`` for two measurement functions (ranges, a range
    difference or sum). By the implicit function theorem the solution's Jacobian is the
    inverse of ``G = df/dP``, whose rows are sums of unit vectors from the sensors to the
    target. For 'two circles' this reproduces the errata-corrected Shishanov 2019 eq 18
    (``dx/dR1 = R1/d``, ``dy/dR2 = R2 x / (d y)``, ...), and it is the same expression for
    all four methods, so eqs 19-21 need not be copied (eq 18's spurious square is
    avoided by construction). Singular on the baseline (``y = 0``), where it is NaN.
    """
    m = get_method(method)
    p = as_positions("points", points, dims=(2,))
    G = m.model(sensors).jacobian(p)
    det = np.linalg.det(G)
    ok = np.abs(det) > 1e-15
    inv = np.linalg.inv(np.where(ok[..., None, None], G, np.eye(2)))
    return np.where(ok[..., None, None], inv, np.nan)


@quiet_fp
def measurement_covariance(method: str, sigma_range: object, *, correlated: bool = True):
    """Covariance (2, 2) of a method's two measured quantities from range noise.

    The ranges to the sensors are independent with standard deviation ``sigma_range``
    (scalar, or one per sensor). The method measures ``xi = A R`` (see
    `TrilaterationMethod.range_map`), so ``C_xi = A diag(sigma^2) A^T``. A sum or
    difference of two ranges has ``sqrt(2) sigma_R`` (Shishanov 2019 Sect IV); 'two hyperbolas'
    shares
    ``R0`` between its two differences, which correlates them (off-diagonal
    ``sigma_R^2``). ``correlated=False`` drops that term, as Shishanov 2019 does in eq 17.
    """
    m = get_method(method)
    s = as_float("sigma_range", sigma_range, positive=True)
    s = np.broadcast_to(s, (m.n_sensors,)) if s.ndim == 0 else s
    if s.shape != (m.n_sensors,):
        raise ValidationError(
            f"sigma_range must be a scalar or {m.n_sensors} values, got {s.shape}"
        )
    A = m.range_map
    C = A @ np.diag(s * s) @ A.T
    return C if correlated else np.diag(np.diag(C))


def method_covariance(
    method: str, points: object, *, sensors: object, sigma_range: object, correlated: bool = True
) -> np.ndarray:
    """First-order position covariance (..., 2, 2) of a closed-form method, m^2."""
    J = method_jacobian(method, points, sensors=sensors)
    return propagate(J, measurement_covariance(method, sigma_range, correlated=correlated))


def multilateration_covariance(
    model: MeasurementModel, points: object, *, sigma: object = None, covariance: object = None
) -> np.ndarray:
    """Cramer-Rao bound ``(J^T W J)^-1`` (..., D, D) of `multilaterate` at ``points``.

    Parameters
    ----------
    model : MeasurementModel
        The measurements.
    points : array_like, shape (..., D)
        True positions, metres.
    sigma : array_like, shape (M,) or scalar, optional
        Independent measurement standard deviations, metres.
    covariance : array_like, shape (M, M), optional
        Full measurement covariance, m^2.
    """
    J = model.jacobian(as_positions("points", points, dims=(model.dim,)))
    if covariance is not None:
        W = np.linalg.inv(as_float("covariance", covariance))
    else:
        s = np.ones(model.size) if sigma is None else as_float("sigma", sigma, positive=True)
        W = np.diag(np.broadcast_to(s, (model.size,)) ** -2.0)
    F = np.swapaxes(J, -1, -2) @ W @ J
    return np.linalg.inv(F)


def position_rmse(covariance: object) -> np.ndarray:
    """``sigma_Sigma = sqrt(sigma_x^2 + sigma_y^2)`` of covariances (..., D, D) (Shishanov Fig 6).

    An undefined (NaN) covariance, from a singular geometry, gives ``inf``.
    """
    C = as_float("covariance", covariance, allow_nan=True)
    out = np.sqrt(np.trace(C, axis1=-2, axis2=-1))
    return np.where(np.isnan(out), np.inf, out)


def rmse_vs_baseline(
    method: str,
    spacings: object,
    *,
    target_range: float = 5.0,
    cross_range: float = 0.0,
    sigma_range: float,
    correlated: bool = True,
) -> np.ndarray:
    """Position RMSE versus sensor spacing, Shishanov 2019 Fig 6 (theory).

    Parameters
    ----------
    method : str
        Registry name.
    spacings : array_like
        Spacing ``d`` between adjacent sensor positions, metres (frames of `paper_sensors`).
    target_range : float
        Distance of the target from the baseline, metres (Shishanov 2019 Fig 6: 5 m).
    cross_range : float
        Target abscissa along the baseline, metres.
    sigma_range : float
        One-way range standard deviation, metres (e.g. from `range_std`).

    Returns
    -------
    ndarray
        ``sqrt(sigma_x^2 + sigma_y^2)`` in metres, one per spacing. 'circle and ellipse'
        with the target on the perpendicular through the central sensor is ``inf``: there
        the circle and the ellipse are tangent (both centred on the central sensor), the
        extreme case of the shallow intersection angle Shishanov 2019 Sect IV blames for this
        method's
        large errors; use a small ``cross_range`` to see finite values.
    """
    d = as_float("spacings", spacings, positive=True)
    out = np.empty(d.shape)
    for idx, di in np.ndenumerate(d):
        cov = method_covariance(
            method,
            [cross_range, target_range],
            sensors=paper_sensors(method, di),
            sigma_range=sigma_range,
            correlated=correlated,
        )
        out[idx] = position_rmse(cov)
    return out


def rmse_vs_cross_range(
    method: str,
    cross_ranges: object,
    *,
    target_range: float = 5.0,
    spacing: float = 0.2,
    sigma_range: float,
    correlated: bool = True,
) -> np.ndarray:
    """Per-coordinate RMSE versus the target's abscissa, Shishanov 2019 Fig 11 (theory).

    Returns
    -------
    ndarray, shape (n, 2)
        ``(sigma_x, sigma_y)`` in metres for each cross-range position.
    """
    x = as_float("cross_ranges", cross_ranges)
    pts = np.stack([x, np.full_like(x, float(target_range))], axis=-1)
    cov = method_covariance(
        method,
        pts,
        sensors=paper_sensors(method, spacing),
        sigma_range=sigma_range,
        correlated=correlated,
    )
    return np.sqrt(np.diagonal(cov, axis1=-2, axis2=-1))
