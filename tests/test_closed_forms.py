"""The four closed forms of Shishanov 2019: round trips, agreement with intersect, bad input."""

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from radarloc import DegenerateGeometryError, ValidationError
from radarloc.analysis import method_jacobian
from radarloc.geometry import (
    METHODS,
    Circle,
    Ellipse,
    Hyperbola,
    circle_ellipse,
    circle_hyperbola,
    intersect,
    solve_from_ranges,
    two_circles,
    two_hyperbolas,
)

THREE = ("circle_hyperbola", "circle_ellipse", "two_hyperbolas")


def ranges_to(points, sensors):
    s = np.asarray(sensors, dtype=float)
    return np.hypot(points[..., None, 0] - s, points[..., None, 1])


def nearest_error(res, points):
    d = np.linalg.norm(res.points - points[..., None, :], axis=-1)
    return np.where(res.valid, d, np.inf).min(axis=-1)


def targets(n, seed):
    rng = np.random.default_rng(seed)
    return np.c_[rng.uniform(-3, 3, n), rng.uniform(0.2, 15, n)]


def solve_scene(method, n, seed, *, pair=(-0.3, 0.25), three=(0.05, -0.3, 0.4)):
    """Random targets, their exact ranges and the method's solution."""
    pts = targets(n, seed)
    sensors = pair if method == "two_circles" else three
    r = ranges_to(pts, sensors)
    return pts, sensors, r, solve_from_ranges(method, r, sensors=sensors)


def conditioning_tol(method, pts, sensors):
    """1e-9 m, widened where the method is ill-conditioned: rounding of the lengths
    (~1e-15 relative) times the Jacobian's norm (Shishanov 2019 Sect IV)."""
    J = method_jacobian(method, pts, sensors=sensors)
    gain = np.nan_to_num(np.abs(J).max(axis=(-1, -2)), nan=np.inf)
    return np.maximum(1e-9, 1e-15 * gain * np.abs(pts).max(axis=-1) * 10), gain


@pytest.mark.parametrize("method", list(METHODS))
def test_round_trip(method):
    pts, sensors, _, res = solve_scene(method, 5000, 1)
    tol, gain = conditioning_tol(method, pts, sensors)
    err = nearest_error(res, pts)
    good = gain < 1e5  # leave out the (measure-zero) tangent configurations
    assert good.mean() > 0.97
    assert np.all(err[good] <= tol[good]), np.max(err[good] / tol[good])
    assert np.all(err[good] <= 1e-9) or method in ("circle_ellipse", "two_hyperbolas")


def test_round_trip_1e9_for_the_well_conditioned_methods():
    pts = targets(5000, 2)
    for method, sensors in (("two_circles", (-0.2, 0.2)), ("circle_hyperbola", (0.0, -0.2, 0.2))):
        res = solve_from_ranges(method, ranges_to(pts, sensors), sensors=sensors)
        assert np.all(nearest_error(res, pts) <= 1e-9), method


@pytest.mark.parametrize("method", list(METHODS))
def test_closed_form_equals_intersect(method):
    pts, sensors, r, res = solve_scene(method, 800, 5)
    s = np.c_[np.asarray(sensors), np.zeros(len(sensors))]
    if method == "two_circles":
        a, b = Circle(s[0], r[:, 0]), Circle(s[1], r[:, 1])
    elif method == "circle_hyperbola":
        a, b = Circle(s[0], r[:, 0]), Hyperbola(s[1], s[2], r[:, 1] - r[:, 2])
    elif method == "circle_ellipse":
        a, b = Circle(s[0], r[:, 0]), Ellipse(s[1], s[2], r[:, 1] + r[:, 2])
    else:
        a, b = Hyperbola(s[1], s[0], r[:, 1] - r[:, 0]), Hyperbola(s[2], s[0], r[:, 2] - r[:, 0])
    gen = intersect(a, b)
    upper = gen.valid & (gen.points[..., 1] >= 0)
    _, gain = conditioning_tol(method, pts, sensors)
    good = gain < 1e4
    for i in np.nonzero(good)[0]:
        mine = res.points[i][res.valid[i]]
        theirs = gen.points[i][upper[i]]
        assert len(mine) == len(theirs), (i, mine, theirs)
        for q in mine:
            assert np.min(np.linalg.norm(theirs - q, axis=1)) < 1e-9


