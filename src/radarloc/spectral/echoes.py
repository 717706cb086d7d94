"""Echoes of a measured sweep that physics and the noise allow: time of flight on real data.

:func:`sweep_delays` fits a model; a measurement needs more than a fit. A vector network
analyser's file is nearly noise-free, so an information criterion fits model mismatch (a
waveguide's dispersion, a connector's frequency dependence) with extra echoes, some of
impossible size. :func:`sweep_echoes` keeps the echoes a passive device and the data's
noise allow, and says why it drops or doubts the others.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import frozen
from ..constants import C
from ..errors import ValidationError
from ..results import short_repr
from ..waveform import SteppedFrequency
from ._common import as_samples
from .peaks import parabolic_interpolation
from .ranging import sweep_delays

__all__ = ["EchoList", "sweep_echoes", "ECHO_FLAGS"]

#: What a flag says of an echo.
ECHO_FLAGS = {
    "echo": "an echo",
    "below-noise": "weaker than the data's noise floor allows to detect (pfa 1e-6)",
    "below-threshold": "weaker than threshold_db below the strongest echo",
    "unphysical": "larger than a passive device returns (|a| > 1): a fit of model mismatch",
    "window-edge": "in the last tenth of the unambiguous delay window: a mirror image "
                   "(a negative delay or one beyond the window), not an echo",
    "dispersion": "part of a stronger echo a few resolution cells wide, which one "
                  "dispersive, lossy echo explains (the line's dispersion, not a "
                  "discontinuity)",
    "time-domain": "a peak of the windowed impulse response, where the echo model fits no "
                   "physical echo (a lossy or dispersive line): its delay to a tenth of a "
                   "resolution cell",
}
#: The model is fitted on at most about this many points: a sweep of more is decimated
#: (every k-th point) after the time-domain look shows where its echoes end, so that the
#: cost of the fit does not grow with the sweep (the delay window stays twice the echoes').
FIT_POINTS = 256
#: Resolution cells beyond the last echo that the decimated window keeps.
GATE_CELLS = 20
#: False-alarm probability of a delay cell of the time-domain look.
LOOK_PFA = 1e-6
#: Tolerance on the passivity bound |a| <= 1 (calibration error of a measurement).
PASSIVE_TOLERANCE = 0.02
#: Echoes closer than this many resolution cells (1 / bandwidth) are one echo's shape to an
#: order criterion (model mismatch fitted as a cluster), not several echoes.
CROWDED = 0.25


@dataclass(frozen=True, eq=False)
class EchoList:
    """Echoes of one S-parameter, strongest first.

    Attributes
    ----------
    delays : ndarray, shape (K,)
        Seconds (a reflection: round trip; a transmission: one way); with a waveguide
        cut-off, the free-space equivalent (``2 l / c`` for a short at distance ``l``).
    amplitudes : ndarray of complex, shape (K,)
    relative_db : ndarray, shape (K,)
        ``20 log10 |a / a_max|``.
    flags : ndarray of str, shape (K,)
        One of :data:`ECHO_FLAGS` each.
    noise_floor : float
        Standard deviation of the noise per frequency point, estimated from the data.
    order : int
        Echoes fitted (after any reduction for passivity).
    cutoff : float or None
        Waveguide cut-off frequency used, Hz.
    """

    delays: np.ndarray
    amplitudes: np.ndarray
    relative_db: np.ndarray
    flags: np.ndarray
    noise_floor: float
    order: int
    cutoff: float | None

    @property
    def real(self) -> np.ndarray:
        """Mask of the echoes flagged ``'echo'``."""
        return self.flags == "echo"


def _dispersion_free(s: np.ndarray, sweep: SteppedFrequency, cutoff: float):
    """``S`` on a uniform grid of ``sqrt(f^2 - fc^2)``, where a waveguide's phase is linear."""
    from scipy.interpolate import CubicSpline

    f = sweep.frequencies
    if not cutoff > 0 or not np.isfinite(cutoff) or f[0] <= cutoff * (1 + 1e-9):
        raise ValidationError(
            f"cutoff={cutoff!r} Hz must be positive and below the sweep's start "
            f"{f[0]:g} Hz (a waveguide carries nothing below its cut-off)"
        )
    g = np.sqrt(f**2 - cutoff**2)
    grid = np.linspace(g[0], g[-1], f.size)
    # the phase is smooth in g (a few cycles over the band): cubic interpolation errs by
    # (2 pi tau dg)^4 / 384 relative, far below a VNA's noise
    out = CubicSpline(g, s.real)(grid) + 1j * CubicSpline(g, s.imag)(grid)
    return out, SteppedFrequency(grid[0], grid[-1], f.size)


