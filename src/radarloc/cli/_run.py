"""``radarloc run``: data or a simulation -> labelled objects, printed and written."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from . import _options as opt
from ._common import (
    _WRITTEN,
    QUIET,
    SEED,
    _extra_missing,
    _require,
    _status,
    capture_options,
    png_bytes,
)

__all__ = ["add_parser", "run"]

_FILES = ("results.json", "objects.csv", "objects.png")


def add_parser(command) -> argparse.ArgumentParser:
    """The ``run`` command's options (``command(name, help, ...)`` makes its parser)."""
    p = command(
        "run",
        "the main job: data -> labelled objects (built-in scene, a scenario or a file)",
        "Locate objects: simulate the built-in scene (no arguments) or a scenario TOML, or "
        "process recorded data (--data). Prints the objects beside the truth and writes "
        "results.json, objects.csv, objects.png and manifest.json (written last: which run "
        "made the folder, every file's checksum) to --out. Positions: x cross-range, y "
        "range, z height, metres.",
    )
    p.add_argument(
        "scenario", nargs="?", default=None,
        help="scenario TOML (docs/scenario.md); omit for the built-in scene",
    )
    p.add_argument(
        "--data",
        default=None,
        help="recorded data instead of a simulation: .npz / .h5 (radarloc layout) or a TI "
        "DCA1000 .bin capture (with --radar-config, or a scenario giving its waveform and "
        "tx/rx antennas)",
    )
    p.add_argument(
        "--radar-config", action="append", default=None, metavar="FILE",
        help="the radar's TI configuration for a .bin capture: an mmWave SDK profile .cfg or "
        "an mmWave Studio .mmwave.json (repeat to add the capture's .setup.json). Every frame "
        "is processed, needing no scenario: objects.jsonl, objects.csv, summary.json",
    )
    capture_options(p)
    p.add_argument(
        "--sensor-height", type=opt.bounded_float(0.0, 100.0, unit="m", lo_open=True),
        default=None, metavar="M",
        help="mounting height of the radar above the ground, metres: multipath heights need "
        "it; without it a capture's detections are listed with range, direction and velocity",
    )
    p.add_argument(
        "--frame-budget-ms", type=opt.frame_budget, default=None, metavar="MS",
        help="time a capture's frame may spend on heights: ms, 'frame' (the profile's frame "
        "period) or 'off' (no limit, the default: the same numbers on any machine); what a "
        "budget leaves unsearched is reported ambiguous, with no height",
    )
    p.add_argument(
        "--frames", type=opt.frame_range, default=None, metavar="START:STOP",
        help="frames to process (0-based, STOP excluded; either may be left out)",
    )
    p.add_argument(
        "--workers", type=opt.bounded_int(1, 1024), default=None,
        help="process frames on an embedded Dask LocalCluster of this many workers",
    )
    p.add_argument(
        "--scheduler", default=None, metavar="ADDRESS",
        help="process frames on an existing Dask scheduler, tcp://HOST:PORT",
    )
    p.add_argument(
        "--netcdf", action="store_true",
        help="also write objects.nc (xarray / NetCDF-4, CF units) with --radar-config",
    )
    p.add_argument(
        "--allow-external-data",
        action="store_true",
        help="let an HDF5 file's samples come from other files (external links, external or "
        "virtual storage); refused by default: radarloc reads only the file it is given",
    )
    p.add_argument(
        "--drop-partial",
        action="store_true",
        help="drop a trailing incomplete frame of a DCA1000 capture instead of failing",
    )
    p.add_argument("--out", "--output", default="radarloc-out", help="output folder")
    p.add_argument(
        "--force", action="store_true",
        help="overwrite an output folder that holds another run's results",
    )
    p.add_argument(
        "--seed", default=None,
        **{**SEED, "help": "seed of the noise (0 to 2^63 - 1); overrides a scenario's "
           "[simulation] seed; the built-in scene's default is 0"},
    )
    p.add_argument(
        "--format", choices=("table", "json", "csv"), default="table",
        help="what to print on stdout; the files are written either way",
    )
    p.add_argument("--quiet", "-q", **QUIET)
    p.add_argument(
        "--verbose", "-v", action="store_true",
        help="list every profile command that does not change the capture (one line each)",
    )
    return p


