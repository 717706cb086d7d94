"""``radarloc compile``: build and self-test the compiled kernels."""

from __future__ import annotations

import argparse

from ._common import QUIET, _status


def add_parser(command) -> argparse.ArgumentParser:
    """The ``compile`` command's options (``command(name, help, ...)`` makes its parser)."""
    p = command(
        "compile",
        "build and self-test the compiled kernels (numba) for this machine",
        "Compile every kernel once for this machine and radarloc version, and check each "
        "against its numpy path in a child process (a crash there cannot take radarloc "
        "down). Until this has passed, radarloc runs its numpy paths (RADARLOC_NUMBA=auto).",
    )
    p.add_argument("--status", action="store_true", help="only show the kernels' state")
    p.add_argument("--quiet", "-q", **QUIET)
    return p


def run(args: argparse.Namespace) -> int:
    """``radarloc compile``: build and check the compiled kernels, or show their state."""
    from .. import _accel

    if args.status:
        st = _accel.status()
    elif _accel.mode() == "off" or not _accel.installed():
        st = _accel.status()
        print(f"radarloc compile: nothing to build ({st['reason']}; the numpy paths run)")
        return 0
    else:
        print(
            f"radarloc compile: building and checking the compiled kernels in "
            f"{_accel.cache_dir()} (once per machine and version; a minute or two) ...",
            flush=True,
        )
        st = _accel.build(progress=lambda line: _status(args, "  " + line))
    for k in ("state", "reason", "mode", "numba", "cpu", "cache"):
        print(f"{k:>7}: {st[k]}")
    return 0 if st["state"] in ("ok", "no numba", "off") or args.status else 1
