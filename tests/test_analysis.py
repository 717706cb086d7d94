"""Accuracy analysis: paper reference values, Jacobians, Monte Carlo, ambiguity area."""

import numpy as np
import pytest

from radarloc import ValidationError
from radarloc.analysis import (
    ambiguity_area,
    detection_probability,
    detection_snr,
    gdop,
    gdop_map,
    height_resolution,
    measurement_covariance,
    method_covariance,
    method_jacobian,
    multilateration_covariance,
    position_rmse,
    range_resolution,
    range_std,
    rmse_vs_baseline,
    rmse_vs_cross_range,
)
from radarloc.constants import C
from radarloc.geometry import METHODS, MeasurementModel, get_method


def test_detection_snr_reference_value():
    # Shishanov 2019 eq 23 with Pd = 0.9, Pfa = 1e-6 gives q_out = 16.13 (Shishanov 2019 Sect IV).
    assert round(float(detection_snr(0.9, 1e-6)), 2) == 16.13


def test_detection_probability_inverts_eq23():
    q = detection_snr([0.5, 0.9, 0.99], 1e-6)
    np.testing.assert_allclose(detection_probability(q, 1e-6), [0.5, 0.9, 0.99], rtol=1e-12)


def test_range_resolution_reference_values():
    # Shishanov 2019 eq 3: 4, 8, 16 GHz -> about 3.75, 1.9 and just under 1 cm (its Sect II).
    np.testing.assert_allclose(
        range_resolution([4e9, 8e9, 16e9]) * 100, [3.75, 1.87, 0.94], atol=0.005
    )


def test_height_resolution_eq2_and_exact():
    # Shishanov 2019 eq 2 at 50 m for a 1.2 m head height (Shishanov 2019 Fig 2).
    approx = height_resolution(50.0, 1.2, bandwidth=8e9)
    np.testing.assert_allclose(approx, C / 16e9 * np.sqrt(1 + (50 / 1.2) ** 2))
    # At 50 m no lower point is a range cell closer (r2 - dR < r_G): eq 2's 0.78 m is the
    # far-field linearisation past its validity; the exact answer is "not resolvable".
    assert np.isnan(height_resolution(50.0, 1.2, bandwidth=8e9, exact=True))
    exact = height_resolution(10.0, 1.2, bandwidth=8e9, exact=True)
    approx = height_resolution(10.0, 1.2, bandwidth=8e9)
    assert abs(exact - approx) / exact < 0.1
    far = height_resolution(10.0, 5.0, bandwidth=16e9, exact=True)
    assert abs(far - height_resolution(10.0, 5.0, bandwidth=16e9)) / far < 0.01
    # Exact resolution really separates the slant ranges by dR.
    dr = C / 16e9
    h1 = 1.2 - exact
    np.testing.assert_allclose(np.hypot(10, 1.2) - np.hypot(10, h1), dr, rtol=1e-9)


def test_range_std_sect_iv():
    sr = range_std(16.13, 4e9)
    np.testing.assert_allclose(sr, C / (2 * 16.13 * 2 * np.pi * 4e9))


def solve_point(method, xi, sensors):
    res = get_method(method).solve(xi[0], xi[1], sensors=sensors)
    return res.points[0] if res.valid[0] else res.points[1]


@pytest.mark.parametrize("method", list(METHODS))
def test_jacobian_against_finite_differences(method):
    sensors = (-0.3, 0.25) if method == "two_circles" else (0.05, -0.3, 0.4)
    p = np.array([0.41, 2.7])
    m = get_method(method)
    r = np.hypot(p[0] - np.asarray(sensors), p[1])
    xi = m.range_map @ r
    J = method_jacobian(method, p, sensors=sensors)
    h = 1e-6
    fd = np.empty((2, 2))
    for k in range(2):
        e = np.eye(2)[k] * h
        fd[:, k] = (solve_point(method, xi + e, sensors) - solve_point(method, xi - e, sensors)) / (
            2 * h
        )
    np.testing.assert_allclose(J, fd, rtol=1e-5, atol=1e-8)


