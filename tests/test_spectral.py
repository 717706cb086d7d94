"""Spectral estimators: round trips, resolution, Cramer-Rao efficiency, model order, bad input.

Frequencies are in cycles/sample; the Rayleigh resolution of N samples is 1/N.
"""

import warnings

import numpy as np
import pytest

from radarloc import ConvergenceWarning, ValidationError
from radarloc.analysis import crb_frequency, crb_tones
from radarloc.spectral import (
    ESTIMATORS,
    esprit,
    estimate,
    estimate_order,
    fft_peaks,
    matrix_pencil,
    prony,
    relax,
)

N_ALL = sorted(ESTIMATORS)


def tones(f, a, n, *, noise_var=0.0, rng=None, damping=None):
    """sum_k a_k exp((-d_k + 2j pi f_k) n) + complex white noise of power noise_var."""
    f, a = np.atleast_1d(f), np.atleast_1d(np.asarray(a, complex))
    d = np.zeros(np.broadcast_shapes(f.shape, a.shape)) if damping is None else damping
    idx = np.arange(n)
    x = (a[..., None] * np.exp((-d + 2j * np.pi * f)[..., None] * idx)).sum(axis=-2)
    if noise_var:
        g = np.random.default_rng(rng)
        x = x + np.sqrt(noise_var / 2) * (
            g.standard_normal(x.shape) + 1j * g.standard_normal(x.shape)
        )
    return x


def monte_carlo_frames(n, snr_db, trials, rng):
    g = np.random.default_rng(rng)
    f0 = g.uniform(0.05, 0.45, trials)
    ph = np.exp(1j * g.uniform(0, 2 * np.pi, trials))
    s2 = 10 ** (-snr_db / 10)
    x = ph[:, None] * np.exp(2j * np.pi * f0[:, None] * np.arange(n))
    x = x + np.sqrt(s2 / 2) * (g.standard_normal(x.shape) + 1j * g.standard_normal(x.shape))
    return x, f0, s2


@pytest.mark.parametrize("method", N_ALL)
def test_noise_free_single_tone_every_estimator(method):
    x = tones(0.1234567, 1.5 * np.exp(0.7j), 64)
    r = estimate(x, method)
    tol = 2e-4 / 64 if method == "fft" else 1e-9  # fft: interpolation bias (peaks.py table)
    assert abs(r.frequencies[0] - 0.1234567) < tol
    assert abs(r.amplitudes[0] - 1.5 * np.exp(0.7j)) < (5e-3 if method == "fft" else 1e-8)
    assert r.method == method and r.order == 1


@pytest.mark.parametrize("method", ["matrix_pencil", "esprit", "prony", "relax"])
def test_noise_free_four_close_tones_exact(method):
    f = np.array([0.1, 0.1 + 1 / 64, 0.3, 0.31])
    a = np.array([1.0, 0.8j, -0.6, 0.5 + 0.5j])
    r = estimate(tones(f, a, 64), method, 4)
    order = np.argsort(r.frequencies)
    tol = 1e-7 if method == "relax" else 1e-9
    np.testing.assert_allclose(r.frequencies[order], f, atol=tol)
    np.testing.assert_allclose(r.amplitudes[order], a, atol=1e-5 if method == "relax" else 1e-8)
    assert r.cost < 1e-10


@pytest.mark.parametrize("method", ["matrix_pencil", "prony", "esprit"])
def test_damped_exponentials(method):
    f, d = np.array([0.15, 0.4]), np.array([0.02, 0.005])
    x = tones(f, [2.0, 1.0j], 48, damping=d)
    kw = {"forward_backward": False} if method == "esprit" else {}
    r = estimate(x, method, 2, **kw)
    order = np.argsort(r.frequencies)
    np.testing.assert_allclose(r.frequencies[order], f, atol=1e-9)
    np.testing.assert_allclose(r.damping[order], d, atol=1e-9)


