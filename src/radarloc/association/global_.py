"""radarloc's association: gated hypotheses, likelihood scores, one global assignment.

Every candidate position comes from one pair of detections of two seed channels (N^2, not the
papers' N^3); the other channels are searched only near the position it predicts (sorted
search), so the work grows as N^2 log N. Each hypothesis is refined by `multilaterate`
over all its detections and scored by its residuals; a 0/1 integer program then picks the
best set of hypotheses that uses each detection at most once.
"""

from __future__ import annotations

import functools
import itertools
import weakref
from collections.abc import Sequence

import numpy as np
import scipy.optimize
import scipy.sparse
import scipy.stats

from .._validation import as_float, is_int
from ..errors import ValidationError
from ..geometry import MeasurementModel
from ..geometry.multilaterate import MAX_ITER, XTOL, solve_positions
from ..limits import check_bytes
from ._candidates import _circle_row, as_detections, pair_points
from ._hypotheses_kernel import hypotheses
from .result import AssociationResult, make_result

__all__ = ["associate"]


#: Cells of the (chosen, hypotheses, channels) comparison made at once for the ambiguity
#: labels (a few tens of MB of booleans however many hypotheses).
RIVAL_CELLS = 2**25


def _empty(m: int) -> AssociationResult:
    """The result with no points, for ``m`` channels."""
    return make_result(
        np.zeros((0, 2)),
        np.zeros((0, 2, 2)),
        np.zeros(0, "<U9"),
        np.zeros(0),
        np.zeros((0, m), int),
        "global",
    )


def _collapse(d: np.ndarray, tol: float) -> np.ndarray:
    """Sort one channel's detections and merge runs closer than ``tol`` (duplicates)."""
    d = np.sort(d)
    if d.size < 2:
        return d
    gap = d[1:] - d[:-1] > tol  # np.diff's arithmetic without its Python layer
    if gap.all():  # nothing to merge (the usual case): each group is one detection
        return d
    start = np.r_[True, gap]
    groups = np.cumsum(start) - 1
    return np.bincount(groups, weights=d) / np.bincount(groups)


