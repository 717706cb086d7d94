"""``radarloc calibrate``: a TI radar's channel phases, gains, range bias from a reflector."""

from __future__ import annotations

import argparse

from . import _options as opt
from ._common import capture_options


def add_parser(command) -> argparse.ArgumentParser:
    """The ``calibrate`` command's options (``command(name, help, ...)`` makes its parser)."""
    p = command(
        "calibrate",
        "channel phases, gains and range bias of a TI radar from a corner-reflector capture",
        "Measure each virtual channel's calibration factor and the range bias from a DCA1000 "
        "capture of a corner reflector at a known range and angle, and print the mmWave SDK "
        "line (compRangeBiasAndRxChanPhase) that applies them: add it to the profile, and "
        "radarloc run --radar-config uses it.",
    )
    p.add_argument("--data", required=True, help="the DCA1000 capture of the reflector (.bin)")
    p.add_argument(
        "--radar-config", action="append", required=True, metavar="FILE",
        help="the radar's TI configuration (.cfg, or .mmwave.json [+ .setup.json])",
    )
    capture_options(p)
    p.add_argument(
        "--target-range", required=True, metavar="M",
        type=opt.bounded_float(0.0, 1e4, unit="m", lo_open=True),
        help="the reflector's range from the radar, metres",
    )
    p.add_argument(
        "--target-angle", default=0.0, metavar="DEG",
        type=opt.bounded_float(-90.0, 90.0, unit="deg"),
        help="the reflector's azimuth, degrees (0: boresight)",
    )
    p.add_argument(
        "--search", default=0.5, metavar="M",
        type=opt.bounded_float(0.0, 100.0, unit="m", lo_open=True),
        help="the reflector is the strongest echo within this many metres of --target-range",
    )
    p.add_argument(
        "--frames", type=opt.frame_range, default=None, metavar="START:STOP",
        help="frames to use (0-based, STOP excluded)",
    )
    p.add_argument("--format", choices=("table", "json"), default="table",
                     help="what to print on stdout")
    p.add_argument("--out", default=None, metavar="FILE.json", help="also write the JSON here")
    return p


def run(args: argparse.Namespace) -> int:
    """``radarloc calibrate``: measure the factors, print (and write) TI's line."""
    from ._record import cmd_calibrate

    return cmd_calibrate(args)