def _table(title: str, objs, truth_labels, truth_pos) -> list[str]:
    import numpy as np

    from ._text import safe

    def num(v: float, w: int) -> str:
        return f"{v:{w}.3f}" if np.isfinite(v) else f"{'-':>{w}}"

    lines = [
        title,
        f"{'#':>2} {'x m':>7} {'range m':>8} {'height m':>9} {'sigma h mm':>10} {'v m/s':>7}  "
        f"{'label':<9} {'traversable':<11}  nearest truth",
        "-" * 90,
    ]
    for i in range(len(objs)):
        x, y, z = objs.positions[i]
        sz = objs.covariance[i, 2, 2]
        sz = f"{np.sqrt(sz) * 1e3:10.1f}" if np.isfinite(sz) else f"{'-':>10}"
        near = "-"
        ghost = objs.label[i] == "ghost"
        if len(truth_pos):
            zz = -z if ghost else z  # a ground image is the mirror of its object
            dx = truth_pos[:, 0] - x if np.isfinite(x) else 0.0
            dz = truth_pos[:, 2] - zz if np.isfinite(zz) else 0.0
            k = int(np.argmin(np.sqrt(dx**2 + (truth_pos[:, 1] - y) ** 2 + dz**2)))
            near = (
                f"{'image of ' * ghost}{safe(truth_labels[k])} ({truth_pos[k, 0]:.2f}, "
                f"{truth_pos[k, 1]:.2f}, {truth_pos[k, 2]:.2f}) m"
            )
        lines.append(
            f"{i:>2} {num(x, 7)} {num(y, 8)} {num(z, 9)} {sz} {num(objs.velocity[i], 7)}  "
            f"{objs.label[i]:<9} {objs.traversable[i]:<11}  {near}"
        )
    return lines + [""]


def _load_data(args, scenario):
    """Recorded data named by --data: .npz / .h5 (self-describing) or a DCA1000 .bin."""
    from ..errors import ValidationError
    from ..io import load_npz, read_dca1000
    from ..waveform import FMCW

    path = Path(args.data)
    ext = path.suffix.lower()
    if ext == ".npz":
        return load_npz(path)
    if ext in (".h5", ".hdf5"):
        _require("h5py", "io", "HDF5 files")
        from ..io import load_hdf5

        return load_hdf5(path, allow_external=args.allow_external_data)
    if ext == ".bin":
        if scenario is None or not isinstance(scenario.waveform, FMCW):
            raise ValidationError(
                f"{path}: a DCA1000 capture has no header; give the radar's configuration "
                "(--radar-config PROFILE.cfg or .mmwave.json), or a scenario TOML with its "
                "FMCW waveform and the antennas as sensors with role 'tx' and 'rx'"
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
            device=args.device or "xwr18xx",
            adc_bits=args.adc_bits or 16,
            packet_bytes=args.packet_bytes,
            partial="drop" if args.drop_partial else "error",
        )
    raise ValidationError(f"{path}: unknown data format {ext!r}; expected .npz, .h5 or .bin")


def _identity(args: argparse.Namespace) -> dict:
    """What makes this run, for the output folder's manifest (the inputs, not the options)."""
    run = {"command": "run"}
    if args.scenario is not None:
        run["scenario"] = str(Path(args.scenario).resolve())
    if args.data is not None:
        run["data"] = str(Path(args.data).resolve())
    if args.scenario is None and args.data is None:
        run["scene"] = "builtin"
    return run


def run(args: argparse.Namespace) -> int:
    """Locate the objects of the built-in scene, a scenario or a recording; write the files."""
    from ..io.outdir import OutputFolder

    if args.radar_config is not None:
        from ._record import cmd_record

        return cmd_record(args)
    for flag, value in (("--board", args.board), ("--layout", args.layout),
                       ("--frames", args.frames),
                       ("--workers", args.workers), ("--scheduler", args.scheduler),
                       ("--sensor-height", args.sensor_height),
                       ("--frame-budget-ms", args.frame_budget_ms),
                       ("--netcdf", args.netcdf or None)):
        if value is not None:
            from ..errors import ValidationError

            raise ValidationError(f"{flag} is for a capture read with --radar-config")

    sc = None
    if args.scenario is not None:
        from ..io import load_scenario

        sc = load_scenario(args.scenario)
        if args.seed is not None:
            sc = dataclasses.replace(sc, seed=args.seed)
    # the folder is checked (writable, not another run's) before any work
    with OutputFolder(args.out, run=_identity(args), files=_FILES, force=args.force) as out:
        return _run(args, sc, out)


