"""Compiled kernels (numba) and their pure-numpy paths give the same results (issue 7)."""

import json
import warnings

import numpy as np
import pytest

from radarloc import ValidationError, _accel, _linalg_kernel
from radarloc.geometry import planar_points, two_circles


def _cases():
    g = np.random.default_rng(0)
    r1 = g.uniform(0.0, 10.0, 5000)
    r2 = r1 + g.uniform(-0.5, 0.5, 5000)
    r2 = np.abs(r2)
    r1[:10] = 0.0  # degenerate: a target at a sensor
    r2[10:20] = r1[10:20] + 0.2  # |r1 - r2| = d: tangent circles (y = 0)
    r1[20:30], r2[20:30] = 0.01, 5.0  # circles that do not meet
    return r1, r2


@pytest.mark.skipif(not _accel.available(), reason="numba not installed")
def test_two_circles_kernel_equals_numpy_bit_for_bit(monkeypatch):
    r1, r2 = _cases()
    for sensors in ((0.0, 0.2), (-0.1, 0.1), (3.0, -1.5)):
        fast = two_circles(r1, r2, sensors=sensors)
        monkeypatch.setattr(_accel, "enabled", False)
        slow = two_circles(r1, r2, sensors=sensors)
        monkeypatch.setattr(_accel, "enabled", True)
        np.testing.assert_array_equal(fast.valid, slow.valid)
        np.testing.assert_array_equal(fast.points, slow.points)  # NaNs in the same places
        assert not fast.points.flags.writeable and fast.valid.any() and not fast.valid.all()


@pytest.mark.parametrize("planar", [True, False])
@pytest.mark.parametrize("accel", [True, False])
def test_two_circles_out_and_errors_on_both_paths(monkeypatch, accel, planar):
    monkeypatch.setattr(_accel, "enabled", accel)
    r1, r2 = _cases()
    pts = planar_points(r1.size) if planar else np.empty((r1.size, 1, 2))
    assert pts.shape == (r1.size, 1, 2) and pts.flags.c_contiguous != planar
    valid = np.empty((r1.size, 1), bool)
    res = two_circles(r1, r2, sensors=(0.0, 0.2), out=(pts, valid))
    assert res.points is pts and res.valid is valid and pts.flags.writeable
    ref = two_circles(r1, r2, sensors=(0.0, 0.2))
    np.testing.assert_array_equal(pts, ref.points)
    np.testing.assert_array_equal(valid, ref.valid)
    bad = r1.copy()
    bad[7] = -1.0
    with pytest.raises(ValidationError, match="r1"):
        two_circles(bad, r2, sensors=(0.0, 0.2))
    bad[7] = np.nan
    with pytest.raises(ValidationError, match="r1"):
        two_circles(bad, r2, sensors=(0.0, 0.2), out=(pts, valid))
    with pytest.raises(ValidationError, match="out points"):
        two_circles(r1, r2, sensors=(0.0, 0.2), out=(pts[:-1], valid))
    with pytest.raises(ValidationError, match="pair"):
        two_circles(r1, r2, sensors=(0.0, 0.2), out=pts)


def _relax_both(monkeypatch, x, order, **kw):
    import warnings

    from radarloc.spectral import relax

    out = []
    for on in (True, False):
        monkeypatch.setattr(_accel, "enabled", on)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            out.append((relax(x, order, **kw), [w.category.__name__ for w in caught]))
    monkeypatch.setattr(_accel, "enabled", True)
    return out


def _tones(f, a, n, frames, snr_db, seed):
    g = np.random.default_rng(seed)
    k = np.arange(n)
    ph = np.exp(2j * np.pi * g.uniform(0, 1, (frames, len(f))))
    x = ((np.asarray(a) * ph)[:, None, :] * np.exp(2j * np.pi * np.outer(k, f))).sum(-1)
    s = 10 ** (-snr_db / 20) / np.sqrt(2)
    return x + s * (g.standard_normal(x.shape) + 1j * g.standard_normal(x.shape))


@pytest.mark.skipif(not _accel.available(), reason="numba not installed")
@pytest.mark.parametrize(
    "f, a, order, kw",
    [
        ([0.1, 0.3], [1, 1], 2, {}),  # separated
        ([0.1, 0.1 + 0.8 / 256, 0.3, 0.35], [1, 1, 1, 1], 4, {}),  # a pair < 1 bin: polish
        ([0.2, 0.2 + 0.5 / 256, 0.7], [1, 0.5, 0.1], "cfar", {"pfa": 1e-4}),
        ([0.05, 0.9], [1, 0.01], "mdl", {}),  # MDL order, a weak tone
        ([0.123], [1], 3, {"n_fft": 300, "n_candidates": 1}),  # over-fitted, odd grid
        ([0.2, 0.21], [1, 1], 2, {"max_iter": 1, "tol": 0.0}),  # runs out of iterations
    ],
)
def test_relax_kernel_equals_numpy_path(monkeypatch, f, a, order, kw):
    """The compiled RELAX (one FFT a frame, Dirichlet kernels) against the numpy path.

    Same algorithm, different arithmetic (closed-form spectra, other summation order): the
    frequencies agree to 1e-9 cycles/sample (the CRB at 20 dB, N = 256 is ~1e-4), amplitudes
    to 1e-6 relative (close pairs amplify rounding); iterations, convergence flags and
    warnings are the same.
    """
    x = _tones(f, a, 256, 40, 20.0, 5)
    (fast, wf), (slow, ws) = _relax_both(monkeypatch, x, order, **kw)
    np.testing.assert_array_equal(fast.valid, slow.valid)
    np.testing.assert_allclose(fast.frequencies, slow.frequencies, atol=1e-9, equal_nan=True)
    np.testing.assert_allclose(
        fast.amplitudes, slow.amplitudes, rtol=1e-6, atol=1e-9, equal_nan=True
    )
    np.testing.assert_array_equal(fast.n_iter, slow.n_iter)
    np.testing.assert_array_equal(fast.converged, slow.converged)
    np.testing.assert_allclose(fast.cost, slow.cost, rtol=1e-9)  # the kernel's own residual
    assert wf == ws


