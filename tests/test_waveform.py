"""Waveform parameters: conversions round-trip and match the papers' numbers."""

import numpy as np
import pytest

from radarloc import ValidationError
from radarloc.constants import C
from radarloc.waveform import FMCW, SteppedFrequency


def laribi():
    # Laribi 2017: 77 GHz, 3 GHz bandwidth; ramp and ADC chosen so the whole ramp is sampled.
    return FMCW(
        carrier=77e9,
        bandwidth=3e9,
        chirp_duration=64e-6,
        samples_per_chirp=256,
        sample_rate=4e6,
        chirps_per_frame=256,
    )


def test_fmcw_eq7_round_trip_and_resolution():
    w = laribi()
    r = np.array([0.4, 2.0, 5.0])
    np.testing.assert_allclose(w.range_from_beat(w.beat_frequency(r)), r, rtol=1e-14)
    # Laribi 2017 eq 7 verbatim: R = T_d c f_b / (2 B)
    fb = w.beat_frequency(5.0)
    np.testing.assert_allclose(w.chirp_duration * C * fb / (2 * w.bandwidth), 5.0)
    np.testing.assert_allclose(w.range_resolution, C / (2 * 3e9))
    # One FFT bin is one range resolution cell when the whole ramp is sampled.
    ax = w.range_axis()
    np.testing.assert_allclose(np.diff(ax), w.range_resolution, rtol=1e-12)
    np.testing.assert_allclose(w.max_range, 256 * w.range_resolution, rtol=1e-12)


def test_real_beat_halves_unambiguous_range():
    w = laribi()
    real = FMCW(**{**w.__dict__, "complex_beat": False})
    np.testing.assert_allclose(real.max_range, w.max_range / 2)
    assert len(real.range_axis(512)) == 257


def test_stepped_frequency_numbers():
    sf = SteppedFrequency(start=2e9, stop=18e9, points=1601)
    np.testing.assert_allclose(sf.range_resolution, C / 32e9)
    np.testing.assert_allclose(sf.max_delay, 1 / 10e6)
    np.testing.assert_allclose(sf.range_from_delay(sf.delay_from_range(3.0)), 3.0)
    assert sf.frequencies.shape == (1601,) and sf.frequencies[-1] == 18e9


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: FMCW(77e9, 0.0, 64e-6, 256, 4e6), "bandwidth=0.0 is outside the accepted"),
        (lambda: FMCW(1e308, 3e9, 64e-6, 256, 4e6), r"carrier=1e\+308 is outside the accepted"),
        (lambda: FMCW(77e9, 3e9, 64e-6, 2**25, 4e6), "samples_per_chirp=33554432 is outside"),
        (lambda: FMCW(77e9, 3e9, 10e-6, 256, 4e6), "longer than chirp_duration"),
        (lambda: FMCW(77e9, 3e9, 64e-6, 2.5, 4e6), "samples_per_chirp"),
        (lambda: FMCW(77e9, 3e9, 64e-6, 256, 4e6, chirps_per_frame=0), "chirps_per_frame"),
        (lambda: FMCW(np.nan, 3e9, 64e-6, 256, 4e6), "carrier"),
        (lambda: SteppedFrequency(18e9, 2e9, 11), "must exceed"),
        (lambda: SteppedFrequency(2e9, 18e9, 1), "points"),
        (lambda: laribi().beat_frequency(-1.0), "r must be >= 0"),
    ],
)
def test_impossible_waveforms(make, match):
    with pytest.raises(ValidationError, match=match):
        make()
