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


def _project(v: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares amplitudes and residuals for columns ``v`` (..., n, k)."""
    a = np.einsum("...kn,...n->...k", np.linalg.pinv(v, rcond=1e-10), x)
    return a, x - np.einsum("...nk,...k->...n", v, a)


def _grid_init(
    y: np.ndarray, w: FMCW, guess: float, spread: float, n_start: int = 4
) -> tuple[float, float]:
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
    k1 = np.arange(k0 - 24, k0 + 25) % m  # +- 1.5 cells (16 bins a cell)
    bmax = max(2, 2 * int(np.ceil(spread / per_m / 2)))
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
    best, best_cost = (
        (float(k1[cand[order[0], 0]] * per_m), float(b[cand[order[0], 1]] * per_m)),
        np.inf,
    )
    for i, j in cand[order]:
        r1, dr = _refine_one(y, w, float(k1[i] * per_m), float(b[j] * per_m), spread)
        c = float(np.linalg.norm(_project(_columns(w, np.array([r1]), np.array([dr]), n), y)[1]))
        if c < best_cost:
            best, best_cost = (r1, dr), c
    return best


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
        xtol=1e-12,
        max_nfev=60,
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
    echoes); each group's nearest peak is the guess for its direct echo.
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
    groups = [[r[0]]]
    for v in r[1:]:
        if v - groups[-1][0] <= max_spread:
            groups[-1].append(v)
        else:
            groups.append([v])
    return np.array([g[0] for g in groups])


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
        Rough direct ranges of the ``T`` targets (:func:`detect_targets`), metres.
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
    over ``AB`` (+- one resolution cell around the guess, 1/8 cell steps) and
    ``ACB - AB`` (0 to ``max_spread``, 1/8 cell steps) minimises the projected residual;
    then all ``2 T`` ranges are refined together by trust-region least squares with
    ``ACB >= AB``. The residual's variance gives the noise level, so no SNR is needed.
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
    res_cell = w.range_resolution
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
    for _sweep in range(2):
        for t in range(t_n):
            others = [k for k in range(t_n) if k != t]
            y = _project(_columns(w, r1[others], dr[others], n), xs)[1] if others else xs
            r1[t], dr[t] = _grid_init(y, w, r1[t], spread)

    def model_columns(r1: np.ndarray, dr: np.ndarray) -> np.ndarray:
        v = _columns(w, r1, dr, n)
        return np.concatenate([v.real, -v.imag], axis=-1) if real else v

    def residual(theta: np.ndarray) -> np.ndarray:
        r = _project(model_columns(theta[:t_n], theta[t_n:]), x_fit)[1]
        return r if real else np.concatenate([r.real, r.imag])

    lo = np.r_[np.zeros(t_n), np.zeros(t_n)]
    hi = np.r_[np.full(t_n, np.inf), np.full(t_n, spread * 1.5)]
    theta0 = np.clip(np.r_[r1, dr], lo, np.nextafter(hi, 0))
    sol = scipy.optimize.least_squares(
        residual,
        theta0,
        bounds=(lo, hi),
        method="trf",
        x_scale=res_cell,
        xtol=1e-14,
        ftol=1e-14,
        gtol=1e-14,
        max_nfev=200,
    )
    r1, dr = sol.x[:t_n], sol.x[t_n:]
    amps, resid = _project(model_columns(r1, dr), x_fit)
    if real:  # Re(A e) = Re(A) Re(e) - Im(A) Im(e): columns (Re e, -Im e)
        amps = amps[: 3 * t_n] + 1j * amps[3 * t_n :]
    dof = max((n if real else 2 * n) - 2 * t_n - 6 * t_n, 1)
    s2 = float(np.vdot(resid, resid).real) / dof
    jac = sol.jac
    try:
        cov = s2 * np.linalg.inv(jac.T @ jac)
    except np.linalg.LinAlgError:
        cov = np.full((2 * t_n, 2 * t_n), np.nan)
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
        x, w, sensor_height=sensor_height, direct_guess=guess, max_spread=max_spread
    )
