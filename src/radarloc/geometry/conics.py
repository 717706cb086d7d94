"""Curves of constant path length: circles, ellipses and hyperbolas in the plane.

Each curve is a level set ``c1 |P - A1| + c2 |P - A2| = L`` of a sum of distances from two
anchor points, which is exactly what a radar range measurement constrains:

=============  ===================================  =====================  ==============
curve          measurement                          ``(c1, c2)``           ``L``
=============  ===================================  =====================  ==============
`Circle`       monostatic range (half round trip)   ``(1, 0)``, A1 = A2    radius
`Ellipse`      bistatic path tx -> target -> rx     ``(1, 1)``             path sum
`Hyperbola`    difference of two paths from one tx  ``(1, -1)``            path difference
=============  ===================================  =====================  ==============

All attributes broadcast over leading batch axes; coordinates are on the last axis, in metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._validation import as_float, as_positions, broadcast, frozen

__all__ = ["Conic", "Circle", "Ellipse", "Hyperbola"]


@dataclass(frozen=True, eq=False)
class Conic:
    """Base class: the level set ``c1 |P - A1| + c2 |P - A2| = level`` in the plane.

    Use the subclasses; this class holds the shared evaluation code.
    """

    anchor1: np.ndarray = field(repr=False)
    anchor2: np.ndarray = field(repr=False)
    level: np.ndarray = field(repr=False)
    weights: tuple[float, float] = field(default=(1.0, 0.0), repr=False)

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """Shape of the batch of curves."""
        return self.level.shape

    @property
    def center(self) -> np.ndarray:
        """Centre of symmetry (circle centre, midpoint of the foci), shape (..., 2)."""
        return 0.5 * (self.anchor1 + self.anchor2)

    def residual(self, points: np.ndarray) -> np.ndarray:
        """Signed distance-sum residual ``c1 |P - A1| + c2 |P - A2| - L``, metres.

        Parameters
        ----------
        points : array_like, shape (..., 2)
            Points to test; broadcast against the batch of curves.
        """
        p = np.asarray(points, dtype=float)
        r1 = np.linalg.norm(p - self.anchor1, axis=-1)
        r2 = np.linalg.norm(p - self.anchor2, axis=-1)
        c1, c2 = self.weights
        return c1 * r1 + c2 * r2 - self.level

    def gradient(self, points: np.ndarray) -> np.ndarray:
        """Gradient of :meth:`residual` with respect to the point, shape (..., 2)."""
        p = np.asarray(points, dtype=float)
        c1, c2 = self.weights
        out = np.zeros(np.broadcast_shapes(p.shape, self.anchor1.shape))
        for c, a in ((c1, self.anchor1), (c2, self.anchor2)):
            if c == 0.0:
                continue
            d = p - a
            n = np.linalg.norm(d, axis=-1, keepdims=True)
            out = out + c * np.divide(d, n, out=np.zeros_like(d * n), where=n > 0)
        return out

    def is_empty(self) -> np.ndarray:
        """True where no real point satisfies the curve equation, shape (...)."""
        return np.zeros(self.batch_shape, dtype=bool)

    def coefficients(self) -> np.ndarray:
        """Coefficients ``[A, B, C, D, E, F]`` of the implicit (squared) equation.

        ``A x^2 + B x y + C y^2 + D x + E y + F = 0``; shape (..., 6). For ellipses and
        hyperbolas the squared equation also holds on the other branch / the
        ``c1 r1 + c2 r2 = -L`` locus; :meth:`residual` tells them apart.

        Notes
        -----
        For ``r1 + s r2 = L`` (``s = +-1``), ``r1^2 = (L - s r2)^2`` gives
        ``2 L s r2 = L^2 + r2^2 - r1^2 =: g(P)``, where ``r2^2 - r1^2 = 2 P.(A1 - A2) +
        |A2|^2 - |A1|^2`` is linear in ``P``; squaring once more,
        ``4 L^2 |P - A2|^2 - g(P)^2 = 0`` (Shishanov 2019 eqs 10, 12 in a general frame).
        """
        raise NotImplementedError


def _circle_coefficients(center: np.ndarray, radius: np.ndarray) -> np.ndarray:
    cx, cy = center[..., 0], center[..., 1]
    one = np.ones_like(radius)
    return np.stack(
        [one, 0 * one, one, -2 * cx, -2 * cy, cx * cx + cy * cy - radius * radius], axis=-1
    )


def _focal_coefficients(f1: np.ndarray, f2: np.ndarray, length: np.ndarray) -> np.ndarray:
    u = f1 - f2
    ux, uy = u[..., 0], u[..., 1]
    k = length**2 + np.sum(f2 * f2, axis=-1) - np.sum(f1 * f1, axis=-1)
    l2 = 4 * length**2
    a = l2 - 4 * ux * ux
    b = -8 * ux * uy
    c = l2 - 4 * uy * uy
    d = -2 * l2 * f2[..., 0] - 4 * k * ux
    e = -2 * l2 * f2[..., 1] - 4 * k * uy
    f = l2 * np.sum(f2 * f2, axis=-1) - k * k
    return np.stack([a, b, c, d, e, f], axis=-1)


class Circle(Conic):
    """Circle of points at ``radius`` from ``center``: a monostatic range measurement.

    Parameters
    ----------
    center : array_like, shape (..., 2)
        Centre (the transceiver), metres.
    radius : array_like, shape (...)
        Radius (half the round-trip path), metres, >= 0.

    Raises
    ------
    ValidationError
        On a negative or non-finite radius, or a centre without two coordinates.
    """

    def __init__(self, center: object, radius: object) -> None:
        c = as_positions("center", center, dims=(2,))
        r = as_float("radius", radius, nonnegative=True)
        c, r2 = broadcast(center=c, radius=r[..., None])
        object.__setattr__(self, "anchor1", frozen(c))
        object.__setattr__(self, "anchor2", frozen(c))
        object.__setattr__(self, "level", frozen(r2[..., 0]))
        object.__setattr__(self, "weights", (1.0, 0.0))

    @property
    def radius(self) -> np.ndarray:
        """Radius in metres, shape (...)."""
        return self.level

    def coefficients(self) -> np.ndarray:  # noqa: D102 - documented on Conic
        return _circle_coefficients(self.anchor1, self.level)

    def __repr__(self) -> str:
        return f"Circle(center={self.anchor1.tolist()}, radius={self.level.tolist()})"


class _FocalConic(Conic):
    _sign: float = 1.0
    _name: str = ""

    def __init__(self, focus1: object, focus2: object, length: object) -> None:
        f1 = as_positions("focus1", focus1, dims=(2,))
        f2 = as_positions("focus2", focus2, dims=(2,))
        L = as_float("length", length, nonnegative=self._sign > 0)
        f1, f2, L2 = broadcast(focus1=f1, focus2=f2, length=L[..., None])
        object.__setattr__(self, "anchor1", frozen(f1))
        object.__setattr__(self, "anchor2", frozen(f2))
        object.__setattr__(self, "level", frozen(L2[..., 0]))
        object.__setattr__(self, "weights", (1.0, self._sign))

    @property
    def focal_distance(self) -> np.ndarray:
        """Distance between the foci, metres, shape (...)."""
        return np.linalg.norm(self.anchor1 - self.anchor2, axis=-1)

    def coefficients(self) -> np.ndarray:  # noqa: D102 - documented on Conic
        return _focal_coefficients(self.anchor1, self.anchor2, self.level)

    def __repr__(self) -> str:
        return (
            f"{self._name}(focus1={self.anchor1.tolist()}, focus2={self.anchor2.tolist()}, "
            f"length={self.level.tolist()})"
        )


class Ellipse(_FocalConic):
    """Ellipse ``|P - F1| + |P - F2| = length``: a bistatic path tx -> target -> rx.

    Parameters
    ----------
    focus1, focus2 : array_like, shape (..., 2)
        Transmitter and receiver positions, metres.
    length : array_like, shape (...)
        Total path length, metres, >= 0. Below the focal distance the ellipse is empty
        (:meth:`is_empty`), which noisy data can produce; that is not an error.
    """

    _sign = 1.0
    _name = "Ellipse"

    def is_empty(self) -> np.ndarray:  # noqa: D102 - documented on Conic
        return self.level < self.focal_distance


class Hyperbola(_FocalConic):
    """Hyperbola branch ``|P - F1| - |P - F2| = length``: a difference of two paths.

    Parameters
    ----------
    focus1, focus2 : array_like, shape (..., 2)
        The two receivers (the common transmitter cancels), metres.
    length : array_like, shape (...)
        Path difference in metres (any sign; its sign picks the branch). Above the focal
        distance in magnitude the branch is empty (:meth:`is_empty`).
    """

    _sign = -1.0
    _name = "Hyperbola"

    def is_empty(self) -> np.ndarray:  # noqa: D102 - documented on Conic
        return np.abs(self.level) > self.focal_distance
