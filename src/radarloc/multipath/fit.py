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

import itertools
import math
import time

import numpy as np

from .._signal import unit_peak
from .._validation import as_float, frozen
from ..errors import ValidationError
from ..results import HeightResult, HeightStatus
from ..waveform import FMCW
from .detect import (
    check_kind,
    detect,
    detect_targets,
    hann_power,
    peak_groups,
    profile,
    threshold,
)
from .finder import integrate_frames
from .geometry import _exact_height, _ground_distance, as_height
from .grid import grid_init
from .model import covariance, fit, vp_eval

__all__ = ["fit_multipath", "height_finder", "detect_targets"]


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


class _Fit:
    """One joint fit of ``t_n`` targets and what the order selection needs of it."""

    def __init__(self, w, x_fit, start, t_n, spread, real, a_ref, hs, floor):
        theta, amps, resid, jac = fit(w, x_fit, start, t_n, spread, real)
        alist = amps.tolist()
        if not all(_plausible(alist[3 * t : 3 * t + 3], a_ref) for t in range(t_n)):
            # the joint fit slid into near-cancelling echoes: keep the start
            theta, amps, resid, jac = fit(w, x_fit, start, t_n, spread, real, max_iter=0)
        self.theta, self.amps, self.resid, self.jac, self.t_n = theta, amps, resid, jac, t_n
        self.cost = float(np.vdot(resid, resid).real)
        n_real = x_fit.shape[0] * (1 if real else 2)
        self.dof = max(n_real - 8 * t_n, 1)  # two ranges and three complex amplitudes each
        # the order criterion (Rissanen's MDL, as for sinusoids in spectral.order): the
        # log-likelihood of white Gaussian noise, 3/2 ln N per range, 1/2 ln N per real
        # amplitude parameter (2 * (2 * 3/2 + 6 * 1/2) = 12 ln N a target)
        n = x_fit.shape[0]
        self.mdl = n_real * math.log(max(self.cost, 1e-300) / n_real) + 12.0 * t_n * math.log(n)
        # every target's echoes those of a point above flat ground (|h - h_s| <= AB: a
        # mixed echo taken for a double one can fit about as well at twice the true spread,
        # past what the geometry allows), and none a mixed echo its direct and double ones
        # cannot have made (:func:`_credible_mix`)
        r1, dr = theta[:t_n], theta[t_n:]
        self.credible = bool(_physical(r1, dr, hs).all()) and all(
            _credible_mix(alist[3 * t : 3 * t + 3], floor)
            for t in range(t_n) if dr[t] >= FIRM_CELLS * w.range_resolution
        )

    def starts(self) -> tuple[np.ndarray, np.ndarray]:
        return self.theta[: self.t_n].copy(), self.theta[self.t_n :].copy()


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
            y = xs
            if others:
                # the residual of the others' projection (the VP evaluation: compiled)
                theta = np.concatenate((r1[others], dr[others]))[None, :]
                y = vp_eval(w, xs, theta, len(others), False, False)[2][0]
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


#: Peaks of a group tried as the echoes targets are started from (the strongest).
SEARCH_PEAKS = 5
#: Echo-placing starts (:func:`_echo_starts`) refined per number of targets.
ECHO_STARTS = 24
#: Peaks more than this far below their group's strongest are not started from (dB).
PEAK_RANGE_DB = 25.0
#: Targets a group's search considers at most.
SEARCH_TARGETS = 3
#: Rival solutions whose heights agree within this (metres) are the same solution.
SAME_HEIGHT = 0.01
#: Rounds of block-coordinate polishing a multi-target fit may take (:meth:`_Problem.start`).
POLISH_ROUNDS = 3
#: Hypotheses whose MDL criteria lie within this of the best explain the data about as well
#: (a likelihood ratio of e^(10/2), ~150): where they disagree, the group is unresolved.
AMBIGUITY_MDL = 10.0


