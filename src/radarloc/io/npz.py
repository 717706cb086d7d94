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
from ..waveform import FMCW, SteppedFrequency
from .results import atomic_write_bytes

__all__ = ["save_npz", "load_npz", "NPZ_SCHEMA"]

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

    Raises
    ------
    ValidationError
        Missing file, not an npz archive, a missing field or another schema.
    """
    p = Path(path)
    try:
        with open(p, "rb") as fh, np.load(fh, allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise ValidationError(f"{p}: no such file") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        raise ValidationError(f"{p}: not a radarloc .npz file ({exc or 'empty'})") from None
    return from_fields(d, str(p))
