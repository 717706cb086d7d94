"""Optional compiled kernels (numba): one decorator, a safe cache and a self-test.

numba is an optional dependency (the ``fast`` extra). Every kernel has a numpy path that
gives the same results (to rounding; the tests compare them), so compiled code is a speed-up
and never a requirement. Three things keep it from ever costing a user more than it gives:

- **One way to write a kernel.** :func:`kernel` marks a function where it is defined: with
  numba it becomes a lazily compiled dispatcher, without numba it stays the plain function.
  Kernels that call each other resolve one another as globals when the first one compiles.
- **A cache that cannot go stale.** Compiled code is kept in one folder per
  (radarloc version, the source of every kernel module, numba, llvmlite, Python, the CPU
  name and features code is generated for, numba's code-generation settings), under
  :func:`cache_root`. A kernel inlines the helpers of other files; numba's own cache only
  checks the kernel's file, and a cache folder shared between processes can pair an index
  with another process's data file. Here any change of any kernel source means a new
  folder, and reads and writes of a folder's files hold a file lock.
- **A self-test before first use.** ``radarloc compile`` (:func:`build`) compiles every
  kernel in a child process and compares each with its numpy path. Only when the child
  finishes with every check passed is the folder marked trusted; a crash (a signal) or a
  mismatch marks it failed, with the reason, and radarloc keeps to the numpy paths on this
  machine. By default (``RADARLOC_NUMBA=auto``) the compiled kernels are used only from a
  trusted folder, so nothing compiles behind a user's back and a compiler fault on an
  unusual CPU can never crash their process.

``RADARLOC_NUMBA``: ``auto`` (default, as above), ``on`` (compile on first use in this
process, no self-test: development, tests and benchmarks), ``off`` (numpy paths only; also
``RADARLOC_NO_NUMBA=1``). ``RADARLOC_CACHE_DIR`` overrides :func:`cache_root`.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import sys
import warnings
from pathlib import Path

from .errors import RadarlocWarning

__all__ = [
    "KernelsNotBuiltWarning",
    "available",
    "build",
    "cache_dir",
    "cache_root",
    "installed",
    "kernel",
    "mode",
    "plain",
    "status",
]

#: Modules that define kernels (relative to the package), hashed into the cache key: a
#: kernel may inline helpers from any of them. :func:`kernel` refuses a function defined
#: elsewhere, so a new kernel module cannot be forgotten here.
KERNEL_MODULES = (
    "_accel.py",
    "_linalg_kernel.py",
    "geometry/_fast.py",
    "geometry/_multilaterate_kernel.py",
    "association/_hypotheses_kernel.py",
    "multipath/_vp_kernel.py",
    "multipath/_grid_kernel.py",
    "spectral/_relax_kernel.py",
    "spectral/_relax_tones.py",
    "array/_peak_kernel.py",
    "spectral/_cfar_kernel.py",
)

_PACKAGE = Path(__file__).resolve().parent
_STAMP = "selftest.json"


class KernelsNotBuiltWarning(RadarlocWarning):
    """numba is installed but the compiled kernels are not built (or failed) here.

    radarloc runs its numpy paths (the same results, several times slower) until
    ``radarloc compile`` has built and checked the kernels for this machine.
    """


def mode() -> str:
    """The compiled-kernel policy from the environment: ``'auto'``, ``'on'`` or ``'off'``."""
    if os.environ.get("RADARLOC_NO_NUMBA", "") not in ("", "0"):
        return "off"
    value = os.environ.get("RADARLOC_NUMBA", "auto").strip().lower() or "auto"
    return {"1": "on", "true": "on", "0": "off", "false": "off"}.get(value, value)


def installed() -> bool:
    """True when numba can be imported here (it is imported only when kernels are used)."""
    if not _installed:
        import importlib.util

        _installed.append(importlib.util.find_spec("numba") is not None)
    return _installed[0]


_installed: list[bool] = []
#: Switch read at every call (tests turn it off to exercise the numpy paths; the CLI turns
#: it off for work too small to repay loading the compiled code).
enabled = mode() != "off"
#: numba, once :func:`_activate` has imported it (None before and without numba).
_numba = None
#: Every kernel: (its module's globals, name, Python function, reassoc), in definition order.
_REGISTRY: list[tuple[dict, str, object, bool]] = []
#: The self-test verdict of this process's cache folder, read once (None: not yet read).
_verdict: dict | None = None
_warned = False


def _unique_symbols(numba) -> None:
    """Make the symbols numba gives compiled functions unique across processes.

    numba names each compiled function (its own and the helpers it generates, such as the
    quicksort behind ``np.argsort`` and ``ndarray.sort``) by a per-process counter. Two
    processes that compile different functions can therefore give them the same symbol,
    and a process that loads both from the cache links every call to whichever body came
    first: ``np.argsort`` ran the in-place sort and returned float bits as indices, and a
    kernel indexing with them crashed the interpreter (numba issue 10486, open in 0.68;
    reproduced in ``tests/test_accel.py``). Starting the counter at a random 62-bit value
    makes such a collision as likely as guessing a 62-bit key. Applies to every numba
    function compiled after radarloc's kernels are first used, to their benefit.
    """
    import itertools
    import secrets

    ident = getattr(getattr(numba.core, "bytecode", None), "FunctionIdentity", None)
    if ident is not None and hasattr(ident, "_unique_ids"):
        ident._unique_ids = itertools.count(secrets.randbits(62))


def cache_root() -> Path:
    """Where compiled kernels are kept: ``RADARLOC_CACHE_DIR``, else beside the environment.

    In a virtual environment (a writable ``sys.prefix`` other than the base installation)
    the folder is ``<prefix>/var/cache/radarloc``, so that it goes with the numba it was
    built by; otherwise ``$XDG_CACHE_HOME/radarloc`` (``~/.cache/radarloc``).
    """
    env = os.environ.get("RADARLOC_CACHE_DIR", "")
    if env:
        return Path(env)
    if sys.prefix != sys.base_prefix and os.access(sys.prefix, os.W_OK):
        return Path(sys.prefix) / "var" / "cache" / "radarloc"
    base = os.environ.get("XDG_CACHE_HOME", "") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "radarloc"


def _cpu() -> tuple[str, str]:
    """The CPU name and features numba generates code for (``NUMBA_CPU_*`` or the host).

    numba's own rule (``numba.core.config``), read without importing numba.
    """
    import llvmlite.binding as ll

    name = os.environ.get("NUMBA_CPU_NAME") or ll.get_host_cpu_name()
    feats = os.environ.get("NUMBA_CPU_FEATURES")
    if feats is None:
        feats = "" if name.lower() == "generic" else ll.get_host_cpu_features().flatten()
    return str(name), str(feats)


def _versions() -> tuple[str, str]:
    from importlib.metadata import version

    return version("numba"), version("llvmlite")


_key_cache: list[str] = []


def _key() -> str:
    """Hex digest naming this process's cache folder (see the module docstring)."""
    if _key_cache:
        return _key_cache[0]
    from . import __version__

    h = hashlib.sha256()
    codegen = ("NUMBA_BOUNDSCHECK", "NUMBA_OPT", "NUMBA_DEBUGINFO")
    settings = [os.environ.get(k, "") for k in codegen]
    for p in (__version__, *_versions(), sys.version, *_cpu(), repr(settings)):
        h.update(str(p).encode() + b"\0")
    for rel in KERNEL_MODULES:
        h.update(rel.encode() + b"\0" + (_PACKAGE / rel).read_bytes() + b"\0")
    _key_cache.append(h.hexdigest()[:20])
    return _key_cache[0]


