"""NumPy ``.npz`` files of `FMCWData` / `SweepData` (samples plus the waveform and layout)."""

from __future__ import annotations

import io
import os
import zipfile
import zlib
from pathlib import Path

import numpy as np

from ..data import FMCWData, SweepData
from ..errors import ValidationError
from ..limits import check_bytes, format_bytes
from ..waveform import FMCW, SteppedFrequency
from ._atomic import atomic_write_bytes

__all__ = ["save_npz", "load_npz", "NPZ_SCHEMA", "check_declared"]

NPZ_SCHEMA = 1

_FMCW_KEYS = (
    "carrier",
    "bandwidth",
    "chirp_duration",
    "samples_per_chirp",
    "sample_rate",
    "chirps_per_frame",
)


def to_fields(data: FMCWData | SweepData) -> dict:
    """The flat field dictionary of :func:`save_npz` (shared with the HDF5 format)."""
    if isinstance(data, FMCWData):
        w = data.waveform
        fields = {
            "kind": "fmcw",
            "samples": data.samples,
            **{f"waveform_{k}": getattr(w, k) for k in _FMCW_KEYS},
            "waveform_complex_beat": w.complex_beat,
        }
    elif isinstance(data, SweepData):
        s = data.sweep
        fields = {
            "kind": "sweep",
            "s": data.s,
            "sweep_start": s.start,
            "sweep_stop": s.stop,
            "sweep_points": s.points,
        }
    else:
        raise ValidationError(f"data must be FMCWData or SweepData, got {type(data).__name__}")
    return {"schema": NPZ_SCHEMA, "pairs": data.pairs, "positions": data.positions, **fields}


def from_fields(d: dict, where: str) -> FMCWData | SweepData:
    """Rebuild the data from :func:`to_fields`'s dictionary; errors name ``where``."""
    try:
        if int(d["schema"]) != NPZ_SCHEMA:
            raise ValidationError(f"schema {int(d['schema'])}; this radarloc reads 1")
        kind = str(d["kind"])
        if kind == "fmcw":
            w = FMCW(
                carrier=float(d["waveform_carrier"]),
                bandwidth=float(d["waveform_bandwidth"]),
                chirp_duration=float(d["waveform_chirp_duration"]),
                samples_per_chirp=int(d["waveform_samples_per_chirp"]),
                sample_rate=float(d["waveform_sample_rate"]),
                chirps_per_frame=int(d["waveform_chirps_per_frame"]),
                complex_beat=bool(d["waveform_complex_beat"]),
            )
            return FMCWData(np.asarray(d["samples"]), w, d["pairs"], d["positions"])
        if kind == "sweep":
            sw = SteppedFrequency(
                start=float(d["sweep_start"]),
                stop=float(d["sweep_stop"]),
                points=int(d["sweep_points"]),
            )
            return SweepData(np.asarray(d["s"]), sw, d["pairs"], d["positions"])
    except KeyError as exc:
        raise ValidationError(f"{where}: missing field {exc.args[0]!r}") from None
    except (TypeError, ValueError, OverflowError) as exc:
        raise ValidationError(f"{where}: a field has the wrong type ({exc})") from None
    except ValidationError as exc:
        raise ValidationError(f"{where}: {exc}") from None
    raise ValidationError(f"{where}: unknown kind {kind!r} (expected 'fmcw' or 'sweep')")


def save_npz(path: str | os.PathLike, data: FMCWData | SweepData) -> Path:
    """Write radar data to ``path`` (atomic); :func:`load_npz` reads it back exactly."""
    buf = io.BytesIO()
    np.savez_compressed(buf, **to_fields(data))
    return atomic_write_bytes(path, buf.getvalue())


