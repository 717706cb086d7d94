"""Model-based multipath height: fit the three-echo pattern, exact flat-ground geometry.

Each target contributes ``a_1 e(AB) + a_2 e((AB + ACB)/2) + a_3 e(ACB)`` to the beat
signal, ``e(r)`` the beat tone of range ``r``; the amplitudes are free (unknown ground
reflection, antenna pattern and RCS), the two ranges per target are fitted jointly by
variable projection, and the height follows exactly from ``ACB^2 - AB^2 = 4 h_s h_t``.
"""

from __future__ import annotations

import numpy as np
import scipy.optimize

from .._validation import as_float, frozen
from ..constants import C
from ..errors import ValidationError
from ..results import HeightResult, HeightStatus
from ..spectral import adaptive_threshold, find_peaks, parabolic_interpolation, range_profile
from ..waveform import FMCW
from .finder import integrate_frames
from .geometry import exact_height, ground_distance, height_gradient

__all__ = ["fit_multipath", "height_finder", "detect_targets"]


def _tones(w: FMCW, ranges: np.ndarray, n: int) -> np.ndarray:
    """Beat tones of ranges (..., E) over ``n`` samples, shape (..., n, E).

    The exact beat phase ``f0 tau - S tau^2 / 2`` is included, so a fitted amplitude is the
    echo's own complex amplitude.
    """
    tau = 2.0 * ranges / C
    t = np.arange(n) / w.sample_rate
    phase = w.carrier * tau - 0.5 * w.slope * tau**2
    return np.exp(2j * np.pi * (phase[..., None, :] + w.slope * tau[..., None, :] * t[:, None]))


def _columns(w: FMCW, r1: np.ndarray, dr: np.ndarray, n: int) -> np.ndarray:
    """Three echo tones per target: (..., n, 3T) for (..., T) parameters."""
    ranges = np.stack([r1, r1 + 0.5 * dr, r1 + dr], axis=-1)  # (..., T, 3)
    return _tones(w, ranges.reshape(*ranges.shape[:-2], -1), n)


def _fit(
    w: FMCW,
    x: np.ndarray,
    theta0: np.ndarray,
    t_n: int,
    spread: float,
    real: bool,
    max_nfev: int = 200,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Least-squares fit of ``theta`` = (AB..., dr...); (theta, amplitudes, residual, jac)."""
    n = x.shape[-1]

    def cols(theta: np.ndarray) -> np.ndarray:
        v = _columns(w, theta[:t_n], theta[t_n:], n)
        return np.concatenate([v.real, -v.imag], axis=-1) if real else v

    def residual(theta: np.ndarray) -> np.ndarray:
        r = _project(cols(theta), x)[1]
        return r if real else np.concatenate([r.real, r.imag])

    lo = np.zeros(2 * t_n)
    hi = np.r_[np.full(t_n, np.inf), np.full(t_n, 1.5 * spread)]
    scale = np.full(2 * t_n, w.range_resolution)
    th0 = np.clip(theta0, lo, np.nextafter(hi, 0))
    sol = scipy.optimize.least_squares(
        residual,
        th0,
        bounds=(lo, hi),
        method="trf",
        x_scale=scale,
        xtol=1e-14,
        ftol=1e-14,
        gtol=1e-14,
        max_nfev=max_nfev,
    )
    amps, resid = _project(cols(sol.x), x)
    if real:  # Re(A e) = Re(A) Re(e) - Im(A) Im(e): columns (Re e, -Im e)
        k = amps.shape[-1] // 2
        amps = amps[:k] + 1j * amps[k:]
    return sol.x, amps, resid, sol.jac


def _plausible(a: np.ndarray, a_ref: float) -> bool:
    """Two-ray sanity of one target's (direct, mixed, double) amplitudes.

    No echo may exceed ``30 a_ref`` (``a_ref`` the strongest peak of the windowed profile):
    such echoes cancel each other, fitting noise with near-coincident tones. (Real echoes
    can exceed ``a_ref`` several times where the direct and ground paths interfere
    destructively, so the bound is loose.) And the mixed echo may not be much
    weaker than the two-ray model's ``|a_mid|^2 = 4 |a_direct| |a_double|`` predicts (a
    factor 10 in power is allowed for antenna patterns and noise): that pattern is a fit
    shifted by one echo.
    """
    a = np.abs(a)
    if a.max(initial=0.0) > 30 * a_ref:
        return False
    return bool(a[1] ** 2 >= 0.1 * 4 * a[0] * a[2])


def _project(v: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares amplitudes and residuals for columns ``v`` (..., n, k)."""
    a = np.einsum("...kn,...n->...k", np.linalg.pinv(v, rcond=1e-10), x)
    return a, x - np.einsum("...nk,...k->...n", v, a)