def test_two_circles_jacobian_is_errata_eq18():
    """Shishanov 2019 eq 18 corrected (errata): sensors at x = 0 and x = d."""
    d, p = 0.3, np.array([0.1, 2.0])
    R1, R2 = np.hypot(p[0], p[1]), np.hypot(p[0] - d, p[1])
    x, y = p
    expected = np.array([[R1 / d, -R2 / d], [R1 * (1 - x / d) / y, R2 * x / (d * y)]])
    np.testing.assert_allclose(
        method_jacobian("two_circles", p, sensors=(0.0, d)), expected, rtol=1e-12
    )


@pytest.mark.parametrize("method", list(METHODS))
def test_monte_carlo_covariance_matches_propagation(method):
    """Gaussian range noise -> closed form -> empirical covariance vs J C J^T (10 %).

    40000 trials: each variance to sqrt(2/40000) = 0.7 %; sigma small enough that the
    first-order expansion holds (errors << distances)."""
    rng = np.random.default_rng(11)
    sensors = (-0.5, 0.5) if method == "two_circles" else (0.0, -0.5, 0.5)
    p = np.array([0.6, 3.0])
    sigma = 2e-5
    m = get_method(method)
    r = np.hypot(p[0] - np.asarray(sensors), p[1])
    noisy = r + rng.normal(0, sigma, (40000, len(sensors)))
    xi = noisy @ m.range_map.T
    res = m.solve(xi[:, 0], xi[:, 1], sensors=sensors)
    d = np.linalg.norm(res.points - p, axis=-1)
    pick = np.argmin(np.where(res.valid, d, np.inf), axis=-1)
    est = np.take_along_axis(res.points, pick[:, None, None], axis=1)[:, 0]
    assert np.isfinite(est).all()
    emp = np.cov(est.T)
    pred = method_covariance(method, p, sensors=sensors, sigma_range=sigma)
    assert np.linalg.norm(emp - pred) / np.linalg.norm(pred) < 0.1
    if method == "two_hyperbolas":
        # Paper Shishanov 2019 eq 17 treats the two differences as independent; they share R0.
        naive = method_covariance(method, p, sensors=sensors, sigma_range=sigma, correlated=False)
        assert np.linalg.norm(emp - naive) / np.linalg.norm(naive) > 0.1


def test_measurement_covariance_structure():
    s = 1e-3
    np.testing.assert_allclose(
        measurement_covariance("circle_hyperbola", s), np.diag([1, 2]) * s * s
    )
    np.testing.assert_allclose(
        measurement_covariance("two_hyperbolas", s), [[2 * s * s, s * s], [s * s, 2 * s * s]]
    )


def test_fig6_ordering():
    """Shishanov 2019 Fig 6: 'circle and ellipse' and 'two hyperbolas' are far worse at small
    baselines than 'two circles' and 'circle and hyperbola'."""
    sr = range_std(detection_snr(0.9, 1e-6), 4e9)
    d = np.array([0.05, 0.1, 0.2])
    curves = {m: rmse_vs_baseline(m, d, sigma_range=sr, cross_range=0.2) for m in METHODS}
    good = np.maximum(curves["two_circles"], curves["circle_hyperbola"])
    assert np.all(curves["circle_ellipse"] > 10 * good)
    assert np.all(curves["two_hyperbolas"] > 10 * good)
    assert np.all(np.diff(curves["two_circles"]) < 0)  # longer baseline, smaller error
    # On the perpendicular through the central sensor the circle and ellipse are tangent.
    assert np.isinf(rmse_vs_baseline("circle_ellipse", [0.1], sigma_range=sr)).all()


def test_fig11_minimum_at_broadside():
    sr = range_std(16.13, 4e9)
    x = np.linspace(-5, 5, 41)
    s = rmse_vs_cross_range("two_circles", x, sigma_range=sr, spacing=0.2)
    assert s.shape == (41, 2)
    assert np.argmin(s[:, 0]) == 20


