"""Model-based multipath height: fit the three-echo pattern, exact flat-ground geometry.

Each target contributes ``a_1 e(AB) + a_2 e((AB + ACB)/2) + a_3 e(ACB)`` to the beat
signal, ``e(r)`` the beat tone of range ``r``; the amplitudes are free (unknown ground
reflection, antenna pattern and RCS), the two ranges per target are fitted jointly by
variable projection (:mod:`radarloc.multipath.model`) from the best starts of a grid
(:mod:`radarloc.multipath.grid`) for the targets the detector found
(:mod:`radarloc.multipath.detect`), and the height follows exactly from
``ACB^2 - AB^2 = 4 h_s h_t``.

This module holds the public functions and the order of the work; the parts are
:mod:`._problem` (one call's data, a joint fit, its starts), :mod:`._search` (the
hypotheses tried on a group of peaks, ranked by MDL) and :mod:`._uncertainty` (what widens a
height's sigma, and the lone-echo test that takes a height away).
"""

from __future__ import annotations

import time

import numpy as np

from .._validation import as_float, frozen
from ..errors import ValidationError
from ..results import HeightResult, HeightStatus
from ..waveform import FMCW
from ._problem import (
    DETECT_DYN_DB,
    DETECT_MIN_RANGE,
    _Fit,
    _initial,
    _late,
    _Problem,
    _problem,
    _residual_peak,
)
from ._search import _search_group
from ._uncertainty import (
    SAME_HEIGHT,
    _disagreement,
    _echo_doubt,
    _profile_sigma,
    _without_ground_paths,
)
from .detect import (
    check_kind,
    detect,
    detect_targets,
)
from .laribi import integrate_frames
from .model import covariance
from .two_ray import _exact_height, _ground_distance, as_height

__all__ = ["fit_multipath", "height_finder", "detect_targets"]


def fit_multipath(
    x: object,
    waveform: FMCW,
    *,
    sensor_height: float,
    direct_guess: object,
    max_spread: float = 1.0,
) -> HeightResult:
    """Fit each target's direct, mixed and double-bounce echoes jointly; exact heights.

    Parameters
    ----------
    x : array_like, shape (samples_per_chirp,)
        One integrated chirp of beat samples (complex, or real: then its analytic part is
        fitted after removing negative frequencies).
    waveform : FMCW
    sensor_height : float
        ``h_s``, metres.
    direct_guess : array_like, shape (T,)
        Strongest-peak ranges of the ``T`` targets (:func:`detect_targets`), metres: the
        direct range is searched from ``max_spread`` below to 1.5 cells above each.
    max_spread : float
        Largest ``ACB - AB`` searched, metres (``4 h_s h_max / (AB + ACB)``).

    Returns
    -------
    HeightResult
        ``method='exact'``; ``height_std`` from the Gauss-Newton covariance of the fit
        (noise estimated from the residual) propagated through the exact formula; status
        ``merged`` where the fitted spread is below a tenth of its own standard deviation.

    Notes
    -----
    Initialisation: for each target in turn (the others' current models subtracted) a grid
    over ``AB`` (see ``direct_guess``, 1/16 cell steps) and
    ``ACB - AB`` (0 to ``max_spread``, 1/8 cell steps) minimises the projected residual;
    the best few grid optima are refined (together, as one batch), and the cheapest whose
    amplitudes pass the two-ray sanity check (``_plausible``) is kept; then all targets are
    refined together with ``ACB >= AB``, each refinement Levenberg-Marquardt on the
    variable-projection cost with Kaufman's analytic Jacobian (the amplitudes projected
    out). The check rules out fits a free model can
    prefer at low SNR (the pattern shifted by one echo, or near-cancelling huge
    amplitudes); a continuous fit
    of the constrained two-ray amplitudes ``(a, 2 a beta, a beta^2)`` was tried and slid into
    such degenerate solutions, so the amplitudes stay free. The
    residual's variance gives the noise level, so no SNR is needed.
    """
    w = waveform
    if not isinstance(w, FMCW):
        raise ValidationError(f"waveform must be an FMCW, got {type(w).__name__}")
    hs = float(as_height("sensor_height", sensor_height))
    guess = as_float("direct_guess", direct_guess, nonnegative=True).reshape(-1)
    spread = float(as_float("max_spread", max_spread, positive=True))
    xs = np.asarray(x)
    if xs.shape != (w.samples_per_chirp,):
        raise ValidationError(
            f"x must be one chirp of {w.samples_per_chirp} samples, got shape {xs.shape}"
        )
    if not np.isfinite(xs).all():
        raise ValidationError("x must be finite")
    check_kind(xs, w)
    return _fit_targets(xs, w, hs, guess, spread, None, r_min=DETECT_MIN_RANGE)


