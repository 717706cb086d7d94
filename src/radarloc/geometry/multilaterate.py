"""Weighted least-squares multilateration over any mix of path-length measurements."""

from __future__ import annotations

import math
import warnings

import numpy as np

from .._validation import as_float, as_int, check_positive, frozen
from ..errors import ConvergenceWarning, ValidationError
from ..limits import check_bytes, chunk_hint
from ..results import MultilaterationResult
from ._multilaterate_kernel import lm_positions
from .intersect import intersect
from .measurement import MeasurementModel

__all__ = ["multilaterate"]


def _whitener(cov: np.ndarray) -> np.ndarray:
    """Inverse Cholesky factor ``L^-1`` with ``L L^T = cov`` (..., M, M)."""
    try:
        chol = np.linalg.cholesky(cov)
    except np.linalg.LinAlgError as exc:
        raise ValidationError("covariance must be symmetric positive definite") from exc
    eye = np.broadcast_to(np.eye(cov.shape[-1]), cov.shape)
    return np.linalg.solve(chol, eye)


def _pick_pair(model: MeasurementModel) -> tuple[int, int] | None:
    """Two measurements whose curves are different (for the closed-form start)."""
    keys = []
    for m in range(model.size):
        key = (tuple(np.round(model.anchors[m].ravel(), 12)), tuple(model.weights[m]))
        keys.append(key)
    # Prefer circles (monostatic), then anything distinct.
    order = sorted(range(model.size), key=lambda m: model.weights[m, 1] != 0)
    for i in order:
        for j in order:
            if j > i and keys[i] != keys[j]:
                return i, j
    return None


def _linear_start(z: np.ndarray, model: MeasurementModel, forward: np.ndarray):
    """Closed-form start from the range-like rows (spherical intersection), or None.

    With ``Q = P - s_0`` and ``d_i = s_i - s_0``, ``|Q|^2 = r_0^2`` and ``|Q - d_i|^2 = r_i^2``
    give the linear equations ``2 d_i . Q = r_0^2 - r_i^2 + |d_i|^2``. Their minimum-norm
    solution fixes ``Q`` in the span of the sensor offsets; the remaining component (normal
    to a planar array, or around a linear one) comes from ``|Q| = r_0``, on the side of
    ``forward``.
    """
    rows = [
        m
        for m in range(model.size)
        if model.weights[m, 1] == 0.0 or np.array_equal(model.anchors[m, 0], model.anchors[m, 1])
    ]
    if len(rows) < 2:
        return None
    pos = model.anchors[rows, 0]
    r = z[..., rows] / model.weights[rows].sum(axis=1)
    d = pos[1:] - pos[0]
    if not np.any(np.linalg.norm(d, axis=1) > 0):
        return None
    A = 2.0 * d
    b = r[..., :1] ** 2 - r[..., 1:] ** 2 + np.sum(d * d, axis=1)
    u, sv, vt = np.linalg.svd(A, full_matrices=True)
    rank = int(np.sum(sv > 1e-12 * sv[0]))
    q = b @ np.linalg.pinv(A, rcond=1e-12).T  # (..., D)
    null = vt[rank:]  # (D - rank, D)
    if null.shape[0]:
        f = null @ forward
        direction = f @ null if np.linalg.norm(f) > 1e-12 else null[0]
        direction = direction / np.linalg.norm(direction)
        rest = np.sqrt(np.maximum(r[..., 0] ** 2 - np.sum(q * q, axis=-1), 0.0))
        q = q + rest[..., None] * direction
    return pos[0] + q