def _grid_init(
    y: np.ndarray, w: FMCW, guess: float, spread: float, n_start: int = 4
) -> list[tuple[float, float]]:
    """Best ``(AB, ACB - AB)`` of one target on a fine grid, by FFT and closed-form Grams.

    With free complex amplitudes the projected cost of three tones at normalised frequencies
    ``nu, nu + b/2, nu + b`` is ``|y|^2 - p^H G^-1 p``: ``p`` are DTFT values of ``y`` (one
    16x zero-padded FFT) and the Gram ``G`` depends only on ``b`` (Dirichlet kernel). The
    grid spans +- 1.5 resolution cells around ``guess`` in ``AB`` and ``[0, spread]`` in
    ``ACB - AB`` with steps of 1/16 and 1/8 cell.
    """
    n = y.shape[-1]
    m = 16 * n
    yf = np.fft.fft(y, m)  # p_i = e_i^H y for e_i = exp(2j pi nu_i n), nu_i = k_i / m
    per_m = float(w.range_from_beat(w.sample_rate / m))  # metres per padded bin
    k0 = int(round(guess / per_m))
    bmax = max(2, 2 * int(np.ceil(spread / per_m / 2)))
    # the guess is the group's strongest peak: direct, mixed or (rarely) double echo, so
    # AB lies from a whole spread below it to 1.5 cells (16 bins a cell) above
    k1 = np.arange(k0 - bmax - 24, k0 + 25) % m
    b = np.arange(0, bmax + 1, 2)
    d = np.fft.fft(np.ones(n), m).conj()  # d[j] = sum_n exp(2j pi j n / m)
    # Gram of columns at offsets (0, b/2, b): G[i, k] = d[(o_k - o_i) mod m]
    off = np.stack([np.zeros_like(b), b // 2, b], axis=-1)  # (B, 3)
    gram = d[(off[:, None, :] - off[:, :, None]) % m]  # (B, 3, 3)
    ginv = np.linalg.pinv(gram, rcond=1e-10, hermitian=True)
    p = yf[(k1[:, None, None] + off[None, :, :]) % m]  # (K1, B, 3)
    gain = np.einsum("abi,bij,abj->ab", p.conj(), ginv, p).real
    # the (AB, ACB - AB) valley is long and narrow when the echoes merge: keep the best few
    # local maxima of the grid and let a continuous fit from each decide
    pad = np.pad(gain, 1, constant_values=-np.inf)
    core = pad[1:-1, 1:-1]
    peak = np.ones_like(core, bool)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di or dj:
                peak &= core >= pad[1 + di : pad.shape[0] - 1 + di, 1 + dj : pad.shape[1] - 1 + dj]
    cand = np.argwhere(peak)
    order = np.argsort(-gain[peak])[:n_start]
    return [
        _refine_one(y, w, float(k1[i] * per_m), float(b[j] * per_m), spread) for i, j in cand[order]
    ]


def _refine_one(y: np.ndarray, w: FMCW, r1: float, dr: float, spread: float) -> tuple[float, float]:
    """Continuous least-squares fit of one target's (AB, ACB - AB) from a grid point."""
    n = y.shape[-1]

    def residual(theta: np.ndarray) -> np.ndarray:
        r = _project(_columns(w, theta[:1], theta[1:], n), y)[1]
        return np.concatenate([r.real, r.imag])

    hi = np.array([np.inf, 1.5 * spread])
    x0 = np.clip([r1, dr], 0.0, np.nextafter(hi, 0))
    sol = scipy.optimize.least_squares(
        residual,
        x0,
        bounds=(np.zeros(2), hi),
        method="trf",
        x_scale=w.range_resolution,
        xtol=1e-8,  # a start for the joint fit, which polishes to 1e-14
        ftol=1e-10,
        max_nfev=30,
    )
    return float(sol.x[0]), float(sol.x[1])


def detect_targets(
    x: object,
    waveform: FMCW,
    *,
    min_range: float = 0.4,
    pfa: float = 1e-4,
    max_spread: float = 1.0,
    dynamic_range_db: float = 30.0,
) -> np.ndarray:
    """Direct-echo range guesses, one per target: clusters of peaks above the threshold.

    Peaks of the Hann-windowed, 4x zero-padded profile above :func:`adaptive_threshold` and
    within ``dynamic_range_db`` of the strongest peak (Hann sidelobes are 31 dB down) are
    grouped when closer than ``max_spread`` metres (the spread ``ACB - AB`` of one target's
    echoes); each group's strongest peak is returned (the direct echo or one of the ground
    echoes; :func:`fit_multipath` searches the direct range below it).
    """
    w = waveform
    xs = np.asarray(x)
    m = 4 * xs.shape[-1]
    spec = np.abs(range_profile(xs, window="hann", n_fft=m)) ** 2
    ranges = w.range_from_beat(np.arange(m) * w.sample_rate / m)
    if not w.complex_beat:
        spec, ranges = spec[: m // 2 + 1], ranges[: m // 2 + 1]
    spec = np.where(ranges >= min_range, spec, 0.0)
    # noise from the unpadded bins (padding correlates neighbours, the median does not care)
    cells = spec[::4][spec[::4] > 0]
    if cells.size == 0:
        return np.zeros(0)
    dyn = float(as_float("dynamic_range_db", dynamic_range_db, positive=True))
    thr = max(float(adaptive_threshold(cells, pfa=pfa)[0]), spec.max() * 10 ** (-dyn / 10))
    idx, found = find_peaks(spec, min(64, spec.size // 3), circular=False, threshold=thr)
    idx = np.sort(idx[found])
    if idx.size == 0:
        return np.zeros(0)
    pos, _ = parabolic_interpolation(spec, idx[None, :], log=True, circular=False)
    r = np.interp(pos[0], np.arange(ranges.size), ranges)
    pk = spec[idx]
    groups, powers = [[r[0]]], [[pk[0]]]
    for v, q in zip(r[1:], pk[1:], strict=True):
        if v - groups[-1][0] <= max_spread:
            groups[-1].append(v)
            powers[-1].append(q)
        else:
            groups.append([v])
            powers.append([q])
    return np.array([g[int(np.argmax(p))] for g, p in zip(groups, powers, strict=True)])


def fit_multipath(
    x: object,
    waveform: FMCW,
    *,
    sensor_height: float,
    direct_guess: object,
    max_spread: float = 1.0,
) -> HeightResult:
    """Fit each target's direct, mixed and double-bounce echoes jointly; exact heights.

    Parameters
    ----------
    x : array_like, shape (samples_per_chirp,)
        One integrated chirp of beat samples (complex, or real: then its analytic part is
        fitted after removing negative frequencies).
    waveform : FMCW
    sensor_height : float
        ``h_s``, metres.
    direct_guess : array_like, shape (T,)
        Strongest-peak ranges of the ``T`` targets (:func:`detect_targets`), metres: the
        direct range is searched from ``max_spread`` below to 1.5 cells above each.
    max_spread : float
        Largest ``ACB - AB`` searched, metres (``4 h_s h_max / (AB + ACB)``).

    Returns
    -------
    HeightResult
        ``method='exact'``; ``height_std`` from the Gauss-Newton covariance of the fit
        (noise estimated from the residual) propagated through the exact formula; status
        ``merged`` where the fitted spread is below a tenth of its own standard deviation.

    Notes
    -----
    Initialisation: for each target in turn (the others' current models subtracted) a grid
    over ``AB`` (see ``direct_guess``, 1/16 cell steps) and
    ``ACB - AB`` (0 to ``max_spread``, 1/8 cell steps) minimises the projected residual;
    the best few grid optima are refined, and the cheapest whose amplitudes pass the
    two-ray sanity check (``_plausible``) is kept; then all targets are refined together by
    trust-region least squares with ``ACB >= AB``. The check rules out fits a free model can
    prefer at low SNR (the pattern shifted by one echo, or near-cancelling huge
    amplitudes); a continuous fit
    of the constrained two-ray amplitudes ``(a, 2 a beta, a beta^2)`` was tried and slid into
    such degenerate solutions, so the amplitudes stay free. The
    residual's variance gives the noise level, so no SNR is needed.
    """
    w = waveform
    if not isinstance(w, FMCW):
        raise ValidationError(f"waveform must be an FMCW, got {type(w).__name__}")
    hs = float(as_float("sensor_height", sensor_height, positive=True))
    guess = as_float("direct_guess", direct_guess, nonnegative=True).reshape(-1)
    spread = float(as_float("max_spread", max_spread, positive=True))
    xs = np.asarray(x)
    if xs.shape != (w.samples_per_chirp,):
        raise ValidationError(
            f"x must be one chirp of {w.samples_per_chirp} samples, got shape {xs.shape}"
        )
    if not np.isfinite(xs).all():
        raise ValidationError("x must be finite")
    n = xs.shape[0]
    real = not w.complex_beat
    x_fit = xs.astype(np.float64 if real else np.complex128)
    if real:
        # grid search on the analytic signal (each real echo Re(A e) -> about the tone A e);
        # the final fit uses the exact real model
        spec = np.fft.fft(xs.astype(float))
        spec[n // 2 + 1 :] = 0.0
        spec[1 : (n + 1) // 2] *= 2.0
        xs = np.fft.ifft(spec)
    xs = xs.astype(np.complex128)
    t_n = guess.size
    if t_n == 0:
        empty = frozen(np.zeros(0))
        return HeightResult(
            empty,
            empty,
            empty,
            empty,
            empty,
            frozen(np.zeros((0, 3), complex)),
            frozen(np.zeros(0, np.int64)),
            "exact",
        )
    r1 = guess.copy()
    dr = np.zeros(t_n)
    a_ref = float(np.abs(range_profile(xs, window="hann", n_fft=4 * n)).max())
    for _sweep in range(1 if t_n == 1 else 2):
        for t in range(t_n):
            others = [k for k in range(t_n) if k != t]
            y = xs
            if others:
                y = _project(_columns(w, r1[others], dr[others], n), xs)[1]
            scored = []
            for c1, c2 in _grid_init(y, w, r1[t], spread):
                th = np.array([c1, c2])
                amp, res = _project(_columns(w, th[:1], th[1:], n), y)
                scored.append((float(np.vdot(res, res).real), not _plausible(amp, a_ref), th))
            # plausible starts first (two-ray amplitude pattern), then by cost
            best = min(scored, key=lambda c: (c[1], c[0]))
            best = (best[0], best[2])
            r1[t], dr[t] = best[1]

    start = np.r_[r1, dr]
    theta, amps, resid, jac = _fit(w, x_fit, start, t_n, spread, real)
    if not all(_plausible(amps[3 * t : 3 * t + 3], a_ref) for t in range(t_n)):
        # the joint fit slid into near-cancelling echoes: keep the grid start
        theta, amps, resid, jac = _fit(w, x_fit, start, t_n, spread, real, max_nfev=1)
    r1, dr = theta[:t_n], theta[t_n : 2 * t_n]
    n_lin = 6 * t_n  # real linear parameters
    dof = max((n if real else 2 * n) - theta.size - n_lin, 1)
    s2 = float(np.vdot(resid, resid).real) / dof
    try:
        cov = s2 * np.linalg.inv(jac.T @ jac)
    except np.linalg.LinAlgError:
        cov = np.full((theta.size, theta.size), np.nan)
    acb = r1 + dr
    h = exact_height(r1, acb, hs)
    grad = height_gradient(r1, acb, hs)  # (T, 2) wrt (AB, ACB)
    h_std = np.empty(t_n)
    status = np.full(t_n, int(HeightStatus.OK))
    for t in range(t_n):
        # (AB, ACB) = (r1, r1 + dr): d h / d(r1, dr) = (g_AB + g_ACB, g_ACB)
        g = np.array([grad[t, 0] + grad[t, 1], grad[t, 1]])
        idx = [t, t_n + t]
        c = cov[np.ix_(idx, idx)]
        h_std[t] = float(np.sqrt(max(g @ c @ g, 0.0))) if np.isfinite(c).all() else np.nan
        if np.isfinite(c[1, 1]) and dr[t] < 0.1 * np.sqrt(max(c[1, 1], 0.0)):
            status[t] = int(HeightStatus.MERGED)
    return HeightResult(
        direct=frozen(r1),
        indirect=frozen(acb),
        height=frozen(h),
        height_std=frozen(h_std),
        ground_distance=frozen(ground_distance(r1, h, hs)),
        amplitudes=frozen(amps.reshape(t_n, 3)),
        status=frozen(status.astype(np.int64)),
        method="exact",
    )


def height_finder(
    samples: object,
    waveform: FMCW,
    *,
    sensor_height: float,
    min_range: float = 0.4,
    pfa: float = 1e-4,
    max_spread: float = 1.0,
) -> HeightResult:
    """Find targets and their heights: detect, fit three-echo patterns, exact geometry.

    Parameters
    ----------
    samples : array_like, shape (..., samples_per_chirp)
        Beat samples of one channel; every leading axis (frames, chirps) is integrated.
    waveform : FMCW
    sensor_height : float
        ``h_s`` above the ground, metres (see :func:`calibrate_sensor_height`).
    min_range, pfa, max_spread
        As :func:`detect_targets` and :func:`fit_multipath`.

    Returns
    -------
    HeightResult
        One entry per detected target, nearest first.

    Examples
    --------
    >>> import numpy as np
    >>> from radarloc.multipath import height_finder
    >>> from radarloc.simulation import Scene, Sensor, Scatterers, GroundPlane, fmcw_beat
    >>> from radarloc.waveform import FMCW
    >>> w = FMCW(carrier=77e9, bandwidth=3e9, chirp_duration=64e-6,
    ...          samples_per_chirp=256, sample_rate=4e6)
    >>> scene = Scene([Sensor((0, 0, 0.56))], Scatterers.point((0, 3.0, 0.9)),
    ...               ground=GroundPlane())
    >>> data = fmcw_beat(scene, w, frames=16, snr_db=20, rng=0)
    >>> r = height_finder(data.samples[:, 0], w, sensor_height=0.56)
    >>> abs(float(r.height[0]) - 0.9) < 0.01
    True
    """
    w = waveform
    if not isinstance(w, FMCW):
        raise ValidationError(f"waveform must be an FMCW, got {type(w).__name__}")
    x = integrate_frames(samples)
    if x.shape[-1] != w.samples_per_chirp:
        raise ValidationError(
            f"samples have {x.shape[-1]} per chirp; the waveform has {w.samples_per_chirp}"
        )
    guess = detect_targets(x, w, min_range=min_range, pfa=pfa, max_spread=max_spread)
    return fit_multipath(
        x,
        w,
        sensor_height=sensor_height,
        direct_guess=guess,
        max_spread=max_spread,
    )