@pytest.mark.parametrize("method", N_ALL)
def test_real_input_real_sinusoids(method):
    n = np.arange(128)
    x = 1.0 * np.cos(2 * np.pi * 0.12 * n + 0.3) + 0.4 * np.cos(2 * np.pi * 0.33 * n - 1.0)
    r = estimate(x, method, 2)
    assert r.real
    order = np.argsort(r.frequencies)
    tol = 1e-4 / 128 if method == "fft" else 1e-8
    np.testing.assert_allclose(r.frequencies[order], [0.12, 0.33], atol=tol)
    # amplitude of the positive-frequency exponential: the cosine amplitude / 2
    np.testing.assert_allclose(np.abs(r.amplitudes[order]), [0.5, 0.2], atol=5e-3)
    np.testing.assert_allclose(r.model(128), x, atol=2e-2 if method == "fft" else 1e-6)


@pytest.mark.parametrize("phase", [0.0, np.pi / 2, np.pi, 3 * np.pi / 2])
@pytest.mark.parametrize("method", ["relax", "matrix_pencil"])
def test_half_rayleigh_pair_split_at_30_db(method, phase):
    # Issue 3 bar: separation 0.5 / N, SNR 30 dB per tone -> errors < 0.05 / N. The FFT
    # merges the pair (checked below). N = 128; the CRB of each frequency here is about
    # 0.0026 / N, so 0.05 / N is ~19 sigma.
    n = 128
    f = np.array([0.2, 0.2 + 0.5 / n])
    x = tones(f, [1.0, np.exp(1j * phase)], n, noise_var=1e-3, rng=int(phase * 10))
    r = estimate(x, method, 2)
    err = np.abs(np.sort(r.frequencies) - f) * n
    assert err.max() < 0.05, err
    merged = np.sort(fft_peaks(x, 2).frequencies)
    assert np.abs(merged - f).max() * n > 0.05  # the periodogram cannot split them


def test_crb_formula_against_fisher_information():
    # One tone: var(f) >= 6 / ((2 pi)^2 SNR N (N^2 - 1)) (Rife & Boorstyn 1974)
    for n, snr in ((16, 10.0), (256, 100.0)):
        one = crb_tones([0.2], [np.sqrt(snr)], n, 1.0)[0]
        np.testing.assert_allclose(one, crb_frequency(n, snr), rtol=1e-9)
    # well separated tones decouple: each bound is its single-tone bound
    two = crb_tones([0.1, 0.4], [1.0, 2.0], 128, 0.01)
    np.testing.assert_allclose(two, [crb_frequency(128, 100.0), crb_frequency(128, 400.0)],
                               rtol=2e-2)


@pytest.mark.parametrize(
    ("method", "bound"),
    [("relax", 1.2), ("matrix_pencil", 1.2), ("esprit", 1.2), ("prony", 1.5), ("fft", 1.8)],
)
def test_single_tone_rmse_near_crb(method, bound):
    # Issue 3 bar for relax and matrix pencil: RMSE within 1.2 x sqrt(CRB) at >= 20 dB.
    # CRB: var(f) = 6 / ((2 pi)^2 SNR N (N^2 - 1)), SNR = |a|^2 / sigma^2 per sample.
    # 1000 trials: the RMSE estimate has ~2.2 % relative spread; measured ratios are
    # relax 1.00, matrix pencil 1.06-1.08, esprit 1.05-1.07, prony 1.28-1.34 (L = N/2) and
    # fft 1.5-1.65 (Hann window, the price of its low sidelobes).
    n, snr_db = 64, 20.0
    x, f0, s2 = monte_carlo_frames(n, snr_db, 1000, rng=12345)
    r = estimate(x, method)
    rmse = np.sqrt(np.mean((r.frequencies[:, 0] - f0) ** 2))
    ratio = rmse / np.sqrt(crb_frequency(n, 1 / s2))
    assert 0.9 < ratio < bound, ratio


