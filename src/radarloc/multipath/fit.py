"""Model-based multipath height: fit the three-echo pattern, exact flat-ground geometry.

Each target contributes ``a_1 e(AB) + a_2 e((AB + ACB)/2) + a_3 e(ACB)`` to the beat
signal, ``e(r)`` the beat tone of range ``r``; the amplitudes are free (unknown ground
reflection, antenna pattern and RCS), the two ranges per target are fitted jointly by
variable projection (:mod:`radarloc.multipath.model`) from the best starts of a grid
(:mod:`radarloc.multipath.grid`) for the targets the detector found
(:mod:`radarloc.multipath.detect`), and the height follows exactly from
``ACB^2 - AB^2 = 4 h_s h_t``.
"""

from __future__ import annotations

import math

import numpy as np

from .._signal import unit_peak
from .._validation import as_float, frozen
from ..errors import ValidationError
from ..results import HeightResult, HeightStatus
from ..waveform import FMCW
from .detect import check_kind, detect, detect_targets, hann_power
from .finder import integrate_frames
from .geometry import _exact_height, _ground_distance
from .grid import grid_init
from .model import covariance, fit, vp_eval

__all__ = ["fit_multipath", "height_finder", "detect_targets"]


def _plausible(a: object, a_ref: float) -> bool:
    """Two-ray sanity of one target's (direct, mixed, double) amplitudes.

    No echo may exceed ``30 a_ref`` (``a_ref`` the strongest peak of the windowed profile):
    such echoes cancel each other, fitting noise with near-coincident tones. (Real echoes
    can exceed ``a_ref`` several times where the direct and ground paths interfere
    destructively, so the bound is loose.) And the mixed echo may not be much
    weaker than the two-ray model's ``|a_mid|^2 = 4 |a_direct| |a_double|`` predicts (a
    factor 10 in power is allowed for antenna patterns and noise): that pattern is a fit
    shifted by one echo.
    """
    a0, a1, a2 = map(abs, a.tolist() if isinstance(a, np.ndarray) else a)  # no numpy arithmetic
    lim = 30 * a_ref
    if a0 > lim or a1 > lim or a2 > lim:  # a NaN fails the test below
        return False
    return bool(a1**2 >= 0.1 * 4 * a0 * a2)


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
    hs = float(as_float("sensor_height", sensor_height, positive=True))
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
    return _fit_targets(xs, w, hs, guess, spread, None)


def _fit_targets(
    xs: np.ndarray, w: FMCW, hs: float, guess: np.ndarray, spread: float, a_ref: float | None
) -> HeightResult:
    """:func:`fit_multipath` of validated arguments.

    ``a_ref`` is :func:`_detect`'s (the same profile of the same scaled samples, for a
    complex beat), or None: computed here.
    """
    n = xs.shape[0]
    real = not w.complex_beat
    # fitted at a peak magnitude of 1 (ranges and heights are scale-invariant; powers of
    # samples near the float range's ends would overflow), amplitudes scaled back
    xs, scale = unit_peak(xs[None, :])
    xs, unit = xs[0], float(scale[0])
    x_fit = xs.astype(np.float64 if real else np.complex128)
    if real:
        # grid search on the analytic signal (each real echo Re(A e) -> about the tone A e);
        # the final fit uses the exact real model
        spec = np.fft.fft(xs.astype(float))
        spec[n // 2 + 1 :] = 0.0
        spec[1 : (n + 1) // 2] *= 2.0
        xs = np.fft.ifft(spec)
    xs = xs.astype(np.complex128)
    t_n = guess.size
    if t_n == 0:
        empty = frozen(np.zeros(0))
        return HeightResult(
            empty,
            empty,
            empty,
            empty,
            empty,
            frozen(np.zeros((0, 3), complex)),
            frozen(np.zeros(0, np.int64)),
            "exact",
        )
    r1 = guess.copy()
    dr = np.zeros(t_n)
    if a_ref is None:
        a_ref = math.sqrt(float(hann_power(xs, 4 * n).max()))
    # a second pass re-initialises each target against the others' first estimates; targets
    # whose echo groups lie more than 4 resolution cells apart barely interact (the joint
    # fit below removes what remains), so one pass does
    srt = sorted(guess.tolist())
    gap = min((b - a for a, b in zip(srt[:-1], srt[1:], strict=True)), default=np.inf)
    apart = t_n == 1 or gap > spread + 4 * w.range_resolution
    for _sweep in range(1 if apart else 2):
        for t in range(t_n):
            others = [k for k in range(t_n) if k != t]
            y = xs
            if others:
                # the residual of the others' projection (the VP evaluation: compiled)
                theta = np.concatenate((r1[others], dr[others]))[None, :]
                y = vp_eval(w, xs, theta, len(others), False, False)[2][0]
            # the refined starts' own projected costs and amplitudes: plausible starts first
            # (two-ray amplitude pattern), then by cost
            starts, cost, amps = grid_init(y, w, r1[t], spread)
            alist, clist = amps.tolist(), cost.tolist()  # a few numbers: Python's
            scored = [(not _plausible(alist[i], a_ref), clist[i], i) for i in range(len(clist))]
            r1[t], dr[t] = starts[min(scored)[2]]

    start = np.concatenate((r1, dr))
    theta, amps, resid, jac = fit(w, x_fit, start, t_n, spread, real)
    alist = amps.tolist()
    if not all(_plausible(alist[3 * t : 3 * t + 3], a_ref) for t in range(t_n)):
        # the joint fit slid into near-cancelling echoes: keep the grid start
        theta, amps, resid, jac = fit(w, x_fit, start, t_n, spread, real, max_iter=0)
    r1, dr = theta[:t_n], theta[t_n : 2 * t_n]
    n_lin = 6 * t_n  # real linear parameters
    dof = max((n if real else 2 * n) - theta.size - n_lin, 1)
    s2 = float(np.vdot(resid, resid).real) / dof
    cov = covariance(jac, s2)
    acb = r1 + dr
    h = _exact_height(r1, acb, hs)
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
        h_std = np.where(finite, np.sqrt(np.maximum(var, 0.0)), np.nan)
        merged = np.isfinite(c11) & (dr < 0.1 * np.sqrt(np.maximum(c11, 0.0)))
    status = np.where(merged, int(HeightStatus.MERGED), int(HeightStatus.OK))
    return HeightResult(
        direct=frozen(r1),
        indirect=frozen(acb),
        height=frozen(h),
        height_std=frozen(h_std),
        ground_distance=frozen(_ground_distance(r1, h, hs)),
        amplitudes=frozen(amps.reshape(t_n, 3) * unit),
        status=frozen(status.astype(np.int64)),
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
    hs = float(as_float("sensor_height", sensor_height, positive=True))
    spread = float(as_float("max_spread", max_spread, positive=True))
    q = float(as_float("pfa", pfa))
    if not 0 < q < 1:
        raise ValidationError(f"pfa={pfa!r} must lie in (0, 1)")
    # detect_targets, then fit_multipath: their checks made here once, the profile's peak
    # passed on (a complex beat's fit compares amplitudes with the same profile)
    r_min = float(as_float("min_range", min_range, nonnegative=True))
    guess, a_ref = detect(x, w, r_min, q, spread, 30.0)
    return _fit_targets(x, w, hs, guess, spread, a_ref if w.complex_beat else None)
