"""Every frame of a recording through the pipeline, into a journal that survives interruption.

:func:`process_capture` reads a DCA1000 capture frame by frame (by file offset: memory stays
flat however long the capture), runs :class:`radarloc.pipeline.Pipeline` on each frame, in
this process or on Dask workers (an embedded ``LocalCluster`` or a scheduler's address: the
frames are independent, so the results are the same), and appends one JSON line per frame
to a journal in frame order. A run that stops (Ctrl-C, a crash, a full disk) leaves the
journal's complete lines; the same run started again continues after the last of them.
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
import time
from collections.abc import Callable
from pathlib import Path

from .. import __version__
from ..errors import ValidationError
from ..pipeline import Pipeline, PipelineConfig
from ._read import read_small
from .dca1000 import open_dca1000
from .results import _objects

__all__ = [
    "FrameJournal", "process_capture", "process_captures", "frame_record", "CHUNK_FRAMES",
    "objects_dataset", "OBJECT_FIELDS",
]

#: Frames one task processes (one Dask task): long enough to dwarf a task's overhead,
#: short enough to spread a capture over the workers and to report progress often.
CHUNK_FRAMES = 32
#: Captures a process keeps open for its next task (a packet capture's index is read once).
_OPEN: dict = {}


def frame_record(
    frame: int, time_s: float, objs, lost_chirps: int, subframe: int | None = None
) -> dict:
    """One journal line: frame index, time, chirps lost, the objects (as in results.json).

    ``subframe``: the sub-frame of an advanced frame the objects are from (None: frame mode).
    """
    rec = {"frame": int(frame), "time_s": round(float(time_s), 9), "lost_chirps": int(lost_chirps)}
    if subframe is not None:
        rec["subframe"] = int(subframe)
    rec["objects"] = _objects(objs)
    return rec


def process_frames(
    path: str, options: dict, config: PipelineConfig, start: int, stop: int, kernels: bool
) -> list[dict]:
    """Frames ``start .. stop - 1`` of a capture -> journal records (runs on a worker).

    ``kernels`` is whether the caller's process uses the compiled kernels: a worker does the
    same, with one BLAS thread as the command line has, so that its numbers are the
    caller's to the last bit.
    """
    import warnings

    from threadpoolctl import threadpool_limits

    from .. import _accel
    from ..errors import RadarlocWarning

    was = _accel.enabled
    _accel.enabled = kernels
    with warnings.catch_warnings(), threadpool_limits(limits=1, user_api="blas"):
        # the capture's warnings were said when it was opened
        warnings.simplefilter("ignore", RadarlocWarning)
        warnings.simplefilter("ignore", _accel.KernelsNotBuiltWarning)
        cap = _open(path, options)
        pipe = Pipeline(config)
        period = cap.config.frame_period if cap.config is not None else 0.0
        begin = cap.config.subframe_start if cap.config is not None else 0.0
        sub = cap.config.subframe if cap.config is not None else None
        out = []
        for k in range(start, stop):
            d = cap.read(k, k + 1)
            objs = pipe.run(d)
            lost = 0 if d.lost is None else int(d.lost.sum())
            out.append(frame_record(k, (cap.first_frame + k) * period + begin, objs, lost, sub))
    _accel.enabled = was
    return out


def _open(path: str, options: dict):
    """open_dca1000, kept for the next chunk of the same capture in this process."""
    import pickle

    st = os.stat(path)
    key = (os.path.realpath(path), st.st_size, st.st_mtime_ns, pickle.dumps(options))
    if key not in _OPEN:
        if len(_OPEN) >= 4:
            _OPEN.pop(next(iter(_OPEN)))
        _OPEN[key] = open_dca1000(path, **options)
    return _OPEN[key]


class FrameJournal:
    """``objects.jsonl`` being written: complete lines in frame order, resumable.

    The lines go to ``<name>.partial`` beside a ``<name>.resume.json`` that names the run
    (its ``identity``); :meth:`finish` renames the partial file to ``name``. Opened again
    with the same identity, the journal keeps its complete, consecutive lines and the run
    continues after them; with another identity it starts afresh.
    """

    def __init__(self, folder: Path, identity: dict, *, name: str = "objects.jsonl",
                 first: int = 0) -> None:
        self.path = Path(folder) / name
        self.partial = self.path.with_name(name + ".partial")
        self.sidecar = self.path.with_name(name + ".resume.json")
        self.identity = identity
        self.first = first
        self.next = first
        keep = 0
        try:
            same = json.loads(self.sidecar.read_text()) == identity
        except (OSError, ValueError):
            same = False
        if same and self.partial.is_file():
            with open(self.partial, "rb") as fh:
                for line in fh:
                    if not line.endswith(b"\n"):
                        break
                    try:
                        rec = json.loads(line)
                    except ValueError:
                        break
                    if not isinstance(rec, dict) or rec.get("frame") != self.next:
                        break
                    keep += len(line)
                    self.next += 1
        self.resumed = self.next - first
        if not same:
            self.sidecar.write_text(json.dumps(identity, indent=1) + "\n")
        self._fh = open(self.partial, "r+b" if same and self.partial.is_file() else "wb")
        self._fh.truncate(keep)
        self._fh.seek(keep)
        self._synced = time.monotonic()

    def append(self, record: dict) -> None:
        """Write the next frame's record (frames must come in order)."""
        if record["frame"] != self.next:
            raise ValidationError(f"journal: frame {record['frame']} written, {self.next} due")
        self._fh.write((json.dumps(record, separators=(",", ":")) + "\n").encode())
        self.next += 1
        if time.monotonic() - self._synced > 2.0:  # a crash loses at most two seconds
            self.flush()

    def flush(self) -> None:
        """Push the lines written to the disk."""
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self._synced = time.monotonic()

    def close(self) -> None:
        """Flush and close the partial file (idempotent)."""
        if not self._fh.closed:
            self.flush()
            self._fh.close()

    def records(self):
        """The records written so far, one at a time (read back from the file)."""
        self.flush()
        with open(self.partial, "rb") as fh:
            for line in fh:
                yield json.loads(line)

    def finish(self) -> Path:
        """Close and rename the journal into place; returns its path."""
        self.close()
        os.replace(self.partial, self.path)
        self.sidecar.unlink(missing_ok=True)
        return self.path


