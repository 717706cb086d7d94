"""``radarloc run --data CAPTURE --radar-config PROFILE``: every frame of a recording."""

from __future__ import annotations

import argparse
import collections
import csv
import json
import sys

from . import _WRITTEN, _progress_bar, _require, _status

__all__ = ["cmd_record"]

_FILES = ("objects.jsonl", "objects.csv", "summary.json")
_CSV_HEAD = ["frame", "time_s", "x_m", "y_m", "z_m", "sigma_z_m", "label", "score",
             "traversable", "source"]  # fmt: skip


def _options(args: argparse.Namespace, config) -> dict:
    """Keyword arguments of open_dca1000 from the command line."""
    opts = {
        "config": config,
        "board": args.board,
        "origin": (0.0, 0.0, float(args.sensor_height)),
        "packet_bytes": args.packet_bytes,
        "partial": "drop" if args.drop_partial else "error",
    }
    if args.device is not None:
        opts["device"] = args.device
    if args.adc_bits is not None:
        opts["adc_bits"] = args.adc_bits
    return opts


def _identity(args: argparse.Namespace, start: int, stop) -> dict:
    """What makes this run: its inputs (by path, size, time, checksum) and options."""
    from ..io.recording import file_identity

    return {
        "command": "run",
        "data": file_identity(args.data),
        "radar_config": [file_identity(p) for p in args.radar_config],
        "board": args.board,
        "sensor_height_m": args.sensor_height,
        "frames": [start, stop],
        "device": args.device,
        "adc_bits": args.adc_bits,
        "packet_bytes": args.packet_bytes,
        "drop_partial": bool(args.drop_partial),
    }


def _num(v, fmt: str = ".6f") -> str:
    return "" if v is None else format(v, fmt)


def _csv_rows(rec: dict):
    """CSV rows of one journal record: one per object, the frame and time first."""
    for o in rec["objects"]:
        cov = o["covariance_m2"][2][2]
        yield [
            rec["frame"], f"{rec['time_s']:.6f}", _num(o["x_m"]), _num(o["y_m"]),
            _num(o["z_m"]), _num(None if cov is None else max(cov, 0.0) ** 0.5),
            o["label"], _num(o["score"], ".6g"), o["traversable"], o["source"],
        ]  # fmt: skip


def _write_csv(out, journal) -> None:
    """objects.csv from the journal, streamed, renamed into place when complete."""
    from ..io.results import atomic_open

    with atomic_open(out.path / "objects.csv", "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(_CSV_HEAD)
        for rec in journal.records():
            w.writerows(_csv_rows(rec))
    out.adopt("objects.csv")


def _summary(journal) -> dict:
    """Counts over every frame of the journal."""
    frames = objects = lost = 0
    labels: collections.Counter = collections.Counter()
    trav: collections.Counter = collections.Counter()
    for rec in journal.records():
        frames += 1
        objects += len(rec["objects"])
        lost += rec["lost_chirps"] > 0
        labels.update(o["label"] for o in rec["objects"])
        trav.update(o["traversable"] for o in rec["objects"])
    return {
        "frames": frames,
        "objects": objects,
        "frames_with_lost_chirps": lost,
        "labels": dict(sorted(labels.items())),
        "traversable": dict(sorted(trav.items())),
    }


def cmd_record(args: argparse.Namespace) -> int:
    """Process every frame (or --frames) of a DCA1000 capture with its TI configuration."""
    from .. import __version__
    from ..errors import ValidationError
    from ..io import open_dca1000, read_ti_config
    from ..io.outdir import OutputFolder
    from ..io.recording import FrameJournal, process_capture
    from ..pipeline import PipelineConfig

    if args.data is None or not str(args.data).lower().endswith(".bin"):
        raise ValidationError("--radar-config needs --data CAPTURE.bin (a DCA1000 capture)")
    if args.scenario is not None:
        raise ValidationError("--radar-config replaces the scenario; give one or the other")
    if args.sensor_height is None:
        raise ValidationError(
            "--sensor-height M: the radar's mounting height above the ground is needed for "
            "multipath heights (the configuration does not hold it)"
        )
    if args.workers is not None and args.scheduler is not None:
        raise ValidationError("give --workers (an embedded cluster) or --scheduler, not both")
    config = read_ti_config(*args.radar_config)
    for note in config.notes if not args.quiet else ():
        print(f"radarloc: note: {note}", file=sys.stderr)
    options = _options(args, config)
    cap = open_dca1000(args.data, **options)
    start, stop = args.frames if args.frames is not None else (0, None)
    stop = len(cap) if stop is None else stop
    if start >= len(cap):
        raise ValidationError(f"--frames {start}:{stop}: {args.data} holds {len(cap)} frames")
    stop = min(stop, len(cap))
    scheduler = "inprocess"
    if args.scheduler is not None or (args.workers or 1) > 1:
        _require("distributed", "sweep", "--workers and --scheduler")
        scheduler = args.scheduler or "local"
    ident = _identity(args, start, stop)
    pipe_cfg = PipelineConfig(sensor_height=float(args.sensor_height))
    with OutputFolder(args.out, run=ident, files=_FILES, force=args.force) as out:
        journal = FrameJournal(out.path, ident, first=start)
        try:
            if journal.resumed:
                held = f"{journal.resumed} frames already in {journal.partial.name}"
                _status(args, f"radarloc run: resuming at frame {journal.next} ({held})")
            _status(args, f"radarloc run: {cap!r}, frames {start}..{stop - 1}")
            for line in cap.report:
                _status(args, f"radarloc: note: {line}")
            bar = _progress_bar(args, "frames", unit="frames", every=5.0)
            res = process_capture(
                args.data, journal=journal, options=options, config=pipe_cfg, stop=stop,
                scheduler=scheduler, workers=args.workers, progress=bar,
            )  # fmt: skip
            _write_csv(out, journal)
            summary = _summary(journal)
            journal.finish()
        finally:
            journal.close()
        out.adopt("objects.jsonl")
        _WRITTEN.extend(str(out.path / n) for n in ("objects.jsonl", "objects.csv"))
        rate = res["frames"] / res["seconds"] if res["seconds"] > 0 else float("nan")
        doc = {
            "radarloc": __version__,
            "data": str(args.data),
            "radar_config": [str(p) for p in args.radar_config],
            "capture": res["capture"],
            "config": repr(config),
            "frames": [start, stop],
            "frames_processed_now": res["frames"],
            "frames_resumed": res["resumed"],
            "seconds": round(res["seconds"], 3),
            "frames_per_second": round(rate, 2) if rate == rate else None,
            "report": res["report"],
            "summary": summary,
        }
        out.write("summary.json", json.dumps(doc, indent=1) + "\n")
        _WRITTEN.append(str(out.path / "summary.json"))
        _WRITTEN.append(str(out.commit()))
    s = summary
    print(
        f"radarloc run: {args.data}: {s['frames']} frames ({res['frames']} now, "
        f"{res['resumed']} resumed, {rate:.1f} frames/s), {s['objects']} objects "
        f"({', '.join(f'{k} {v}' for k, v in s['traversable'].items()) or 'none'}); "
        f"{s['frames_with_lost_chirps']} frames with lost chirps"
    )
    _status(args, f"wrote {', '.join(_WRITTEN)}")
    return 0