class _Problem:
    """The data and settings every fit of one call shares."""

    def __init__(self, w, xs, x_fit, spread, real, a_ref, noise, r_min, thr, hs):
        self.w, self.xs, self.x_fit, self.spread, self.real = w, xs, x_fit, spread, real
        self.a_ref, self.noise, self.r_min, self.thr, self.hs = a_ref, noise, r_min, thr, hs
        # the standard deviation of a fitted echo amplitude in noise alone
        self.floor = math.sqrt(2.0 * noise / x_fit.shape[0])

    def fit(self, r1, dr) -> _Fit:
        return _Fit(self.w, self.x_fit, np.concatenate((r1, dr)), r1.size, self.spread,
                    self.real, self.a_ref, self.hs, self.floor)  # fmt: skip

    def start(self, guess, r1, dr, only) -> _Fit:
        """Start targets ``only`` from ``guess``, fit, then polish by block coordinates.

        Each polishing round starts every target afresh from the grid against the others'
        fitted models and refits (the joint LM alone can stay in a valley two targets'
        interleaved echoes make); rounds repeat while they lower the cost.
        """
        r1, dr = _initial(self.xs, self.w, guess, self.spread, self.a_ref, r1.copy(),
                          dr.copy(), only)  # fmt: skip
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


def _search_group(pb: _Problem, best: _Fit, members: list, gi: int, peaks: list,
                  deadline: float | None = None):  # fmt: skip
    """Every set of up to :data:`SEARCH_TARGETS` targets started from a group's peaks.

    The other groups' targets stay (refitted jointly), first and in their order. Returns
    ``(fit, members, rivals, complete)``: the best hypothesis by MDL, the others within
    :data:`AMBIGUITY_MDL` of it, and whether every stage ran before ``deadline`` (a
    :func:`time.perf_counter` time; None: none): a search cut short has not weighed the
    hypotheses that might rival its best.
    """
    r1, dr = best.starts()
    keep = [t for t in range(best.t_n) if members[t] != gi]
    # the strongest peaks, not those far below them (sidelobes, noise)
    top = peaks[0][1]
    cands = [r for r, q in peaks[:SEARCH_PEAKS] if q >= top * 10 ** (-PEAK_RANGE_DB / 10)]
    tried = []
    for k in range(1, min(SEARCH_TARGETS, len(cands)) + 1):
        m_k = [members[t] for t in keep] + [gi] * k
        for combo in itertools.combinations(cands, k):
            if tried and _late(deadline):
                break
            g = np.concatenate((r1[keep], combo))
            f = pb.start(g, g.copy(), np.concatenate((dr[keep], np.zeros(k))),
                         range(len(keep), len(keep) + k))  # fmt: skip
            tried.append((f.mdl, f, m_k))
        if k <= 2 and not _late(deadline):
            tried += _echo_fits(pb, r1[keep], dr[keep], sorted(cands), k, m_k, NEAR_CELLS,
                                deadline)  # fmt: skip
    tried.sort(key=_rank)
    if _late(deadline):
        return tried[0][1], tried[0][2], [], False
    # backward elimination: the best hypothesis less each of its targets, polished. A
    # search that missed the optimum of k targets often fits k + 1 instead, one of them
    # taking up what the misplaced others leave; dropping it lets the rest settle
    f0, m0 = tried[0][1], tried[0][2]
    mine = [t for t in range(f0.t_n) if m0[t] == gi]
    if len(mine) > 1 and not _late(deadline):
        r1b, drb = f0.starts()
        for t in mine:
            rest = [u for u in range(f0.t_n) if u != t]
            f = pb.start(r1b[rest], r1b[rest], drb[rest], ())
            tried.append((f.mdl, f, [m0[u] for u in rest]))
        tried.sort(key=_rank)
    # echo roles: a target's mixed echo (half its spread) taken for its double one or its
    # direct one, or the reverse, is a local optimum of its own; the best with each
    # target's echoes moved one role: the spread halved or doubled, its direct echo where
    # its mixed one was (the double kept) or its mixed one where its direct one was
    f0, m0 = tried[0][1], tried[0][2]
    r1b, drb = f0.starts()
    for t in (t for t in range(f0.t_n) if m0[t] == gi and not _late(deadline)):
        a, d = r1b[t], drb[t]
        for ab_t, dr_t in ((a, 0.5 * d), (a, 2.0 * d), (a + 0.5 * d, 0.5 * d), (a - d, 2.0 * d)):
            r1_t, dr_all = r1b.copy(), drb.copy()
            r1_t[t], dr_all[t] = ab_t, min(dr_t, pb.spread)
            f = pb.start(r1_t, r1_t.copy(), dr_all, ())
            tried.append((f.mdl, f, m0))
    tried.sort(key=_rank)
    if pb.misfit(tried[0][1]) and not _late(deadline):
        # nothing tried explains the data: the group's peaks are blends of echoes further
        # from them than a cell; echo placements half a cell apart, up to two cells below
        for k in range(1, min(2, len(cands)) + 1):
            m_k = [members[t] for t in keep] + [gi] * k
            tried += _echo_fits(pb, r1[keep], dr[keep], sorted(cands), k, m_k, WIDE_CELLS,
                                deadline)  # fmt: skip
        tried.sort(key=_rank)
    mdl0, f0, m0 = tried[0]
    # an impossible pattern that fits about as well, or better, still says the echoes'
    # attribution is in doubt (another credible one may fit as well, unfound): a rival
    rivals = [e for e in tried[1:] if e[0] < mdl0 + AMBIGUITY_MDL]
    return f0, m0, rivals, not _late(deadline)