#: The object columns of a journal, with their units and long names (CF attributes).
OBJECT_FIELDS = {
    "frame": ("1", "frame index from the start of the capture"),
    "time_s": ("s", "frame start time from the start of the capture"),
    "x_m": ("m", "cross-range"),
    "y_m": ("m", "range"),
    "z_m": ("m", "height above the ground"),
    "sigma_z_m": ("m", "standard deviation of the height"),
    "label": ("", "real, ghost or ambiguous"),
    "score": ("1", "association score"),
    "traversable": ("", "drive_over, drive_under, obstacle or unknown"),
    "source": ("", "stage that produced the object"),
    "sigma_x_m": ("m", "standard deviation of the cross-range"),
    "velocity_m_s": ("m s-1", "radial velocity, positive receding"),
    "sigma_velocity_m_s": ("m s-1", "standard deviation of the radial velocity"),
    "range_m": ("m", "slant range from the radar along the echo's path"),
    "snr_db": ("dB", "SNR of the echo after integration"),
}


def objects_dataset(records):
    """The objects of journal records as an ``xarray.Dataset`` over dimension ``object``.

    Each variable of :data:`OBJECT_FIELDS` carries CF ``units`` and ``long_name``; missing
    values are NaN. Needs xarray (the ``sweep`` extra).
    """
    import numpy as np
    import xarray as xr

    cols: dict[str, list] = {k: [] for k in OBJECT_FIELDS}
    for rec in records:
        for o in rec["objects"]:
            cz, cx = o["covariance_m2"][2][2], o["covariance_m2"][0][0]
            row = dict(o, frame=rec["frame"], time_s=rec["time_s"],
                       sigma_z_m=None if cz is None else max(cz, 0.0) ** 0.5,
                       sigma_x_m=None if cx is None else max(cx, 0.0) ** 0.5)
            for k in cols:
                cols[k].append(row.get(k))
    data = {}
    for k, (unit, name) in OBJECT_FIELDS.items():
        if k in ("label", "traversable", "source"):
            v = np.asarray(cols[k], dtype=str)
        elif k == "frame":
            v = np.asarray(cols[k], dtype=np.int64)
        else:
            v = np.asarray([np.nan if c is None else c for c in cols[k]], dtype=float)
        attrs = {"long_name": name} | ({"units": unit} if unit else {})
        data[k] = xr.Variable(("object",), v, attrs=attrs)
    return xr.Dataset(data, attrs={"radarloc": __version__, "Conventions": "CF-1.8"})


def file_identity(path: str | os.PathLike) -> dict:
    """A file's resolved path, size, modification time and (for small files) SHA-256."""
    p = Path(path).resolve()
    st = p.stat()
    ident = {"path": str(p), "bytes": st.st_size, "mtime_ns": st.st_mtime_ns}
    if stat.S_ISREG(st.st_mode) and st.st_size <= 2**20:
        ident["sha256"] = hashlib.sha256(read_small(p, "input", limit=2**20)).hexdigest()
    return ident


