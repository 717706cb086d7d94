"""Association and ghosts: theory check values, the papers' algorithms, the global method."""

import numpy as np
import pytest

from radarloc import ValidationError
from radarloc.association import (
    associate,
    axis_ghost_condition,
    detection_score,
    ghost_free_spacing,
    ghost_upper_bound,
    is_ghost_free,
    ospa,
    phantom_rejection,
    triangle_search,
    two_antenna_model,
)
from radarloc.constants import C
from radarloc.geometry import MeasurementModel

ANTS = np.array([[-0.5, 0.0], [0.5, 0.0]])


def noisy(model, pts, sigma, rng, *, drop=()):
    g = np.random.default_rng(rng)
    lengths = model.predict(pts)
    out = []
    for m in range(model.size):
        keep = np.ones(len(pts), bool)
        for row, idx in drop:
            if row == m:
                keep[idx] = False
        out.append(g.permutation(lengths[keep, m] + sigma * g.standard_normal(keep.sum())))
    return out


def test_theory_check_values():
    assert ghost_upper_bound(8) == 24  # Rabe 2009: "the theoretical limit of 24"
    assert [ghost_upper_bound(n) for n in (1, 2, 3, 4, 5)] == [0, 0, 2, 4, 8]
    np.testing.assert_allclose(ghost_free_spacing(2e9), C / 2e9)
    assert is_ghost_free(0.1, 2e9) and not is_ghost_free(1.0, 2e9)
    # eq 1: r12 = r11, r32 = r11 + d, t2 / 2 = r11 + d / 2
    assert axis_ghost_condition(3.0, 3.0, 4.0, 7.0, 1.0)
    assert not axis_ghost_condition(3.0, 3.0, 4.2, 7.0, 1.0)
    with pytest.raises(ValidationError, match="order"):
        ghost_upper_bound(8, order=5)


def test_axis_ghosts_exist_where_eq1_says():
    # three scatterers on the y axis spaced so that eq 1 holds -> two ghosts on the x axis
    d = 1.0
    model = two_antenna_model(ANTS)
    r11 = 3.0
    ys = [np.sqrt(r**2 - 0.25) for r in (r11, r11 + d / 2, r11 + d)]
    pts = np.column_stack([np.zeros(3), ys])
    L = model.predict(pts)
    assert axis_ghost_condition(L[0, 0] / 2, L[0, 1] / 2, L[2, 1] / 2, L[1, 2], d, tol=1e-9)
    res = triangle_search([L[:, 0], L[:, 1], L[:, 2]], ANTS, limit="none")
    # the ghosts are tangencies of circles centred on the axis (x = +-3.5): numerically a
    # double root, so at least one of the pair is recovered exactly
    on_axis = res.positions[np.abs(res.positions[:, 1]) < 1e-6]
    assert len(on_axis) >= 1
    np.testing.assert_allclose(np.abs(on_axis[:, 0]), 3.5, atol=1e-6)
    assert (res.label[np.abs(res.positions[:, 1]) < 1e-6] == "ghost").all()


def test_triangle_search_marks_unique_information():
    model = two_antenna_model(ANTS)
    pts = np.array([[-3.0, 4.0], [2.5, 6.0], [0.0, 9.0]])
    det = noisy(model, pts, 0.002, 1)
    res = triangle_search(det, ANTS)
    sc = detection_score(res.positions[res.label == "real"], pts, gate=0.05)
    assert sc.recall == 1.0 and sc.precision == 1.0
    assert res.method == "triangles" and np.isnan(res.covariance).all()


def test_phantom_rejection_000_fig4():
    # Shishanov 2019 Fig 4: two sensors, two targets -> 4 'two circles' points, 2 phantoms; the
    # central
    # sensor's 'circle and hyperbola' points confirm only the real ones
    xs = (0.0, -0.2, 0.2)
    pts = np.array([[0.1, 3.0], [-0.15, 3.4]])
    sensors = np.array([[x, 0.0] for x in xs])
    r = np.linalg.norm(pts[:, None, :] - sensors[None], axis=-1)  # (targets, sensors)
    res = phantom_rejection([r[:, 0], r[:, 1], r[:, 2]], sensors=xs, sigma_range=1e-4)
    assert len(res) >= 3  # N^2 = 4 pairs, of which the circles of at least 3 meet
    np.testing.assert_allclose(np.sort(res.real[:, 0]), np.sort(pts[:, 0]), atol=1e-6)
    assert (res.label == "ghost").sum() == len(res) - 2


