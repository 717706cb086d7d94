"""Command-line interface: ``radarloc`` and ``python -m radarloc``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from . import __version__
from .errors import RadarlocError

__all__ = ["main"]


def _cmd_demo(args: argparse.Namespace) -> int:
    from .demo import DEMO_SENSORS, trilateration_demo

    rows = trilateration_demo(rng=args.seed, bandwidth=args.bandwidth_ghz * 1e9)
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


def _reproductions() -> dict:
    """Map name -> (description, runner(args) -> result with format(), csv(), plot(ax))."""
    from .reproduce import laribi_table1, rabe2009
    from .reproduce import shishanov2019 as s

    def snr(args, default):
        return default if args.snr_db is None else args.snr_db

    def est(args, default):
        return default if args.estimates is None else args.estimates

    return {
        "shishanov-fig2": (
            "000 Fig 2: height resolution vs range (4, 8, 16 GHz; eq 2 and exact)",
            lambda a: s.fig2(),
        ),
        "shishanov-fig6": ("000 Fig 6: RMSE vs sensor spacing, four methods", lambda a: s.fig6()),
        "shishanov-fig9": (
            "000 Fig 9: RMSE vs spacing, theory and simulated sweeps (--estimates sweeps)",
            lambda a: s.fig9(samples=est(a, 100), rng=a.seed, progress=_steps(a, "fig9")),
        ),
        "shishanov-fig10": (
            "000 Fig 10: RMSE vs bandwidth, theory and simulated sweeps (--estimates sweeps)",
            lambda a: s.fig10(samples=est(a, 100), rng=a.seed, progress=_steps(a, "fig10")),
        ),
        "shishanov-fig11": ("000 Fig 11: RMSE vs cross-range", lambda a: s.fig11()),
        "shishanov-fig12": (
            "000 Fig 12: estimated vs true height at 5 m (simulated stack)",
            lambda a: s.fig12(
                snr_db=snr(a, 30.0), samples=est(a, 20), rng=a.seed, progress=_steps(a, "fig12")
            ),
        ),
        "shishanov-table1": (
            "000 Table I: a mannequin's 2 reflection points, both methods (simulated)",
            lambda a: s.mannequin_table("I", snr_db=snr(a, 30.0), rng=a.seed),
        ),
        "shishanov-table2": (
            "000 Table II: a dressed mannequin's 5 reflection points (simulated)",
            lambda a: s.mannequin_table("II", snr_db=snr(a, 30.0), rng=a.seed),
        ),
        "laribi-table1": (
            "001 Table 1: multipath height errors, paper's method and ours (--estimates a cell)",
            lambda a: laribi_table1(
                estimates=est(a, 10), snr_db=a.snr_db, rng=a.seed, progress=_steps(a, "cells")
            ),
        ),
        "rabe-fig3": ("002 Fig 3: ambiguity area vs position", lambda a: s.rabe_fig3()),
        "rabe-fig7": (
            "002 Fig 7: the 8-scatterer scene through every association algorithm",
            lambda a: rabe2009.fig7(snr_db=snr(a, 35.0), rng=a.seed),
        ),
        "rabe-fig8": (
            "002 Fig 8: ghosts kept and F1 vs number of scatterers (--estimates scenes a size)",
            lambda a: rabe2009.fig8(
                trials=est(a, 20), snr_db=snr(a, 35.0), rng=a.seed, progress=_steps(a, "sizes")
            ),
        ),
    }


def _cmd_reproduce(args: argparse.Namespace) -> int:
    import time

    table = _reproductions()
    names = list(table) if args.name == "all" else [args.name]
    if args.name == "all" and args.out is None:
        args.out = "radarloc-reproduce"
    t_all = time.perf_counter()
    for k, name in enumerate(names):
        t0 = time.perf_counter()
        if len(names) > 1:
            _status(args, f"[{k + 1}/{len(names)}] {name} ...")
        res = table[name][1](args)
        text = res.format(every=max(1, res.x.size // 12)) if hasattr(res, "x") else res.format()
        print(text)
        if args.out:
            _save_result(res, args.out, name)
        if len(names) > 1:
            print()
            _status(args, f"[{k + 1}/{len(names)}] {name} done in {time.perf_counter() - t0:.1f} s")
    if len(names) > 1:
        _status(args, f"all {len(names)} reproductions in {time.perf_counter() - t_all:.0f} s")
    return 0


def _steps(args: argparse.Namespace, what: str):
    """``progress(done, total)`` for a reproduction: the bar of `_progress_bar`, timed here."""
    import time

    bar, t0 = _progress_bar(args, "  " + what, unit="steps"), time.perf_counter()
    return lambda done, total: bar(done, total, time.perf_counter() - t0)


def _status(args: argparse.Namespace, text: str) -> None:
    """A progress line on stderr, unless --quiet."""
    if not getattr(args, "quiet", False):
        print(text, file=sys.stderr, flush=True)


def _png(draw) -> bytes:
    """Render ``draw(ax)`` on a fresh 6 x 4 in figure with matplotlib's Agg backend."""
    import io as _io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    draw(ax)
    fig.tight_layout()
    buf = _io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    return buf.getvalue()