def cache_dir() -> Path | None:
    """The folder of compiled kernels this process uses (None without numba)."""
    if not installed():
        return None
    return cache_root() / f"{_cpu()[0]}-{_key()}"


@contextlib.contextmanager
def _locked(folder: Path, *, shared: bool = False, name: str = ".lock"):
    """Hold a lock on ``folder`` (an ``flock`` on ``folder/name`` where available).

    ``.lock`` guards the cache files (held while numba reads or writes one); ``.build``
    serialises :func:`build` (whose child process takes ``.lock`` itself).
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - Windows: numba's own atomic renames only
        yield
        return
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / name, "a+b") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_SH if shared else fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def _make_cache_class():
    """The per-function cache class of numba, pointed at :func:`cache_dir` and locked."""
    from numba.core import caching

    class Locator(caching._CacheLocator):
        def __init__(self, py_func, py_file):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            self._path = str(cache_dir())

        def get_cache_path(self):
            return self._path

        def get_source_stamp(self):
            return _key()  # the folder is already specific to every kernel source

        def get_disambiguator(self):
            return str(self._lineno)

        @classmethod
        def from_function(cls, py_func, py_file):
            self = cls(py_func, py_file)
            try:
                self.ensure_cache_path()
            except OSError:
                return None  # not writable: numba raises, and the kernel compiles uncached
            return self

    class Impl(caching.CompileResultCacheImpl):
        _locator_classes = [Locator]

    class Cache(caching.FunctionCache):
        _impl_class = Impl

        def load_overload(self, sig, target_context):
            try:
                with _locked(Path(self._cache_path), shared=True):
                    return super().load_overload(sig, target_context)
            except Exception:  # an unreadable entry: compile anew (and overwrite it)
                return None

        def save_overload(self, sig, data):
            with contextlib.suppress(OSError), _locked(Path(self._cache_path)):
                super().save_overload(sig, data)

    return Cache


def _compile(fn, reassoc: bool, cache_class):
    """A lazily compiling numba dispatcher of ``fn``, with radarloc's options and cache."""
    # error_model="numpy": IEEE division (inf/NaN), no Python zero-division check in loops
    disp = _numba.njit(
        cache=False, nogil=True, fastmath={"reassoc"} if reassoc else False, error_model="numpy"
    )(fn)
    try:
        disp._cache = cache_class(disp.py_func)
    except (RuntimeError, OSError):  # no writable cache folder: compile uncached
        pass
    return disp


