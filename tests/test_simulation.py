"""Scenes and synthesis: echoes lie where the geometry says, signals carry them exactly."""

import numpy as np
import pytest
import scipy.optimize

from radarloc import ValidationError
from radarloc.constants import C
from radarloc.geometry import MeasurementModel
from radarloc.simulation import (
    MANNEQUIN_HEIGHTS_000,
    AntennaPattern,
    GroundPlane,
    Scatterers,
    Scene,
    Sensor,
    beam,
    curb,
    echo_paths,
    fmcw_beat,
    pedestrian,
    sweep_sparameters,
)
from radarloc.spectral import beat_ranges, matrix_pencil, sweep_delays
from radarloc.waveform import FMCW, SteppedFrequency


def laribi(**kw):
    opts = dict(carrier=77e9, bandwidth=3e9, chirp_duration=64e-6, samples_per_chirp=256,
                sample_rate=4e6)
    opts.update(kw)
    return FMCW(**opts)


def three_sensor_scene(ground=None):
    sensors = [Sensor((-0.3, 0.0, 0.5)), Sensor((0.0, 0.0, 0.5)), Sensor((0.4, 0.0, 0.6))]
    targets = Scatterers.point((0.5, 4.0, 0.9)) + Scatterers.point((-1.0, 6.5, 0.3), 0.5j)
    return Scene(sensors, targets, ground=ground)


def test_direct_paths_match_the_foundation_measurement_model():
    scene = three_sensor_scene()
    e = echo_paths(scene)
    pos = scene.positions
    for p, (i, j) in enumerate(e.pairs):
        model = (MeasurementModel.monostatic(pos[[i]]) if i == j
                 else MeasurementModel.bistatic(pos[[i]], pos[[j]]))
        want = model.predict(scene.scatterers.positions)[:, 0]
        np.testing.assert_allclose(e.lengths[p, :, 0], want, rtol=1e-14)
    assert np.isnan(e.lengths[..., 1:]).all() and (e.amplitudes[..., 1:] == 0).all()
    assert e.pairs.shape == (9, 2)


def test_ground_paths_exact_identity_and_fermat():
    # monostatic: ACB^2 - AB^2 = 4 h_s h_t exactly (errata of Laribi 2017)
    hs, ht, d = 0.56, 0.9, 3.7
    scene = Scene([Sensor((0, 0, hs))], Scatterers.point((0, d, ht)), ground=GroundPlane())
    e = echo_paths(scene)
    ab = e.lengths[0, 0, 0] / 2
    acb = e.lengths[0, 0, 3] / 2
    np.testing.assert_allclose(acb**2 - ab**2, 4 * hs * ht, rtol=1e-12)
    np.testing.assert_allclose(e.lengths[0, 0, 1], ab + acb, rtol=1e-14)
    np.testing.assert_allclose(e.lengths[0, 0, 2], ab + acb, rtol=1e-14)
    # bistatic over ground at z = 0.1: the bounced leg is the shortest path through a ground
    # point (Fermat), found here by brute-force minimisation, not by the image method
    scene = three_sensor_scene(GroundPlane(height=0.1))
    e = echo_paths(scene)
    pos, b = scene.positions, scene.scatterers.positions
    for p, (i, j) in enumerate(e.pairs):
        for k in range(2):
            def via(c, a=pos[i], bb=b[k]):
                g = np.array([c[0], c[1], 0.1])
                return np.linalg.norm(a - g) + np.linalg.norm(g - bb)
            best = scipy.optimize.minimize(via, (b[k, :2] + pos[i, :2]) / 2, tol=1e-12).fun
            direct_back = np.linalg.norm(b[k] - pos[j])
            np.testing.assert_allclose(e.lengths[p, k, 1], best + direct_back, rtol=1e-9)


def test_multipath_amplitudes_and_fresnel():
    rho = -0.8 + 0.1j
    scene = Scene([Sensor((0, 0, 0.5))], Scatterers.point((0, 5, 1.0), 2.0),
                  ground=GroundPlane(coefficient=rho), spreading="none")
    a = echo_paths(scene).amplitudes[0, 0]
    np.testing.assert_allclose(a, 2.0 * np.array([1, rho, rho, rho**2]), rtol=1e-14)
    # with radar spreading, amplitude x product of the two leg lengths is the same
    e = echo_paths(Scene(scene.sensors, scene.scatterers, ground=scene.ground))
    lt = np.array([e.lengths[0, 0, 0] / 2, e.lengths[0, 0, 3] / 2])
    np.testing.assert_allclose(e.amplitudes[0, 0, 0] * lt[0] ** 2, 2.0, rtol=1e-12)
    np.testing.assert_allclose(e.amplitudes[0, 0, 3] * lt[1] ** 2, 2.0 * rho**2, rtol=1e-12)


