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
from ..limits import check_bytes, format_bytes
from ._atomic import atomic_write_bytes
from .npz import check_declared, from_fields, to_fields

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


def load_hdf5(
    path: str | os.PathLike, *, group: str = "/", allow_external: bool = False
) -> FMCWData | SweepData:
    """Read a file written by :func:`save_hdf5` (or by another tool in the same layout).

    Nothing outside ``path`` is read unless ``allow_external``: a dataset reached through an
    external link, stored in external raw files or assembled from other files (a virtual
    dataset) is refused, as any of them can make "the samples" any file on the machine.
    Every dataset's and attribute's declared size is checked against
    :func:`radarloc.limits.memory_limit` before it is read.

    Raises
    ------
    ValidationError
        Missing file, not HDF5, a missing group, dataset or attribute, another schema, a
        reference to another file, or a size over the limit.
    """
    h5py = _h5py()
    p = Path(path)
    if not p.is_file():
        raise ValidationError(f"{p}: no such file")
    try:
        with h5py.File(p, "r") as f:
            if group != "/" and _is_external(f, group, h5py):
                raise ValidationError(f"{p}: group {group!r} is a link to another file")
            if group not in f:
                raise ValidationError(f"{p}: no group {group!r}")
            g = f[group]
            d = {}
            for k in g.attrs:
                aid = g.attrs.get_id(k)
                n = float(np.prod(aid.shape or (), dtype=float)) * aid.dtype.itemsize
                check_bytes(f"{p}: attribute {k!r}", n)
                if n > 2**20:
                    raise ValidationError(f"{p}: attribute {k!r} is {format_bytes(n)}; a "
                                          "radarloc file's attributes are scalars")
                d[k] = g.attrs[k]
            for k in ("pairs", "positions", "samples", "s"):  # the small ones first
                if k in g or g.get(k, getlink=True) is not None:
                    d[k] = _dataset(g, k, p, h5py, allow_external, d)
    except ValidationError:
        raise
    except (OSError, KeyError, ValueError, TypeError, RuntimeError) as exc:  # h5py's many
        raise ValidationError(f"{p}: not a readable HDF5 file ({exc})") from None
    for k in ("kind",):
        if isinstance(d.get(k), bytes):
            d[k] = d[k].decode("utf-8", "replace")
    return from_fields(d, str(p))


def _is_external(g, name: str, h5py) -> bool:
    return isinstance(g.get(name, getlink=True), h5py.ExternalLink)


def _dataset(g, k: str, p: Path, h5py, allow_external: bool, fields: dict) -> np.ndarray:
    """Dataset ``k`` of group ``g``, read after its storage and size are checked."""
    if not allow_external and _is_external(g, k, h5py):
        raise ValidationError(
            f"{p}: {k!r} is an external link to another file; radarloc reads only the file "
            "it is given (allow_external=True to follow it)"
        )
    ds = g[k]
    if not isinstance(ds, h5py.Dataset):
        raise ValidationError(f"{p}: {k!r} is not a dataset")
    if not allow_external and ds.is_virtual:
        raise ValidationError(
            f"{p}: {k!r} is a virtual dataset assembled from other files; radarloc reads only "
            "the file it is given (allow_external=True to read them)"
        )
    if not allow_external and ds.external:
        raise ValidationError(
            f"{p}: {k!r} is stored in external raw file(s) {[e[0] for e in ds.external][:2]}; "
            "radarloc reads only the file it is given (allow_external=True to read them)"
        )
    if ds.dtype.kind not in "biufc":
        raise ValidationError(f"{p}: {k!r} holds {ds.dtype}, not numbers")
    if k in ("samples", "s"):
        pairs = fields.get("pairs")
        channels = pairs.shape[0] if isinstance(pairs, np.ndarray) and pairs.ndim == 2 else -1
        check_declared(fields, k, ds.shape, ds.dtype, channels=channels, where=str(p))
    elif float(np.prod(ds.shape, dtype=float)) > 3 * 256**2:
        raise ValidationError(f"{p}: {k!r} declares shape {ds.shape}; expected a small table")
    return ds[()]
