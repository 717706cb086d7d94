"""One MIMO radar's channels: range-Doppler maps, 2-D CFAR, velocity and azimuth.

The beats come from tests/tdm_oracle.py (TDM chirps of moving objects, written from the
geometry), the CFAR from brute-force loops over the training cells, the bounds from the
formulas of radarloc.analysis checked against a numerical Fisher matrix.
"""

import numpy as np
import pytest

import tdm_oracle as O
from radarloc.analysis import crb_direction, crb_velocity
from radarloc.array.doppler import range_doppler, tdm_compensate, velocity_axis
from radarloc.array.mimo import detect_mimo
from radarloc.data import FMCWData
from radarloc.errors import ValidationError
from radarloc.spectral import cfar_2d, cfar_factor, peaks_2d
from radarloc.waveform import FMCW

W = FMCW(carrier=O.F0, bandwidth=O.SLOPE * O.N / O.FS, chirp_duration=O.N / O.FS,
         samples_per_chirp=O.N, sample_rate=O.FS, chirps_per_frame=O.LOOPS)
TX, RX = O.single_row()
PAIRS = [(i, 3 + j) for i in range(3) for j in range(4)]
POS = np.vstack([TX, RX])
INTERVAL, OFFSET = 3 * O.TC, np.repeat(np.arange(3), 4) * O.TC
#: The virtual row's phase centre (half the mean of tx + rx): directions are seen from it.
CENTRE = np.array([(TX[:, None, 0] + RX[None, :, 0]).mean() / 2, 0.0, 0.0])
BIN_V = O.LAMBDA / 2 / (O.LOOPS * INTERVAL)
EXAMPLE = __import__("pathlib").Path(__file__).parents[1] / "examples" / "mimo.toml"


def _data(objects, snr_db, rng, timing=True):
    x, _ = O.beats(objects, TX, RX, snr_db=snr_db, rng=rng)
    if not timing:
        return FMCWData(x, W, PAIRS, POS)
    return FMCWData(x, W, PAIRS, POS, chirp_interval=INTERVAL, chirp_offset=OFFSET)


def _object(g, r=None, az_deg=None, v=None):
    r = g.uniform(2, 20) if r is None else r
    az = np.deg2rad(g.uniform(-50, 50) if az_deg is None else az_deg)
    v = g.uniform(-5, 5) if v is None else v
    p0 = np.array([r * np.sin(az), r * np.cos(az), 0.0])
    return p0, v * p0 / r, np.exp(2j * np.pi * g.uniform())


def _truth(p0, vel):
    """Range, direction cosine (from the phase centre) and radial speed at mid-frame."""
    p = p0 + vel * O.mid_time(3) - CENTRE
    r = np.linalg.norm(p)
    return r, p[0] / r, float(vel @ p / r)


# --- CFAR -------------------------------------------------------------------------------


def _cfar_loops(p, g, t, method, rank=None):
    d, r = p.shape
    thr = np.zeros_like(p)
    n_train = (2 * (g[0] + t[0]) + 1) * (2 * (g[1] + t[1]) + 1) - (2 * g[0] + 1) * (2 * g[1] + 1)
    alpha = cfar_factor(1e-4, n_train, method=method, rank=rank)
    for i in range(d):
        for j in range(r):
            cells = []
            for di in range(-(g[0] + t[0]), g[0] + t[0] + 1):
                for dj in range(-(g[1] + t[1]), g[1] + t[1] + 1):
                    if abs(di) <= g[0] and abs(dj) <= g[1]:
                        continue
                    jj = j + dj  # reflected range axis (numpy's 'reflect')
                    jj = -jj if jj < 0 else (2 * (r - 1) - jj if jj >= r else jj)
                    cells.append(p[(i + di) % d, jj])
            cells = np.sort(cells)
            k = round(0.75 * n_train) if rank is None else rank
            thr[i, j] = alpha * (np.mean(cells) if method == "ca" else cells[k - 1])
    return thr


@pytest.mark.parametrize("method", ["ca", "os"])
def test_cfar_2d_equals_the_loops(method):
    g = np.random.default_rng(0)
    p = g.exponential(size=(12, 20))
    res = cfar_2d(p, method=method, guard=(1, 2), train=(2, 3), pfa=1e-4)
    np.testing.assert_allclose(res.threshold, _cfar_loops(p, (1, 2), (2, 3), method), rtol=1e-9)
    np.testing.assert_array_equal(res.detections, p > res.threshold)


def test_cfar_2d_false_alarm_rate_on_noise():
    # exponential cells (white noise, unwindowed): the measured rate is the design one
    g = np.random.default_rng(1)
    p = g.exponential(size=(40, 64, 256))
    res = cfar_2d(p, pfa=1e-3)
    rate = res.detections.mean()
    assert rate == pytest.approx(1e-3, rel=0.1)  # 655k cells: 4 % Poisson sigma


def test_cfar_2d_refuses_what_does_not_fit():
    with pytest.raises(ValidationError, match="range axis need 21 cells; the map has 16"):
        cfar_2d(np.ones((32, 16)), guard=2, train=8)
    with pytest.raises(ValidationError, match="power must have Doppler and range"):
        cfar_2d(np.ones(16))
    with pytest.raises(ValidationError, match="power"):
        cfar_2d(-np.ones((32, 32)))