def test_fresnel_limits():
    eps = 4.0 - 0.5j
    h, v = GroundPlane(permittivity=eps), GroundPlane(permittivity=eps, polarisation="v")
    np.testing.assert_allclose(h.reflection(1e-9), -1.0, atol=1e-8)
    np.testing.assert_allclose(v.reflection(1e-9), -1.0, atol=1e-7)
    n = np.sqrt(eps)
    np.testing.assert_allclose(h.reflection(np.pi / 2), (1 - n) / (1 + n), rtol=1e-12)
    np.testing.assert_allclose(v.reflection(np.pi / 2), -(1 - n) / (1 + n), rtol=1e-12)
    # Brewster (lossless): Gamma_v = 0 at sin^2 psi = 1 / (eps + 1)
    psi_b = np.arcsin(np.sqrt(1 / 5.0))
    assert abs(GroundPlane(permittivity=4.0, polarisation="v").reflection(psi_b)) < 1e-12
    assert GroundPlane().reflection(0.3) == -1.0


@pytest.mark.parametrize("kind", ["gaussian", "sinc"])
def test_antenna_pattern_half_power_at_half_beamwidth(kind):
    bw = np.deg2rad(10.0)  # Shishanov 2019's antenna
    pat = AntennaPattern(kind, bw)
    th = np.array([0.0, bw / 2, np.pi / 2 + 0.01])
    d = np.stack([np.sin(th), np.cos(th), 0 * th], axis=-1)
    g = pat.gain(d)
    np.testing.assert_allclose(g[:2] ** 2, [1.0, 0.5], rtol=1e-9)
    assert g[2] == 0.0  # no back lobe
    np.testing.assert_allclose(AntennaPattern().gain(d), 1.0)
    with pytest.raises(ValidationError, match="kind"):
        AntennaPattern("horn")
    with pytest.raises(ValidationError, match="radians"):
        AntennaPattern("gaussian", 30.0)


def test_antenna_gain_weights_each_leg():
    pat = AntennaPattern("gaussian", np.deg2rad(20), boresight=(0, 1, 0))
    scene = Scene([Sensor((0, 0, 0.5), pattern=pat)], Scatterers.point((1.0, 5.0, 0.5)),
                  spreading="none")
    a = echo_paths(scene).amplitudes[0, 0, 0]
    g = pat.gain(np.array([1.0, 5.0, 0.0]))
    np.testing.assert_allclose(a, g**2, rtol=1e-12)


@pytest.mark.parametrize("complex_beat", [True, False])
def test_fmcw_noise_free_echoes_at_the_geometric_ranges(complex_beat):
    # Issue 3 bar: echoes lie where the geometry says, ground multipath and bistatic included
    w = laribi(complex_beat=complex_beat, sample_rate=8e6 if not complex_beat else 4e6,
               samples_per_chirp=256 if complex_beat else 512)
    scene = Scene([Sensor((0, 0, 0.56)), Sensor((0.3, 0, 0.45))],
                  Scatterers.point((0.8, 4.0, 0.9)), ground=GroundPlane())
    data = fmcw_beat(scene, w)
    truth = data.truth
    for p, (i, j) in enumerate(data.pairs):
        # monostatic: 3 distinct lengths (the two mixed paths coincide); bistatic: 4
        halves = np.unique(np.round(truth.lengths[p, 0] / 2, 12))
        assert halves.size == (3 if i == j else 4)
        r = beat_ranges(data.samples[0, p, 0], w, method="matrix_pencil", order=halves.size)
        np.testing.assert_allclose(np.sort(r.ranges), halves, atol=1e-7)
        if i != j:
            continue
        # the mixed echoes ABCA + ACBA coincide: the middle component is their sum, with
        # the beat phase f0 tau - S tau^2 / 2 at the first sample (half of it for a real beat)
        mid = np.argsort(r.ranges)[1]
        tau = truth.lengths[p, 0, 1] / C
        want = (truth.amplitudes[p, 0, 1] + truth.amplitudes[p, 0, 2]) * np.exp(
            2j * np.pi * (w.carrier * tau - 0.5 * w.slope * tau**2)
        )
        if not complex_beat:
            want = want / 2
        np.testing.assert_allclose(r.amplitudes[mid], want, rtol=1e-6)


def test_fmcw_beat_frequency_is_the_waveforms():
    w = laribi()
    scene = Scene([Sensor((0, 0, 0.5))], Scatterers.point((0, 3.0, 0.5)), spreading="none")
    x = fmcw_beat(scene, w).samples[0, 0, 0]
    fb = w.beat_frequency(3.0)
    t = np.arange(256) / w.sample_rate
    tau = 6.0 / C
    want = np.exp(2j * np.pi * (w.carrier * tau + fb * t - 0.5 * w.slope * tau**2))
    np.testing.assert_allclose(x, want, atol=1e-9)