def test_batch_equals_loop():
    g = np.random.default_rng(3)
    x = tones(g.uniform(0, 1, (2, 3, 2)), g.standard_normal((2, 3, 2)) + 1j, 40,
              noise_var=0.01, rng=4)
    for method in N_ALL:
        batch = estimate(x, method, 2)
        assert batch.frequencies.shape == (2, 3, 2)
        for i in np.ndindex(2, 3):
            one = estimate(x[i], method, 2)
            np.testing.assert_allclose(batch.frequencies[i], one.frequencies, atol=1e-12)
            np.testing.assert_allclose(batch.amplitudes[i], one.amplitudes, atol=1e-10)


def test_results_are_frozen():
    r = relax(tones(0.2, 1.0, 16))
    with pytest.raises(ValueError, match="read-only"):
        r.frequencies[0] = 0.0


def test_model_reconstructs_noise_free_input():
    f, a = [0.05, 0.2, 0.6], [1.0, 0.5j, 0.25]
    x = tones(f, a, 50)
    for method in ("relax", "matrix_pencil", "esprit", "prony"):
        r = estimate(x, method, 3)
        np.testing.assert_allclose(r.model(50), x, atol=1e-6)


def test_relax_close_equal_tones_converge_quickly():
    # shared/NOTES.md: equal-amplitude K = 4 with a pair one bin apart cycled in a plain
    # RELAX. Our joint polish + best-of-3 candidates: converged, few cycles.
    n = 256
    f = np.array([0.1, 0.1 + 1 / n, 0.3, 0.35])
    g = np.random.default_rng(9)
    ph = np.exp(1j * g.uniform(0, 2 * np.pi, (50, 4)))
    x = tones(f, ph, n, noise_var=0.01, rng=10)
    r = relax(x, 4)
    assert r.converged.all() and r.n_iter.max() <= 20
    err = np.abs(np.sort(r.frequencies, axis=-1) - f).max() * n
    assert err < 0.05


def test_relax_warns_when_it_runs_out_of_iterations():
    x = tones([0.2, 0.2 + 0.4 / 64, 0.21], [1, 1, 1], 64, noise_var=1e-4, rng=1)
    with pytest.warns(ConvergenceWarning, match="max_iter=1"):
        r = relax(x, 3, max_iter=1, tol=0.0)
    assert not r.converged


def test_model_order_mdl_aic_and_cfar():
    g = np.random.default_rng(5)
    f = np.array([0.1, 0.3, 0.7])
    ph = np.exp(1j * g.uniform(0, 2 * np.pi, (100, 3)))
    x = tones(f, ph, 64, noise_var=0.01, rng=6)  # 20 dB per tone
    mdl = estimate_order(x)
    aic = estimate_order(x, criterion="aic")
    assert np.mean(mdl == 3) >= 0.95
    assert (aic >= mdl).all()
    r = relax(x, "cfar", pfa=1e-4)
    assert np.mean(r.order == 3) >= 0.9
    r = matrix_pencil(x, "mdl")
    assert r.frequencies.shape[-1] == mdl.max()
    # pure noise: no components above the CFAR threshold, order 0 almost always
    noise = tones(np.zeros((50, 1)), np.zeros((50, 1)), 64, noise_var=1.0, rng=8)
    assert np.mean(relax(noise, "cfar", pfa=1e-4).order == 0) >= 0.9


def test_real_order_counts_sinusoids():
    n = np.arange(128)
    x = np.cos(2 * np.pi * 0.1 * n) + np.cos(2 * np.pi * 0.3 * n)
    x = x + 0.05 * np.random.default_rng(0).standard_normal(128)
    assert int(estimate_order(x)) == 2


