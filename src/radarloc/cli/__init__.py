"""Command-line interface: ``radarloc`` and ``python -m radarloc``.

The parser imports nothing heavy (``radarloc --help`` answers at once); each command imports
what it needs when it runs. Exit codes: 0 ok, 2 bad input (one line naming the option or
value and what is allowed), 1 an unexpected failure (with its traceback), 130 / 143
interrupted by SIGINT / SIGTERM.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import textwrap
import time
from collections.abc import Sequence

from .. import __version__
from ..errors import RadarlocError
from . import _options as opt
from ._reproduce import REPRODUCTIONS, cmd_reproduce
from ._reproduce import reproductions as _reproductions  # noqa: F401 (tests)

__all__ = ["main", "entry"]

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
#: Set when an interruption arrived inside an extension module's import (see :func:`entry`).
_HARD_EXIT: list[bool] = []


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


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning as one line a user reads: ``radarloc: warning: MESSAGE``."""
    from ._text import safe

    print(f"radarloc: warning: {safe(str(message))}", file=sys.stderr if file is None else file)


def _kernel_note(args: argparse.Namespace) -> None:
    """One line when numba is installed but the compiled kernels are not built here."""
    import warnings

    from .. import _accel

    warnings.filterwarnings("ignore", category=_accel.KernelsNotBuiltWarning)
    if _accel.mode() != "auto" or not _accel.installed() or getattr(args, "quiet", False):
        return
    st = _accel.status()
    if st["state"] == "not built":
        _status(args, "radarloc: note: compiled kernels not built for this machine yet: numpy "
                "paths (same results, slower); `radarloc compile` builds them once")
    elif st["state"] != "ok":
        _status(args, f"radarloc: note: compiled kernels {st['state']} here ({st['reason']}): "
                "numpy paths used")


def _cmd_demo(args: argparse.Namespace) -> int:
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


def _cmd_run(args: argparse.Namespace) -> int:
    from ._run import cmd_run

    return cmd_run(args)


def _cmd_calibrate(args: argparse.Namespace) -> int:
    from ._record import cmd_calibrate

    return cmd_calibrate(args)


def _cmd_tof(args: argparse.Namespace) -> int:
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


def _cmd_sweep(args: argparse.Namespace) -> int:
    from ._sweep import cmd_sweep

    return cmd_sweep(args)


def _cmd_validate(args: argparse.Namespace) -> int:
    from ..io import load_scenario

    sc = load_scenario(args.file)
    kind = type(sc.waveform).__name__
    print(
        f"{args.file}: ok ({len(sc.scene.sensors)} sensors, {len(sc.scene.scatterers)} "
        f"scatterers, {kind} waveform, pipeline {sc.pipeline.estimator}/"
        f"{sc.pipeline.association}/{sc.pipeline.height})"
    )
    return 0


def _cmd_compile(args: argparse.Namespace) -> int:
    from .. import _accel

    if args.status:
        st = _accel.status()
    elif _accel.mode() == "off" or not _accel.installed():
        st = _accel.status()
        print(f"radarloc compile: nothing to build ({st['reason']}; the numpy paths run)")
        return 0
    else:
        print(
            f"radarloc compile: building and checking the compiled kernels in "
            f"{_accel.cache_dir()} (once per machine and version; a minute or two) ...",
            flush=True,
        )
        st = _accel.build(progress=lambda line: _status(args, "  " + line))
    for k in ("state", "reason", "mode", "numba", "cpu", "cache"):
        print(f"{k:>7}: {st[k]}")
    return 0 if st["state"] in ("ok", "no numba", "off") or args.status else 1


class _Parser(argparse.ArgumentParser):
    """argparse, with errors on one line: ``radarloc CMD: error: ... (see --help)``."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


class _Help(argparse.ArgumentDefaultsHelpFormatter):
    """Defaults shown by argparse, except where there is none to show (None, a flag)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        if action.default is None or action.default is False:
            return action.help or ""
        return super()._get_help_string(action)


