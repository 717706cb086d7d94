"""Option types of the command line: each refuses a bad value with one line saying why.

argparse calls them on the raw strings and turns an ``ArgumentTypeError`` into exit 2 with
``radarloc CMD: error: argument --OPT: MESSAGE``. Nothing here imports numpy.
"""

from __future__ import annotations

import argparse
import math

__all__ = ["bounded_float", "bounded_int", "order", "seed"]

#: Largest accepted seed: numpy's generators take any non-negative integer, but a seed
#: that does not fit 63 bits is a typo more often than a wish (and not portable to files).
SEED_MAX = 2**63 - 1


def bounded_int(lo: int, hi: int, what: str = "an integer"):
    """A type accepting integers ``lo <= v <= hi`` (written as integers: no ``2.5``, ``1e3``)."""

    def parse(text: str) -> int:
        try:
            v = int(text, 10)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not {what} (expected an integer from {lo} to {hi})"
            ) from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{v} is out of range: expected {lo} to {hi}")
        return v

    parse.__name__ = "integer"
    return parse


def bounded_float(lo: float, hi: float, *, unit: str = "", lo_open: bool = False):
    """A type accepting finite numbers in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``)."""
    shown = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]{' ' + unit if unit else ''}"

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            msg = f"{text!r} is not a number (expected {shown})"
            raise argparse.ArgumentTypeError(msg) from None
        if not math.isfinite(v) or v > hi or v < lo or (lo_open and v == lo):
            raise argparse.ArgumentTypeError(f"{text} is out of range: expected {shown}")
        return v

    parse.__name__ = "number"
    return parse


def frame_budget(text: str) -> float | str | None:
    """``--frame-budget-ms``: milliseconds in (0, 3600000], ``frame`` or ``off`` (None)."""
    low = text.strip().lower()
    if low in ("frame", "off"):
        return None if low == "off" else "frame"
    try:
        return bounded_float(0.0, 3.6e6, unit="ms", lo_open=True)(low)
    except argparse.ArgumentTypeError as e:
        raise argparse.ArgumentTypeError(f"{e}, 'frame' or 'off'") from None


frame_budget.__name__ = "budget"


seed = bounded_int(0, SEED_MAX, "a seed")
seed.__name__ = "seed"


def order(text: str) -> str | int:
    """Model order: ``mdl``, ``aic`` or a number of echoes from 1 to 1000."""
    low = text.strip().lower()
    if low in ("mdl", "aic"):
        return low
    try:
        v = int(low, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected mdl, aic or a number of echoes from 1 to 1000"
        ) from None
    if not 1 <= v <= 1000:
        raise argparse.ArgumentTypeError(f"{v}: expected mdl, aic or 1 to 1000 echoes")
    return v


def frame_range(text: str) -> tuple[int, int | None]:
    """``'START:STOP'`` (either may be empty), or one frame ``'K'`` -> ``(start, stop)``."""
    parts = text.split(":")
    try:
        if len(parts) == 1:
            k = int(parts[0])
            a, b = k, k + 1
        elif len(parts) == 2:
            a = int(parts[0]) if parts[0].strip() else 0
            b = int(parts[1]) if parts[1].strip() else None
        else:
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected START:STOP (frame numbers from 0; either may be left out)"
        ) from None
    if a < 0 or (b is not None and b <= a) or a > 2**31 or (b is not None and b > 2**31):
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected 0 <= START < STOP <= 2^31"
        )
    return a, b
