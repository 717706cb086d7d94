"""Monte Carlo parameter sweeps: a grid of study parameters x trials, on Dask when it pays.

A :class:`SweepSpec` names a study of :data:`STUDIES`, the grid (or list) of parameter
values, the fixed parameters, the trials per grid point and the seed. :func:`run_sweep`
splits it into tasks of ``chunk_trials`` trials, runs them in-process or on Dask
(``dask.distributed``: an embedded ``LocalCluster`` or an existing scheduler), and returns an
``xarray.Dataset`` with one labelled dimension per swept parameter.

Reproducible: a task is named by what it computes (the study, its point's parameters, the
seed and its chunk), not by where its point sits in the grid, and draws from a
``SeedSequence`` spawned from that name; the chunks of a point are combined in chunk order.
So the result is bit-identical for any number of workers, any completion order and any
order of the grid's keys or values. Nothing lost: with a ``store`` every finished task is
saved as it completes and a re-run computes only what is missing (at the right points, even
after the spec's grid was reordered); a task that keeps failing (after ``retries``) is
reported with its parameters while the rest completes.

References
----------
.. [Shishanov2019] A. Shishanov, D. Bystrov, E. Hoare, A. Stove, M. Gashinova,
   M. Cherniakov, N. Tran, P. Clarke, "Height-finding for automotive THz radars,"
   IEEE Trans. Intell. Transp. Syst. 20(3), 2019. doi:10.1109/TITS.2018.2845542
.. [Rabe2009] H. Rabe, E. Denicke, G. Armbrecht, T. Musch, I. Rolfes, "Considerations on
   radar localization in multi-target environments," Adv. Radio Sci. 7, 2009.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import signal
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .._validation import as_int
from ..errors import ValidationError
from .studies import STUDIES, Study, register_study

__all__ = [
    "SweepSpec", "Task", "run_sweep", "run_task", "STUDIES", "Study", "register_study",
    "dask_client",
]

#: Default trials per task of each study: large enough to amortise Dask's ~1 ms a task,
#: small enough that a sweep splits into many tasks to balance.
_CHUNK = {"trilateration": 20000, "association": 10, "height": 10}
#: Largest sweep accepted: grid points, and tasks (points x chunks). Checked from the spec,
#: before any list of them is built.
MAX_POINTS = 10**6
MAX_TASKS = 10**6


def _canonical(v):
    """A parameter value as JSON sees it (numpy scalars as Python's)."""
    return v.item() if isinstance(v, np.generic) else v


def task_identity(study: str, params: dict, seed: int, chunk_trials: int) -> str:
    """Hex name of a grid point's work: study, parameters, seed and chunking (no position)."""
    doc = {"study": study, "params": {k: _canonical(v) for k, v in params.items()},
           "seed": seed, "chunk_trials": chunk_trials}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


@dataclass(frozen=True)
class Task:
    """One unit of work: ``n`` trials, chunk ``chunk`` of grid point ``point`` (flat index).

    ``ident`` names the point's work independently of its position (:func:`task_identity`);
    the store key and the random stream come from it.
    """

    point: int
    chunk: int
    n: int
    ident: str = ""

    @property
    def key(self) -> str:
        """Store key of the task: its point's identity and its chunk."""
        return f"{self.ident[:32]}-c{self.chunk:05d}"

    @property
    def spawn_key(self) -> tuple[int, int, int]:
        """The ``SeedSequence`` spawn key: two 64-bit words of the identity, the chunk."""
        return int(self.ident[:16], 16), int(self.ident[16:32], 16), self.chunk


@dataclass(frozen=True)
class SweepSpec:
    """What to sweep.

    Parameters
    ----------
    study : str
        A name in :data:`STUDIES`.
    grid : dict
        Swept parameter -> sequence of values. ``mode='grid'``: the Cartesian product, one
        dimension per parameter in this order; ``mode='list'``: equal-length sequences zipped
        along one dimension ``point``.
    trials : int
        Monte Carlo trials per grid point.
    seed : int
        Root of every task's random stream.
    fixed : dict
        Other study parameters (defaults otherwise).
    chunk_trials : int, optional
        Trials per task (default: the study's own, capped at ``trials``).
    mode : {'grid', 'list'}
    """

    study: str
    grid: dict
    trials: int
    seed: int = 0
    fixed: dict = field(default_factory=dict)
    chunk_trials: int | None = None
    mode: str = "grid"

    def __post_init__(self) -> None:
        if self.study not in STUDIES:
            raise ValidationError(f"study={self.study!r} is not one of {sorted(STUDIES)}")
        st = STUDIES[self.study]
        if not isinstance(self.grid, dict) or not self.grid:
            raise ValidationError("grid must map at least one parameter to its values")
        grid = {}
        for k, v in self.grid.items():
            vals = tuple(v) if isinstance(v, list | tuple | np.ndarray) else (v,)
            if not vals:
                raise ValidationError(f"grid.{k} has no values")
            grid[k] = tuple(x.item() if isinstance(x, np.generic) else x for x in vals)
        if not isinstance(self.fixed, dict):
            raise ValidationError(f"fixed must be a dict of parameters, got {self.fixed!r}")
        overlap = sorted(set(grid) & set(self.fixed))
        if overlap:
            raise ValidationError(f"{overlap} are both swept and fixed")
        st.resolve({**grid, **self.fixed})  # unknown names
        for k, vals in grid.items():  # every value's kind, before any task runs
            for i, v in enumerate(vals):
                st.check(k, v, f"grid.{k}[{i}]")
        for k, v in self.fixed.items():
            st.check(k, v, f"fixed.{k}")
        object.__setattr__(self, "grid", grid)
        object.__setattr__(self, "fixed", dict(self.fixed))
        as_int("trials", self.trials, 1)
        as_int("seed", self.seed, 0)
        if self.mode not in ("grid", "list"):
            raise ValidationError(f"mode={self.mode!r} must be 'grid' or 'list'")
        if self.mode == "list" and len({len(v) for v in grid.values()}) > 1:
            raise ValidationError(
                "mode='list' needs equal-length value lists, got "
                + ", ".join(f"{k}: {len(v)}" for k, v in grid.items())
            )
        c = self.chunk_trials
        c = (
            min(self.trials, _CHUNK.get(self.study, 100))
            if c is None
            else as_int("chunk_trials", c, 1)
        )
        object.__setattr__(self, "chunk_trials", min(c, self.trials))
        points = math.prod(self.shape)
        if points > MAX_POINTS:
            raise ValidationError(f"{points} grid points is over the limit of {MAX_POINTS}")
        if self.n_tasks > MAX_TASKS:
            raise ValidationError(
                f"{points} points x {math.ceil(self.trials / self.chunk_trials)} chunks = "
                f"{self.n_tasks} tasks is over the limit of {MAX_TASKS}: raise chunk_trials "
                f"(now {self.chunk_trials}) or lower trials (now {self.trials})"
            )

    @property
    def dims(self) -> tuple[str, ...]:
        """Dimension names of the result."""
        return tuple(self.grid) if self.mode == "grid" else ("point",)

    @property
    def shape(self) -> tuple[int, ...]:
        """Shape of the result's grid."""
        if self.mode == "grid":
            return tuple(len(v) for v in self.grid.values())
        return (len(next(iter(self.grid.values()))),)

    def points(self) -> list[dict]:
        """Parameters of every grid point (flat, C order), fixed ones and defaults included."""
        st = STUDIES[self.study]
        names = list(self.grid)
        if self.mode == "grid":
            combos = itertools.product(*self.grid.values())
        else:
            combos = zip(*self.grid.values(), strict=True)
        return [st.resolve({**self.fixed, **dict(zip(names, c, strict=True))}) for c in combos]

    @property
    def n_tasks(self) -> int:
        """Number of tasks (points x chunks), without listing them."""
        return math.prod(self.shape) * math.ceil(self.trials / self.chunk_trials)

    def tasks(self, points: list[dict] | None = None) -> list[Task]:
        """Every task, point-major (``points``: :meth:`points`, if already built)."""
        n_chunks = math.ceil(self.trials / self.chunk_trials)
        out = []
        for p, params in enumerate(self.points() if points is None else points):
            ident = task_identity(self.study, params, self.seed, self.chunk_trials)
            for c in range(n_chunks):
                n = min(self.chunk_trials, self.trials - c * self.chunk_trials)
                out.append(Task(p, c, n, ident))
        return out

    def to_dict(self) -> dict:
        """A JSON-able description (the store's fingerprint is its hash)."""
        return {
            "study": self.study,
            "grid": {k: list(v) for k, v in self.grid.items()},
            "trials": self.trials,
            "seed": self.seed,
            "fixed": self.fixed,
            "chunk_trials": self.chunk_trials,
            "mode": self.mode,
        }

    @property
    def fingerprint(self) -> str:
        """SHA-256 of the canonical description: equal specs give equal results.

        The grid enters as a set of points (each swept parameter's values sorted), so a
        spec whose grid keys or values were only reordered has the same fingerprint (and
        the same numbers at every point).
        """
        d = self.to_dict()
        d["grid"] = {k: sorted(map(repr, v)) for k, v in d["grid"].items()}
        if self.mode == "list":  # zipped: the points are tuples, keep them paired
            names = sorted(self.grid)
            d["grid"] = sorted(repr(t) for t in zip(*(self.grid[k] for k in names), strict=True))
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()


def run_task(study: str, params: dict, n: int, seed: int, spawn_key: tuple) -> np.ndarray:
    """Run one task; returns per-sample sufficient statistics, shape (samples, 4).

    Columns: trials, finite trials, sum and sum of squares of the finite values (samples in
    the study's ``samples`` order). Runs with one BLAS thread (parallelism is across tasks).
    """
    from threadpoolctl import threadpool_limits

    from .. import _accel

    st = STUDIES[study]
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=tuple(spawn_key)))
    with threadpool_limits(limits=1, user_api="blas"), warnings.catch_warnings():
        # said once by run_sweep's process, not by every worker
        warnings.simplefilter("ignore", _accel.KernelsNotBuiltWarning)
        out = st.trial(params, rng, n)
    stats = np.zeros((len(st.samples), 4))
    for i, s in enumerate(st.samples):
        v = np.asarray(out[s], float).reshape(-1)
        if v.size != n:
            raise ValidationError(
                f"study {study!r} returned {v.size} values of {s!r} for {n} trials"
            )
        ok = np.isfinite(v)
        stats[i] = (n, ok.sum(), v[ok].sum(), (v[ok] ** 2).sum())
    return stats


