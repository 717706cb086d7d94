"""Ghost theory of Rabe 2009 Sect 2: the ghost-free design rule, axis ghosts, an upper bound."""

from __future__ import annotations

import numpy as np

from .._validation import as_float
from ..constants import C
from ..errors import ValidationError

__all__ = ["ghost_free_spacing", "is_ghost_free", "axis_ghost_condition", "ghost_upper_bound"]


def ghost_free_spacing(bandwidth: object) -> np.ndarray:
    """Largest antenna spacing with no ghosts at all, ``d_ant <= c0 / B`` (Rabe 2009 eq 3), metres.

    Ghosts need scatterers radially closer than ``d_ant / 2``; if the range resolution
    ``c0 / 2B`` (eq 2) is at least that, they fall in one resolution cell and cannot form.
    Worst case: no window, omnidirectional antennas.
    """
    return C / as_float("bandwidth", bandwidth, positive=True)


def is_ghost_free(antenna_spacing: object, bandwidth: object) -> np.ndarray:
    """True where ``antenna_spacing <= c0 / bandwidth`` (Rabe 2009 eq 3)."""
    d = as_float("antenna_spacing", antenna_spacing, positive=True)
    return d <= ghost_free_spacing(bandwidth)


def axis_ghost_condition(
    r11: object, r12: object, r32: object, t2: object, antenna_spacing: object, *, tol: float = 1e-9
) -> np.ndarray:
    """Rabe 2009 eq 1: three scatterers on the y axis whose circles and ellipse meet on the x axis.

    ``r12 = r11``, ``r32 = r11 + d_ant`` and ``t2 / 2 = r11 + d_ant / 2`` (the middle
    scatterer's transmission ellipse); ranges one-way, ``t2`` the whole bistatic path.
    Returns True where all three hold within ``tol`` metres.
    """
    a, b, c, t = (as_float(n, v) for n, v in (("r11", r11), ("r12", r12), ("r32", r32), ("t2", t2)))
    d = as_float("antenna_spacing", antenna_spacing, positive=True)
    return (
        (np.abs(b - a) <= tol) & (np.abs(c - (a + d)) <= tol) & (np.abs(t / 2 - (a + d / 2)) <= tol)
    )


def ghost_upper_bound(n_scatterers: int, order: int | None = None) -> int:
    """Rabe 2009 eq 4: most ghosts ``N_s`` equally spaced scatterers on the y axis can make.

    ``N_g = 2 sum_{n = 3, 5, ..., 2 O + 1} (N_s + 1 - n)``, with ``2 O + 1 <= N_s``; the
    default order is the largest allowed, ``(N_s - 1) // 2``. ``N_s = 8`` gives 24.

    Examples
    --------
    >>> from radarloc.association import ghost_upper_bound
    >>> ghost_upper_bound(8), ghost_upper_bound(3), ghost_upper_bound(2)
    (24, 2, 0)
    """
    if isinstance(n_scatterers, bool) or not isinstance(n_scatterers, (int, np.integer)):
        raise ValidationError(f"n_scatterers={n_scatterers!r} must be an integer >= 0")
    ns = int(n_scatterers)
    if ns < 0:
        raise ValidationError(f"n_scatterers={ns} must be >= 0")
    omax = max((ns - 1) // 2, 0)
    o = omax if order is None else int(order)
    if not 0 <= o <= omax:
        raise ValidationError(f"order={order!r} must be in [0, {omax}] for {ns} scatterers")
    return 2 * sum(ns + 1 - n for n in range(3, 2 * o + 2, 2))
