"""Weighted least-squares multilateration: round trips, closed forms, Monte Carlo vs CRLB."""

import numpy as np
import pytest

from radarloc import ConvergenceWarning, ValidationError
from radarloc.analysis import multilateration_covariance
from radarloc.geometry import MeasurementModel, multilaterate, solve_from_ranges

S2 = np.array([[-0.2, 0.0], [0.0, 0.0], [0.2, 0.0]])


def mixed_model_2d():
    # Three monostatic transceivers, the centre one also transmitting to both sides.
    return MeasurementModel.monostatic(S2) + MeasurementModel.bistatic(S2[[1, 1]], S2[[0, 2]])


def test_model_predict_and_jacobian_against_finite_differences():
    model = mixed_model_2d() + MeasurementModel.difference(S2[:1], S2[2:])
    p = np.array([0.3, 2.0])
    h = 1e-6
    fd = np.stack(
        [(model.predict(p + h * e) - model.predict(p - h * e)) / (2 * h) for e in np.eye(2)], -1
    )
    np.testing.assert_allclose(model.jacobian(p), fd, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(model.predict(p)[0], 2 * np.hypot(0.5, 2.0), rtol=1e-14)


def test_round_trip_2d_mixed():
    rng = np.random.default_rng(0)
    P = np.c_[rng.uniform(-3, 3, 3000), rng.uniform(0.5, 15, 3000)]
    model = mixed_model_2d()
    res = multilaterate(model.predict(P), model, sigma=1e-3)
    assert res.converged.all()
    np.testing.assert_allclose(res.position, P, atol=1e-9)
    assert res.position.shape == (3000, 2) and res.covariance.shape == (3000, 2, 2)


def test_round_trip_3d_and_difference_rows():
    rng = np.random.default_rng(1)
    s3 = np.array([[-0.3, 0, 0], [0.3, 0, 0], [0, 0, 0.4], [0, 0, -0.2]])
    model = MeasurementModel.monostatic(s3) + MeasurementModel.difference(s3[:1], s3[1:2])
    P = np.c_[rng.uniform(-2, 2, 500), rng.uniform(1, 10, 500), rng.uniform(-1, 1, 500)]
    res = multilaterate(model.predict(P), model)
    assert res.converged.all()
    np.testing.assert_allclose(res.position, P, atol=1e-8)


def test_equals_closed_form_with_two_measurements():
    P = np.array([[0.12, 3.0], [-0.5, 7.0]])
    r = np.hypot(P[:, None, 0] - S2[[0, 2], 0], P[:, None, 1])
    closed = solve_from_ranges("two_circles", r, sensors=(-0.2, 0.2)).best()
    model = MeasurementModel.ranges(S2[[0, 2]])
    fused = multilaterate(r, model)
    np.testing.assert_allclose(fused.position, closed, atol=1e-10)


def test_monte_carlo_matches_crlb():
    """Empirical covariance of the WLS fix against (J^T W J)^-1 (within 10 %).

    20000 trials estimate each variance to sqrt(2/20000) = 1 % (one sigma)."""
    rng = np.random.default_rng(7)
    model = mixed_model_2d()
    p = np.array([0.25, 4.0])
    sigma = np.array([1e-3, 1e-3, 1e-3, 2e-3, 2e-3])
    z = model.predict(p) + rng.normal(0, 1, (20000, model.size)) * sigma
    res = multilaterate(z, model, sigma=sigma)
    emp = np.cov(res.position.T)
    crlb = multilateration_covariance(model, p, sigma=sigma)
    assert np.linalg.norm(emp - crlb) / np.linalg.norm(crlb) < 0.1
    # Evaluated at the estimate, not the truth: differs at the order sigma / range.
    np.testing.assert_allclose(res.covariance[0], crlb, rtol=2e-2)
    # The cost is chi-square with M - D degrees of freedom.
    assert abs(res.cost.mean() - res.dof) < 0.05 * res.dof


def test_correlated_covariance_whitening():
    rng = np.random.default_rng(8)
    model = MeasurementModel.ranges(S2[1:2]) + MeasurementModel.difference(S2[[0, 2]], S2[[1, 1]])
    # Differences R1 - R0 and R2 - R0 share R0: build their covariance from independent ranges.
    A = np.array([[1.0, 0, 0], [-1, 1, 0], [-1, 0, 1]])  # (R0, R1, R2) -> rows
    sr = 1e-3
    cov = A @ A.T * sr**2
    p = np.array([0.3, 2.0])
    r = np.hypot(p[0] - S2[[1, 0, 2], 0], p[1])
    noisy = (r + rng.normal(0, sr, (20000, 3))) @ A.T
    res = multilaterate(noisy, model, covariance=cov)
    emp = np.cov(res.position.T)
    crlb = multilateration_covariance(model, p, covariance=cov)
    assert np.linalg.norm(emp - crlb) / np.linalg.norm(crlb) < 0.1


def test_collinear_sensors_in_3d_give_nan_covariance():
    s = np.array([[0, 0, -0.2], [0, 0, 0.0], [0, 0, 0.2]])  # a vertical stack
    model = MeasurementModel.monostatic(s)
    p = np.array([0.0, 5.0, 0.3])
    res = multilaterate(model.predict(p), model, initial=[0.0, 4.0, 0.0])
    assert np.isnan(res.covariance).all()  # azimuth about the stack is not observable
    np.testing.assert_allclose(np.linalg.norm(res.residuals), 0, atol=1e-9)


def test_non_convergence_warns():
    model = mixed_model_2d()
    z = model.predict([0.3, 4.0]) + np.array([0.0, 1e-3, 0, 0, 0])
    with pytest.warns(ConvergenceWarning, match="did not converge"):
        multilaterate(z, model, max_iter=1)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"lengths": [1.0, 2.0]}, "5 values"),
        ({"lengths": [1.0, np.nan, 1, 1, 1]}, "NaN"),
        ({"sigma": -1.0}, "sigma must be > 0"),
        ({"sigma": 1.0, "covariance": np.eye(5)}, "not both"),
        ({"covariance": -np.eye(5)}, "positive definite"),
        ({"covariance": np.eye(3)}, "shape"),
        ({"forward": [0, 0]}, "forward"),
        ({"lengths": [-1.0, 1, 1, 1, 1]}, "must be >= 0"),
    ],
)
def test_bad_input(kwargs, match):
    model = mixed_model_2d()
    args = {"lengths": model.predict([0.1, 3.0])}
    args.update(kwargs)
    lengths = args.pop("lengths")
    with pytest.raises(ValidationError, match=match):
        multilaterate(lengths, model, **args)


