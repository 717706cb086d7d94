"""Propagation paths of every echo: direct and ground-multipath, monostatic and bistatic."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import frozen
from ..constants import C
from ..errors import ValidationError
from ..limits import check_bytes
from .scene import Scene

__all__ = ["Echoes", "PATH_KINDS", "echo_paths"]

#: Names of the four two-way paths of a scatterer over a ground plane (Laribi 2017 Sect 2, errata):
#: direct both ways (ABA); via the ground on the way out (ACBA); via the ground on the way
#: back (ABCA); via the ground both ways (ACBCA).
PATH_KINDS: tuple[str, ...] = ("direct", "ground_out", "ground_back", "ground_both")


@dataclass(frozen=True, eq=False)
class Echoes:
    """Every echo of a scene for every transmitter-receiver pair.

    Attributes
    ----------
    pairs : ndarray of int, shape (P, 2)
        ``(transmitter, receiver)`` sensor indices.
    lengths : ndarray, shape (P, K, 4)
        Total path length tx -> scatterer -> rx for each scatterer and path kind
        (:data:`PATH_KINDS`), metres; NaN where the path does not exist (no ground).
    amplitudes : ndarray of complex, shape (P, K, 4)
        Echo amplitude: scatterer amplitude x antenna field gains x ground reflection
        coefficients x spreading; 0 where the path does not exist.
    grazing : ndarray, shape (P, K, 2)
        Grazing angles of the outgoing and returning ground bounces (NaN without ground).
    labels : tuple of str
        Scatterer labels, length K.
    """

    pairs: np.ndarray
    lengths: np.ndarray
    amplitudes: np.ndarray
    grazing: np.ndarray
    labels: tuple[str, ...]

    @property
    def delays(self) -> np.ndarray:
        """Path delays ``L / c``, seconds, shape (P, K, 4)."""
        return self.lengths / C

    @property
    def exists(self) -> np.ndarray:
        """True where the path exists, shape (P, K, 4)."""
        return np.isfinite(self.lengths)


def _image(p: np.ndarray, g: float) -> np.ndarray:
    q = np.array(p, dtype=float, copy=True)
    q[..., 2] = 2.0 * g - q[..., 2]
    return q


def echo_paths(scene: Scene, pairs: object = None) -> Echoes:
    """Path lengths and amplitudes of every echo in ``scene`` (image method for the ground).

    Parameters
    ----------
    scene : Scene
    pairs : array_like of int, shape (P, 2), optional
        ``(transmitter, receiver)`` sensor indices; default :meth:`Scene.default_pairs`.

    Returns
    -------
    Echoes

    Notes
    -----
    For transmitter ``T``, receiver ``R``, scatterer ``B`` and ground ``z = g``, with
    ``X'`` the mirror image of ``X`` in the ground, the four path lengths are
    ``|TB| + |BR|``, ``|T'B| + |BR|``, ``|TB| + |BR'|`` and ``|T'B| + |BR'|``; a bounce on
    the leg ``X -> B`` has grazing angle ``psi = asin((z_X - g + z_B - g) / |X'B|)``. For a
    monostatic sensor at height ``h_s`` above the ground and a scatterer at ``h_t``,
    ``|A'B|^2 - |AB|^2 = 4 h_s h_t`` exactly (errata of Laribi 2017). The antenna gain of each leg
    is taken along its departure (arrival) direction: towards ``B`` directly, or towards
    the image ``B'`` for a bounced leg.
    """
    if not isinstance(scene, Scene):
        raise ValidationError(f"scene must be a Scene, got {type(scene).__name__}")
    pr = scene.default_pairs() if pairs is None else np.asarray(pairs)
    s = len(scene.sensors)
    if pr.ndim != 2 or pr.shape[-1] != 2 or pr.dtype.kind not in "iu":
        raise ValidationError(f"pairs must be integer (P, 2) indices, got {pairs!r}")
    if (pr < 0).any() or (pr >= s).any():
        raise ValidationError(f"pairs {pr.tolist()} index sensors outside 0..{s - 1}")
    # four paths of every pair and scatterer, a few dozen float64 temporaries each
    check_bytes(
        f"echo_paths: {pr.shape[0]} pairs x {len(scene.scatterers)} scatterers",
        4.0 * pr.shape[0] * len(scene.scatterers) * 256,
    )
    for i, j in pr:
        if not scene.sensors[i].transmits or not scene.sensors[j].receives:
            raise ValidationError(
                f"pair ({i}, {j}): sensor {i} has role {scene.sensors[i].role!r} and sensor "
                f"{j} has role {scene.sensors[j].role!r}; need a transmitter then a receiver"
            )
    pos = scene.positions
    b = scene.scatterers.positions  # (K, 3)
    t = pos[pr[:, 0]][:, None, :]  # (P, 1, 3)
    r = pos[pr[:, 1]][:, None, :]
    amp_s = scene.scatterers.amplitudes[None, :]
    pat_t = [scene.sensors[i].pattern for i in pr[:, 0]]
    pat_r = [scene.sensors[j].pattern for j in pr[:, 1]]

    def gains(pats: list, dirs: np.ndarray) -> np.ndarray:
        return np.stack([p.gain(d) for p, d in zip(pats, dirs, strict=True)])

    p_, k_ = pr.shape[0], b.shape[0]
    lengths = np.full((p_, k_, 4), np.nan)
    amps = np.zeros((p_, k_, 4), np.complex128)
    grazing = np.full((p_, k_, 2), np.nan)
    ground = scene.ground
    legs_t = [(np.linalg.norm(b - t, axis=-1), b - t, None)]
    for who, sensor in (("transmitter", t), ("receiver", r)):
        close = np.linalg.norm(b - sensor, axis=-1) < 1e-6
        if close.any():
            pi, ki = np.argwhere(close)[0]
            raise ValidationError(
                f"scatterer {int(ki)} at {b[ki].tolist()} coincides with the {who} of pair "
                f"{pr[pi].tolist()}; echoes need a distance > 1 um"
            )
    legs_r = [(np.linalg.norm(b - r, axis=-1), b - r, None)]
    if ground is not None:
        g = ground.height
        bi = _image(b, g)
        for sensor, legs in ((t, legs_t), (r, legs_r)):
            d = np.linalg.norm(bi - sensor, axis=-1)
            with np.errstate(invalid="ignore", divide="ignore"):
                psi = np.arcsin(np.clip((sensor[..., 2] - g + b[:, 2] - g) / d, -1.0, 1.0))
            legs.append((d, bi - sensor, psi))
    for kt, (lt, dt, psit) in enumerate(legs_t):
        for kr, (lr, dr, psir) in enumerate(legs_r):
            kind = {(0, 0): 0, (1, 0): 1, (0, 1): 2, (1, 1): 3}[(kt, kr)]
            a = amp_s * gains(pat_t, dt) * gains(pat_r, dr)
            if psit is not None:
                a = a * ground.reflection(psit)  # type: ignore[union-attr]
                grazing[:, :, 0] = psit
            if psir is not None:
                a = a * ground.reflection(psir)  # type: ignore[union-attr]
                grazing[:, :, 1] = psir
            if scene.spreading == "radar":
                a = a / (lt * lr)
            lengths[:, :, kind] = lt + lr
            amps[:, :, kind] = a
    return Echoes(
        pairs=frozen(pr.astype(np.int64)),
        lengths=frozen(lengths),
        amplitudes=frozen(amps),
        grazing=frozen(grazing),
        labels=scene.scatterers.labels,
    )
