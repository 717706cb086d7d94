"""``radarloc tof``: time of flight of every S-parameter of a Touchstone file."""

from __future__ import annotations

import argparse
import time

from . import _options as opt
from ._common import ESTIMATOR_NAMES, _progress_bar, _require


def add_parser(command) -> argparse.ArgumentParser:
    """The ``tof`` command's options (``command(name, help, ...)`` makes its parser)."""
    p = command("tof", "time of flight of every S-parameter of a Touchstone file")
    p.add_argument("file", help=".s1p / .s2p / .snp file (uniform frequency grid)")
    p.add_argument("--method", default="prony", choices=ESTIMATOR_NAMES, help="estimator")
    p.add_argument(
        "--order", type=opt.order, default="mdl", help="echoes per channel (1-1000), mdl or aic"
    )
    p.add_argument(
        "--waveguide-cutoff-ghz", type=opt.bounded_float(0.0, 1000.0, unit="GHz", lo_open=True),
        default=None, metavar="GHZ",
        help="the measurement is in a waveguide of this cut-off (WR-10: 59.01): its dispersion "
        "is removed, delays are free-space equivalents",
    )
    p.add_argument(
        "--threshold-db", type=opt.bounded_float(0.0, 400.0, unit="dB", lo_open=True),
        default=None, metavar="DB", help="list only echoes within DB of the strongest",
    )
    p.add_argument(
        "--format", choices=("table", "json"), default="table",
        help="what to print: the table, or JSON (delays in s, distances in m)",
    )
    p.add_argument(
        "--all", action="store_true",
        help="also list the echoes flagged below-noise, below-threshold, unphysical or "
        "window-edge",
    )
    return p


def run(args: argparse.Namespace) -> int:
    """``radarloc tof``: the echoes of every S-parameter of a Touchstone file."""
    _require("skrf", "io", "Touchstone files")
    import numpy as np

    from ..io import read_touchstone
    from ..spectral import ECHO_FLAGS, sweep_echoes
    from ..spectral.echoes import one_way

    data = read_touchstone(args.file)
    cutoff = None if args.waveguide_cutoff_ghz is None else args.waveguide_cutoff_ghz * 1e9
    head = (
        f"{args.file}: {data.sweep.points} points, {data.sweep.start / 1e9:g}-"
        f"{data.sweep.stop / 1e9:g} GHz, method {args.method}, order {args.order}"
        + (f", waveguide cut-off {args.waveguide_cutoff_ghz:g} GHz" if cutoff else "")
    )
    rows, dropped, echoes = [], {}, []
    # a progress line once the S-parameters take over a second (a many-port file)
    bar = _progress_bar(args, "radarloc tof", unit="S-parameters", every=5.0)
    t0 = time.perf_counter()
    for p, (tx, rx) in enumerate(data.pairs):
        e = sweep_echoes(data.s[0, p], data.sweep, method=args.method, order=args.order,
                         cutoff=cutoff, threshold_db=args.threshold_db)
        if len(data.pairs) > 1 and time.perf_counter() - t0 > 1.0:
            bar(p + 1, len(data.pairs), time.perf_counter() - t0)
        dist = one_way(e.delays, reflection=tx == rx)
        for k in np.argsort(e.delays):
            flag = str(e.flags[k])
            if flag not in ("echo", "time-domain") and not args.all:  # (every reflection
                # the look sees is listed: from the model, or from the look where no model fits)
                dropped[flag] = dropped.get(flag, 0) + 1
                continue
            rows.append(
                f"S{rx + 1}{tx + 1} {e.delays[k] * 1e12:11.3f} {dist[k]:11.6f} "
                f"{abs(e.amplitudes[k]):10.3e} {e.relative_db[k]:8.1f}  {flag}"
            )
            echoes.append({"s": f"S{rx + 1}{tx + 1}", "delay_s": float(e.delays[k]),
                           "one_way_m": float(dist[k]), "amplitude": float(abs(e.amplitudes[k])),
                           "relative_db": float(e.relative_db[k]), "flag": flag})
    if args.format == "json":
        import json

        print(json.dumps({"file": str(args.file), "method": args.method, "order": args.order,
                          "waveguide_cutoff_hz": cutoff, "echoes": echoes,
                          "not_listed": dropped}, indent=1))
        return 0
    print(head)  # after the estimation: an error leaves no half-printed table
    print(f"{'S':>4} {'delay ps':>11} {'one-way m':>11} {'|a|':>10} {'dB':>8}  flag")
    print("\n".join(rows))
    if dropped:
        why = "; ".join(f"{n} {f}: {ECHO_FLAGS[f]}" for f, n in sorted(dropped.items()))
        print(f"not listed (--all lists them): {why}")
    return 0