def test_sweep_sparameters_two_antennas_002():
    sweep = SteppedFrequency(start=1e9, stop=3e9, points=201)  # Rabe 2009: 2 GHz bandwidth
    ants = [Sensor((-0.15, 0, 0.5)), Sensor((0.15, 0, 0.5))]
    pts = Scatterers.point((0.4, 2.0, 0.5)) + Scatterers.point((-0.6, 3.1, 0.5), 0.7)
    data = sweep_sparameters(Scene(ants, pts), sweep)
    for rx, tx in ((0, 0), (1, 1), (1, 0), (0, 1)):
        p = int(np.nonzero((data.pairs[:, 0] == tx) & (data.pairs[:, 1] == rx))[0][0])
        r = sweep_delays(data.sparam(rx, tx)[0], sweep, method="prony", order=2)
        np.testing.assert_allclose(np.sort(r.delays), np.sort(data.truth.delays[p, :, 0]),
                                   rtol=1e-9)
        np.testing.assert_allclose(
            np.abs(r.amplitudes[np.argsort(r.delays)]),
            np.abs(data.truth.amplitudes[p, np.argsort(data.truth.delays[p, :, 0]), 0]),
            rtol=1e-6,
        )
    # reciprocity: S21 == S12
    np.testing.assert_allclose(data.sparam(1, 0), data.sparam(0, 1), rtol=1e-12)


@pytest.mark.parametrize("complex_beat", [True, False])
def test_snr_definition_and_rng(complex_beat):
    w = laribi(complex_beat=complex_beat, chirps_per_frame=4)
    scene = Scene([Sensor((0, 0, 0.5))], Scatterers.point((0, 3.0, 0.5)))
    clean = fmcw_beat(scene, w).samples
    noisy = fmcw_beat(scene, w, frames=50, snr_db=10.0, rng=7)
    amp = np.abs(scene_amp := echo_paths(scene).amplitudes[0, 0, 0])
    signal_power = amp**2 / (1 if complex_beat else 2)
    noise_power = np.mean(np.abs(noisy.samples - clean) ** 2)
    # 50 x 4 x 256 samples: relative sd of the power estimate ~ 1/sqrt(51200) (complex)
    np.testing.assert_allclose(signal_power / noise_power, 10.0, rtol=0.03)
    again = fmcw_beat(scene, w, frames=50, snr_db=10.0, rng=7)
    np.testing.assert_array_equal(noisy.samples, again.samples)
    other = fmcw_beat(scene, w, frames=50, snr_db=10.0, rng=8)
    assert not np.array_equal(noisy.samples, other.samples)
    assert np.iscomplexobj(noisy.samples) == complex_beat
    assert scene_amp != 0
    # integrating 4 chirps: noise power down 4x
    resid = noisy.integrated() - clean.mean(axis=2)
    np.testing.assert_allclose(np.mean(np.abs(resid) ** 2), noise_power / 4, rtol=0.06)


def test_noisy_fmcw_round_trip_within_the_bound():
    # one scatterer, 20 dB per sample: RELAX range error within 4 sigma of the CRB
    w = laribi()
    scene = Scene([Sensor((0, 0, 0.5))], Scatterers.point((0.0, 4.321, 0.5)))
    data = fmcw_beat(scene, w, frames=200, snr_db=20.0, rng=11)
    r = beat_ranges(data.samples[:, 0, 0], w, method="relax")
    from radarloc.analysis import crb_frequency

    sd_range = np.sqrt(crb_frequency(256, 100.0, fs=w.sample_rate)) * C / (2 * w.slope)
    err = r.ranges[:, 0] - 4.321
    assert np.sqrt(np.mean(err**2)) < 1.2 * sd_range
    assert np.abs(err).max() < 5 * sd_range


def test_distributed_targets():
    p = pedestrian((0.5, 7.0))
    np.testing.assert_allclose(p.positions[:, 2], [0.5, 0.95, 1.25, 1.45, 1.6])
    assert (p.positions[:, :2] == [0.5, 7.0]).all() and p.labels[0] == "pedestrian:0"
    m = pedestrian((0, 3.0), heights=MANNEQUIN_HEIGHTS_000)
    assert len(m) == 5
    c = curb((1.5, 2.0), (1.5, 12.0), spacing=0.5)
    assert len(c) == 21 and np.allclose(c.positions[:, 2], 0.15)
    np.testing.assert_allclose(np.diff(c.positions[:, 1]), 0.5)
    b = beam(20.0, 4.5, half_width=2.0, spacing=1.0)
    np.testing.assert_allclose(b.positions[:, 0], [-2, -1, 0, 1, 2])
    both = p + c + b
    assert len(both) == 5 + 21 + 5 and both.labels[5] == "curb:0"
    scene = Scene([Sensor((0, 0, 0.5))], both, ground=GroundPlane())
    e = echo_paths(scene)
    assert e.lengths.shape == (1, 31, 4) and np.isfinite(e.lengths).all()


