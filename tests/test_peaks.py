"""Range profiles, peak picking, Shishanov 2019 eq 24 interpolation and CFAR false-alarm rates."""

import warnings

import numpy as np
import pytest

from radarloc import ValidationError
from radarloc._signal import _window
from radarloc.spectral import (
    adaptive_threshold,
    cfar,
    cfar_factor,
    find_peaks,
    parabolic_interpolation,
    range_profile,
)


def worst_bias(n, pad, window, log):
    worst = 0.0
    for d in np.linspace(-0.5, 0.5, 101):
        f = (20 + d) / n
        x = np.exp(2j * np.pi * f * np.arange(n))
        s = np.abs(np.fft.fft(x * _window(window, n), n=pad * n))
        i = int(np.argmax(s))
        p, _ = parabolic_interpolation(s, np.array([i]), log=log)
        worst = max(worst, abs(p[0] / pad - (20 + d)))
    return worst


# The table in parabolic_interpolation's docstring, in bins of 1/N (documented value, rounded up).
@pytest.mark.parametrize(
    ("pad", "window", "log", "documented"),
    [
        (1, "boxcar", False, 0.24),
        (1, "boxcar", True, 0.17),
        (1, "hann", False, 0.053),
        (1, "hann", True, 0.017),
        (2, "hann", True, 0.0017),
        (4, "boxcar", False, 0.0015),
        (4, "hann", True, 0.0002),
    ],
)
def test_parabolic_bias_is_as_documented(pad, window, log, documented):
    got = worst_bias(64, pad, window, log)
    assert got <= documented
    assert got >= 0.5 * documented  # the table is not a loose upper bound either


def test_parabolic_exact_for_a_parabola_and_gaussian_in_log():
    t = np.arange(10.0)
    y = 105 - (t - 4.3) ** 2
    pos, peak = parabolic_interpolation(y, np.array([4]), circular=False)
    np.testing.assert_allclose(pos, [4.3], rtol=1e-12)
    np.testing.assert_allclose(peak, [105.0], rtol=1e-12)
    g = np.exp(-((t - 6.2) ** 2) / 3)
    pos, peak = parabolic_interpolation(g, np.array([6]), log=True, circular=False)
    np.testing.assert_allclose(pos, [6.2], rtol=1e-12)
    np.testing.assert_allclose(peak, [1.0], rtol=1e-12)


def test_parabolic_batched_and_edges():
    y = np.array([[0.0, 1.0, 3.0, 1.0, 0.0], [5.0, 1.0, 0.0, 1.0, 4.0]])
    pos, _ = parabolic_interpolation(y, np.array([[2], [0]]), circular=False)
    np.testing.assert_allclose(pos, [[2.0], [0.0]])  # symmetric peak; edge peak not moved
    pos, _ = parabolic_interpolation(y, np.array([[2], [0]]), circular=True)
    assert -0.5 < pos[1, 0] < 0  # its wrapped left neighbour (4.0) pulls it below bin 0


def test_range_profile_scaling_and_window_names():
    x = 0.5 * np.exp(2j * np.pi * 10 / 64 * np.arange(64))
    for w in ("boxcar", "hann", ("kaiser", 8.0)):
        p = range_profile(x, window=w, n_fft=256)
        assert np.argmax(np.abs(p)) == 40
        np.testing.assert_allclose(np.abs(p).max(), 0.5, rtol=1e-12)
    with pytest.raises(ValidationError, match="n_fft"):
        range_profile(x, n_fft=10)
    with pytest.raises(ValidationError, match="window"):
        range_profile(x, window="triangle-ish")


def test_find_peaks_orders_and_pads():
    p = np.array([0, 3, 0, 5, 0, 1, 0, 0.0])
    idx, found = find_peaks(p, 4)
    np.testing.assert_array_equal(idx[:3], [3, 1, 5])
    np.testing.assert_array_equal(found, [True, True, True, False])
    idx, found = find_peaks(p, 2, threshold=4.0)
    np.testing.assert_array_equal(found, [True, False])
    with pytest.raises(ValidationError, match="k="):
        find_peaks(p, 0)


