"""Command-line interface: ``radarloc`` and ``python -m radarloc``.

The parser imports nothing heavy (``radarloc --help`` answers at once); each command imports
what it needs when it runs. Exit codes: 0 ok, 2 bad input (one line naming the option or
value and what is allowed), 1 an unexpected failure (with its traceback), 130 / 143
interrupted by SIGINT / SIGTERM.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from .. import __version__
from ..errors import RadarlocError
from . import _calibrate, _compile, _demo, _reproduce, _run, _sweep, _tof, _validate
from ._common import (  # noqa: F401 (the registries' names: tests keep them equal)
    _WRITTEN,
    BOARD_NAMES,
    DCA1000_DEVICE_NAMES,
    ESTIMATOR_NAMES,
    _status,
)
from ._reproduce import reproductions as _reproductions  # noqa: F401 (tests)

__all__ = ["main", "entry"]

#: Set when an interruption arrived inside an extension module's import (see :func:`entry`).
_HARD_EXIT: list[bool] = []


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning as one line a user reads: ``radarloc: warning: MESSAGE``."""
    from ._text import safe

    print(f"radarloc: warning: {safe(str(message))}", file=sys.stderr if file is None else file)


def _kernel_note(args: argparse.Namespace) -> None:
    """One line when numba is installed but the compiled kernels are not built here."""
    import warnings

    from .. import _accel

    warnings.filterwarnings("ignore", category=_accel.KernelsNotBuiltWarning)
    if _accel.mode() != "auto" or not _accel.installed() or getattr(args, "quiet", False):
        return
    st = _accel.status()
    if st["state"] == "not built":
        _status(args, "radarloc: note: compiled kernels not built for this machine yet: numpy "
                "paths (same results, slower); `radarloc compile` builds them once")
    elif st["state"] != "ok":
        _status(args, f"radarloc: note: compiled kernels {st['state']} here ({st['reason']}): "
                "numpy paths used")


class _Parser(argparse.ArgumentParser):
    """argparse, with errors on one line: ``radarloc CMD: error: ... (see --help)``."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


class _Help(argparse.ArgumentDefaultsHelpFormatter):
    """Defaults shown by argparse, except where there is none to show (None, a flag)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        if action.default is None or action.default is False:
            return action.help or ""
        return super()._get_help_string(action)


class _RawHelp(_Help, argparse.RawDescriptionHelpFormatter):
    """:class:`_Help`, with the description kept as written (a list)."""


#: The commands in the order ``--help`` lists them: each module's ``add_parser`` and ``run``.
COMMANDS = {"demo": _demo, "run": _run, "calibrate": _calibrate, "tof": _tof, "sweep": _sweep,
            "validate": _validate, "reproduce": _reproduce, "compile": _compile}


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="radarloc",
        formatter_class=_Help,
        description=(
            "Automotive radar localization: where is that object, how high is it, and is it "
            "real or a ghost? Lengths are in metres, frequencies in GHz on the command line."
        ),
    )
    p.add_argument("--version", action="version", version=f"radarloc {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    def command(name: str, help: str, description: str | None = None, *, raw: bool = False):
        fmt = _RawHelp if raw else _Help
        return sub.add_parser(name, help=help, description=description or help, formatter_class=fmt)

    for mod in COMMANDS.values():
        mod.add_parser(command).set_defaults(func=mod.run)
    return p


class _Terminated(BaseException):
    """SIGTERM, turned into an exception so that ``finally`` blocks and temp-file cleanup run."""


def _on_sigterm(signum, frame):  # pragma: no cover - exercised by a subprocess test
    raise _Terminated()


def _interruption(exc: BaseException) -> BaseException | None:
    """The KeyboardInterrupt / SIGTERM behind ``exc``, if one caused it.

    A signal that lands while a C extension initialises (matplotlib's ft2font, say) comes
    back as an ``ImportError: initialization failed`` whose cause is the interruption.
    """
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, (KeyboardInterrupt, _Terminated)):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return None


#: Commands whose work repays loading the compiled kernels (numba's import and the cached
#: code take about half a second; a frame of the built-in scene is then ~60 ms faster), so
#: the others (one frame, a few fixes or sweeps) run the numpy paths and start faster.
_KERNEL_COMMANDS = ("sweep", "reproduce")


def _repays_kernels(args: argparse.Namespace) -> bool:
    """A sweep, a reproduction, or every frame of a recording (run --radar-config)."""
    return args.command in _KERNEL_COMMANDS or getattr(args, "radar_config", None) is not None


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code.

    0 ok, 2 bad input (a radarloc error: the message names the value), 1 an unexpected
    failure (with its traceback), 130 / 143 interrupted by SIGINT / SIGTERM. Output files are
    written atomically, so an interruption leaves every file either as it was or complete.
    """
    import signal
    import threading
    import warnings

    parser = _parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    _WRITTEN.clear()
    old = None
    if threading.current_thread() is threading.main_thread():
        old = signal.signal(signal.SIGTERM, _on_sigterm)
    from .. import _accel

    kernels = _accel.enabled
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning  # restored when the block ends
            if _repays_kernels(args):
                _kernel_note(args)
            else:
                _accel.enabled = False
            # One BLAS thread: per-frame linear algebra is small, and OpenBLAS's threads
            # only add synchronisation to it (truncated SVDs slow down many times). Set for
            # this call only.
            from threadpoolctl import threadpool_limits

            with threadpool_limits(limits=1, user_api="blas"):
                return int(args.func(args))
    except RadarlocError as exc:
        print(f"radarloc: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `radarloc ... | head`: the reader left, not an error
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except (KeyboardInterrupt, _Terminated) as exc:
        return _interrupted(exc)
    except Exception as exc:
        cause = _interruption(exc)
        if cause is not None:  # an interruption an extension's import turned into an error
            _HARD_EXIT.append(True)
            return _interrupted(cause)
        import traceback

        traceback.print_exc()
        print(
            "radarloc: internal error (a bug: please report it with the command and the "
            "traceback above)",
            file=sys.stderr,
        )
        return 1
    finally:
        _accel.enabled = kernels
        if old is not None:
            signal.signal(signal.SIGTERM, old)


def _interrupted(exc: BaseException) -> int:
    done = ", ".join(_WRITTEN) if _WRITTEN else "no files"
    print(
        f"radarloc: interrupted; completed and written: {done}; every other output file "
        "is as it was before this run",
        file=sys.stderr,
    )
    return 143 if isinstance(exc, _Terminated) else 130


def entry() -> None:  # pragma: no cover - the console script; exercised by subprocess tests
    """The ``radarloc`` command: :func:`main`, then exit with its code.

    After an interruption inside an extension module's initialisation the half-initialised
    module can abort the interpreter's shutdown (SIGABRT instead of 130/143): then the
    process exits at once, output files already final or untouched and streams flushed.
    """
    code = main()
    if _HARD_EXIT:
        import os

        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":  # pragma: no cover
    entry()