def _initial_guess(z: np.ndarray, model: MeasurementModel, forward: np.ndarray) -> np.ndarray:
    batch = z.shape[:-1]
    sensors = model.anchors.reshape(-1, model.dim)
    centroid = sensors.mean(axis=0)
    # Fallback: straight ahead of the array at the mean one-way range.
    positive = model.weights.min(axis=1) >= 0
    if positive.any():
        rng_est = np.mean(z[..., positive] / model.weights[positive].sum(axis=1), axis=-1)
    else:
        rng_est = np.ones(batch) * (np.ptp(sensors, axis=0).max() + 1.0)
    guess = centroid + forward * rng_est[..., None]
    if model.dim == 3:
        start = _linear_start(z, model, forward)
        return guess if start is None else np.where(np.isfinite(start), start, guess)
    pair = _pick_pair(model)
    if pair is None:
        return guess
    i, j = pair
    res = intersect(model.conic(i, z[..., i]), model.conic(j, z[..., j]))
    pts = res.points  # (..., 4, 2)
    pred = model.predict(np.nan_to_num(pts))  # (..., 4, M)
    score = np.sum((pred - z[..., None, :]) ** 2, axis=-1)
    ahead = (pts - centroid) @ forward >= 0
    score = np.where(res.valid & ahead, score, np.where(res.valid, 1e300, np.inf))
    best = np.argmin(score, axis=-1)
    cand = np.take_along_axis(pts, best[..., None, None], axis=-2)[..., 0, :]
    found = np.isfinite(np.take_along_axis(score, best[..., None], axis=-1)[..., 0])
    return np.where(found[..., None], cand, guess)


#: Defaults of :func:`multilaterate` (and of the association's direct calls of its solver).
MAX_ITER = 50
XTOL = 1e-12