class _RawHelp(_Help, argparse.RawDescriptionHelpFormatter):
    """:class:`_Help`, with the description kept as written (a list)."""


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


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="radarloc",
        formatter_class=_Help,
        description=(
            "Automotive radar localization: where is that object, how high is it, and is it "
            "real or a ghost? Lengths are in metres, frequencies in GHz on the command line."
        ),
    )
    p.add_argument("--version", action="version", version=f"radarloc {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    def command(name: str, help: str, description: str | None = None, *, raw: bool = False):
        fmt = _RawHelp if raw else _Help
        return sub.add_parser(name, help=help, description=description or help, formatter_class=fmt)

    quiet = {"action": "store_true", "help": "no progress lines on stderr"}
    seed = {"type": opt.seed, "metavar": "SEED", "help": f"seed of the noise (0 to {opt.SEED_MAX})"}

    d = command("demo", "locate a few targets from three sensors with every method")
    d.add_argument("--seed", default=0, **seed)
    d.add_argument(
        "--bandwidth-ghz",
        type=opt.bounded_float(0.0, 1000.0, unit="GHz", lo_open=True),
        default=4.0,
        help="effective bandwidth in GHz",
    )
    d.add_argument("--format", choices=("table", "json"), default="table",
                   help="what to print: the table (lengths in m and mm) or JSON (metres)")
    d.set_defaults(func=_cmd_demo)

    run = command(
        "run",
        "the main job: data -> labelled objects (built-in scene, a scenario or a file)",
        "Locate objects: simulate the built-in scene (no arguments) or a scenario TOML, or "
        "process recorded data (--data). Prints the objects beside the truth and writes "
        "results.json, objects.csv, objects.png and manifest.json (written last: which run "
        "made the folder, every file's checksum) to --out. Positions: x cross-range, y "
        "range, z height, metres.",
    )
    run.add_argument(
        "scenario", nargs="?", default=None,
        help="scenario TOML (docs/scenario.md); omit for the built-in scene",
    )
    run.add_argument(
        "--data",
        default=None,
        help="recorded data instead of a simulation: .npz / .h5 (radarloc layout) or a TI "
        "DCA1000 .bin capture (with --radar-config, or a scenario giving its waveform and "
        "tx/rx antennas)",
    )
    run.add_argument(
        "--radar-config", action="append", default=None, metavar="FILE",
        help="the radar's TI configuration for a .bin capture: an mmWave SDK profile .cfg or "
        "an mmWave Studio .mmwave.json (repeat to add the capture's .setup.json). Every frame "
        "is processed, needing no scenario: objects.jsonl, objects.csv, summary.json",
    )
    capture_options(run)
    run.add_argument(
        "--sensor-height", type=opt.bounded_float(0.0, 100.0, unit="m", lo_open=True),
        default=None, metavar="M",
        help="mounting height of the radar above the ground, metres: multipath heights need "
        "it; without it a capture's detections are listed with range, direction and velocity",
    )
    run.add_argument(
        "--frame-budget-ms", type=opt.frame_budget, default=None, metavar="MS",
        help="time a capture's frame may spend on heights: ms, 'frame' (the profile's frame "
        "period) or 'off' (no limit, the default: the same numbers on any machine); what a "
        "budget leaves unsearched is reported ambiguous, with no height",
    )
    run.add_argument(
        "--frames", type=opt.frame_range, default=None, metavar="START:STOP",
        help="frames to process (0-based, STOP excluded; either may be left out)",
    )
    run.add_argument(
        "--workers", type=opt.bounded_int(1, 1024), default=None,
        help="process frames on an embedded Dask LocalCluster of this many workers",
    )
    run.add_argument(
        "--scheduler", default=None, metavar="ADDRESS",
        help="process frames on an existing Dask scheduler, tcp://HOST:PORT",
    )
    run.add_argument(
        "--netcdf", action="store_true",
        help="also write objects.nc (xarray / NetCDF-4, CF units) with --radar-config",
    )
    run.add_argument(
        "--allow-external-data",
        action="store_true",
        help="let an HDF5 file's samples come from other files (external links, external or "
        "virtual storage); refused by default: radarloc reads only the file it is given",
    )
    run.add_argument(
        "--drop-partial",
        action="store_true",
        help="drop a trailing incomplete frame of a DCA1000 capture instead of failing",
    )
    run.add_argument("--out", "--output", default="radarloc-out", help="output folder")
    run.add_argument(
        "--force", action="store_true",
        help="overwrite an output folder that holds another run's results",
    )
    run.add_argument(
        "--seed", default=None,
        **{**seed, "help": "seed of the noise (0 to 2^63 - 1); overrides a scenario's "
           "[simulation] seed; the built-in scene's default is 0"},
    )
    run.add_argument(
        "--format", choices=("table", "json", "csv"), default="table",
        help="what to print on stdout; the files are written either way",
    )
    run.add_argument("--quiet", "-q", **quiet)
    run.add_argument(
        "--verbose", "-v", action="store_true",
        help="list every profile command that does not change the capture (one line each)",
    )
    run.set_defaults(func=_cmd_run)

    cal = command(
        "calibrate",
        "channel phases, gains and range bias of a TI radar from a corner-reflector capture",
        "Measure each virtual channel's calibration factor and the range bias from a DCA1000 "
        "capture of a corner reflector at a known range and angle, and print the mmWave SDK "
        "line (compRangeBiasAndRxChanPhase) that applies them: add it to the profile, and "
        "radarloc run --radar-config uses it.",
    )
    cal.add_argument("--data", required=True, help="the DCA1000 capture of the reflector (.bin)")
    cal.add_argument(
        "--radar-config", action="append", required=True, metavar="FILE",
        help="the radar's TI configuration (.cfg, or .mmwave.json [+ .setup.json])",
    )
    capture_options(cal)
    cal.add_argument(
        "--target-range", required=True, metavar="M",
        type=opt.bounded_float(0.0, 1e4, unit="m", lo_open=True),
        help="the reflector's range from the radar, metres",
    )
    cal.add_argument(
        "--target-angle", default=0.0, metavar="DEG",
        type=opt.bounded_float(-90.0, 90.0, unit="deg"),
        help="the reflector's azimuth, degrees (0: boresight)",
    )
    cal.add_argument(
        "--search", default=0.5, metavar="M",
        type=opt.bounded_float(0.0, 100.0, unit="m", lo_open=True),
        help="the reflector is the strongest echo within this many metres of --target-range",
    )
    cal.add_argument(
        "--frames", type=opt.frame_range, default=None, metavar="START:STOP",
        help="frames to use (0-based, STOP excluded)",
    )
    cal.add_argument("--format", choices=("table", "json"), default="table",
                     help="what to print on stdout")
    cal.add_argument("--out", default=None, metavar="FILE.json", help="also write the JSON here")
    cal.set_defaults(func=_cmd_calibrate)

    tof = command("tof", "time of flight of every S-parameter of a Touchstone file")
    tof.add_argument("file", help=".s1p / .s2p / .snp file (uniform frequency grid)")
    tof.add_argument("--method", default="prony", choices=ESTIMATOR_NAMES, help="estimator")
    tof.add_argument(
        "--order", type=opt.order, default="mdl", help="echoes per channel (1-1000), mdl or aic"
    )
    tof.add_argument(
        "--waveguide-cutoff-ghz", type=opt.bounded_float(0.0, 1000.0, unit="GHz", lo_open=True),
        default=None, metavar="GHZ",
        help="the measurement is in a waveguide of this cut-off (WR-10: 59.01): its dispersion "
        "is removed, delays are free-space equivalents",
    )
    tof.add_argument(
        "--threshold-db", type=opt.bounded_float(0.0, 400.0, unit="dB", lo_open=True),
        default=None, metavar="DB", help="list only echoes within DB of the strongest",
    )
    tof.add_argument(
        "--format", choices=("table", "json"), default="table",
        help="what to print: the table, or JSON (delays in s, distances in m)",
    )
    tof.add_argument(
        "--all", action="store_true",
        help="also list the echoes flagged below-noise, below-threshold, unphysical or "
        "window-edge",
    )
    tof.set_defaults(func=_cmd_tof)

    sw = command(
        "sweep",
        "Monte Carlo parameter sweep (embedded Dask cluster or an existing scheduler)",
        "Run a sweep TOML (docs/sweeps.md): a grid of study parameters x trials. Finished "
        "tasks are kept in --out/tasks, so an interrupted sweep re-run with the same --out "
        "computes only what is missing; results go to --out/sweep.nc and sweep.csv.",
    )
    sw.add_argument("spec", nargs="?", default=None, help="sweep TOML file")
    sw.add_argument("--out", "--output", default="radarloc-sweep", help="output folder")
    sw.add_argument(
        "--scheduler",
        default="auto",
        help="auto (in-process for one task, else a LocalCluster), inprocess, local, or a "
        "Dask scheduler address tcp://HOST:PORT",
    )
    sw.add_argument(
        "--workers", type=opt.bounded_int(1, 1024), default=None,
        help="LocalCluster workers (default: the machine's cores)",
    )
    sw.add_argument(
        "--retries", type=opt.bounded_int(0, 100), default=2, help="retries of a failing task"
    )
    sw.add_argument("--list", action="store_true", help="list the studies and their parameters")
    sw.add_argument(
        "--format", choices=("table", "json"), default="table",
        help="what to print: the table (units in the headers) or JSON",
    )
    sw.add_argument(
        "--plot", action="store_true",
        help="also write sweep.png: --metric against the grid's numeric parameter",
    )
    sw.add_argument("--metric", default=None,
                    help="the metric --plot draws (default: the study's first)")
    sw.add_argument("--quiet", "-q", **quiet)
    sw.set_defaults(func=_cmd_sweep)

    v = command("validate", "check a scenario TOML file without running it")
    v.add_argument("file", help="scenario TOML")
    v.set_defaults(func=_cmd_validate)

    r = command(
        "reproduce",
        "reproduce a paper's table or figure by simulation (or all of them)",
        textwrap.fill(
            "Print a paper's result beside ours; --out writes NAME.csv and NAME.png (and a "
            "manifest). 'all' runs every one and writes to --out (radarloc-reproduce if not "
            "given).",
            88,
        )
        + "\n\n"
        + "\n".join(f"  {k}: {v}" for k, v in REPRODUCTIONS.items()),
        raw=True,
    )
    r.add_argument("name", choices=[*REPRODUCTIONS, "all"], metavar="NAME",
                   help="a reproduction (listed above) or all")
    r.add_argument(
        "--estimates",
        type=opt.bounded_int(1, 1_000_000),
        default=None,
        help="Monte Carlo size: estimates per cell (laribi-table1, default 10), scenes per "
        "size (rabe-fig8, default 20), sweeps per point (shishanov-fig9/10: 100, fig12: 20)",
    )
    r.add_argument("--seed", default=0, **seed)
    r.add_argument("--out", "--output", default=None, help="folder for NAME.csv + NAME.png")
    r.add_argument("--force", action="store_true", help="overwrite another run's output folder")
    r.add_argument(
        "--snr-db",
        type=opt.bounded_float(-50.0, 150.0, unit="dB"),
        default=None,
        help="per-sample SNR in dB (laribi-table1: direct echo at 5 m, default from the radar "
        "equation, 22.7 dB; simulated stack figures: per frequency point, default 30)",
    )
    r.add_argument("--format", choices=("table", "json"), default="table",
                   help="what to print: the paper's table beside ours, or its rows as JSON")
    r.add_argument("--quiet", "-q", **quiet)
    r.set_defaults(func=cmd_reproduce)

    c = command(
        "compile",
        "build and self-test the compiled kernels (numba) for this machine",
        "Compile every kernel once for this machine and radarloc version, and check each "
        "against its numpy path in a child process (a crash there cannot take radarloc "
        "down). Until this has passed, radarloc runs its numpy paths (RADARLOC_NUMBA=auto).",
    )
    c.add_argument("--status", action="store_true", help="only show the kernels' state")
    c.add_argument("--quiet", "-q", **quiet)
    c.set_defaults(func=_cmd_compile)
    return p


class _Terminated(BaseException):
    """SIGTERM, turned into an exception so that ``finally`` blocks and temp-file cleanup run."""


def _on_sigterm(signum, frame):  # pragma: no cover - exercised by a subprocess test
    raise _Terminated()


def _interruption(exc: BaseException) -> BaseException | None:
    """The KeyboardInterrupt / SIGTERM behind ``exc``, if one caused it.

    A signal that lands while a C extension initialises (matplotlib's ft2font, say) comes
    back as an ``ImportError: initialization failed`` whose cause is the interruption.
    """
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, (KeyboardInterrupt, _Terminated)):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return None


