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
}  # fmt: skip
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


def _noise_floor(s: np.ndarray) -> float:
    """Noise per point from the delay profile: the median cell of a Blackman-Harris IFFT.

    Most cells of a measured delay profile hold noise (echoes occupy a few); the median
    of exponential cells is ``ln 2`` times their mean, and the window scales white noise
    by ``sum w^2 / (sum w)^2``.
    """
    import scipy.signal

    w = scipy.signal.windows.blackmanharris(s.size, sym=False)
    cells = np.abs(np.fft.ifft(s * w) * s.size / w.sum()) ** 2
    var = np.median(cells) / np.log(2.0) * w.sum() ** 2 / (w**2).sum()
    return float(np.sqrt(var))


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
        fitted as given, its echoes flagged.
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
    noise = _noise_floor(x)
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
    idx = np.argsort(-np.abs(amp), kind="stable")
    tau, amp = tau[idx], amp[idx]
    mag = np.abs(amp)
    rel = 20 * np.log10(np.maximum(mag, 1e-300) / max(mag.max(initial=0.0), 1e-300))
    flags = np.full(tau.size, "echo", dtype="<U15")
    window = 1.0 / sw.step
    # an echo of amplitude a over N points stands |a|^2 N / sigma^2 above the noise: below
    # ln(N / pfa) it is as likely noise (pfa 1e-6 across the delay cells)
    det = np.sqrt(noise**2 / x.size * np.log(x.size / 1e-6))
    flags[mag < det] = "below-noise"
    if threshold_db is not None:
        flags[(flags == "echo") & (rel < -float(threshold_db))] = "below-threshold"
    if passive:
        flags[mag > 1 + PASSIVE_TOLERANCE] = "unphysical"
    flags[tau > 0.9 * window] = "window-edge"
    return EchoList(
        delays=frozen(tau),
        amplitudes=frozen(amp),
        relative_db=frozen(rel),
        flags=frozen(flags),
        noise_floor=noise,
        order=k,
        cutoff=None if cutoff is None else float(cutoff),
    )


def one_way(delay: np.ndarray, reflection: bool) -> np.ndarray:
    """One-way distance of echoes: half the path of a reflection, the path of a transmission."""
    return C * np.asarray(delay) / (2.0 if reflection else 1.0)


# results show their arrays by shape (a frame's arrays would fill the screen)
EchoList.__repr__ = short_repr  # type: ignore[method-assign]
