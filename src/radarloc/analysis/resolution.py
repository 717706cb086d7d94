"""Range and height resolution (Shishanov 2019 Sect II)."""

from __future__ import annotations

import numpy as np

from .._validation import as_float, broadcast
from ..constants import C
from ..errors import ValidationError

__all__ = ["range_resolution", "height_resolution"]


def range_resolution(bandwidth: object) -> np.ndarray:
    """Rayleigh range resolution ``c / (2 B)`` (Shishanov 2019 eq 3; Rabe 2009 eq 2).

    Parameters
    ----------
    bandwidth : array_like
        Swept bandwidth, Hz, > 0.

    Returns
    -------
    ndarray
        Range resolution, metres.

    Examples
    --------
    >>> from radarloc.analysis import range_resolution
    >>> [round(float(range_resolution(b)) * 100, 2) for b in (4e9, 8e9, 16e9)]
    [3.75, 1.87, 0.94]
    """
    return C / (2.0 * as_float("bandwidth", bandwidth, positive=True))


def height_resolution(
    ground_range: object, height: object, *, bandwidth: object, exact: bool = False
) -> np.ndarray:
    """Height resolution of a single sensor (Shishanov 2019 eqs 1-2).

    Two reflection points at the same ground range and heights ``h1 < h2`` (relative to the
    sensor) are resolved when their slant ranges differ by the range resolution.

    Parameters
    ----------
    ground_range : array_like
        Horizontal distance ``r_G`` from the sensor to the target, metres, > 0.
    height : array_like
        Height ``h_2`` of the highest reflection point above the sensor, metres, > 0.
    bandwidth : array_like
        Swept bandwidth, Hz (sets the range resolution, eq 3).
    exact : bool
        If False (default) the paper's far-field approximation
        ``dH = dR sqrt(1 + r_G^2 / h_2^2)`` (eq 2). If True, the exact
        ``dH = h_2 - sqrt((r_2 - dR)^2 - r_G^2)`` with ``r_2 = sqrt(r_G^2 + h_2^2)``;
        NaN where no lower point is resolvable (``r_2 - dR < r_G``: every point at that
        ground range lies within one range cell of the top one, so a single sensor
        cannot separate heights there at all, although eq 2 still returns a value).

    Returns
    -------
    ndarray
        Height resolution, metres.
    """
    rg = as_float("ground_range", ground_range, positive=True)
    h2 = as_float("height", height, positive=True)
    dr = range_resolution(bandwidth)
    rg, h2, dr = broadcast(ground_range=rg, height=h2, bandwidth=dr)
    if not isinstance(exact, bool):
        raise ValidationError(f"exact must be True or False, got {exact!r}")
    if not exact:
        return dr * np.sqrt(1.0 + (rg / h2) ** 2)  # Shishanov 2019 eq 2
    r2 = np.hypot(rg, h2)
    lower = r2 - dr
    inside = lower >= rg
    h1 = np.sqrt(np.where(inside, (lower - rg) * (lower + rg), np.nan))
    return h2 - h1