#: Commands whose work repays loading the compiled kernels (numba's import and the cached
#: code take about half a second; a frame of the built-in scene is then ~60 ms faster), so
#: the others (one frame, a few fixes or sweeps) run the numpy paths and start faster.
_KERNEL_COMMANDS = ("sweep", "reproduce")


def _repays_kernels(args: argparse.Namespace) -> bool:
    """A sweep, a reproduction, or every frame of a recording (run --radar-config)."""
    return args.command in _KERNEL_COMMANDS or getattr(args, "radar_config", None) is not None


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code.

    0 ok, 2 bad input (a radarloc error: the message names the value), 1 an unexpected
    failure (with its traceback), 130 / 143 interrupted by SIGINT / SIGTERM. Output files are
    written atomically, so an interruption leaves every file either as it was or complete.
    """
    import signal
    import threading
    import warnings

    parser = _parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    _WRITTEN.clear()
    old = None
    if threading.current_thread() is threading.main_thread():
        old = signal.signal(signal.SIGTERM, _on_sigterm)
    from .. import _accel

    kernels = _accel.enabled
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning  # restored when the block ends
            if _repays_kernels(args):
                _kernel_note(args)
            else:
                _accel.enabled = False
            # One BLAS thread: per-frame linear algebra is small, and OpenBLAS's threads
            # only add synchronisation to it (truncated SVDs slow down many times). Set for
            # this call only.
            from threadpoolctl import threadpool_limits

            with threadpool_limits(limits=1, user_api="blas"):
                return int(args.func(args))
    except RadarlocError as exc:
        print(f"radarloc: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `radarloc ... | head`: the reader left, not an error
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except (KeyboardInterrupt, _Terminated) as exc:
        return _interrupted(exc)
    except Exception as exc:
        cause = _interruption(exc)
        if cause is not None:  # an interruption an extension's import turned into an error
            _HARD_EXIT.append(True)
            return _interrupted(cause)
        import traceback

        traceback.print_exc()
        print(
            "radarloc: internal error (a bug: please report it with the command and the "
            "traceback above)",
            file=sys.stderr,
        )
        return 1
    finally:
        _accel.enabled = kernels
        if old is not None:
            signal.signal(signal.SIGTERM, old)


def _interrupted(exc: BaseException) -> int:
    done = ", ".join(_WRITTEN) if _WRITTEN else "no files"
    print(
        f"radarloc: interrupted; completed and written: {done}; every other output file "
        "is as it was before this run",
        file=sys.stderr,
    )
    return 143 if isinstance(exc, _Terminated) else 130


def entry() -> None:  # pragma: no cover - the console script; exercised by subprocess tests
    """The ``radarloc`` command: :func:`main`, then exit with its code.

    After an interruption inside an extension module's initialisation the half-initialised
    module can abort the interpreter's shutdown (SIGABRT instead of 130/143): then the
    process exits at once, output files already final or untouched and streams flushed.
    """
    code = main()
    if _HARD_EXIT:
        import os

        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":  # pragma: no cover
    entry()