def _activate() -> None:
    """Import numba and turn every registered kernel into a dispatcher, in place.

    Each kernel module's globals are rebound (also names imported from another kernel
    module), so that kernels calling each other resolve dispatchers when they compile, and
    Python call sites, which look kernels up as globals at call time, get them too.
    """
    global _numba, _Cache
    if _numba is not None:
        return
    import numba

    _unique_symbols(numba)
    _numba = numba
    _Cache = _make_cache_class()
    compiled = {id(fn): _compile(fn, reassoc, _Cache) for _, _, fn, reassoc in _REGISTRY}
    for space in {id(g): g for g, _, _, _ in _REGISTRY}.values():
        for name, value in list(space.items()):
            if id(value) in compiled:
                space[name] = compiled[id(value)]


_Cache = None


def kernel(fn=None, *, reassoc: bool = False):
    """Mark ``fn`` as a compiled kernel, where it is defined; returns ``fn``.

    Use as ``@kernel`` or ``@kernel(reassoc=True)`` in one of :data:`KERNEL_MODULES`.
    Nothing is compiled or imported here: when :func:`available` first says yes, numba is
    imported and every kernel's name becomes a lazily compiling dispatcher (IEEE
    arithmetic, no parallelism, the GIL released, the machine code cached; see the module
    docstring). So a kernel is called only behind ``if _accel.available():`` and by its
    global name. ``reassoc=True`` lets the compiler reorder sums (LLVM's ``reassoc`` flag
    alone, none of fast-math's finite-math or reciprocal assumptions) so that reductions
    such as ``s += x[t] * y[t]`` vectorise; the result differs from the sequential sum by
    rounding only. Kernels that must match their numpy path bit for bit keep strict order.
    """
    if fn is None:
        return lambda f: kernel(f, reassoc=reassoc)
    path = Path(fn.__code__.co_filename).resolve()
    rel = path.relative_to(_PACKAGE).as_posix() if path.is_relative_to(_PACKAGE) else str(path)
    if rel not in KERNEL_MODULES:
        raise RuntimeError(f"kernel {fn.__name__} is defined in {rel}, not in KERNEL_MODULES")
    _REGISTRY.append((fn.__globals__, fn.__name__, fn, reassoc))
    if _numba is not None:  # a module imported after activation
        return _compile(fn, reassoc, _Cache)
    return fn


def plain(fn):
    """The Python function behind a kernel (for a rule that both paths share)."""
    return getattr(fn, "py_func", fn)


def _read_verdict() -> dict:
    folder = cache_dir()
    try:
        data = json.loads((folder / _STAMP).read_text())
    except (OSError, ValueError):
        return {"state": "not built", "reason": f"no self-test result in {folder}"}
    if not isinstance(data, dict) or data.get("key") != _key():
        return {"state": "not built", "reason": f"the self-test result in {folder} is not ours"}
    return data