def _unique_rows(used: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(used, axis=0, return_inverse=True)`` for small integer rows >= -1.

    Each row is packed into one integer key in the same (lexicographic) order, so the 1-D
    unique does the work (np.unique's row mode sorts a structured view, far slower on the
    few dozen rows of a frame).
    """
    m = used.shape[1]
    base = int(used.max(initial=-1)) + 2
    if used.size == 0 or base ** max(m, 1) >= 2**62:
        u, inv = np.unique(used, axis=0, return_inverse=True)
        return u, inv.reshape(-1)
    key = np.zeros(used.shape[0], np.int64)
    for r in range(m):
        key = key * base + (used[:, r] + 1)
    _, first, inv = np.unique(key, return_index=True, return_inverse=True)
    return used[first], inv.reshape(-1)


#: _seed_rows' answers per model (frozen) and pattern of empty channels: a pipeline asks
#: the same question every frame
_SEEDS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _seed_rows(model: MeasurementModel, det: list[np.ndarray]) -> tuple[int, int]:
    """Two rows whose curves cross well: prefer range rows of distinct, far-apart sensors."""
    present = tuple(d.size > 0 for d in det)
    known = _SEEDS.setdefault(model, {})
    if present not in known:
        known[present] = _best_seed_rows(model, det)
    return known[present]


def _best_seed_rows(model: MeasurementModel, det: list[np.ndarray]) -> tuple[int, int]:
    """:func:`_seed_rows` computed."""
    best, pair = -1.0, None
    m = model.size
    for a in range(m):
        for b in range(a + 1, m):
            if det[a].size == 0 or det[b].size == 0:
                continue
            ca = model.anchors[a].mean(axis=0)
            cb = model.anchors[b].mean(axis=0)
            sep = float(np.linalg.norm(ca - cb))
            mono = (model.weights[a, 1] == 0 or np.array_equal(*model.anchors[a])) + (
                model.weights[b, 1] == 0 or np.array_equal(*model.anchors[b])
            )
            key = sep + 1e3 * mono
            if key > best and sep > 0:
                best, pair = key, (a, b)
    if pair is None:
        raise ValidationError("association needs detections in two channels with different sensors")
    return pair


def _hypotheses_numpy(
    model: MeasurementModel,
    a: int,
    b: int,
    det: list[np.ndarray],
    sig: np.ndarray,
    gate_w: np.ndarray,
    need: int,
    front: bool,
) -> tuple[np.ndarray, ...]:
    """``(used, start, lengths, sigmas)``: one hypothesis per distinct detection set.

    Candidates from the seed rows' curves (``pair_points``), every other channel gated
    around the predicted path length (sorted search; the detections are sorted and
    distinct), kept with ``need`` channels; of the candidates sharing a detection set the
    one whose predictions fit it best starts the refinement. ``lengths`` and ``sigmas`` are
    the refinement's inputs (unused channels: the start's own prediction at sigma 1e9);
    ``gate_w`` the gates' half-widths per channel, metres. The numpy path of
    ``_hypotheses_kernel.hypotheses``.
    """
    m = model.size
    none = (np.zeros((0, m), np.int64), np.zeros((0, 2)), np.zeros((0, m)), np.zeros((0, m)))
    pts, ia, ib = pair_points(model, a, b, det[a], det[b], front=front)
    if pts.shape[0] == 0:
        return none
    # gate every other channel around the predicted path length (sorted search)
    used = np.full((pts.shape[0], m), -1, np.int64)
    used[:, a], used[:, b] = ia, ib
    pred = model.predict(pts)  # (P, M)
    for r in range(m):
        if r in (a, b) or det[r].size == 0:
            continue
        order = np.argsort(det[r])
        srt = det[r][order]
        k = (
            np.clip(np.searchsorted(srt, pred[:, r]), 1, srt.size - 1)
            if srt.size > 1
            else (np.zeros(pts.shape[0], int))
        )
        if srt.size > 1:
            left, right = srt[k - 1], srt[k]
            pick = np.where(np.abs(left - pred[:, r]) <= np.abs(right - pred[:, r]), k - 1, k)
        else:
            pick = k
        close = np.abs(srt[pick] - pred[:, r]) <= gate_w[r]
        used[close, r] = order[pick[close]]
    support = (used >= 0).sum(axis=1)
    keep = support >= need
    pts, used, pred = pts[keep], used[keep], pred[keep]
    if pts.shape[0] == 0:
        return none
    lengths = np.zeros(used.shape)
    for r in range(m):
        has = used[:, r] >= 0
        lengths[has, r] = det[r][used[has, r]]
    # one hypothesis per distinct detection set, started from the seed intersection that
    # fits its detections best (the points are already there: no second intersection)
    err = np.where(used >= 0, (pred - lengths) ** 2, 0.0).sum(axis=1)
    used, inv = _unique_rows(used)
    order = np.lexsort((err, inv))
    srt = inv[order]
    first = order[np.concatenate(([True], srt[1:] != srt[:-1]))]
    start, lengths = pts[first], lengths[first]
    sigmas = np.broadcast_to(sig, used.shape).copy()
    pred0 = model.predict(start)
    lengths = np.where(used >= 0, lengths, pred0)
    sigmas = np.where(used >= 0, sigmas, 1e9)
    return used, start, lengths, sigmas


def associate(
    detections: Sequence[object],
    model: MeasurementModel,
    *,
    sigma: object,
    gate: float = 4.0,
    min_support: int | None = None,
    front: bool = True,
    seed_rows: tuple[int, int] | None = None,
    merge_distance: float | None = None,
    share_cost: float | None = None,
) -> AssociationResult:
    """Associate detections of several channels into targets, and label the ghosts.

    Parameters
    ----------
    detections : sequence of array_like
        One 1-D array per row of ``model``: the path lengths detected in that channel,
        metres (a monostatic row is the round trip, as `MeasurementModel` defines). NaN
        entries and empty arrays are allowed (missed detections, a silent channel);
        detections closer than ``sigma / 2`` in one channel are merged (duplicates).
        ``used`` indexes each channel's detections after sorting and merging.
    model : MeasurementModel
        The channels (2-D): monostatic, bistatic, range or difference rows, any number.
    sigma : float or array_like, shape (M,)
        Standard deviation of a detection in each channel, metres.
    gate : float
        Gate in standard deviations: a detection joins a hypothesis if within ``gate``
        sigma of the predicted path length; a hypothesis is kept if its chi-square is below
        the ``gate``-sigma quantile.
    min_support : int, optional
        Fewest channels a hypothesis must use (default: all of them when there are at most
        three, else all but one).
    front : bool
        Keep only points with ``y >= 0`` (sensors on the x axis look forward).
    seed_rows : (int, int), optional
        The two channels whose detection pairs generate the candidates (default: two range
        rows with far-apart sensors).
    merge_distance : float, optional
        Tolerance (metres) below the x axis for ``front``; default the largest ``sigma``.
    share_cost : float, optional
        Score cost of letting one detection serve two hypotheses (two targets unresolved in
        that channel); default ``gate^2`` (a ghost reusing real detections in all channels
        then cannot pay for itself). ``inf`` forbids sharing.

    Returns
    -------
    AssociationResult
        Every hypothesis that passed the gates: the chosen ones labelled ``'real'`` (or
        ``'ambiguous'`` when a rival sharing a detection scores within 1 of it), the rest
        ``'ghost'``; positions refined over all used detections with their covariance.

    Notes
    -----
    Score of a hypothesis using detections ``u`` with normalised residuals ``z_u``:
    ``w = sum_u (gate^2 - z_u^2)`` (a log-likelihood ratio against clutter, up to
    constants), so hypotheses explaining more detections better score higher. The
    selection maximises the total score with each detection used at most once (or twice,
    paying ``share_cost``), solved exactly by `scipy.optimize.milp`.
    """
    det = as_detections(detections, model)
    m = model.size
    sig = as_float("sigma", sigma, positive=True)
    if sig.ndim == 0:
        sig = np.full(m, float(sig))
    elif sig.shape in ((m,), (1,)):
        sig = np.broadcast_to(sig, (m,)).astype(float)
    else:
        raise ValidationError(f"sigma must be one number or {m} (one per channel), got {sig.shape}")
    g = float(as_float("gate", gate, positive=True))
    need = (m if m <= 3 else m - 1) if min_support is None else int(min_support)
    if not 2 <= need <= m:
        raise ValidationError(f"min_support={min_support!r} must be between 2 and {m}")
    merge = float(sig.max()) if merge_distance is None else float(
        as_float("merge_distance", merge_distance, nonnegative=True)
    )
    share_cost = g**2 if share_cost is None else float(
        as_float("share_cost", share_cost, nonnegative=True)
    )
    if seed_rows is not None:
        seed_rows = _check_seed_rows(seed_rows, m)
    det = [_collapse(d, 0.5 * sig[r]) for r, d in enumerate(det)]
    total = sum(d.size for d in det)
    if total == 0 or sum(d.size > 0 for d in det) < 2:
        return _empty(m)
    a, b = _seed_rows(model, det) if seed_rows is None else seed_rows
    # every pair of the seed rows' detections is a candidate (two intersections each), each
    # gated against every other row: the candidates' working arrays, before they exist
    n_cand = 2.0 * det[a].size * det[b].size
    check_bytes(
        f"associate with {[d.size for d in det]} detections a channel", n_cand * m * 8 * 16,
        "fewer detections a channel (a range window, a higher threshold)",
    )
    circles = _circle_row(model, a), _circle_row(model, b)
    gate_w = np.array([g * sig[r] * 2.0 for r in range(m)])  # gates' half-widths, metres
    hyp = None
    if circles[0] is not None and circles[1] is not None:  # the compiled path, if available
        hyp = hypotheses(det, circles, a, b, model.anchors, model.weights, gate_w, sig, need, front)
    if hyp is None:
        hyp = _hypotheses_numpy(model, a, b, det, sig, gate_w, need, front)
    used, start, lengths, sigmas = hyp
    if used.shape[0] == 0:
        return _empty(m)
    # multilaterate's solver on the hypotheses' own arrays (finite by construction: no
    # validation), without its warning: a hypothesis that does not converge is dropped
    position, _, converged, _, residuals, covariance = solve_positions(
        np.asarray(lengths, float), model, np.asarray(sigmas, float), None,
        np.array(start, dtype=float), MAX_ITER, XTOL,
    )
    z = np.where(used >= 0, residuals / sig, 0.0)
    chi2 = (z**2).sum(axis=1)
    dof = np.maximum((used >= 0).sum(axis=1) - 2, 1)
    thr = np.array([_chi2_gate(float(g), int(d)) for d in range(int(dof.max(initial=1)) + 1)])
    ok = (chi2 <= thr[dof]) & converged
    if front:
        ok &= position[:, 1] >= -merge
    used, pos, cov, z = used[ok], position[ok], covariance[ok], z[ok]
    score = np.where(used >= 0, g**2 - z**2, 0.0).sum(axis=1)
    chosen = _select(used, score, [d.size for d in det], share_cost)
    label = np.where(chosen, "real", "ghost").astype("<U9")
    # ambiguous: a rival hypothesis shares a detection and scores nearly as well (all the
    # chosen ones at once: (C, H) rivals; the chosen themselves are not rivals)
    picked, valid = np.nonzero(chosen)[0], used >= 0
    step = max(1, RIVAL_CELLS // max(used.size, 1))  # (C, H, M) a chunk of C at a time
    for i in range(0, picked.size, step):
        pk = picked[i : i + step]
        share = ((used[None, :, :] == used[pk, None, :]) & valid[None]).any(axis=2)
        rival = share & ~chosen[None, :] & (score[None, :] >= score[pk, None] - 1.0)
        label[pk[rival.any(axis=1)]] = "ambiguous"
    return make_result(pos, cov, label, score, used, "global")


@functools.lru_cache(maxsize=256)
def _check_seed_rows(rows: object, m: int) -> tuple[int, int]:
    try:
        a, b = rows  # type: ignore[misc]
    except (TypeError, ValueError):
        raise ValidationError(f"seed_rows={rows!r} must be two row indices") from None
    if not (is_int(a) and is_int(b) and 0 <= a < m and 0 <= b < m and a != b):
        raise ValidationError(
            f"seed_rows={rows!r} must be two different row indices in 0..{m - 1}"
        )
    return int(a), int(b)


def _chi2_gate(g: float, dof: int) -> float:
    """Chi-square quantile with the coverage of a ``g``-sigma two-sided normal gate."""
    return float(scipy.stats.chi2.ppf(scipy.stats.norm.cdf(g) * 2 - 1, max(dof, 1)))


#: Up to this many positive hypotheses the 0/1 program is solved by enumeration (2^12
#: subsets in one matrix product cost a fraction of setting up the MILP).
_EXHAUSTIVE = 12


@functools.lru_cache(maxsize=_EXHAUSTIVE + 1)
def _subsets(p: int) -> np.ndarray:
    """All 0/1 subsets of ``p`` items in binary counting order, (2^p, p) (read-only)."""
    out = ((np.arange(2**p)[:, None] >> np.arange(p)) & 1).astype(float)
    out.setflags(write=False)
    return out


def _select_exhaustive(
    rows: np.ndarray, cols: np.ndarray, score: np.ndarray, n_det: int, share_cost: float
) -> np.ndarray:
    """:func:`_select`'s program by enumerating the subsets of the positive hypotheses.

    Feasible: every detection used at most twice (once if sharing is off); value: the
    scores minus ``share_cost`` for each detection used twice. The first best subset in
    binary counting order is returned (the MILP may return another of equal value).
    """
    idx = np.nonzero(score > 0)[0]
    p = idx.size
    where = np.full(score.size, -1)
    where[idx] = np.arange(p)
    keep = where[cols] >= 0
    inc = np.zeros((n_det, p))
    inc[rows[keep], where[cols[keep]]] = 1.0
    subsets = _subsets(p)
    use = subsets @ inc.T  # (2^p, n_det): how often each detection is used
    can_share = np.isfinite(share_cost)
    value = subsets @ score[idx]
    if can_share:
        value -= share_cost * (use > 1.5).sum(axis=1)
    value[(use > (2.5 if can_share else 1.5)).any(axis=1)] = -np.inf
    chosen = np.zeros(score.size, bool)
    chosen[idx] = subsets[int(np.argmax(value))] > 0.5
    return chosen


def _select(used: np.ndarray, score: np.ndarray, sizes: list[int], share_cost: float) -> np.ndarray:
    """Maximise the total score; a detection may serve two hypotheses at ``share_cost``.

    Two targets unresolved in one channel leave one detection for both ("merged"); letting
    a detection be shared once, at a cost, keeps both, while a ghost, which reuses the
    detections of real targets in every channel, pays the cost in every channel and loses.
    Solved exactly as a 0/1 program (`scipy.optimize.milp`; by enumeration up to
    ``_EXHAUSTIVE`` positive hypotheses, or directly when nothing conflicts); greedy if the
    solver fails.
    """
    h = used.shape[0]
    if h == 0:
        return np.zeros(0, bool)
    pos = score > 0
    offsets = np.array(list(itertools.accumulate(sizes, initial=0)))
    n_det = int(offsets[-1])
    # every (channel, hypothesis) that uses a detection, channel by channel: the detection's
    # index among all channels' (rows) and the hypothesis (cols)
    r_idx, cols_a = np.nonzero(used.T >= 0)
    rows_a = offsets[r_idx] + used[cols_a, r_idx]
    can_share = np.isfinite(share_cost)
    # no detection wanted by two positive hypotheses: nothing binds, all of them is optimal
    # (sharing only costs), the program's answer without solving it
    wanted = np.bincount(rows_a[pos[cols_a]], minlength=n_det)
    if wanted.max(initial=0) <= 1:
        return pos.copy()
    if pos.sum() <= _EXHAUSTIVE:
        return _select_exhaustive(rows_a, cols_a, score, n_det, share_cost)
    a = scipy.sparse.csr_array((np.ones(rows_a.size), (rows_a, cols_a)), shape=(n_det, h))
    a = scipy.sparse.hstack([a, -scipy.sparse.eye_array(n_det)]).tocsr()
    res = scipy.optimize.milp(
        np.r_[-np.where(pos, score, 0.0), np.full(n_det, share_cost if can_share else 0.0)],
        constraints=scipy.optimize.LinearConstraint(a, -np.inf, 1.0),
        integrality=np.ones(h + n_det),
        bounds=scipy.optimize.Bounds(
            0, np.r_[np.where(pos, 1.0, 0.0), np.full(n_det, 1.0 if can_share else 0.0)]
        ),
        options={"time_limit": 30.0},
    )
    if res.x is not None:
        return res.x[:h] > 0.5
    chosen = np.zeros(h, bool)  # greedy fallback, no sharing
    taken = np.zeros(n_det, bool)
    for t in np.argsort(-score):
        if not pos[t]:
            break
        idx = [offsets[r] + used[t, r] for r in range(used.shape[1]) if used[t, r] >= 0]
        if not taken[idx].any():
            chosen[t] = True
            taken[idx] = True
    return chosen
