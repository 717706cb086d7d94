"""Numerical robustness (issue 9): degenerate geometry, extreme SNR, very short/long signals.

No crash, and where the answer is poor the reported uncertainty says so.
"""

import warnings

import numpy as np
import pytest

from radarloc import RadarlocError, RadarlocWarning
from radarloc.analysis import method_covariance
from radarloc.geometry import MeasurementModel, multilaterate, solve_from_ranges
from radarloc.multipath import height_finder
from radarloc.simulation import GroundPlane, Scatterers, Scene, Sensor, fmcw_beat
from radarloc.spectral import ESTIMATORS, estimate
from radarloc.waveform import FMCW


@pytest.mark.parametrize("method", sorted(ESTIMATORS))
@pytest.mark.parametrize("n", [2, 3, 8, 4096])
@pytest.mark.parametrize("snr_db", [-10.0, 80.0])
def test_estimators_at_extreme_snr_and_lengths(method, n, snr_db):
    rng = np.random.default_rng(n)
    t = np.arange(n)
    x = np.exp(2j * np.pi * 0.123 * t) + 10 ** (-snr_db / 20) * (
        rng.standard_normal(n) + 1j * rng.standard_normal(n)
    ) / np.sqrt(2)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RadarlocWarning)
            r = estimate(x, method, 1)
    except RadarlocError:
        assert n < 4  # too short for this estimator's model: a clear error, not a crash
        return
    f = r.frequencies[r.valid]
    assert np.isfinite(f).all()
    if snr_db == 80.0 and n == 4096:
        assert abs(f[0] - 0.123) < 1e-6  # and at high SNR it is right


def test_trilateration_uncertainty_grows_near_the_baseline_and_with_tiny_baselines():
    sig = 1e-3
    # Target nearly on the baseline (y -> 0): the y uncertainty explodes, the fix is flagged
    # by its covariance rather than being silently wrong.
    near = method_covariance("two_circles", [0.0, 1e-3], sensors=(-0.1, 0.1), sigma_range=sig)
    far = method_covariance("two_circles", [0.0, 1.0], sensors=(-0.1, 0.1), sigma_range=sig)
    assert near[1, 1] > 1e3 * far[1, 1]
    # Tiny baselines: the cross-range uncertainty scales as 1/d.
    c = [method_covariance("two_circles", [0.0, 5.0], sensors=(-d, d), sigma_range=sig)
         for d in (1e-2, 1e-4)]
    assert 50 < np.sqrt(c[1][0, 0] / c[0][0, 0]) < 200
    # And the closed form still reproduces a noise-free target at a 0.1 mm baseline.
    p = np.array([0.02, 5.0])
    s = (0.0, -1e-4, 1e-4)
    r = np.hypot(p[0] - np.array(s), p[1])
    res = solve_from_ranges("circle_hyperbola", r, sensors=s)
    assert np.min(np.linalg.norm(res.points[res.valid] - p, axis=-1)) < 1e-3


def test_multilaterate_on_a_degenerate_layout_reports_it():
    # Collinear sensors and a target on their line: the position across it is unobservable.
    s = np.array([[-0.5, 0.0], [0.0, 0.0], [0.5, 0.0]])
    model = MeasurementModel.ranges(s)
    try:
        fix = multilaterate(model.predict([2.0, 0.0]), model, sigma=1e-3)
    except RadarlocError:
        return  # a clear degenerate-geometry error is fine
    assert not np.all(np.isfinite(fix.covariance)) or fix.covariance[1, 1] > 1e-2


def test_height_uncertainty_tracks_the_snr():
    w = FMCW(carrier=77e9, bandwidth=3e9, chirp_duration=64e-6, samples_per_chirp=256,
             sample_rate=4e6, chirps_per_frame=1)
    scene = Scene([Sensor((0, 0, 0.56))], Scatterers.point((0, 6.0, 1.2), rcs=10.0),
                  ground=GroundPlane(coefficient=-0.5))
    stds, errs = {}, {}
    for snr in (40.0, 5.0):
        data = fmcw_beat(scene, w, frames=1, snr_db=snr, rng=3)
        res = height_finder(data.samples[0, 0, 0], w, sensor_height=0.56)
        k = int(np.argmin(abs(res.ground_distance - 6.0)))
        stds[snr], errs[snr] = res.height_std[k], abs(res.height[k] - 1.2)
    assert stds[5.0] > 10 * stds[40.0]  # 35 dB less SNR: the reported sigma grows (~56 x)
    for snr in stds:
        assert errs[snr] < 5 * stds[snr] + 1e-4  # and stays honest


