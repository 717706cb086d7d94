"""Reading the small files a user names (scenarios, profiles, layouts, specs, results).

Each is read only if it is a regular file (not a device such as ``/dev/zero``, a pipe or a
socket, whose size says nothing) of at most a bounded size, checked before any byte is read
and again while reading (a file that grows meanwhile is refused, not read without end).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from ..errors import ValidationError

#: Largest text file of settings read (a scenario or a profile is a few kB).
MAX_TEXT_BYTES = 4 * 2**20


def read_small(
    path: str | os.PathLike, what: str, *, limit: int = MAX_TEXT_BYTES,
    error: type[ValidationError] = ValidationError,
) -> bytes:
    """The bytes of the regular file ``path`` of at most ``limit`` bytes, else ``error``.

    ``what`` names the kind of file in the messages (``'scenario'``, ``'radar
    configuration'``).
    """
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise error(f"{p}: no such {what} file") from None
    except OSError as exc:
        raise error(f"{p}: cannot read the {what} file ({exc.strerror})") from None
    if stat.S_ISDIR(st.st_mode):
        raise error(f"{p}: a folder, not a {what} file")
    if not stat.S_ISREG(st.st_mode):
        raise error(f"{p}: not a regular file (a device, pipe or socket), so not a {what} file")
    if st.st_size > limit:
        raise error(f"{p}: {st.st_size} bytes is not a {what} file (at most {limit} bytes)")
    try:
        with open(p, "rb") as fh:
            raw = fh.read(limit + 1)
    except OSError as exc:
        raise error(f"{p}: cannot read the {what} file ({exc.strerror})") from None
    if len(raw) > limit:
        raise error(f"{p}: grew past {limit} bytes while read; not a {what} file")
    return raw
