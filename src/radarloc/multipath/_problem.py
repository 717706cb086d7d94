"""The multipath fit's shared problem: one call's data, a fit of T targets, its starts.

:class:`_Problem` holds what every fit of one :func:`~radarloc.multipath.fit.height_finder`
call shares (the scaled samples, noise, detection threshold, sensor height); :class:`_Fit`
is one joint variable-projection fit of its targets with what the order selection needs
(cost, MDL, whether the echoes are credible); :func:`_initial` the grid starts. The search
over hypotheses is :mod:`._search`, the uncertainty of its answer :mod:`._uncertainty`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .._signal import unit_peak
from ..waveform import FMCW
from .detect import hann_power, peak_groups, profile, threshold
from .grid import grid_init
from .model import fit, project_out
from .two_ray import _exact_height, _ground_distance

#: Targets whose spread is this many cells or more have amplitudes firm enough for
#: :func:`_credible_mix`.
FIRM_CELLS = 2.0


def _credible_mix(a: list, floor: float) -> bool:
    """Echo amplitudes (direct, mixed, double) one point over flat ground can return.

    Two rays give ``|a_mid|^2 = 4 |a_direct| |a_double|`` with one antenna pattern; where
    the transmit and receive patterns differ the mixed echo is stronger (by
    ``((r + 1/r) / 2)^2``, ``r^2`` the ratio of the two legs' pattern products), so a factor
    10 in power is allowed: a pattern ratio of about 15 dB. And the double echo is no more
    than ten times the direct one (``|beta| <= 1``; the same allowance for patterns). Each
    amplitude may be ``floor`` larger (its noise). A strong mixed echo without its double
    or its direct one is a target placed on the echoes of others: the search ranks such
    fits after the rest (:func:`_rank`), where they still count as rivals.
    """
    a0, a1, a2 = (abs(v) for v in a)
    return a1 * a1 <= 10 * 4 * (a0 + floor) * (a2 + floor) and a2 <= 10 * (a0 + floor)


def _physical(ab: np.ndarray, dr: np.ndarray, hs: float) -> np.ndarray:
    """Echoes ``(AB, AB + dr)`` a point above flat ground returns: a real ground distance."""
    return np.isfinite(_ground_distance(ab, _exact_height(ab, ab + dr, hs), hs))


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


#: The detector's settings :func:`fit_multipath` takes for its own view of the peaks (those
#: of :func:`detect_targets`' defaults).
DETECT_MIN_RANGE = 0.4


DETECT_PFA = 1e-4


DETECT_DYN_DB = 30.0


#: A fit whose residual energy exceeds the noise the data show by this factor (more than
#: the noise estimate's and the residual's own scatter allow, ~10 % each at N = 256) does
#: not explain the data: it looks for another target, and failing that says "unresolved".
MISFIT_RATIO = 1.25


def _noise_variance(xs: np.ndarray, real: bool) -> float:
    """Noise power per real degree of freedom, from the data alone.

    The median of the Hann-windowed, unpadded periodogram over ``ln 2`` (exponential noise
    power has median ``sigma^2 ln 2``): the echoes' few bins barely move it, and the window's
    low sidelobes keep their leakage out of the other bins.
    """
    n = xs.shape[0]
    win = np.hanning(n + 1)[:n] if n > 1 else np.ones(1)
    p = np.abs(np.fft.fft(xs * win)) ** 2 / float((win**2).sum())
    if real:
        p = p[1 : (n + 1) // 2]  # one side of a real signal's spectrum
    var = float(np.median(p)) / math.log(2.0) if p.size else 0.0
    return var if real else 0.5 * var  # complex: sigma^2 per complex sample, halved


@dataclass(frozen=True, eq=False)
class _Fit:
    """One joint fit of ``t_n`` targets and what the order selection needs of it.

    ``theta`` (2T,) the ranges ``AB`` then the spreads ``ACB - AB``, ``amps`` (3T,) the
    echoes' amplitudes, ``resid`` and ``jac`` the fit's residual and Jacobian; ``cost`` its
    residual energy, ``dof`` the real degrees of freedom left, ``mdl`` Rissanen's
    criterion, ``credible`` whether every target's echoes are a point's above flat ground.
    Made by :meth:`_Problem.fit`.
    """

    theta: np.ndarray
    amps: np.ndarray
    resid: np.ndarray
    jac: np.ndarray
    t_n: int
    cost: float
    dof: int
    mdl: float
    credible: bool

    def starts(self) -> tuple[np.ndarray, np.ndarray]:
        return self.theta[: self.t_n].copy(), self.theta[self.t_n :].copy()


def _joint_fit(w, x_fit, start, t_n, spread, real, a_ref, hs, floor) -> _Fit:
    """The joint fit of ``t_n`` targets from ``start`` and its order-selection figures."""
    theta, amps, resid, jac = fit(w, x_fit, start, t_n, spread, real)
    alist = amps.tolist()
    if not all(_plausible(alist[3 * t : 3 * t + 3], a_ref) for t in range(t_n)):
        # the joint fit slid into near-cancelling echoes: keep the start
        theta, amps, resid, jac = fit(w, x_fit, start, t_n, spread, real, max_iter=0)
    cost = float(np.vdot(resid, resid).real)
    n_real = x_fit.shape[0] * (1 if real else 2)
    dof = max(n_real - 8 * t_n, 1)  # two ranges and three complex amplitudes each
    # the order criterion (Rissanen's MDL, as for sinusoids in spectral.order): the
    # log-likelihood of white Gaussian noise, 3/2 ln N per range, 1/2 ln N per real
    # amplitude parameter (2 * (2 * 3/2 + 6 * 1/2) = 12 ln N a target)
    n = x_fit.shape[0]
    mdl = n_real * math.log(max(cost, 1e-300) / n_real) + 12.0 * t_n * math.log(n)
    # every target's echoes those of a point above flat ground (|h - h_s| <= AB: a
    # mixed echo taken for a double one can fit about as well at twice the true spread,
    # past what the geometry allows), and none a mixed echo its direct and double ones
    # cannot have made (:func:`_credible_mix`)
    r1, dr = theta[:t_n], theta[t_n:]
    credible = bool(_physical(r1, dr, hs).all()) and all(
        _credible_mix(alist[3 * t : 3 * t + 3], floor)
        for t in range(t_n) if dr[t] >= FIRM_CELLS * w.range_resolution
    )
    return _Fit(theta, amps, resid, jac, t_n, cost, dof, mdl, credible)


def _initial(xs, w, guess, spread, a_ref, r1=None, dr=None, only=None):
    """Grid starts ``(AB, ACB - AB)`` of each target, each against the others' models.

    ``r1``, ``dr`` hold the others' current values where only the targets ``only`` (all
    by default) are to be started afresh from their ``guess``.
    """
    t_n = guess.size
    r1 = guess.copy() if r1 is None else r1
    dr = np.zeros(t_n) if dr is None else dr
    todo = range(t_n) if only is None else only
    # a second pass re-initialises each target against the others' first estimates; targets
    # whose echo groups lie more than 4 resolution cells apart barely interact (the joint
    # fit removes what remains), so one pass does
    srt = sorted(r1.tolist())
    gap = min((b - a for a, b in zip(srt[:-1], srt[1:], strict=True)), default=np.inf)
    apart = t_n == 1 or gap > spread + 4 * w.range_resolution
    for _sweep in range(1 if apart else 2):
        for t in todo:
            others = [k for k in range(t_n) if k != t]
            # the residual of the others' projection (the VP evaluation: compiled)
            y = project_out(w, xs, r1[others], dr[others]) if others else xs
            # the refined starts' own projected costs and amplitudes: plausible starts first
            # (two-ray amplitude pattern), then by cost
            starts, cost, amps = grid_init(y, w, guess[t], spread)
            alist, clist = amps.tolist(), cost.tolist()  # a few numbers: Python's
            scored = [(not _plausible(alist[i], a_ref), clist[i], i) for i in range(len(clist))]
            r1[t], dr[t] = starts[min(scored)[2]]
    return r1, dr


def _residual_peak(resid, w, r_min, thr) -> float | None:
    """Range of the residual's strongest peak above ``thr`` (the detector's profile)."""
    spec, ranges, _ = profile(resid, w, r_min)
    k = int(np.argmax(spec))
    return float(ranges[k]) if spec[k] > thr else None


#: Rounds of block-coordinate polishing a multi-target fit may take (:meth:`_Problem.start`).
POLISH_ROUNDS = 3


class _Problem:
    """The data and settings every fit of one call shares."""

    def __init__(self, *, w, xs, x_fit, spread, real, a_ref, noise, r_min, thr, hs):
        self.w, self.xs, self.x_fit, self.spread, self.real = w, xs, x_fit, spread, real
        self.a_ref, self.noise, self.r_min, self.thr, self.hs = a_ref, noise, r_min, thr, hs
        # the standard deviation of a fitted echo amplitude in noise alone
        self.floor = math.sqrt(2.0 * noise / x_fit.shape[0])

    def fit(self, r1, dr) -> _Fit:
        return _joint_fit(self.w, self.x_fit, np.concatenate((r1, dr)), r1.size, self.spread,
                          self.real, self.a_ref, self.hs, self.floor)

    def start(self, guess, r1, dr, only) -> _Fit:
        """Start targets ``only`` from ``guess``, fit, then polish by block coordinates.

        Each polishing round starts every target afresh from the grid against the others'
        fitted models and refits (the joint LM alone can stay in a valley two targets'
        interleaved echoes make); rounds repeat while they lower the cost.
        """
        r1, dr = _initial(self.xs, self.w, guess, self.spread, self.a_ref, r1.copy(),
                          dr.copy(), only)
        f = self.fit(r1, dr)
        if f.t_n < 2:
            return f
        for _ in range(POLISH_ROUNDS):
            if not self.misfit(f):
                break
            r1, dr = f.starts()
            r1, dr = _initial(self.xs, self.w, r1.copy(), self.spread, self.a_ref, r1, dr)
            g = self.fit(r1, dr)
            if not g.cost < f.cost * (1 - 1e-9):
                break
            f = g
        return f

    def misfit(self, f: _Fit) -> bool:
        return f.cost > MISFIT_RATIO * self.noise * f.dof


def _problem(xs, w: FMCW, hs: float, spread: float, a_ref, r_min: float, thr):
    """The fit's problem of validated samples ``xs`` (N,): ``(problem, unit, groups)``.

    Fitted at a peak magnitude of 1 (ranges and heights are scale-invariant; powers of
    samples near the float range's ends would overflow), amplitudes scaled back by
    ``unit``; ``a_ref`` and ``thr`` as :func:`_fit_targets` (None: computed here, ``groups``
    then the detector's peak groups on these samples, else empty).
    """
    n = xs.shape[0]
    real = not w.complex_beat
    xs, scale = unit_peak(xs[None, :])
    xs, unit = xs[0], float(scale[0])
    x_fit = xs.astype(np.float64 if real else np.complex128)
    noise = _noise_variance(x_fit, real)
    if real:
        # grid search on the analytic signal (each real echo Re(A e) -> about the tone A e);
        # the final fit uses the exact real model
        spec = np.fft.fft(xs.astype(float))
        spec[n // 2 + 1 :] = 0.0
        spec[1 : (n + 1) // 2] *= 2.0
        xs = np.fft.ifft(spec)
    xs = xs.astype(np.complex128)
    if a_ref is None:
        a_ref = math.sqrt(float(hann_power(xs, 4 * n).max()))
    found = []
    if thr is None:  # the detector's, on the same samples
        spec, ranges, _ = profile(x_fit, w, r_min)
        thr = threshold(spec, DETECT_PFA, DETECT_DYN_DB)
        found = peak_groups(spec, ranges, thr, spread) if thr is not None else []
        thr = np.inf if thr is None else thr
    pb = _Problem(w=w, xs=xs, x_fit=x_fit, spread=spread, real=real, a_ref=a_ref, noise=noise,
                  r_min=r_min, thr=thr, hs=hs)
    return pb, unit, found


def _late(deadline: float | None) -> bool:
    """Whether ``deadline`` (a :func:`time.perf_counter` time; None: none) has passed."""
    return deadline is not None and time.perf_counter() > deadline
