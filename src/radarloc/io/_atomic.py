"""Files that appear whole or not at all: a temporary file beside the target, renamed over it.

Every writer in :mod:`radarloc.io` (and the command line's) goes through these.
"""

from __future__ import annotations

import contextlib
import os
import uuid
from pathlib import Path

__all__ = ["atomic_open", "atomic_write_bytes", "atomic_write"]


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "wb", **kwargs):
    """A file to write that replaces ``path`` only when complete (see :func:`atomic_write_bytes`).

    ``mode`` is ``'wb'`` or ``'w'`` (``kwargs`` go to :func:`open`); on any exception the
    temporary file is removed and ``path`` is left as it was.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.parent / f".{target.name}.{uuid.uuid4().hex}.tmp"
    try:
        with open(tmp, mode.replace("w", "x"), **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to a fresh temporary file beside ``path``, then rename it over ``path``.

    An interrupted write leaves the previous file intact (the rename is atomic on POSIX);
    the file gets the usual permissions (the process umask applies).
    """
    with atomic_open(path, "wb") as fh:
        fh.write(data)
    return Path(path)


def atomic_write(path: str | os.PathLike, text: str) -> Path:
    """Text (UTF-8) version of :func:`atomic_write_bytes`."""
    return atomic_write_bytes(path, text.encode("utf-8"))