@pytest.mark.parametrize("method", N_ALL)
def test_bad_input_is_named(method):
    with pytest.raises(ValidationError, match="samples"):
        estimate(np.zeros(0, complex), method)
    with pytest.raises(ValidationError, match="samples"):
        estimate(np.ones(2, complex), method)
    with pytest.raises(ValidationError, match="finite"):
        estimate(np.array([1, 2, np.nan, 4, 5, 6], complex), method)
    with pytest.raises(ValidationError, match="finite"):
        estimate(np.array([1, 2, np.inf, 4, 5, 6]), method)
    with pytest.raises(ValidationError, match="order=40"):
        estimate(np.ones(16, complex), method, 40)
    with pytest.raises(ValidationError, match="order"):
        estimate(np.ones(16, complex), method, 0)
    with pytest.raises(ValidationError, match="order"):
        estimate(np.ones(16, complex), method, "many")
    with pytest.raises(ValidationError, match="fs"):
        estimate(np.ones(16, complex), method, 1, fs=-1.0)


def test_bad_options_and_method():
    with pytest.raises(ValidationError, match="not a spectral estimator"):
        estimate(np.ones(8), "music")
    with pytest.raises(ValidationError, match="pencil"):
        matrix_pencil(np.ones(16, complex), 2, pencil=1)
    with pytest.raises(ValidationError, match="prediction_order"):
        prony(np.ones(16, complex), 2, prediction_order=15)
    with pytest.raises(ValidationError, match="rows"):
        esprit(np.ones(16, complex), 2, rows=2)
    with pytest.raises(ValidationError, match="n_fft"):
        relax(np.ones(16, complex), n_fft=8)
    with pytest.raises(ValidationError, match="window"):
        fft_peaks(np.ones(16, complex), window="nope")
    with pytest.raises(ValidationError, match="interpolation"):
        fft_peaks(np.ones(16, complex), interpolation="cubic")
    with pytest.raises(ValidationError, match="must hold numbers"):
        relax(np.array(["a", "b", "c", "d"]))


def test_no_warnings_on_zero_signal():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for method in N_ALL:
            r = estimate(np.zeros(32, complex), method)
            assert r.frequencies.shape == (1,)


@pytest.mark.parametrize("accel", [True, False])
@pytest.mark.parametrize("real", [False, True])
def test_zero_frames_report_no_components(monkeypatch, accel, real):
    """An all-zero frame (a dead channel) has no components in any estimator; RELAX used
    to report K zero-amplitude tones at an arbitrary frequency, the live frames are kept."""
    from radarloc import _accel

    monkeypatch.setattr(_accel, "enabled", accel)
    live = tones([0.1, 0.3], [1.0, 0.5], 64, noise_var=1e-4, rng=3)
    x = np.stack([np.zeros(64, complex), live])
    if real:
        x = x.real
    for method in ESTIMATORS:
        r = estimate(x, method, order=2)
        assert not r.valid[0].any() and np.isnan(r.frequencies[0]).all(), method
        assert r.valid[1].sum() >= 1, method
    r = relax(x, 2)
    np.testing.assert_allclose(np.sort(r.frequencies[1]), [0.1, 0.3], atol=1e-3)


def test_matrix_pencil_truncated_svd_matches_full():
    # long records use scipy's truncated SVD; the poles equal the full-SVD ones
    from radarloc.spectral._common import hankel, principal_right, shift_invariant_poles

    x = tones([0.1, 0.1 + 1 / 1200, 0.3], [1.0, 0.8j, 0.5], 1200, noise_var=0.01, rng=2)
    y = hankel(x[None].astype(complex), 1200 - 400)
    _, _, vh = np.linalg.svd(y, full_matrices=False)
    full = np.sort_complex(shift_invariant_poles(np.swapaxes(vh[:, :3, :], -1, -2))[0])
    fast = np.sort_complex(shift_invariant_poles(principal_right(y, 3))[0])
    np.testing.assert_allclose(fast, full, atol=1e-9)
    r = matrix_pencil(x, 3)
    np.testing.assert_allclose(np.sort(r.frequencies), [0.1, 0.1 + 1 / 1200, 0.3], atol=2e-5)