def _finish(pb: _Problem, best: _Fit, widen: np.ndarray, unit: float,
            others: tuple | None = None, deadline: float | None = None) -> HeightResult:
    """The targets of the fit ``best``, their height sigmas widened by ``widen`` (metres).

    ``others``: ``(AB, ACB)`` of objects held out of the fit (their echoes projected out of
    the samples); what the fit cannot explain at their paths is theirs. Past ``deadline``
    the unresolved targets are not checked for ground paths (no height is vouched for).
    """
    widen = widen.copy()
    widen[widen <= SAME_HEIGHT] = 0.0  # (rivals that are the same solution do not count)
    # rivals with the same objects at other heights widen the sigma; rivals that disagree on
    # how many objects there are (infinite disagreement) leave them unresolved
    unresolved = widen == np.inf
    w, spread, hs = pb.w, pb.spread, pb.hs
    if pb.misfit(best):  # what the model cannot explain: the targets whose echoes it overlaps
        at = _residual_peak(best.resid, w, pb.r_min, pb.thr)
        r1, dr = best.starts()
        near = np.ones(best.t_n, bool)
        if at is not None and ((r1 - spread <= at) & (at <= r1 + dr + spread)).any():
            near = (r1 - spread <= at) & (at <= r1 + dr + spread)
        elif at is not None and others is not None and (
            (others[0] - spread <= at) & (at <= others[1] + spread)
        ).any():
            near = np.zeros(best.t_n, bool)
        unresolved |= near
        widen = np.where(near, np.inf, widen)  # no height the model vouches for
    # merged echoes: the Gauss-Newton sigma of a nearly singular fit is too small; the
    # cost's own profile along the spread says how far the height can move
    prof = np.array([_profile_sigma(pb, best, t, hs) for t in range(best.t_n)])
    widen = np.sqrt(widen**2 + prof**2)
    res = _result(best.theta, best.resid, best.amps, best.jac, hs, unit, unresolved, widen,
                  n=pb.x_fit.shape[0], real=pb.real)
    skip = unresolved if _late(deadline) else None
    return _without_ground_paths(pb, best, res, unit, skip)


def _checked(samples, w, sensor_height, max_spread) -> tuple[np.ndarray, float, float]:
    """The checked frame average (N,) of ``samples``, the sensor height and the spread."""
    if not isinstance(w, FMCW):
        raise ValidationError(f"waveform must be an FMCW, got {type(w).__name__}")
    x = integrate_frames(samples)
    if x.shape[-1] != w.samples_per_chirp:
        raise ValidationError(
            f"samples have {x.shape[-1]} per chirp; the waveform has {w.samples_per_chirp}"
        )
    check_kind(x, w)
    if not np.isfinite(x).all():  # finite samples whose average overflows
        raise ValidationError("the frame average of samples must be finite")
    hs = float(as_height("sensor_height", sensor_height))
    return x, hs, float(as_float("max_spread", max_spread, positive=True))


def _no_targets(hs: float) -> HeightResult:
    return _result(np.zeros(0), np.zeros(0), np.zeros((0, 3), complex), None, hs, 1.0,
                   np.zeros(0, bool), np.zeros(0))


def refit_multipath(samples: object, waveform: FMCW, *, sensor_height: float, direct: object,
                    indirect: object, max_spread: float = 1.0,
                    others: tuple | None = None) -> HeightResult:
    """The exact fit of known targets, started at their echoes: nothing detected or searched.

    For samples that hold the targets another fit found (:func:`height_finder` on one
    channel) with more gain, such as a MIMO radar's level channels summed towards one of
    them: every target is started on the grid near its ``direct`` range ``AB`` (the others
    at theirs, ground paths ``ACB``; metres, (T,)) and all are fitted jointly, their
    sigmas the fit's with the cost's profile along each spread; a target near what the fit
    cannot explain is ``unresolved``. The number of
    targets and which echoes are whose are the starts': rival hypotheses the first fit
    weighed are not weighed again. ``others``, ``(AB, ACB)`` arrays of objects whose echoes
    were projected out of ``samples``: a misfit at their paths leaves the targets resolved.
    """
    w = waveform
    x, hs, spread = _checked(samples, w, sensor_height, max_spread)
    r1 = np.asarray(as_float("direct", direct, positive=True), float).reshape(-1)
    r2 = np.asarray(as_float("indirect", indirect, positive=True), float).reshape(-1)
    if r1.shape != r2.shape or not (r2 >= r1).all():
        raise ValidationError("indirect must hold one path >= its direct range per target")
    if r1.size == 0:
        return _no_targets(hs)
    pb, unit, _ = _problem(x, w, hs, spread, None, DETECT_MIN_RANGE, None)
    # each target started afresh on the grid near its direct range, against the others'
    # fits (the first fit's optimum may be a basin the better data leave), then polished
    best = pb.start(r1.copy(), r1.copy(), np.minimum(r2 - r1, spread), None)
    if others is not None:
        others = tuple(np.asarray(o, float).reshape(-1) for o in others)
    return _finish(pb, best, np.zeros(best.t_n), unit, others)


