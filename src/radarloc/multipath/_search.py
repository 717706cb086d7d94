"""The multipath fit's search: which targets, started where, explain a group of peaks.

:func:`_search_group` tries every set of up to :data:`SEARCH_TARGETS` targets started from a
group's peaks, the echo placements of :func:`_echo_starts`, backward elimination and the
echo roles, and ranks them by MDL (:func:`_rank`); the hypotheses within
:data:`AMBIGUITY_MDL` of the best are its rivals. Each hypothesis is ``(mdl, fit,
members)``: the MDL criterion, the :class:`~._problem._Fit`, and the group each of its
targets came from.
"""

from __future__ import annotations

import itertools
from typing import NamedTuple

import numpy as np

from ._problem import _Fit, _late, _Problem
from .model import vp_eval


class Hypothesis(NamedTuple):
    """One explanation of a group's peaks the search tried."""

    #: Rissanen's MDL criterion of the fit (lower explains the data better per parameter).
    mdl: float
    #: The joint fit of every target, the other groups' first.
    fit: _Fit
    #: The group each of its targets came from.
    members: list


#: Peaks of a group tried as the echoes targets are started from (the strongest).
SEARCH_PEAKS = 5


#: Echo-placing starts (:func:`_echo_starts`) refined per number of targets.
ECHO_STARTS = 24


#: Peaks more than this far below their group's strongest are not started from (dB).
PEAK_RANGE_DB = 25.0


#: Targets a group's search considers at most.
SEARCH_TARGETS = 3


#: Hypotheses whose MDL criteria lie within this of the best explain the data about as well
#: (a likelihood ratio of e^(10/2), ~150): where they disagree, the group is unresolved.
AMBIGUITY_MDL = 10.0


def _search_group(pb: _Problem, best: _Fit, members: list, gi: int, peaks: list,
                  deadline: float | None = None):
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
                         range(len(keep), len(keep) + k))
            tried.append(Hypothesis(f.mdl, f, m_k))
        if k <= 2 and not _late(deadline):
            tried += _echo_fits(pb, r1[keep], dr[keep], sorted(cands), k, m_k, NEAR_CELLS,
                                deadline)
    tried.sort(key=_rank)
    if _late(deadline):
        return tried[0].fit, tried[0].members, [], False
    # backward elimination: the best hypothesis less each of its targets, polished. A
    # search that missed the optimum of k targets often fits k + 1 instead, one of them
    # taking up what the misplaced others leave; dropping it lets the rest settle
    f0, m0 = tried[0].fit, tried[0].members
    mine = [t for t in range(f0.t_n) if m0[t] == gi]
    if len(mine) > 1 and not _late(deadline):
        r1b, drb = f0.starts()
        for t in mine:
            rest = [u for u in range(f0.t_n) if u != t]
            f = pb.start(r1b[rest], r1b[rest], drb[rest], ())
            tried.append(Hypothesis(f.mdl, f, [m0[u] for u in rest]))
        tried.sort(key=_rank)
    # echo roles: a target's mixed echo (half its spread) taken for its double one or its
    # direct one, or the reverse, is a local optimum of its own; the best with each
    # target's echoes moved one role: the spread halved or doubled, its direct echo where
    # its mixed one was (the double kept) or its mixed one where its direct one was
    f0, m0 = tried[0].fit, tried[0].members
    r1b, drb = f0.starts()
    for t in (t for t in range(f0.t_n) if m0[t] == gi and not _late(deadline)):
        a, d = r1b[t], drb[t]
        for ab_t, dr_t in ((a, 0.5 * d), (a, 2.0 * d), (a + 0.5 * d, 0.5 * d), (a - d, 2.0 * d)):
            r1_t, dr_all = r1b.copy(), drb.copy()
            r1_t[t], dr_all[t] = ab_t, min(dr_t, pb.spread)
            f = pb.start(r1_t, r1_t.copy(), dr_all, ())
            tried.append(Hypothesis(f.mdl, f, m0))
    tried.sort(key=_rank)
    if pb.misfit(tried[0].fit) and not _late(deadline):
        # nothing tried explains the data: the group's peaks are blends of echoes further
        # from them than a cell; echo placements half a cell apart, up to two cells below
        for k in range(1, min(2, len(cands)) + 1):
            m_k = [members[t] for t in keep] + [gi] * k
            tried += _echo_fits(pb, r1[keep], dr[keep], sorted(cands), k, m_k, WIDE_CELLS,
                                deadline)
        tried.sort(key=_rank)
    mdl0, f0, m0 = tried[0]
    # an impossible pattern that fits about as well, or better, still says the echoes'
    # attribution is in doubt (another credible one may fit as well, unfound): a rival
    rivals = [e for e in tried[1:] if e.mdl < mdl0 + AMBIGUITY_MDL]
    return f0, m0, rivals, not _late(deadline)


#: Offsets (cells) of the direct echo from a peak that :func:`_echo_starts` places.
NEAR_CELLS = (-1.0, 0.0, 1.0)


#: The same where nothing else explains the data (:func:`_search_group`).
WIDE_CELLS = (-2.0, -1.5, -1.0, -0.5, 0.0, 0.5, 1.0)


def _rank(entry: Hypothesis) -> tuple:
    """Sort key of a tried :class:`Hypothesis`: credible ones first, by MDL."""
    return (not entry.fit.credible, entry.mdl)


def _echo_fits(pb: _Problem, r1k, drk, peaks: list, k: int, members: list, offsets,
               deadline: float | None = None) -> list:
    """The :class:`Hypothesis` refined from each of :func:`_echo_starts`."""
    out = []
    for start in _echo_starts(pb, r1k, drk, peaks, k, offsets):
        if _late(deadline):
            break
        f = pb.fit(start[: start.size // 2], start[start.size // 2 :])
        out.append(Hypothesis(f.mdl, f, members))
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
    cost = vp_eval(pb.w, pb.xs, theta, t_n).cost
    order = np.argsort(cost, kind="stable")[:ECHO_STARTS]
    # the grid's starts are for the analytic signal (a real beat's fit re-projects them)
    return [theta[i] for i in order]
