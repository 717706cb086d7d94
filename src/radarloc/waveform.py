"""Waveform parameters: FMCW chirps (Laribi 2017) and stepped-frequency (VNA) sweeps.

Both are frozen, validated descriptions; they convert between the signal domain (beat
frequency, delay) and range, and say what resolution and unambiguous range they give.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validation import as_float, as_int
from .constants import C
from .errors import ValidationError
from .limits import check_count, check_range

__all__ = ["FMCW", "SteppedFrequency"]


@dataclass(frozen=True)
class FMCW:
    """A linear FMCW chirp sequence and its sampled beat signal (Laribi 2017 Sect 2-3).

    Parameters
    ----------
    carrier : float
        Start frequency of the chirp, Hz (Laribi 2017: 77 GHz). This and the other quantities must
        lie in the ranges of :data:`radarloc.limits.RANGES`.
    bandwidth : float
        Swept bandwidth ``B``, Hz (Laribi 2017: 3 GHz).
    chirp_duration : float
        Ramp duration ``T_d``, s.
    samples_per_chirp : int
        ADC samples per chirp.
    sample_rate : float
        ADC sample rate, Hz; the samples must fit in the ramp
        (``samples_per_chirp / sample_rate <= chirp_duration``).
    chirps_per_frame : int
        Chirps in one frame (Laribi 2017 sums 256).
    complex_beat : bool
        True for an I/Q (complex) beat signal, False for a real one (half the unambiguous
        beat band).

    Raises
    ------
    ValidationError
        Non-positive or non-finite values, or samples that do not fit in the chirp.

    Examples
    --------
    >>> from radarloc.waveform import FMCW
    >>> w = FMCW(carrier=77e9, bandwidth=3e9, chirp_duration=64e-6,
    ...          samples_per_chirp=256, sample_rate=4e6)
    >>> round(w.range_resolution, 4), round(float(w.beat_frequency(5.0)) / 1e6, 4)
    (0.05, 1.5636)
    """

    carrier: float
    bandwidth: float
    chirp_duration: float
    samples_per_chirp: int
    sample_rate: float
    chirps_per_frame: int = 1
    complex_beat: bool = True

    def __post_init__(self) -> None:
        for name in ("carrier", "bandwidth", "chirp_duration", "sample_rate"):
            object.__setattr__(self, name, check_range(name, getattr(self, name)))
        as_int("samples_per_chirp", self.samples_per_chirp, 2)
        check_count("samples_per_chirp", self.samples_per_chirp)
        check_count("chirps_per_frame", self.chirps_per_frame)
        if not isinstance(self.complex_beat, bool):
            raise ValidationError(f"complex_beat={self.complex_beat!r} must be True or False")
        span = self.samples_per_chirp / self.sample_rate
        if span > self.chirp_duration * (1 + 1e-12):
            raise ValidationError(
                f"{self.samples_per_chirp} samples at sample_rate={self.sample_rate:g} Hz last "
                f"{span:g} s, longer than chirp_duration={self.chirp_duration:g} s"
            )

    @property
    def slope(self) -> float:
        """Chirp slope ``B / T_d``, Hz/s."""
        return self.bandwidth / self.chirp_duration

    @property
    def wavelength(self) -> float:
        """Wavelength at the centre of the sweep, metres."""
        return C / (self.carrier + 0.5 * self.bandwidth)

    def phase_wavelength(self, distance: object = 0.0) -> float | np.ndarray:
        """Wavelength the beat's phases turn with for an echo at one-way ``distance`` (m).

        A change of delay ``d tau`` turns the phase of sample ``t`` by
        ``2 pi (f0 + S t - S tau) d tau``: averaged over the samples, the carrier at the
        mean sample less the echo's beat. Angles across an array and Doppler across chirps
        are measured in this wavelength (the residual video phase included). A float for
        a scalar ``distance``, an array of its shape otherwise.
        """
        n = self.samples_per_chirp
        f_mean = self.carrier + self.slope * (n - 1) / (2 * self.sample_rate)
        lam = C / (f_mean - self.beat_frequency(distance))
        return float(lam) if np.ndim(lam) == 0 else lam

    @property
    def sampled_bandwidth(self) -> float:
        """Bandwidth swept while the ADC samples, Hz (what sets the resolution)."""
        return self.slope * self.samples_per_chirp / self.sample_rate

    @property
    def range_resolution(self) -> float:
        """Rayleigh range resolution ``c / (2 B_sampled)``, metres (Shishanov 2019 eq 3)."""
        return C / (2.0 * self.sampled_bandwidth)

    @property
    def max_range(self) -> float:
        """Unambiguous range: the beat band ``fs`` (complex) or ``fs / 2`` (real), metres."""
        band = self.sample_rate if self.complex_beat else 0.5 * self.sample_rate
        return float(self.range_from_beat(band))

    def beat_frequency(self, r: object) -> np.ndarray:
        """Beat frequency of a target at one-way range ``r`` (metres): ``2 r B / (c T_d)``."""
        return 2.0 * as_float("r", r, nonnegative=True) * self.slope / C

    def range_from_beat(self, fb: object) -> np.ndarray:
        """One-way range of a beat frequency, ``R = T_d c f_b / (2 B)`` (Laribi 2017 eq 7), metres.

        For a bistatic pair this is half the total path length.
        """
        return as_float("fb", fb) * C / (2.0 * self.slope)

    def range_axis(self, n_fft: int | None = None) -> np.ndarray:
        """Ranges (metres) of the bins of an ``n_fft``-point FFT of one chirp's samples.

        Non-negative beat frequencies only (the first ``n_fft // 2`` bins for a real beat,
        all bins up to ``fs`` for a complex one).
        """
        n = self.samples_per_chirp if n_fft is None else as_int("n_fft", n_fft, 2)
        f = np.arange(n) * self.sample_rate / n
        if not self.complex_beat:
            f = f[: n // 2 + 1]
        return f * C / (2.0 * self.slope)


@dataclass(frozen=True)
class SteppedFrequency:
    """A stepped-frequency (VNA) sweep of ``points`` equally spaced frequencies.

    Parameters
    ----------
    start, stop : float
        First and last frequency, Hz, ``0 <= start < stop`` (Shishanov 2019: 2-18 GHz offsets around
        300 GHz; Rabe 2009: 2 GHz bandwidth).
    points : int
        Number of frequency points, >= 2.

    Examples
    --------
    >>> from radarloc.waveform import SteppedFrequency
    >>> sf = SteppedFrequency(start=2e9, stop=18e9, points=1601)
    >>> round(sf.range_resolution * 1000, 2), round(sf.max_range, 2)
    (9.37, 14.99)
    """

    start: float
    stop: float
    points: int

    def __post_init__(self) -> None:
        s = check_range("start", self.start, "sweep_frequency")
        e = check_range("stop", self.stop, "sweep_frequency")
        if not e > s:
            raise ValidationError(f"stop={self.stop!r} Hz must exceed start={self.start!r} Hz")
        as_int("points", self.points, 2)
        check_count("points", self.points)
        object.__setattr__(self, "start", s)
        object.__setattr__(self, "stop", e)

    @property
    def bandwidth(self) -> float:
        """``stop - start``, Hz."""
        return self.stop - self.start

    @property
    def step(self) -> float:
        """Frequency step, Hz."""
        return self.bandwidth / (self.points - 1)

    @property
    def frequencies(self) -> np.ndarray:
        """The swept frequencies, Hz, shape (points,)."""
        return np.linspace(self.start, self.stop, self.points)

    @property
    def range_resolution(self) -> float:
        """``c / (2 B)`` for a one-way range (round-trip delay), metres."""
        return C / (2.0 * self.bandwidth)

    @property
    def max_delay(self) -> float:
        """Unambiguous delay span ``1 / step``, s (the alias period of the sweep)."""
        return 1.0 / self.step

    @property
    def max_range(self) -> float:
        """Unambiguous one-way range of a round trip, ``c / (2 step)``, metres."""
        return C * self.max_delay / 2.0

    def range_from_delay(self, tau: object) -> np.ndarray:
        """One-way range ``c tau / 2`` of a round-trip delay ``tau`` (s)."""
        return C * as_float("tau", tau) / 2.0

    def delay_from_range(self, r: object) -> np.ndarray:
        """Round-trip delay ``2 r / c`` (s) of a one-way range ``r`` (m)."""
        return 2.0 * as_float("r", r, nonnegative=True) / C