def test_find_peaks_against_brute_force():
    """Oracle: a loop over the samples with explicit neighbours, peaks ranked by value then
    index. Integer-valued random spectra (many ties), circular or not, thresholds, k past
    the number of peaks and past the length; one row and the same row in a batch."""
    g = np.random.default_rng(5)
    for _ in range(200):
        m = int(g.integers(3, 40))
        p = g.integers(0, 4, m).astype(float)
        k = int(g.integers(1, m + 5))
        for circ in (True, False):
            thr = None if g.random() < 0.5 else float(g.integers(0, 3))
            peaks = []
            for i in range(m):
                left = p[i - 1] if (i > 0 or circ) else -np.inf
                right = p[(i + 1) % m] if (i < m - 1 or circ) else -np.inf
                if p[i] > left and p[i] >= right and (thr is None or p[i] > thr):
                    peaks.append(i)
            peaks.sort(key=lambda i: (-p[i], i))
            want = np.zeros(k, int)
            want[: min(len(peaks), k)] = peaks[:k]
            for got_idx, got_found in (
                find_peaks(p, k, circular=circ, threshold=thr),
                [v[0] for v in find_peaks(p[None], k, circular=circ, threshold=thr)],
            ):
                np.testing.assert_array_equal(got_idx, want)
                np.testing.assert_array_equal(got_found, np.arange(k) < len(peaks))


def test_cfar_factors():
    # CA: alpha = N (pfa^(-1/N) - 1); OS: the product formula holds at the returned alpha
    assert np.isclose(cfar_factor(1e-6, 16), 16 * (1e-6 ** (-1 / 16) - 1))
    a = cfar_factor(1e-4, 24, method="os", rank=18)
    i = np.arange(18)
    assert np.isclose(np.prod((24 - i) / (24 - i + a)), 1e-4, rtol=1e-9)
    with pytest.raises(ValidationError, match="pfa"):
        cfar_factor(1.5, 16)
    with pytest.raises(ValidationError, match="rank"):
        cfar_factor(1e-3, 16, method="os", rank=17)


@pytest.mark.parametrize("method", ["ca", "os"])
def test_cfar_false_alarm_rate_on_white_noise(method):
    # exponential power cells (unwindowed FFT of complex white noise): the design pfa holds.
    # 400 x 256 cells at pfa 1e-2 -> 1024 expected alarms, Poisson sd 32; allow 5 sd.
    g = np.random.default_rng(1)
    x = g.standard_normal((400, 256)) + 1j * g.standard_normal((400, 256))
    power = np.abs(np.fft.fft(x, axis=-1)) ** 2
    res = cfar(power, method=method, guard=1, train=8, pfa=1e-2)
    assert abs(res.detections.sum() - 1024) < 5 * 32
    # a strong target is detected; its neighbours (guard cells) do not mask it
    power[:, 40] += 1e4 * power.mean()
    assert cfar(power, method=method, guard=1, train=8, pfa=1e-6).detections[:, 40].all()


def test_os_cfar_resists_a_second_target_in_the_window():
    g = np.random.default_rng(2)
    power = g.exponential(1.0, (200, 128))
    power[:, 60] += 300.0
    power[:, 64] += 300.0  # interferer inside the training window of cell 60
    ca = cfar(power, method="ca", guard=1, train=8, pfa=1e-6).detections[:, 60].mean()
    os_ = cfar(power, method="os", guard=1, train=8, pfa=1e-6).detections[:, 60].mean()
    assert os_ > ca and os_ > 0.95


def test_adaptive_threshold_pfa():
    g = np.random.default_rng(3)
    power = g.exponential(2.0, (500, 512))
    thr = adaptive_threshold(power, pfa=1e-2)
    rate = (power > thr).mean()
    assert abs(rate - 1e-2) < 2e-3
    with pytest.raises(ValidationError, match="pfa"):
        adaptive_threshold(power, pfa=0.0)


def test_cfar_bad_input():
    with pytest.raises(ValidationError, match="cells"):
        cfar(np.ones(5), guard=2, train=8)
    with pytest.raises(ValidationError, match=">= 0"):
        cfar(-np.ones(64))
    with pytest.raises(ValidationError, match="method"):
        cfar(np.ones(64), method="go")


@pytest.mark.parametrize("shape", [(1,), (2,), (7,), (250,), (3, 5), (2, 3, 8), (4, 0)])
def test_median_last_is_numpys_median(shape):
    from radarloc.spectral.peaks import median_last

    p = np.random.default_rng(len(shape) * 100 + shape[-1]).exponential(size=shape)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # np.median of no cells: NaN
        want = np.median(p, axis=-1, keepdims=True)
        got = median_last(p)
    np.testing.assert_array_equal(got, want)