def dask_client(scheduler: str, workers: int | None, n_tasks: int):
    """A Dask client and its cluster (None for an existing scheduler's address).

    Without an address: an embedded LocalCluster of ``workers`` single-threaded processes
    (default the machine's cores, at most ``n_tasks``).
    """
    import os

    from distributed import Client, LocalCluster

    if scheduler.startswith(("tcp://", "tls://", "inproc://")):
        return Client(scheduler, timeout="20s"), None
    n = workers or os.cpu_count() or 1
    # The workers start with SIGINT ignored (a disposition a new process inherits): Ctrl-C
    # reaches every process of the terminal's group, and this process alone should stop
    # the sweep, shutting the workers down quietly instead of each printing a traceback.
    old = signal.getsignal(signal.SIGINT) if _main_thread() else None
    if old is not None:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    import dask

    # Dask starts workers with MALLOC_TRIM_THRESHOLD_=65536, which also turns off glibc's
    # adaptive mmap threshold: every array over 128 kB is then a fresh mmap whose pages are
    # faulted in anew, and a worker spends as much time in the kernel as in radarloc.
    # Thresholds of tens of megabytes keep such arrays on the heap.
    env = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}))
    env.update(MALLOC_TRIM_THRESHOLD_=str(128 << 20), MALLOC_MMAP_THRESHOLD_=str(32 << 20))
    try:
        with dask.config.set({"distributed.nanny.pre-spawn-environ": env}):
            cluster = LocalCluster(
                n_workers=max(1, min(n, n_tasks)),
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",  # a free port: a busy 8787 is no warning
                silence_logs=50,
            )
    finally:
        if old is not None:
            signal.signal(signal.SIGINT, old)
    return Client(cluster), cluster


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def run_sweep(
    spec: SweepSpec,
    *,
    store: object = None,
    scheduler: str = "auto",
    workers: int | None = None,
    retries: int = 2,
    progress: Callable | None = None,
):
    """Run a sweep and return its ``xarray.Dataset``.

    Parameters
    ----------
    spec : SweepSpec
    store : object, optional
        Where finished tasks go as they complete and come from on a re-run: an object with
        ``has(key)``, ``load(key)`` and ``save(key, stats)`` (e.g.
        :class:`radarloc.io.SweepStore`, a folder). None: memory only.
    scheduler : str
        ``'auto'`` (in-process for one task or ``workers=1``, else an embedded
        ``LocalCluster``), ``'inprocess'``, ``'local'``, or an existing Dask scheduler's
        address ``'tcp://host:port'``.
    workers : int, optional
        Worker processes of the embedded cluster (default: the machine's cores).
    retries : int
        Times a failing task is retried before it is reported.
    progress : callable, optional
        ``progress(done, total, elapsed_s)`` after every finished task.

    Returns
    -------
    xarray.Dataset
        One variable per metric (and theory value) over the swept dimensions; ``trials``:
        trials that completed at each point. ``attrs``: study, seed, fingerprint, the fixed
        parameters (``param_*``), ``failures`` (JSON list of the failed tasks' parameters and
        errors), ``tasks_computed`` and ``tasks_reused``.
    """
    if not isinstance(spec, SweepSpec):
        raise ValidationError(f"spec must be a SweepSpec, got {type(spec).__name__}")
    retries = as_int("retries", retries, 0)
    if workers is not None:
        workers = as_int("workers", workers, 1)
    if not isinstance(scheduler, str):
        raise ValidationError(f"scheduler={scheduler!r} must be a string")
    from .. import _accel

    _accel.available()  # the kernels' state said here, once (run_task keeps workers quiet)
    points = spec.points()
    tasks = spec.tasks(points)
    n_samples = len(STUDIES[spec.study].samples)
    results: dict[str, np.ndarray] = {}
    discarded: list[str] = []
    if store is not None:
        for t in tasks:
            stats, why = store.get(t, (n_samples, 4))
            if stats is not None:
                results[t.key] = stats
            elif why:
                discarded.append(why)
    reused = len(results)
    todo = [t for t in tasks if t.key not in results]
    failures: list[dict] = []
    t0 = time.perf_counter()
    done = [reused]

    def finished(t: Task, stats: np.ndarray) -> None:
        results[t.key] = stats
        if store is not None:
            store.save(t, stats)
        done[0] += 1
        if progress is not None:
            progress(done[0], len(tasks), time.perf_counter() - t0)

    def failed(t: Task, exc: BaseException) -> None:
        failures.append(
            {
                "point": t.point,
                "chunk": t.chunk,
                "params": {k: _jsonable(v) for k, v in points[t.point].items()},
                "error": f"{type(exc).__name__}: {exc}",
            }
        )

    args = lambda t: (spec.study, points[t.point], t.n, spec.seed, t.spawn_key)  # noqa: E731
    inprocess = scheduler == "inprocess" or (
        scheduler == "auto" and (len(todo) <= 1 or workers == 1)
    )
    if scheduler not in ("auto", "inprocess", "local") and "://" not in scheduler:
        raise ValidationError(
            f"scheduler={scheduler!r}: expected 'auto', 'inprocess', 'local' or an address "
            "like 'tcp://127.0.0.1:8786'"
        )
    if todo and inprocess:
        for t in todo:
            for attempt in range(retries + 1):
                try:
                    stats = run_task(*args(t))
                except Exception as exc:  # a study's failure is reported, not fatal
                    if attempt == retries:
                        failed(t, exc)
                else:
                    finished(t, stats)
                    break
    elif todo:
        from distributed import as_completed

        client, cluster = dask_client(scheduler, workers, len(todo))
        try:
            tag = spec.fingerprint[:10]
            futs = {
                client.submit(
                    run_task, *args(t), key=f"radarloc-{tag}-{t.key}", retries=retries, pure=False
                ): t
                for t in todo
            }
            for fut in as_completed(futs):
                t = futs[fut]
                if fut.status == "error":
                    failed(t, fut.exception())
                else:
                    finished(t, fut.result())
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    ds = _dataset(
        spec, points, tasks, results, failures, computed=len(todo) - len(failures), reused=reused
    )
    ds.attrs["tasks_discarded"] = json.dumps(discarded)
    return ds


