"""HDF5 files of `FMCWData` / `SweepData` (h5py; the ``io`` extra).

Layout (schema 1): datasets ``samples`` (FMCW, shape (frames, P, chirps, N)) or ``s``
(sweep, (frames, P, points)), ``pairs`` (P, 2) and ``positions`` (S, 3) in metres; the
scalars of :func:`radarloc.io.npz.to_fields` (``kind``, ``schema``, ``waveform_*`` or
``sweep_*``, SI units) as attributes of the root group (or of ``group``). Files written by
other tools load if they follow it.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..data import FMCWData, SweepData
from ..errors import ValidationError
from .npz import from_fields, to_fields
from .results import atomic_write_bytes

__all__ = ["save_hdf5", "load_hdf5"]

_ARRAYS = ("samples", "s", "pairs", "positions")


def _h5py():
    try:
        import h5py
    except ImportError:  # pragma: no cover - the io extra is installed by `make test`
        raise ValidationError("HDF5 needs h5py: pip install 'radarloc[io]'") from None
    return h5py


def save_hdf5(path: str | os.PathLike, data: FMCWData | SweepData, *, group: str = "/") -> Path:
    """Write radar data to an HDF5 file (atomically: built in memory, then renamed)."""
    h5py = _h5py()
    import io

    fields = to_fields(data)
    buf = io.BytesIO()
    with h5py.File(buf, "w") as f:
        g = f.require_group(group)
        for k, v in fields.items():
            if k in _ARRAYS:
                g.create_dataset(k, data=np.asarray(v), compression="gzip", shuffle=True)
            else:
                g.attrs[k] = v
    return atomic_write_bytes(path, buf.getvalue())


def load_hdf5(path: str | os.PathLike, *, group: str = "/") -> FMCWData | SweepData:
    """Read a file written by :func:`save_hdf5` (or by another tool in the same layout).

    Raises
    ------
    ValidationError
        Missing file, not HDF5, a missing group, dataset or attribute, or another schema.
    """
    h5py = _h5py()
    p = Path(path)
    if not p.is_file():
        raise ValidationError(f"{p}: no such file")
    try:
        with h5py.File(p, "r") as f:
            if group not in f:
                raise ValidationError(f"{p}: no group {group!r}")
            g = f[group]
            d = {k: g.attrs[k] for k in g.attrs}
            for k in _ARRAYS:
                if k in g:
                    if not isinstance(g[k], h5py.Dataset):
                        raise ValidationError(f"{p}: {k!r} is not a dataset")
                    d[k] = g[k][()]
    except ValidationError:
        raise
    except (OSError, KeyError, ValueError, TypeError, RuntimeError) as exc:  # h5py's many
        raise ValidationError(f"{p}: not a readable HDF5 file ({exc})") from None
    for k in ("kind",):
        if isinstance(d.get(k), bytes):
            d[k] = d[k].decode("utf-8", "replace")
    return from_fields(d, str(p))
