"""The general conic intersection against known cases and round trips."""

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from radarloc import ValidationError
from radarloc.geometry import Circle, Ellipse, Hyperbola, intersect
from radarloc.results import IntersectStatus


def conic_through(kind, p, a1, a2):
    """A conic of the given kind with anchors a1, a2 that passes through p."""
    r1, r2 = np.linalg.norm(p - a1, axis=-1), np.linalg.norm(p - a2, axis=-1)
    if kind == "circle":
        return Circle(a1, r1)
    if kind == "ellipse":
        return Ellipse(a1, a2, r1 + r2)
    return Hyperbola(a1, a2, r1 - r2)


def contains(res, p, tol):
    d = np.linalg.norm(res.points - np.asarray(p)[..., None, :], axis=-1)
    return np.where(res.valid, d, np.inf).min(axis=-1) <= tol


def test_two_circles_textbook():
    res = intersect(Circle([0, 0], 5.0), Circle([6, 0], 5.0))
    assert res.status == IntersectStatus.OK
    np.testing.assert_allclose(res.points[res.valid], [[3, -4], [3, 4]], atol=1e-12)


@pytest.mark.parametrize(
    "a, b, status, count",
    [
        (Circle([0, 0], 5.0), Circle([10, 0], 5.0), IntersectStatus.TANGENT, 1),  # external
        (Circle([0, 0], 5.0), Circle([2, 0], 3.0), IntersectStatus.TANGENT, 1),  # internal
        (Circle([0, 0], 5.0), Circle([11, 0], 5.0), IntersectStatus.NO_INTERSECTION, 0),
        (Circle([0, 0], 5.0), Circle([1, 0], 1.0), IntersectStatus.NO_INTERSECTION, 0),  # nested
        (Circle([0, 0], 5.0), Circle([0, 0], 5.0), IntersectStatus.COINCIDENT, 0),
        (
            Circle([0, 0], 5.0),
            Circle([0, 0], 4.0),
            IntersectStatus.NO_INTERSECTION,
            0,
        ),  # concentric
        (Ellipse([-1, 0], [1, 0], 1.0), Circle([0, 0], 1.0), IntersectStatus.EMPTY_CONIC, 0),
        (Hyperbola([-1, 0], [1, 0], 3.0), Circle([0, 0], 1.0), IntersectStatus.EMPTY_CONIC, 0),
        (
            Ellipse([-1, 0], [1, 0], 3.0),
            Ellipse([-1, 0], [1, 0], 3.0),
            IntersectStatus.COINCIDENT,
            0,
        ),
        (
            Hyperbola([-1, 0], [1, 0], 0.0),
            Hyperbola([-1, 0], [1, 0], 0.0),
            IntersectStatus.COINCIDENT,
            0,
        ),
        (Circle([0, 0], 5.0), Ellipse([-1, 0], [1, 0], 10.1), IntersectStatus.OK, 4),
        (Circle([0, 0], 5.0), Ellipse([-1, 0], [1, 0], 10.0), IntersectStatus.TANGENT, 2),
    ],
    ids=[
        "ext-tangent",
        "int-tangent",
        "apart",
        "nested",
        "same",
        "concentric",
        "empty-ellipse",
        "empty-hyperbola",
        "same-ellipse",
        "same-bisector",
        "4-points",
        "2-tangencies",
    ],
)
def test_special_cases(a, b, status, count):
    res = intersect(a, b)
    assert res.status == status, res.reason()
    assert res.count == count
    assert np.isnan(res.points[~res.valid]).all()  # never a plausible wrong point


def test_tangent_point_is_exact():
    res = intersect(Circle([0, 0], 5.0), Circle([10, 0], 5.0))
    np.testing.assert_allclose(res.points[0], [5.0, 0.0], atol=1e-7)


def test_hyperbola_branch_is_respected():
    # Both branches of the squared equation meet the circle; only one is the measurement.
    f1, f2 = np.array([-1.0, 0]), np.array([1.0, 0])
    res = intersect(Circle([0, 0], 2.0), Hyperbola(f1, f2, 1.0))
    pts = res.points[res.valid]
    assert len(pts) == 2 and np.all(pts[:, 0] > 0)
    r1 = np.linalg.norm(pts - f1, axis=1) - np.linalg.norm(pts - f2, axis=1)
    np.testing.assert_allclose(r1, 1.0, atol=1e-12)


KINDS = ["circle", "ellipse", "hyperbola"]


@pytest.mark.parametrize("ka", KINDS)
@pytest.mark.parametrize("kb", KINDS)
def test_round_trip_random_foci_anywhere(ka, kb):
    """Conics built through a known point P (foci anywhere) must intersect at P."""
    rng = np.random.default_rng(42)
    n = 2000
    p = rng.uniform(-10, 10, (n, 2))
    anchors = rng.uniform(-10, 10, (4, n, 2))
    a = conic_through(ka, p, anchors[0], anchors[1])
    b = conic_through(kb, p, anchors[2], anchors[3])
    res = intersect(a, b)
    # Tolerance: 1e-9 m at unit conditioning, scaled by the crossing angle (a shallow
    # crossing moves the point by (rounding of the lengths) / sin(angle)).
    ga, gb = a.gradient(p), b.gradient(p)
    sin = np.abs(ga[:, 0] * gb[:, 1] - ga[:, 1] * gb[:, 0]) / (
        np.linalg.norm(ga, axis=1) * np.linalg.norm(gb, axis=1)
    )
    well = sin > 1e-3
    tol = 1e-9 / np.maximum(sin, 1e-3)
    found = contains(res, p, tol)
    assert found[well].all(), f"missed {np.sum(~found[well])} of {well.sum()}"
    # Every valid point is a true intersection (unsquared equations hold).
    pts = np.where(res.valid[..., None], res.points, 0.0)
    assert np.all(np.abs(a.residual(pts.transpose(1, 0, 2)).T)[res.valid] < 1e-8)
    assert np.all(np.abs(b.residual(pts.transpose(1, 0, 2)).T)[res.valid] < 1e-8)


