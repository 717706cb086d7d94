"""``radarloc run --data CAPTURE --radar-config PROFILE``: every frame of a recording."""

from __future__ import annotations

import argparse
import collections
import csv
import json
import sys

from ._common import _WRITTEN, _extra_missing, _progress_bar, _require, _status, png_bytes

__all__ = ["cmd_record", "cmd_calibrate"]

_FILES = ("objects.jsonl", "objects.csv", "summary.json")
_CSV_HEAD = ["frame", "time_s", "x_m", "y_m", "z_m", "sigma_z_m", "label", "score",
             "traversable", "source", "sigma_x_m", "velocity_m_s",
             "sigma_velocity_m_s", "snr_db", "range_m"]


def _options(args: argparse.Namespace, config) -> dict:
    """Keyword arguments of open_dca1000 from the command line."""
    board = args.board
    if args.layout is not None:
        from ..errors import ValidationError
        from ..io import load_layout

        if board is not None:
            raise ValidationError("give --board or --layout, not both")
        board = load_layout(args.layout)
    opts = {
        "config": config,
        "board": board,
        "origin": (0.0, 0.0, float(args.sensor_height or 0.0)),
        "packet_bytes": args.packet_bytes,
        "partial": "drop" if args.drop_partial else "error",
        "first_chirp": args.first_chirp,
    }
    if args.device is not None:
        opts["device"] = args.device
    if args.adc_bits is not None:
        opts["adc_bits"] = args.adc_bits
    return opts


def _identity(args: argparse.Namespace, data, start: int, stop) -> dict:
    """What makes this run: its inputs (by path, size, time, checksum) and options."""
    from ..io.recording import file_identity

    return {
        "command": "run",
        "data": file_identity(data),
        "radar_config": [file_identity(p) for p in args.radar_config],
        "board": args.board,
        "layout": None if args.layout is None else file_identity(args.layout),
        "sensor_height_m": args.sensor_height,
        "frame_budget_ms": args.frame_budget_ms,
        "frames": [start, stop],
        "device": args.device,
        "adc_bits": args.adc_bits,
        "packet_bytes": args.packet_bytes,
        "drop_partial": bool(args.drop_partial),
        "first_chirp": args.first_chirp,
    }


#: Most captures one folder may hold.
MAX_CAPTURES = 10_000


def _captures(data) -> list:
    """The capture files ``--data`` names: the file, or a folder's ``*.bin`` (sorted)."""
    from pathlib import Path

    from ..errors import ValidationError

    p = Path(data)
    if p.is_dir():
        found = sorted(q for q in p.glob("*.bin") if q.is_file())
        if not found:
            raise ValidationError(f"--data {p}: a folder with no .bin capture in it")
        if len(found) > MAX_CAPTURES:
            raise ValidationError(f"--data {p}: {len(found)} captures, over {MAX_CAPTURES}")
        return found
    if not p.name.lower().endswith(".bin"):
        raise ValidationError(
            "--radar-config needs --data CAPTURE.bin (a DCA1000 capture) or a folder of them"
        )
    return [p]


def _print_notes(notes, *, verbose: bool) -> None:
    """The profile's notes on stderr: what matters one line each, the ignored commands counted."""
    from ..io.ti_config import IGNORED_NOTE as _IGNORED

    ignored = [n for n in notes if n.endswith(_IGNORED)]
    for note in notes:
        if verbose or not note.endswith(_IGNORED):
            print(f"radarloc: note: {note}", file=sys.stderr)
    if ignored and not verbose:
        print(f"radarloc: note: {len(ignored)} commands that do not change the capture "
              "ignored; --verbose lists them", file=sys.stderr)


def _num(v, fmt: str = ".6f") -> str:
    return "" if v is None else format(v, fmt)


def _csv_rows(rec: dict):
    """CSV rows of one journal record: one per object, the frame and time first."""
    for o in rec["objects"]:
        cz, cx = o["covariance_m2"][2][2], o["covariance_m2"][0][0]
        yield [
            rec["frame"], f"{rec['time_s']:.6f}", _num(o["x_m"]), _num(o["y_m"]),
            _num(o["z_m"]), _num(None if cz is None else max(cz, 0.0) ** 0.5),
            o["label"], _num(o["score"], ".6g"), o["traversable"], o["source"],
            _num(None if cx is None else max(cx, 0.0) ** 0.5),
            _num(o.get("velocity_m_s")), _num(o.get("sigma_velocity_m_s")),
            _num(o.get("snr_db"), ".2f"), _num(o.get("range_m")),
        ]