def test_global_finds_every_target_and_no_ghost():
    model = two_antenna_model(ANTS)
    g = np.random.default_rng(2)
    pts = np.column_stack([g.uniform(-8, 8, 10), g.uniform(1, 10, 10)])
    res = associate(noisy(model, pts, 0.003, 3), model, sigma=0.003)
    sc = detection_score(res.reported(), pts, gate=0.1)
    assert sc.f1 == 1.0, sc
    # covariance is the multilateration CRLB-like (J^T W J)^-1: errors consistent with it
    real = res.label != "ghost"
    assert (np.linalg.eigvalsh(res.covariance[real]) > 0).all()


def test_global_with_three_and_four_sensors_and_a_silent_channel():
    s = np.array([[-0.6, 0.0], [-0.2, 0.0], [0.2, 0.0], [0.6, 0.0]])
    model = MeasurementModel.monostatic(s)
    pts = np.array([[-2.0, 3.0], [1.0, 5.0], [3.0, 4.0], [0.0, 8.0]])
    full = noisy(model, pts, 0.002, 4)
    res = associate(full, model, sigma=0.002)
    assert detection_score(res.reported(), pts, gate=0.1).f1 == 1.0
    # one channel silent: with 4 channels a hypothesis may miss one
    silent = [full[0], full[1], np.array([]), full[3]]
    res = associate(silent, model, sigma=0.002)
    assert detection_score(res.reported(), pts, gate=0.1).f1 == 1.0
    # a target missed in one channel only
    some = noisy(model, pts, 0.002, 5, drop=[(2, 1)])
    res = associate(some, model, sigma=0.002)
    assert detection_score(res.reported(), pts, gate=0.1).recall == 1.0


def test_permuting_detections_permutes_nothing():
    model = two_antenna_model(ANTS)
    pts = np.array([[-3.0, 4.0], [2.5, 6.0], [0.0, 9.0], [4.0, 3.0]])
    det = noisy(model, pts, 0.002, 6)
    a = associate(det, model, sigma=0.002)
    g = np.random.default_rng(7)
    b = associate([g.permutation(d) for d in det], model, sigma=0.002)
    key = lambda r: np.round(np.sort(r.reported(), axis=0), 9)  # noqa: E731
    np.testing.assert_array_equal(key(a), key(b))


def test_empty_duplicate_and_nan_detections():
    model = two_antenna_model(ANTS)
    assert len(associate([[], [], []], model, sigma=0.01)) == 0
    pts = np.array([[1.0, 5.0]])
    L = model.predict(pts)[0]
    # duplicates (a detector reporting the same echo twice) and NaN (a miss) are harmless
    res = associate([[L[0], L[0], np.nan], [L[1]], [L[2], L[2]]], model, sigma=0.01)
    assert detection_score(res.reported(), pts, gate=0.05).f1 == 1.0
    with pytest.raises(ValidationError, match="detection lists"):
        associate([[1.0], [2.0]], model, sigma=0.01)
    with pytest.raises(ValidationError, match="negative"):
        associate([[-1.0], [2.0], [3.0]], model, sigma=0.01)
    with pytest.raises(ValidationError, match="sigma"):
        associate([[1.0], [2.0], [3.0]], model, sigma=0.0)


def test_global_scales_without_cubic_growth():
    # 100 targets, 3 sensors: associated correctly (timing belongs to benchmarks)
    s = np.array([[-1.0, 0.0], [0.0, 0.0], [1.0, 0.0]])
    model = MeasurementModel.monostatic(s)
    g = np.random.default_rng(8)
    pts = np.column_stack([g.uniform(-20, 20, 100), g.uniform(2, 40, 100)])
    res = associate(noisy(model, pts, 0.001, 9), model, sigma=0.001)
    sc = detection_score(res.reported(), pts, gate=0.2)
    assert sc.f1 >= 0.97, sc


def test_metrics():
    t = np.array([[0.0, 1.0], [5.0, 5.0]])
    e = np.array([[0.05, 1.0], [9.0, 9.0], [5.0, 5.1]])
    sc = detection_score(e, t, gate=0.2)
    assert (sc.true_positives, sc.false_positives, sc.false_negatives) == (2, 1, 0)
    assert sc.precision == pytest.approx(2 / 3) and sc.recall == 1.0
    assert ospa(t, t, cutoff=1.0) == 0.0
    assert ospa([], t, cutoff=2.0) == 2.0
    # one extra far point: (0.05 + 0.1 + c) / 3 with c = 1
    assert ospa(e, t, cutoff=1.0) == pytest.approx((0.05 + 0.1 + 1.0) / 3)


def test_fig7_bar_and_papers_reported():
    from radarloc.reproduce.rabe2009 import fig7

    res = fig7(rng=0)
    found, ghosts, _, _ = res.scores["radarloc global (2 antennas)"]
    assert found == 8 and ghosts <= 1  # issue 4 bar on the Fig 7 scene
    assert set(res.scores) >= {
        "Rabe 2009 triangles (130 % limit)", "Shishanov 2019 phantom rejection (3 sensors)"
    }