def test_model_bad_input():
    with pytest.raises(ValidationError, match="tx == rx"):
        MeasurementModel.bistatic([[0, 0]], [[0, 0]])
    with pytest.raises(ValidationError, match="coordinates"):
        MeasurementModel.monostatic([[0, 0, 0, 0]])
    with pytest.raises(ValidationError, match="cannot join"):
        MeasurementModel.monostatic([[0, 0]]) + MeasurementModel.monostatic([[0, 0, 0]])
    with pytest.raises(ValidationError, match="cannot determine"):
        multilaterate([1.0], MeasurementModel.monostatic([[0, 0]]))


from hypothesis import assume, given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@given(
    x=st.floats(-3, 3),
    y=st.floats(0.3, 12),
    d=st.floats(0.02, 1.0),
    shift=st.floats(-5, 5),
    angle=st.floats(-np.pi, np.pi),
)
def test_property_multilaterate_invariance(x, y, d, shift, angle):
    """Noise-free fix is exact, and moves with a rigid motion of the whole scene."""
    s = np.array([[-d, 0.0], [0.0, 0.0], [d, 0.0]])
    p = np.array([x, y])
    assume(np.isfinite(np.linalg.cond(MeasurementModel.ranges(s).jacobian(p))))
    model = MeasurementModel.monostatic(s) + MeasurementModel.bistatic(s[[1]], s[[2]])
    assume(np.linalg.cond(model.jacobian(p)) < 1e4)
    res = multilaterate(model.predict(p), model)
    np.testing.assert_allclose(res.position, p, atol=1e-7)
    R = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    t = np.array([shift, -shift / 2])
    moved = MeasurementModel.monostatic(s @ R.T + t) + MeasurementModel.bistatic(
        s[[1]] @ R.T + t, s[[2]] @ R.T + t
    )
    fwd = R @ [0.0, 1.0]
    res2 = multilaterate(moved.predict(p @ R.T + t), moved, forward=fwd)
    np.testing.assert_allclose(res2.position, p @ R.T + t, atol=1e-6)


def test_batch_equals_loop():
    rng = np.random.default_rng(5)
    model = mixed_model_2d()
    P = np.c_[rng.uniform(-2, 2, 30), rng.uniform(1, 8, 30)]
    z = model.predict(P) + rng.normal(0, 1e-3, (30, model.size))
    batch = multilaterate(z, model, sigma=1e-3)
    for i in range(30):
        one = multilaterate(z[i], model, sigma=1e-3)
        np.testing.assert_allclose(one.position, batch.position[i], atol=1e-9)
        np.testing.assert_allclose(one.covariance, batch.covariance[i], rtol=1e-9)


def test_3d_closed_form_start_is_exact_for_a_planar_array():
    # Four transceivers on the bumper plane y = 0 (two heights, two lateral positions).
    s3 = np.array([[-0.4, 0, 0.3], [0.4, 0, 0.3], [-0.4, 0, 0.6], [0.3, 0, 0.65]])
    model = MeasurementModel.monostatic(s3)
    rng = np.random.default_rng(4)
    P = np.c_[rng.uniform(-3, 3, 200), rng.uniform(1, 20, 200), rng.uniform(0, 2, 200)]
    res = multilaterate(model.predict(P), model, forward=[0, 1, 0])
    np.testing.assert_allclose(res.position, P, atol=1e-8)
    assert res.n_iter.max() <= 1  # the start already solves it