def _csv_and_summary(out, journal) -> dict:
    """objects.csv from the journal and the counts over its frames, in one reading of it.

    The CSV is streamed to a temporary file and renamed into place when complete.
    """
    from ..io._atomic import atomic_open

    frames = objects = lost = 0
    labels: collections.Counter = collections.Counter()
    trav: collections.Counter = collections.Counter()
    with atomic_open(out.path / "objects.csv", "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(_CSV_HEAD)
        for rec in journal.records():
            w.writerows(_csv_rows(rec))
            frames += 1
            objects += len(rec["objects"])
            lost += rec["lost_chirps"] > 0
            labels.update(o["label"] for o in rec["objects"])
            trav.update(o["traversable"] for o in rec["objects"])
    out.adopt("objects.csv")
    return {
        "frames": frames,
        "objects": objects,
        "frames_with_lost_chirps": lost,
        "labels": dict(sorted(labels.items())),
        "traversable": dict(sorted(trav.items())),
    }


def cmd_record(args: argparse.Namespace) -> int:
    """Process every frame (or --frames) of DCA1000 captures with their TI configuration.

    ``--data`` is one capture (results in ``--out``) or a folder of captures made with the
    same configuration (each capture's results in ``--out/<name>/``, a summary of all in
    ``--out``); on Dask every capture's frames share the workers.
    """
    import contextlib
    from pathlib import Path

    from ..errors import ValidationError
    from ..io import open_dca1000, read_ti_config
    from ..io.outdir import OutputFolder
    from ..io.recording import FrameJournal, file_identity, process_captures

    if args.data is None:
        raise ValidationError("--radar-config needs --data CAPTURE.bin or a folder of them")
    if args.scenario is not None:
        raise ValidationError("--radar-config replaces the scenario; give one or the other")
    if args.workers is not None and args.scheduler is not None:
        raise ValidationError("give --workers (an embedded cluster) or --scheduler, not both")
    if args.netcdf:
        _require("xarray", "sweep", "--netcdf")
        _require("h5netcdf", "sweep", "--netcdf")
    files = _captures(args.data)
    folder = Path(args.data).is_dir()
    config = read_ti_config(*args.radar_config)
    if not args.quiet:
        _print_notes(config.notes, verbose=getattr(args, "verbose", False))
    options = _options(args, config)
    # each capture, or each sub-frame of each capture of an advanced frame, is one run
    subs = list(range(len(config.subframes))) if config.subframes else [None]
    units = [(f, k) for f in files for k in subs]
    more = [{} if k is None else {"subframe": k} for _, k in units]
    caps = [open_dca1000(f, **options, **m) for (f, _), m in zip(units, more, strict=True)]
    start, stop_arg = args.frames if args.frames is not None else (0, None)
    for (f, _), cap in zip(units, caps, strict=True):
        if start >= len(cap):
            raise ValidationError(f"--frames {start}:{stop_arg}: {f} holds {len(cap)} frames")
    scheduler = "inprocess"
    if args.scheduler is not None or (args.workers or 1) > 1:
        _require("distributed", "sweep", "--workers and --scheduler")
        scheduler = args.scheduler or "local"
    pipe_cfg = _pipeline_config(args, config)
    with contextlib.ExitStack() as stack:
        top = None
        if folder or len(subs) > 1:
            run = {"command": "run", "data_folder": str(Path(args.data).resolve()),
                   "captures": [file_identity(f) for f in files], "frames": [start, stop_arg],
                   "subframes": len(subs) if subs != [None] else None}
            top = stack.enter_context(
                OutputFolder(args.out, run=run, files=("summary.json",), force=args.force)
            )
        jobs, outs = [], []
        for (f, k), cap, m in zip(units, caps, more, strict=True):
            stop = len(cap) if stop_arg is None else min(stop_arg, len(cap))
            ident = _identity(args, f, start, stop) | ({} if k is None else {"subframe": k})
            where = Path(args.out) / f.stem if folder else Path(args.out)
            where = where if k is None else where / f"subframe{k}"
            out = stack.enter_context(
                OutputFolder(where, run=ident, files=_FILES + ("objects.nc",) * args.netcdf
                             + ("range_doppler.png",), force=args.force)
            )
            journal = FrameJournal(out.path, ident, first=start)
            stack.callback(journal.close)
            if journal.resumed:
                held = f"{journal.resumed} frames already in {journal.partial}"
                _status(args, f"radarloc run: {f.name}: resuming at frame {journal.next} ({held})")
            _status(args, f"radarloc run: {cap!r}, frames {start}..{stop - 1}")
            for line in cap.report:
                _status(args, f"radarloc: note: {line}")
            jobs.append((f, journal, stop, m))
            outs.append(out)
        bar = _progress_bar(args, "frames", unit="frames", every=5.0)
        results = process_captures(
            jobs, options=options, config=pipe_cfg, scheduler=scheduler, workers=args.workers,
            progress=bar,
        )
        docs = []
        for (f, journal, stop, m), out, res, cap in zip(jobs, outs, results, caps, strict=True):
            docs.append(_finish_capture(args, f, journal, stop, m, out, res, cap, start,
                                        pipe_cfg))
        if top is not None:
            _write_top(args, top, docs, outs, results)
    _status(args, f"wrote {', '.join(_WRITTEN)}")
    return 0


def _pipeline_config(args: argparse.Namespace, config):
    """The pipeline a capture runs: heights with --sensor-height (and its frame budget)."""
    from ..pipeline import PipelineConfig

    if args.sensor_height is None:  # ranges, directions and velocities; no heights
        pipe_cfg = PipelineConfig(height="none")
        _status(args, "radarloc: note: no --sensor-height: every detection is listed with its "
                "range, direction and radial velocity, z from elevation (from the radar) where "
                "the array has it; multipath heights need the radar's height above the ground")
    else:
        budget = args.frame_budget_ms  # None: no limit (results independent of the machine)
        if budget == "frame":  # an answer at the frame rate
            budget = config.frame_period * 1e3 if config.frame_period > 0 else None
        pipe_cfg = PipelineConfig(sensor_height=float(args.sensor_height),
                                  frame_budget=None if budget is None else budget * 1e-3)
    return pipe_cfg


def _finish_capture(args, f, journal, stop, m, out, res, cap, start, pipe_cfg) -> dict:
    """One capture's files once its frames are done, and its line on stdout.

    CSV, NetCDF, summary, figure and manifest; returns the summary document.
    """
    from .. import __version__

    summary = _csv_and_summary(out, journal)
    if args.netcdf:
        from ..io.recording import objects_dataset
        from ..io.sweep import save_sweep

        save_sweep(objects_dataset(journal.records()), out.path / "objects.nc")
        out.adopt("objects.nc")
        _WRITTEN.append(str(out.path / "objects.nc"))
    journal.finish()
    out.adopt("objects.jsonl")
    rate = res["frames"] / res["seconds"] if res["seconds"] > 0 else float("nan")
    doc = {
        "radarloc": __version__,
        "data": str(f),
        "subframe": m.get("subframe"),
        "radar_config": [str(p) for p in args.radar_config],
        "capture": res["capture"],
        "config": repr(cap.config),
        "frames": [start, stop],
        "frames_processed_now": res["frames"],
        "frames_resumed": res["resumed"],
        "seconds": round(res["seconds"], 3),
        "frames_per_second": round(rate, 2) if rate == rate else None,
        "report": res["report"],
        "summary": summary,
    }
    out.write("summary.json", json.dumps(doc, indent=1) + "\n")
    _WRITTEN.extend(str(out.path / n) for n in _FILES)
    _range_doppler_png(args, out, cap, start)
    _WRITTEN.append(str(out.commit()))
    s = summary
    what = f if "subframe" not in m else f"{f} sub-frame {m['subframe']}"
    print(
        f"radarloc run: {what}: {s['frames']} frames ({res['frames']} now, "
        f"{res['resumed']} resumed, {rate:.1f} frames/s), {s['objects']} objects "
        f"({', '.join(f'{k} {v}' for k, v in s['traversable'].items()) or 'none'}); "
        f"{s['frames_with_lost_chirps']} frames with lost chirps"
    )
    period = cap.config.frame_period if cap.config is not None else 0.0
    if pipe_cfg.frame_budget is None and period > 0 and res["frames"] and rate < 1 / period:
        _status(args, f"radarloc: note: {rate:.1f} frames/s against the radar's "
                f"{1 / period:.1f}: --frame-budget-ms frame keeps each frame to its "
                "period (heights it leaves unsearched are reported ambiguous)")
    return doc


def _write_top(args, top, docs: list, outs: list, results: list) -> None:
    """The folder run's summary.json over every capture, and its manifest."""
    import os

    from .. import __version__

    total = {k: sum(d["summary"][k] for d in docs)
             for k in ("frames", "objects", "frames_with_lost_chirps")}
    seconds = results[0]["seconds"] if results else 0.0
    now = sum(r["frames"] for r in results)
    top.write("summary.json", json.dumps({
        "radarloc": __version__, "data_folder": str(args.data),
        "captures": [{"data": d["data"], "subframe": d["subframe"],
                      "folder": os.path.relpath(o.path, top.path),
                      "summary": d["summary"]} for d, o in zip(docs, outs, strict=True)],
        "total": total, "seconds": round(seconds, 3),
        "frames_per_second": round(now / seconds, 2) if seconds > 0 else None,
    }, indent=1) + "\n")
    _WRITTEN.append(str(top.path / "summary.json"))
    _WRITTEN.append(str(top.commit()))


def _range_doppler_png(args, out, cap, frame: int) -> None:
    """range_doppler.png: the first frame's map, CFAR cells and detections (matplotlib)."""
    if cap.waveform.chirps_per_frame < 2:
        return
    missing = _extra_missing("matplotlib", "plot", "range_doppler.png")
    if missing:
        _status(args, f"radarloc: note: {missing}; range_doppler.png not written")
        return
    from ..array import detect_mimo

    det = detect_mimo(cap.read(frame, frame + 1))

    def draw(ax):
        det.plot(ax=ax)
        ax.set_title(f"{cap.path.name}, frame {frame}", loc="left", pad=28)

    out.write("range_doppler.png", png_bytes(draw))
    _WRITTEN.append(str(out.path / "range_doppler.png"))


def _family(args: argparse.Namespace, config) -> str:
    """The device family of a run: --device, the configuration's, the board's, the layout's."""
    from ..array import BOARDS

    if args.device is not None:
        return args.device
    if config.device is None and args.board is not None and args.board in BOARDS:
        return BOARDS[args.board].device  # (--board is upper-cased by the parser)
    return config.family


def cmd_calibrate(args: argparse.Namespace) -> int:
    """Channel factors and range bias from a capture of a corner reflector at a known place."""
    import json
    import math

    from ..array import calibrate_channels
    from ..errors import ValidationError
    from ..io import open_dca1000, read_ti_config
    from ..io._atomic import atomic_write
    from ..io.ti_config import DEVICE_TX

    files = _captures(args.data)
    if len(files) != 1:
        raise ValidationError("--data: give the one capture of the reflector, not a folder")
    config = read_ti_config(*args.radar_config)
    args.sensor_height, args.drop_partial = 0.0, False  # heights play no part here
    cap = open_dca1000(files[0], **_options(args, config))
    start, stop = args.frames if args.frames is not None else (0, None)
    stop = len(cap) if stop is None else min(stop, len(cap))
    if start >= stop:
        raise ValidationError(f"--frames {start}:{stop}: {files[0]} holds {len(cap)} frames")
    cal = calibrate_channels(
        cap.frames(start, stop), target_range=args.target_range,
        target_u=math.sin(math.radians(args.target_angle)), search=args.search,
    )
    pairs = [(config.chirp_tx[t] + 1, config.rx[r] + 1) for t in range(len(config.chirp_tx))
             for r in range(len(config.rx))]
    doc = {
        "range_bias_m": cal.range_bias,
        "frames": cal.frames,
        "snr_db": cal.snr_db,
        "channels": [
            {"tx": t, "rx": r, "gain_re": g.real, "gain_im": g.imag,
             "gain_db": 20 * math.log10(abs(g)),
             "phase_deg": math.degrees(math.atan2(g.imag, g.real)),
             "phase_std_deg": math.degrees(s)}
            for (t, r), g, s in zip(pairs, cal.gain.tolist(), cal.phase_std.tolist(), strict=True)
        ],
        "ti_command": cal.ti_command(tx=config.chirp_tx, rx=config.rx,
                                     device_tx=DEVICE_TX[_family(args, config)]),
    }
    if args.format == "json":
        print(json.dumps(doc, indent=2))
    else:
        print(f"reflector in {cal.frames} frames, SNR {cal.snr_db:.1f} dB; range bias "
              f"{cal.range_bias * 1e3:+.1f} mm")
        print(f"{'TX':>3} {'RX':>3} {'gain dB':>8} {'phase deg':>10} {'spread deg':>11}")
        for c in doc["channels"]:
            print(f"{c['tx']:>3} {c['rx']:>3} {c['gain_db']:>8.2f} {c['phase_deg']:>10.2f} "
                  f"{c['phase_std_deg']:>11.2f}")
        print("add to the profile (.cfg):")
        print(doc["ti_command"])
    if args.out is not None:
        atomic_write(args.out, json.dumps(doc, indent=2) + "\n")
    return 0