def _fit_targets(
    xs: np.ndarray, w: FMCW, hs: float, guess: np.ndarray, spread: float, a_ref: float | None,
    *, r_min: float = 0.0, thr: float | None = None, groups: list | None = None,
    deadline: float | None = None,
) -> HeightResult:
    """:func:`fit_multipath` of validated arguments, with the number of targets chosen.

    ``a_ref`` is :func:`detect`'s (the same profile of the same scaled samples, for a
    complex beat), or None: computed here; ``thr`` its detection threshold (power of the
    scaled samples' Hann profile; None: the detector's level on these samples), ``groups``
    its peak groups (None: one group a guess), ``r_min`` its minimum range.

    First one target a group, fitted jointly. Where that fit leaves more than the noise
    explains (:data:`MISFIT_RATIO`), every group is searched: every set of up to three
    targets started from its strongest peaks or placing their echoes on its peaks, chosen
    by Rissanen's MDL criterion, then the best less each of its targets (backward
    elimination). Where rival hypotheses explain the data about as well
    (:data:`AMBIGUITY_MDL`) but disagree, the group's height sigma is widened by the
    disagreement; where they disagree on the number of objects the group is
    ``unresolved`` (sigma infinite), as are targets near what the final fit cannot explain
    (no height is vouched for).
    """
    if guess.size == 0:
        return _no_targets(hs)
    pb, unit, found = _problem(xs, w, hs, spread, a_ref, r_min, None if groups is None else thr)
    if groups is None:  # fit_multipath: the detector's groups, on the same samples
        # each guess with the detected group of its peak (a guess nothing was found at:
        # a group of itself)
        groups = []
        for g in guess.tolist():
            near = [gr for gr in found if any(abs(r - g) <= 1e-9 for r, _ in gr)]
            groups.append(near[0] if near else [(g, 1.0)])
    xs, a_ref = pb.xs, pb.a_ref
    best = pb.fit(*_initial(xs, w, guess, spread, a_ref))
    members = list(range(guess.size))  # the group each target came from (-1: the residual)
    widen = np.zeros(best.t_n)  # extra height sigma: the rivals' disagreement, metres
    if pb.misfit(best):
        for gi, peaks in enumerate(groups):
            if _late(deadline):  # the budget ran out: the group's fit is not vouched for
                widen[np.array([m == gi for m in members], bool)] = np.inf
                continue
            kept = [t for t in range(best.t_n) if members[t] != gi]
            best, members, rivals, complete = _search_group(pb, best, members, gi, peaks,
                                                            deadline)
            # the other groups' targets come first, in their order (see _search_group)
            widen = np.concatenate((widen[kept], np.zeros(best.t_n - len(kept))))
            mine = np.array([m == gi for m in members], bool)
            if rivals:
                # a joint fit couples the group's targets: where the rivals move one, the
                # others' attribution of the echoes is in doubt too, so all get the largest
                widen[mine] = _disagreement(best, members, gi, rivals, hs).max()
            if not complete:  # a search cut short vouches for no height of the group
                widen[mine] = np.inf
        # each searched target's other placements of its echoes against the others' fits:
        # the search's rivals are the optima it reached, not every one the data allow
        for t in range(best.t_n):
            widen[t] = np.inf if _late(deadline) else max(widen[t], _echo_doubt(pb, best, t))
    return _finish(pb, best, widen, unit, deadline=deadline)