def _fit(a: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """``a`` broadcast to ``shape`` only where needed (the usual case passes through)."""
    return a if a.shape == shape else np.broadcast_to(a, shape)


def solve_positions(z, model, sd, white, p, max_iter, xtol):
    """:func:`multilaterate`'s Levenberg-Marquardt on validated arrays, without warnings.

    The internal API for stages above geometry that build their own, already valid arrays
    (nothing is checked here). ``z`` (..., M) and ``p`` (..., D) (a writable copy: the
    iteration writes it) of one batch shape; ``sd`` (M,) or (..., M) standard deviations,
    or ``white`` the whitening matrices of a full covariance (then ``sd`` is unused).
    Returns ``(position, cost, converged, n_iter, residuals, covariance)``; the
    association calls it directly (its hypotheses are valid by construction, and a
    non-converged one is just dropped).
    """
    M, D = model.size, model.dim
    batch = p.shape[:-1]

    def whiten(v):
        if white is None:
            return v / (sd[..., :, None] if v.ndim > z.ndim else sd)
        return np.einsum("...ij,...j->...i", white, v) if v.ndim == z.ndim else white @ v

    def cost_of(pos):
        e = whiten(z - model.predict(pos))
        return np.sum(e * e, axis=-1), e

    fast = None
    if white is None and p.size:  # independent errors: the compiled path, if available
        fast = lm_positions(
            z.reshape(-1, M),
            _fit(sd, batch + (M,)).reshape(-1, M),
            p.reshape(-1, D),
            model.anchors,
            model.weights,
            max_iter=int(max_iter),
            xtol=float(xtol),
        )
    if fast is not None:
        p, cost, converged, n_iter, residuals, cov_p = (
            v.reshape(batch + v.shape[1:]) for v in fast
        )
        n_iter = n_iter.astype(int)
    else:
        eye = np.eye(D)
        cost, e = cost_of(p)
        lam = np.full(batch, 1e-3)
        converged = np.zeros(batch, dtype=bool)
        n_iter = np.zeros(batch, dtype=int)
    for _ in range(0 if fast is not None else max_iter):
        active = ~converged
        if not active.any():
            break
        J = whiten(model.jacobian(p))  # (..., M, D)
        JtJ = np.einsum("...mi,...mj->...ij", J, J)
        g = np.einsum("...mi,...m->...i", J, e)
        damp = lam[..., None, None] * (
            JtJ * eye + 1e-12 * np.trace(JtJ, axis1=-2, axis2=-1)[..., None, None] * eye
        )
        try:
            step = np.linalg.solve(JtJ + damp, g[..., None])[..., 0]
        except np.linalg.LinAlgError:
            step = np.einsum("...ij,...j->...i", np.linalg.pinv(JtJ + damp), g)
        step = np.where(np.isfinite(step), step, 0.0)
        trial = p + step
        new_cost, new_e = cost_of(trial)
        better = (new_cost <= cost) & active
        small = np.linalg.norm(step, axis=-1) <= xtol * (1.0 + np.linalg.norm(p, axis=-1))
        p = np.where(better[..., None], trial, p)
        e = np.where(better[..., None], new_e, e)
        cost = np.where(better, new_cost, cost)
        lam = np.where(better, np.maximum(lam / 10.0, 1e-12), np.minimum(lam * 10.0, 1e12))
        n_iter = n_iter + active
        converged |= active & (small | (cost <= 1e-30))
    if fast is None:  # the kernel computed the tail too
        J = whiten(model.jacobian(p))
        JtJ = np.einsum("...mi,...mj->...ij", J, J)
        sv = np.linalg.svd(JtJ, compute_uv=False)
        rank_ok = sv[..., -1] > 1e-12 * sv[..., 0]
        safe = np.where(rank_ok[..., None, None], JtJ, eye)
        cov_p = np.where(rank_ok[..., None, None], np.linalg.inv(safe), np.nan)
        residuals = z - model.predict(p)
    return p, cost, converged, n_iter, residuals, cov_p


def multilaterate(
    lengths: object,
    model: MeasurementModel,
    *,
    sigma: object = None,
    covariance: object = None,
    initial: object = None,
    forward: object = None,
    max_iter: int = MAX_ITER,
    xtol: float = XTOL,
) -> MultilaterationResult:
    """Fuse any number of path-length measurements into one position by weighted LS.

    Parameters
    ----------
    lengths : array_like, shape (..., M)
        Measured path lengths, metres, in the order of ``model``'s rows (a monostatic row
        is the round trip, see `MeasurementModel`).
    model : MeasurementModel
        What each measurement is: monostatic, one-way range, bistatic or difference rows, in
        2-D or 3-D.
    sigma : array_like, shape (..., M) or scalar, optional
        Standard deviation of each measurement, metres (independent errors).
    covariance : array_like, shape (..., M, M), optional
        Full measurement covariance, m^2 (for correlated measurements such as differences
        sharing a path). Give ``sigma`` or ``covariance``, not both; with neither, all
        weights are one (and the returned covariance is in units of the unit variance).
    initial : array_like, shape (..., D), optional
        Starting point. By default in 2-D the closed-form intersection of the two most
        different measurements (`intersect`), choosing the candidate ahead of the array
        with the smallest residual over all measurements; in 3-D the spherical
        intersection of the range rows (exact on noise-free data for a planar or spatial
        array). Where neither applies, the point straight ahead of the sensors' centroid
        at the mean range.
    forward : array_like, shape (D,), optional
        Direction of the field of view, used to resolve the mirror ambiguity of the start
        (default ``+y``).
    max_iter : int
        Maximum Levenberg-Marquardt iterations.
    xtol : float
        Convergence when the step is below ``xtol`` times (1 + |position|).

    Returns
    -------
    MultilaterationResult
        ``position`` (..., D), ``covariance`` ``(J^T W J)^-1`` (..., D, D) with NaN where the
        geometry leaves a direction undetermined (e.g. collinear sensors in 3-D), residuals,
        cost, ``converged`` and ``n_iter``.

    Raises
    ------
    ValidationError
        Non-finite lengths, wrong shapes, both ``sigma`` and ``covariance``, a covariance that
        is not positive definite, or fewer measurements than unknowns.

    Warns
    -----
    ConvergenceWarning
        If some batch elements did not converge within ``max_iter``.

    Notes
    -----
    Minimises :math:`(z - h(P))^T W (z - h(P))` with :math:`W = C^{-1}` by
    Levenberg-Marquardt on the whitened residuals. At the optimum the first-order
    covariance is :math:`(J^T W J)^{-1}`, the Cramer-Rao bound of Gaussian measurement
    errors, which every closed form of Shishanov 2019 can only reach with two measurements.

    Examples
    --------
    >>> import numpy as np
    >>> from radarloc.geometry import MeasurementModel, multilaterate
    >>> s = np.array([[-0.2, 0.0], [0.0, 0.0], [0.2, 0.0]])
    >>> model = MeasurementModel.monostatic(s)
    >>> z = model.predict([0.1, 5.0])
    >>> np.round(multilaterate(z, model, sigma=1e-3).position, 9).tolist()
    [0.1, 5.0]
    """
    if not isinstance(model, MeasurementModel):
        raise ValidationError(f"model must be a MeasurementModel, got {type(model).__name__}")
    max_iter = as_int("max_iter", max_iter, 1)
    xtol = check_positive("xtol", xtol)
    z = as_float("lengths", lengths)
    M, D = model.size, model.dim
    if z.ndim == 0 or z.shape[-1] != M:
        raise ValidationError(f"lengths must have {M} values on the last axis, got {z.shape}")
    neg = (
        (model.weights.min(axis=1) >= 0) & np.any(z < 0, axis=tuple(range(z.ndim - 1)))
        if (z < 0).any()  # (the usual case: no negative length, one reduction)
        else np.zeros(M, bool)
    )
    if neg.any():
        raise ValidationError(
            f"lengths of path-sum measurements {np.nonzero(neg)[0].tolist()} must be >= 0 m "
            "(only difference rows may be negative)"
        )
    if M < D:
        raise ValidationError(f"{M} measurements cannot determine a {D}-D position")
    if sigma is not None and covariance is not None:
        raise ValidationError("give sigma or covariance, not both")
    if covariance is not None:
        cov = as_float("covariance", covariance)
        if cov.shape[-2:] != (M, M):
            raise ValidationError(f"covariance must have shape (..., {M}, {M}), got {cov.shape}")
        sym = np.abs(cov - np.swapaxes(cov, -1, -2)).max(initial=0.0)
        if not sym <= 1e-12 * np.abs(cov).max(initial=0.0):
            raise ValidationError(
                f"covariance must be symmetric; it differs from its transpose by up to {sym:.3g}"
            )
        white = _whitener(cov)
        sd = None
    else:
        sd = np.ones(M) if sigma is None else as_float("sigma", sigma, positive=True)
        try:
            if sd.shape[-1:] != (M,):  # (already of that shape: the usual case, no call)
                sd = np.broadcast_to(sd, np.broadcast_shapes(sd.shape, (M,)))
        except ValueError:
            raise ValidationError(
                f"sigma of shape {sd.shape} does not fit {M} measurements"
            ) from None
        white = None
    fwd = np.zeros(D)
    fwd[1] = 1.0
    if forward is not None:
        fwd = as_float("forward", forward)
        if fwd.shape != (D,) or not np.linalg.norm(fwd) > 0:
            raise ValidationError(
                f"forward must be a nonzero vector of {D} values, got {forward!r}"
            )
        fwd = fwd / np.linalg.norm(fwd)

    batch = z.shape[:-1]
    n = math.prod(batch)
    # the iteration's working arrays: about 8 of (M, D), (M,) and (D, D) a position
    need = 8.0 * 8 * n * (M * D + M + D * D + (M * M if covariance is not None else 0))
    check_bytes(f"multilaterate on {n} positions", need, chunk_hint("positions", n, need))
    if white is not None:
        batch = np.broadcast_shapes(batch, white.shape[:-2])
    elif sd.ndim > 1 and sd.shape[:-1] != batch:
        batch = np.broadcast_shapes(batch, sd.shape[:-1])
    z = _fit(z, batch + (M,))
    if initial is None:
        p = _initial_guess(z, model, fwd)
    else:
        p = as_float("initial", initial)
        if p.shape[-1:] != (D,):
            raise ValidationError(f"initial must have {D} coordinates, got {p.shape}")
        try:
            p = _fit(p, batch + (D,))
        except ValueError:
            raise ValidationError(
                f"initial of shape {p.shape} does not fit the lengths' batch shape {batch}"
            ) from None
    p = np.array(p, dtype=float)  # a copy: the iteration writes it

    p, cost, converged, n_iter, residuals, cov_p = solve_positions(
        z, model, sd, white, p, max_iter, xtol
    )
    if not converged.all():
        warnings.warn(
            f"multilaterate: {int((~converged).sum())} of {converged.size} position(s) did "
            f"not converge in max_iter={max_iter} iterations",
            ConvergenceWarning,
            stacklevel=2,
        )
    return MultilaterationResult(
        position=frozen(p),
        covariance=frozen(cov_p),
        residuals=frozen(residuals),
        cost=frozen(cost),
        converged=frozen(converged),
        n_iter=frozen(n_iter),
    )
