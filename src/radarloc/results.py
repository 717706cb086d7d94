"""Frozen result objects returned by the numerical core.

Every array on a result is a read-only copy, so a result can be shared and cached safely.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from ._validation import frozen
from .errors import ValidationError

__all__ = [
    "IntersectStatus",
    "IntersectionResult",
    "TrilaterationResult",
    "MultilaterationResult",
    "SpectralResult",
    "HeightStatus",
    "HeightResult",
    "ObjectList",
]


class IntersectStatus(enum.IntEnum):
    """Per-element outcome of :func:`radarloc.geometry.intersect`."""

    #: At least one intersection point; all of them transversal.
    OK = 0
    #: The conics touch: a double point was merged into one candidate.
    TANGENT = 1
    #: The two conics have no common real point (apart, nested, or near-miss).
    NO_INTERSECTION = 2
    #: The two conics are the same curve (or share a component): infinitely many points.
    COINCIDENT = 3
    #: One conic is the empty set (ellipse sum below the focal distance, hyperbola
    #: difference above it).
    EMPTY_CONIC = 4


class _PointsFigure:
    """``.plot()`` of a result that holds points (the geometry's results)."""

    def plot(self, sensors=None, *, ax=None, **options):
        """:func:`radarloc.plotting.plot_points` of these points (matplotlib needed)."""
        from .plotting import plot_points

        return plot_points(self, sensors=sensors, ax=ax, **options)


@dataclass(frozen=True, eq=False)
class IntersectionResult(_PointsFigure):
    """Intersection points of two conics.

    Attributes
    ----------
    points : ndarray, shape (..., 4, 2)
        Intersection points in metres; NaN where ``valid`` is False. Valid points come first,
        sorted by x then y.
    valid : ndarray of bool, shape (..., 4)
        True where the candidate satisfies both (unsquared) curve equations.
    status : ndarray of int, shape (...)
        :class:`IntersectStatus` code per batch element.
    """

    points: np.ndarray
    valid: np.ndarray
    status: np.ndarray

    @property
    def count(self) -> np.ndarray:
        """Number of distinct intersection points per batch element, shape (...)."""
        return self.valid.sum(axis=-1)

    def reason(self) -> np.ndarray:
        """Status as lower-case strings (``'ok'``, ``'tangent'``, ...), shape (...)."""
        names = np.array([s.name.lower() for s in IntersectStatus])
        return names[self.status]


@dataclass(frozen=True, eq=False)
class TrilaterationResult(_PointsFigure):
    """Candidate positions from a closed-form trilateration method (Shishanov 2019, Sect III).

    Attributes
    ----------
    points : ndarray, shape (..., n_candidates, 2)
        Candidates ``(x, y)`` in metres: ``x`` along the baseline, ``y >= 0`` the distance from
        it (for height finding with a vertical baseline, ``x`` is height). NaN where
        ``valid`` is False.
    valid : ndarray of bool, shape (..., n_candidates)
        True where the candidate is real and consistent with the measurements.
    method : str
        Registry name of the method that produced it.
    """

    points: np.ndarray
    valid: np.ndarray
    method: str

    @property
    def n_candidates(self) -> int:
        """Number of candidate slots per batch element."""
        return int(self.points.shape[-2])

    def best(self) -> np.ndarray:
        """First valid candidate per batch element (NaN if none), shape (..., 2)."""
        idx = np.argmax(self.valid, axis=-1)
        pts = np.take_along_axis(self.points, idx[..., None, None], axis=-2)[..., 0, :]
        return np.where(self.valid.any(axis=-1)[..., None], pts, np.nan)


@dataclass(frozen=True, eq=False)
class MultilaterationResult(_PointsFigure):
    """Weighted least-squares position fix from :func:`radarloc.geometry.multilaterate`.

    Attributes
    ----------
    position : ndarray, shape (..., D)
        Estimated target position in metres (D = 2 or 3).
    covariance : ndarray, shape (..., D, D)
        First-order covariance ``(J^T W J)^-1`` at the solution, m^2; NaN where the
        geometry does not determine the position (rank-deficient Jacobian).
    residuals : ndarray, shape (..., M)
        Measured minus predicted path lengths at the solution, metres.
    cost : ndarray, shape (...)
        Weighted sum of squared residuals (chi-square with M - D degrees of freedom when the
        covariance given is right).
    converged : ndarray of bool, shape (...)
        True where the step and cost tolerances were met within ``max_iter``.
    n_iter : ndarray of int, shape (...)
        Iterations used.
    """

    position: np.ndarray
    covariance: np.ndarray
    residuals: np.ndarray
    cost: np.ndarray
    converged: np.ndarray
    n_iter: np.ndarray

    @property
    def dof(self) -> int:
        """Degrees of freedom of ``cost``: measurements minus unknowns."""
        return int(self.residuals.shape[-1] - self.position.shape[-1])


@dataclass(frozen=True, eq=False)
class SpectralResult:
    """Components of a sum of complex exponentials, from :mod:`radarloc.spectral`.

    The model is ``x[n] = sum_k a_k exp((-d_k + 2j pi f_k / fs) n)``, ``n = 0 .. N-1``.
    Components are sorted strongest first (by ``|a_k|``); unused slots (when the order
    differs between batch elements) are NaN and ``valid`` is False there.

    Attributes
    ----------
    frequencies : ndarray, shape (..., K)
        Frequencies in the unit of ``fs`` (cycles/sample for ``fs = 1``), in ``[0, fs)`` for
        complex data and ``[0, fs/2]`` for real data.
    amplitudes : ndarray of complex, shape (..., K)
        Complex amplitudes at ``n = 0``. For real data, the amplitude of the
        positive-frequency exponential: the real sinusoid is ``2 |a| cos(...)``.
    damping : ndarray, shape (..., K)
        Damping ``d_k`` in nepers per sample times ``fs`` (0 for undamped models such as
        ``fft`` and ``relax``).
    valid : ndarray of bool, shape (..., K)
        True for the components that were estimated.
    cost : ndarray, shape (...)
        Residual energy ``sum |x - model|^2`` of the fitted model.
    n_iter : ndarray of int, shape (...)
        Iterations used (1 for the non-iterative estimators).
    converged : ndarray of bool, shape (...)
        False where an iterative estimator stopped at its iteration limit.
    method : str
        Registry name of the estimator.
    fs : float
        Sample rate the frequencies are expressed in.
    real : bool
        True when the data were real (each component stands for a conjugate pair).
    """

    frequencies: np.ndarray
    amplitudes: np.ndarray
    damping: np.ndarray
    valid: np.ndarray
    cost: np.ndarray
    n_iter: np.ndarray
    converged: np.ndarray
    method: str
    fs: float
    real: bool = False

    @property
    def order(self) -> np.ndarray:
        """Number of estimated components per batch element, shape (...)."""
        return self.valid.sum(axis=-1)

    def model(self, n_samples: int) -> np.ndarray:
        """The fitted signal, shape (..., n_samples) (real for real data)."""
        n = np.arange(int(n_samples))
        f = np.where(self.valid, self.frequencies, 0.0) / self.fs
        d = np.where(self.valid, self.damping, 0.0) / self.fs
        a = np.where(self.valid, self.amplitudes, 0.0)
        z = (-d + 2j * np.pi * f)[..., None] * n
        out = np.einsum("...k,...kn->...n", a, np.exp(z))
        return 2.0 * out.real if self.real else out

    def plot(self, samples=None, *, ax=None, **options):
        """:func:`radarloc.plotting.plot_spectrum` of these components (matplotlib needed)."""
        from .plotting import plot_spectrum

        return plot_spectrum(self, samples=samples, ax=ax, **options)


class HeightStatus(enum.IntEnum):
    """Per-target outcome of the multipath height finders."""

    #: Direct and indirect echoes found; the height is estimated.
    OK = 0
    #: No indirect echo was found at a longer range than the direct one (height NaN).
    NO_INDIRECT = 1
    #: The fit put the indirect echo on the direct one: the height is unresolved (0 +- std).
    MERGED = 2
    #: The data do not settle how many objects are here (fits with different numbers of
    #: objects explain them about as well), the fit leaves echoes near this target
    #: unexplained, or the fitted echoes fit no point above flat ground: the height is
    #: not vouched for (``height_std`` is infinite) and a car may not pass on it.
    UNRESOLVED = 3


@dataclass(frozen=True, eq=False)
class HeightResult:
    """Targets found by a multipath height finder (:mod:`radarloc.multipath`).

    Attributes
    ----------
    direct : ndarray, shape (T,)
        Range of the direct echo ``AB`` (half the round trip), metres.
    indirect : ndarray, shape (T,)
        Length of the ground-reflected one-way path ``ACB``, metres (NaN if not found).
    height : ndarray, shape (T,)
        Target height above the ground, metres (NaN if not found).
    height_std : ndarray, shape (T,)
        One-sigma uncertainty of ``height`` from the fit (NaN where not available, as for
        the paper's method).
    ground_distance : ndarray, shape (T,)
        Horizontal distance, metres.
    amplitudes : ndarray of complex, shape (T, 3)
        Fitted amplitudes of the direct, mixed and double-bounce echoes (NaN if unknown).
    status : ndarray of int, shape (T,)
        :class:`HeightStatus` per target.
    method : str
        ``'paper'`` (Laribi 2017 Sect 3.2, eq 6) or ``'exact'`` (model fit, exact geometry).
    """

    direct: np.ndarray
    indirect: np.ndarray
    height: np.ndarray
    height_std: np.ndarray
    ground_distance: np.ndarray
    amplitudes: np.ndarray
    status: np.ndarray
    method: str

    def __len__(self) -> int:
        return int(self.direct.shape[0])

    def reason(self) -> np.ndarray:
        """Status as lower-case strings, shape (T,)."""
        names = np.array([s.name.lower() for s in HeightStatus])
        return names[self.status]

    def paths(self) -> np.ndarray:
        """Each target's echo ranges (T, 3): direct ``AB``, mixed ``(AB + ACB) / 2``, ``ACB``."""
        return np.column_stack([self.direct, (self.direct + self.indirect) / 2, self.indirect])

    def take(self, keep: np.ndarray) -> HeightResult:
        """The targets ``keep`` selects (a boolean mask or indices), in their order."""
        idx = np.arange(len(self))[np.asarray(keep)]
        cols = (self.direct, self.indirect, self.height, self.height_std,
                self.ground_distance, self.amplitudes, self.status)
        return HeightResult(*(frozen(v[idx]) for v in cols), method=self.method)

    def lone_echoes(self, lone: np.ndarray, direct=None, amplitude=None) -> HeightResult:
        """The targets ``lone`` (bool mask) as single echoes: no ground paths, no height.

        Each is its direct echo alone (at ``direct``, (T,), where given: a one-echo fit's
        range, else the fitted one; ``amplitude`` likewise): ``indirect`` and
        ``ground_distance`` its range, height NaN, sigma infinite, status ``NO_INDIRECT``.
        Rows are sorted by direct range again.
        """
        lone = np.asarray(lone, bool)
        d = np.where(lone, self.direct if direct is None else direct, self.direct)
        amps = np.array(self.amplitudes)
        if amplitude is not None:
            amps[lone, 0] = np.asarray(amplitude)[lone]
        amps[lone, 1:] = 0.0
        cols = (d, np.where(lone, d, self.indirect), np.where(lone, np.nan, self.height),
                np.where(lone, np.inf, self.height_std), np.where(lone, d, self.ground_distance),
                amps, np.where(lone, int(HeightStatus.NO_INDIRECT), self.status))
        order = np.argsort(d, kind="stable")
        return HeightResult(*(frozen(np.asarray(v)[order]) for v in cols), method=self.method)

    def plot(self, samples, waveform, *, ax=None):
        """:func:`radarloc.plotting.plot_height_finder` of these heights on ``samples``."""
        from .plotting import plot_height_finder

        return plot_height_finder(samples, waveform, self, ax=ax)


def short_repr(obj: object) -> str:
    """``Name(field=value, array=<complex128 (1, 8, 16, 256)>, ...)``: arrays by shape.

    The default dataclass repr of a result prints every array in full (kilobytes for one
    frame); this one shows what each field is and how big, and scalars as they are.
    """
    import dataclasses

    parts = []
    for f in dataclasses.fields(obj):
        if not f.repr:
            continue
        v = getattr(obj, f.name)
        if isinstance(v, np.ndarray):
            if v.size <= 4:
                text = np.array2string(v, precision=4, separator=", ", threshold=4)
            else:
                text = f"<{v.dtype} {tuple(v.shape)}>"
        elif isinstance(v, dict):
            text = "{" + ", ".join(map(str, v)) + "}" if len(v) <= 6 else f"<{len(v)} keys>"
        else:
            text = repr(v)
            if len(text) > 80:
                text = f"<{type(v).__name__}>"
        parts.append(f"{f.name}={text}")
    return f"{type(obj).__name__}(" + ", ".join(parts) + ")"


# results show their arrays by shape (a frame's arrays would fill the screen)
IntersectionResult.__repr__ = short_repr  # type: ignore[method-assign]
TrilaterationResult.__repr__ = short_repr  # type: ignore[method-assign]
MultilaterationResult.__repr__ = short_repr  # type: ignore[method-assign]
SpectralResult.__repr__ = short_repr  # type: ignore[method-assign]
HeightResult.__repr__ = short_repr  # type: ignore[method-assign]


@dataclass(frozen=True, eq=False)
class ObjectList:
    """Objects found in one frame.

    Attributes
    ----------
    positions : ndarray, shape (K, 3)
        ``(x, y, z)`` in metres: cross-range, range and height (NaN where a stage does not
        measure it, e.g. ``x`` for a single FMCW sensor, ``z`` for planar association).
    covariance : ndarray, shape (K, 3, 3)
        m^2, NaN where unknown.
    label : ndarray of str, shape (K,)
        ``'real'``, ``'ghost'`` or ``'ambiguous'``.
    score : ndarray, shape (K,)
    traversable : ndarray of str, shape (K,)
        ``'drive_over'``, ``'drive_under'``, ``'obstacle'`` or ``'unknown'`` (heights are
        above the ground when the sensors' z is measured from the ground).
    source : ndarray of str, shape (K,)
        Which stage produced each object (``'association:global'``, ``'height:exact'``).
    details : dict
        The stages' own result objects.
    velocity, velocity_std : ndarray, shape (K,)
        Radial velocity (m/s, positive receding) and its sigma; NaN where not measured
        (default: none measured).
    snr_db : ndarray, shape (K,)
        SNR of the object's echo after integration over samples, chirps and channels (dB);
        NaN where not measured.
    slant_range : ndarray, shape (K,)
        Metres from the radar to the object along its echo's path (a radar's own
        measurement; ``y`` is its distance over the ground, which needs the height); NaN
        where a stage does not give one (trilateration's objects: their positions).
    """

    positions: np.ndarray
    covariance: np.ndarray
    label: np.ndarray
    score: np.ndarray
    traversable: np.ndarray
    source: np.ndarray
    details: dict = field(default_factory=dict)
    velocity: np.ndarray | None = None
    velocity_std: np.ndarray | None = None
    snr_db: np.ndarray | None = None
    slant_range: np.ndarray | None = None

    def __post_init__(self) -> None:
        k = np.shape(self.positions)[0]
        for name in ("velocity", "velocity_std", "snr_db", "slant_range"):
            v = getattr(self, name)
            v = np.full(k, np.nan) if v is None else np.asarray(v, float).reshape(-1)
            if v.shape != (k,):
                raise ValidationError(f"{name} must have {k} values, got {v.shape}")
            object.__setattr__(self, name, frozen(v))

    def __repr__(self) -> str:
        return "\n".join(self._rows(limit=10))

    def _rows(self, limit: int | None = None) -> list[str]:
        """A table: position (m), sigmas (mm), radial velocity, label, traversability, source."""
        k = len(self)
        rows = [
            f"ObjectList: {k} object{'s' * (k != 1)} (x cross-range, y range, z height)",
            f"{'#':>3} {'x m':>8} {'y m':>8} {'z m':>8} {'sx mm':>7} {'sz mm':>7} "
            f"{'v m/s':>7}  {'label':<9} {'traversable':<11} source",
        ]

        def num(v: float, fmt: str, w: int) -> str:
            return format(v, fmt).rjust(w) if np.isfinite(v) else "-".rjust(w)

        for i in range(k if limit is None else min(k, limit)):
            x, y, z = self.positions[i]
            sx, sz = (np.sqrt(self.covariance[i, j, j]) * 1e3 for j in (0, 2))
            rows.append(
                f"{i:>3} {num(x, '.3f', 8)} {num(y, '.3f', 8)} {num(z, '.3f', 8)} "
                f"{num(sx, '.1f', 7)} {num(sz, '.1f', 7)} {num(self.velocity[i], '.3f', 7)}  "
                f"{self.label[i]:<9} "
                f"{self.traversable[i]:<11} {self.source[i]}"
            )
        if limit is not None and k > limit:
            rows.append(f"... {k - limit} more")
        return rows

    def _repr_html_(self) -> str:
        """The table of ``repr`` as HTML, for notebooks (at most 50 rows)."""
        import html

        k = len(self)
        head = ["#", "x (m)", "y (m)", "z (m)", "σx (mm)", "σy (mm)", "σz (mm)", "v (m/s)",
                "label", "traversable", "source"]

        def num(v: float, fmt: str) -> str:
            return format(v, fmt) if np.isfinite(v) else "–"

        rows = []
        for i in range(min(k, 50)):
            sd = np.sqrt(np.abs(np.diag(self.covariance[i]))) * 1e3
            cells = [str(i), *(num(v, ".3f") for v in self.positions[i]),
                     *(num(v, ".1f") for v in sd), num(self.velocity[i], ".3f"),
                     *(html.escape(str(a[i])) for a in (self.label, self.traversable,
                                                        self.source))]
            rows.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
        more = f"<p>... {k - 50} more</p>" if k > 50 else ""
        return (
            f"<p><b>ObjectList</b>: {k} object{'s' * (k != 1)} (x cross-range, y range, "
            "z height)</p><table><thead><tr>" + "".join(f"<th>{h}</th>" for h in head)
            + "</tr></thead><tbody>" + "".join(rows) + "</tbody></table>" + more
        )

    def to_dataframe(self):
        """The objects as a ``pandas.DataFrame`` (one row each; metres, m^2), pandas needed."""
        try:
            import pandas as pd
        except ImportError:
            raise ValidationError(
                "ObjectList.to_dataframe needs pandas (pip install pandas)"
            ) from None
        var = np.einsum("kii->ki", self.covariance) if len(self) else np.zeros((0, 3))
        return pd.DataFrame(
            {
                "x_m": self.positions[:, 0],
                "y_m": self.positions[:, 1],
                "z_m": self.positions[:, 2],
                "sigma_x_m": np.sqrt(var[:, 0]),
                "sigma_y_m": np.sqrt(var[:, 1]),
                "sigma_z_m": np.sqrt(var[:, 2]),
                "label": self.label,
                "score": self.score,
                "traversable": self.traversable,
                "source": self.source,
                "velocity_m_s": self.velocity,
                "sigma_velocity_m_s": self.velocity_std,
                "snr_db": self.snr_db,
                "range_m": self.slant_range,
            }
        )

    def __len__(self) -> int:
        return int(self.positions.shape[0])

    def plot(self, ax=None, **options):
        """:func:`radarloc.plotting.plot_objects` of this list (matplotlib needed)."""
        from .plotting import plot_objects

        return plot_objects(self, ax=ax, **options)

    @classmethod
    def concat(cls, *lists: ObjectList) -> ObjectList:
        """One list of the objects of several (e.g. two sensor systems); details by index."""
        if not lists:
            raise ValidationError("concat needs at least one ObjectList")
        return cls(
            positions=np.concatenate([o.positions for o in lists]),
            covariance=np.concatenate([o.covariance for o in lists]),
            label=np.concatenate([o.label for o in lists]),
            score=np.concatenate([o.score for o in lists]),
            traversable=np.concatenate([o.traversable for o in lists]),
            source=np.concatenate([o.source for o in lists]),
            details={i: o.details for i, o in enumerate(lists)},
            velocity=np.concatenate([o.velocity for o in lists]),
            velocity_std=np.concatenate([o.velocity_std for o in lists]),
            snr_db=np.concatenate([o.snr_db for o in lists]),
            slant_range=np.concatenate([o.slant_range for o in lists]),
        )

    def reported(self) -> ObjectList:
        """Only the objects not labelled ghost."""
        keep = self.label != "ghost"
        return ObjectList(
            self.positions[keep],
            self.covariance[keep],
            self.label[keep],
            self.score[keep],
            self.traversable[keep],
            self.source[keep],
            self.details,
            self.velocity[keep],
            self.velocity_std[keep],
            self.snr_db[keep],
            self.slant_range[keep],
        )
