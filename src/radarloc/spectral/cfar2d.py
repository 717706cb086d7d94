"""Two-dimensional CFAR on range-Doppler maps, and the grouping of its detections into peaks."""

from __future__ import annotations

from typing import Literal

import numpy as np
import scipy.ndimage

from .. import _accel
from .._validation import as_float, as_int
from ..errors import ValidationError
from ..limits import check_bytes
from . import _cfar_kernel as _k
from .peaks import CFARResult, _rank, cfar_factor

__all__ = ["cfar_2d", "peaks_2d"]


def _pair(name: str, value: object) -> tuple[int, int]:
    v = (value, value) if np.ndim(value) == 0 else tuple(value)  # type: ignore[arg-type]
    if len(v) != 2:
        raise ValidationError(f"{name}={value!r} must be an integer or two (Doppler, range)")
    return as_int(name, v[0], 0), as_int(name, v[1], 0)


def _pad(p: np.ndarray, half: tuple[int, int], circular: tuple[bool, bool]) -> np.ndarray:
    """Pad the last two axes: periodic where ``circular``, reflected otherwise."""
    for axis, h, wrap in zip((-2, -1), half, circular, strict=True):
        width = [(0, 0)] * p.ndim
        width[axis] = (h, h)
        p = np.pad(p, width, mode="wrap" if wrap else "reflect")
    return p


def _box_sum(p: np.ndarray, h: tuple[int, int], circular: tuple[bool, bool]) -> np.ndarray:
    """Sum over the ``(2 h0 + 1) x (2 h1 + 1)`` box around each cell of the last two axes.

    Periodic where ``circular``, reflected otherwise (:func:`_pad`'s edges: ndimage's
    ``mirror``); running sums along each axis in turn (``scipy.ndimage.uniform_filter``).
    """
    size = [1] * (p.ndim - 2) + [2 * h[0] + 1, 2 * h[1] + 1]
    mode = ["nearest"] * (p.ndim - 2) + ["wrap" if c else "mirror" for c in circular]
    return scipy.ndimage.uniform_filter(p, size=size, mode=mode) * float(size[-2] * size[-1])


def cfar_2d(
    power: object,
    *,
    method: Literal["ca", "os"] = "ca",
    guard: int | tuple[int, int] = (2, 2),
    train: int | tuple[int, int] = (4, 8),
    pfa: float = 1e-6,
    rank: int | None = None,
    circular: tuple[bool, bool] = (True, False),
) -> CFARResult:
    """CFAR detection on the last two axes of a power map (Doppler, range).

    Parameters
    ----------
    power : array_like, shape (..., D, R)
        Square-law power (not dB), finite and >= 0.
    method : {'ca', 'os'}
        Cell averaging or ordered statistic over the training cells.
    guard, train : int or (int, int)
        Guard and training cells on each side of the cell under test, (Doppler, range).
        The training cells are the rectangle of half-sides ``guard + train`` less the
        guard rectangle of half-sides ``guard``.
    pfa : float
        Design false-alarm probability per cell (exponential noise power).
    rank : int, optional
        OS rank (1-based) among the training cells; default 3/4 of them.
    circular : (bool, bool)
        Periodic axes (the Doppler axis of an FFT is; a range axis is reflected at its ends).

    Returns
    -------
    CFARResult
        ``detections``, ``threshold`` and ``noise`` of the map's shape.

    Notes
    -----
    The factor is that of :func:`radarloc.spectral.cfar_factor` for the number of training
    cells, exact for independent exponential cells; windowed FFTs correlate neighbouring
    cells, so keep the guard at least the main lobe's half-width. A sum over the training
    region is two box sums, running sums along each axis (cost independent of the window).
    """
    p = as_float("power", power, nonnegative=True)
    if p.ndim < 2:
        raise ValidationError(f"power must have Doppler and range axes last, got shape {p.shape}")
    g, t = _pair("guard", guard), _pair("train", train)
    if min(t) < 0 or t == (0, 0):
        raise ValidationError(f"train={train!r} must give at least one training cell")
    if not (isinstance(circular, tuple) and len(circular) == 2):
        raise ValidationError(f"circular={circular!r} must be two booleans (Doppler, range)")
    outer = (g[0] + t[0], g[1] + t[1])
    d, r = p.shape[-2:]
    for axis, h, n in (("Doppler", outer[0], d), ("range", outer[1], r)):
        if 2 * h + 1 > n:
            raise ValidationError(
                f"guard + train = {h} cells on each side of the {axis} axis need "
                f"{2 * h + 1} cells; the map has {n}"
            )
    n_train = (2 * outer[0] + 1) * (2 * outer[1] + 1) - (2 * g[0] + 1) * (2 * g[1] + 1)
    alpha = cfar_factor(pfa, n_train, method=method, rank=rank)
    if method == "ca":
        if _accel.available() and p.ndim == 2:
            total = _k._training_sums(np.ascontiguousarray(p), *outer, *g, *map(bool, circular))
        else:
            total = _box_sum(p, outer, circular) - _box_sum(p, g, circular)
        noise = np.maximum(total, 0.0) / n_train
    else:
        padded = _pad(p, outer, circular)
        box = (2 * outer[0] + 1, 2 * outer[1] + 1)
        check_bytes("OS-CFAR training windows", p.size * box[0] * box[1] * 8,
                    "use method='ca' or fewer training cells")
        win = np.lib.stride_tricks.sliding_window_view(padded, box, axis=(-2, -1))
        keep = np.ones(box, bool)
        keep[t[0] : t[0] + 2 * g[0] + 1, t[1] : t[1] + 2 * g[1] + 1] = False
        cells = win[..., keep]
        k = _rank(rank, n_train)
        noise = np.partition(cells, k - 1, axis=-1)[..., k - 1]
    thr = alpha * noise
    return CFARResult(detections=p > thr, threshold=thr, noise=noise, factor=float(alpha))


