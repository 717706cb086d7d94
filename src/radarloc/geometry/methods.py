"""Registry of the closed-form trilateration methods of Shishanov 2019 (Sect III)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .._validation import as_float
from ..errors import ValidationError
from ..results import TrilaterationResult
from .circle_ellipse import circle_ellipse
from .circle_hyperbola import circle_hyperbola
from .measurement import MeasurementModel
from .two_circles import two_circles
from .two_hyperbolas import two_hyperbolas

__all__ = ["TrilaterationMethod", "METHODS", "get_method", "solve_from_ranges"]


@dataclass(frozen=True)
class TrilaterationMethod:
    """One closed-form method: its solver and what it measures.

    Attributes
    ----------
    name : str
        Registry key.
    solve : callable
        ``solve(xi1, xi2, *, sensors=...) -> TrilaterationResult``.
    n_sensors : int
        Number of sensor positions it needs (2 or 3).
    range_map : ndarray, shape (2, n_sensors)
        The two measured quantities as linear combinations of the one-way ranges to the
        sensors, in the order of ``sensors``: ``xi = range_map @ R``.
    """

    name: str
    solve: Callable[..., TrilaterationResult]
    n_sensors: int
    range_map: np.ndarray

    def model(self, sensors: object) -> MeasurementModel:
        """The two measurement functions ``xi(P)`` in the 2-D frame of the baseline."""
        xs = [float(v) for v in np.asarray(sensors, dtype=float).ravel()]
        if len(xs) != self.n_sensors:
            raise ValidationError(
                f"{self.name} takes {self.n_sensors} sensor positions, got {sensors!r}"
            )
        pos = np.array([[x, 0.0] for x in xs])
        rows = []
        for w in self.range_map:
            (nz,) = np.nonzero(w)
            if nz.size == 1:
                rows.append(MeasurementModel.ranges(pos[nz]))
            elif w[nz[0]] * w[nz[1]] > 0:
                rows.append(MeasurementModel.bistatic(pos[nz[:1]], pos[nz[1:]]))
            else:
                plus, minus = (nz[0], nz[1]) if w[nz[0]] > 0 else (nz[1], nz[0])
                rows.append(MeasurementModel.difference(pos[[plus]], pos[[minus]]))
        return rows[0] + rows[1]


_I = np.eye(3)
METHODS: dict[str, TrilaterationMethod] = {
    "two_circles": TrilaterationMethod("two_circles", two_circles, 2, np.eye(2)),
    "circle_hyperbola": TrilaterationMethod(
        "circle_hyperbola", circle_hyperbola, 3, np.array([[1.0, 0, 0], [0, 1, -1]])
    ),
    "circle_ellipse": TrilaterationMethod(
        "circle_ellipse", circle_ellipse, 3, np.array([[1.0, 0, 0], [0, 1, 1]])
    ),
    "two_hyperbolas": TrilaterationMethod(
        "two_hyperbolas", two_hyperbolas, 3, np.array([[-1.0, 1, 0], [-1, 0, 1]])
    ),
}


def get_method(name: str) -> TrilaterationMethod:
    """Look a method up by registry name, with a helpful error for a wrong one."""
    try:
        return METHODS[name]
    except (KeyError, TypeError):
        raise ValidationError(f"method={name!r} is not one of {sorted(METHODS)}") from None


def solve_from_ranges(method: str, ranges: object, *, sensors: object) -> TrilaterationResult:
    """Apply a method to one-way ranges measured by every sensor it uses.

    Parameters
    ----------
    method : str
        Registry name (``'two_circles'``, ``'circle_hyperbola'``, ``'circle_ellipse'``,
        ``'two_hyperbolas'``).
    ranges : array_like, shape (..., n_sensors)
        One-way ranges to the sensors, in the order of ``sensors``, metres.
    sensors : sequence of float
        Sensor positions along the baseline (central sensor first for the three-sensor
        methods).

    Returns
    -------
    TrilaterationResult
    """
    m = get_method(method)
    r = as_float("ranges", ranges, nonnegative=True)
    if r.ndim == 0 or r.shape[-1] != m.n_sensors:
        raise ValidationError(
            f"ranges for {method} must have {m.n_sensors} values on the last axis, "
            f"got shape {r.shape}"
        )
    xi = r @ m.range_map.T
    return m.solve(xi[..., 0], xi[..., 1], sensors=sensors)