@pytest.mark.parametrize("method", list(METHODS))
def test_batch_equals_loop_and_broadcasting(method):
    _, sensors, r, batch = solve_scene(method, 40, 9, pair=(-0.2, 0.2), three=(0.0, -0.2, 0.2))
    for i in range(40):
        one = solve_from_ranges(method, r[i], sensors=sensors)
        np.testing.assert_array_equal(one.valid, batch.valid[i])
        np.testing.assert_allclose(one.points, batch.points[i], rtol=1e-15, atol=1e-15)
    # Sensors as arrays broadcast too (a baseline sweep in one call).
    d = np.array([0.1, 0.2, 0.3])[:, None]
    p = np.array([0.05, 4.0])
    rr = [np.hypot(p[0] - x, p[1]) for x in (0 * d, -d, d)]
    out = two_hyperbolas(rr[1] - rr[0], rr[2] - rr[0], sensors=(0 * d, -d, d))
    assert out.points.shape == (3, 1, 1, 2)
    np.testing.assert_allclose(out.points[:, 0, 0], np.broadcast_to(p, (3, 2)), atol=1e-9)


def test_paper_frames_and_mirror_candidates():
    # Shishanov 2019 eq 4 frame: sensors at 0 and d.
    np.testing.assert_allclose(two_circles(5.0, 5.0, sensors=(0.0, 6.0)).points, [[3, 4]])
    # Shishanov 2019 eq 11 frame: central sensor at 0, sides at -d and +d; both signs of eq 11.
    p = np.array([0.12, 3.0])
    r = ranges_to(p, (0.0, -0.2, 0.2))
    res = circle_hyperbola(r[0], r[1] - r[2], sensors=(0.0, -0.2, 0.2))
    assert res.valid.tolist() == [True, False]
    np.testing.assert_allclose(res.points[0], p, atol=1e-12)
    both = circle_hyperbola(r[0], r[1] - r[2], sensors=(0.0, -0.2, 0.2), check_sign=False)
    assert both.valid.all()  # the paper's G2 (Shishanov 2019 eq 25) keeps the mirror image
    np.testing.assert_allclose(both.points[1], [-p[0], p[1]], atol=1e-12)
    # Circle and ellipse: both mirror images satisfy every measurement.
    ce = circle_ellipse(r[0], r[1] + r[2], sensors=(0.0, -0.2, 0.2))
    np.testing.assert_allclose(ce.points, [p, [-p[0], p[1]]], atol=1e-9)


def test_eq11_matches_paper_formula():
    """Shishanov 2019 eq 11 verbatim (central sensor at 0, sides at -d, +d) against ours."""
    d, p = 0.2, np.array([0.07, 2.5])
    r0, r1, r2 = ranges_to(p, (0.0, -d, d))
    h = (r1 - r2) / 2
    y = np.sqrt(d**2 * r0**2 - r0**2 * h**2 - h**2 * d**2 + h**4) / d
    res = circle_hyperbola(r0, r1 - r2, sensors=(0.0, -d, d))
    np.testing.assert_allclose(res.points[0], [np.sqrt(r0**2 - y**2), y], rtol=1e-12)


def test_target_on_baseline_and_noisy_miss():
    # Exactly on the baseline (tangent circles): y = 0 is returned.
    res = two_circles(1.0, 0.6, sensors=(0.0, 0.4))
    np.testing.assert_allclose(res.points[0], [1.0, 0.0], atol=1e-7)
    # Noise pushing the circles apart: no solution, NaN, not an exception.
    res = two_circles(1.0, 0.5, sensors=(0.0, 0.4))
    assert not res.valid.any() and np.isnan(res.points).all()
    assert np.isnan(res.best()).all()
    # Ellipse sum below the focal distance: empty.
    assert not circle_ellipse(1.0, 0.3, sensors=(0.0, -0.2, 0.2)).valid.any()
    # Hyperbola difference above the focal distance: empty.
    assert not circle_hyperbola(1.0, 0.5, sensors=(0.0, -0.2, 0.2)).valid.any()