def peaks_2d(
    power: object, detections: object, *, circular: tuple[bool, bool] = (True, False)
) -> np.ndarray:
    """Cells that are detections and the largest of their 3 x 3 neighbourhood.

    Parameters
    ----------
    power : array_like, shape (D, R)
    detections : array_like of bool, shape (D, R)
    circular : (bool, bool)
        Periodic axes, as in :func:`cfar_2d`.

    Returns
    -------
    ndarray of int, shape (K, 2)
        ``(doppler_bin, range_bin)`` of each peak, strongest first: one per group of
        neighbouring detections of one echo.
    """
    p = np.asarray(as_float("power", power), float)
    det = np.asarray(detections, bool)
    if p.ndim != 2 or det.shape != p.shape:
        raise ValidationError(
            f"power and detections must be one (D, R) map each, got {p.shape} and {det.shape}"
        )
    # wrapped round, an axis of one cell makes a cell its own neighbour, and one of two cells
    # gives it the same neighbour on both sides (which the tie rule cannot order): such an
    # axis is read as open
    circular = (bool(circular[0]) and p.shape[0] > 2, bool(circular[1]) and p.shape[1] > 2)
    if _accel.available():
        idx = np.argwhere(_k._local_peaks(np.ascontiguousarray(p), np.ascontiguousarray(det),
                                          *map(bool, circular)))
        return idx[np.argsort(-p[idx[:, 0], idx[:, 1]], kind="stable")]
    cand = np.argwhere(det)  # only the detections are compared with their neighbours
    i, j = cand[:, 0], cand[:, 1]
    value = p[i, j]
    top = np.ones(len(cand), bool)
    d_n, r_n = p.shape
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            if dy or dx:
                ii, jj = i + dy, j + dx
                # a neighbour across a periodic edge wraps round; across another there is none
                inside = np.ones(len(cand), bool)
                for k, n, wrap in ((ii, d_n, circular[0]), (jj, r_n, circular[1])):
                    if not wrap:
                        inside &= (k >= 0) & (k < n)
                nb = np.where(inside, p[ii % d_n, jj % r_n], -np.inf)
                # ties go to the first cell in scan order, so a flat top gives one peak
                top &= (value > nb) | ((value == nb) & ((dy > 0) | ((dy == 0) & (dx > 0))))
    idx = cand[top]
    return idx[np.argsort(-p[idx[:, 0], idx[:, 1]], kind="stable")]