def _save_result(res, out: str, name: str) -> None:
    """Write ``name.csv`` and ``name.png`` of a reproduction into ``out`` (atomically)."""
    from pathlib import Path

    from .io.results import atomic_write, atomic_write_bytes

    folder = Path(out)
    csv = atomic_write(folder / f"{name}.csv", res.csv())
    png = atomic_write_bytes(folder / f"{name}.png", _png(lambda ax: res.plot(ax=ax)))
    _WRITTEN.extend([str(csv), str(png)])
    print(f"wrote {csv} and {png}")


def _table(title: str, objs, truth_labels, truth_pos) -> list[str]:
    import numpy as np

    def num(v: float, w: int) -> str:
        return f"{v:{w}.3f}" if np.isfinite(v) else f"{'-':>{w}}"

    lines = [
        title,
        f"{'#':>2} {'x m':>7} {'range m':>8} {'height m':>9} {'sigma h mm':>10}  "
        f"{'label':<9} {'traversable':<11}  nearest truth",
        "-" * 82,
    ]
    for i in range(len(objs)):
        x, y, z = objs.positions[i]
        sz = objs.covariance[i, 2, 2]
        sz = f"{np.sqrt(sz) * 1e3:10.1f}" if np.isfinite(sz) else f"{'-':>10}"
        near = "-"
        if len(truth_pos):
            dx = truth_pos[:, 0] - x if np.isfinite(x) else 0.0
            dz = truth_pos[:, 2] - z if np.isfinite(z) else 0.0
            k = int(np.argmin(np.sqrt(dx**2 + (truth_pos[:, 1] - y) ** 2 + dz**2)))
            near = (
                f"{truth_labels[k]} ({truth_pos[k, 0]:.2f}, {truth_pos[k, 1]:.2f}, "
                f"{truth_pos[k, 2]:.2f}) m"
            )
        lines.append(
            f"{i:>2} {num(x, 7)} {num(y, 8)} {num(z, 9)} {sz}  {objs.label[i]:<9} "
            f"{objs.traversable[i]:<11}  {near}"
        )
    return lines + [""]


def _load_data(args, scenario):
    """Recorded data named by --data: .npz / .h5 (self-describing) or a DCA1000 .bin."""
    from pathlib import Path

    from .errors import ValidationError
    from .io import load_hdf5, load_npz, read_dca1000
    from .waveform import FMCW

    path = Path(args.data)
    ext = path.suffix.lower()
    if ext == ".npz":
        return load_npz(path)
    if ext in (".h5", ".hdf5"):
        return load_hdf5(path)
    if ext == ".bin":
        if scenario is None or not isinstance(scenario.waveform, FMCW):
            raise ValidationError(
                f"{path}: a DCA1000 capture has no header; give a scenario TOML with its FMCW "
                "waveform and the antennas as sensors with role 'tx' and 'rx'"
            )
        sensors = scenario.scene.sensors
        tx = [s.position for s in sensors if s.role == "tx"]
        rx = [s.position for s in sensors if s.role == "rx"]
        if not tx or not rx:
            raise ValidationError(
                f"{path}: the scenario must list the capture's antennas as sensors with role "
                f"'tx' and 'rx' (got roles {[s.role for s in sensors]})"
            )
        return read_dca1000(
            path,
            waveform=scenario.waveform,
            tx_positions=tx,
            rx_positions=rx,
            device=args.device,
            adc_bits=args.adc_bits,
            partial="drop" if args.drop_partial else "error",
        )
    raise ValidationError(f"{path}: unknown data format {ext!r}; expected .npz, .h5 or .bin")