def test_fig8_small_run_orders_the_methods():
    # a reduced Fig 8 (the full one is `radarloc reproduce rabe-fig8 --estimates 200`)
    from radarloc.reproduce.rabe2009 import fig8

    res = fig8(sizes=[3, 8], trials=4, rng=1)
    ours = res.f1["radarloc global (2 antennas)"]
    assert (ours >= 0.9).all()
    assert ours.mean() >= res.f1["Shishanov 2019 phantom rejection (3 sensors)"].mean()
    np.testing.assert_array_equal(res.bound, [2, 24])
    assert "eq4" in res.format()


def test_000_table1_false_heights_removed_by_the_comparison():
    # Shishanov 2019 Table I: a mannequin's two reflection points seen by three transceivers on a
    # vertical baseline; 'circle and hyperbola' alone gives each point twice (the +- of
    # eq 11: a true and a false height); comparing with 'two circles' keeps the true ones.
    xs = (0.0, -0.18, 0.18)  # central, lower, upper sensor heights relative to the central
    heights = np.array([0.386, 0.579]) - 0.45  # reflection points relative to the central one
    dist = 2.0
    sensors = np.array([[x, 0.0] for x in xs])
    pts = np.column_stack([heights, np.full(2, dist)])
    r = np.linalg.norm(pts[:, None, :] - sensors[None], axis=-1)
    from radarloc.geometry import circle_hyperbola

    ch = circle_hyperbola(r[:, 0], r[:, 1] - r[:, 2], sensors=xs, check_sign=False)
    assert ch.valid.all()  # two candidates each, one of them false
    false = ch.points[np.abs(ch.points[..., 0] - heights[:, None]) > 1e-6]
    assert len(false) == 2
    res = phantom_rejection([r[:, 0], r[:, 1], r[:, 2]], sensors=xs, sigma_range=2e-4)
    np.testing.assert_allclose(np.sort(res.real[:, 0]), np.sort(heights), atol=1e-6)


def test_exhaustive_selection_reaches_the_milp_optimum(monkeypatch):
    """Enumeration (<= 12 positive hypotheses) and the MILP agree on the optimal value."""
    from radarloc.association import global_ as g

    def value(chosen, used, score, sizes, share):
        offsets = np.cumsum([0, *sizes])
        count = np.zeros(offsets[-1])
        for t in np.nonzero(chosen)[0]:
            for r in range(used.shape[1]):
                if used[t, r] >= 0:
                    count[offsets[r] + used[t, r]] += 1
        assert count.max(initial=0) <= (2 if np.isfinite(share) else 1)
        return score[chosen].sum() - (share * (count > 1).sum() if np.isfinite(share) else 0)

    rng = np.random.default_rng(11)
    for trial in range(60):
        sizes = list(rng.integers(1, 5, 3))
        h = int(rng.integers(1, 12))
        used = np.stack([rng.integers(-1, s, h) for s in sizes], axis=1)
        score = rng.normal(5.0, 6.0, h)
        share = float(rng.choice([4.0, 16.0, np.inf]))
        fast = g._select(used, score, sizes, share)
        monkeypatch.setattr(g, "_EXHAUSTIVE", 0)
        slow = g._select(used, score, sizes, share)
        monkeypatch.setattr(g, "_EXHAUSTIVE", 12)
        a, b = value(fast, used, score, sizes, share), value(slow, used, score, sizes, share)
        assert a == pytest.approx(b, abs=1e-9), trial


def test_circle_candidates_equal_the_general_conic_intersection(monkeypatch):
    """The circle-circle closed form of the candidates against the general intersection.

    Oracle: the same detections through `intersect` on the model's conics (the branch taken
    for bistatic rows). Random layouts and lengths, one internally tangent pair a layout:
    there the quartic's double root is good to ~sqrt(eps) x the scale (8 m) and rounding
    may leave the closed form two points 1e-8 apart, so tangent points are compared by
    distance to the nearest.
    """
    from radarloc.association import _candidates as cand

    g = np.random.default_rng(11)
    for trial in range(20):
        s = g.uniform(-1, 1, (2, 2))
        model = MeasurementModel.monostatic(s)
        da = np.sort(g.uniform(0.5, 8, 5))
        d = float(np.hypot(*(s[1] - s[0])))
        db = np.concatenate([g.uniform(0.5, 8, 4), [da[0] + 2 * d]])  # tangent to da[0]
        for front in (True, False):
            fast = cand.pair_points(model, 0, 1, da, db, front=front)
            monkeypatch.setattr(cand, "_circle_row", lambda model, row: None)
            slow = cand.pair_points(model, 0, 1, da, db, front=front)
            monkeypatch.undo()
            tf, ts = fast[2] == db.size - 1, slow[2] == db.size - 1
            (pf, af, bf), (ps, as_, bs) = (
                [v[~t] for v in r] for r, t in ((fast, tf), (slow, ts))
            )
            fo = np.lexsort((pf[:, 1], pf[:, 0], bf, af))
            so = np.lexsort((ps[:, 1], ps[:, 0], bs, as_))
            assert pf.shape == ps.shape, trial
            np.testing.assert_array_equal(af[fo], as_[so])
            np.testing.assert_array_equal(bf[fo], bs[so])
            np.testing.assert_allclose(pf[fo], ps[so], atol=1e-9, rtol=0)
            assert tf.any() == ts.any(), trial
            for q in fast[0][tf]:
                assert np.min(np.hypot(*(slow[0][ts] - q).T)) < 1e-6, trial


