"""Scenes: sensors with antenna patterns, point and distributed scatterers, a ground plane.

Frame: ``x`` lateral (along a bumper baseline), ``y`` forward (down range), ``z`` up; metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .._validation import as_float, as_positions, frozen
from ..errors import ValidationError
from ..limits import COUNTS, RANGES, check_range

__all__ = [
    "AntennaPattern",
    "Sensor",
    "Scatterers",
    "GroundPlane",
    "Scene",
    "pedestrian",
    "curb",
    "beam",
    "MANNEQUIN_HEIGHTS_000",
]

#: Heights (m) of the five reflection points of the dressed mannequin of Shishanov 2019 Table II
#: ('two circles' estimates), relative to the sensor frame of that experiment.
MANNEQUIN_HEIGHTS_000: tuple[float, ...] = (0.246, 0.319, 0.465, 0.523, 0.559)

_SINC_HALF_POWER = 0.442946470689452  # x with sinc(x)^2 = 1/2 (numpy's normalised sinc)


def _vec3(name: str, value: object) -> np.ndarray:
    v = as_float(name, value)
    if v.shape != (3,):
        raise ValidationError(f"{name} must be a 3-vector (x, y, z) in metres, got {value!r}")
    _in_scene(name, v)
    return v


def _in_scene(name: str, v: np.ndarray) -> None:
    """Coordinates within :data:`radarloc.limits.RANGES` ``'coordinate'`` (10 km)."""
    low, high, _ = RANGES["coordinate"]
    if v.size and not (low <= v.min() and v.max() <= high):
        bad = v.reshape(-1)[np.argmax((v.reshape(-1) < low) | (v.reshape(-1) > high))]
        check_range(name, float(bad), "coordinate")


@dataclass(frozen=True)
class AntennaPattern:
    """Rotationally symmetric main-lobe pattern about a boresight direction.

    Parameters
    ----------
    kind : {'isotropic', 'gaussian', 'sinc'}
        Gaussian power pattern ``exp(-4 ln2 (theta / beamwidth)^2)`` or a sinc field
        pattern ``sinc(2 x0 theta / beamwidth)`` with ``sinc(x0)^2 = 1/2``; either way the
        power is half at ``theta = beamwidth / 2``.
    beamwidth : float
        Full 3-dB beamwidth, radians (Shishanov 2019 used 10 degrees: ``np.deg2rad(10)``).
    boresight : array_like, shape (3,)
        Pointing direction (normalised here); default forward, ``+y``.

    Notes
    -----
    Directional patterns have no back lobe: the gain is 0 for ``theta >= 90`` degrees.
    """

    kind: Literal["isotropic", "gaussian", "sinc"] = "isotropic"
    beamwidth: float = np.pi
    boresight: tuple[float, float, float] = (0.0, 1.0, 0.0)

    def __post_init__(self) -> None:
        if not isinstance(self.kind, str) or self.kind not in ("isotropic", "gaussian", "sinc"):
            raise ValidationError(f"kind={self.kind!r} must be 'isotropic', 'gaussian' or 'sinc'")
        bw = float(as_float("beamwidth", self.beamwidth, positive=True))
        if bw > 2 * np.pi:
            raise ValidationError(f"beamwidth={bw!r} rad must be <= 2 pi (it is in radians)")
        b = _vec3("boresight", self.boresight)
        norm = float(np.linalg.norm(b))
        if norm == 0:
            raise ValidationError("boresight must be a non-zero direction")
        object.__setattr__(self, "beamwidth", bw)
        object.__setattr__(self, "boresight", tuple(float(v) for v in b / norm))

    def gain(self, directions: object) -> np.ndarray:
        """Field (amplitude) gain towards ``directions`` (..., 3), 1 on boresight."""
        d = np.asarray(directions, dtype=float)
        if self.kind == "isotropic":
            return np.ones(d.shape[:-1])
        norm = np.linalg.norm(d, axis=-1)
        cos = np.clip(d @ np.asarray(self.boresight) / np.where(norm > 0, norm, 1.0), -1, 1)
        theta = np.arccos(cos)
        if self.kind == "gaussian":
            g = np.exp(-2.0 * np.log(2.0) * (theta / self.beamwidth) ** 2)
        else:
            g = np.sinc(2.0 * _SINC_HALF_POWER * theta / self.beamwidth)
        return np.where(theta < 0.5 * np.pi, g, 0.0)


@dataclass(frozen=True)
class Sensor:
    """One antenna (or co-located transmit/receive pair).

    Parameters
    ----------
    position : array_like, shape (3,)
        Phase centre, metres.
    role : {'txrx', 'tx', 'rx'}
        Transmit and receive (a monostatic channel), transmit only, or receive only.
    pattern : AntennaPattern
        The same pattern is used for transmit and receive.
    name : str
    """

    position: tuple[float, float, float]
    role: Literal["txrx", "tx", "rx"] = "txrx"
    pattern: AntennaPattern = field(default_factory=AntennaPattern)
    name: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "position", tuple(float(v) for v in _vec3("position", self.position))
        )
        if not isinstance(self.role, str) or self.role not in ("txrx", "tx", "rx"):
            raise ValidationError(f"role={self.role!r} must be 'txrx', 'tx' or 'rx'")
        if not isinstance(self.name, str):
            raise ValidationError(f"name={self.name!r} must be a string")
        if not isinstance(self.pattern, AntennaPattern):
            raise ValidationError(f"pattern must be an AntennaPattern, got {self.pattern!r}")

    @property
    def transmits(self) -> bool:
        """True for 'tx' and 'txrx'."""
        return self.role != "rx"

    @property
    def receives(self) -> bool:
        """True for 'rx' and 'txrx'."""
        return self.role != "tx"


@dataclass(frozen=True, eq=False)
class Scatterers:
    """Point scatterers: positions, complex amplitudes and labels.

    Parameters
    ----------
    positions : array_like, shape (K, 3)
        Metres.
    amplitudes : array_like of complex, shape (K,)
        Echo amplitude of each point for unit spreading (``R_tx R_rx = 1 m^2``): the
        square root of the RCS in m (with the radar-equation constants common to all echoes
        left out) times a phase.
    labels : sequence of str, length K
        Which object each point belongs to (for example ``'pedestrian:2'``).
    velocities : array_like, shape (K, 3), optional
        m/s; each point moves in a straight line from ``positions`` (at time 0). Default: at
        rest.

    Examples
    --------
    >>> from radarloc.simulation import Scatterers
    >>> s = Scatterers.point((0.0, 5.0, 0.5), rcs=10.0) + Scatterers.point((1.0, 7.0, 0.2))
    >>> len(s), s.labels
    (2, ('point', 'point'))
    """

    positions: np.ndarray
    amplitudes: np.ndarray
    labels: tuple[str, ...]
    velocities: np.ndarray | None = None

    def __post_init__(self) -> None:
        pos = as_positions("positions", self.positions, dims=(3,))
        pos = pos.reshape(-1, 3)
        _in_scene("positions", pos)
        if pos.shape[0] > COUNTS["scatterers"]:
            raise ValidationError(
                f"{pos.shape[0]} scatterers is over the limit of {COUNTS['scatterers']}"
            )
        amp = np.asarray(self.amplitudes, dtype=np.complex128).reshape(-1)
        if amp.shape[0] != pos.shape[0]:
            raise ValidationError(
                f"{amp.shape[0]} amplitudes for {pos.shape[0]} scatterer positions"
            )
        if not (np.abs(amp) <= RANGES["amplitude"][1]).all():  # also NaN
            raise ValidationError(
                f"scatterer amplitudes must be finite and at most {RANGES['amplitude'][1]:g}"
            )
        if not all(isinstance(s, str) for s in self.labels):
            raise ValidationError(f"labels must be strings, got {list(self.labels)[:4]!r}")
        labels = tuple(self.labels)
        if len(labels) != pos.shape[0]:
            raise ValidationError(f"{len(labels)} labels for {pos.shape[0]} scatterers")
        vel = np.zeros_like(pos) if self.velocities is None else np.asarray(
            as_float("velocities", self.velocities), float)
        vel = vel.reshape(-1, 3) if vel.size == pos.size else vel
        if vel.shape != pos.shape:
            raise ValidationError(f"velocities must be ({pos.shape[0]}, 3) m/s, got {vel.shape}")
        low, high, _ = RANGES["velocity"]
        if vel.size and not (low <= vel.min() and vel.max() <= high):
            raise ValidationError(f"velocities must lie within {low:g} to {high:g} m/s")
        object.__setattr__(self, "positions", frozen(pos))
        object.__setattr__(self, "amplitudes", frozen(amp))
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "velocities", frozen(vel))

    @property
    def moving(self) -> bool:
        """True when any point moves."""
        return bool(np.any(self.velocities))

    def at(self, time: float) -> Scatterers:
        """The points where they are ``time`` seconds on (the same amplitudes and labels)."""
        return Scatterers(self.positions + self.velocities * float(time), self.amplitudes,
                          self.labels, self.velocities)

    def __len__(self) -> int:
        return int(self.positions.shape[0])

    def __add__(self, other: Scatterers) -> Scatterers:
        if not isinstance(other, Scatterers):
            return NotImplemented
        return Scatterers(
            np.concatenate([self.positions, other.positions]),
            np.concatenate([self.amplitudes, other.amplitudes]),
            self.labels + other.labels,
            np.concatenate([self.velocities, other.velocities]),
        )

    @classmethod
    def point(
        cls,
        position: object,
        amplitude: complex = 1.0,
        *,
        rcs: float | None = None,
        label: str = "point",
        velocity: object = (0.0, 0.0, 0.0),
    ) -> Scatterers:
        """One scatterer; ``rcs`` (m^2) sets ``amplitude = sqrt(rcs)`` (times its phase).

        ``velocity`` (m/s, ``(vx, vy, vz)``) makes it move from ``position`` at time 0.
        """
        p = _vec3("position", position)
        v = as_float("velocity", velocity).reshape(-1)
        if v.shape != (3,):
            raise ValidationError(f"velocity must be (vx, vy, vz) m/s, got {velocity!r}")
        a = complex(amplitude)
        if not isinstance(label, str):
            raise ValidationError(f"label={label!r} must be a string")
        if rcs is not None:
            r = check_range("rcs", rcs)
            a = np.sqrt(r) * (a / abs(a) if a != 0 else 1.0)
        return cls(p[None, :], np.array([a]), (label,), v[None, :])


def _line(
    start: np.ndarray, end: np.ndarray, spacing: float, amplitude: complex, label: str
) -> Scatterers:
    length = float(np.linalg.norm(end - start))
    sp = float(as_float("spacing", spacing, positive=True))
    points = length / sp + 1  # worked out before anything is allocated
    if not points <= COUNTS["scatterers"]:
        raise ValidationError(
            f"a line {length:g} m long at spacing={spacing!r} m has {points:.3g} points, over "
            f"the limit of {COUNTS['scatterers']}"
        )
    m = max(int(np.floor(length / sp + 1e-9)) + 1, 1)
    t = np.linspace(0.0, 1.0, m) if m > 1 else np.zeros(1)
    pos = start + t[:, None] * (end - start)
    return Scatterers(pos, np.full(m, complex(amplitude)), tuple(f"{label}:{i}" for i in range(m)))


def pedestrian(
    ground_position: object,
    *,
    heights: object = (0.5, 0.95, 1.25, 1.45, 1.6),
    amplitudes: object = None,
    label: str = "pedestrian",
) -> Scatterers:
    """A pedestrian as reflection points stacked above one ground point (Shishanov 2019 Sect VI).

    Parameters
    ----------
    ground_position : array_like, shape (2,)
        ``(x, y)`` where the person stands, metres.
    heights : array_like, shape (K,)
        Heights of the reflection points above the ground, metres. The default (knee, hip,
        abdomen, chest, chin of a 1.75 m adult) is illustrative; Shishanov 2019 measured five
        points on a
        dressed mannequin (:data:`MANNEQUIN_HEIGHTS_000`, heights in its sensor frame).
    amplitudes : array_like, shape (K,), optional
        Per-point amplitudes; default 0.3 (about -10 dBsm each).
    label : str
    """
    g = as_float("ground_position", ground_position)
    if g.shape != (2,):
        raise ValidationError(f"ground_position must be (x, y), got {ground_position!r}")
    h = as_float("heights", heights, nonnegative=True).reshape(-1)
    a = np.full(h.shape, 0.3 + 0j) if amplitudes is None else np.asarray(amplitudes, complex)
    pos = np.column_stack([np.full(h.shape, g[0]), np.full(h.shape, g[1]), h])
    return Scatterers(pos, a.reshape(-1), tuple(f"{label}:{i}" for i in range(h.size)))


def curb(
    start: object,
    end: object,
    *,
    height: float = 0.15,
    spacing: float = 0.25,
    amplitude: complex = 0.1,
    label: str = "curb",
) -> Scatterers:
    """A curb edge: scatterers every ``spacing`` metres at ``height`` from ``start`` to ``end``.

    ``start`` and ``end`` are ground points ``(x, y)`` in metres.
    """
    s, e = as_float("start", start), as_float("end", end)
    if s.shape != (2,) or e.shape != (2,):
        raise ValidationError("start and end must be ground points (x, y)")
    hh = float(as_float("height", height, nonnegative=True))
    return _line(np.r_[s, hh], np.r_[e, hh], spacing, amplitude, label)


def beam(
    distance: float,
    height: float,
    *,
    half_width: float = 4.0,
    spacing: float = 0.25,
    amplitude: complex = 1.0,
    label: str = "beam",
) -> Scatterers:
    """A bridge or ceiling beam: a horizontal line across the road at ``y = distance``.

    Scatterers every ``spacing`` metres for ``|x| <= half_width`` at ``z = height``.
    """
    d = float(as_float("distance", distance))
    hh = float(as_float("height", height, positive=True))
    w = float(as_float("half_width", half_width, nonnegative=True))
    return _line(np.array([-w, d, hh]), np.array([w, d, hh]), spacing, amplitude, label)


@dataclass(frozen=True)
class GroundPlane:
    """A flat ground ``z = height`` that reflects specularly.

    Parameters
    ----------
    height : float
        Ground level, metres.
    coefficient : complex, optional
        Constant reflection coefficient (default -1, grazing incidence on smooth ground);
        ignored when ``permittivity`` is given.
    permittivity : complex, optional
        Relative permittivity ``eps_r`` (``eps' - j eps''``; dry asphalt about 3 - 0.1j,
        wet about 10 - 2j): the coefficient is then Fresnel's at the grazing angle.
    polarisation : {'h', 'v'}
        Horizontal (TE, E parallel to the ground) or vertical (TM) polarisation.

    Notes
    -----
    With grazing angle ``psi`` and ``q = sqrt(eps_r - cos^2 psi)``:
    ``Gamma_h = (sin psi - q) / (sin psi + q)``,
    ``Gamma_v = (eps_r sin psi - q) / (eps_r sin psi + q)``; both tend to -1 as
    ``psi -> 0``.
    """

    height: float = 0.0
    coefficient: complex = -1.0
    permittivity: complex | None = None
    polarisation: Literal["h", "v"] = "h"

    def __post_init__(self) -> None:
        object.__setattr__(self, "height", check_range("height", self.height, "coordinate"))
        c = complex(self.coefficient)
        if not np.isfinite(c) or abs(c) > 1 + 1e-12:
            raise ValidationError(f"coefficient={self.coefficient!r} must have |coefficient| <= 1")
        object.__setattr__(self, "coefficient", c)
        if self.permittivity is not None:
            e = complex(self.permittivity)
            check_range("permittivity real part", e.real, "permittivity_real")
            check_range("permittivity imaginary part", e.imag, "permittivity_imag")
            if e.imag > 0:
                raise ValidationError(
                    f"permittivity={self.permittivity!r} must have real part >= 1 and "
                    "imaginary part <= 0 (eps' - j eps'')"
                )
            object.__setattr__(self, "permittivity", e)
        if not isinstance(self.polarisation, str) or self.polarisation not in ("h", "v"):
            raise ValidationError(f"polarisation={self.polarisation!r} must be 'h' or 'v'")

    def reflection(self, grazing: object) -> np.ndarray:
        """Reflection coefficient at grazing angles ``grazing`` (radians), complex."""
        psi = np.asarray(grazing, dtype=float)
        if self.permittivity is None:
            return np.full(psi.shape, self.coefficient, np.complex128)
        e = self.permittivity
        s, c = np.sin(psi), np.cos(psi)
        q = np.sqrt(e - c**2 + 0j)
        if self.polarisation == "h":
            return (s - q) / (s + q)
        return (e * s - q) / (e * s + q)


@dataclass(frozen=True, eq=False)
class Scene:
    """Sensors, scatterers and an optional ground plane.

    Parameters
    ----------
    sensors : sequence of Sensor
    scatterers : Scatterers
    ground : GroundPlane, optional
        Adds the three ground-multipath echoes of every scatterer (Laribi 2017 Sect 2).
    spreading : {'radar', 'none'}
        ``'radar'``: each echo's amplitude falls as ``1 / (R_tx R_rx)`` (``1/R^2`` monostatic,
        the two-way radar equation in amplitude); ``'none'``: no spreading loss.
    """

    sensors: tuple[Sensor, ...]
    scatterers: Scatterers
    ground: GroundPlane | None = None
    spreading: Literal["radar", "none"] = "radar"

    def __post_init__(self) -> None:
        sensors = tuple(self.sensors)
        if not sensors or not all(isinstance(s, Sensor) for s in sensors):
            raise ValidationError("sensors must be a non-empty sequence of Sensor")
        if len(sensors) > COUNTS["sensors"]:
            raise ValidationError(
                f"{len(sensors)} sensors is over the limit of {COUNTS['sensors']}"
            )
        object.__setattr__(self, "sensors", sensors)
        if not isinstance(self.scatterers, Scatterers):
            raise ValidationError(f"scatterers must be Scatterers, got {self.scatterers!r}")
        if self.ground is not None and not isinstance(self.ground, GroundPlane):
            raise ValidationError(f"ground must be a GroundPlane or None, got {self.ground!r}")
        if not isinstance(self.spreading, str) or self.spreading not in ("radar", "none"):
            raise ValidationError(f"spreading={self.spreading!r} must be 'radar' or 'none'")
        if self.ground is not None:
            g = self.ground.height
            low = [s.name or str(i) for i, s in enumerate(sensors) if s.position[2] <= g]
            if low:
                raise ValidationError(f"sensors {low} are not above the ground z={g}")
            below = np.nonzero(self.scatterers.positions[:, 2] < g)[0]
            if below.size:
                raise ValidationError(f"scatterers {below.tolist()} are below the ground z={g}")

    @property
    def positions(self) -> np.ndarray:
        """Sensor positions, shape (S, 3)."""
        return np.array([s.position for s in self.sensors])

    def default_pairs(self) -> np.ndarray:
        """Every (transmitter, receiver) index pair, monostatic and bistatic, shape (P, 2)."""
        tx = [i for i, s in enumerate(self.sensors) if s.transmits]
        rx = [j for j, s in enumerate(self.sensors) if s.receives]
        pairs = [(i, j) for i in tx for j in rx]
        if not pairs:
            raise ValidationError("the scene has no transmitter-receiver pair")
        return np.array(pairs, dtype=np.int64)