def test_peaks_2d_one_peak_per_group():
    p = np.zeros((8, 10))
    p[3, 4], p[3, 5], p[4, 4] = 10.0, 9.0, 8.0  # one echo spread over three cells
    p[0, 9] = 5.0  # at the range axis' end
    p[7, 0], p[0, 0] = 4.0, 3.0  # neighbours across the periodic Doppler axis
    peaks = peaks_2d(p, p > 1)
    assert peaks.tolist() == [[3, 4], [0, 9], [7, 0]]


# --- maps and bounds --------------------------------------------------------------------


def test_range_doppler_puts_a_tone_in_its_cell_at_its_amplitude():
    m, n = 16, 32
    x = 2.5 * np.exp(2j * np.pi * (3 / m * np.arange(m)[:, None] + 5 / n * np.arange(n)))
    rd = range_doppler(x)
    d, r = np.unravel_index(np.argmax(abs(rd)), rd.shape)
    assert (d - m // 2, r) == (3, 5) and abs(rd[d, r]) == pytest.approx(2.5, rel=1e-12)
    # a real beat keeps the positive range bins
    assert range_doppler(x.real).shape == (m, n // 2)
    # what does not move leaves the map
    assert np.abs(range_doppler(np.ones((m, n)), remove_static=True)).max() < 1e-12
    v = velocity_axis(m, wavelength=4e-3, chirp_interval=1e-4)
    assert v[m // 2] == 0 and v[m // 2 + 1] == pytest.approx(4e-3 / 2 / (m * 1e-4))


def test_tdm_compensate_undoes_the_slot_phase():
    fd, t = 523.0, np.array([0.0, 6e-5, 1.2e-4])
    a = np.exp(2j * np.pi * fd * t) * 3
    np.testing.assert_allclose(tdm_compensate(a, fd, t), [3, 3, 3], rtol=1e-12)


def test_bounds_equal_a_numerical_fisher_matrix():
    # one tone in slow time: a finite-difference Fisher matrix of (amplitude re, im, v)
    m, lam, dt, snr = 32, 3.9e-3, 1e-4, 5.0
    t = np.arange(m) * dt

    def model(th):
        return (th[0] + 1j * th[1]) * np.exp(2j * np.pi * 2 * th[2] / lam * t)

    th, h = np.array([1.0, 0.3, 1.2]), 1e-7
    jac = np.array([(model(th + h * e) - model(th - h * e)) / (2 * h) for e in np.eye(3)])
    s2 = abs(th[0] + 1j * th[1]) ** 2 / snr
    fim = 2 / s2 * np.real(jac.conj() @ jac.T)
    assert crb_velocity(m, snr, wavelength=lam, chirp_interval=dt) == pytest.approx(
        np.linalg.inv(fim)[2, 2], rel=1e-5
    )
    xs = np.array([0.0, 1.0, 2.5, 4.0]) * lam / 2

    def model_u(th):
        return (th[0] + 1j * th[1]) * np.exp(-2j * np.pi / lam * xs * th[2])

    th = np.array([0.8, -0.2, 0.3])
    jac = np.array([(model_u(th + h * e) - model_u(th - h * e)) / (2 * h) for e in np.eye(3)])
    s2 = abs(th[0] + 1j * th[1]) ** 2 / snr
    fim = 2 / s2 * np.real(jac.conj() @ jac.T)
    assert crb_direction(xs, snr, wavelength=lam) == pytest.approx(
        np.linalg.inv(fim)[2, 2], rel=1e-5
    )


# --- the bars of one radar --------------------------------------------------------------


def test_known_scenes_range_velocity_azimuth_within_the_bars():
    # 3 TX x 4 RX single row, 2-20 m, +-50 degrees, +-5 m/s, 20 dB per sample and channel
    g = np.random.default_rng(7)
    for _ in range(12):
        p0, vel, a = _object(g)
        det = detect_mimo(_data([(p0, vel, a)], 20.0, g))
        assert len(det) == 1
        r, u, v = _truth(p0, vel)
        assert abs(det.range[0] - r) < 0.02
        assert abs(np.rad2deg(np.arcsin(det.u[0]) - np.arcsin(u))) < 1.0
        assert abs(det.velocity[0] - v) < 0.1 * BIN_V
        assert not det.ambiguous[0]


def test_velocities_beyond_the_unambiguous_interval_are_unfolded_by_the_tdm_phases():
    # lambda / 4T is 5.4 m/s here; three transmitters taking turns settle which alias of
    # the Doppler frequency fits the channels' phases, up to three times as far either way:
    # the velocity, the range (its Doppler coupling) and the direction come out right
    g = np.random.default_rng(17)
    v_max = O.LAMBDA / (4 * INTERVAL)
    for speed in (1.6 * v_max, -2.3 * v_max, 2.8 * v_max, 0.4 * v_max):
        az, r = np.deg2rad(g.uniform(-40, 40)), g.uniform(4, 15)
        p0 = CENTRE + r * np.array([np.sin(az), np.cos(az), 0.0])
        vel = speed * (p0 - CENTRE) / np.linalg.norm(p0 - CENTRE)
        det = detect_mimo(_data([(p0, vel, 1.0)], 20.0, g))
        assert len(det) == 1
        rt, u, v = _truth(p0, vel)
        assert abs(det.velocity[0] - v) < 0.1 * BIN_V, (speed, det.velocity[0], v)
        assert abs(det.range[0] - rt) < 0.02
        assert abs(np.rad2deg(np.arcsin(det.u[0]) - np.arcsin(u))) < 1.0
        assert not det.ambiguous[0]


def test_rmse_of_angle_and_velocity_within_1_5_of_the_bound():
    # at -10 dB per sample (43 dB after integration) the bound is well above the near-field
    # departure of a 21 mm array from a far-field row (below 1e-5 in u beyond 5 m)
    g = np.random.default_rng(11)
    eu, ev, er, su, sv, sr = [], [], [], [], [], []
    for _ in range(40):
        p0, vel, a = _object(g, r=g.uniform(5, 20))
        det = detect_mimo(_data([(p0, vel, a)], -10.0, g))
        r, u, v = _truth(p0, vel)
        eu.append(det.u[0] - u), ev.append(det.velocity[0] - v), er.append(det.range[0] - r)
        su.append(det.u_std[0]), sv.append(det.velocity_std[0]), sr.append(det.range_std[0])

    def ratio(e, s):
        return np.sqrt(np.mean(np.square(e))) / np.sqrt(np.mean(np.square(s)))

    # 40 trials: the RMSE of an efficient estimator is within 1 +- 0.11 of the bound
    assert ratio(eu, su) < 1.5
    assert ratio(ev, sv) < 1.5
    assert ratio(er, sr) < 1.5


def test_two_scatterers_in_one_beam_widen_the_direction_sigma():
    # two points 10 degrees apart in one range-Doppler cell (the 12-element row's beam is
    # ~10 degrees): the beamformer's direction is their blend, not one point's, so its
    # sigma is the half beamwidth, not the one-source bound; one point keeps the bound
    width = O.LAMBDA / (2 * np.ptp((TX[:, None, 0] + RX[None, :, 0]).ravel()))
    g = np.random.default_rng(5)
    one = [_object(g, r=9.0, az_deg=10.0, v=0.0)]
    two = one + [(np.array([9 * np.sin(np.radians(20.0)), 9 * np.cos(np.radians(20.0)), 0]),
                  np.zeros(3), 0.9 * np.exp(1j))]
    d1, d2 = detect_mimo(_data(one, 10.0, 2)), detect_mimo(_data(two, 10.0, 2))
    assert len(d1) == 1 and len(d2) == 1
    assert d1.u_std[0] < 0.1 * width
    assert d2.u_std[0] >= width


def test_a_strong_echos_sidelobes_are_not_detections():
    # Hann sidelobes are 31 dB down and fall: an echo 110 dB over the noise after
    # integration has sidelobes far above it, yet sampled on the FFT's cells they fall
    # monotonically away from the peak, with no local maximum for a detection (and the
    # CFAR's training cells near the peak hold the main lobe): one detection an echo
    g = np.random.default_rng(4)
    objs = [_object(g, r=8.0, az_deg=14.0, v=1.1), _object(g, r=5.1, az_deg=-10.0, v=0.0)]
    objs[1] = (objs[1][0], objs[1][1], 0.01)  # 40 dB weaker
    for snr in (20.0, 60.0):
        det = detect_mimo(_data(objs, snr, 1))
        assert len(det) == 2, (snr, det.range, det.velocity, det.snr_db)
        assert det.snr_db.max() > snr + 50  # (the strong echo, integrated: 12 x 64 x 256)


@pytest.mark.parametrize("method", ["esprit", "matrix_pencil", "relax"])
def test_two_objects_at_one_range_ten_degrees_apart(method):
    g = np.random.default_rng(5)
    for _ in range(6):
        r, a0 = g.uniform(3, 18), g.uniform(-30, 20)
        objs = [_object(g, r=r, az_deg=a, v=0.0) for a in (a0, a0 + 10)]
        det = detect_mimo(_data(objs, 20.0, g), angle=method)
        assert len(det) == 2
        want = np.sort([np.rad2deg(np.arcsin(_truth(p, v)[1])) for p, v, _ in objs])
        got = np.sort(np.rad2deg(np.arcsin(det.u)))
        np.testing.assert_allclose(got, want, atol=1.0)
        # conventional beamforming over 12 elements (a 9.6 degree beam) sees one
        assert len(detect_mimo(_data(objs, 20.0, g))) == 1


def test_without_tdm_timing_no_velocity_and_a_moving_object_turns():
    g = np.random.default_rng(2)
    p0, vel, a = _object(g, r=8.0, az_deg=20.0, v=3.0)
    x, _ = O.beats([(p0, vel, a)], TX, RX, snr_db=20.0, rng=g)
    timed = detect_mimo(FMCWData(x, W, PAIRS, POS, chirp_interval=INTERVAL, chirp_offset=OFFSET))
    plain = detect_mimo(FMCWData(x, W, PAIRS, POS))
    assert np.isnan(plain.velocity).all()
    _, u, _ = _truth(p0, vel)
    assert abs(timed.u[0] - u) < 1e-3
    # the slots' Doppler phases tilt the row: the angle is off by degrees without them
    assert abs(np.rad2deg(np.arcsin(plain.u[0]) - np.arcsin(u))) > 2


def test_static_clutter_removal_leaves_the_mover():
    g = np.random.default_rng(4)
    still = _object(g, r=6.0, az_deg=-10.0, v=0.0)
    mover = _object(g, r=12.0, az_deg=15.0, v=2.0)
    d = _data([still, mover], 20.0, g)
    assert len(detect_mimo(d)) == 2
    det = detect_mimo(d, remove_static=True)
    assert len(det) == 1 and det.velocity[0] == pytest.approx(2.0, abs=0.1 * BIN_V)


def test_timing_is_checked():
    x = np.zeros((1, 12, O.LOOPS, O.N), complex)
    with pytest.raises(ValidationError, match="chirp_offset needs chirp_interval"):
        FMCWData(x, W, PAIRS, POS, chirp_offset=OFFSET)
    with pytest.raises(ValidationError, match="shorter than the 256 samples"):
        FMCWData(x, W, PAIRS, POS, chirp_interval=1e-6)
    with pytest.raises(ValidationError, match=r"chirp_offset must lie in \[0"):
        FMCWData(x, W, PAIRS, POS, chirp_interval=INTERVAL, chirp_offset=OFFSET + INTERVAL)
    with pytest.raises(ValidationError, match="angle='music'"):
        detect_mimo(FMCWData(x + 1, W, PAIRS, POS), angle="music")
    # super-resolution needs a uniform row: not silently the beamformer instead
    with pytest.raises(ValidationError, match="3 elements on its row"):
        detect_mimo(FMCWData(x[:, :3] + 1, W, PAIRS[:3], POS), angle="esprit")
    uneven = POS.copy()
    uneven[4, 0] += 0.3e-3
    with pytest.raises(ValidationError, match="no uniform row"):
        detect_mimo(FMCWData(x + 1, W, PAIRS, uneven), angle="matrix_pencil")
    tall = POS.copy()
    tall[1, 2] += O.C / O.F0 / 2  # the middle transmitter half a wavelength up
    with pytest.raises(ValidationError, match="vertical aperture"):
        detect_mimo(FMCWData(x + 1, W, PAIRS, tall), angle="esprit")


# --- one object list --------------------------------------------------------------------


def test_pipeline_gives_height_velocity_and_ghost_images(tmp_path):
    from radarloc.io.results import objects_csv, read_results_json, write_results_json
    from radarloc.pipeline import Pipeline

    hs = 0.56
    tx, rx = O.single_row(height=hs)
    pos = np.vstack([tx, rx])
    g = np.random.default_rng(3)
    p1 = np.array([3.0, 9.0, 1.0])
    mover = (p1, -2.0 * p1 / np.linalg.norm(p1), 0.7)
    for _ in range(3):
        r, h, az = g.uniform(4, 15), g.uniform(0.2, 2.5), np.deg2rad(g.uniform(-30, 30))
        still = ((r * np.sin(az), r * np.cos(az), h), (0, 0, 0), 1.0)
        x, _ = O.beats([still, mover], tx, rx, snr_db=20.0, rng=g, rho=-0.7)
        d = FMCWData(x, W, PAIRS, pos, chirp_interval=INTERVAL, chirp_offset=OFFSET)
        objs = Pipeline(sensor_height=hs).run(d)
        heights = objs.source == "height:exact"
        assert heights.sum() == 1
        i = int(np.argmax(heights))
        assert abs(objs.positions[i, 2] - h) < 0.05
        assert abs(objs.positions[i, 0] - r * np.sin(az)) < 0.02
        assert abs(objs.velocity[i]) < 0.1 * BIN_V
        moving = np.nonzero((objs.source == "mimo:height") & (objs.label == "real"))[0]
        assert len(moving) == 1
        j = moving[0]
        assert objs.velocity[j] == pytest.approx(-2.0, abs=0.1 * BIN_V)
        # its height from its own Doppler-compensated, beamformed chirp average
        assert abs(objs.positions[j, 2] - p1[2]) <= 3 * np.sqrt(objs.covariance[j, 2, 2])
        assert abs(objs.positions[j, 2] - p1[2]) < 0.05
        assert objs.traversable[j] == "obstacle"
        y_mid = (p1 + mover[1] * O.mid_time(3))[1]
        assert abs(objs.positions[j, 1] - y_mid) <= 3 * np.sqrt(objs.covariance[j, 1, 1])
        x_mid = (p1 + mover[1] * O.mid_time(3))[0]
        assert abs(objs.positions[j, 0] - x_mid) <= 3 * np.sqrt(objs.covariance[j, 0, 0])
        ghosts = objs.label == "ghost"
        assert (objs.positions[ghosts, 2] < 0).all()
        assert (objs.source[ghosts] == "mimo:multipath").all()
        assert len(objs.reported()) == len(objs) - ghosts.sum()
    # velocities travel through results.json and the CSV
    write_results_json(tmp_path / "r.json", objs, meta={})
    back, _ = read_results_json(tmp_path / "r.json")
    np.testing.assert_allclose(back.velocity, objs.velocity, rtol=1e-12)
    np.testing.assert_allclose(back.slant_range, objs.slant_range, rtol=1e-12)
    head = objects_csv(objs).splitlines()[0].split(",")
    assert head[-4:] == ["velocity_m_s", "sigma_velocity_m_s", "snr_db", "range_m"]
    assert np.isfinite(objs.slant_range).all()  # every FMCW object has its slant range
    assert np.isfinite(objs.snr_db[objs.label == "real"]).all()


def test_an_object_in_one_channel_only_is_a_phantom_not_reported():
    # the height finder reads one channel's chirp average (false alarms at 1e-4 a cell:
    # at 0 dB a sample, a noise pair in one scene of 40 became an object 8.1 +- 0.37 m
    # high); an echo in that channel only, not in the other eleven, is a phantom, and the
    # same echo in every channel is an object
    from radarloc.pipeline import Pipeline

    hs = 0.56
    tx, rx = O.single_row(height=hs)
    pos = np.vstack([tx, rx])
    g = np.random.default_rng(12)
    still = ((-2.0, 11.0, 0.9), (0, 0, 0), 1.0)
    x, _ = O.beats([still], tx, rx, snr_db=20.0, rng=g, rho=-0.7)
    spur, _ = O.beats([((3.0, 7.0, 1.4), (0, 0, 0), 0.5)], tx, rx, snr_db=300.0, rho=-0.7)
    for where in ("one", "all"):
        y = x.copy()
        y[0, 0 if where == "one" else slice(None)] += spur[0, 0 if where == "one" else slice(None)]
        d = FMCWData(y, W, PAIRS, pos, chirp_interval=INTERVAL, chirp_offset=OFFSET)
        objs = Pipeline(sensor_height=hs).run(d)
        assert list(objs.details["heights"]) == [PAIRS[0]]  # the finder's channel
        heights = np.char.startswith(objs.source.astype(str), "height")
        # over the ground (an object without a direction has y the whole of it)
        x_m, y_m = objs.positions[:, 0], objs.positions[:, 1]
        ground = np.where(np.isfinite(x_m), np.hypot(x_m, y_m), y_m)
        real, spurious = (int(np.argmin(np.where(heights, np.abs(ground - q), np.inf)))
                          for q in (np.hypot(-2.0, 11.0), np.hypot(3.0, 7.0)))
        assert objs.label[real] == "real" and abs(objs.positions[real, 2] - 0.9) < 0.05
        assert abs(ground[spurious] - np.hypot(3.0, 7.0)) < 0.1
        if where == "one":
            assert objs.label[spurious] == "ghost"
            assert objs.traversable[spurious] == "unknown"
            assert len(objs.reported()) == len(objs) - (objs.label == "ghost").sum()
        else:
            assert objs.label[spurious] == "real"
            assert abs(objs.positions[spurious, 2] - 1.4) < 0.05


@pytest.mark.parametrize("timing", [True, False])
def test_static_heights_come_from_each_objects_beam(timing):
    # one level channel's chirp average gave heights 5.1 mm RMS (26 mm at worst) over 60
    # such scenes at 20 dB a sample; the twelve channels summed towards each object give
    # the gain of all of them (1.1 mm RMS, 4.5 mm at worst), within their sigmas: aligned
    # on the row's middle (aligned on one end the ground paths shifted, up to 10 sigma)
    from radarloc.pipeline import Pipeline

    hs = 0.56
    tx, rx = O.single_row(height=hs)
    pos = np.vstack([tx, rx])
    g = np.random.default_rng(3)
    errors = []
    for _ in range(12):
        r, h, az = g.uniform(4, 15), g.uniform(0.2, 2.5), np.deg2rad(g.uniform(-30, 30))
        still = ((r * np.sin(az), r * np.cos(az), h), (0, 0, 0), 1.0)
        x, _ = O.beats([still], tx, rx, snr_db=20.0, rng=g, rho=-0.7)
        d = (FMCWData(x, W, PAIRS, pos, chirp_interval=INTERVAL, chirp_offset=OFFSET)
             if timing else FMCWData(x, W, PAIRS, pos))  # (without it: no velocities)
        objs = Pipeline(sensor_height=hs).run(d)
        i = np.nonzero((objs.source == "height:exact") & (objs.label == "real"))[0]
        assert len(i) == 1
        err, sigma = objs.positions[i[0], 2] - h, np.sqrt(objs.covariance[i[0], 2, 2])
        assert abs(err) <= 5 * sigma, (r, h, err, sigma)
        errors.append(err)
    assert np.max(np.abs(errors)) < 0.005 and np.sqrt(np.mean(np.square(errors))) < 0.002


def test_beam_heights_of_several_objects_refit_them_without_a_search(monkeypatch):
    # each object's beam holds the others too, smeared across the row: detecting and
    # searching there took seconds a frame for five objects; the beams' fits start every
    # object at its one-channel fit, the far ones projected out, and the heights hold
    import radarloc.multipath as mp
    import radarloc.pipeline as pl

    calls = []
    finder = mp.height_finder

    def counted(*a, **k):
        calls.append(1)
        return finder(*a, **k)

    monkeypatch.setattr(pl, "height_finder", counted)
    hs = 0.56
    tx, rx = O.single_row(height=hs)
    pos = np.vstack([tx, rx])
    g = np.random.default_rng(8)
    truth = [(r * np.sin(a), r * np.cos(a), h) for r, a, h in
             zip((4.5, 7.5, 10.5, 14.0), np.deg2rad(g.uniform(-30, 30, 4)),
                 g.uniform(0.3, 2.4, 4), strict=True)]
    x, _ = O.beats([(p, (0, 0, 0), 1.0) for p in truth], tx, rx, snr_db=20.0, rng=g, rho=-0.7)
    d = FMCWData(x, W, PAIRS, pos, chirp_interval=INTERVAL, chirp_offset=OFFSET)
    objs = pl.Pipeline(sensor_height=hs).run(d)
    assert len(calls) == 1  # the one channel's; the beams are refitted, not searched
    i = np.nonzero((objs.source == "height:exact") & (objs.label == "real"))[0]
    assert len(i) == 4
    for p in truth:
        k = i[np.argmin(np.hypot(*(objs.positions[i, :2] - p[:2]).T))]
        err, sigma = objs.positions[k, 2] - p[2], np.sqrt(objs.covariance[k, 2, 2])
        assert abs(err) < 0.01 and abs(err) <= 5 * sigma, (p, err, sigma)


def test_a_beamformed_height_aligns_the_channels_sample_by_sample():
    # the level channels summed towards a static object: each channel's echo arrives
    # u (v - v_0) / c early, a tenth of a cell across the row at 30 degrees, and one phase a
    # channel left the summed echo smeared (1.8 mm off with a 0.1 mm sigma in the fifth
    # scene); aligned per sample, the height is as good as its sigma says
    from radarloc.fmcw import RadarFrame, beamformed_height
    from radarloc.multipath import height_finder

    hs = 0.56
    tx, rx = O.single_row(height=hs)
    g = np.random.default_rng(3)
    for _ in range(8):
        r, h, az = g.uniform(4, 15), g.uniform(0.2, 2.5), np.deg2rad(g.uniform(-30, 30))
        p = np.array([r * np.sin(az), r * np.cos(az), h])
        x, _ = O.beats([(p, (0, 0, 0), 1.0)], tx, rx, snr_db=20.0, rng=g, rho=-0.7)
        d = FMCWData(x, W, PAIRS, np.vstack([tx, rx]), chirp_interval=INTERVAL,
                     chirp_offset=OFFSET)
        fr = RadarFrame.of(d, 0, 0, np.arange(12), (tx[0] + rx[0]) / 2, hs, None)
        out = beamformed_height(fr, height_finder, distance=float(np.hypot(r, h - hs)),
                                velocity=0.0, u=float(p[0] / np.hypot(r, h - hs)), taper=False)
        assert out is not None
        err = abs(out[0] - h)
        assert err < 0.005 and err <= 5 * out[1], (r, h, out[:2])


# --- calibration ------------------------------------------------------------------------

#: Channel errors of a hypothetical radar: gains 0.7-1.3, phases anywhere.
_ERR = np.random.default_rng(99).uniform(0.7, 1.3, 12) * np.exp(
    2j * np.pi * np.random.default_rng(98).uniform(size=12)
)


def _object_at(r, az_deg):
    # from the phase centre, so the true direction is exactly az_deg
    az = np.deg2rad(az_deg)
    return (CENTRE + r * np.array([np.sin(az), np.cos(az), 0.0]), np.zeros(3), 1.0)


def test_calibration_from_a_reflector_restores_the_angle_and_range():
    from radarloc.array import calibrate_channels

    g = np.random.default_rng(12)
    bias = 0.031  # the chip's internal delay: every path reads 31 mm long

    def capture(obj, frames):
        p0, v, a = obj
        x, _ = O.beats([(p0 + bias * p0 / np.linalg.norm(p0), v, a)], TX, RX, snr_db=10.0,
                       rng=g, frames=frames)
        return FMCWData(x * _ERR[None, :, None, None], W, PAIRS, POS, chirp_interval=INTERVAL,
                        chirp_offset=OFFSET)

    cal = calibrate_channels(capture(_object_at(5.0, 0.0), 4), target_range=5.0)
    assert cal.frames == 4 and cal.range_bias == pytest.approx(bias, abs=1e-3)
    fixed = cal.gain * _ERR  # the same for every channel once calibrated
    np.testing.assert_allclose(np.angle(fixed / fixed[0]), 0.0, atol=np.deg2rad(0.5))
    np.testing.assert_allclose(abs(fixed / fixed[0]), 1.0, rtol=0.01)
    assert np.abs(cal.gain).max() == pytest.approx(1.0)
    # a reflector elsewhere: off by degrees before, right after
    import dataclasses

    scene = capture(_object_at(9.0, 25.0), 1)
    raw = detect_mimo(scene)
    good = detect_mimo(dataclasses.replace(scene, channel_gain=cal.gain, range_bias=cal.range_bias))
    assert abs(np.rad2deg(np.arcsin(raw.u[0])) - 25.0) > 2.0 or len(raw) != 1
    assert abs(np.rad2deg(np.arcsin(good.u[0])) - 25.0) < 0.2
    assert good.range[0] == pytest.approx(9.0, abs=2e-3)
    line = cal.ti_command().split()
    assert line[0] == "compRangeBiasAndRxChanPhase" and len(line) == 2 + 2 * 12


def test_radarloc_calibrate_writes_the_line_the_profile_takes(tmp_path, capsys):
    from radarloc.cli import main
    from radarloc.io import read_dca1000, read_ti_config, write_dca1000

    # an IWR1843-like profile: TX1, TX2, TX3 in turn (the single-row test layout), 64 loops of
    # 256 samples at 10 Msps, 60 MHz/us, 60 us a chirp (7 idle + 53 ramp), ADC from 0 us
    profile = (
        "channelCfg 15 7 0\nadcCfg 2 1\nadcbufCfg -1 0 0 1 1\n"
        "profileCfg 0 77 7 0 53 0 0 60 1 256 10000 0 0 30\n"
        "chirpCfg 0 0 0 0 0 0 0 1\nchirpCfg 1 1 0 0 0 0 0 2\nchirpCfg 2 2 0 0 0 0 0 4\n"
        "frameCfg 0 2 64 0 40 1 0\n"
    )
    cfg = tmp_path / "p.cfg"
    cfg.write_text(profile)
    layout = tmp_path / "row.toml"
    lam2 = O.C / O.F0 / 2
    tx_x, rx_x = [0, 4 * lam2, 8 * lam2], [0, lam2, 2 * lam2, 3 * lam2]
    layout.write_text(
        'name = "row"\ndevice = "xwr18xx"\nunits = "m"\n'
        f"tx = {[[v, 0] for v in tx_x]}\nrx = {[[v, 0] for v in rx_x]}\n"
    )
    g = np.random.default_rng(13)

    def write(obj, name):
        x, _ = O.beats([obj], TX, RX, snr_db=25.0, rng=g, frames=2)
        d = FMCWData(np.round(x * _ERR[None, :, None, None] * 300), W, PAIRS, POS)
        return write_dca1000(tmp_path / name, d, n_tx=3)

    write(_object_at(5.0, 0.0), "reflector.bin")
    write(_object_at(9.0, 25.0), "scene.bin")
    out = tmp_path / "cal.json"
    assert main(["calibrate", "--data", str(tmp_path / "reflector.bin"), "--radar-config",
                 str(cfg), "--layout", str(layout), "--target-range", "5", "--out",
                 str(out)]) == 0
    printed = capsys.readouterr().out
    line = printed.strip().splitlines()[-1]
    assert line.startswith("compRangeBiasAndRxChanPhase") and "range bias" in printed
    cfg.write_text(profile + line + "\n")
    config = read_ti_config(cfg)
    assert len(config.channel_gain) == 12
    from radarloc.io import load_layout

    d = read_dca1000(tmp_path / "scene.bin", config=config, board=load_layout(layout))
    det = detect_mimo(d)
    assert abs(np.rad2deg(np.arcsin(det.u[0])) - 25.0) < 0.3
    assert d.range_bias == pytest.approx(config.range_bias)


def test_calibration_lines_are_checked(tmp_path):
    from radarloc.io import read_ti_config

    base = (
        "channelCfg 15 5 0\nadcCfg 2 1\nadcbufCfg -1 0 0 1 1\n"
        "profileCfg 0 77 7 6 60 0 0 60 1 64 2000 0 0 30\n"
        "chirpCfg 0 0 0 0 0 0 0 1\nchirpCfg 1 1 0 0 0 0 0 4\nframeCfg 0 1 3 0 40 1 0\n"
    )
    p = tmp_path / "p.cfg"
    for line, match in (
        ("compRangeBiasAndRxChanPhase 0.0 1 0 1 0", r"has 2 channel factors; expected TI's "
         r"table .*covering TX3\) or one per virtual channel of the capture \(2 chirps a loop "
         "x 4 receivers = 8"),
        ("compRangeBiasAndRxChanPhase 0.0 1 0 1", "has 4 values"),
        ("compRangeBiasAndRxChanPhase 0.0" + " 2 0" * 8, r"must lie in \[-1, 1\]"),
        ("compRangeBiasAndRxChanPhase 500" + " 1 0" * 8, "outside"),
        ("compRangeBiasAndRxChanPhase 0.0" + " 0 0" * 8, "virtual channel 0 is 0"),
    ):
        p.write_text(base + line + "\n")
        with pytest.raises(ValidationError, match=match):
            read_ti_config(p)
    p.write_text(base + "compRangeBiasAndRxChanPhase 0.02" + " 0.5 -0.5" * 8 + "\n")
    c = read_ti_config(p)
    assert c.range_bias == 0.02 and c.channel_gain == (0.5 - 0.5j,) * 8


# --- simulation and scenarios -----------------------------------------------------------


def test_fmcw_beat_of_moving_points_equals_the_oracle():
    from radarloc.simulation import Scatterers, Scene, Sensor, fmcw_beat

    sensors = [Sensor(tuple(p), role="tx") for p in TX] + [Sensor(tuple(p), role="rx") for p in RX]
    p0, vel = np.array([2.0, 8.0, 0.3]), np.array([0.5, -3.0, 0.0])
    scene = Scene(sensors, Scatterers.point(p0, velocity=vel), spreading="none")
    d = fmcw_beat(scene, W, pairs=PAIRS, chirp_interval=INTERVAL, chirp_offset=OFFSET)
    want, _ = O.beats([(p0, vel, 1.0)], TX, RX, snr_db=300.0, rng=0)
    # tau linear within each chirp against the exact path at every sample: the curvature of
    # |p(t) - antenna| over 25.6 us is below 1e-9 of a cycle
    np.testing.assert_allclose(d.samples, want, atol=1e-6)
    assert d.chirp_interval == INTERVAL
    with pytest.raises(ValidationError, match="moving scatterers need chirp_interval"):
        fmcw_beat(scene, W, pairs=PAIRS)


def test_scenario_names_a_board_and_moving_targets(tmp_path):
    from radarloc.io import load_scenario, simulate_scenario
    from radarloc.io.scenario import ScenarioError
    from radarloc.pipeline import Pipeline

    sc = load_scenario(EXAMPLE)
    assert len(sc.scene.sensors) == 6 and sc.pairs.shape == (8, 2)
    assert sc.chirp_interval == pytest.approx(120e-6)
    d = simulate_scenario(sc)
    objs = Pipeline(sc.pipeline).run(d)
    truth = dict(zip(sc.scene.scatterers.labels, sc.scene.scatterers.positions, strict=True))
    hs = 0.56
    real = objs.label == "real"
    for name, p in truth.items():
        k = int(np.argmin(np.linalg.norm(np.nan_to_num(objs.positions[real]) - p, axis=1)))
        got = objs.positions[real][k]
        assert abs(got[2] - p[2]) < 0.15, name
        v = objs.velocity[real][k]
        if name == "pedestrian":
            q = p + np.array([0, -1.4, 0]) * (O.LOOPS * 120e-6 / 2) - [0, 0, hs]
            want = -1.4 * q[1] / np.linalg.norm(q)
            assert abs(v - want) <= 3 * objs.velocity_std[real][k]
        else:
            assert abs(v) < 0.01
    text = EXAMPLE.read_text()
    p = tmp_path / "s.toml"
    for edit, match in (
        (("[radar]", "[[sensor]]\nposition_m = [0, 0, 1]\n\n[radar]"), "not both"),
        (("tx = [1, 3]", "tx = [1, 4]"), r"AWR1843BOOST has tx 1..3"),
        (('board = "AWR1843BOOST"', 'board = "AWR9999"'), "radar.board"),
        (("chirp_period_s = 60e-6", "chirp_period_s = 1e-6"), "shorter than a chirp"),
        (("chirp_period_s = 60e-6", ""), "chirp_period_s"),
    ):
        p.write_text(text.replace(*edit))
        with pytest.raises(ScenarioError, match=match):
            load_scenario(p)
    # the pedestrian moves, but plain sensors have no chirp timing
    lines = text.splitlines()
    start = lines.index("[radar]")
    body = lines[:start] + ["[[sensor]]", "position_m = [0.0, 0.0, 0.56]"] + lines[start + 5:]
    p.write_text("\n".join(body) + "\n")
    with pytest.raises(ScenarioError, match="a target moves"):
        load_scenario(p)


# --- elevation (a 2-D virtual array) ----------------------------------------------------


def test_elevation_on_the_aop_array_at_the_bound_and_fused_with_multipath(tmp_path):
    from radarloc.array import board
    from radarloc.io import read_dca1000, read_ti_config, write_dca1000
    from radarloc.pipeline import Pipeline

    b = board("IWR6843AOP")
    lam, hs = O.C / O.F0, 0.8
    tx, rx = b.positions(lam, origin=(0, 0, hs))
    pos = np.vstack([tx, rx])
    sign = np.tile(b.rx_sign, 3)  # two receivers' feeds turned by 180 degrees
    virt = (tx[:, None] + rx[None]).reshape(-1, 3)
    centre = virt.mean(axis=0) / 2
    g = np.random.default_rng(21)
    e = []
    for _ in range(30):  # free space: azimuth and elevation against their bounds
        az, el, r = np.deg2rad(g.uniform(-40, 40)), np.deg2rad(g.uniform(-20, 20)), g.uniform(4, 15)
        d = np.array([np.sin(az) * np.cos(el), np.cos(az) * np.cos(el), np.sin(el)])
        x, _ = O.beats([(centre + r * d, 1.5 * d, 1.0)], tx, rx, snr_db=0.0, rng=g)
        data = FMCWData(x * sign[None, :, None, None], W, PAIRS, pos, chirp_interval=INTERVAL,
                        chirp_offset=OFFSET, channel_gain=sign)
        det = detect_mimo(data)
        e.append((det.u[0] - d[0], det.w[0] - d[2], det.u_std[0], det.w_std[0]))
    e = np.array(e)
    for k in (0, 1):
        assert np.sqrt(np.mean(e[:, k] ** 2)) < 1.5 * np.sqrt(np.mean(e[:, k + 2] ** 2))
    # over the ground: the direct echo's elevation fused with the multipath height
    for _ in range(4):
        r, az, h = g.uniform(4, 12), np.deg2rad(g.uniform(-30, 30)), g.uniform(0.2, 2.2)
        p0 = np.array([r * np.sin(az), r * np.cos(az), h])
        x, _ = O.beats([(p0, np.zeros(3), 1.0)], tx, rx, snr_db=20.0, rng=g, rho=-0.6)
        data = FMCWData(x * sign[None, :, None, None], W, PAIRS, pos, chirp_interval=INTERVAL,
                        chirp_offset=OFFSET, channel_gain=sign)
        objs = Pipeline(sensor_height=hs).run(data)
        real = objs.reported()
        assert len(real) == 1 and real.source[0] == "height:exact+elevation"
        assert abs(real.positions[0, 2] - h) <= 3 * np.sqrt(real.covariance[0, 2, 2])
        assert abs(real.positions[0, 2] - h) < 0.05
    # the reader turns the board's feeds back (its rx_sign) as part of the calibration
    cfg = tmp_path / "p.cfg"
    cfg.write_text(
        "channelCfg 15 7 0\nadcCfg 2 1\nadcbufCfg -1 0 0 1 1\n"
        "profileCfg 0 77 7 0 53 0 0 60 1 256 10000 0 0 30\n"
        "chirpCfg 0 0 0 0 0 0 0 1\nchirpCfg 1 1 0 0 0 0 0 2\nchirpCfg 2 2 0 0 0 0 0 4\n"
        "frameCfg 0 2 4 0 40 1 0\n"
    )
    small = FMCWData(np.zeros((1, 12, 4, 256), complex) + 1, FMCW(
        carrier=O.F0, bandwidth=O.SLOPE * O.N / O.FS, chirp_duration=O.N / O.FS,
        samples_per_chirp=O.N, sample_rate=O.FS, chirps_per_frame=4), PAIRS, POS)
    write_dca1000(tmp_path / "c.bin", small, n_tx=3, device="xwr68xx")
    read = read_dca1000(tmp_path / "c.bin", config=read_ti_config(cfg), board="IWR6843AOP",
                        device="xwr68xx")
    np.testing.assert_array_equal(read.channel_gain, sign)