def _random_association_problem(g, trial):
    """Monostatic seeds (+ bistatic rows), 1-14 targets, misses, clutter and duplicates."""
    m = int(g.integers(2, 6))
    xs = np.sort(g.uniform(-1, 1, m))
    model = MeasurementModel.monostatic(np.c_[xs[:2], np.zeros(2)])
    if m > 2:
        extra = (
            MeasurementModel.monostatic(np.c_[xs[2:], np.zeros(m - 2)])
            if trial % 3 == 0
            else MeasurementModel.bistatic(np.c_[xs[: m - 2], np.zeros(m - 2)],
                                           np.c_[xs[2:], np.zeros(m - 2)])
        )
        model = model + extra
    k = int(g.integers(1, 15))
    z = model.predict(np.c_[g.uniform(-5, 5, k), g.uniform(-1, 10, k)])
    det = []
    for r in range(model.size):
        d = z[:, r] + g.normal(0, 0.003, k)
        d = np.r_[d[g.uniform(size=k) > 0.15], g.uniform(0, 20, int(g.integers(0, 3)))]
        if trial % 7 == 0 and d.size:
            d = np.r_[d, d[:1], d[0] + 1e-9]  # duplicates, merged by associate
        det.append(np.abs(d))
    return model, det


def test_compiled_hypotheses_equal_the_numpy_path_bit_for_bit():
    """The compiled hypothesis builder against its numpy path, all four outputs exact."""
    from radarloc import _accel
    from radarloc.association import _candidates as cand
    from radarloc.association import global_ as glob
    from radarloc.association._hypotheses_kernel import hypotheses

    if not _accel.available():
        pytest.skip("numba unavailable: only the numpy path exists")
    g = np.random.default_rng(5)
    compared = 0
    for trial in range(300):
        model, det = _random_association_problem(g, trial)
        sig = 0.005 * g.uniform(0.5, 2, model.size)
        gate = float(g.choice([2.0, 4.0, 6.0]))
        det = [glob._collapse(d, 0.5 * sig[r]) for r, d in enumerate(det)]
        if sum(d.size > 0 for d in det) < 2:
            continue
        a, b = glob._best_seed_rows(model, det)
        need = int(g.integers(2, model.size + 1))
        front = bool(trial % 2)
        gate_w = np.array([gate * sig[r] * 2.0 for r in range(model.size)])
        circles = cand._circle_row(model, a), cand._circle_row(model, b)
        if circles[0] is None or circles[1] is None:  # a bistatic seed: numpy's intersect
            continue
        fast = hypotheses(det, circles, a, b, model.anchors, model.weights, gate_w, sig, need,
                          front)
        slow = glob._hypotheses_numpy(model, a, b, det, sig, gate_w, need, front)
        for x, y in zip(fast, slow, strict=True):
            assert x.dtype == y.dtype and x.shape == y.shape, trial
            np.testing.assert_array_equal(x, y, err_msg=str(trial))
        compared += fast[0].shape[0] > 0
    assert compared > 150  # of 300 random problems (174 with this seed)


def test_associate_rejects_a_sigma_of_the_wrong_size():
    model, det = _random_association_problem(np.random.default_rng(1), 1)
    with pytest.raises(ValidationError, match="sigma"):
        associate(det, model, sigma=np.full(model.size + 1, 0.005))


def test_associate_is_the_same_without_the_compiled_hypotheses(monkeypatch):
    from radarloc.association import global_ as glob

    g = np.random.default_rng(8)
    for trial in range(40):
        model, det = _random_association_problem(g, trial)
        fast = associate(det, model, sigma=0.005, front=bool(trial % 2))
        monkeypatch.setattr(glob, "hypotheses", lambda *args: None)
        slow = associate(det, model, sigma=0.005, front=bool(trial % 2))
        monkeypatch.undo()
        for name in ("positions", "covariance", "label", "score", "used"):
            np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), name)