def _cmd_run(args: argparse.Namespace) -> int:
    from pathlib import Path

    import numpy as np

    from .io import objects_csv, results_json, write_objects_csv, write_results_json
    from .pipeline import ObjectList, Pipeline
    from .scenario import builtin_pipelines, builtin_scene

    sections = []  # (title, objects, truth labels, truth positions)
    sc = None
    if args.scenario is not None:
        from .io import load_scenario, simulate_scenario

        sc = load_scenario(args.scenario)
    if args.data is not None:
        from .data import SweepData

        data = _load_data(args, sc)
        objs = Pipeline(sc.pipeline if sc is not None else None).run(data)
        frames = int((data.s if isinstance(data, SweepData) else data.samples).shape[0])
        if frames > 1:  # said even with --quiet: the user's other frames were not used
            print(
                f"radarloc run: {args.data} holds {frames} frames; the object list is of the "
                "first (processing every frame is not implemented yet)",
                file=sys.stderr,
                flush=True,
            )
        header = f"radarloc run: {args.data} ({data.positions.shape[0]} sensors)"
        labels, truth = (), np.zeros((0, 3))
        if sc is not None and len(sc.scene.scatterers):
            labels, truth = sc.scene.scatterers.labels, sc.scene.scatterers.positions
        sections.append(("Objects:", objs, labels, truth))
        meta = {
            "data": str(args.data),
            "scene": None if sc is None else str(args.scenario),
            "frame": 0,
            "frames_in_data": frames,
        }
    elif sc is not None:
        _status(args, f"simulating {args.scenario} ...")
        objs = Pipeline(sc.pipeline).run(simulate_scenario(sc))
        header = (
            f"radarloc run: {args.scenario} ({len(sc.scene.sensors)} sensors, "
            f"{len(sc.scene.scatterers)} scatterers)"
        )
        sections.append(
            ("Objects:", objs, sc.scene.scatterers.labels, sc.scene.scatterers.positions)
        )
        meta = {"scene": str(args.scenario), "seed": sc.seed}
    else:
        _status(args, "simulating the built-in scene ...")
        scene = builtin_scene(rng=args.seed)
        stack_pipe, radar_pipe = builtin_pipelines()
        stack = stack_pipe.run(scene.sweep_data)
        radar = radar_pipe.run(scene.fmcw_data)
        header = (
            "radarloc run: built-in scene (three 300 GHz transceivers stacked at 0.45/0.63/0.81 "
            "m, 2-18 GHz; a 77 GHz FMCW radar at 0.56 m)"
        )
        t = scene.truth
        sections.append(
            (
                "Vertical stack (000 trilateration, radarloc association):",
                stack,
                t["stack"]["labels"],
                t["stack"]["positions"],
            )
        )
        sections.append(
            (
                "77 GHz radar (001 multipath, exact height):",
                radar,
                t["radar"]["labels"],
                t["radar"]["positions"],
            )
        )
        meta = {"scene": "builtin", "seed": args.seed}
    both = ObjectList.concat(*(sec[1] for sec in sections))
    truth_all = np.vstack([np.reshape(sec[3], (-1, 3)) for sec in sections])
    out = Path(args.out)
    j = write_results_json(out / "results.json", both, meta=meta)
    _WRITTEN.append(str(j))
    c = write_objects_csv(out / "objects.csv", both)
    _WRITTEN.append(str(c))
    fig = _figure(out / "objects.png", both, truth_all)
    _WRITTEN.append(str(fig))
    if args.format == "json":
        sys.stdout.write(results_json(both, meta=meta))
    elif args.format == "csv":
        sys.stdout.write(objects_csv(both))
    else:
        print(header + "\n")
        for title, objs, labels, truth in sections:
            for line in _table(title, objs, labels, np.reshape(truth, (-1, 3))):
                print(line)
    _status(args, f"wrote {j}, {c} and {fig}")
    return 0