#: Offsets (cells) of the direct echo from a peak that :func:`_echo_starts` places.
NEAR_CELLS = (-1.0, 0.0, 1.0)
#: The same where nothing else explains the data (:func:`_search_group`).
WIDE_CELLS = (-2.0, -1.5, -1.0, -0.5, 0.0, 0.5, 1.0)


def _rank(entry) -> tuple:
    """Sort key of a tried hypothesis ``(mdl, fit, members)``: credible ones first, by MDL."""
    return (not entry[1].credible, entry[0])


def _echo_fits(pb: _Problem, r1k, drk, peaks: list, k: int, members: list, offsets,
               deadline: float | None = None) -> list:  # fmt: skip
    """The hypotheses ``(mdl, fit, members)`` refined from :func:`_echo_starts`."""
    out = []
    for start in _echo_starts(pb, r1k, drk, peaks, k, offsets):
        if _late(deadline):
            break
        f = pb.fit(start[: start.size // 2], start[start.size // 2 :])
        out.append((f.mdl, f, members))
    return out


def _echo_starts(pb: _Problem, r1k, drk, peaks: list, k: int, offsets=NEAR_CELLS) -> list:
    """Starts of ``k`` targets that place their echoes on the group's peaks.

    Each target's three echoes lie at ``AB``, ``AB + dr/2`` and ``AB + dr``, so the nearest
    peak is the nearest target's direct echo and every other ``AB`` and ``dr`` follows from
    a peak: ``dr`` the distance to a later peak (its double echo) or twice it (its mixed
    one), or 0. Every such assignment is scored by its projected cost in one batched
    evaluation (the other groups' targets ``r1k``, ``drk`` in place); the
    :data:`ECHO_STARTS` cheapest are returned as full starts ``(AB..., dr...)``, to be refined.
    """
    p = [float(v) for v in peaks]
    lim = np.nextafter(1.5 * pb.spread, 0)
    cell = pb.w.range_resolution
    # a peak is often several echoes blended: each lies within a cell or so of it (offsets)
    near = sorted({round(q + d * cell, 9) for q in p for d in offsets})

    def spreads(ab):
        out = {0.0, cell, 2 * cell}
        for q in p:
            if q > ab:
                out |= {q - ab, 2 * (q - ab)}
        return sorted(v for v in out if v <= lim)

    rows = []
    first = [q for q in near if q <= p[0] + cell]  # the nearest target's direct echo
    for ab0 in first:
        for abs_ in itertools.combinations([q for q in near if q > ab0], k - 1):
            ab = (ab0, *abs_)
            for drs in itertools.product(*(spreads(a) for a in ab)):
                rows.append((*r1k, *ab, *drk, *drs))
        if len(rows) >= 4000:  # a bound on the batch (many peaks)
            break
    if not rows:
        return []
    theta = np.array(rows, float)
    t_n = r1k.size + k
    cost = vp_eval(pb.w, pb.xs, theta, t_n, False, False)[0]
    order = np.argsort(cost, kind="stable")[:ECHO_STARTS]
    # the grid's starts are for the analytic signal (a real beat's fit re-projects them)
    return [theta[i] for i in order]


def _disagreement(f: _Fit, members: list, gi: int, rivals: list, hs: float) -> np.ndarray:
    """Each target's largest height difference from the rivals' (metres; shape (T,)).

    A group's targets and a rival's are matched in order of range; the other groups'
    targets get 0. Infinite for the whole group where a rival has another number of
    targets in it: the data cannot even say how many objects are there.
    """
    out = np.zeros(f.t_n)

    def heights(g: _Fit, idx: list) -> np.ndarray:
        r1, dr = g.theta[: g.t_n][idx], g.theta[g.t_n :][idx]
        return _exact_height(r1, r1 + dr, hs)

    mine = sorted((t for t in range(f.t_n) if members[t] == gi), key=lambda t: f.theta[t])
    h0 = heights(f, mine)
    for _, g, m in rivals:
        theirs = sorted((t for t in range(g.t_n) if m[t] == gi), key=lambda t: g.theta[t])
        if len(theirs) != len(mine):
            out[mine] = np.inf
            return out
        out[mine] = np.maximum(out[mine], np.abs(h0 - heights(g, theirs)))
    return out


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
    return _Problem(w, xs, x_fit, spread, real, a_ref, noise, r_min, thr, hs), unit, found


def _finish(pb: _Problem, best: _Fit, widen: np.ndarray, unit: float,
            others: tuple | None = None, deadline: float | None = None,
            ) -> HeightResult:  # fmt: skip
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
                  n=pb.x_fit.shape[0], real=pb.real)  # fmt: skip
    skip = unresolved if _late(deadline) else None
    return _without_ground_paths(pb, best, res, unit, skip)


#: A target's ground paths are there when modelling it as one echo leaves this much more
#: misfit than its three, in units of the noise variance per real degree of freedom. A
#: lone echo (no ground paths) gives a chi-square of about five degrees of freedom, at most
#: about 15 over thousands of trials; ground paths as weak as the direct echo's noise floor
#: give thousands.
GROUND_EVIDENCE = 30.0


def _one_echo(pb: _Problem, best: _Fit, t: int) -> tuple[float, float, complex]:
    """Target ``t`` as one echo (its three paths at one range), the others as fitted.

    Returns ``(cost, range, amplitude)``: a search of the range over the target's paths
    and a cell and a half beyond, zoomed five times (to about 1e-5 of a cell).
    """
    t_n, cell = best.t_n, pb.w.range_resolution
    lo = best.theta[t] - 1.5 * cell
    hi = best.theta[t] + max(best.theta[t_n + t], 0.0) + 1.5 * cell
    for _ in range(5):
        grid = np.linspace(lo, hi, 41)
        th = np.repeat(best.theta[None, :], grid.size, axis=0)
        th[:, t], th[:, t_n + t] = grid, 0.0
        cost, amps = vp_eval(pb.w, pb.x_fit, th, t_n, pb.real, False)[:2]
        k = int(np.argmin(cost))
        step = grid[1] - grid[0]
        lo, hi = grid[k] - 2 * step, grid[k] + 2 * step
    return float(cost[k]), float(grid[k]), complex(amps[k, 3 * t : 3 * t + 3].sum())


def _without_ground_paths(pb: _Problem, best: _Fit, res: HeightResult, unit: float,
                          skip: np.ndarray | None = None):  # fmt: skip
    """``res`` with no height for the targets whose ground paths the data do not show.

    A height needs the mixed and double echoes: where one echo explains a target's data
    within :data:`GROUND_EVIDENCE` of its three, the target is that one echo, at its
    range (``direct`` = ``indirect``, ``ground_distance`` its slant range), height NaN,
    sigma infinite, status ``NO_INDIRECT``: no multipath height made from nothing.
    """
    # target t of the fit is row rank[t] of the result (sorted by direct range, as _result)
    rank = np.argsort(np.argsort(best.theta[: best.t_n], kind="stable"))
    lone = []
    for t in range(best.t_n):
        if skip is not None and skip[t]:  # (fit order: targets not checked)
            continue
        cost, r, a = _one_echo(pb, best, t)
        if (cost - best.cost) / max(pb.noise, 1e-300) < GROUND_EVIDENCE:
            lone.append((int(rank[t]), r, a))
    if not lone:
        return res
    mask = np.zeros(len(res), bool)
    d, amp = np.array(res.direct), np.zeros(len(res), complex)
    for i, r, a in lone:
        mask[i], d[i], amp[i] = True, r, a * unit
    return res.lone_echoes(mask, direct=d, amplitude=amp)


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
                   np.zeros(0, bool), np.zeros(0))  # fmt: skip


