"""``radarloc validate``: check a scenario TOML file without running it."""

from __future__ import annotations

import argparse


def add_parser(command) -> argparse.ArgumentParser:
    """The ``validate`` command's options (``command(name, help, ...)`` makes its parser)."""
    p = command("validate", "check a scenario TOML file without running it")
    p.add_argument("file", help="scenario TOML")
    return p


def run(args: argparse.Namespace) -> int:
    """``radarloc validate``: load a scenario and say what it holds."""
    from ..io import load_scenario

    sc = load_scenario(args.file)
    kind = type(sc.waveform).__name__
    print(
        f"{args.file}: ok ({len(sc.scene.sensors)} sensors, {len(sc.scene.scatterers)} "
        f"scatterers, {kind} waveform, pipeline {sc.pipeline.estimator}/"
        f"{sc.pipeline.association}/{sc.pipeline.height})"
    )
    return 0