@pytest.mark.parametrize(
    "call, exc, match",
    [
        (lambda: two_circles(1.0, 1.0, sensors=(0.0, 0.0)), DegenerateGeometryError, "coincide"),
        (
            lambda: two_hyperbolas(0.1, 0.1, sensors=(0.0, 0.0, 0.2)),
            DegenerateGeometryError,
            "coincide",
        ),
        (lambda: two_circles(-1.0, 1.0, sensors=(0.0, 1.0)), ValidationError, "r1 must be >= 0"),
        (lambda: two_circles(np.nan, 1.0, sensors=(0.0, 1.0)), ValidationError, "NaN"),
        (lambda: two_circles(np.inf, 1.0, sensors=(0.0, 1.0)), ValidationError, "finite"),
        (
            lambda: two_circles([1.0, 2.0], [1.0, 2.0, 3.0], sensors=(0.0, 1.0)),
            ValidationError,
            "broadcast",
        ),
        (lambda: two_circles(1.0, 1.0, sensors=(0.0,)), ValidationError, "2 positions"),
        (lambda: two_circles(1.0, 1.0, sensors=None), ValidationError, "sensors="),
        (lambda: circle_ellipse(1.0, "a", sensors=(0, 1, 2)), ValidationError, "r_sum"),
        (lambda: circle_hyperbola(1.0, 1j, sensors=(0, 1, 2)), ValidationError, "complex"),
        (
            lambda: solve_from_ranges("three_circles", [1, 1], sensors=(0, 1)),
            ValidationError,
            "not one of",
        ),
        (
            lambda: solve_from_ranges("two_circles", [1, 1, 1], sensors=(0, 1)),
            ValidationError,
            "2 values",
        ),
    ],
    ids=[
        "zero-baseline",
        "coincident-three",
        "negative",
        "nan",
        "inf",
        "shapes",
        "n-sensors",
        "no-sensors",
        "string",
        "complex",
        "unknown-method",
        "ranges-shape",
    ],
)
def test_bad_input(call, exc, match):
    with pytest.raises(exc, match=match):
        call()


pos = st.floats(-2.0, 2.0)


@given(
    x=pos,
    y=st.floats(0.05, 20.0),
    s=st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3, unique=True),
    shift=st.floats(-5, 5),
)
def test_property_translation_and_relabelling(x, y, s, shift):
    """Moving target and sensors along the baseline moves the answer; swapping the side
    sensors (and the sign of the difference) changes nothing."""
    s = np.array(s)
    assume(np.min(np.abs(np.subtract.outer(s, s)) + np.eye(3)) > 1e-2)
    p = np.array([x, y])
    for method in THREE:
        sens = tuple(s)
        J = method_jacobian(method, p, sensors=sens)
        assume(np.isfinite(J).all() and np.abs(J).max() < 1e3)
    r = ranges_to(p, s)
    for method in THREE:
        res = solve_from_ranges(method, r, sensors=tuple(s))
        assert nearest_error(res, p) < 1e-7
        moved = solve_from_ranges(method, r, sensors=tuple(s + shift))
        assert nearest_error(moved, p + [shift, 0]) < 1e-7
        swapped = solve_from_ranges(method, r[[0, 2, 1]], sensors=(s[0], s[2], s[1]))
        assert nearest_error(swapped, p) < 1e-7
    res = two_circles(r[1], r[2], sensors=(s[1], s[2]))
    assert nearest_error(res, p) < 1e-7
    assert nearest_error(two_circles(r[2], r[1], sensors=(s[2], s[1])), p) < 1e-7


@given(r1=st.floats(0, 10), r2=st.floats(0, 10), d=st.floats(1e-6, 10))
def test_property_never_a_wrong_point(r1, r2, d):
    """Any ranges: either no solution or a point that reproduces the ranges."""
    res = two_circles(r1, r2, sensors=(0.0, d))
    if res.valid.any():
        q = res.points[0]
        scale = max(r1, r2, d)
        assert abs(np.hypot(q[0], q[1]) - r1) < 1e-6 * scale
        assert abs(np.hypot(q[0] - d, q[1]) - r2) < 1e-6 * scale
    else:
        assert np.isnan(res.points).all()