@pytest.mark.parametrize("accel", [True, False])
def test_estimates_are_scale_invariant_to_the_ends_of_the_float_range(monkeypatch, accel):
    """A tone at 1e-300 or 1e300 is the same tone: powers of such samples would under- or
    overflow, so RELAX and the multipath fit work at a peak magnitude of 1 (found by probing
    the compiled paths: both paths returned an arbitrary frequency for a 1e-300 tone, and the
    fit raised LinAlgError from inside numpy at 1e200)."""
    from radarloc import _accel
    from radarloc.multipath import height_finder
    from radarloc.spectral import relax

    monkeypatch.setattr(_accel, "enabled", accel)
    k = np.arange(64)
    x = np.exp(2j * np.pi * 0.2 * k) + 0.3 * np.exp(2j * np.pi * 0.31 * k)
    ref = relax(x, 2)
    for c in (1e-300, 1e-150, 1e150, 1e300):
        r = relax(c * x, 2)
        np.testing.assert_allclose(r.frequencies, ref.frequencies, atol=1e-12)
        np.testing.assert_allclose(r.amplitudes / c, ref.amplitudes, rtol=1e-9)
    w = FMCW(carrier=77e9, bandwidth=3e9, chirp_duration=64e-6, samples_per_chirp=256,
             sample_rate=4e6)
    scene = Scene([Sensor((0, 0, 0.56))], Scatterers.point((0, 4.0, 0.9)), ground=GroundPlane())
    s = fmcw_beat(scene, w, frames=4, snr_db=25.0, rng=0).samples[:, 0]
    base = height_finder(s, w, sensor_height=0.56)
    for c in (1e-300, 1e200):
        h = height_finder(c * s, w, sensor_height=0.56)
        np.testing.assert_allclose(h.height, base.height, atol=1e-9)
        np.testing.assert_allclose(h.height_std, base.height_std, rtol=1e-6)


def test_order_selection_and_every_estimator_at_the_ends_of_the_float_range():
    """MDL found no tone at all in a 1e300-scale frame (energies overflowed): scale-free now."""
    g = np.random.default_rng(0)
    k = np.arange(64)
    x = np.exp(2j * np.pi * 0.2 * k) + 0.3 * np.exp(2j * np.pi * 0.31 * k)
    x = x + 0.01 * (g.standard_normal(64) + 1j * g.standard_normal(64))
    for method in sorted(ESTIMATORS):
        ref = estimate(x, method, "mdl")
        assert ref.order == 2, method
        for c in (1e-300, 1e300):
            r = estimate(c * x, method, "mdl")
            assert r.order == 2, (method, c)
            np.testing.assert_allclose(
                np.sort(r.frequencies), np.sort(ref.frequencies), atol=1e-9, err_msg=method
            )


def test_as_float_refuses_booleans():
    from radarloc._validation import as_float

    for v in (True, np.array([True, False]), [False]):
        with pytest.raises(RadarlocError, match="booleans"):
            as_float("x", v)


def test_as_float_fast_paths_decide_as_the_general_checks():
    """One number, a few and all-finite arrays take shortcuts: same arrays, errors, messages.

    The oracle is the general check every other input goes through.
    """
    from radarloc._validation import _check_values, as_float

    specials = [0.0, -0.0, 1.0, -1.0, 5e-324, -5e-324, 1e308, np.nan, np.inf, -np.inf]
    g = np.random.default_rng(3)
    values = [*specials, 3, np.int8(-2), np.array(2.5), np.array([0.0]), [[-0.0]]]
    finite = specials[:7]
    for _ in range(300):
        size = int(g.integers(1, 5))
        values.append(g.choice(specials, size=size))
    for size in (2, 5, 31, 32, 33, 40):  # the few-numbers path (<= 32) and beyond it
        for _ in range(20):
            values.append(g.choice(finite, size=size))
            values.append(g.choice(finite, size=size).reshape(-1, 1))
            values.append(g.choice(specials, size=size))
    for v in values:
        for flags in ({}, {"positive": True}, {"nonnegative": True}, {"allow_nan": True},
                      {"allow_nan": True, "positive": True}):
            arr = np.asarray(v).astype(np.float64)
            general = {k: flags.get(k, False) for k in ("nonnegative", "positive", "allow_nan")}
            try:
                want = _check_values("x", v, arr, **general)
            except RadarlocError as exc:
                with pytest.raises(type(exc)) as got:
                    as_float("x", v, **flags)
                assert str(got.value) == str(exc)
                continue
            out = as_float("x", v, **flags)
            assert out.dtype == np.float64 and out.shape == want.shape
            np.testing.assert_array_equal(out, want)


def test_association_row_dedup_equals_numpy_unique():
    """The packed-key unique of detection rows is np.unique(axis=0) (order and inverse)."""
    from radarloc.association.global_ import _unique_rows

    g = np.random.default_rng(5)
    for _ in range(500):
        h, m, hi = int(g.integers(1, 40)), int(g.integers(1, 6)), int(g.integers(0, 9))
        used = g.integers(-1, hi + 1, (h, m))
        rows, inv = _unique_rows(used)
        want, want_inv = np.unique(used, axis=0, return_inverse=True)
        np.testing.assert_array_equal(rows, want)
        np.testing.assert_array_equal(inv, want_inv.reshape(-1))