def process_capture(
    path: str | os.PathLike,
    *,
    journal: FrameJournal,
    options: dict,
    config: PipelineConfig | None = None,
    stop: int | None = None,
    scheduler: str = "inprocess",
    workers: int | None = None,
    progress: Callable[[int, int, float], None] | None = None,
) -> dict:
    """Process frames ``journal.next .. stop - 1`` of a capture into ``journal``.

    Parameters
    ----------
    path : path-like
        The capture (:func:`radarloc.io.open_dca1000` with ``options``).
    journal : FrameJournal
        Where the records go; frames it already holds are not processed again.
    options : dict
        Keyword arguments of :func:`~radarloc.io.open_dca1000` (``config`` as a path or a
        :class:`~radarloc.io.TIConfig`: both travel to workers).
    config : PipelineConfig, optional
    stop : int, optional
        One past the last frame (default: the capture's end).
    scheduler : str
        ``'inprocess'``, ``'local'`` (an embedded Dask ``LocalCluster`` of ``workers``
        processes) or a Dask scheduler's address ``'tcp://host:port'``.
    workers : int, optional
    progress : callable, optional
        ``progress(done, total, elapsed_s)`` after each chunk of frames.

    Returns
    -------
    dict
        ``frames`` processed now, ``resumed`` (frames the journal held), ``seconds``,
        ``capture`` (its repr) and ``report`` (what the reader found).
    """
    return process_captures(
        [(path, journal, stop)], options=options, config=config, scheduler=scheduler,
        workers=workers, progress=progress,
    )[0]


def process_captures(
    jobs: list[tuple],
    *,
    options: dict,
    config: PipelineConfig | None = None,
    scheduler: str = "inprocess",
    workers: int | None = None,
    progress: Callable[[int, int, float], None] | None = None,
) -> list[dict]:
    """:func:`process_capture` for several captures ``(path, journal, stop)`` at once.

    A job may carry a fourth item, options of its own over ``options`` (a sub-frame of an
    advanced frame: ``{"subframe": k}``). On Dask every capture's chunks share the cluster
    (a folder of captures keeps all workers busy); each journal still receives its frames
    in order. Returns one dict per capture.
    """
    from .. import _accel

    config = PipelineConfig() if config is None else config
    kernels = _accel.available()
    jobs = [(*job[:3], {**options, **(job[3] if len(job) > 3 else {})}) for job in jobs]
    caps, chunks = [], []
    for j, (path, journal, stop, opts) in enumerate(jobs):
        cap = open_dca1000(path, **opts)
        stop = len(cap) if stop is None else min(stop, len(cap))
        last = min(journal.next, len(cap) - 1)
        cap.read(last, last + 1)  # the capture's warnings, said here
        caps.append(cap)
        starts = range(journal.next, stop, CHUNK_FRAMES)
        chunks += [(j, a, min(a + CHUNK_FRAMES, stop)) for a in starts]
    total = sum(b - a for _, a, b in chunks)
    t0 = time.perf_counter()
    done = [0] * len(jobs)

    def emit(j: int, records: list) -> None:
        for r in records:
            jobs[j][1].append(r)
        done[j] += len(records)
        if progress is not None:
            progress(sum(done), total, time.perf_counter() - t0)

    if scheduler == "inprocess" or len(chunks) <= 1:
        for j, a, b in chunks:
            emit(j, process_frames(str(jobs[j][0]), jobs[j][3], config, a, b, kernels))
    else:
        from distributed import as_completed

        from ..sweep import dask_client

        client, cluster = dask_client(scheduler, workers, len(chunks))
        try:
            futs = {
                client.submit(process_frames, str(jobs[j][0]), jobs[j][3], config, a, b, kernels,
                              pure=False): (j, a)
                for j, a, b in chunks
            }
            waiting: dict[tuple, list] = {}
            for fut in as_completed(futs):
                waiting[futs[fut]] = fut.result()
                for j, (_, journal, _, _) in enumerate(jobs):  # in frame order, as they finish
                    while (j, journal.next) in waiting:
                        emit(j, waiting.pop((j, journal.next)))
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    out = []
    seconds = time.perf_counter() - t0
    for j, (_, journal, _, _) in enumerate(jobs):
        journal.flush()
        out.append({
            "frames": done[j],
            "resumed": journal.resumed,
            "seconds": seconds,
            "capture": repr(caps[j]),
            "report": list(caps[j].report),
            "radarloc": __version__,
        })
    return out