def available() -> bool:
    """True when compiled kernels are used for the call at hand.

    That needs numba, ``enabled`` (tests and the CLI switch it) and the policy of
    :func:`mode`: with ``auto`` a cache folder that passed the self-test. In ``auto`` mode
    without it, the first call warns once (:class:`KernelsNotBuiltWarning`) and the numpy
    paths run. The first True imports numba and activates the kernels.
    """
    global _verdict, _warned
    if not (enabled and installed()):
        return False
    m = mode()
    if m == "auto":
        if _verdict is None:
            _verdict = _read_verdict()
        if _verdict.get("state") != "ok":
            if not _warned:
                _warned = True
                warnings.warn(
                    f"radarloc's compiled kernels are {_verdict.get('state')} on this machine "
                    f"({_verdict.get('reason')}): using the numpy paths (same results, "
                    "slower). Run `radarloc compile` once to build and check them.",
                    KernelsNotBuiltWarning,
                    stacklevel=3,
                )
            return False
    elif m != "on":
        return False
    if _numba is None:
        _activate()
    return True


def status() -> dict:
    """What radarloc's compiled kernels are doing here, as a dict for people and logs.

    Keys: ``mode``, ``numba`` (version or None), ``cpu``, ``cache`` (folder), ``state``
    (``'ok'``, ``'not built'``, ``'crashed'``, ``'mismatch'``, ``'off'`` or ``'no numba'``)
    and ``reason``.
    """
    m = mode()
    if m == "off" or not installed():
        off = m == "off"
        why = "RADARLOC_NUMBA=off" if off else "numba is not installed"
        return {"mode": m, "numba": None, "cpu": None, "cache": None,
                "state": "off" if off else "no numba", "reason": why}
    v = _read_verdict()
    return {
        "mode": m,
        "numba": _versions()[0],
        "cpu": _cpu()[0],
        "cache": str(cache_dir()),
        "state": v.get("state"),
        "reason": v.get("reason", ""),
    }


#: The child process of :func:`build` (the tests substitute crashing ones).
_SELFTEST = ("-m", "radarloc._selftest")


def build(*, progress=None, timeout: float = 1800.0) -> dict:
    """Compile every kernel and check it against its numpy path, in a child process.

    ``progress(line)`` receives each line the child reports (one per check). The verdict is
    written to the cache folder and returned (:func:`status`'s dict): ``'ok'`` when the
    child passed every check, ``'crashed'`` when it died of a signal (the check it was
    running is named), ``'mismatch'`` when a kernel disagreed with its numpy path. A
    folder marked ``'ok'`` is what ``RADARLOC_NUMBA=auto`` uses.
    """
    import signal
    import subprocess
    import time

    global _verdict
    if mode() == "off" or not installed():
        return status()
    folder = cache_dir()
    env = dict(os.environ, RADARLOC_NUMBA="on", RADARLOC_CACHE_DIR=str(cache_root()))
    env.pop("RADARLOC_NO_NUMBA", None)
    with _locked(folder, name=".build"):
        (folder / _STAMP).unlink(missing_ok=True)
        t0 = time.monotonic()
        last = "starting"
        failed: list[str] = []
        with subprocess.Popen(
            [sys.executable, *_SELFTEST],
            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        ) as proc:
            try:
                for line in proc.stdout:
                    line = line.rstrip("\n")
                    if line.startswith(("ok ", "FAIL ")):
                        last = line.split(" ", 2)[1].rstrip(":")
                        if line.startswith("FAIL "):
                            failed.append(line[5:])
                    if progress is not None:
                        progress(line)
                    if time.monotonic() - t0 > timeout:
                        proc.kill()
                rc = proc.wait()
            except BaseException:
                proc.kill()
                raise
        if rc < 0:
            try:
                sig = signal.Signals(-rc).name
            except ValueError:
                sig = f"signal {-rc}"
            verdict = {"state": "crashed", "reason": f"the self-test died of {sig} after {last}"}
        elif failed:
            verdict = {"state": "mismatch", "reason": "; ".join(failed)}
        elif rc != 0:
            verdict = {"state": "crashed", "reason": f"the self-test exited with {rc} after {last}"}
        else:
            took = time.monotonic() - t0
            verdict = {"state": "ok", "reason": f"every check passed ({took:.0f} s)"}
        verdict.update(key=_key(), cpu=_cpu()[0], numba=_versions()[0])
        tmp = folder / f".{_STAMP}.{os.getpid()}.tmp"
        tmp.write_text(json.dumps(verdict, indent=1))
        os.replace(tmp, folder / _STAMP)
    _verdict = None
    return status()
