"""The multipath height finder of Laribi 2017 (Fig 5, Sect 3.2), one step per function.

``paper_height_finder`` chains them: integrate frames, Hann window, FFT power spectrum on
the range axis, remove ranges below 0.4 m, select each target's sub-band by an adaptive
threshold, band-pass, inverse FFT, RELAX, take the highest peak as the direct echo and the
highest later peak as the indirect one, height by eq 6.
"""

from __future__ import annotations

import numpy as np
import scipy.signal

from .._signal import as_samples
from .._validation import as_float, frozen
from ..errors import ValidationError
from ..results import HeightResult, HeightStatus
from ..spectral import adaptive_threshold, range_profile, relax
from ..waveform import FMCW
from .two_ray import ECHO_SCALE, Echo, as_height, ground_distance, paper_height

__all__ = [
    "integrate_frames",
    "range_spectrum",
    "suppress_near_range",
    "select_subbands",
    "subband_signal",
    "pick_direct_and_indirect",
    "paper_height_finder",
]


def _check_waveform(waveform: object) -> FMCW:
    if not isinstance(waveform, FMCW):
        raise ValidationError(f"waveform must be an FMCW, got {type(waveform).__name__}")
    return waveform


def integrate_frames(samples: object) -> np.ndarray:
    """Average all leading axes (frames, chirps) of beat samples: shape (..., N) -> (N,).

    Laribi 2017 sums 256 frames "to improve the Signal to Noise Ratio"; the mean differs only by a
    scale and gains the same ``10 log10(frames)`` dB.
    """
    x = as_samples(samples, name="samples")
    flat = x.reshape(-1, x.shape[-1])
    return flat.sum(axis=0) / flat.shape[0]  # np.mean's arithmetic without its Python layer


