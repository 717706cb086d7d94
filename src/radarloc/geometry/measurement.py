"""Measurement models: path lengths through the target as functions of its position."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import as_float, as_positions, frozen
from ..errors import DegenerateGeometryError, ValidationError

__all__ = ["MeasurementModel"]


@dataclass(frozen=True, eq=False)
class MeasurementModel:
    """A set of ``M`` path-length measurements, each ``c1 |P - A1| + c2 |P - A2|``.

    Build one with the class methods and join several with ``+``:

    ==========================  ================================  ============
    constructor                 measured value                    curve
    ==========================  ================================  ============
    ``monostatic(s)``           round trip ``2 |P - s|``          circle
    ``ranges(s)``               one-way range ``|P - s|``         circle
    ``bistatic(tx, rx)``        ``|P - tx| + |P - rx|``           ellipse
    ``difference(rx1, rx2)``    ``|P - rx1| - |P - rx2|``         hyperbola
    ==========================  ================================  ============

    Attributes
    ----------
    anchors : ndarray, shape (M, 2, D)
        The two anchor points of every measurement, metres (D = 2 or 3).
    weights : ndarray, shape (M, 2)
        Coefficients ``c1, c2`` of the two distances.
    """

    anchors: np.ndarray
    weights: np.ndarray

    def __post_init__(self) -> None:
        anchors = as_float("anchors", self.anchors)
        weights = as_float("weights", self.weights)
        if anchors.ndim != 3 or anchors.shape[1] != 2 or anchors.shape[2] not in (2, 3):
            raise ValidationError(f"anchors must have shape (M, 2, 2 or 3), got {anchors.shape}")
        if weights.shape != anchors.shape[:2]:
            raise ValidationError(
                f"weights must have shape {anchors.shape[:2]}, got {weights.shape}"
            )
        object.__setattr__(self, "anchors", frozen(anchors))
        object.__setattr__(self, "weights", frozen(weights))

    # -- constructors ---------------------------------------------------------------------
    @classmethod
    def _rows(cls, a1, a2, c1, c2) -> MeasurementModel:
        a1 = np.atleast_2d(as_positions("position", a1))
        a2 = np.atleast_2d(as_positions("position", a2))
        if a1.ndim != 2 or a2.ndim != 2 or a1.shape != a2.shape:
            raise ValidationError(
                f"positions must be (M, D) arrays of equal shape, got {a1.shape} and {a2.shape}"
            )
        w = np.broadcast_to(np.array([c1, c2], dtype=float), (a1.shape[0], 2))
        return cls(np.stack([a1, a2], axis=1), w)

    @classmethod
    def monostatic(cls, sensors: object) -> MeasurementModel:
        """Round-trip path ``2 |P - s|`` for each transceiver ``s`` (shape (M, D))."""
        return cls._rows(sensors, sensors, 2.0, 0.0)

    @classmethod
    def ranges(cls, sensors: object) -> MeasurementModel:
        """One-way range ``|P - s|`` (half the round trip) for each sensor (shape (M, D))."""
        return cls._rows(sensors, sensors, 1.0, 0.0)

    @classmethod
    def bistatic(cls, tx: object, rx: object) -> MeasurementModel:
        """Path ``|P - tx| + |P - rx|`` for each transmitter/receiver pair (shapes (M, D))."""
        tx_, rx_ = np.atleast_2d(as_float("tx", tx)), np.atleast_2d(as_float("rx", rx))
        if tx_.shape == rx_.shape and np.any(np.all(tx_ == rx_, axis=-1)):
            i = int(np.nonzero(np.all(tx_ == rx_, axis=-1))[0][0])
            raise DegenerateGeometryError(
                f"bistatic pair {i} has tx == rx == {tx_[i].tolist()}; use monostatic() instead"
            )
        return cls._rows(tx_, rx_, 1.0, 1.0)

    @classmethod
    def difference(cls, rx1: object, rx2: object) -> MeasurementModel:
        """Difference ``|P - rx1| - |P - rx2|`` of two paths from one transmitter."""
        r1, r2 = np.atleast_2d(as_float("rx1", rx1)), np.atleast_2d(as_float("rx2", rx2))
        if r1.shape == r2.shape and np.any(np.all(r1 == r2, axis=-1)):
            i = int(np.nonzero(np.all(r1 == r2, axis=-1))[0][0])
            raise DegenerateGeometryError(
                f"difference {i} has rx1 == rx2 == {r1[i].tolist()}: it measures nothing"
            )
        return cls._rows(r1, r2, 1.0, -1.0)

    def __add__(self, other: MeasurementModel) -> MeasurementModel:
        if not isinstance(other, MeasurementModel):
            return NotImplemented
        if other.dim != self.dim:
            raise ValidationError(f"cannot join {self.dim}-D and {other.dim}-D measurements")
        return MeasurementModel(
            np.concatenate([self.anchors, other.anchors]),
            np.concatenate([self.weights, other.weights]),
        )

    # -- evaluation ----------------------------------------------------------------------
    @property
    def size(self) -> int:
        """Number of measurements M."""
        return int(self.anchors.shape[0])

    @property
    def dim(self) -> int:
        """Dimension D of the space (2 or 3)."""
        return int(self.anchors.shape[2])

    def predict(self, points: object) -> np.ndarray:
        """Noise-free measurements at ``points`` (..., D) -> (..., M), metres."""
        p = np.asarray(points, dtype=float)[..., None, None, :]
        d = p - self.anchors
        # what np.linalg.norm(d, axis=-1) computes for real d, without its Python layer
        return (self.weights * np.sqrt((d * d).sum(axis=-1))).sum(axis=-1)

    def jacobian(self, points: object) -> np.ndarray:
        """Derivative of :meth:`predict` w.r.t. the point, (..., D) -> (..., M, D).

        Row ``m`` is ``c1 u1 + c2 u2`` with ``u_k`` the unit vector from anchor ``k`` to the
        point. At an anchor the unit vector is undefined and is set to zero.
        """
        p = np.asarray(points, dtype=float)[..., None, None, :]
        d = p - self.anchors
        n = np.linalg.norm(d, axis=-1, keepdims=True)
        u = np.divide(d, n, out=np.zeros(np.broadcast_shapes(d.shape, n.shape)), where=n > 0)
        return np.sum(self.weights[..., None] * u, axis=-2)

    def conic(self, row: int, lengths: object):
        """The curve of measurement ``row`` (2-D only) for measured ``lengths``.

        Returns a `Circle`, `Ellipse` or `Hyperbola` (a monostatic round trip gives the
        circle of radius ``length / 2``).
        """
        from .conics import Circle, Ellipse, Hyperbola

        if self.dim != 2:
            raise ValidationError("conic() needs 2-D measurements")
        L = as_float("lengths", lengths, allow_nan=True)
        (a1, a2), (c1, c2) = self.anchors[row], self.weights[row]
        if c2 == 0.0 or np.array_equal(a1, a2):
            return Circle(a1, np.maximum(L, 0.0) / (c1 + c2))
        if c1 == 1.0 and c2 == 1.0:
            return Ellipse(a1, a2, np.maximum(L, 0.0))
        if c1 == 1.0 and c2 == -1.0:
            return Hyperbola(a1, a2, L)
        raise ValidationError(f"measurement {row} with weights {(c1, c2)} is not a conic")
