"""Azimuth from a MIMO radar's virtual row: objects get their cross-range x.

The beat samples are written here from the geometry alone (each channel's four paths over
flat ground, the antennas' images below it; the dechirped tone of each delay), independent
of radarloc.simulation; only the board's antenna table comes from radarloc.
"""

import numpy as np
import pytest

from radarloc.array import board
from radarloc.array.angle import azimuth
from radarloc.data import FMCWData
from radarloc.pipeline import Pipeline
from radarloc.waveform import FMCW

C = 299792458.0
F0, B, T, N, FS, LOOPS = 77e9, 3e9, 64e-6, 256, 4e6, 16
HS = 0.56


def _capture(objects, rng, snr_db=25.0, rho=-0.7, tx_used=(0, 2)):
    """FMCWData of an AWR1843BOOST (by default TX1, TX3: the azimuth row) at HS over ground."""
    w = FMCW(carrier=F0, bandwidth=B, chirp_duration=T, samples_per_chirp=N, sample_rate=FS,
             chirps_per_frame=LOOPS)
    lam = C / (F0 + B * (N / FS) / T / 2)
    tx, rx = board("AWR1843BOOST").positions(lam, tx=tx_used, origin=(0.0, 0.0, HS))
    slope, t = B / T, np.arange(N) / FS
    chans = []
    for a in tx:
        for b in rx:
            x = np.zeros(N, complex)
            for p, amp, phase in objects:
                p = np.asarray(p, float)
                img = lambda q: q * np.array([1, 1, -1])  # noqa: E731 (the ground's mirror)
                for src, gs in ((a, 1.0), (img(a), rho)):
                    for dst, gd in ((b, 1.0), (img(b), rho)):
                        tau = (np.linalg.norm(p - src) + np.linalg.norm(p - dst)) / C
                        x += amp * gs * gd * phase * np.exp(
                            2j * np.pi * (F0 * tau + slope * tau * t - 0.5 * slope * tau**2))
            chans.append(x)
    x = np.array(chans)[None, :, None, :].repeat(LOOPS, axis=2)
    sigma = max(abs(o[1]) for o in objects) * 10 ** (-snr_db / 20)
    x = x + sigma / np.sqrt(2) * (rng.standard_normal(x.shape) + 1j * rng.standard_normal(x.shape))
    nt = len(tx_used)
    pairs = [(i, nt + j) for i in range(nt) for j in range(4)]
    return FMCWData(x, w, pairs, np.vstack([tx, rx]))


def test_azimuth_gives_x_within_its_sigma():
    g = np.random.default_rng(3)
    errs, sig = [], []
    for _ in range(20):
        x0 = g.uniform(-2.5, 2.5)
        d = _capture([((x0, 6.0, 2.3), 1.0, np.exp(2j * np.pi * g.uniform()))], g)
        objs = Pipeline(sensor_height=HS).run(d)
        assert len(objs) == 1
        errs.append(objs.positions[0, 0] - x0)
        sig.append(np.sqrt(objs.covariance[0, 0, 0]))
        assert objs.positions[0, 1] == pytest.approx(6.0, abs=0.05)
        assert objs.positions[0, 2] == pytest.approx(2.3, abs=0.05)
    z = np.asarray(errs) / np.asarray(sig)
    # the sigma is the Cramer-Rao bound of the direction; the multipath echoes of the same
    # azimuth share the cell, so the spread of z stays near 1 (20 trials: up to ~1.5)
    assert np.abs(z).max() < 5 and np.sqrt(np.mean(z**2)) < 2.0
    assert np.abs(errs).max() < 0.1


def test_two_objects_at_different_ranges_each_get_their_x():
    g = np.random.default_rng(4)
    d = _capture([((-1.5, 4.0, 0.4), 1.0, 1.0), ((2.0, 8.0, 2.4), 1.0, 1j)], g)
    objs = Pipeline(sensor_height=HS).run(d)
    order = np.argsort(objs.positions[:, 1])
    np.testing.assert_allclose(objs.positions[order, 0], [-1.5, 2.0], atol=0.1)


def test_one_channel_has_no_x():
    g = np.random.default_rng(5)
    d = _capture([((1.0, 6.0, 2.3), 1.0, 1.0)], g)
    one = FMCWData(d.samples[:, :1], d.waveform, d.pairs[:1], d.positions)
    objs = Pipeline(sensor_height=HS).run(one)
    assert np.isnan(objs.positions[:, 0]).all()


def test_grating_lobes_are_refused():
    # elements 2 wavelengths apart: the beam pattern repeats, the direction is not unique
    lam = 0.004
    xs = np.arange(4) * 2 * lam
    u0 = 0.3
    amps = np.exp(-2j * np.pi / lam * xs * u0)[None]
    r = azimuth(amps, xs, lam, 1e-6)
    assert r.ambiguous[0]
    dense = np.arange(8) * lam / 2
    r = azimuth(np.exp(-2j * np.pi / lam * dense * u0)[None], dense, lam, 1e-6)
    assert not r.ambiguous[0] and r.u[0] == pytest.approx(u0, abs=1e-3)


def test_heights_come_from_a_level_channel():
    # TX2 sits half a wavelength above the receivers: its channels' mixed paths do not add
    # as the multipath model has them. With TX2's chirp first in the capture, the pipeline
    # still takes its heights from a level channel (TX1), and x from the azimuth row.
    g = np.random.default_rng(6)
    d = _capture([((1.2, 6.0, 2.3), 1.0, 1.0)], g, tx_used=(1, 0, 2))
    objs = Pipeline(sensor_height=HS).run(d)
    assert len(objs) == 1
    assert objs.positions[0, 2] == pytest.approx(2.3, abs=0.05)
    assert objs.positions[0, 0] == pytest.approx(1.2, abs=0.05)