def test_prony_root_search_equals_companion_eigenvalues():
    """Both root paths of Prony (search near the unit circle for large L, the companion
    matrix's eigenvalues otherwise) give the same poles; the search falls back itself."""
    import sys

    P = sys.modules["radarloc.spectral.prony"]
    rng = np.random.default_rng(2)
    n = 400
    t = np.arange(n)
    for f in ([0.1], [0.1, 0.1 + 1.2 / n, 0.37], [0.05, 0.45, 0.9, 0.91]):
        x = np.exp(2j * np.pi * np.array(f)[:, None] * t).sum(0)
        x = x + 0.2 * (rng.standard_normal((6, n)) + 1j * rng.standard_normal((6, n)))
        d = P.hankel(x, n - n // 2)
        vs = P.principal_right(d, len(f)).conj()
        g = vs[:, 0, :].conj()
        u = -np.einsum("bij,bj->bi", vs, g)
        u[:, 0] += 1.0
        u /= (1.0 - np.einsum("bj,bj->b", g.conj(), g).real)[:, None]
        a = np.sort_complex(P.signal_roots(u, len(f)))
        b = np.sort_complex(P.companion_roots(u, len(f)))
        np.testing.assert_allclose(a, b, atol=1e-9)
    # A polynomial with no roots near the unit circle: the search hands over to eig.
    u = np.zeros((1, 101), complex)
    u[0, 0], u[0, 100] = 1.0, 3.0**-100
    np.testing.assert_allclose(
        np.sort_complex(P.signal_roots(u, 2)), np.sort_complex(P.companion_roots(u, 2))
    )


@pytest.mark.parametrize("sep_bins", [0.1, 0.3, 0.5, 1.0])
def test_prony_root_search_keeps_clustered_poles(sep_bins):
    """Two tones closer than the search grid's cell make one dip of |Q|: the search must
    not trade the cluster's partner for an extraneous root (40 noise-free frames, N = 256,
    L = 128 > the companion path's limit); both come back as the eigenvalues give them."""
    rng = np.random.default_rng(int(10 * sep_bins))
    n = 256
    t = np.arange(n)
    f1 = rng.uniform(0.05, 0.45, 40)
    f = np.stack([f1, f1 + sep_bins / n], axis=-1)
    ph = rng.uniform(0, 2 * np.pi, (40, 2, 1))
    x = np.exp(1j * (2 * np.pi * f[..., None] * t + ph)).sum(axis=1)
    r = prony(x, 2)
    np.testing.assert_allclose(np.sort(r.frequencies, axis=-1), f, atol=1e-6 / n)


def test_smooth_length_is_the_next_5_smooth_integer():
    from radarloc.spectral._common import smooth_length

    def brute(n):
        m = max(n, 1)
        while True:
            q = m
            for f in (2, 3, 5):
                while q % f == 0:
                    q //= f
            if q == 1:
                return m
            m += 1

    for n in [*range(1, 2100), 6404, 123457]:
        assert smooth_length(n) == brute(n), n
    assert smooth_length(4 * 1601) == 6480  # not scipy's 6468 = 2^2 3 7^2 11


def test_matrix_pencil_forward_backward_nears_the_bound_for_close_pairs():
    # Two undamped tones 0.8 bin apart at N = 256, 30 dB; the Cramer-Rao bound from
    # analysis.crb_tones (Fisher matrix), tones generated here. Subspace methods stay above
    # the bound for close pairs at any SNR (their asymptotic variance); forward-backward
    # averaging removes a good part of the gap (2.0x -> 1.5x here, 500 frames: +-5 %).
    g = np.random.default_rng(21)
    n, frames, s2 = 256, 500, 10 ** (-30 / 10)
    f = np.array([0.1, 0.1 + 0.8 / n])
    t = np.arange(n)
    ph = np.exp(2j * np.pi * g.uniform(0, 1, (frames, 2)))
    x = (ph[:, :, None] * np.exp(2j * np.pi * f[:, None] * t)).sum(1)
    x = x + np.sqrt(s2 / 2) * (g.standard_normal(x.shape) + 1j * g.standard_normal(x.shape))
    crb = np.sqrt(crb_tones(f, np.ones(2), n, s2))

    def ratio(res):
        e = np.sort(res.frequencies, axis=-1) - f
        return np.max(np.sqrt(np.mean(e**2, axis=0)) / crb)

    plain = ratio(matrix_pencil(x, 2))
    fb = ratio(matrix_pencil(x, 2, forward_backward=True))
    assert fb < 0.85 * plain and fb < 1.7
    # apart, both at the bound; damped data keep the default (no averaging)
    far = np.array([0.1, 0.3])
    y = (ph[:50, :, None] * np.exp(2j * np.pi * far[:, None] * t)).sum(1)
    y = y + np.sqrt(s2 / 2) * (g.standard_normal(y.shape) + 1j * g.standard_normal(y.shape))
    e = np.sort(matrix_pencil(y, 2, forward_backward=True).frequencies, axis=-1) - far
    assert np.max(np.sqrt(np.mean(e**2, axis=0)) / np.sqrt(crb_tones(far, np.ones(2), n, s2))) < 1.3
    with pytest.raises(ValidationError, match="forward_backward"):
        matrix_pencil(y, 2, forward_backward=1)


@pytest.mark.parametrize("snr_db", [None, 30.0])
def test_relax_four_tones_a_bin_apart_reach_the_least_squares_optimum(snr_db):
    # Four equal tones 1 bin apart, N = 64, random phases (generated here). RELAX alone
    # ended in a local minimum in 6-12 % of such frames with converged=True; with the
    # subspace-started joint fits every frame reaches the optimum that the joint polish
    # started from the truth finds (the cost to 1e-6); the worst frequency error at 30 dB is
    # then a noise excursion of a tight cluster (under 0.25 bin; local minima were 0.6).
    from radarloc.spectral.relax import _component, _polish

    g = np.random.default_rng(40)
    n, frames = 64, 150
    f = 0.1 + np.arange(4) / n
    t = np.arange(n)
    ph = np.exp(2j * np.pi * g.uniform(0, 1, (frames, 4)))
    x = (ph[:, :, None] * np.exp(2j * np.pi * f[:, None] * t)).sum(1)
    if snr_db is not None:
        s2 = 10 ** (-snr_db / 10)
        x = x + np.sqrt(s2 / 2) * (g.standard_normal(x.shape) + 1j * g.standard_normal(x.shape))
    r = relax(x, 4)
    ft, at, _ = _polish(x, np.tile(f, (frames, 1)), ph.astype(complex), False, iters=100)
    res = x - _component(ft, at, n, False)
    best = np.einsum("bn,bn->b", res.conj(), res).real
    assert (r.cost <= best * (1 + 1e-6) + 1e-18 * n).all()
    assert np.abs(np.sort(r.frequencies, axis=-1) - f).max() * n < 0.25
    assert r.converged.all()


def test_relax_says_when_the_residual_keeps_a_tone_inside_the_cluster():
    # three tones a bin apart fitted with two: the fit cannot be right there, so converged
    # is False (a tone far from the fitted ones is not this check's business)
    g = np.random.default_rng(41)
    n = 64
    t = np.arange(n)
    f = 0.2 + np.arange(3) / n
    ph = np.exp(2j * np.pi * g.uniform(0, 1, (20, 3)))
    x = (ph[:, :, None] * np.exp(2j * np.pi * f[:, None] * t)).sum(1)
    x = x + 0.01 * (g.standard_normal(x.shape) + 1j * g.standard_normal(x.shape))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # said by converged, not by a warning
        r = relax(x, 2)
    assert (~r.converged).mean() > 0.6
    far = np.exp(2j * np.pi * 0.1 * t) + np.exp(2j * np.pi * 0.4 * t) + 0.01 * x[:1].real
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert relax(far, 1).converged.all()