def _jsonable(v):
    if isinstance(v, np.generic):
        return v.item()
    return v


#: UDUNITS of a parameter by the suffix of its name.
_SUFFIX_UNITS = {"_m": "m", "_hz": "Hz", "_s": "s", "_db": "dB", "_deg": "degree",
                 "_m2": "m2", "_m_s": "m s-1"}


def param_units(name: str) -> str | None:
    """The units a parameter's name says (``spacing_m`` -> ``'m'``), None for a unitless one."""
    for suffix in sorted(_SUFFIX_UNITS, key=len, reverse=True):
        if name.endswith(suffix):
            return _SUFFIX_UNITS[suffix]
    return None


def _dataset(spec, points, tasks, results, failures, *, computed, reused):
    import xarray as xr

    st = STUDIES[spec.study]
    n_s = len(st.samples)
    acc = np.zeros((len(points), n_s, 4))
    for t in tasks:  # chunk order: the same floating-point sums for any completion order
        if t.key in results:
            acc[t.point] += results[t.key]
    shape = spec.shape
    data = {}
    with np.errstate(invalid="ignore", divide="ignore"):
        for name, (kind, sample) in st.metrics.items():
            i = st.samples.index(sample)
            total, fin, s1, s2 = acc[:, i].T
            if kind == "mean":
                v = s1 / fin
            elif kind == "rms":
                v = np.sqrt(s2 / fin)
            elif kind == "failed":
                v = 1.0 - fin / total
            else:  # pragma: no cover - a study definition error
                raise ValidationError(f"metric kind {kind!r} of {name!r}")
            data[name] = v
        data["trials"] = acc[:, 0, 0]
    if st.theory is not None:
        th = [st.theory(p) for p in points]
        for k in th[0]:
            data[k] = np.array([d[k] for d in th], float)
    coords = (
        {k: list(v) for k, v in spec.grid.items()}
        if spec.mode == "grid"
        else {"point": np.arange(shape[0]), **{k: ("point", list(v)) for k, v in spec.grid.items()}}
    )
    ds = xr.Dataset(
        {k: (spec.dims, np.asarray(v, float).reshape(shape)) for k, v in data.items()},
        coords=coords,
    )
    units = {"trials": ("1", "trials at the point"), **st.units}
    for k in ds.data_vars:
        unit, name = units.get(k, (None, k.replace("_", " ")))
        ds[k].attrs.update({"long_name": name} | ({"units": unit} if unit else {}))
    for k in spec.grid:
        unit, stem = param_units(k), k
        for suffix in sorted(_SUFFIX_UNITS, key=len, reverse=True):
            if unit and k.endswith(suffix):
                stem = k[: -len(suffix)]
                break
        named = {"long_name": stem.replace("_", " ")}
        ds[k].attrs.update(named | ({"units": unit} if unit else {}))
    from .. import __version__

    ds.attrs.update(
        {
            "study": spec.study,
            "trials_per_point": spec.trials,
            "chunk_trials": spec.chunk_trials,
            "seed": spec.seed,
            "fingerprint": spec.fingerprint,
            "radarloc": __version__,
            "failures": json.dumps(failures),
            "tasks_computed": computed,
            "tasks_reused": reused,
            **{f"param_{k}": ("none" if v is None else v) for k, v in spec.fixed.items()},
        }
    )
    return ds