def load_npz(path: str | os.PathLike) -> FMCWData | SweepData:
    """Read a file written by :func:`save_npz`.

    Every array's header is read first: its declared size is checked against
    :func:`radarloc.limits.memory_limit`, the scalar fields must be scalars and the
    samples' shape must be the one the waveform and channels imply, all before the samples
    are decompressed (a small file cannot inflate into gigabytes).

    Raises
    ------
    ValidationError
        Missing file, not an npz archive, a missing field, another schema, or an array
        whose declared shape or size does not fit.
    """
    p = Path(path)
    try:
        with open(p, "rb") as fh, zipfile.ZipFile(fh) as zf:
            shapes = _headers(zf, p)
            d = _scalars(zf, shapes, p)
            pairs = shapes.get("pairs", ((), None))[0]
            channels = pairs[0] if len(pairs) == 2 else -1  # (from_fields names bad pairs)
            for k in _BIG:
                if k in shapes:
                    check_declared(d, k, *shapes[k], channels=channels, where=str(p))
                    d[k] = _read(zf, k)
    except FileNotFoundError:
        raise ValidationError(f"{p}: no such file") from None
    except zipfile.BadZipFile:
        raise ValidationError(f"{p}: not an .npz archive (a .npy array or another file?)") from None
    except ValidationError:
        raise
    except (OSError, ValueError, EOFError, zlib.error, KeyError) as exc:
        raise ValidationError(f"{p}: not a radarloc .npz file ({exc or 'empty'})") from None
    return from_fields(d, str(p))


#: The arrays of :func:`to_fields` that may be large; every other field is a scalar.
_BIG = ("samples", "s")
_SMALL = ("pairs", "positions")


def _headers(zf: zipfile.ZipFile, p: Path) -> dict:
    """``{field: (shape, dtype)}`` from each member's ``.npy`` header (no data read)."""
    out = {}
    for info in zf.infolist():
        if not info.filename.endswith(".npy"):
            continue
        with zf.open(info) as f:
            version = np.lib.format.read_magic(f)
            if version == (1, 0):
                shape, _, dtype = np.lib.format.read_array_header_1_0(f)
            else:
                shape, _, dtype = np.lib.format.read_array_header_2_0(f)
        if dtype.hasobject:
            raise ValidationError(f"{p}: {info.filename} holds Python objects, not numbers")
        out[info.filename[:-4]] = (shape, dtype)
    return out


def _read(zf: zipfile.ZipFile, key: str) -> np.ndarray:
    with zf.open(f"{key}.npy") as f:
        return np.lib.format.read_array(f, allow_pickle=False)


def _scalars(zf: zipfile.ZipFile, shapes: dict, p: Path) -> dict:
    """Every field but the samples: scalars, and the small ``pairs`` / ``positions``."""
    d = {}
    for k, (shape, _) in shapes.items():
        if k in _BIG:
            continue
        n = float(np.prod(shape, dtype=float))
        limit = 3 * 256**2 if k in _SMALL else 1
        if n > limit or (k not in _SMALL and len(shape) > 0):
            raise ValidationError(f"{p}: field {k!r} declares shape {tuple(shape)}; expected "
                                  + ("a small table" if k in _SMALL else "a scalar"))
        d[k] = _read(zf, k)
    return d


def check_declared(fields: dict, key: str, shape, dtype, *, channels: int, where: str) -> None:
    """Refuse a samples array from its declared shape, before reading it.

    ``fields`` holds the scalars already read (``kind``, ``waveform_*`` / ``sweep_*``); the
    shape must be what they and the ``channels`` imply, and its size within the memory
    limit. Shared by the npz and HDF5 readers.
    """
    try:
        if str(fields.get("kind")) == "fmcw":
            expect = (None, channels, int(fields["waveform_chirps_per_frame"]),
                      int(fields["waveform_samples_per_chirp"]))
        elif str(fields.get("kind")) == "sweep":
            expect = (None, channels, int(fields["sweep_points"]))
        else:
            return  # from_fields names the unknown kind
    except KeyError as exc:
        raise ValidationError(f"{where}: missing field {exc.args[0]!r}") from None
    except (TypeError, ValueError, OverflowError) as exc:
        raise ValidationError(f"{where}: a field has the wrong type ({exc})") from None
    n = float(np.prod(shape, dtype=float)) * np.dtype(dtype).itemsize
    if len(shape) != len(expect) or any(
        e is not None and g != e for g, e in zip(shape, expect, strict=True)
    ):
        want = "(" + ", ".join("frames" if v is None else str(v) for v in expect) + ")"
        raise ValidationError(
            f"{where}: {key} declares shape {tuple(shape)} ({format_bytes(n)}) but the waveform "
            f"and channels need {want}"
        )
    check_bytes(f"{where}: {key} of shape {tuple(shape)}", n)
