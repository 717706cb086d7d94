"""Sweep files: the TOML spec, the folder of finished tasks (resume), NetCDF / CSV results.

Spec (schema 1)::

    schema = 1
    study = "trilateration"        # radarloc.analysis.sweep.STUDIES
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

import io
import json
import os
from pathlib import Path

import numpy as np

from ..errors import ValidationError
from .results import atomic_write, atomic_write_bytes
from .scenario import ScenarioError, _check_keys, _num, read_toml

__all__ = ["SWEEP_SCHEMA", "load_sweep_spec", "parse_sweep_spec", "SweepStore", "save_sweep"]

SWEEP_SCHEMA = 1


def _values(where: str, v: object) -> list:
    if isinstance(v, dict):
        _check_keys(where, v, {"start", "stop", "num"}, set())
        num = _num(f"{where}.num", v["num"], positive=True, integer=True)
        return np.linspace(
            _num(f"{where}.start", v["start"]), _num(f"{where}.stop", v["stop"]), int(num)
        ).tolist()
    if isinstance(v, list):
        if not v:
            raise ScenarioError(f"{where} = [] has no values")
        for i, x in enumerate(v):
            if isinstance(x, (list, dict)):
                raise ScenarioError(f"{where}[{i}] = {x!r} must be a number or a string")
            if isinstance(x, float) and not np.isfinite(x):
                raise ScenarioError(f"{where}[{i}] = {x!r} must be finite")
        return list(v)
    raise ScenarioError(f"{where} = {v!r} must be a list of values or {{start, stop, num}}")


def parse_sweep_spec(doc: dict, *, source: str = "<sweep>"):
    """Validate a parsed sweep document and return a `SweepSpec`."""
    from ..analysis.sweep import SweepSpec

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
            chunk_trials=doc.get("chunk_trials"),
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
    """A folder of finished tasks: ``spec.json`` and one ``.npy`` per task, written atomically.

    Re-running a sweep with the same folder computes only the tasks not in it; a folder of
    another spec is refused (its fingerprint differs). A folder serves one run at a time:
    opening it removes the temporary files a killed run left mid-write (SIGKILL gives no
    chance to clean up; the task is then simply computed again).
    """

    def __init__(self, path: str | os.PathLike, spec) -> None:
        self.path = Path(path)
        self.tasks = self.path / "tasks"
        meta = self.path / "spec.json"
        if meta.exists():
            try:
                old = json.loads(meta.read_text())
            except (OSError, ValueError) as exc:
                raise ValidationError(f"{meta}: unreadable ({exc}); delete the folder") from None
            if old.get("fingerprint") != spec.fingerprint:
                raise ValidationError(
                    f"{self.path} holds tasks of another sweep (fingerprint "
                    f"{str(old.get('fingerprint'))[:12]}, this spec {spec.fingerprint[:12]}); "
                    "use another --out folder or delete it"
                )
        else:
            atomic_write(
                meta,
                json.dumps({"fingerprint": spec.fingerprint, "spec": spec.to_dict()}, indent=1),
            )
        self.tasks.mkdir(parents=True, exist_ok=True)
        for stale in self.tasks.glob(".*.npy.*.tmp"):  # atomic_write_bytes' temporaries
            stale.unlink(missing_ok=True)

    def _file(self, key: str) -> Path:
        return self.tasks / f"{key}.npy"

    def has(self, key: str) -> bool:
        """True if the task's result is stored."""
        return self._file(key).is_file()

    def load(self, key: str) -> np.ndarray:
        """The stored statistics of a task."""
        try:
            return np.load(self._file(key), allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise ValidationError(f"{self._file(key)}: unreadable task file ({exc})") from None

    def save(self, key: str, stats: np.ndarray) -> None:
        """Store a finished task (atomic)."""
        buf = io.BytesIO()
        np.save(buf, np.asarray(stats, float), allow_pickle=False)
        atomic_write_bytes(self._file(key), buf.getvalue())

    def keys(self) -> list[str]:
        """Keys of the stored tasks."""
        return sorted(p.stem for p in self.tasks.glob("*.npy"))


def save_sweep(ds, path: str | os.PathLike) -> Path:
    """Write a sweep's dataset: ``.nc`` (NetCDF-4 via h5netcdf), ``.zarr`` or ``.csv`` (flat).

    Written atomically (NetCDF and CSV via a temporary file and a rename).
    """
    p = Path(path)
    ext = p.suffix.lower()
    if ext == ".nc":
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.parent / f".{p.name}.tmp"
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