def refit_multipath(samples: object, waveform: FMCW, *, sensor_height: float, direct: object,
                    indirect: object, max_spread: float = 1.0,
                    others: tuple | None = None) -> HeightResult:  # fmt: skip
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
) -> HeightResult:  # fmt: skip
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
                                                            deadline)  # fmt: skip
            # the other groups' targets come first, in their order (see _search_group)
            widen = np.concatenate((widen[kept], np.zeros(best.t_n - len(kept))))
            if rivals:
                # a joint fit couples the group's targets: where the rivals move one, the
                # others' attribution of the echoes is in doubt too, so all get the largest
                mine = np.array([m == gi for m in members])
                widen[mine] = _disagreement(best, members, gi, rivals, hs).max()
            if not complete:  # a search cut short vouches for no height of the group
                widen[np.array([m == gi for m in members], bool)] = np.inf
        # each searched target's other placements of its echoes against the others' fits:
        # the search's rivals are the optima it reached, not every one the data allow
        for t in range(best.t_n):
            widen[t] = np.inf if _late(deadline) else max(widen[t], _echo_doubt(pb, best, t))
    return _finish(pb, best, widen, unit, deadline=deadline)


def _late(deadline: float | None) -> bool:
    """Whether ``deadline`` (a :func:`time.perf_counter` time; None: none) has passed."""
    return deadline is not None and time.perf_counter() > deadline