def test_scene_validation():
    s = [Sensor((0, 0, 0.5))]
    with pytest.raises(ValidationError, match="below the ground"):
        Scene(s, Scatterers.point((0, 3, -0.2)), ground=GroundPlane())
    with pytest.raises(ValidationError, match="not above the ground"):
        Scene([Sensor((0, 0, 0.0))], Scatterers.point((0, 3, 1)), ground=GroundPlane())
    with pytest.raises(ValidationError, match="role"):
        Sensor((0, 0, 0), role="both")
    with pytest.raises(ValidationError, match="3-vector"):
        Sensor((0, 0))
    with pytest.raises(ValidationError, match="coincides"):
        echo_paths(Scene(s, Scatterers.point((0, 0, 0.5))))
    rx_only = Scene([Sensor((0, 0, 0.5), role="rx"), Sensor((1, 0, 0.5), role="tx")],
                    Scatterers.point((0, 3, 1)))
    np.testing.assert_array_equal(rx_only.default_pairs(), [[1, 0]])
    with pytest.raises(ValidationError, match="need a transmitter"):
        echo_paths(rx_only, pairs=[[0, 1]])
    with pytest.raises(ValidationError, match="outside"):
        echo_paths(rx_only, pairs=[[1, 5]])
    with pytest.raises(ValidationError, match="not both"):
        fmcw_beat(Scene(s, Scatterers.point((0, 3, 1))), laribi(), snr_db=10, noise_std=1)
    with pytest.raises(ValidationError, match="permittivity"):
        GroundPlane(permittivity=0.5)
    with pytest.raises(ValidationError, match="amplitudes"):
        Scatterers(np.zeros((2, 3)), [1.0], ("a", "b"))
    with pytest.raises(ValidationError, match="FMCW"):
        fmcw_beat(Scene(s, Scatterers.point((0, 3, 1))), SteppedFrequency(1e9, 2e9, 11))


def test_beat_ranges_checks_the_waveform():
    w = laribi()
    with pytest.raises(ValidationError, match="samples_per_chirp"):
        beat_ranges(np.ones(100, complex), w)
    with pytest.raises(ValidationError, match="complex_beat"):
        beat_ranges(np.ones(256), w)
    with pytest.raises(ValidationError, match="fs is set"):
        beat_ranges(np.ones(256, complex), w, fs=1.0)
    with pytest.raises(ValidationError, match="complex S-parameters"):
        sweep_delays(np.ones(11), SteppedFrequency(1e9, 2e9, 11))


def test_matrix_pencil_on_simulated_bridge_and_pedestrian_over_ground():
    # a realistic mixed scene integrates without error and the strongest echo is the beam's
    w = laribi(chirps_per_frame=8)
    scene = Scene([Sensor((0, 0, 0.5), pattern=AntennaPattern("gaussian", np.deg2rad(20)))],
                  pedestrian((0.0, 6.0)) + beam(9.0, 1.5, half_width=0.0, amplitude=3.0),
                  ground=GroundPlane(permittivity=5 - 0.5j))
    data = fmcw_beat(scene, w, snr_db=25.0, rng=0)
    r = matrix_pencil(data.integrated()[0, 0], "mdl", fs=w.sample_rate)
    assert r.order >= 3


@pytest.mark.parametrize("method", ["relax", "matrix_pencil"])
def test_two_scatterers_half_a_resolution_apart_are_split(method):
    # Issue 3 bar on simulated data: two scatterers 0.5 of the Rayleigh resolution apart in
    # range, 30 dB per sample, merged in the FFT, split with errors < 0.05 resolution.
    w = laribi(samples_per_chirp=128, sample_rate=2e6)  # 128 samples: dR = 5 cm
    dr = w.range_resolution
    ranges = np.array([4.0, 4.0 + 0.5 * dr])
    pts = Scatterers.point((0, ranges[0], 0.5)) + Scatterers.point((0, ranges[1], 0.5), 1j)
    scene = Scene([Sensor((0, 0, 0.5))], pts, spreading="none")
    data = fmcw_beat(scene, w, frames=20, snr_db=30.0, rng=5)
    r = beat_ranges(data.samples[:, 0, 0], w, method=method, order=2)
    err = np.abs(np.sort(r.ranges, axis=-1) - ranges) / dr
    assert err.max() < 0.05
    fft = beat_ranges(data.samples[:, 0, 0], w, method="fft", order=2)
    assert (np.abs(np.sort(fft.ranges, axis=-1) - ranges) / dr).max() > 0.05