def _look(s: np.ndarray) -> tuple[float, np.ndarray]:
    """The time-domain look: noise per point and the delay profile's cells above it.

    The profile is a Blackman-Harris windowed IFFT (what a VNA's time-domain option shows):
    most cells hold noise (echoes occupy a few), the median of exponential cells is ``ln 2``
    times their mean, and the window scales white noise by ``sum w^2 / (sum w)^2``. Returns
    the noise's standard deviation per frequency point and a mask of the profile's cells
    (delay ``k / (N step)``) above what noise reaches with :data:`LOOK_PFA` a cell.
    """
    import scipy.signal

    w = scipy.signal.windows.blackmanharris(s.size, sym=False)
    cells = np.abs(np.fft.ifft(s * w) * s.size / w.sum()) ** 2
    mean = np.median(cells) / np.log(2.0)
    var = mean * w.sum() ** 2 / (w**2).sum()
    return float(np.sqrt(var)), cells > mean * np.log(s.size / LOOK_PFA)


def _decimation(above: np.ndarray, n: int, cells_per_window: float) -> int:
    """Every how many points the model may take: the window kept twice the echoes' span.

    ``above``: the look's cells above the noise (N of them over the delay window);
    ``cells_per_window``: resolution cells (``1 / bandwidth``) in the window (about N).
    """
    hits = np.flatnonzero(above[: int(0.9 * above.size)])
    if n <= FIT_POINTS or not hits.size:
        return 1
    last = (hits[-1] + 1) / above.size  # fraction of the window the echoes reach
    span = 2 * last + 2 * GATE_CELLS / cells_per_window  # with the negative-delay side
    return max(1, min(int(0.45 / span), n // FIT_POINTS))


def sweep_echoes(
    s: object,
    sweep: SteppedFrequency,
    *,
    method: str = "prony",
    order: object = "mdl",
    cutoff: float | None = None,
    threshold_db: float | None = None,
    passive: bool = True,
) -> EchoList:
    """Echo delays of one measured S-parameter, each with what the data say of it.

    Parameters
    ----------
    s : array_like of complex, shape (points,)
        One S-parameter over the sweep.
    sweep : SteppedFrequency
    method, order
        As :func:`sweep_delays`. With an order criterion the order is lowered while two
        echoes lie within a quarter of a resolution cell (``1 / bandwidth``) of each other
        (the shape of one echo the model does not match, fitted as a cluster) or, with
        ``passive``, an echo is larger than a passive device can return. A fixed order is
        fitted as given, its echoes flagged (no dispersive refit either).
    cutoff : float, optional
        Cut-off frequency (Hz) of the waveguide the measurement was made in: the sweep is
        resampled on ``sqrt(f^2 - fc^2)``, where a waveguide's phase ``2 beta l`` is
        linear, so a short is one echo instead of a chirp that a sum of echoes imitates.
    threshold_db : float, optional
        Flag echoes more than this many dB below the strongest (e.g. 40).
    passive : bool
        The device is passive: ``|a| <= 1`` (to 2 %) for every echo.

    Returns
    -------
    EchoList

    Notes
    -----
    The time-domain look (a Blackman-Harris delay profile) comes first: the noise per
    point, the cells above it, and where the echoes end. A sweep whose echoes end early in
    the window ``1 / df`` is fitted on every k-th point (about :data:`FIT_POINTS`), the
    window kept at least four times the echoes' span, so the cost does not grow with the
    points. With an order criterion, a strong echo and weaker ones within
    :data:`SHOULDER_CELLS` resolution cells are refitted as one lossy, dispersive echo
    (:func:`radarloc.spectral.dispersive.fit_dispersive`) where that fits as well (or within
    three times the noise): the echo then has the group delay at the band's centre and the
    others are flagged ``'dispersion'``. Where no echo of the model is left as ``'echo'``
    but the look sees one, the look's peaks are added, flagged ``'time-domain'``.

    Raises
    ------
    ValidationError
        Not one complex S-parameter of the sweep's length, or a cut-off at or above the
        sweep's start.
    """
    if not isinstance(sweep, SteppedFrequency):
        raise ValidationError(f"sweep must be a SteppedFrequency, got {type(sweep).__name__}")
    x = as_samples(s, name="s")
    if x.ndim != 1 or x.dtype.kind != "c" or x.size != sweep.points:
        raise ValidationError(
            f"s must be one complex S-parameter of {sweep.points} points, got {x.dtype} "
            f"{x.shape}"
        )
    if not isinstance(passive, bool):
        raise ValidationError(f"passive={passive!r} must be True or False")
    if threshold_db is not None and not (0 < float(threshold_db) <= 400):
        raise ValidationError(f"threshold_db={threshold_db!r} must lie in (0, 400] dB")
    sw = sweep
    if cutoff is not None:
        x, sw = _dispersion_free(x, sweep, float(cutoff))
    noise, above = _look(x)
    full = x
    # the model on every k-th point only, where the time-domain look shows the echoes end
    # early in the delay window: a VNA's thousands of points are mostly delays with nothing
    dec = _decimation(above, x.size, sw.bandwidth / sw.step)
    if dec > 1:
        m = (x.size - 1) // dec + 1
        x = x[::dec]
        sw = SteppedFrequency(sw.start, sw.start + (m - 1) * dec * sw.step, m)
    r = sweep_delays(x, sw, method=method, order=order)
    k = int(r.valid.sum())
    cell = 1.0 / sw.bandwidth  # the Rayleigh resolution in delay

    def doubtful(res) -> bool:
        """Echoes an order criterion should not have fitted: impossible, or crowded."""
        t, a = res.delays[res.valid], np.abs(res.amplitudes[res.valid])
        crowded = t.size > 1 and np.diff(np.sort(t)).min() < CROWDED * cell
        return bool(crowded or (passive and a.max(initial=0.0) > 1 + PASSIVE_TOLERANCE))

    if isinstance(order, str):
        while k > 1 and doubtful(r):
            k -= 1
            r = sweep_delays(x, sw, method=method, order=k)
    ok = r.valid
    tau, amp = r.delays[ok], r.amplitudes[ok]
    damp = np.asarray(r.spectral.damping, float).reshape(-1)[ok.reshape(-1)]
    idx = np.argsort(-np.abs(amp), kind="stable")
    tau, amp, damp = tau[idx], amp[idx], damp[idx]
    flags = np.full(tau.size, "echo", dtype="<U15")
    if isinstance(order, str):  # (a fixed order is fitted as asked)
        tau, amp, shoulder, misfit = _dispersive_clusters(x, sw, tau, amp, damp, noise)
    else:
        shoulder, misfit = np.zeros(tau.size, bool), 0.0
    mag = np.abs(amp)
    rel = 20 * np.log10(np.maximum(mag, 1e-300) / max(mag.max(initial=0.0), 1e-300))
    window = 1.0 / sw.step
    # an echo of amplitude a over N points stands |a|^2 N / sigma^2 above the noise: below
    # ln(N / pfa) it is as likely noise (pfa 1e-6 across the delay cells)
    # (the model's own misfit, where larger than the noise, hides echoes as noise does: a
    # dispersive line's is a few times the noise of a VNA)
    det = np.sqrt(max(noise, misfit) ** 2 / x.size * np.log(x.size / 1e-6))
    flags[mag < det] = "below-noise"
    if threshold_db is not None:
        flags[(flags == "echo") & (rel < -float(threshold_db))] = "below-threshold"
    if passive:
        flags[mag > 1 + PASSIVE_TOLERANCE] = "unphysical"
    flags[tau > 0.9 * window] = "window-edge"
    flags[shoulder] = "dispersion"
    if not (flags == "echo").any() and above.any():
        # the model fits no physical echo where the look sees one: a lossy or dispersive
        # line's reflection is there all the same, and is reported from the look itself
        t2, a2 = _profile_peaks(full, sweep if cutoff is None else sw, above)
        tau, amp = np.concatenate([tau, t2]), np.concatenate([amp, a2])
        top = max(np.abs(amp).max(initial=0.0), 1e-300)
        rel = 20 * np.log10(np.maximum(np.abs(amp), 1e-300) / top)
        flags = np.concatenate([flags, np.full(t2.size, "time-domain", dtype=flags.dtype)])
    return EchoList(
        delays=frozen(tau),
        amplitudes=frozen(amp),
        relative_db=frozen(rel),
        flags=frozen(flags),
        noise_floor=noise,
        order=k,
        cutoff=None if cutoff is None else float(cutoff),
    )


#: Weaker echoes within this many resolution cells of a stronger one may be its dispersion
#: (tested: :func:`_dispersive_clusters`; a dispersive line's cluster spreads with its
#: length, a separate echo is refused by the misfit).
SHOULDER_CELLS = 3.0


def _dispersive_clusters(x, sweep, tau, amp, damp, noise):
    """Strong echoes with weaker parts that one dispersive echo explains, as one echo.

    ``tau``, ``amp``, ``damp`` (Np/Hz) are the exponential model's echoes, strongest first.
    For each echo with weaker ones within :data:`SHOULDER_CELLS` resolution cells, the
    data less every other echo is fitted with one
    dispersive echo (:func:`radarloc.spectral.dispersive.fit_dispersive`); where its misfit
    is no worse than the cluster's (or within three times the noise), the echo takes the
    dispersive fit's delay (the group delay at the band's centre) and amplitude, and the
    shoulders are flagged. Returns ``(tau, amp, shoulder, misfit)``, ``misfit`` the
    root-mean-square misfit per point of the echoes as they stand.
    """
    from .dispersive import fit_dispersive

    f = sweep.frequencies
    terms = amp[:, None] * np.exp(-2j * np.pi * np.outer(tau, f) - np.outer(damp, f - f[0]))
    full = np.sqrt(np.mean(np.abs(x - terms.sum(axis=0)) ** 2))
    tau, amp = tau.copy(), amp.copy()
    shoulder = np.zeros(tau.size, bool)
    cell = 1.0 / sweep.bandwidth
    for i in range(tau.size):
        if shoulder[i]:
            continue
        near = (np.abs(tau - tau[i]) < SHOULDER_CELLS * cell) & (np.abs(amp) <= abs(amp[i]))
        near &= ~shoulder
        near[i] = False
        if not near.any():
            continue
        rest = np.ones(tau.size, bool)
        rest[i] = False
        rest &= ~near
        d = fit_dispersive(x - terms[rest].sum(axis=0), f, float(tau[i]))
        if d.residual <= max(1.05 * full, 3 * noise) and abs(d.delay - tau[i]) < cell:
            tau[i], shoulder = d.delay, shoulder | near
            # the magnitude where it is largest in the band (the model's phase is already
            # referred to 0 Hz: its linear term is 2 pi f tau)
            top = abs(d.amplitude) * np.exp(abs(d.loss) * sweep.bandwidth / 2)
            amp[i] = top * np.exp(1j * np.angle(d.amplitude))
            full = max(full, d.residual)  # the misfit of the model as it now stands
    return tau, amp, shoulder, float(full)


#: Zero-padding of the time-domain look's peaks (their delays between its cells).
PAD = 8
#: Peaks of the look reported where the model fits none.
MAX_PEAKS = 3


def _profile_peaks(s: np.ndarray, sweep: SteppedFrequency, above: np.ndarray):
    """Delays and amplitudes of the look's strongest peaks (``above``: its cells over noise).

    The Blackman-Harris windowed IFFT, zero-padded :data:`PAD` times; each peak's delay by
    a parabola through its log magnitude and two neighbours (``parabolic_interpolation``),
    its amplitude the window-normalised peak (an echo's magnitude over the band); the phase
    referred to 0 Hz as the model's.
    """
    import scipy.signal

    n = s.size
    w = scipy.signal.windows.blackmanharris(n, sym=False)
    prof = np.fft.ifft(s * w, PAD * n) * PAD * n / w.sum()
    p = np.abs(prof) ** 2
    cand = np.flatnonzero(np.repeat(above, PAD)[: p.size])
    cand = cand[(cand > 0) & (cand < int(0.9 * p.size))]
    peaks = cand[(p[cand] >= p[cand - 1]) & (p[cand] > p[(cand + 1) % p.size])]
    peaks = peaks[np.argsort(-p[peaks])][:MAX_PEAKS]
    pos, _ = parabolic_interpolation(np.abs(prof), peaks, log=True)
    tau = pos / (PAD * n * sweep.step)
    amp = prof[peaks] * np.exp(2j * np.pi * sweep.start * tau)
    return tau, amp


def one_way(delay: np.ndarray, reflection: bool) -> np.ndarray:
    """One-way distance of echoes: half the path of a reflection, the path of a transmission."""
    return C * np.asarray(delay) / (2.0 if reflection else 1.0)


# results show their arrays by shape (a frame's arrays would fill the screen)
EchoList.__repr__ = short_repr  # type: ignore[method-assign]