#: Grid optima of one target :func:`_echo_doubt` weighs.
DOUBT_STARTS = 8


def _echo_doubt(pb: _Problem, f: _Fit, t: int) -> float:
    """How far target ``t``'s height moves among placements of its echoes that fit as well.

    The grid of :func:`grid_init` over ``(AB, ACB - AB)`` (from a spread below the
    target's double echo to 1.5 cells above it) on the data less the other targets'
    projection; its plausible, physical optima whose cost lies within
    :data:`AMBIGUITY_MDL` noise powers of the best (the MDL's likelihood ratio) are
    interpretations the data allow, and the largest height difference among them is
    returned (metres; 0 where only one fits).
    """
    r1, dr = f.starts()
    others = [k for k in range(f.t_n) if k != t]
    y = pb.xs
    if others:
        theta = np.concatenate((r1[others], dr[others]))[None, :]
        y = vp_eval(pb.w, pb.xs, theta, len(others), False, False)[2][0]
    starts, cost, amps = grid_init(y, pb.w, r1[t] + dr[t], pb.spread, n_start=DOUBT_STARTS)
    h_all = _exact_height(starts[:, 0], starts[:, 0] + starts[:, 1], pb.hs)
    real = _physical(starts[:, 0], starts[:, 1], pb.hs)
    ok = [i for i in range(cost.size) if real[i] and _plausible(amps[i], pb.a_ref)]
    if not ok:
        return 0.0
    c0 = min(float(cost[i]) for i in ok)
    h = [float(h_all[i]) for i in ok if cost[i] <= c0 + AMBIGUITY_MDL * pb.noise]
    h0 = float(_exact_height(r1[t], r1[t] + dr[t], pb.hs))
    return max(abs(v - h0) for v in h)


#: Targets whose echoes lie within this many cells get the cost-profile sigma too.
PROFILE_CELLS = 3.0
#: Spreads below this many cells: the profile's width on its grid, not interpolated.
SUBCELL = 2.0


