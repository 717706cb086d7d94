"""What radarloc accepts: physical ranges of every quantity and a memory budget.

Every boundary (the waveform and scene classes, the file readers, the scenario parser, the
command line) checks values against :data:`RANGES` and the memory a request implies against
:func:`memory_limit` *before* allocating it, so that a typo (a carrier of ``1e308``, ``frames
= 1e8``) or a hostile file (a header declaring terabytes) is a one-line error naming the
value, never a traceback from deep inside numpy or a machine out of memory.

The memory limit is ``RADARLOC_MAX_MEMORY`` (bytes, or a number with ``KiB``, ``MiB``,
``GiB``, ``TiB``, ``KB``, ``MB``, ``GB``, ``TB``), by default half of the machine's physical
memory, at most 8 GiB, and at most half of what the process may still map where it runs
under an address-space or data limit (``ulimit -v``, ``ulimit -d``, a container's
``RLIMIT_AS``). It bounds single requests (a simulation's samples, an array read from a
file, an estimator's working matrices), not the whole process.
"""

from __future__ import annotations

import math
import os
import re

from .errors import ValidationError

__all__ = ["RANGES", "check_range", "check_bytes", "format_bytes", "memory_limit"]

#: Accepted closed ranges ``(low, high, unit)`` of physical quantities, by name. Wide enough
#: for any radar a vehicle carries or a laboratory measures (a carrier from 1 GHz to 1 THz,
#: a scene within 10 km), narrow enough that arithmetic on them cannot overflow.
RANGES: dict[str, tuple[float, float, str]] = {
    "carrier": (1e9, 1e12, "Hz"),
    "bandwidth": (1e3, 1e12, "Hz"),
    "chirp_duration": (1e-9, 1.0, "s"),
    "chirp_interval": (1e-9, 1.0, "s"),
    "sample_rate": (1e3, 1e12, "Hz"),
    "sweep_frequency": (0.0, 1e12, "Hz"),
    "coordinate": (-1e4, 1e4, "m"),
    "velocity": (-1e3, 1e3, "m/s"),
    "length": (0.0, 1e4, "m"),
    "snr_db": (-100.0, 200.0, "dB"),
    "rcs": (1e-12, 1e6, "m^2"),
    "amplitude": (-1e12, 1e12, ""),
    "permittivity_real": (1.0, 1e4, ""),
    "permittivity_imag": (-1e4, 1e4, ""),
    "reflection": (-1.0, 1.0, ""),
    "beamwidth_deg": (1e-3, 360.0, "deg"),
    # |S| of a measured network: a passive one returns at most 1, an amplifier's gain is
    # below 120 dB; beyond that a value is a file's error, and its transforms overflow
    "s_parameter": (0.0, 1e6, ""),
}

#: Counts (integers) with their largest accepted value.
COUNTS: dict[str, int] = {
    "samples_per_chirp": 2**24,
    "chirps_per_frame": 2**16,
    "points": 2**24,
    "frames": 2**31,
    "sensors": 256,
    "scatterers": 10**6,
}


def check_range(name: str, value: float, kind: str | None = None) -> float:
    """``value`` as a float if it is finite and within ``RANGES[kind or name]``, else raise.

    ``name`` is what the message calls the value (an argument or a file's key).
    """
    low, high, unit = RANGES[kind or name]
    if isinstance(value, bool):
        raise ValidationError(f"{name}={value!r} must be a number")
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):
        raise ValidationError(f"{name}={value!r} must be a number") from None
    if not (math.isfinite(v) and low <= v <= high):
        u = f" {unit}" if unit else ""
        raise ValidationError(f"{name}={value!r} is outside the accepted {low:g} to {high:g}{u}")
    return v


def check_count(name: str, value: int, kind: str | None = None) -> int:
    """An integer count ``1 <= value <= COUNTS[kind or name]``, else raise."""
    top = COUNTS[kind or name]
    if isinstance(value, bool) or not isinstance(value, int) and not hasattr(value, "__index__"):
        raise ValidationError(f"{name}={value!r} must be an integer")
    v = int(value)
    if not 1 <= v <= top:
        raise ValidationError(f"{name}={v} is outside the accepted 1 to {top}")
    return v


_UNITS = {"": 1, "b": 1, "kb": 10**3, "mb": 10**6, "gb": 10**9, "tb": 10**12,
          "kib": 2**10, "mib": 2**20, "gib": 2**30, "tib": 2**40}


def memory_limit() -> int:
    """The largest single allocation radarloc plans, bytes (see the module docstring)."""
    text = os.environ.get("RADARLOC_MAX_MEMORY", "").strip()
    if text:
        m = re.fullmatch(r"([0-9.]+(?:e[0-9]+)?)\s*([a-zA-Z]*)", text)
        if m is None or m.group(2).lower() not in _UNITS:
            raise ValidationError(
                f"RADARLOC_MAX_MEMORY={text!r}: expected bytes or a number with KiB/MiB/GiB/TiB"
            )
        return int(float(m.group(1)) * _UNITS[m.group(2).lower()])
    try:
        phys = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        phys = 16 * 2**30
    return int(min(phys // 2, 8 * 2**30, _mappable() // 2))


def _mappable() -> float:
    """Bytes the process may still map under its RLIMIT_AS / RLIMIT_DATA (inf: no limit)."""
    try:
        import resource
    except ImportError:  # pragma: no cover - not POSIX
        return math.inf
    left = math.inf
    status = None
    for which, field in ((resource.RLIMIT_AS, "VmSize"), (resource.RLIMIT_DATA, "VmData")):
        soft = resource.getrlimit(which)[0]
        if soft == resource.RLIM_INFINITY or soft < 0:
            continue
        if status is None:
            try:
                with open("/proc/self/status", encoding="ascii", errors="replace") as fh:
                    status = fh.read()
            except OSError:  # pragma: no cover - no procfs: the limit alone
                status = ""
        m = re.search(rf"^{field}:\s+(\d+) kB", status, re.MULTILINE)
        used = int(m.group(1)) * 1024 if m else 0
        left = min(left, max(soft - used, 0))
    return left


def format_bytes(n: float) -> str:
    """``n`` bytes as ``'1.5 GiB'``."""
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= size:
            return f"{n / size:.1f} {unit}"
    return f"{int(n)} B"


def check_bytes(what: str, n_bytes: float, hint: str = "") -> None:
    """Raise if ``what`` would need more than :func:`memory_limit` bytes.

    ``what`` names the request and where its size comes from, e.g. ``"simulation.frames =
    100000000: the samples"``; ``hint`` says what to do instead (``"call it on chunks of
    100000 positions"``).
    """
    limit = memory_limit()
    if not n_bytes <= limit:
        raise ValidationError(
            f"{what} would need {format_bytes(n_bytes)}, over the limit of "
            f"{format_bytes(limit)} (RADARLOC_MAX_MEMORY)" + (f"; {hint}" if hint else "")
        )


def chunk_hint(what: str, n: int, n_bytes: float) -> str:
    """``'call it on chunks of at most K <what>'`` for a request of ``n`` items."""
    k = max(1, int(n * memory_limit() / max(n_bytes, 1.0) / 2))
    return f"call it on chunks of at most {k} {what}"
