"""000's phantom rejection (Sect V, eqs 25-27): 'two circles' points confirmed by another."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .._validation import as_float, quiet_fp
from ..analysis import method_covariance
from ..errors import ValidationError
from ..geometry import circle_hyperbola, two_circles
from .result import AssociationResult, make_result

__all__ = ["phantom_rejection"]


@quiet_fp
def phantom_rejection(
    ranges: Sequence[object],
    *,
    sensors: object,
    sigma_range: float,
    gate: float = 3.0,
) -> AssociationResult:
    """Keep 'two circles' points near a 'circle and hyperbola' point (Shishanov 2019 eqs 25-27).

    Parameters
    ----------
    ranges : sequence of 3 array_like
        One-way ranges detected by the central sensor and the two side sensors, metres.
    sensors : (x0, x1, x2)
        Positions of the central and the two side sensors along the baseline, metres.
    sigma_range : float
        Range standard deviation, metres (Shishanov 2019 Sect IV).
    gate : float
        ``rho_ij`` is ``gate`` times the root of the summed largest eigenvalues of the two
        points' covariances (Shishanov 2019 eq 27: "depends on the range to the target and the
        accuracy
        of measurements").

    Returns
    -------
    AssociationResult
        Every G1 point (``N1 N2`` of them), ``'real'`` where some G2 point (``2 N0 N1 N2``,
        the +- of eq 11) is closer than ``rho_ij``, else ``'ghost'``; ``used`` holds the
        (central, side 1, side 2) detections of the best match (central -1 for ghosts);
        covariance from the 'two circles' propagation; score minus ``eps_ij / rho_ij``.
    """
    if len(ranges) != 3:
        raise ValidationError("ranges must hold the central and the two side sensors' ranges")
    r0, r1, r2 = (
        as_float(f"ranges[{i}]", v, allow_nan=True).reshape(-1) for i, v in enumerate(ranges)
    )
    r0, r1, r2 = (v[np.isfinite(v)] for v in (r0, r1, r2))
    x0, x1, x2 = (float(v) for v in np.asarray(sensors, float).reshape(3))
    s = float(as_float("sigma_range", sigma_range, positive=True))
    if r1.size == 0 or r2.size == 0:
        return make_result(
            np.zeros((0, 2)), np.zeros((0, 2, 2)), [], [], np.zeros((0, 3), int), "phantom"
        )
    g1 = two_circles(r1[:, None], r2[None, :], sensors=(x1, x2))
    p1 = g1.points[..., 0, :]  # (N1, N2, 2)
    ok1 = g1.valid[..., 0]
    i1, i2 = np.nonzero(ok1)
    p1 = p1[i1, i2]
    cov1 = method_covariance("two_circles", np.nan_to_num(p1), sensors=(x1, x2), sigma_range=s)
    if r0.size:
        g2 = circle_hyperbola(
            r0[:, None, None],
            (r1[:, None] - r2[None, :])[None],
            sensors=(x0, x1, x2),
            check_sign=False,
        )
        p2 = g2.points  # (N0, N1, N2, 2, 2)
        v2 = g2.valid
    pos, lab, score, used = [], [], [], []
    for n in range(p1.shape[0]):
        a, b = i1[n], i2[n]
        best = (np.inf, -1)
        if r0.size:
            cand = p2[:, a, b]  # (N0, 2, 2): each central detection, both signs
            eps = np.linalg.norm(cand - p1[n], axis=-1)
            eps = np.where(v2[:, a, b], eps, np.inf)
            k, _ = np.unravel_index(np.argmin(eps), eps.shape)
            e = float(eps.min())
            c2 = method_covariance(
                "circle_hyperbola",
                np.nan_to_num(cand.reshape(-1, 2)),
                sensors=(x0, x1, x2),
                sigma_range=s,
            )
            w2 = np.linalg.eigvalsh(c2)
            w2 = w2[np.isfinite(w2)]
            lam = np.linalg.eigvalsh(cov1[n]).max() + (w2.max() if w2.size else np.inf)
            rho = gate * np.sqrt(lam)
            if np.isfinite(e):
                ratio = e / rho if rho > 0 else (0.0 if e == 0 else np.inf)
                best = (ratio, int(k))
        pos.append(p1[n])
        real = best[0] < 1.0
        lab.append("real" if real else "ghost")
        score.append(-best[0])
        used.append([best[1] if real else -1, a, b])
    return make_result(np.array(pos), cov1, lab, score, np.array(used, np.int64), "phantom")