def _profile_sigma(pb: _Problem, f: _Fit, t: int, hs: float) -> float:
    """Height sigma of target ``t`` from its projected cost along ``ACB - AB`` (metres).

    Where a target's echoes lie within :data:`PROFILE_CELLS` cells, the cost is far from
    quadratic in the spread and the Gauss-Newton covariance understates the spread's
    uncertainty. The spreads whose cost lies within one standard deviation of the noise
    (``s^2``, the fit's own noise per degree of freedom) of the minimum are found on a grid
    of quarter cells (the others' parameters at their fit), each edge between the last grid
    point inside and the first outside (linearly in the cost; from the fit's own spread
    quadratically, where the next point already lies outside: a profile narrower than the
    grid's step), and their half-width, through ``dh/d(ACB - AB) = ACB / 2 h_s``, is the
    sigma. 0 for resolved echoes.

    Below :data:`SUBCELL` cells the three echoes' free amplitudes trade against the spread
    so strongly that the profile with the others held at their fit is far too narrow (its
    sigma fell to a fifth of the errors for fitted spreads up to 1.7 cells, at 10-40 dB):
    there the width is the grid points' inside plus a quarter cell (at least an eighth of
    a cell each side), not interpolated; so too where a grid point fits better than the
    fit's own spread. (Measured on a generator independent of radarloc: objects 0.1-0.6 m
    high 2-12 m away, and spreads of 1-3 cells, 10-40 dB: RMS of error / sigma 0.6-1.0.)
    """
    cell = pb.w.range_resolution
    r1, dr = f.theta[: f.t_n], f.theta[f.t_n :]
    if not dr[t] < PROFILE_CELLS * cell or pb.real:
        return 0.0
    k = np.arange(-12, 13)
    steps = dr[t] + 0.25 * cell * k
    keep = (steps >= 0) & (steps <= 1.5 * pb.spread)
    steps, k = steps[keep], k[keep]
    theta = np.tile(f.theta, (steps.size, 1))
    theta[:, f.t_n + t] = steps
    cost = vp_eval(pb.w, pb.xs, theta, f.t_n, False, False)[0].tolist()
    steps = steps.tolist()
    s2 = f.cost / f.dof
    i0 = int(np.nonzero(k == 0)[0][0])  # the fit's own spread
    c0 = min(min(cost), f.cost)
    level = c0 + s2
    inside = [v for v, c in zip(steps, cost, strict=True) if c <= level]
    if not inside:
        return 0.0
    if dr[t] < SUBCELL * cell or cost[i0] > level:  # (or the fit lies off the profile's dip)
        half = 0.5 * (max(inside) - min(inside) + 0.25 * cell)
    else:
        half = _interpolated_half(steps, cost, i0, c0, s2)
    return float(half * (r1[t] + dr[t]) / (2 * hs))


def _interpolated_half(steps: list, cost: list, i0: int, c0: float, s2: float) -> float:
    """Half the width of the grid profile's dip below ``c0 + s2`` about point ``i0``.

    Each edge between the last point inside and the first outside, linearly in the cost;
    quadratically from ``i0`` where its neighbour already lies outside; the grid's end where
    the dip reaches it.
    """
    level = c0 + s2
    edges = []
    for way in (-1, 1):
        i = i0
        while 0 <= i + way < len(steps) and cost[i + way] <= level:
            i += way
        j = i + way
        if not 0 <= j < len(steps):
            edges.append(steps[i])  # the grid's end (or ACB = AB): as far as it goes
        elif i == i0:
            edges.append(steps[i0] + (steps[j] - steps[i0])
                         * math.sqrt(s2 / max(cost[j] - c0, s2)))  # fmt: skip
        else:
            edges.append(steps[i] + (steps[j] - steps[i]) * (level - cost[i])
                         / max(cost[j] - cost[i], 1e-300))  # fmt: skip
    return 0.5 * (edges[1] - edges[0])


def _result(theta, resid, amps, jac, hs, unit, unresolved, widen, *, n=0, real=False):
    """The :class:`HeightResult` of a fit: exact heights, their sigmas, each status."""
    t_n = unresolved.size
    if t_n == 0:
        empty = frozen(np.zeros(0))
        return HeightResult(empty, empty, empty, empty, empty,
                            frozen(np.zeros((0, 3), complex)), frozen(np.zeros(0, np.int64)),
                            "exact")  # fmt: skip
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
                                       with_threshold=True)  # fmt: skip
    return _fit_targets(x, w, hs, guess, spread, a_ref if w.complex_beat else None,
                        r_min=r_min, thr=thr, groups=groups, deadline=deadline)  # fmt: skip