def test_ambiguity_area_exact_vs_monte_carlo_and_linear():
    lam = C / 2e9
    ant = np.array([[-20 * lam, 0], [20 * lam, 0]])
    w = 0.1 * lam
    for p in ([0.0, 20 * lam], [15 * lam, 10 * lam]):
        p = np.array(p)
        exact_c = ambiguity_area(p, antennas=ant, width=w, with_ellipse=False, n=200)
        exact_e = ambiguity_area(p, antennas=ant, width=w, with_ellipse=True, n=200)
        # Independent oracle: uniform samples in a box, counted against the constraints.
        rng = np.random.default_rng(0)
        u = (ant - p) / np.linalg.norm(ant - p, axis=1)[:, None]
        half = 4 * w / np.sqrt(abs(u[0, 0] * u[1, 1] - u[0, 1] * u[1, 0])) + w
        q = p + rng.uniform(-half, half, (400000, 2))
        r1, r2 = np.linalg.norm(q - ant[0], axis=1), np.linalg.norm(q - ant[1], axis=1)
        r10, r20 = np.linalg.norm(p - ant[0]), np.linalg.norm(p - ant[1])
        inc = (np.abs(r1 - r10) <= w / 2) & (np.abs(r2 - r20) <= w / 2) & (q[:, 1] > 0)
        ine = inc & (np.abs(r1 + r2 - r10 - r20) <= w / 2)
        box = (2 * half) ** 2
        assert abs(inc.mean() * box - exact_c) / exact_c < 0.03
        assert abs(ine.mean() * box - exact_e) / exact_e < 0.03
        lin = ambiguity_area(p, antennas=ant, width=w, method="linear", with_ellipse=False)
        assert abs(lin - exact_c) / exact_c < 0.02
    # The ellipse shrinks the rhombus to the hexagon: 3/4 of its area (Rabe 2009 Fig 2).
    r = ambiguity_area([0, 20 * lam], antennas=ant, width=w, method="linear")
    r0 = ambiguity_area([0, 20 * lam], antennas=ant, width=w, method="linear", with_ellipse=False)
    np.testing.assert_allclose(r / r0, 0.75)


def test_ambiguity_grows_away_and_near_axis():
    lam = C / 2e9
    ant = np.array([[-20 * lam, 0], [20 * lam, 0]])
    a = ambiguity_area(
        [[0, 10 * lam], [0, 40 * lam], [30 * lam, 1 * lam]], antennas=ant, width=0.1 * lam
    )
    assert a[0] < a[1] < a[2]


def test_gdop_equals_crlb_rmse():
    s = np.array([[-0.2, 0.0], [0.0, 0.0], [0.2, 0.0]])
    model = MeasurementModel.ranges(s)
    pts = np.array([[0.1, 3.0], [1.0, 5.0]])
    np.testing.assert_allclose(
        gdop(model, pts) * 1e-3,
        position_rmse(multilateration_covariance(model, pts, sigma=1e-3)),
        rtol=1e-10,
    )
    g = gdop_map(model, np.linspace(-1, 1, 5), np.linspace(0.5, 5, 4))
    assert g.shape == (4, 5) and np.all(g > 0)
    # On the baseline the geometry is singular: infinite GDOP.
    assert np.isinf(gdop(model, [1.0, 0.0]))


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: range_resolution(0.0), "bandwidth must be > 0"),
        (lambda: range_resolution(-4e9), "bandwidth must be > 0"),
        (lambda: detection_snr(1.2, 1e-6), "between 0 and 1"),
        (lambda: detection_snr(1e-7, 1e-6), "exceed"),
        (lambda: height_resolution(-1, 1, bandwidth=4e9), "ground_range"),
        (lambda: ambiguity_area([0, 1], antennas=[[0, 0], [0, 0]], width=0.1), "coincide"),
        (
            lambda: ambiguity_area([0, 1], antennas=[[0, 0], [1, 0]], width=0.1, method="fast"),
            "method",
        ),
        (lambda: method_jacobian("two_circles", [0, 1], sensors=(0, 1, 2)), "2 sensor"),
        (lambda: measurement_covariance("two_circles", [1, 2, 3]), "sigma_range"),
    ],
)
def test_bad_input(call, match):
    with pytest.raises(ValidationError, match=match):
        call()
