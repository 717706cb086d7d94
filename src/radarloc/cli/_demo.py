"""``radarloc demo``: three sensors locate a few targets with every method."""

from __future__ import annotations

import argparse

from . import _options as opt
from ._common import SEED


def add_parser(command) -> argparse.ArgumentParser:
    """The ``demo`` command's options (``command(name, help, ...)`` makes its parser)."""
    p = command("demo", "locate a few targets from three sensors with every method")
    p.add_argument("--seed", default=0, **SEED)
    p.add_argument(
        "--bandwidth-ghz",
        type=opt.bounded_float(0.0, 1000.0, unit="GHz", lo_open=True),
        default=4.0,
        help="effective bandwidth in GHz",
    )
    p.add_argument("--format", choices=("table", "json"), default="table",
                   help="what to print: the table (lengths in m and mm) or JSON (metres)")
    return p


def run(args: argparse.Namespace) -> int:
    """``radarloc demo``: the trilateration methods on a few targets."""
    from ..demo import DEMO_SENSORS, trilateration_demo

    rows = trilateration_demo(rng=args.seed, bandwidth=args.bandwidth_ghz * 1e9)
    if args.format == "json":
        import json

        def num(v):
            return None if v != v else float(v)

        print(json.dumps({"sensors_m": [float(x) for x in DEMO_SENSORS],
                          "bandwidth_hz": args.bandwidth_ghz * 1e9, "rows": [
            {"target": r.target, "truth_m": [float(v) for v in r.truth], "method": r.method,
             "estimate_m": [num(v) for v in r.estimate], "error_m": num(r.error),
             "predicted_rmse_m": num(r.predicted_rmse)} for r in rows]}, indent=1))
        return 0
    print(
        "radarloc demo: three transceivers at x = "
        + ", ".join(f"{x:+.2f}" for x in DEMO_SENSORS)
        + f" m on a vertical baseline, {args.bandwidth_ghz:g} GHz, Pd 0.9 / Pfa 1e-6"
    )
    print("x: height relative to the central sensor, y: distance from the baseline (m)\n")
    head = f"{'target':>6}  {'truth x':>8} {'truth y':>8}  {'method':<17} {'est x':>9} {'est y':>9}"
    head += f"  {'error mm':>9} {'rmse mm':>9}"
    print(head)
    print("-" * len(head))
    last = None
    for r in rows:
        if last is not None and r.target != last:
            print()
        last = r.target
        line = f"{r.target:>6}  {r.truth[0]:8.3f} {r.truth[1]:8.3f}  {r.method:<17} "
        if r.error == r.error:  # not NaN
            line += f"{r.estimate[0]:9.4f} {r.estimate[1]:9.4f}  {r.error * 1e3:9.2f} "
        else:
            line += f"{'no fix: curves do not meet':>30} "
        print(line + f"{r.predicted_rmse * 1e3:9.2f}")
    print("\nrmse mm: first-order (Cramer-Rao) prediction for that method at that target.")
    return 0
