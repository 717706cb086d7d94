"""Geometry: positions from range measurements.

Conics and their general intersection, the four closed-form methods of Shishanov 2019, and
weighted least-squares multilateration over any mix of monostatic, bistatic and
difference measurements.

References
----------
.. [Shishanov2019] A. Shishanov, D. Bystrov, E. Hoare, A. Stove, M. Gashinova,
   M. Cherniakov, N. Tran, P. Clarke, "Height-finding for automotive THz radars,"
   IEEE Trans. Intell. Transp. Syst. 20(3), 2019. doi:10.1109/TITS.2018.2845542
"""

from ._fast import planar_points
from .circle_ellipse import circle_ellipse
from .circle_hyperbola import circle_hyperbola
from .conics import Circle, Conic, Ellipse, Hyperbola
from .intersect import intersect
from .measurement import MeasurementModel
from .methods import METHODS, TrilaterationMethod, get_method, solve_from_ranges
from .multilaterate import multilaterate
from .two_circles import two_circles
from .two_hyperbolas import two_hyperbolas

__all__ = [
    "Circle",
    "Conic",
    "Ellipse",
    "Hyperbola",
    "intersect",
    "MeasurementModel",
    "multilaterate",
    "METHODS",
    "TrilaterationMethod",
    "get_method",
    "solve_from_ranges",
    "two_circles",
    "planar_points",
    "circle_hyperbola",
    "circle_ellipse",
    "two_hyperbolas",
]