def _result(theta, resid, amps, jac, hs, unit, unresolved, widen, *, n=0, real=False):
    """The :class:`HeightResult` of a fit: exact heights, their sigmas, each status."""
    t_n = unresolved.size
    if t_n == 0:
        empty = frozen(np.zeros(0))
        return HeightResult(empty, empty, empty, empty, empty,
                            frozen(np.zeros((0, 3), complex)), frozen(np.zeros(0, np.int64)),
                            "exact")
    r1, dr = theta[:t_n], theta[t_n : 2 * t_n]
    n_lin = 6 * t_n  # real linear parameters
    dof = max((n if real else 2 * n) - theta.size - n_lin, 1)
    s2 = float(np.vdot(resid, resid).real) / dof
    cov = covariance(jac, s2)
    acb = r1 + dr
    h = _exact_height(r1, acb, hs)
    gd = _ground_distance(r1, h, hs)
    # echoes no point above flat ground returns (|h - h_s| > AB: no real ground distance)
    # fit the data only as a model with no geometry: no height is vouched for
    unresolved = unresolved | ~np.isfinite(gd)
    widen = np.where(np.isfinite(gd), widen, np.inf)
    # height_gradient's (g_AB, g_ACB) = (-AB, ACB) / (2 h_s); (AB, ACB) = (r1, r1 + dr):
    # d h / d(r1, dr) = (g_AB + g_ACB, g_ACB); target t's block of cov is rows and columns
    # t and t_n + t (theta has 2 t_n): diagonals of cov, all targets at once
    g1 = acb / (2 * hs)
    g0 = -r1 / (2 * hs) + g1
    diag = np.diagonal(cov)
    c00, c11 = diag[:t_n], diag[t_n:]
    c01, c10 = np.diagonal(cov, t_n), np.diagonal(cov, -t_n)
    with np.errstate(invalid="ignore", over="ignore"):  # non-finite blocks: NaN, not merged
        var = g0 * (c00 * g0 + c01 * g1) + g1 * (c10 * g0 + c11 * g1)
        finite = np.isfinite(c00) & np.isfinite(c01) & np.isfinite(c10) & np.isfinite(c11)
        h_std = np.where(finite, np.sqrt(np.maximum(var, 0.0) + widen**2), np.nan)
        merged = np.isfinite(c11) & (dr < 0.1 * np.sqrt(np.maximum(c11, 0.0)))
    status = np.where(merged, int(HeightStatus.MERGED), int(HeightStatus.OK))
    status = np.where(unresolved, int(HeightStatus.UNRESOLVED), status)
    order = np.argsort(r1, kind="stable")  # nearest first
    return HeightResult(
        direct=frozen(r1[order]),
        indirect=frozen(acb[order]),
        height=frozen(h[order]),
        height_std=frozen(h_std[order]),
        ground_distance=frozen(gd[order]),
        amplitudes=frozen((amps.reshape(t_n, 3) * unit)[order]),
        status=frozen(status.astype(np.int64)[order]),
        method="exact",
    )


def height_finder(
    samples: object,
    waveform: FMCW,
    *,
    sensor_height: float,
    min_range: float = 0.4,
    pfa: float = 1e-4,
    max_spread: float = 1.0,
    budget: float | None = None,
) -> HeightResult:
    """Find targets and their heights: detect, fit three-echo patterns, exact geometry.

    Parameters
    ----------
    samples : array_like, shape (..., samples_per_chirp)
        Beat samples of one channel; every leading axis (frames, chirps) is integrated.
    waveform : FMCW
    sensor_height : float
        ``h_s`` above the ground, metres (see :func:`calibrate_sensor_height`).
    min_range, pfa, max_spread
        As :func:`detect_targets` and :func:`fit_multipath`.
    budget : float, optional
        Seconds the search may take (None: no limit). Groups of echoes, nearest first,
        are searched while it lasts; the targets of a group whose search or doubt check
        did not start in time keep their first fit as ``unresolved`` (no height vouched
        for). The work already started finishes, so a call may run past it by one group.

    Returns
    -------
    HeightResult
        One entry per detected target, nearest first.

    Examples
    --------
    >>> import numpy as np
    >>> from radarloc.multipath import height_finder
    >>> from radarloc.simulation import Scene, Sensor, Scatterers, GroundPlane, fmcw_beat
    >>> from radarloc.waveform import FMCW
    >>> w = FMCW(carrier=77e9, bandwidth=3e9, chirp_duration=64e-6,
    ...          samples_per_chirp=256, sample_rate=4e6)
    >>> scene = Scene([Sensor((0, 0, 0.56))], Scatterers.point((0, 3.0, 0.9)),
    ...               ground=GroundPlane())
    >>> data = fmcw_beat(scene, w, frames=16, snr_db=20, rng=0)
    >>> r = height_finder(data.samples[:, 0], w, sensor_height=0.56)
    >>> abs(float(r.height[0]) - 0.9) < 0.01
    True
    """
    w = waveform
    x, hs, spread = _checked(samples, w, sensor_height, max_spread)
    q = float(as_float("pfa", pfa))
    if not 0 < q < 1:
        raise ValidationError(f"pfa={pfa!r} must lie in (0, 1)")
    # detect_targets, then fit_multipath: their checks made here once, the profile's peak
    # passed on (a complex beat's fit compares amplitudes with the same profile)
    r_min = float(as_float("min_range", min_range, nonnegative=True))
    deadline = None
    if budget is not None:
        deadline = time.perf_counter() + float(as_float("budget", budget, nonnegative=True))
    guess, a_ref, thr, groups = detect(x, w, r_min, q, spread, DETECT_DYN_DB,
                                       with_threshold=True)
    return _fit_targets(x, w, hs, guess, spread, a_ref if w.complex_beat else None,
                        r_min=r_min, thr=thr, groups=groups, deadline=deadline)
