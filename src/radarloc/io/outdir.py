"""Output folders whose files always belong together: checked first, a manifest written last.

A command that writes several files (``results.json``, ``objects.csv``, ``objects.png``)
cannot rename them into place together. :class:`OutputFolder` makes the folder tell the
truth instead:

- before any work it checks that the folder can be written (not a file, not below a file,
  not read-only, no folder where an output file belongs) and that it does not hold the
  output of a *different* run (another scenario or data file) unless ``force``;
- every file is written atomically (a temporary file renamed into place) and its SHA-256
  recorded; temporary files a killed run left behind are removed;
- ``manifest.json`` is written last: the run that made the folder, every file with its size
  and checksum. A file whose checksum is not the manifest's is from an interrupted later
  run (:func:`verify` names it).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import time
import uuid
from pathlib import Path

from .. import __version__
from ..errors import ValidationError
from ._atomic import atomic_write_bytes

__all__ = ["MANIFEST", "OutputFolder", "verify"]

#: Name of the manifest written last into every output folder.
MANIFEST = "manifest.json"
_TMP = re.compile(r"^\..+\.[0-9a-f]{32}\.tmp$")


class OutputFolder:
    """A folder a command writes its files to (see the module docstring).

    Parameters
    ----------
    path : path-like
        The folder (created with its parents if missing).
    run : dict
        What makes this run: the command and its inputs (JSON-serialisable). A folder whose
        manifest names another ``run`` is refused unless ``force``.
    files : sequence of str
        Names of the files the run will write (checked for being writable up front).
    force : bool
        Overwrite the output of a different run.

    Raises
    ------
    ValidationError
        The folder cannot be written, or holds another run's output (without ``force``).
    """

    def __init__(self, path: object, *, run: dict, files=(), force: bool = False):
        self.path = Path(os.fspath(path))
        self.run = dict(run)
        self.written: dict[str, dict] = {}
        self._fd: int | None = None
        self._earlier: dict[str, dict] = {}
        self._check(tuple(files), force)

    def __enter__(self) -> OutputFolder:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Release the folder (another run may write to it)."""
        if self._fd is not None:
            os.close(self._fd)  # closing drops the flock
            self._fd = None

    def _lock(self) -> None:
        """An exclusive ``flock`` on the folder itself: one run writes to it at a time."""
        try:
            import fcntl
        except ImportError:  # pragma: no cover - Windows
            return
        fd = os.open(self.path, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise ValidationError(
                f"--out {self.path}: another radarloc run is writing to it; wait for it to "
                "finish or choose another --out"
            ) from None
        self._fd = fd

    def _check(self, files: tuple, force: bool) -> None:
        p = self.path
        for parent in (p, *p.parents):
            if parent.exists() and not parent.is_dir():
                what = "is a file" if parent == p else f"lies below the file {parent}"
                raise ValidationError(f"--out {p}: {what}; expected a folder")
        try:
            p.mkdir(parents=True, exist_ok=True)
            probe = p / f".write-test.{uuid.uuid4().hex}.tmp"
            probe.write_bytes(b"")
            probe.unlink()
        except OSError as exc:
            raise ValidationError(f"--out {p}: cannot write there ({exc.strerror})") from None
        self._lock()
        for name in (*files, MANIFEST):
            if (p / name).is_dir():
                self.close()
                raise ValidationError(f"--out {p}: {name} is a folder; it must be a file")
        old = _read_manifest(p)
        if old is not None and old.get("run") == self.run and isinstance(old.get("files"), dict):
            self._earlier = old["files"]  # kept in the manifest where still intact
        if old is not None and old.get("run") != self.run and not force:
            self.close()
            raise ValidationError(
                f"--out {p} holds the output of another run ({_describe(old.get('run'))}); "
                f"this run ({_describe(self.run)}) would overwrite it: choose another --out "
                "or pass --force"
            )
        for q in p.iterdir():  # temporary files of an interrupted run
            if _TMP.match(q.name) and q.is_file():
                q.unlink(missing_ok=True)

    def write(self, name: str, data: bytes | str) -> Path:
        """Write one file atomically and record its checksum; returns its path."""
        raw = data.encode("utf-8") if isinstance(data, str) else bytes(data)
        target = self.path / name
        atomic_write_bytes(target, raw)
        self.written[name] = {"bytes": len(raw), "sha256": hashlib.sha256(raw).hexdigest()}
        return target

    def adopt(self, name: str) -> Path:
        """Record a file the command put in place itself (a journal renamed into place).

        The checksum is read back in pieces, so the file may be larger than memory.
        """
        target = self.path / name
        digest, size = hashlib.sha256(), 0
        with open(target, "rb") as fh:
            for block in iter(lambda: fh.read(2**20), b""):
                digest.update(block)
                size += len(block)
        self.written[name] = {"bytes": size, "sha256": digest.hexdigest()}
        return target

    def commit(self) -> Path:
        """Write the manifest (last): this run and every file it wrote.

        Files an earlier run of the same kind wrote and this one did not (another
        reproduction in the same folder) stay listed while their checksums still match.
        """
        files = {}
        for name, meta in self._earlier.items():
            if name in self.written or not isinstance(meta, dict):
                continue
            try:
                raw = (self.path / name).read_bytes()
            except OSError:
                continue
            if hashlib.sha256(raw).hexdigest() == meta.get("sha256"):
                files[name] = meta
        files.update(self.written)
        doc = {
            "radarloc": __version__,
            "run": self.run,
            "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "files": dict(sorted(files.items())),
        }
        target = self.path / MANIFEST
        atomic_write_bytes(target, (json.dumps(doc, indent=1, sort_keys=True) + "\n").encode())
        return target


def _describe(run: object) -> str:
    if not isinstance(run, dict):
        return "unknown"
    return " ".join(f"{k}={v}" for k, v in run.items())


def _read_manifest(folder: Path) -> dict | None:
    try:
        doc = json.loads((folder / MANIFEST).read_text())
    except FileNotFoundError:
        return None
    except (OSError, ValueError, UnicodeDecodeError):
        return {"run": "unreadable manifest"}
    return doc if isinstance(doc, dict) else {"run": "unreadable manifest"}


def verify(folder: object) -> list[str]:
    """Problems of an output folder: files missing or not the manifest's (empty: consistent).

    Raises ``ValidationError`` where the folder has no readable manifest.
    """
    p = Path(os.fspath(folder))
    doc = _read_manifest(p)
    if doc is None or not isinstance(doc.get("files"), dict):
        raise ValidationError(f"{p}: no readable {MANIFEST}")
    bad = []
    for name, meta in doc["files"].items():
        try:
            raw = (p / name).read_bytes()
        except OSError:
            bad.append(f"{name}: missing")
            continue
        if hashlib.sha256(raw).hexdigest() != meta.get("sha256"):
            bad.append(f"{name}: not the file the manifest's run wrote")
    return bad