def range_spectrum(
    x: object, waveform: FMCW, *, window: object = "hann", n_fft: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Ranges (m) and the complex windowed spectrum of one integrated chirp (Laribi 2017 Fig 5).

    Returns ``(ranges, spectrum)``, both of shape (n_fft,) for a complex beat (bins above
    the unambiguous range wrap to negative beat frequencies and are kept) or
    (n_fft // 2 + 1,) for a real beat.
    """
    w = _check_waveform(waveform)
    xs = as_samples(x)
    if xs.shape[-1] != w.samples_per_chirp:
        raise ValidationError(
            f"x has {xs.shape[-1]} samples; the waveform has {w.samples_per_chirp} per chirp"
        )
    spec = range_profile(xs, window=window, n_fft=n_fft)
    m = spec.shape[-1]
    ranges = w.range_from_beat(np.arange(m) * w.sample_rate / m)
    if not w.complex_beat:
        spec, ranges = spec[..., : m // 2 + 1], ranges[: m // 2 + 1]
    return ranges, spec


def suppress_near_range(spectrum: object, ranges: object, *, min_range: float = 0.4) -> np.ndarray:
    """Zero the bins nearer than ``min_range`` (Laribi 2017: self-mixing, 1/f noise below 0.4 m)."""
    s = np.array(spectrum, dtype=np.complex128, copy=True)
    r = as_float("ranges", ranges)
    mr = float(as_float("min_range", min_range, nonnegative=True))
    s[..., r < mr] = 0.0
    return s


def select_subbands(power: object, *, threshold: object, margin: int = 3) -> list[tuple[int, int]]:
    """Contiguous runs of bins above ``threshold``, widened by ``margin`` bins each side.

    Overlapping widened runs are merged. Returns ``[(start, stop), ...]`` (stop exclusive).
    """
    p = as_float("power", power, nonnegative=True)
    if p.ndim != 1:
        raise ValidationError(f"power must be one spectrum (1-D), got shape {p.shape}")
    above = p > as_float("threshold", threshold)
    edges = np.diff(np.r_[0, above.astype(np.int8), 0])
    starts, stops = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
    bands: list[tuple[int, int]] = []
    for a, b in zip(starts, stops, strict=True):
        lo, hi = max(int(a) - margin, 0), min(int(b) + margin, p.size)
        if bands and lo <= bands[-1][1]:
            bands[-1] = (bands[-1][0], max(bands[-1][1], hi))
        else:
            bands.append((lo, hi))
    return bands


def subband_signal(spectrum: object, band: tuple[int, int], *, n_full: int) -> np.ndarray:
    """Band-pass ``spectrum`` to ``band`` and return it to the time domain (inverse FFT).

    ``spectrum`` is an unnormalised FFT (``numpy.fft.fft`` of the samples), so a tone keeps
    its amplitude. ``n_full`` is the length of the full (two-sided) FFT the spectrum came
    from; a one-sided
    spectrum of a real beat is zero-extended, so the result is the complex (analytic) signal
    of the sub-band.
    """
    s = np.asarray(spectrum, dtype=np.complex128)
    full = np.zeros(n_full, np.complex128)
    lo, hi = band
    full[lo:hi] = s[lo:hi]
    return np.fft.ifft(full)


def pick_direct_and_indirect(
    ranges: object, amplitudes: object, *, min_amplitude: float = 0.0
) -> tuple[float, float]:
    """Apply Laribi 2017's rule: the highest peak is direct, the highest later one indirect.

    Peaks with ``|amplitude| <= min_amplitude`` are not detections. Returns
    ``(direct, indirect)``; ``indirect`` is NaN if no detected peak lies at a longer range.
    """
    r = as_float("ranges", ranges, allow_nan=True).reshape(-1)
    a = np.abs(np.asarray(amplitudes)).reshape(-1)
    ok = np.isfinite(r) & np.isfinite(a) & (a > float(min_amplitude))
    if not ok.any():
        return np.nan, np.nan
    r, a = r[ok], a[ok]
    i = int(np.argmax(a))
    later = r > r[i]
    if not later.any():
        return float(r[i]), np.nan
    j = int(np.argmax(np.where(later, a, -np.inf)))
    return float(r[i]), float(r[j])


def paper_height_finder(
    samples: object,
    waveform: FMCW,
    *,
    sensor_height: float,
    echo: Echo = "mixed",
    order: int = 3,
    min_range: float = 0.4,
    pfa: float = 1e-4,
    margin: int = 8,
    windowed_relax: bool = False,
) -> HeightResult:
    """Target heights by the multipath height finder of Laribi 2017 (Fig 5, Sect 3.2, eq 6).

    Parameters
    ----------
    samples : array_like, shape (..., samples_per_chirp)
        Beat samples of one channel; every leading axis (frames, chirps) is integrated.
    waveform : FMCW
    sensor_height : float
        ``h_s`` above the ground, metres.
    echo : {'mixed', 'double'}
        Which echo the second peak is taken to be. Laribi 2017 does not say; with a strong ground
        reflection the mixed echoes (``2 rho``, at ``(AB + ACB)/2``) dominate the indirect
        return, so the offset is doubled to get ``dr = ACB - AB`` by default.
    order : int
        Most RELAX components per sub-band (the paper does not give it; 3 = the distinct
        echoes). Components are added while each new one is above the detection threshold.
    min_range : float
        Ranges below this are removed (Laribi 2017: 0.4 m).
    pfa : float
        False-alarm probability of the adaptive threshold that selects the sub-bands.
    margin : int
        Bins added on each side of a sub-band.
    windowed_relax : bool
        Band-pass the Hann-windowed spectrum before RELAX, as Laribi 2017's text reads. A window
        turns each echo into a non-sinusoid (three tones ``1/N`` apart) that RELAX's model
        cannot fit, so by default the window only selects the sub-band and the band-pass is
        applied to the spectrum of the unwindowed samples.

    Returns
    -------
    HeightResult
        One target per sub-band, ``method='paper'``; ``height_std`` is NaN (the paper gives
        none); a target with no later peak has status ``no_indirect`` and NaN height.
    """
    w = _check_waveform(waveform)
    hs = float(as_height("sensor_height", sensor_height))
    scale = ECHO_SCALE.get(echo)
    if scale is None:
        raise ValidationError(f"echo={echo!r} must be 'mixed' or 'double'")
    x = integrate_frames(samples)
    n = x.shape[-1]
    ranges, spec = range_spectrum(x, w, window="hann")
    spec = suppress_near_range(spec, ranges, min_range=min_range)
    power = np.abs(spec) ** 2
    thr = adaptive_threshold(power[power > 0] if (power > 0).any() else power, pfa=pfa)
    bands = select_subbands(power, threshold=float(thr[0]), margin=margin)
    out: dict[str, list] = {k: [] for k in ("ab", "acb", "h", "d", "st")}
    # back to the time domain from the unnormalised FFT (range_spectrum divides by sum(w))
    win = np.fft.fft(x * scipy.signal.get_window("hann", n, fftbins=True))
    raw = np.fft.fft(x)
    for band in bands:
        y = subband_signal(win if windowed_relax else raw, band, n_full=n)
        # RELAX grows the model while each new component is itself a detection (above the
        # sub-band threshold; range_profile keeps a tone's amplitude, so |a|^2 compares
        # with the PSD threshold): noise is not fitted as an indirect echo
        amp_thr = float(np.sqrt(thr[0]))
        # the detected run (without the margins): RELAX components outside it fit the band
        # edges, where the band-pass cut the echoes' leakage, not echoes
        inner = (
            ranges[min(band[0] + margin, band[1] - 1)],
            ranges[max(band[1] - 1 - margin, band[0])],
        )

        def echoes(res: object, inner: tuple = inner) -> tuple[np.ndarray, np.ndarray]:
            r = np.where(res.valid, w.range_from_beat(np.nan_to_num(res.frequencies)), np.nan)
            a = np.abs(res.amplitudes)
            keep = (r >= inner[0] - 0.5 * w.range_resolution) & (
                r <= inner[1] + 0.5 * w.range_resolution
            )
            return np.where(keep, r, np.nan), np.where(keep, a, 0.0)

        r, a = echoes(relax(y, 1, fs=w.sample_rate))
        for k in range(2, min(order, n // 2) + 1):
            rk, ak = echoes(relax(y, k, fs=w.sample_rate))
            if not np.min(ak) > amp_thr:
                break
            r, a = rk, ak
        ab, peak = pick_direct_and_indirect(r, a, min_amplitude=amp_thr)
        acb = ab + scale * (peak - ab)
        h = float(paper_height(ab, acb, hs)) if np.isfinite(acb) else np.nan
        out["ab"].append(ab)
        out["acb"].append(acb)
        out["h"].append(h)
        out["d"].append(float(ground_distance(ab, h, hs)) if np.isfinite(h) else np.nan)
        out["st"].append(int(HeightStatus.OK if np.isfinite(h) else HeightStatus.NO_INDIRECT))
    t = len(bands)
    return HeightResult(
        direct=frozen(np.array(out["ab"], float)),
        indirect=frozen(np.array(out["acb"], float)),
        height=frozen(np.array(out["h"], float)),
        height_std=frozen(np.full(t, np.nan)),
        ground_distance=frozen(np.array(out["d"], float)),
        amplitudes=frozen(np.full((t, 3), np.nan + 0j)),
        status=frozen(np.array(out["st"], np.int64)),
        method="paper",
    )