def _figure(path, objects, truth):
    """Save the object list beside the truth as a PNG (matplotlib's Agg backend)."""
    from .io.results import atomic_write_bytes
    from .plotting import plot_objects

    def draw(ax):
        plot_objects(objects, truth=truth, ax=ax)
        ax.set_title("radarloc run: objects (colour = traversability) and truth (+)")

    return atomic_write_bytes(path, _png(draw))


def _cmd_tof(args: argparse.Namespace) -> int:
    import numpy as np

    from .constants import C
    from .io import read_touchstone
    from .spectral import sweep_delays

    data = read_touchstone(args.file)
    order = args.order if args.order in ("mdl", "aic") else int(args.order)
    print(
        f"{args.file}: {data.sweep.points} points, {data.sweep.start / 1e9:g}-"
        f"{data.sweep.stop / 1e9:g} GHz, method {args.method}, order {args.order}"
    )
    print(f"{'S':>4} {'delay ns':>10} {'path m':>9} {'|a|':>10}")
    for p, (tx, rx) in enumerate(data.pairs):
        r = sweep_delays(data.s[0, p], data.sweep, method=args.method, order=order)
        for k in np.argsort(np.where(r.valid, r.delays, np.inf)):
            if r.valid[k]:
                print(
                    f"S{rx + 1}{tx + 1} {r.delays[k] * 1e9:10.4f} {r.delays[k] * C:9.4f} "
                    f"{abs(r.amplitudes[k]):10.3e}"
                )
    return 0


