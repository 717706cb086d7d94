"""Antenna arrays of real radars: the evaluation boards' layouts, as data."""

from .boards import BOARDS, Board, board

__all__ = ["BOARDS", "Board", "board"]
