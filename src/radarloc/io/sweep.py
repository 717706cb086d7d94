"""Sweep files: the TOML spec, the folder of finished tasks (resume), NetCDF / CSV results.

Spec (schema 1)::

    schema = 1
    study = "trilateration"        # radarloc.sweep.STUDIES
    trials = 20000                 # per grid point
    seed = 7
    chunk_trials = 5000            # optional: trials per task
    mode = "grid"                  # or "list" (zip equal-length lists along 'point')

    [fixed]                        # other study parameters (units in their names)
    bandwidth_hz = 4e9

    [grid]                         # swept parameters: a list, or {start, stop, num}
    method = ["two_circles", "circle_hyperbola"]
    spacing_m = { start = 0.02, stop = 0.5, num = 25 }
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import socket
import time
import uuid
from pathlib import Path

import numpy as np

from ..errors import ValidationError
from ..sweep import MAX_POINTS
from ._atomic import atomic_write, atomic_write_bytes
from .scenario import ScenarioError, _check_keys, _num, read_toml

__all__ = ["SWEEP_SCHEMA", "load_sweep_spec", "parse_sweep_spec", "SweepStore", "save_sweep"]

SWEEP_SCHEMA = 1


def _values(where: str, v: object) -> list:
    if isinstance(v, dict):
        _check_keys(where, v, {"start", "stop", "num"}, set())
        num = _num(f"{where}.num", v["num"], positive=True, integer=True)
        if num > MAX_POINTS:  # before linspace allocates them
            raise ScenarioError(f"{where}.num = {num} is over the limit of {MAX_POINTS} points")
        return np.linspace(
            _num(f"{where}.start", v["start"]), _num(f"{where}.stop", v["stop"]), int(num)
        ).tolist()
    if isinstance(v, list):
        if not v:
            raise ScenarioError(f"{where} = [] has no values")
        if len(v) > MAX_POINTS:
            raise ScenarioError(f"{where} has {len(v)} values, over the limit of {MAX_POINTS}")
        for i, x in enumerate(v):
            if isinstance(x, (list, dict)):
                raise ScenarioError(f"{where}[{i}] = {x!r} must be a number or a string")
            if isinstance(x, float) and not np.isfinite(x):
                raise ScenarioError(f"{where}[{i}] = {x!r} must be finite")
        return list(v)
    raise ScenarioError(f"{where} = {v!r} must be a list of values or {{start, stop, num}}")


def parse_sweep_spec(doc: dict, *, source: str = "<sweep>"):
    """Validate a parsed sweep document and return a `SweepSpec`."""
    from ..sweep import SweepSpec

    if not isinstance(doc, dict):
        raise ScenarioError(f"{source} must be a table, got {type(doc).__name__}")
    try:
        _check_keys(
            source,
            doc,
            {"schema", "study", "trials", "grid"},
            {"seed", "chunk_trials", "mode", "fixed"},
        )
        if doc["schema"] != SWEEP_SCHEMA:
            raise ScenarioError(f"{source}: schema = {doc['schema']!r}; this radarloc reads 1")
        grid = doc["grid"]
        if not isinstance(grid, dict) or not grid:
            raise ScenarioError(f"{source}: [grid] must name at least one swept parameter")
        fixed = doc.get("fixed", {})
        if not isinstance(fixed, dict):
            raise ScenarioError(f"{source}: [fixed] must be a table")
        return SweepSpec(
            study=doc["study"] if isinstance(doc["study"], str) else repr(doc["study"]),
            grid={k: _values(f"grid.{k}", v) for k, v in grid.items()},
            trials=int(_num("trials", doc["trials"], positive=True, integer=True)),
            seed=int(_num("seed", doc.get("seed", 0), integer=True)),
            fixed=fixed,
            chunk_trials=(
                None if "chunk_trials" not in doc
                else int(_num("chunk_trials", doc["chunk_trials"], positive=True, integer=True))
            ),
            mode=doc.get("mode", "grid"),
        )
    except ScenarioError as exc:
        msg = str(exc)
        raise ScenarioError(msg if msg.startswith(source) else f"{source}: {msg}") from None
    except ValidationError as exc:
        raise ScenarioError(f"{source}: {exc}") from None


def load_sweep_spec(path: str | os.PathLike):
    """Read and validate a sweep TOML file (`ScenarioError` names the file and key)."""
    p = Path(path)
    return parse_sweep_spec(read_toml(p, "sweep"), source=str(p))


class SweepStore:
    """A folder of finished tasks: ``spec.json`` and one ``.npz`` per task, written atomically.

    Re-running a sweep with the same folder computes only the tasks not in it; a folder of
    another spec is refused (its fingerprint differs). Each task file holds the task's
    statistics and what they claim to be (the task's key, its trials, the array's shape and
    SHA-256); a file that is not what its name says (truncated, another shape, another
    task's, all-NaN, not a file at all) is set aside and the task computed again
    (:meth:`get` says why). One run uses a folder at a time: opening it takes a lock (and
    says who holds it when another run does) and removes the temporary files a killed run
    left mid-write. Use it as a context manager, or :meth:`close` it.
    """

    def __init__(self, path: str | os.PathLike, spec) -> None:
        self.path = Path(path)
        self.tasks = self.path / "tasks"
        self._lock = None
        for parent in (self.path, *self.path.parents):
            if parent.exists() and not parent.is_dir():
                raise ValidationError(f"--out {self.path}: {parent} is a file; expected a folder")
        try:
            self.tasks.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            msg = f"--out {self.path}: cannot write there ({exc.strerror})"
            raise ValidationError(msg) from None
        self._take_lock()
        try:
            self._check_spec(spec)
            for stale in self.tasks.glob(".*.tmp"):  # atomic_write_bytes' temporaries
                stale.unlink(missing_ok=True)
        except BaseException:
            self.close()
            raise

    def _take_lock(self) -> None:
        try:
            import fcntl
        except ImportError:  # pragma: no cover - Windows: no lock
            return
        fh = open(self.path / ".lock", "a+")  # noqa: SIM115 (held until close)
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.seek(0)
            holder = fh.read().strip() or "another process"
            fh.close()
            raise ValidationError(
                f"{self.path} is in use by another radarloc sweep ({holder}); wait for it or "
                "choose another --out"
            ) from None
        fh.seek(0)
        fh.truncate()
        fh.write(f"pid {os.getpid()} on {socket.gethostname()} since {time.strftime('%H:%M:%S')}")
        fh.flush()
        self._lock = fh

    def _check_spec(self, spec) -> None:
        meta = self.path / "spec.json"
        if meta.exists():
            try:
                old = json.loads(meta.read_text())
            except (OSError, ValueError) as exc:
                raise ValidationError(f"{meta}: unreadable ({exc}); delete the folder") from None
            if not isinstance(old, dict) or old.get("fingerprint") != spec.fingerprint:
                got = str(old.get("fingerprint") if isinstance(old, dict) else old)[:12]
                raise ValidationError(
                    f"{self.path} holds tasks of another sweep (fingerprint {got}, this spec "
                    f"{spec.fingerprint[:12]}); use another --out folder or delete it"
                )
        else:
            atomic_write(
                meta,
                json.dumps({"fingerprint": spec.fingerprint, "spec": spec.to_dict()}, indent=1),
            )
        folders = [p.name for p in self.tasks.glob("*.npz") if p.is_dir()]
        if folders:
            raise ValidationError(
                f"{self.tasks}: {folders[0]} is a folder where a task file belongs; remove it"
            )

    def close(self) -> None:
        """Release the folder's lock."""
        if self._lock is not None:
            self._lock.close()  # closing drops the flock
            self._lock = None

    def __enter__(self) -> SweepStore:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _file(self, key: str) -> Path:
        return self.tasks / f"{key}.npz"

    def get(self, task, shape: tuple) -> tuple[np.ndarray | None, str]:
        """``(stats, '')`` of a stored task that is what it claims, else ``(None, why)``.

        ``why`` is empty when the task is simply not stored yet.
        """
        f = self._file(task.key)
        if not f.exists():
            return None, ""
        try:
            with np.load(f, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                stats = z["stats"]
        except Exception as exc:  # any unreadable file: computed again
            return None, f"{f.name}: unreadable ({type(exc).__name__}); computed again"
        n = task.n
        ok = (
            isinstance(meta, dict)
            and meta.get("key") == task.key
            and meta.get("n") == n
            and stats.dtype == np.float64
            and stats.shape == tuple(shape)
            and meta.get("sha256") == hashlib.sha256(stats.tobytes()).hexdigest()
            and np.isfinite(stats).all()
            and (stats[:, 0] == n).all()
            and ((0 <= stats[:, 1]) & (stats[:, 1] <= n)).all()
        )
        if not ok:
            return None, f"{f.name}: not the task its name says; computed again"
        return stats, ""

    def save(self, task, stats: np.ndarray) -> None:
        """Store a finished task (atomic) with its key, trials, shape and checksum."""
        a = np.ascontiguousarray(stats, np.float64)
        meta = {"key": task.key, "n": task.n, "shape": list(a.shape),
                "sha256": hashlib.sha256(a.tobytes()).hexdigest()}
        buf = io.BytesIO()
        np.savez(buf, stats=a, meta=np.array(json.dumps(meta)))
        atomic_write_bytes(self._file(task.key), buf.getvalue())

    def keys(self) -> list[str]:
        """Keys of the stored tasks (files present; :meth:`get` checks each)."""
        return sorted(p.stem for p in self.tasks.glob("*.npz") if p.is_file())


def save_sweep(ds, path: str | os.PathLike) -> Path:
    """Write a sweep's (or any) dataset: ``.nc`` (NetCDF-4 via h5netcdf), ``.zarr`` or ``.csv``.

    Written atomically (NetCDF and CSV via a temporary file and a rename).
    """
    p = Path(path)
    ext = p.suffix.lower()
    if ext == ".nc":
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.parent / f".{p.name}.{uuid.uuid4().hex}.tmp"  # unique: no run meets another's
        try:
            ds.to_netcdf(tmp, engine="h5netcdf")
            os.replace(tmp, p)
        finally:
            tmp.unlink(missing_ok=True)
        return p
    if ext == ".csv":
        return atomic_write(p, ds.to_dataframe().to_csv())
    if ext == ".zarr":
        try:
            ds.to_zarr(p, mode="w")
        except ImportError:
            raise ValidationError("Zarr output needs the zarr package: pip install zarr") from None
        return p
    raise ValidationError(f"{p}: unknown result format {ext!r}; expected .nc, .zarr or .csv")
