"""Physical constants and option names shared by the core."""

from __future__ import annotations

from typing import Literal

import scipy.constants

__all__ = ["C", "Method", "METHODS"]

#: Speed of light in vacuum, m/s (scipy.constants.c).
C: float = float(scipy.constants.c)

#: Names of the four closed-form trilateration methods of Shishanov 2019 (Sect III).
Method = Literal["two_circles", "circle_hyperbola", "circle_ellipse", "two_hyperbolas"]
METHODS: tuple[str, ...] = ("two_circles", "circle_hyperbola", "circle_ellipse", "two_hyperbolas")