def _run(args: argparse.Namespace, sc, out) -> int:
    import numpy as np

    from ..io import objects_csv, results_json
    from ..pipeline import ObjectList, Pipeline
    from ..scenario import builtin_pipelines, builtin_scene

    sections = []  # (title, objects, truth labels, truth positions)
    sensors = []  # antenna positions of every radar, for the figure
    if args.data is not None:
        from ..data import SweepData

        data = _load_data(args, sc)
        sensors.append(data.positions)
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
        from ..io import simulate_scenario

        _status(args, f"simulating {args.scenario} ...")
        sim = simulate_scenario(sc)
        sensors.append(sim.positions)
        objs = Pipeline(sc.pipeline).run(sim)
        header = (
            f"radarloc run: {args.scenario} ({len(sc.scene.sensors)} sensors, "
            f"{len(sc.scene.scatterers)} scatterers)"
        )
        sections.append(
            ("Objects:", objs, sc.scene.scatterers.labels, sc.scene.scatterers.positions)
        )
        meta = {"scene": str(args.scenario), "seed": sc.seed}
    else:
        seed = 0 if args.seed is None else args.seed
        _status(args, "simulating the built-in scene ...")
        scene = builtin_scene(rng=seed)
        stack_pipe, radar_pipe = builtin_pipelines()
        stack = stack_pipe.run(scene.sweep_data)
        radar = radar_pipe.run(scene.fmcw_data)
        sensors += [scene.sweep_data.positions, scene.fmcw_data.positions]
        header = (
            "radarloc run: built-in scene (three 300 GHz transceivers stacked at 0.45/0.63/0.81 "
            "m, 2-18 GHz; a 77 GHz FMCW radar at 0.56 m)"
        )
        t = scene.truth
        sections.append(
            (
                "Vertical stack (Shishanov 2019 trilateration, radarloc association):",
                stack,
                t["stack"]["labels"],
                t["stack"]["positions"],
            )
        )
        sections.append(
            (
                "77 GHz radar (Laribi 2017 multipath, exact height):",
                radar,
                t["radar"]["labels"],
                t["radar"]["positions"],
            )
        )
        meta = {"scene": "builtin", "seed": seed}
    both = ObjectList.concat(*(sec[1] for sec in sections))
    truth_all = np.vstack([np.reshape(sec[3], (-1, 3)) for sec in sections])
    j = out.write("results.json", results_json(both, meta=meta))
    _WRITTEN.append(str(j))
    c = out.write("objects.csv", objects_csv(both))
    _WRITTEN.append(str(c))
    no_plot = _extra_missing("matplotlib", "plot", "objects.png and the other figures")
    if no_plot:
        _status(args, f"radarloc: note: {no_plot}; objects.png not written")
        (out.path / "objects.png").unlink(missing_ok=True)  # not left from an earlier run
    else:
        fig = out.write("objects.png", png_bytes(
            lambda ax: _draw(ax, both, truth_all, np.vstack(sensors) if sensors else None)))
        _WRITTEN.append(str(fig))
    man = out.commit()
    _WRITTEN.append(str(man))
    if args.format == "json":
        sys.stdout.write(results_json(both, meta=meta))
    elif args.format == "csv":
        sys.stdout.write(objects_csv(both))
    else:
        print(header + "\n")
        for title, objs, labels, truth in sections:
            for line in _table(title, objs, labels, np.reshape(truth, (-1, 3))):
                print(line)
    _status(args, f"wrote {', '.join(_WRITTEN)}")
    return 0


def _draw(ax, objects, truth, sensors) -> None:
    from ..pipeline import PipelineConfig
    from ..plotting import plot_objects

    cfg = PipelineConfig()  # the vehicle's limits the labels were made with
    plot_objects(objects, truth=truth, sensors=sensors, ax=ax,
                 ground_clearance=float(cfg.ground_clearance),
                 vehicle_height=float(cfg.vehicle_height))
    ax.set_title("radarloc run: objects (colour = traversability) and truth (+)")
