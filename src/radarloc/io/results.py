"""Object lists as JSON (versioned schema) and CSV, written atomically (:mod:`._atomic`)."""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path

import numpy as np

from .. import __version__
from ..pipeline import ObjectList
from ._atomic import atomic_open, atomic_write, atomic_write_bytes
from ._read import read_small

#: Largest results JSON read back (a frame of thousands of objects is a few MB).
MAX_RESULTS_BYTES = 64 * 2**20

__all__ = [
    "RESULTS_SCHEMA_VERSION",
    "write_results_json",
    "write_objects_csv",
    "results_json",
    "read_results_json",
    "objects_csv",
    "atomic_write",
    "atomic_write_bytes",
    "atomic_open",
]

#: Version of the JSON results schema (bump on incompatible changes).
RESULTS_SCHEMA_VERSION = 1


def _num(v: float) -> float | None:
    return None if not np.isfinite(v) else float(v)


def _objects(objs: ObjectList) -> list[dict]:
    out = []
    for i in range(len(objs)):
        x, y, z = objs.positions[i]
        out.append(
            {
                "x_m": _num(x),
                "y_m": _num(y),
                "z_m": _num(z),
                "covariance_m2": [[_num(v) for v in row] for row in objs.covariance[i]],
                "label": str(objs.label[i]),
                "score": _num(objs.score[i]),
                "traversable": str(objs.traversable[i]),
                "source": str(objs.source[i]),
                "velocity_m_s": _num(objs.velocity[i]),
                "sigma_velocity_m_s": _num(objs.velocity_std[i]),
                "snr_db": _num(objs.snr_db[i]),
                "range_m": _num(objs.slant_range[i]),
            }
        )
    return out


def results_json(objects: ObjectList, *, meta: dict) -> str:
    """``{"schema": 1, "radarloc": version, "meta": ..., "objects": [...]}`` as text.

    Lengths in metres (``x_m`` cross-range, ``y_m`` range, ``z_m`` height; null where not
    measured), covariance in m^2, labels as strings.
    """
    doc = {
        "schema": RESULTS_SCHEMA_VERSION,
        "radarloc": __version__,
        "meta": meta,
        "objects": _objects(objects),
    }
    return json.dumps(doc, indent=1) + "\n"


def write_results_json(path: str | os.PathLike, objects: ObjectList, *, meta: dict) -> Path:
    """Write :func:`results_json` to ``path`` atomically."""
    return atomic_write(path, results_json(objects, meta=meta))