def _progress_bar(args: argparse.Namespace, what: str, unit: str = "tasks"):
    """``progress(done, total, elapsed)`` printing a bar with the time left on stderr."""
    tty = sys.stderr.isatty()

    def show(done: int, total: int, elapsed: float) -> None:
        if getattr(args, "quiet", False):
            return
        frac = done / total if total else 1.0
        left = elapsed / max(frac, 1e-9) * (1 - frac) if done else float("nan")
        bar = "#" * int(24 * frac)
        line = (
            f"{what}: [{bar:<24}] {done}/{total} {unit}, {elapsed:.1f} s, ~{left:.1f} s left"
            if left == left
            else f"{what}: {done}/{total} {unit}"
        )
        if tty:
            print("\r" + line, end="\n" if done == total else "", file=sys.stderr, flush=True)
        elif done == total or done % max(1, total // 10) == 0:
            print(line, file=sys.stderr, flush=True)

    return show


def _cmd_sweep(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from .analysis.sweep import STUDIES, run_sweep
    from .io.sweep import SweepStore, load_sweep_spec, save_sweep

    if args.list:
        for name, st in STUDIES.items():
            print(f"{name}: {st.doc}")
            for k, v in st.params.items():
                print(f"    {k} = {v!r}")
            print(f"    metrics: {', '.join(st.metrics)}\n")
        return 0
    if args.spec is None:
        from .errors import ValidationError

        raise ValidationError("give a sweep TOML file (or --list to see the studies)")
    spec = load_sweep_spec(args.spec)
    out = Path(args.out)
    store = SweepStore(out, spec)
    n_tasks = len(spec.tasks())
    have = len(store.keys())
    _status(
        args,
        f"sweep {args.spec}: study {spec.study}, {'x'.join(map(str, spec.shape))} points x "
        f"{spec.trials} trials = {n_tasks} tasks ({have} already done in {out})",
    )
    ds = run_sweep(
        spec,
        store=store,
        scheduler=args.scheduler,
        workers=args.workers,
        retries=args.retries,
        progress=_progress_bar(args, "sweep"),
    )
    nc = save_sweep(ds, out / "sweep.nc")
    csv = save_sweep(ds, out / "sweep.csv")
    _WRITTEN.extend([str(nc), str(csv)])
    df = ds.to_dataframe()
    with __import__("pandas").option_context("display.width", 160, "display.max_rows", 60):
        print(df.to_string(float_format=lambda v: f"{v:.4g}"))
    fails = json.loads(ds.attrs["failures"])
    print(
        f"\n{ds.attrs['tasks_computed']} tasks computed, {ds.attrs['tasks_reused']} reused, "
        f"{len(fails)} failed; wrote {nc} and {csv}"
    )
    for f in fails:
        print(
            f"failed: point {f['point']} chunk {f['chunk']} {f['params']}: {f['error']}",
            file=sys.stderr,
        )
    return 1 if fails else 0


def _cmd_validate(args: argparse.Namespace) -> int:
    from .io import load_scenario

    sc = load_scenario(args.file)
    kind = type(sc.waveform).__name__
    print(
        f"{args.file}: ok ({len(sc.scene.sensors)} sensors, {len(sc.scene.scatterers)} "
        f"scatterers, {kind} waveform, pipeline {sc.pipeline.estimator}/"
        f"{sc.pipeline.association}/{sc.pipeline.height})"
    )
    return 0


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="radarloc",
        description=(
            "Automotive radar localization: where is that object, how high is it, and is it "
            "real or a ghost? Lengths are in metres, frequencies in GHz on the command line."
        ),
    )
    p.add_argument("--version", action="version", version=f"radarloc {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    d = sub.add_parser("demo", help="locate a few targets from three sensors with every method")
    d.add_argument("--seed", type=int, default=0, help="seed of the range noise (default 0)")
    d.add_argument(
        "--bandwidth-ghz", type=float, default=4.0, help="effective bandwidth in GHz (default 4)"
    )
    d.set_defaults(func=_cmd_demo)
    run = sub.add_parser(
        "run",
        help="the main job: data -> labelled objects (built-in scene, a scenario or a file)",
        description="Locate objects: simulate the built-in scene (no arguments) or a scenario "
        "TOML, or process recorded data (--data). Prints the objects beside the truth and "
        "writes results.json, objects.csv and objects.png to --out. Positions: x cross-range, "
        "y range, z height, metres.",
    )
    run.add_argument(
        "scenario",
        nargs="?",
        default=None,
        help="scenario TOML (docs/scenario.md); omit for the built-in scene",
    )
    run.add_argument(
        "--data",
        default=None,
        help="recorded data instead of a simulation: .npz / .h5 (radarloc layout) or a TI "
        "DCA1000 .bin capture (needs the scenario for its waveform and tx/rx antennas)",
    )
    run.add_argument(
        "--device",
        default="xwr18xx",
        help="DCA1000 lane layout: xwr16xx/18xx/68xx (default xwr18xx) or xwr12xx/14xx",
    )
    run.add_argument("--adc-bits", type=int, default=16, help="DCA1000 ADC bits (default 16)")
    run.add_argument(
        "--drop-partial",
        action="store_true",
        help="drop a trailing incomplete frame of a DCA1000 capture instead of failing",
    )
    run.add_argument(
        "--out", "--output", default="radarloc-out", help="output folder (default radarloc-out)"
    )
    run.add_argument("--seed", type=int, default=0, help="seed of the noise (default 0)")
    run.add_argument(
        "--format",
        choices=("table", "json", "csv"),
        default="table",
        help="what to print on stdout (default table); the files are written either way",
    )
    run.add_argument("--quiet", "-q", action="store_true", help="no progress lines on stderr")
    run.set_defaults(func=_cmd_run)
    tof = sub.add_parser("tof", help="time of flight of every S-parameter of a Touchstone file")
    tof.add_argument("file", help=".s1p / .s2p / .snp file (uniform frequency grid)")
    tof.add_argument("--method", default="prony", help="spectral estimator (default prony)")
    tof.add_argument("--order", default="mdl", help="echoes per channel, or mdl/aic (default mdl)")
    tof.set_defaults(func=_cmd_tof)
    sw = sub.add_parser(
        "sweep",
        help="Monte Carlo parameter sweep (embedded Dask cluster or an existing scheduler)",
        description="Run a sweep TOML (docs/sweeps.md): a grid of study parameters x trials. "
        "Finished tasks are kept in --out/tasks, so an interrupted sweep re-run with the same "
        "--out computes only what is missing; results go to --out/sweep.nc and sweep.csv.",
    )
    sw.add_argument("spec", nargs="?", default=None, help="sweep TOML file")
    sw.add_argument("--out", "--output", default="radarloc-sweep", help="output folder")
    sw.add_argument(
        "--scheduler",
        default="auto",
        help="auto (default: in-process for one task, else a LocalCluster), inprocess, local, "
        "or a Dask scheduler address tcp://HOST:PORT",
    )
    sw.add_argument("--workers", type=int, default=None, help="LocalCluster workers (cores)")
    sw.add_argument("--retries", type=int, default=2, help="retries of a failing task")
    sw.add_argument("--list", action="store_true", help="list the studies and their parameters")
    sw.add_argument("--quiet", "-q", action="store_true", help="no progress on stderr")
    sw.set_defaults(func=_cmd_sweep)
    v = sub.add_parser("validate", help="check a scenario TOML file without running it")
    v.add_argument("file", help="scenario TOML")
    v.set_defaults(func=_cmd_validate)
    r = sub.add_parser(
        "reproduce",
        help="reproduce a paper's table or figure by simulation (or all of them)",
        description="Print a paper result beside ours; --out writes NAME.csv and NAME.png. "
        "'all' runs every one and writes to --out (default radarloc-reproduce).",
    )
    table = _reproductions()
    r.add_argument(
        "name",
        choices=[*table, "all"],
        metavar="NAME",
        help="; ".join(f"{k}: {v[0]}" for k, v in table.items()) + "; all: every one",
    )
    r.add_argument(
        "--estimates",
        type=int,
        default=None,
        help="Monte Carlo size: estimates per cell (laribi-table1), scenes per size "
        "(rabe-fig8, default 20), sweeps per point (shishanov-fig9/10/12)",
    )
    r.add_argument("--seed", type=int, default=0, help="seed of the noise (default 0)")
    r.add_argument("--out", "--output", default=None, help="folder for NAME.csv + NAME.png")
    r.add_argument(
        "--snr-db",
        type=float,
        default=None,
        help="per-sample SNR in dB (laribi-table1: direct echo at 5 m, default from the radar "
        "equation, 22.7 dB; simulated stack figures: per frequency point, default 30)",
    )
    r.add_argument("--quiet", "-q", action="store_true", help="no progress lines on stderr")
    r.set_defaults(func=_cmd_reproduce)
    return p


class _Terminated(BaseException):
    """SIGTERM, turned into an exception so that ``finally`` blocks and temp-file cleanup run."""


def _on_sigterm(signum, frame):  # pragma: no cover - exercised by a subprocess test
    raise _Terminated()


#: Files written by the current command, for the message after an interruption.
_WRITTEN: list[str] = []
#: Set when an interruption arrived inside an extension module's import (see :func:`entry`).
_HARD_EXIT: list[bool] = []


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


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code.

    0 ok, 2 bad input (a radarloc error: the message names the value), 1 an unexpected
    failure (with its traceback), 130 / 143 interrupted by SIGINT / SIGTERM. Output files are
    written atomically, so an interruption leaves every file either as it was or complete.
    """
    import signal
    import threading

    parser = _parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    _WRITTEN.clear()
    old = None
    if threading.current_thread() is threading.main_thread():
        old = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        # One BLAS thread: per-frame linear algebra is small, and OpenBLAS's default threads
        # made truncated SVDs 10 x slower here (shared/NOTES.md). Set it for this call only.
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