@pytest.mark.skipif(not _accel.available(), reason="numba not installed")
def test_relax_kernel_noise_free_pure_noise_and_long_frames(monkeypatch):
    k = np.arange(1601)
    clean = np.exp(2j * np.pi * 0.3 * k) + 0.3 * np.exp(2j * np.pi * 0.3004 * k)
    (fast, _), (slow, _) = _relax_both(monkeypatch, clean, 2)
    np.testing.assert_allclose(np.sort(fast.frequencies), [0.3, 0.3004], atol=1e-12)
    np.testing.assert_allclose(fast.frequencies, slow.frequencies, atol=1e-12)
    noise = _tones([0.1], [0.0], 128, 50, 0.0, 9)
    (fast, _), (slow, _) = _relax_both(monkeypatch, noise, "cfar", pfa=1e-4)
    np.testing.assert_array_equal(fast.order, slow.order)
    np.testing.assert_allclose(fast.frequencies, slow.frequencies, atol=1e-9, equal_nan=True)


@pytest.mark.skipif(not _accel.available(), reason="numba not installed")
def test_multipath_grid_kernel_equals_numpy_and_heights_agree(monkeypatch):
    from radarloc.multipath import _grid_kernel as mgk
    from radarloc.multipath import grid as mgrid
    from radarloc.multipath import height_finder
    from radarloc.scenario import builtin_scene

    data = builtin_scene(rng=3).fmcw_data
    x = data.samples[0, 0].mean(axis=0)
    yf = np.fft.fft(x, 16 * x.size)
    k1 = np.arange(900, 1300)
    off = np.stack([np.arange(0, 324, 2) * 0, np.arange(0, 324, 2) // 2, np.arange(0, 324, 2)], -1)
    ginv = mgrid.inverse_grams(x.size, 16 * x.size, 322)
    ext = np.concatenate([yf, yf[:323]])
    gain = np.empty((off.shape[0], k1.size))  # transposed
    best = np.empty((2, 6), np.int64)
    win = ext[k1[0] : k1[-1] + 323]
    win = np.ascontiguousarray(np.stack([win.real, win.imag]))
    found = mgk._grid_compiled(win, off, ginv, gain, 6, best[0], best[1])
    gain = gain.T
    g_np, p_np = mgrid.grid_numpy(ext, k1, off, ginv)
    # same arithmetic per point, but numpy's and numba's complex products may round
    # differently; near-merged columns (b = 2 bins) have Gram inverses ~1e4 times their
    # entries, where the cancellation leaves ~1e-11 relative
    np.testing.assert_allclose(gain, g_np, rtol=1e-9)
    ii, jj = np.nonzero(p_np)
    order = np.argsort(-g_np[ii, jj], kind="stable")[:6]
    assert found == min(6, ii.size) and found >= 2
    np.testing.assert_array_equal(best[0, :found], ii[order])
    np.testing.assert_array_equal(best[1, :found], jj[order])
    # ties (a flat spectrum: every point a maximum) ranked in row-major (a, b) order as
    # numpy's stable sort ranks them, although the kernel scans b-major
    flat = np.zeros_like(win)
    found = mgk._grid_compiled(flat, off, ginv, np.empty_like(gain.T), 6, best[0], best[1])
    assert found == 6
    np.testing.assert_array_equal(best, [[0] * 6, np.arange(6)])
    res = {}
    for on in (True, False):
        monkeypatch.setattr(_accel, "enabled", on)
        res[on] = height_finder(data.samples[:, 0], data.waveform, sensor_height=0.56)
    np.testing.assert_allclose(res[True].height, res[False].height, atol=1e-9)
    np.testing.assert_allclose(res[True].height_std, res[False].height_std, rtol=1e-6)


@pytest.mark.skipif(not _accel.available(), reason="numba not installed")
def test_tall_svd_equals_lapack_svd():
    """QR + Jacobi SVD (the multipath kernels') against numpy's SVD, incl. rank-deficient."""
    g = np.random.default_rng(4)
    for trial in range(200):
        m = int(g.integers(3, 300))
        k = int(g.integers(1, min(m, 8) + 1))
        a = g.standard_normal((m, k)) + 1j * g.standard_normal((m, k))
        kind = trial % 5
        if kind == 1 and k > 1:
            a[:, 1] = a[:, 0]  # exactly rank-deficient (merged echoes: dr = 0)
        elif kind == 2:
            a[:, -1] = 0.0
        elif kind == 3:
            a = a * np.logspace(0, -8, k)  # graded columns
        elif kind == 4 and k > 2:
            a[:, 2] = a[:, 0] + 1e-9 * a[:, 1]  # nearly dependent
        u, s, vh = _linalg_kernel.tall_svd(a)
        u2, s2, _ = np.linalg.svd(a, full_matrices=False)
        assert np.all(np.diff(s) <= 0)
        # singular values to rounding of the largest (Jacobi is accurate for tiny ones too)
        np.testing.assert_allclose(s, s2, rtol=1e-12, atol=1e-14 * s2[0])
        np.testing.assert_allclose(u @ (s[:, None] * vh), a, atol=1e-14 * s2[0])
        keep, keep2 = s > 1e-10 * s[0], s2 > 1e-10 * s2[0]
        np.testing.assert_array_equal(keep, keep2)
        uk = u[:, keep]
        np.testing.assert_allclose(uk.conj().T @ uk, np.eye(keep.sum()), atol=1e-13)
        # the kept subspace (what the projections use) is numpy's
        u2k = u2[:, keep2]
        np.testing.assert_allclose(uk @ uk.conj().T, u2k @ u2k.conj().T, atol=1e-12)
        np.testing.assert_allclose(vh @ vh.conj().T, np.eye(k), atol=1e-13)
    u, s, vh = _linalg_kernel.tall_svd(np.zeros((5, 3), complex))
    assert (s == 0).all() and (u == 0).all()


def _three_sensor_cases(method):
    """Inputs of each closed form from random targets, plus its edge cases."""
    g = np.random.default_rng(1)
    s = (0.0, -0.2, 0.2)
    p = np.c_[g.uniform(-3, 3, 4000), g.uniform(0, 8, 4000)]
    r = [np.hypot(p[:, 0] - x, p[:, 1]) for x in s]
    r = [v + g.normal(0, 1e-3, v.size) * (g.uniform(size=v.size) < 0.3) for v in r]  # noisy
    if method == "circle_hyperbola":
        a, b = np.abs(r[0]), r[1] - r[2]
        b[:10] = 0.0  # the bisector: a double root
        b[10:20] = 0.5  # |dR| beyond the sensors' distance
    elif method == "circle_ellipse":
        a, b = np.abs(r[0]), np.abs(r[1] + r[2])
        b[:10] = 0.3  # below the side sensors' distance: empty ellipse
        a[10:20] = 0.0
    else:
        a, b = r[1] - r[0], r[2] - r[0]
        a[:10], b[:10] = 0.1, 0.1  # degenerate (det = 0 for these sensors? no: no solution)
        a[10:20], b[10:20] = 0.0, 0.0  # on the perpendicular at infinity
    return a, b, s


@pytest.mark.skipif(not _accel.available(), reason="numba not installed")
@pytest.mark.parametrize("method", ["circle_hyperbola", "circle_ellipse", "two_hyperbolas"])
def test_three_sensor_kernels_equal_numpy_bit_for_bit(monkeypatch, method):
    from radarloc import geometry

    fn = getattr(geometry, method)
    a, b, s = _three_sensor_cases(method)
    opts = [{}, {"check_sign": False}] if method == "circle_hyperbola" else [{}]
    for kw in opts:
        for sensors in (s, (0.05, -0.3, 0.25), (1.0, 2.0, -1.0)):
            fast = fn(a, b, sensors=sensors, **kw)
            monkeypatch.setattr(_accel, "enabled", False)
            slow = fn(a, b, sensors=sensors, **kw)
            monkeypatch.setattr(_accel, "enabled", True)
            np.testing.assert_array_equal(fast.valid, slow.valid)
            np.testing.assert_array_equal(fast.points, slow.points)
            assert fast.valid.any() and not fast.valid.all()
            assert not fast.points.flags.writeable


@pytest.mark.parametrize("accel", [True, False])
@pytest.mark.parametrize("method", ["circle_hyperbola", "circle_ellipse", "two_hyperbolas"])
def test_three_sensor_out_and_errors_on_both_paths(monkeypatch, accel, method):
    from radarloc import geometry

    monkeypatch.setattr(_accel, "enabled", accel)
    fn = getattr(geometry, method)
    a, b, s = _three_sensor_cases(method)
    k = 1 if method == "two_hyperbolas" else 2
    ref = fn(a, b, sensors=s)
    for pts in (planar_points(a.size, k), np.empty((a.size, k, 2))):
        valid = np.empty((a.size, k), bool)
        res = fn(a, b, sensors=s, out=(pts, valid))
        assert res.points is pts and res.valid is valid
        np.testing.assert_array_equal(pts, ref.points)
        np.testing.assert_array_equal(valid, ref.valid)
    bad = a.copy()
    bad[5] = np.nan
    with pytest.raises(ValidationError, match="delta_r1|r0"):
        fn(bad, b, sensors=s)
    if method != "two_hyperbolas":
        bad[5] = -1.0
        with pytest.raises(ValidationError, match="r0"):
            fn(bad, b, sensors=s, out=(planar_points(a.size, k), np.empty((a.size, k), bool)))
    with pytest.raises(ValidationError, match="out points"):
        fn(a, b, sensors=s, out=(np.empty((a.size, 3, 2)), np.empty((a.size, k), bool)))


@pytest.mark.skipif(not _accel.available(), reason="numba not installed")
def test_kernels_compile_without_a_writable_cache(monkeypatch, tmp_path):
    """No writable cache folder: the kernel compiles uncached instead of failing."""
    blocked = tmp_path / "file"
    blocked.write_text("")
    monkeypatch.setenv("RADARLOC_CACHE_DIR", str(blocked / "below-a-file"))
    monkeypatch.setattr(_accel, "_key_cache", ["k"])
    monkeypatch.setattr(_accel, "_REGISTRY", list(_accel._REGISTRY))

    def add(a, b):
        return a + b

    add.__code__ = add.__code__.replace(co_filename=_accel.__file__)
    fn = _accel.kernel(add)
    assert fn(2, 3) == 5 and not list(tmp_path.glob("**/*.nbi"))


def test_kernel_refuses_a_function_outside_the_kernel_modules():
    def add(a, b):
        return a + b

    with pytest.raises(RuntimeError, match="KERNEL_MODULES"):
        _accel.kernel(add)


@pytest.mark.skipif(not _accel.available(), reason="numba not installed")
def test_closed_form_kernels_bit_identical_on_arbitrary_floats(monkeypatch):
    """Property: for any finite float64 inputs (huge, tiny, subnormal, -0.0) the kernels and
    the numpy paths give the same bits, or the same error."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st
    from hypothesis.extra import numpy as hnp

    from radarloc import geometry

    floats = st.floats(allow_nan=False, allow_infinity=False, width=64)
    pairs = st.integers(1, 30).flatmap(
        lambda n: st.tuples(hnp.arrays(np.float64, n, elements=floats),
                            hnp.arrays(np.float64, n, elements=floats))
    )
    layouts = {
        "two_circles": [(0.0, 0.2), (-1e-3, 5.0)],
        "circle_hyperbola": [(0.0, -0.2, 0.2), (0.3, 1e-3, 2.0)],
        "circle_ellipse": [(0.0, -0.2, 0.2), (0.3, 1e-3, 2.0)],
        "two_hyperbolas": [(0.0, -0.2, 0.2), (0.3, 1e-3, 2.0)],
    }

    def outcome(fn, a, b, s):
        try:
            r = fn(a, b, sensors=s)
        except ValidationError as exc:
            return ("error", str(exc).split(":")[0])
        return (r.points.tobytes(), r.valid.tobytes())

    @settings(
        max_examples=150,
        deadline=None,
        derandomize=True,  # the same examples in every CI run; 5000 random ones passed here
        suppress_health_check=[HealthCheck.too_slow],
    )
    @given(pairs, st.sampled_from(sorted(layouts)), st.integers(0, 1), st.booleans())
    def check(ab, method, which, nonneg):
        a, b = ab
        if nonneg:  # most draws then reach the arithmetic instead of the length check
            a, b = np.abs(a), np.abs(b)
        fn = getattr(geometry, method)
        s = layouts[method][which]
        _accel.enabled = True
        fast = outcome(fn, a, b, s)
        _accel.enabled = False
        slow = outcome(fn, a, b, s)
        _accel.enabled = True
        assert fast == slow

    try:
        for method in sorted(layouts):  # a -0.0 range once gave sqrt(-0.0) = -0.0 in a kernel
            for a, b in ((np.array([-0.0]), np.array([0.0])), (np.array([0.0]), np.array([-0.0]))):
                _accel.enabled = True
                fast = outcome(getattr(geometry, method), a, b, layouts[method][0])
                _accel.enabled = False
                assert fast == outcome(getattr(geometry, method), a, b, layouts[method][0])
        check()
    finally:
        _accel.enabled = True


@pytest.mark.skipif(not _accel.available(), reason="numba not installed")
@pytest.mark.parametrize("dim", [2, 3])
def test_multilaterate_kernel_equals_numpy_path(monkeypatch, dim):
    """The same iteration: same steps while far from the optimum, the same optimum.

    Three iterations from a poor start compare the trajectories (equal to rounding); the
    converged runs compare the optima. At an optimum a step of 1e-9 m changes the cost by
    rounding only, so where the two stop there (which iteration) is not compared.
    """
    from radarloc.geometry import MeasurementModel, multilaterate

    g = np.random.default_rng(dim)
    s = g.uniform(-1, 1, (4, dim))
    s[:, 1] = 0.0
    model = (
        MeasurementModel.monostatic(s[:2])
        + MeasurementModel.bistatic(s[2:3], s[3:4])
        + MeasurementModel.difference(s[1:2], s[3:4])
    )
    pts = np.c_[g.uniform(-3, 3, 300), g.uniform(1, 8, 300), g.uniform(-1, 1, (300, dim - 2))]
    z = model.predict(pts) + g.normal(0, 0.01, (300, model.size))
    start = pts + g.normal(0, 0.3, pts.shape)
    start[:5] = s[0]  # at an anchor: zero unit vectors
    sigma = g.uniform(0.005, 0.02, model.size)
    for max_iter in (3, 50):
        res = {}
        for on in (True, False):
            monkeypatch.setattr(_accel, "enabled", on)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res[on] = multilaterate(z, model, sigma=sigma, initial=start, max_iter=max_iter)
        fast, slow = res[True], res[False]
        np.testing.assert_array_equal(fast.converged, slow.converged)
        if max_iter == 3:
            assert not fast.converged.all()
            np.testing.assert_array_equal(fast.n_iter, slow.n_iter)
            np.testing.assert_allclose(fast.position, slow.position, rtol=0, atol=1e-9)
        else:
            assert fast.converged.mean() > 0.9
            ok = fast.converged
            np.testing.assert_allclose(fast.position[ok], slow.position[ok], rtol=0, atol=1e-6)
            np.testing.assert_allclose(fast.cost[ok], slow.cost[ok], rtol=1e-9)
            # the tail the kernel computes too: residuals and covariance at the optimum
            # (positions agree to 1e-6 m: residuals to as much, covariances to ~1e-6 of them)
            np.testing.assert_allclose(fast.residuals[ok], slow.residuals[ok], rtol=0, atol=2e-6)
            np.testing.assert_allclose(fast.covariance[ok], slow.covariance[ok], rtol=1e-5)
            assert np.isnan(fast.covariance).any(axis=(1, 2)).tolist() == (
                np.isnan(slow.covariance).any(axis=(1, 2)).tolist()
            )
            np.testing.assert_allclose(fast.covariance[ok], slow.covariance[ok], rtol=1e-5)


@pytest.mark.skipif(not _accel.available(), reason="numba not installed")
def test_relax_lane_sums_and_tones_against_exact_exponentials():
    """The RELAX kernel's lane DTFT, tones and Gram power sums, against numpy's exponentials.

    Lengths around the lane count (remainders 0..15) and long frames; rounding grows like
    N / 16 products, so 1e-12 relative (of the largest term) is far above it and far below
    any Cramer-Rao bound.
    """
    from radarloc.spectral import _relax_tones as rk

    g = np.random.default_rng(7)
    for n in [1, 2, 15, 16, 17, 31, 33, 256, 1601, 4099]:
        t = np.arange(n)
        y = g.standard_normal(n) + 1j * g.standard_normal(n)
        for f in [0.0, 1e-9, 0.123456, -0.31, 0.5]:
            z = np.exp(-2j * np.pi * f * t)
            got = rk._dtft3(y, f)
            for p in range(3):
                want = (-2j * np.pi) ** p * np.sum(t**p * y * z)
                bound = 1e-12 * (2 * np.pi) ** p * max(np.sum(np.abs(y) * t**p), 1.0)
                assert abs(got[p] - want) <= bound
            out = np.empty(n, complex)
            a = 0.7 - 0.2j
            rk._signal(f, a, n, out)
            np.testing.assert_allclose(out, a * np.exp(2j * np.pi * f * t), rtol=0, atol=1e-12)
            s = rk._power_sums(f, n)
            e = np.exp(2j * np.pi * f * t)
            for p in range(3):
                assert abs(s[p] - np.sum(t**p * e)) <= 1e-12 * max(np.sum(t**p), 1)


@pytest.mark.skipif(not _accel.available(), reason="numba not installed")
def test_relax_gram_power_sums_closed_form_and_lanes_meet_at_one_cell():
    """The polish's Gram sums: closed forms from one resolution cell apart, lanes below.

    Differences around the switch (``N |d| = 1``), far apart, aliased (``d`` beyond 1/2 or
    negative), against float128 sums: the closed forms within 1e-13 of ``N^(p+1) / (p+1)``
    (their cancellation is 2e-14 at one cell, 1e-16 far from it), the lanes within the
    1e-12 of the test above (1.3e-13 at N = 4099), and the branches agree at the switch.
    """
    from radarloc.spectral import _relax_tones as rk

    for n in [2, 3, 17, 256, 1601, 4099]:
        t = np.arange(n, dtype=np.longdouble)
        cells = [0.3, 0.999, 1.0, 1.001, 1.7, 3.0, 40.0, n / 2.0 - 0.5]
        for d in [c / n for c in cells] + [-1.5 / n, 0.123456, -0.31, 0.5, 1.2, -2.7]:
            s = rk._power_sums(d, n)
            e = np.exp(2j * np.pi * np.longdouble(d) * t)
            closed = abs(d - np.floor(d + 0.5)) * n >= 1.0
            for p in range(3):
                scale = max(float(np.sum(t**p)), 1.0) * (1e-13 if closed else 1e-12)
                assert abs(s[p] - complex(np.sum(t**p * e))) <= scale, (n, d, p)
        d = 1.0 / n
        lanes, closed = rk._power_sums_lanes(d, n), rk._power_sums(d, n)
        for p in range(3):
            assert abs(lanes[p] - closed[p]) <= 1e-12 * max(float(np.sum(t**p)), 1.0)


@pytest.mark.skipif(not _accel.available(), reason="numba not installed")
def test_vp_certified_inverse_only_where_the_svd_keeps_every_column():
    """The VP kernel skips its SVD only when ``||R||_F ||R^-1||_F < 1e9``.

    That bounds the condition number, so every case it certifies is one where the SVD's
    1e-10 rank cut keeps all columns (checked against numpy's singular values); the
    inverse is then exact to rounding times the condition number. Nearly dependent or
    zero columns are left to the SVD.
    """
    from radarloc.multipath import _vp_kernel as mvpk

    g = np.random.default_rng(3)
    for k in (3, 6):
        for cond in (1.0, 1e3, 1e7, 1e8, 1e9, 1e11, 1e14):
            a = g.standard_normal((k, k)) + 1j * g.standard_normal((k, k))
            u, _, vh = np.linalg.svd(a)
            a = (u * np.logspace(0, -np.log10(cond), k)) @ vh
            r = np.linalg.qr(a)[1]
            rinv = np.empty((k, k), complex)
            ok = mvpk._certified_inverse(r, rinv)
            s = np.linalg.svd(r, compute_uv=False)
            if ok:
                assert s[-1] > 1e-10 * s[0]
                np.testing.assert_allclose(rinv @ r, np.eye(k), atol=1e-15 * cond * k)
            if cond <= 1e8 or cond >= 1e11:  # the Frobenius bound is within k of the 2-norm's
                assert ok == (cond <= 1e8)
    r = np.triu(np.ones((3, 3), complex))
    r[1, 1] = 0.0
    assert not mvpk._certified_inverse(r, np.empty((3, 3), complex))


@pytest.mark.skipif(not _accel.available(), reason="numba not installed")
def test_vp_kernels_equal_numpy_path_and_skip_only_unused_jacobians(monkeypatch):
    """The compiled variable projection against the numpy path, and its Jacobian economy.

    Tones in the kernel are block phasors advanced by one exponential a block (numpy: an
    exponential a sample), so values agree to rounding, not bit for bit. Without a
    Jacobian the kernel returns the same cost, amplitudes and residual bit for bit, and an
    LM that keeps no final Jacobian takes the same steps (the Jacobians it skips are those
    of rejected trials and of the last accepted one).
    """
    from radarloc.multipath import model as mmodel
    from radarloc.scenario import builtin_scene

    data = builtin_scene(rng=5).fmcw_data
    w = data.waveform
    x = data.samples[0, 0].mean(axis=0)
    x = x / np.abs(x).max()
    g = np.random.default_rng(11)
    for t_n in (1, 2):
        theta = np.concatenate(
            [g.uniform(2.0, 8.0, (40, t_n)), g.uniform(0.0, 0.6, (40, t_n))], axis=1
        )
        theta[:5, t_n:] = 0.0  # merged echoes: the SVD path
        fast = mmodel.vp_eval(w, x, theta, t_n, real=False, jac=True)
        fast_nj = mmodel.vp_eval(w, x, theta, t_n)
        assert fast_nj[4] is None
        for a, b in zip(fast[:4], fast_nj[:4], strict=True):
            np.testing.assert_array_equal(a, b)
        monkeypatch.setattr(_accel, "enabled", False)
        slow = mmodel.vp_eval(w, x, theta, t_n, real=False, jac=True)
        monkeypatch.setattr(_accel, "enabled", True)
        scale = float(np.vdot(x, x).real)
        np.testing.assert_allclose(fast[0], slow[0], rtol=1e-9, atol=1e-12 * scale)
        np.testing.assert_allclose(fast[2], slow[2], atol=1e-9)
        ok = theta[:, t_n:].min(axis=1) > 0.05  # well-separated columns: amplitudes unique
        np.testing.assert_allclose(fast[1][ok], slow[1][ok], rtol=1e-7, atol=1e-9)
        jscale = np.abs(slow[4][ok]).max()
        np.testing.assert_allclose(fast[4][ok], slow[4][ok], atol=1e-8 * jscale)
    lo, hi = np.zeros(2), np.array([np.inf, 1.0])
    starts = np.array([[3.0, 0.2], [5.1, 0.35], [6.0, 0.05], [4.4, 0.5]])
    kw = dict(max_iter=6, xtol=1e-5, ftol=1e-9)
    keep = mmodel.vp_lm(w, x, starts, 1, lo, hi, False, need_jac=True, **kw)
    lean = mmodel.vp_lm(w, x, starts, 1, lo, hi, False, need_jac=False, **kw)
    assert lean[4] is None and keep[4].shape == (4, 2 * x.size, 2)
    for a, b in zip(keep[:4], lean[:4], strict=True):
        np.testing.assert_array_equal(a, b)
    # the kept final Jacobian is the one at the final point
    at_end = mmodel.vp_eval(w, x, keep[0], 1, jac=True).jacobian
    np.testing.assert_array_equal(keep[4], at_end)
    monkeypatch.setattr(_accel, "enabled", False)
    slow = mmodel.vp_lm(w, x, starts, 1, lo, hi, False, need_jac=False, **kw)
    assert slow[4] is None
    np.testing.assert_allclose(slow[0], keep[0], atol=1e-6 * w.range_resolution)


@pytest.mark.skipif(not _accel.available(), reason="numba not installed")
def test_fit_covariance_kernel_equals_lapack_inverse(monkeypatch):
    """``s2 (J^T J)^-1`` compiled (elimination per unit column) against numpy's ``inv``."""
    from radarloc.multipath import model as mmodel

    g = np.random.default_rng(8)
    for p in (2, 4, 6):
        jac = g.standard_normal((512, p)) * np.logspace(0, -3, p)
        fast = mmodel.covariance(jac, 0.7)
        monkeypatch.setattr(_accel, "enabled", False)
        slow = mmodel.covariance(jac, 0.7)
        monkeypatch.setattr(_accel, "enabled", True)
        np.testing.assert_allclose(fast, slow, rtol=1e-10)
        for bad in (0.0, np.nan):  # a dead column (singular), a non-finite Jacobian
            j2 = jac.copy()
            j2[:, -1] = bad
            assert np.isnan(mmodel.covariance(j2, 0.7)).all()
            monkeypatch.setattr(_accel, "enabled", False)
            with np.errstate(invalid="ignore"):
                ref = mmodel.covariance(j2, 0.7)
            monkeypatch.setattr(_accel, "enabled", True)
            assert np.isnan(ref).any()


_SORTS = '''
import numpy as np
import numba

@numba.njit(cache=True)
def f(a):  # ndarray.sort: numba's quicksort, in place
    b = a.copy()
    b.sort()
    return b[0]

@numba.njit(cache=True)
def g(a):  # np.argsort: the same quicksort's other variant, under the same name
    return np.argsort(a)
'''

_CALLER = '''
import os, sys
sys.path.insert(0, os.environ["MODDIR"])
from radarloc import _accel
assert _accel.available()  # activated: its numba set-up applies to every numba function
import numba
import numpy as np
for _ in range(int(os.environ["BUMP"])):  # other compilations first: a counter's state
    numba.njit(lambda x: x + 1)(1)
import sorts
a = np.array([3.0, 1.0, 2.0])
print(" ".join(str(np.asarray(getattr(sorts, n)(a)).tolist()) for n in sys.argv[1:]))
'''


@pytest.mark.skipif(not _accel.available(), reason="numba not installed")
@pytest.mark.parametrize("bump", [1, 2, 3])
def test_functions_cached_by_different_processes_keep_their_own_symbols(tmp_path, bump):
    """numba issue 10486: a function cached by one process and a different one cached by
    another could get the same symbol (a per-process counter); a third process loading
    both then ran ``np.argsort`` as the in-place sort and returned float bits as indices
    (with radarloc's kernels: a segmentation fault). Unpatched numba 0.68 fails this for
    one of these counter offsets; radarloc's random start of the counter (from the kernels'
    activation on) passes it."""
    import os
    import subprocess
    import sys

    (tmp_path / "sorts.py").write_text(_SORTS)
    env = {**os.environ, "MODDIR": str(tmp_path), "BUMP": "0", "NUMBA_CACHE_DIR": ""}

    def call(*names, bump=0):
        out = subprocess.run(
            [sys.executable, "-c", _CALLER, *names], env={**env, "BUMP": str(bump)},
            capture_output=True, text=True, timeout=300, cwd=tmp_path,
        )
        assert out.returncode == 0, out.stderr
        return out.stdout.split()

    call("f")  # caches f
    call("g", bump=bump)  # another process caches g
    assert call("f", "g") == ["1.0", "[1,", "2,", "0]"]  # both loaded by a third


@pytest.mark.skipif(not _accel.installed(), reason="numba not installed")
@pytest.mark.parametrize(
    "child, state, reason",
    [
        ("import os, signal; print('ok closed_forms (1 s)', flush=True); "
         "os.kill(os.getpid(), signal.SIGSEGV)", "crashed", "died of SIGSEGV after closed_forms"),
        ("print('FAIL relax: frequencies differ by 1e-3'); raise SystemExit(1)", "mismatch",
         "relax: frequencies differ"),
        ("print('ok relax (1 s)'); print('done')", "ok", "every check passed"),
    ],
    ids=["crash", "mismatch", "ok"],
)
def test_build_verdicts_and_what_auto_mode_does_with_them(monkeypatch, tmp_path, child, state,
                                                         reason):
    """The self-test child's fate decides: only a clean pass lets auto mode use kernels;
    otherwise the numpy paths run, with one warning naming the reason."""
    monkeypatch.setenv("RADARLOC_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("RADARLOC_NUMBA", "auto")
    monkeypatch.setattr(_accel, "_SELFTEST", ("-c", child))
    monkeypatch.setattr(_accel, "_verdict", None)
    monkeypatch.setattr(_accel, "_warned", False)
    lines = []
    st = _accel.build(progress=lines.append)
    assert st["state"] == state and reason in st["reason"], st
    stamp = json.loads((_accel.cache_dir() / "selftest.json").read_text())
    assert lines and stamp["state"] == state
    if state == "ok":
        assert _accel.available()
        return
    with pytest.warns(_accel.KernelsNotBuiltWarning, match=state):
        assert not _accel.available()
    assert not _accel.available()  # once


@pytest.mark.skipif(not _accel.installed(), reason="numba not installed")
def test_auto_mode_without_a_build_runs_the_numpy_paths(monkeypatch, tmp_path):
    monkeypatch.setenv("RADARLOC_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("RADARLOC_NUMBA", "auto")
    monkeypatch.setattr(_accel, "_verdict", None)
    monkeypatch.setattr(_accel, "_warned", False)
    with pytest.warns(_accel.KernelsNotBuiltWarning, match="not built"):
        assert not _accel.available()
    assert _accel.status()["state"] == "not built"
    monkeypatch.setenv("RADARLOC_NUMBA", "off")
    assert not _accel.available() and _accel.status()["state"] == "off"


def test_the_cache_folder_depends_on_every_kernel_source_and_the_cpu(monkeypatch):
    if not _accel.installed():
        pytest.skip("numba not installed")
    base = _accel.cache_dir()
    cpu = "haswell" if _accel._cpu()[0] != "haswell" else "generic"
    monkeypatch.setattr(_accel, "_key_cache", [])
    monkeypatch.setenv("NUMBA_CPU_NAME", cpu)
    other = _accel.cache_dir()
    assert other != base and other.name.startswith(f"{cpu}-")
    monkeypatch.setattr(_accel, "_key_cache", [])
    monkeypatch.setattr(_accel, "KERNEL_MODULES", _accel.KERNEL_MODULES[:-1])
    assert _accel.cache_dir() != other


@pytest.mark.skipif(not _accel.available(), reason="numba not installed")
def test_no_kernel_runs_as_python_when_the_kernels_are_on():
    """Every call reaches the compiled dispatcher: a Python call of a kernel's own code (a
    name bound before the kernels activated, say in a dict) would be the slow path."""
    import sys

    from radarloc.geometry import METHODS, MeasurementModel, multilaterate
    from radarloc.scenario import builtin_pipelines, builtin_scene

    codes = {fn.__code__ for _, _, fn, _ in _accel._REGISTRY}
    seen = set()

    def prof(frame, event, arg):
        if event == "call" and frame.f_code in codes:
            seen.add(frame.f_code.co_name)

    scene = builtin_scene(rng=1)
    stack, radar = builtin_pipelines()
    r = np.linspace(4.0, 6.0, 100)
    model = MeasurementModel.monostatic(np.array([[-0.2, 0.0], [0.0, 0.0], [0.2, 0.0]]))
    z = model.predict(np.c_[np.zeros(20), np.linspace(3, 6, 20)])
    sys.setprofile(prof)
    try:
        stack.run(scene.sweep_data)
        radar.run(scene.fmcw_data)
        for m in METHODS.values():
            m.solve(r, r + 0.01, sensors=(0.0, -0.2, 0.2) if m.n_sensors == 3 else (0.0, 0.2))
        multilaterate(z, model, sigma=1e-3)
        _linalg_kernel.tall_svd(np.ones((8, 2), complex))
    finally:
        sys.setprofile(None)
    assert not seen, f"kernels run as Python: {sorted(seen)}"


@pytest.mark.skipif(not _accel.available(), reason="numba not installed")
def test_periodogram_peak_kernel_equals_numpy_path(monkeypatch):
    from radarloc.array.angle import periodogram_peak

    g = np.random.default_rng(8)
    t = np.arange(256)
    f_true = g.uniform(-0.45, 0.45, 9)
    y = np.exp(2j * np.pi * f_true[:, None, None] * t) * g.uniform(0.5, 2, (9, 4, 1))
    y = y + 0.1 * (g.standard_normal(y.shape) + 1j * g.standard_normal(y.shape))
    y[0] = 0.0  # no peak at all: both stay where they start
    start = f_true + g.uniform(-0.4, 0.4, 9) / 256
    out = []
    for on in (True, False):
        monkeypatch.setattr(_accel, "enabled", on)
        out.append(periodogram_peak(y, t, start, 0.5 / 256))
        # one member without a batch: a float, the same as the batch's
        out.append(periodogram_peak(y[3], t, float(start[3]), 0.5 / 256))
    fast, fast1, slow, slow1 = out
    assert isinstance(fast1, float) and isinstance(slow1, float)
    np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-9 / 256)
    assert abs(fast1 - fast[3]) <= 1e-12 and abs(slow1 - slow[3]) <= 1e-12
    assert fast[0] == start[0] and slow[0] == start[0]
    # the peak each starts on: within a small fraction of a bin of the tone
    assert np.max(np.abs(slow[1:] - f_true[1:])) < 0.05 / 256


@pytest.mark.skipif(not _accel.available(), reason="numba not installed")
def test_cfar_kernels_equal_numpy_paths(monkeypatch):
    """2-D CA-CFAR box sums and the 3 x 3 peak test: kernels against the numpy paths.

    Maps of exponential noise with echoes up to 90 dB over it and plateaus (ties), every
    combination of periodic and mirrored edges. The training sums are running sums either
    way: equal to rounding of the largest cell (``1e-12`` of it); detections and peaks the
    same cells.
    """
    from radarloc.spectral import cfar_2d, peaks_2d

    g = np.random.default_rng(21)
    for trial in range(24):
        d, r = int(g.integers(13, 70)), int(g.integers(21, 300))
        p = g.exponential(size=(d, r))
        for _ in range(5):
            p[g.integers(d), g.integers(r)] = 10 ** g.uniform(1, 9)
        if trial % 3 == 0:
            p[:3, :5] = 2.0  # a flat top: one peak, the first in scan order
            p[-1, -1] = p[-1, 0] = 3.0  # equal neighbours across a periodic edge
        circ = (bool(trial % 2), bool(trial // 2 % 2))
        out = []
        for on in (True, False):
            monkeypatch.setattr(_accel, "enabled", on)
            res = cfar_2d(p, guard=(2, 2), train=(4, 8), circular=circ)
            out.append((res.noise, res.detections,
                        peaks_2d(p, res.detections | (p > 1.9), circular=circ)))
        (n1, d1, k1), (n2, d2, k2) = out
        assert np.all(np.abs(n1 - n2) <= 1e-12 * p.max()), trial
        assert np.array_equal(d1, d2) and np.array_equal(k1, k2), trial
        # the numpy path's peaks, checked cell by cell from their definition
        for i, j in k2:
            nb = [p[(i + a) % d if circ[0] else i + a, (j + b) % r if circ[1] else j + b]
                  for a in (-1, 0, 1) for b in (-1, 0, 1) if (a or b)
                  and (circ[0] or 0 <= i + a < d) and (circ[1] or 0 <= j + b < r)]
            assert p[i, j] >= max(nb)


@pytest.mark.skipif(not _accel.available(), reason="numba not installed")
def test_channel_power_kernel_equals_numpy_path(monkeypatch):
    from radarloc.array.mimo import _channel_power

    g = np.random.default_rng(5)
    cube = (g.standard_normal((12, 16, 40)) + 1j * g.standard_normal((12, 16, 40))) * 1e3
    for c in (cube.astype(np.complex64), cube):
        out = []
        for on in (True, False):
            monkeypatch.setattr(_accel, "enabled", on)
            out.append(_channel_power(c))
        np.testing.assert_allclose(out[0], out[1], rtol=1e-6 if c.dtype == np.complex64 else 1e-13)
        assert out[0].dtype == np.float64
