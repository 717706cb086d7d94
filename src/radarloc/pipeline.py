"""The main job: radar data of one frame in, a labelled object list out.

Stages are chosen by registry name: the spectral estimator (:data:`radarloc.spectral.
ESTIMATORS`), the association method (:data:`ASSOCIATION_METHODS`) and the height method
(``'exact'`` or ``'paper'``, :mod:`radarloc.multipath`).

- Stepped-frequency data of several channels (`SweepData`, as Rabe 2009): delays per channel ->
  path lengths -> association in the plane of the sensors -> positions, covariance, labels.
- FMCW data (`FMCWData`): each monostatic channel's beat samples -> multipath height finder
  -> range, height, uncertainty and traversability per object.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass

import numpy as np

from . import fmcw
from ._validation import check_positive, frozen, is_int
from .association import associate, triangle_search
from .constants import C
from .data import FMCWData, SweepData
from .errors import ValidationError
from .geometry import MeasurementModel
from .limits import check_range
from .multipath import height_finder, paper_height_finder
from .multipath.traversability import CONFIDENCE, check_limits, label_traversability
from .results import ObjectList
from .spectral import ESTIMATORS, sweep_delays

__all__ = ["PipelineConfig", "ObjectList", "Pipeline", "run_pipeline", "ASSOCIATION_METHODS"]


def _assoc_global(det, model, positions, cfg):
    return associate(det, model, sigma=cfg.sigma, gate=cfg.gate)


def _assoc_triangles(det, model, positions, cfg):
    if model.size != 3:
        raise ValidationError("association 'triangles' (Rabe 2009) needs exactly S11, S22 and S21")
    return triangle_search(det, positions[:2, :2])


#: Association methods by name: ``f(detections, model, sensor_positions, config)``.
ASSOCIATION_METHODS: dict[str, Callable] = {"global": _assoc_global, "triangles": _assoc_triangles}


#: Height methods for FMCW data: the exact model fit, or Laribi 2017 eq 6.
HEIGHT_METHODS = ("exact", "paper", "none")
#: Largest fixed model order a pipeline asks of an estimator.
MAX_ORDER = 1000


def _check_order(order: object, estimator: str) -> None:
    from .spectral.order import order_names

    names = order_names(estimator)
    if isinstance(order, str):
        if order not in names:
            raise ValidationError(f"order={order!r} must be an integer or one of {names}")
        return
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)):
        raise ValidationError(f"order={order!r} must be an integer or one of {names}")
    if not 1 <= order <= MAX_ORDER:
        raise ValidationError(f"order={order!r} must lie in 1 to {MAX_ORDER} or be one of {names}")


@dataclass(frozen=True)
class PipelineConfig:
    """What the pipeline runs.

    Attributes
    ----------
    estimator : str
        Spectral estimator for delays (stepped-frequency data).
    order : int or str
        Model order for it (a number, or ``'mdl'`` / ``'aic'``).
    association : str
        ``'global'`` (radarloc) or ``'triangles'`` (Rabe 2009).
    sigma : float
        Path-length standard deviation of a detection, metres (association gate unit).
    gate : float
        Association gate in sigmas.
    height : str
        ``'exact'`` (model fit) or ``'paper'`` (Laribi 2017 eq 6) for FMCW data; ``'none'``
        finds no heights (a radar whose height above the ground is not known): every MIMO
        detection is an object with its range, direction and radial velocity, ``z`` from
        elevation where the array has it (from the radar's own ``z``), traversability
        unknown (:func:`radarloc.fmcw.direction_objects`).
    sensor_height : float, optional
        Height of an FMCW sensor above the ground, metres; default its z coordinate.
    ground_clearance, vehicle_height : float
        For the traversability labels, metres.
    colocated : float
        FMCW channels whose transmit and receive antennas are closer than this (metres) are
        treated as monostatic at their midpoint (a radar chip's separate tx/rx antennas, a
        few millimetres apart; the path error is ``d^2 / 8 R``). Channels of one radar
        (midpoints within it of each other) give one height list, from the first channel.
    frame_budget : float, optional
        Seconds an FMCW frame's height search may take (None: no limit). The search runs
        nearest echoes first; what the budget leaves unsearched keeps its first fit as
        ``'ambiguous'`` (height status ``unresolved``: no height vouched for,
        traversability unknown), movers without a height of their own, and the frame's
        ``details['out_of_budget']`` says so. The detections, ranges, directions and
        velocities are always complete; the frame may run past the budget by the search of
        one group of echoes.
    """

    estimator: str = "esprit"
    order: object = "mdl"
    association: str = "global"
    sigma: float = 0.01
    gate: float = 4.0
    height: str = "exact"
    sensor_height: float | None = None
    ground_clearance: float = 0.15
    vehicle_height: float = 2.0
    colocated: float = 0.05
    frame_budget: float | None = None

    def __post_init__(self) -> None:
        for name, table in (
            ("estimator", ESTIMATORS),
            ("association", ASSOCIATION_METHODS),
            ("height", HEIGHT_METHODS),
        ):
            v = getattr(self, name)
            if not isinstance(v, str) or v not in table:
                raise ValidationError(f"{name}={v!r} is not one of {sorted(table)}")
        _check_order(self.order, self.estimator)
        for name in ("sigma", "gate"):
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))
        c = check_range("colocated", self.colocated, "length")
        object.__setattr__(self, "colocated", c)
        check_limits(self.ground_clearance, self.vehicle_height)
        if self.sensor_height is not None:
            check_positive("sensor_height", self.sensor_height)
            check_range("sensor_height", self.sensor_height, "length")
        if self.frame_budget is not None:
            b = check_positive("frame_budget", self.frame_budget)
            if not b <= 3600.0:
                raise ValidationError(f"frame_budget={b!r} s; expected at most 3600 s (an hour)")
            object.__setattr__(self, "frame_budget", b)


def _plane_axis(positions: np.ndarray) -> int:
    """Return the coordinate the sensors' baseline runs along: 0 (x) or 2 (z, as in Shishanov 2019).

    The association then works in the plane of that axis and the range axis ``y``.
    """
    spread = np.ptp(positions, axis=0)
    if spread[0] > 0:
        return 0
    if spread[2] > 0:
        return 2
    raise ValidationError("the sensors must differ in x or in z to locate anything")


def _channel_model(positions: np.ndarray, pairs: np.ndarray, axis: int) -> MeasurementModel:
    rows = []
    plane = positions[:, [axis, 1]]
    for tx, rx in pairs:
        a, b = plane[tx], plane[rx]
        if tx == rx:
            rows.append(MeasurementModel.monostatic(a[None]))
        else:
            rows.append(MeasurementModel.bistatic(a[None], b[None]))
    model = rows[0]
    for r in rows[1:]:
        model = model + r
    return model


class Pipeline:
    """A configured pipeline; call :meth:`run` on each frame's data.

    Examples
    --------
    >>> import numpy as np
    >>> from radarloc.pipeline import Pipeline
    >>> from radarloc.simulation import Scene, Sensor, Scatterers, sweep_sparameters
    >>> from radarloc.waveform import SteppedFrequency
    >>> ants = [Sensor((-0.5, 0, 0)), Sensor((0.5, 0, 0))]
    >>> pts = Scatterers(np.array([[-2.0, 4.0, 0], [3.0, 6.0, 0]]), [1, 1], ("a", "b"))
    >>> data = sweep_sparameters(Scene(ants, pts), SteppedFrequency(1e9, 3e9, 401),
    ...                          snr_db=35, pairs=[(0, 0), (1, 1), (0, 1)], rng=0)
    >>> objs = Pipeline(order=2).run(data).reported()
    >>> np.round(objs.positions[:, :2], 2).tolist()
    [[-2.0, 4.0], [3.0, 6.0]]
    """

    def __init__(self, config: PipelineConfig | None = None, **options: object) -> None:
        if config is not None and options:
            raise ValidationError("give a PipelineConfig or keyword options, not both")
        self.config = config if config is not None else PipelineConfig(**options)
        # (key, axis, model, plane) of the last frame's sensors; (key, radars) of its FMCW
        self._geometry_cache: tuple | None = None
        self._radar_cache: tuple | None = None

    def run(self, data: SweepData | FMCWData, *, frame: int = 0) -> ObjectList:
        """Process one frame of ``data`` (the first by default).

        BLAS runs on one thread meanwhile (a frame is many small products, which more
        threads slow down on a busy machine): to use more cores, run frames side by side.

        Raises
        ------
        ValidationError
            Wrong data type, a frame index outside the data, or a channel whose samples in
            that frame are all the same value (a radar that did not transmit, or a file that
            holds no measurement).
        """
        if not isinstance(data, (SweepData, FMCWData)):
            raise ValidationError(
                f"data must be SweepData or FMCWData, got {type(data).__name__}"
            )
        x = data.s if isinstance(data, SweepData) else data.samples
        if not (is_int(frame) and 0 <= frame < x.shape[0]):
            raise ValidationError(f"frame={frame!r}; the data hold frames 0..{x.shape[0] - 1}")
        _check_signal(x[frame], data.pairs, _lost(data, frame))
        with _one_blas_thread():
            if isinstance(data, SweepData):
                return self._run_sweep(data, int(frame))
            return self._run_fmcw(data, int(frame))

    def run_frames(
        self, data: SweepData | FMCWData | Iterable[SweepData | FMCWData]
    ) -> Iterator[tuple[int, ObjectList]]:
        """Every frame, one after the other: ``(frame index, ObjectList)`` as each is done.

        ``data`` is one data object (each of its frames in turn) or an iterable of them, as
        :meth:`radarloc.io.DCA1000Capture.frames` yields a recording read lazily; frames are
        numbered across the iterable. Frames are independent: the result of each is what
        :meth:`run` gives on it alone.
        """
        items = [data] if isinstance(data, (SweepData, FMCWData)) else data
        k = 0
        for item in items:
            if not isinstance(item, (SweepData, FMCWData)):
                raise ValidationError(
                    f"run_frames takes SweepData, FMCWData or an iterable of them; got "
                    f"{type(item).__name__}"
                )
            x = item.s if isinstance(item, SweepData) else item.samples
            for f in range(x.shape[0]):
                yield k, self.run(item, frame=f)
                k += 1

    def _geometry(self, positions: np.ndarray, pairs: np.ndarray) -> tuple:
        """``(axis, model, plane)`` of a sensor layout; kept for the next frame of the same.

        The measurement model is frozen (read-only arrays), so a frame with the same sensor
        positions and channel pairs (every frame of a recording) reuses it: building it costs
        validation worth a tenth of the association.
        """
        key = (positions.shape, positions.tobytes(), pairs.shape, pairs.tobytes())
        if self._geometry_cache is None or self._geometry_cache[0] != key:
            axis = _plane_axis(positions)
            model = _channel_model(positions, pairs, axis)
            self._geometry_cache = (key, axis, model, frozen(positions[:, [axis, 1]]))
        return self._geometry_cache[1:]

    def _run_sweep(self, data: SweepData, frame: int) -> ObjectList:
        cfg = self.config
        # all channels in one call: the estimators batch over leading axes
        r = sweep_delays(data.s[frame], data.sweep, method=cfg.estimator, order=cfg.order)
        det = [np.sort(r.delays[p][r.valid[p]] * C) for p in range(data.pairs.shape[0])]
        axis, model, plane = self._geometry(data.positions, data.pairs)
        res = ASSOCIATION_METHODS[cfg.association](det, model, plane, cfg)
        k = len(res)
        pos = np.full((k, 3), np.nan)
        pos[:, axis], pos[:, 1] = res.positions[:, 0], res.positions[:, 1]
        cov = np.full((k, 3, 3), np.nan)
        ix = np.array([axis, 1])
        cov[:, ix[:, None], ix[None, :]] = res.covariance
        trav = np.full(k, "unknown", "<U11")
        if axis == 2 and k:  # a vertical stack (Shishanov 2019) measures height: label it too
            trav = self._labels(pos[:, 2], np.sqrt(np.abs(cov[:, 2, 2]))).label
        return ObjectList(
            positions=frozen(pos),
            covariance=frozen(cov),
            label=res.label,
            score=res.score,
            traversable=frozen(np.asarray(trav, "<U11")),
            source=frozen(np.full(k, f"association:{cfg.association}", "<U24")),
            details={"detections": det, "association": res},
        )

    def _directions_only(self, data: FMCWData, frame: int) -> ObjectList:
        """``height='none'``: each radar's MIMO detections as objects, no heights."""
        parts = []
        lost = _lost(data, frame)
        for p, _, _, sensor, h_s, members in self._radars(data.positions, data.pairs, lost):
            fr = fmcw.RadarFrame.of(data, frame, p, members, sensor, h_s, lost)
            if fr.det is None:
                raise _no_timing()
            parts.append(ObjectList(**fmcw.direction_objects(fr)))
        if not parts:  # no (quasi-)monostatic channel to find a radar by
            return ObjectList(np.zeros((0, 3)), np.zeros((0, 3, 3)), np.zeros(0, "<U9"),
                              np.zeros(0), np.zeros(0, "<U11"), np.zeros(0, "<U24"))
        return ObjectList.concat(*parts) if len(parts) > 1 else parts[0]

    def _labels(self, height: np.ndarray, height_std: np.ndarray):
        """:func:`~radarloc.multipath.traversability` with the config's limits (checked)."""
        cfg = self.config
        return label_traversability(
            height, height_std, float(cfg.ground_clearance), float(cfg.vehicle_height), CONFIDENCE
        )

    def _radars(self, positions: np.ndarray, pairs: np.ndarray, lost=None) -> list[tuple]:
        """``(channel, tx, rx, sensor, sensor_height, members)`` of the radars.

        One (quasi-)monostatic channel per radar gives its heights (see ``colocated``): of
        those that kept a chirp in this frame (``lost``: (P, chirps)), the first with its
        transmitter and receiver at one height (to 10 um), else the first. ``members`` are all
        that radar's channels (a MIMO radar's virtual array, for the azimuth). Kept for the
        next frame of the same layout, as :meth:`_geometry` keeps its model.
        """
        cfg = self.config
        key = (positions.shape, positions.tobytes(), pairs.shape, pairs.tobytes())
        if lost is not None:
            key = key + (lost.all(axis=1).tobytes(),)
        if self._radar_cache is None or self._radar_cache[0] != key:
            mids = (positions[pairs[:, 0]] + positions[pairs[:, 1]]) / 2
            mono = np.linalg.norm(positions[pairs[:, 0]] - positions[pairs[:, 1]], axis=-1)
            alive = np.ones(len(pairs), bool) if lost is None else ~lost.all(axis=1)
            chosen, radars = [], []
            # level channels first: the multipath model has transmitter and receiver at one
            # height (a vertical offset of half a wavelength turns the two mixed paths half
            # a cycle apart); otherwise the order of the data
            level = np.abs(positions[pairs[:, 0], 2] - positions[pairs[:, 1], 2])
            for p in np.lexsort((np.arange(len(pairs)), np.round(level, 5))):
                tx, rx = pairs[p]
                if mono[p] > cfg.colocated:
                    continue  # multipath heights need a (quasi-)monostatic channel
                if not alive[p]:
                    continue  # every chirp of this channel was lost in this frame
                sensor = mids[p]
                if any(np.linalg.norm(sensor - q) <= cfg.colocated for q in radars):
                    continue  # another channel of a radar already used
                radars.append(sensor)
                hs = cfg.sensor_height if cfg.sensor_height is not None else sensor[2]
                near = np.linalg.norm(mids - sensor, axis=-1) <= cfg.colocated
                members = np.nonzero(near & (mono <= cfg.colocated) & alive)[0]
                chosen.append((p, int(tx), int(rx), sensor, float(hs), members))
            self._radar_cache = (key, chosen)
        return self._radar_cache[1]

    def _run_fmcw(self, data: FMCWData, frame: int) -> ObjectList:
        cfg = self.config
        if cfg.height == "none":
            return self._directions_only(data, frame)
        deadline = None if cfg.frame_budget is None else time.perf_counter() + cfg.frame_budget

        def finder(x, w, *, sensor_height):
            if cfg.height != "exact":
                return paper_height_finder(x, w, sensor_height=sensor_height)
            left = None if deadline is None else max(deadline - time.perf_counter(), 0.0)
            return height_finder(x, w, sensor_height=sensor_height, budget=left)

        lost = _lost(data, frame)
        results, parts, extras = {}, [], []
        for p, tx, rx, sensor, h_s, members in self._radars(data.positions, data.pairs, lost):
            fr = fmcw.RadarFrame.of(data, frame, p, members, sensor, h_s, lost)
            found, more, res = fmcw.radar_objects(fr, finder, method=cfg.height,
                                                  labels=self._labels, deadline=deadline)
            results[(tx, rx)] = res
            parts.append(found)
            extras.append(more)
        found = self._height_objects(parts, results)
        found.details["out_of_budget"] = deadline is not None and time.perf_counter() > deadline
        extras = [e for e in extras if e is not None]
        if not extras:
            return found
        out = ObjectList.concat(found, *extras)
        return dataclasses.replace(out, details=found.details | {"mimo": extras})

    def _height_objects(self, parts: list, results: dict) -> ObjectList:
        """The radars' height-finder objects (:func:`~radarloc.fmcw.radar_objects`'s), labelled.

        An object the data cannot separate from its neighbours (unresolved) or a phantom of
        one channel's noise has no height to act on; phantoms are labelled ``'ghost'``.
        """
        k = sum(len(r) for r in results.values())

        def cat(key, dtype=float):
            return np.concatenate([q[key] for q in parts]) if parts else np.zeros(0, dtype)

        pos = np.full((k, 3), np.nan)  # a single radar does not measure cross-range
        hstd = cat("h_std")
        unresolved = cat("unresolved", bool)
        cov = np.full((k, 3, 3), np.nan)
        if k:
            pos[:, 0], pos[:, 1], pos[:, 2] = cat("x"), cat("y"), cat("h")
            cov[:, 0, 0] = cat("sx") ** 2
        cov[:, 2, 2] = hstd**2
        trav = self._labels(pos[:, 2], hstd) if k else None
        labels = trav.label.copy() if k else np.zeros(0, "<U11")
        # an object the data cannot separate from its neighbours has no height to act on:
        # whatever its sigma says, a car does not drive under it on that estimate
        labels[unresolved] = "unknown"
        # an object in one channel's noise only (the radar's other channels lack it)
        ghost = cat("phantom", bool)
        labels[ghost] = "unknown"
        kind = np.where(ghost, "ghost", np.where(unresolved, "ambiguous", "real"))
        v = np.concatenate([q["velocity"] for q in parts], axis=1) if parts else np.zeros((3, 0))
        return ObjectList(
            positions=frozen(pos),
            covariance=frozen(cov),
            label=frozen(kind.astype("<U9")),
            score=frozen(np.zeros(k)),
            traversable=frozen(labels),
            source=frozen(cat("source").astype("<U24") if k else np.zeros(0, "<U24")),
            details={"heights": results, "traversability": trav},
            velocity=v[0],
            velocity_std=v[1],
            snr_db=v[2],
            slant_range=np.concatenate([r.direct for r in results.values()]) if k else None,
        )


def _no_timing() -> ValidationError:
    return ValidationError(
        "height='none' lists the MIMO detections, which need the chirps' timing "
        "(FMCWData.chirp_interval) and two or more chirps a frame"
    )


_BLAS = []  # the threadpoolctl controller, made once the BLAS libraries are loaded


def _one_blas_thread():
    """A context running BLAS on one thread (a frame's work is many small products).

    Two BLAS threads on a busy two-core machine stall a frame's small FFT / GEMM chain by
    ten times; parallel work goes across frames instead (:mod:`radarloc.io.recording`).
    """
    if not _BLAS:
        from threadpoolctl import ThreadpoolController

        _BLAS.append(ThreadpoolController())
    return _BLAS[0].limit(limits=1, user_api="blas")


def _lost(data: SweepData | FMCWData, frame: int) -> np.ndarray | None:
    """The (P, chirps) lost-chirp mask of one frame, or None."""
    lost = getattr(data, "lost", None)
    return None if lost is None or not lost[frame].any() else lost[frame]


def _check_signal(frame: np.ndarray, pairs: np.ndarray, lost: np.ndarray | None = None) -> None:
    """Refuse channels (first axis of ``frame``) whose every sample has the same value.

    A channel whose chirps were all lost (``lost``, (P, chirps)) is left out, not refused.
    """
    flat = frame.reshape(frame.shape[0], -1)
    flat_ch = (flat == flat[:, :1]).all(axis=1)
    if lost is not None:
        flat_ch &= ~lost.all(axis=1)
    if flat_ch.any():
        p = int(np.argmax(flat_ch))
        raise ValidationError(
            f"the samples of channel {p} (tx {pairs[p, 0]}, rx {pairs[p, 1]}) are constant "
            f"({flat[p, 0]!r}): no signal to locate anything in"
        )


def run_pipeline(data: SweepData | FMCWData, **options: object) -> ObjectList:
    """``Pipeline(**options).run(data)``: the function beside the class."""
    return Pipeline(**options).run(data)