def read_results_json(path: str | os.PathLike) -> tuple[ObjectList, dict]:
    """Read a file of :func:`write_results_json` back: ``(objects, meta)``.

    Raises
    ------
    ValidationError
        Missing or unreadable file, not JSON, another schema, or an object with a missing or
        mistyped field (the message names the object and the field).
    """
    from ..errors import ValidationError

    p = Path(path)

    def no_constant(name):  # JSON has no Infinity or NaN; Python's parser accepts them
        raise ValueError(f"{name} is not JSON (radarloc writes null for a missing number)")

    raw = read_small(p, "results", limit=MAX_RESULTS_BYTES)
    try:
        doc = json.loads(raw.decode("utf-8"), parse_constant=no_constant)
    except (UnicodeDecodeError, ValueError) as exc:
        raise ValidationError(f"{p}: not a JSON results file ({exc})") from None
    except RecursionError:
        raise ValidationError(f"{p}: JSON nested too deeply") from None
    if not isinstance(doc, dict) or doc.get("schema") != RESULTS_SCHEMA_VERSION:
        got = doc.get("schema") if isinstance(doc, dict) else type(doc).__name__
        raise ValidationError(f"{p}: results schema {got!r}; this radarloc reads 1")
    objs, meta = doc.get("objects"), doc.get("meta", {})
    if not isinstance(objs, list) or not isinstance(meta, dict):
        raise ValidationError(f"{p}: 'objects' must be a list and 'meta' an object")

    def num(i, k, v):
        if v is None:
            return np.nan
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ValidationError(f"{p}: objects[{i}].{k} = {v!r} must be a number or null")
        try:
            f = float(v)
        except OverflowError:
            raise ValidationError(f"{p}: objects[{i}].{k} is too large for a float") from None
        if not np.isfinite(f):  # 1e400 parses as inf
            raise ValidationError(f"{p}: objects[{i}].{k} = {v!r} is not a finite number")
        return f

    def text(i, k, v, allowed=None):
        if not isinstance(v, str) or (allowed is not None and v not in allowed):
            want = f"one of {sorted(allowed)}" if allowed else "a string"
            raise ValidationError(f"{p}: objects[{i}].{k} = {v!r} must be {want}")
        return v

    n = len(objs)
    pos, cov = np.full((n, 3), np.nan), np.full((n, 3, 3), np.nan)
    label, trav, src, score = [], [], [], np.zeros(n)
    vel, vstd, snr, slant = (np.full(n, np.nan) for _ in range(4))
    for i, o in enumerate(objs):
        if not isinstance(o, dict):
            raise ValidationError(f"{p}: objects[{i}] must be an object")
        missing = {
            "x_m",
            "y_m",
            "z_m",
            "covariance_m2",
            "label",
            "score",
            "traversable",
            "source",
        } - set(o)
        if missing:
            raise ValidationError(f"{p}: objects[{i}] misses {sorted(missing)}")
        pos[i] = [num(i, k, o[k]) for k in ("x_m", "y_m", "z_m")]
        c = o["covariance_m2"]
        if not (
            isinstance(c, list)
            and len(c) == 3
            and all(isinstance(r, list) and len(r) == 3 for r in c)
        ):
            raise ValidationError(f"{p}: objects[{i}].covariance_m2 must be 3 x 3")
        cov[i] = [[num(i, "covariance_m2", v) for v in r] for r in c]
        score[i] = num(i, "score", o["score"])
        label.append(text(i, "label", o["label"], {"real", "ghost", "ambiguous"}))
        trav.append(
            text(
                i,
                "traversable",
                o["traversable"],
                {"drive_over", "drive_under", "obstacle", "unknown"},
            )
        )
        src.append(text(i, "source", o["source"]))
        # optional: a file without the radial velocity has none measured
        vel[i] = num(i, "velocity_m_s", o.get("velocity_m_s"))
        vstd[i] = num(i, "sigma_velocity_m_s", o.get("sigma_velocity_m_s"))
        snr[i] = num(i, "snr_db", o.get("snr_db"))
        slant[i] = num(i, "range_m", o.get("range_m"))
    objects = ObjectList(
        positions=pos,
        covariance=cov,
        label=np.array(label, "<U9"),
        score=score,
        traversable=np.array(trav, "<U11"),
        source=np.array(src, "<U24") if src else np.zeros(0, "<U24"),
        velocity=vel,
        velocity_std=vstd,
        snr_db=snr,
        slant_range=slant,
    )
    return objects, meta


def write_objects_csv(path: str | os.PathLike, objects: ObjectList) -> Path:
    """Write :func:`objects_csv` to ``path`` atomically."""
    return atomic_write(path, objects_csv(objects))


def objects_csv(objects: ObjectList) -> str:
    """One row per object, as CSV text.

    Columns ``x_m, y_m, z_m, sigma_z_m, label, score, traversable, source, sigma_x_m,
    velocity_m_s, sigma_velocity_m_s, snr_db, range_m`` (the slant range); metres and metres
    per second, empty where not measured; lines end with ``\\n``.
    """
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["x_m", "y_m", "z_m", "sigma_z_m", "label", "score", "traversable", "source",
                "sigma_x_m", "velocity_m_s", "sigma_velocity_m_s", "snr_db",
                "range_m"])
    for i in range(len(objects)):
        x, y, z = objects.positions[i]
        sz = (
            np.sqrt(objects.covariance[i, 2, 2]) if np.isfinite(objects.covariance[i, 2, 2]) else ""
        )
        w.writerow(
            ["" if not np.isfinite(v) else f"{v:.6f}" for v in (x, y, z)]
            + [
                "" if sz == "" else f"{sz:.6f}",
                objects.label[i],
                f"{objects.score[i]:.3f}",
                objects.traversable[i],
                objects.source[i],
                _cell(np.sqrt(objects.covariance[i, 0, 0])),
                _cell(objects.velocity[i]),
                _cell(objects.velocity_std[i]),
                "" if not np.isfinite(objects.snr_db[i]) else f"{objects.snr_db[i]:.2f}",
                _cell(objects.slant_range[i]),
            ]
        )
    return buf.getvalue()


def _cell(v: float) -> str:
    return f"{v:.6f}" if np.isfinite(v) else ""
