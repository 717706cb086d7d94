"""How sure the multipath fit is: rivals' disagreement, echo doubt, profile sigma, ground.

What widens a fitted height's sigma beyond the Gauss-Newton covariance (the rival
hypotheses' disagreement, other placements of a target's echoes that fit as well, the cost's
profile along the spread for echoes a few cells apart), and the test that takes the height
away where one echo explains a target as well as its three (no ground paths).
"""

from __future__ import annotations

import math

import numpy as np

from ..results import HeightResult
from ._problem import _Fit, _physical, _plausible, _Problem
from ._search import AMBIGUITY_MDL
from .grid import grid_init
from .model import project_out, vp_eval
from .two_ray import _exact_height

#: Rival solutions whose heights agree within this (metres) are the same solution.
SAME_HEIGHT = 0.01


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
    for rival in rivals:
        g, m = rival.fit, rival.members
        theirs = sorted((t for t in range(g.t_n) if m[t] == gi), key=lambda t: g.theta[t])
        if len(theirs) != len(mine):
            out[mine] = np.inf
            return out
        out[mine] = np.maximum(out[mine], np.abs(h0 - heights(g, theirs)))
    return out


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
        cost, amps = vp_eval(pb.w, pb.x_fit, th, t_n, real=pb.real)[:2]
        k = int(np.argmin(cost))
        step = grid[1] - grid[0]
        lo, hi = grid[k] - 2 * step, grid[k] + 2 * step
    return float(cost[k]), float(grid[k]), complex(amps[k, 3 * t : 3 * t + 3].sum())


def _without_ground_paths(pb: _Problem, best: _Fit, res: HeightResult, unit: float,
                          skip: np.ndarray | None = None):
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
    y = project_out(pb.w, pb.xs, r1[others], dr[others]) if others else pb.xs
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
    cost = vp_eval(pb.w, pb.xs, theta, f.t_n).cost.tolist()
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
                         * math.sqrt(s2 / max(cost[j] - c0, s2)))
        else:
            edges.append(steps[i] + (steps[j] - steps[i]) * (level - cost[i])
                         / max(cost[j] - cost[i], 1e-300))
    return 0.5 * (edges[1] - edges[0])
