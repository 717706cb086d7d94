"""Optional compiled kernels (numba). Every kernel has a pure-numpy path with the same results.

numba is an optional dependency (the ``fast`` extra). Set ``RADARLOC_NO_NUMBA=1`` to use
the numpy paths even where it is installed; the tests run both.
"""

from __future__ import annotations

import os

__all__ = ["available", "njit"]


def _load():
    if os.environ.get("RADARLOC_NO_NUMBA", "") not in ("", "0"):
        return None
    try:
        import numba
    except ImportError:  # pragma: no cover - the test extra installs numba
        return None
    return numba


_numba = _load()
#: Switch read at every call (tests turn it off to exercise the numpy paths).
enabled = _numba is not None


def available() -> bool:
    """True when compiled kernels are used (numba importable and not disabled)."""
    return enabled and _numba is not None


def njit(fn, *, cache: bool = False):
    """Compile ``fn`` with numba on first use (no parallelism, IEEE arithmetic), or None.

    ``cache=True`` keeps the machine code in ``__pycache__`` beside the source (numba's
    cache, invalidated when the file changes): for kernels whose compilation takes seconds.
    """
    if _numba is None:
        return None
    # error_model="numpy": IEEE division (inf/NaN), no Python zero-division check in the loop
    return _numba.njit(cache=cache, nogil=True, fastmath=False, error_model="numpy")(fn)
