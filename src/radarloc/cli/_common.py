"""What the commands share: the registries' names, progress lines, extras, figures.

Nothing here imports the numerical core (the parser answers ``--help`` at once).
"""

from __future__ import annotations

import argparse
import importlib.util
import sys

from . import _options as opt

#: Spectral estimators by registry name (radarloc.spectral.ESTIMATORS; a test keeps the two
#: equal), listed here so that the parser needs no import of the numerical core.
ESTIMATOR_NAMES = ("fft", "relax", "matrix_pencil", "esprit", "prony")
#: DCA1000 lane layouts (radarloc.io.DCA1000_DEVICES; a test keeps them equal).
DCA1000_DEVICE_NAMES = ("xwr12xx", "xwr14xx", "xwr16xx", "xwr18xx", "xwr68xx")
#: Evaluation boards (radarloc.array.BOARDS; a test keeps them equal).
BOARD_NAMES = ("AWR1443BOOST", "AWR1642BOOST", "AWR1843BOOST", "IWR1443BOOST", "IWR1642BOOST",
               "IWR1843BOOST", "IWR6843AOP", "IWR6843ISK")

#: Files written by the current command, for the message after an interruption.
_WRITTEN: list[str] = []

#: ``--quiet`` and ``--seed``, as every command that has them spells them.
QUIET = {"action": "store_true", "help": "no progress lines on stderr"}
SEED = {"type": opt.seed, "metavar": "SEED", "help": f"seed of the noise (0 to {opt.SEED_MAX})"}


def _status(args: argparse.Namespace, text: str) -> None:
    """A progress line on stderr, unless --quiet."""
    if not getattr(args, "quiet", False):
        print(text, file=sys.stderr, flush=True)


def _extra_missing(module: str, extra: str, what: str) -> str:
    """'' if ``module`` is importable, else a note naming the extra that provides it."""
    if importlib.util.find_spec(module) is not None:
        return ""
    return f"{what} need {module}, which is not installed (pip install 'radarloc[{extra}]')"


def _require(module: str, extra: str, what: str) -> None:
    """Raise a one-line error naming the extra when ``module`` is missing."""
    missing = _extra_missing(module, extra, what)
    if missing:
        from ..errors import ValidationError

        raise ValidationError(missing)


def _progress_bar(args: argparse.Namespace, what: str, unit: str = "tasks", every: float = 10.0):
    """``progress(done, total, elapsed)`` printing a bar with the time left on stderr.

    On a terminal the bar is redrawn in place; otherwise (a log file, CI) a line is printed
    every ``every`` seconds and at the end.
    """
    tty = sys.stderr.isatty()
    last = [-every]

    def show(done: int, total: int, elapsed: float) -> None:
        if getattr(args, "quiet", False):
            return
        frac = done / total if total else 1.0
        left = elapsed / max(frac, 1e-9) * (1 - frac) if done else float("nan")
        bar = "#" * int(24 * frac)
        rate = f", {done / elapsed:.1f} {unit}/s" if elapsed > 0 else ""
        line = (
            f"{what}: [{bar:<24}] {done}/{total} {unit}{rate}, {elapsed:.1f} s, "
            f"~{left:.1f} s left"
            if left == left
            else f"{what}: {done}/{total} {unit}"
        )
        if tty:
            print("\r" + line, end="\n" if done == total else "", file=sys.stderr, flush=True)
        elif done == total or elapsed - last[0] >= every:
            last[0] = elapsed
            print(line, file=sys.stderr, flush=True)

    return show


def png_bytes(draw) -> bytes:
    """Render ``draw(ax)`` on a fresh 7.5 x 4.5 in figure with matplotlib's Agg backend."""
    import io as _io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    try:
        draw(ax)
        fig.tight_layout()
        buf = _io.BytesIO()
        # the legend sits outside the axes: the saved figure's box takes it in
        fig.savefig(buf, format="png", dpi=120, bbox_inches="tight")
    finally:
        plt.close(fig)
    return buf.getvalue()


def capture_options(p: argparse.ArgumentParser) -> None:
    """The options that say how a DCA1000 capture is read (``run`` and ``calibrate``)."""
    p.add_argument(
        "--board", default=None, type=str.upper, choices=BOARD_NAMES, metavar="NAME",
        help=f"evaluation board, for its antenna positions: {', '.join(BOARD_NAMES)}",
    )
    p.add_argument(
        "--layout", default=None, metavar="FILE.toml",
        help="antenna layout of a board not in --board's list (docs/io.md)",
    )
    p.add_argument(
        "--device", default=None, choices=DCA1000_DEVICE_NAMES,
        help="DCA1000 lane layout of the capture's device (default: from the configuration, "
        "else xwr18xx)",
    )
    p.add_argument(
        "--adc-bits", type=int, default=None, choices=(12, 14, 16),
        help="ADC bits (default: from the configuration, else 16)",
    )
    p.add_argument(
        "--packet-bytes", type=opt.bounded_int(2, 65536), default=1456, metavar="N",
        help="payload bytes of each UDP packet in a packet capture (the DCA1000's)",
    )
    p.add_argument(
        "--first-chirp", type=opt.bounded_int(0, 2**31), default=0, metavar="K",
        help="chirps to skip at the start of the capture, for a recording that starts inside "
        "a chirp loop (the reader says when the TX slots look rotated)",
    )