def test_batch_equals_loop():
    rng = np.random.default_rng(3)
    p = rng.uniform(-5, 5, (50, 2))
    an = rng.uniform(-5, 5, (4, 50, 2))
    a = conic_through("ellipse", p, an[0], an[1])
    b = conic_through("hyperbola", p, an[2], an[3])
    batch = intersect(a, b)
    for i in range(50):
        one = intersect(
            Ellipse(an[0, i], an[1, i], a.level[i]), Hyperbola(an[2, i], an[3, i], b.level[i])
        )
        np.testing.assert_array_equal(one.valid, batch.valid[i])
        np.testing.assert_allclose(one.points, batch.points[i], atol=1e-12)


def test_batch_broadcasting_shapes():
    res = intersect(Circle(np.zeros((3, 1, 2)), np.full((3, 1), 5.0)), Circle([[6.0, 0]] * 4, 5.0))
    assert res.points.shape == (3, 4, 4, 2) and res.status.shape == (3, 4)


coords = st.floats(-20, 20, allow_nan=False)


@given(
    p=st.tuples(coords, coords),
    anchors=st.lists(st.tuples(coords, coords), min_size=4, max_size=4),
    kinds=st.tuples(st.sampled_from(KINDS), st.sampled_from(KINDS)),
    shift=st.tuples(coords, coords),
    angle=st.floats(0, 2 * np.pi),
)
def test_property_invariance(p, anchors, kinds, shift, angle):
    """Translation and rotation of the whole problem move the solutions with it."""
    p = np.array(p)
    an = np.array(anchors)
    assume(np.linalg.norm(an[0] - an[1]) > 1e-2 and np.linalg.norm(an[2] - an[3]) > 1e-2)
    assume(np.min(np.linalg.norm(an - p, axis=1)) > 1e-2)
    a = conic_through(kinds[0], p, an[0], an[1])
    b = conic_through(kinds[1], p, an[2], an[3])
    ga, gb = a.gradient(p), b.gradient(p)
    # Leave out degenerate curves at p (a hyperbola with |difference| = focal distance is a
    # ray, an ellipse with sum = focal distance a segment: zero gradient on them).
    assume(min(np.linalg.norm(ga), np.linalg.norm(gb)) > 1e-3)
    sin = abs(ga[0] * gb[1] - ga[1] * gb[0]) / (np.linalg.norm(ga) * np.linalg.norm(gb))
    assume(sin > 1e-2)
    res = intersect(a, b)
    assert contains(res, p, 1e-7)
    R = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    t = np.array(shift)
    move = lambda q: q @ R.T + t  # noqa: E731
    a2 = conic_through(kinds[0], move(p), move(an[0]), move(an[1]))
    b2 = conic_through(kinds[1], move(p), move(an[2]), move(an[3]))
    res2 = intersect(a2, b2)
    assert res2.count == res.count
    moved = move(res.points[res.valid])
    for q in moved:
        assert contains(res2, q, 1e-6)


def test_bad_input():
    with pytest.raises(ValidationError, match="radius"):
        Circle([0, 0], -1.0)
    with pytest.raises(ValidationError, match="NaN"):
        Circle([0, np.nan], 1.0)
    with pytest.raises(ValidationError, match="center"):
        Circle([0, 0, 0, 0], 1.0)
    with pytest.raises(ValidationError, match="Circle, Ellipse or Hyperbola"):
        intersect(Circle([0, 0], 1.0), "circle")
    with pytest.raises(ValidationError, match="broadcast"):
        intersect(Circle(np.zeros((3, 2)), np.ones(3)), Circle(np.zeros((4, 2)), np.ones(4)))
    with pytest.raises(ValidationError, match="complex"):
        Circle([0, 0], 1 + 1j)


@given(
    an=st.lists(st.tuples(coords, coords), min_size=4, max_size=4),
    levels=st.tuples(st.floats(0, 40), st.floats(-40, 40)),
    kinds=st.tuples(st.sampled_from(KINDS), st.sampled_from(KINDS)),
    squeeze=st.sampled_from([1.0, 1e-3, 1e-6]),
)
def test_property_never_a_wrong_point(an, levels, kinds, squeeze):
    """Arbitrary (often non-intersecting, tiny-baseline) conics: every returned point
    satisfies both unsquared equations; everything else is NaN."""
    an = np.array(an)
    an[1] = an[0] + squeeze * (an[1] - an[0])  # near-degenerate focal pairs
    an[3] = an[2] + squeeze * (an[3] - an[2])
    assume(np.linalg.norm(an[0] - an[1]) > 0 and np.linalg.norm(an[2] - an[3]) > 0)

    def make(kind, a1, a2, lev):
        if kind == "circle":
            return Circle(a1, abs(lev))
        if kind == "ellipse":
            return Ellipse(a1, a2, abs(lev))
        return Hyperbola(a1, a2, lev)

    a = make(kinds[0], an[0], an[1], levels[0])
    b = make(kinds[1], an[2], an[3], levels[1])
    res = intersect(a, b)
    scale = max(np.abs(an).max(), abs(levels[0]), abs(levels[1]), 1e-300)
    for q in res.points[res.valid]:
        assert abs(a.residual(q)) <= 1e-8 * scale
        assert abs(b.residual(q)) <= 1e-8 * scale
    assert np.isnan(res.points[~res.valid]).all()
