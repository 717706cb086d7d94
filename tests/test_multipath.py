"""Multipath height (Laribi 2017): geometry, round trips, both finders, traversability."""

import numpy as np
import pytest

from radarloc import ValidationError
from radarloc.multipath import (
    calibrate_sensor_height,
    detect_targets,
    echo_ranges,
    exact_height,
    fit_multipath,
    ground_distance,
    height_finder,
    indirect_length,
    paper_height,
    paper_height_finder,
    traversability,
)
from radarloc.multipath.laribi import integrate_frames
from radarloc.reproduce import laribi_table1
from radarloc.results import HeightStatus
from radarloc.simulation import (
    AntennaPattern,
    GroundPlane,
    Scatterers,
    Scene,
    Sensor,
    echo_paths,
    fmcw_beat,
)
from radarloc.spectral import (
    adaptive_threshold,
    find_peaks,
    parabolic_interpolation,
    range_profile,
)
from radarloc.waveform import FMCW

HS = 0.56


def radar(**kw):
    opts = dict(carrier=77e9, bandwidth=3e9, chirp_duration=64e-6, samples_per_chirp=256,
                sample_rate=4e6)
    opts.update(kw)
    return FMCW(**opts)


def scene_at(d, h, *, hs=HS, rho=-0.4, extra=None):
    pts = Scatterers.point((0.0, d, h), rcs=10.0)
    if extra is not None:
        pts = pts + extra
    return Scene([Sensor((0, 0, hs), pattern=AntennaPattern("gaussian", np.deg2rad(60)))],
                 pts, ground=GroundPlane(coefficient=rho))


def test_echo_ranges_match_the_simulators_paths():
    for d, h in ((2.0, 1.44), (5.0, 0.29), (3.0, 0.1)):
        e = echo_paths(scene_at(d, h))
        np.testing.assert_allclose(echo_ranges(d, h, HS), e.lengths[0, 0, [0, 1, 3]] / 2,
                                   rtol=1e-14)


@pytest.mark.parametrize("h", [0.0, 0.1, 0.56, 0.9, 1.44, 3.0])
@pytest.mark.parametrize("d", [1.0, 2.0, 5.0, 40.0])
def test_exact_height_inverts_the_geometry(d, h):
    ab, _, acb = echo_ranges(d, h, HS)
    np.testing.assert_allclose(exact_height(ab, acb, HS), h, atol=1e-12)
    np.testing.assert_allclose(ground_distance(ab, h, HS), d, rtol=1e-10)
    if h > 0:
        np.testing.assert_allclose(calibrate_sensor_height(ab, acb, h), HS, rtol=1e-10)


def test_paper_eq6_is_the_far_field_limit_and_underestimates_near():
    h = 1.44
    rel = []
    for d in (2.0, 5.0, 20.0, 200.0):
        ab, _, acb = echo_ranges(d, h, HS)
        rel.append(abs(paper_height(ab, acb, HS) - h) / h)
    assert rel == sorted(rel, reverse=True) and rel[-1] < 1e-4 and rel[0] > 0.1
    ab, mid, acb = echo_ranges(2.0, 1.44, HS)
    assert paper_height(ab, acb, HS) < 1.44
    # the echo kind fixes the scale of the observed offset
    np.testing.assert_allclose(indirect_length(ab, mid, echo="mixed"), acb, rtol=1e-14)
    np.testing.assert_allclose(indirect_length(ab, acb, echo="double"), acb, rtol=1e-14)
    with pytest.raises(ValidationError, match="echo"):
        indirect_length(ab, mid, echo="triple")


@pytest.mark.parametrize("complex_beat", [True, False])
@pytest.mark.parametrize(("d", "h"), [(2.0, 1.44), (5.0, 0.29), (3.0, 0.2), (4.0, 0.9)])
def test_exact_finder_noise_free_round_trip_within_1_mm(d, h, complex_beat):
    w = radar(complex_beat=complex_beat, sample_rate=4e6 if complex_beat else 8e6,
              samples_per_chirp=256 if complex_beat else 512)
    data = fmcw_beat(scene_at(d, h), w)
    r = height_finder(data.samples[:, 0], w, sensor_height=HS)
    assert len(r) == 1 and r.reason()[0] == "ok"
    assert abs(r.height[0] - h) < 1e-3
    np.testing.assert_allclose(r.ground_distance[0], d, atol=1e-3)


def test_paper_finder_shows_the_approximation_and_never_crashes():
    w = radar()
    near = paper_height_finder(fmcw_beat(scene_at(1.8, 1.44), w).samples[:, 0], w,
                               sensor_height=HS)
    far = paper_height_finder(fmcw_beat(scene_at(5.0, 0.6), w).samples[:, 0], w,
                              sensor_height=HS)
    err_near = abs(near.height[np.nanargmin(abs(near.direct - 2.0))] - 1.44)
    err_far = abs(far.height[np.nanargmin(abs(far.direct - 5.0))] - 0.6)
    assert err_near > 0.1 > 0.03 > err_far
    # no ground: no indirect echo -> status says so, height NaN, no exception
    w = radar()
    lone = Scene([Sensor((0, 0, HS))], Scatterers.point((0, 3.0, 0.9)))
    res = paper_height_finder(fmcw_beat(lone, w, snr_db=20, rng=1).samples[:, 0], w,
                              sensor_height=HS)
    assert len(res) >= 1
    k = int(np.nanargmin(abs(res.direct - 3.0)))
    assert res.status[k] == HeightStatus.NO_INDIRECT and np.isnan(res.height[k])
    # pure noise: no sub-band, empty result
    x = np.random.default_rng(0).standard_normal((4, 256)) * (1 + 0j)
    assert len(paper_height_finder(x, w, sensor_height=HS)) == 0
    assert len(height_finder(x, w, sensor_height=HS)) == 0


def test_several_targets_below_and_above_the_sensor_unknown_ground():
    w = radar()
    second = Scatterers.point((0.5, 7.0, 0.25), rcs=10.0)  # below the sensor
    for ground in (GroundPlane(coefficient=-0.9), GroundPlane(permittivity=4 - 0.3j)):
        scene = Scene([Sensor((0, 0, HS))],
                      Scatterers.point((0.0, 3.0, 1.2), rcs=10.0) + second, ground=ground)
        # the 7 m target is 14 dB below the 3 m one: 256 frames give it ~30 dB per sample
        data = fmcw_beat(scene, w, frames=256, snr_db=20.0, rng=3)
        r = height_finder(data.samples[:, 0], w, sensor_height=HS)
        assert len(r) == 2
        err = np.abs(r.height - [1.2, 0.25])
        assert (err < 0.02).all() and (err < 4 * r.height_std).all(), (err, r.height_std)


def test_sensor_height_calibration_from_a_reference_target():
    w = radar()
    data = fmcw_beat(scene_at(3.0, 0.9, hs=0.47), w, frames=16, snr_db=20, rng=5)
    # the fitted echo ranges do not depend on the assumed sensor height
    r = height_finder(data.samples[:, 0], w, sensor_height=1.0)
    hs = calibrate_sensor_height(r.direct[0], r.indirect[0], 0.9)
    assert abs(hs - 0.47) < 2e-3
    with pytest.raises(ValidationError, match="target_height"):
        calibrate_sensor_height(3.0, 3.1, 0.0)


def test_reported_height_std_matches_monte_carlo():
    # 120 independent estimates at a low SNR: the spread of the errors is what the fit says
    # (the sample std of 120 has a relative spread of ~6.5 %, so 0.8-1.25 is a 3-sigma band)
    w = radar()
    scene = scene_at(4.0, 0.6)
    errs, stds = [], []
    gen = np.random.default_rng(8)
    for _ in range(120):
        data = fmcw_beat(scene, w, frames=1, snr_db=5.0, rng=gen)
        r = fit_multipath(data.samples[0, 0, 0], w, sensor_height=HS,
                          direct_guess=[echo_ranges(*np.sqrt([4.0**2 - 0.04**2]), 0.6, HS)[0]])
        if r.status[0] == HeightStatus.OK:  # (unresolved ones say their sigma is infinite)
            errs.append(r.height[0] - 0.6)
            stds.append(r.height_std[0])
    assert len(errs) >= 110
    ratio = np.std(errs) / np.sqrt(np.mean(np.square(stds)))
    assert 0.8 < ratio < 1.25, ratio


def test_traversability_labels_and_probabilities():
    t = traversability([0.05, 0.14, 1.0, 2.5, np.nan], [0.01, 0.02, 0.1, 0.05, 0.1],
                       ground_clearance=0.15, vehicle_height=2.0)
    assert t.label.tolist() == ["drive_over", "obstacle", "obstacle", "drive_under", "unknown"]
    total = t.p_over + t.p_under + t.p_obstacle
    np.testing.assert_allclose(total[:4], 1.0)
    assert 0.5 < t.p_over[1] < 0.95  # 0.14 +- 0.02 under 0.15: likely, not safe enough
    exact = traversability(0.1, 0.0, ground_clearance=0.15, vehicle_height=2.0)
    assert exact.label == "drive_over" and exact.p_over == 1.0
    # oracle: each object on its own, the normal CDF from math.erf; zero sigma (exact
    # heights, also exactly on a limit), NaN heights and sigmas
    import math

    g = np.random.default_rng(2)
    h = np.r_[g.uniform(-0.2, 3.0, 40), 0.15, 2.0, 0.15, 2.0, np.nan, 1.0]
    sd = np.r_[g.choice([0.0, 0.01, 0.2], 40), 0.0, 0.0, 0.05, 0.05, 0.1, np.nan]
    t = traversability(h, sd, ground_clearance=0.15, vehicle_height=2.0)
    for i in range(h.size):
        if not (np.isfinite(h[i]) and np.isfinite(sd[i])):
            assert t.label[i] == "unknown" and np.isnan(t.p_over[i]) and np.isnan(t.p_obstacle[i])
            continue
        if sd[i] > 0:
            phi = lambda z: 0.5 * (1.0 + math.erf(z / math.sqrt(2.0)))  # noqa: E731
            po, pu = phi((0.15 - h[i]) / sd[i]), phi((h[i] - 2.0) / sd[i])
        else:
            po, pu = float(h[i] < 0.15), float(h[i] > 2.0)
        assert abs(t.p_over[i] - po) < 1e-12 and abs(t.p_under[i] - pu) < 1e-12, i
        assert abs(t.p_obstacle[i] - min(max(1 - po - pu, 0.0), 1.0)) < 1e-12
        want = "drive_under" if pu >= 0.95 else ("drive_over" if po >= 0.95 else "obstacle")
        assert t.label[i] == want, i
    with pytest.raises(ValidationError, match="vehicle_height"):
        traversability(0.1, 0.01, ground_clearance=2.0, vehicle_height=1.0)
    with pytest.raises(ValidationError, match="confidence"):
        traversability(0.1, 0.01, ground_clearance=0.1, vehicle_height=1.0, confidence=1.2)


def test_finders_reject_bad_input():
    w = radar()
    with pytest.raises(ValidationError, match="sensor_height"):
        height_finder(np.ones((2, 256), complex), w, sensor_height=0.0)
    with pytest.raises(ValidationError, match="per chirp"):
        height_finder(np.ones((2, 100), complex), w, sensor_height=0.5)
    with pytest.raises(ValidationError, match="finite"):
        paper_height_finder(np.full((2, 256), np.nan), w, sensor_height=0.5)
    with pytest.raises(ValidationError, match="echo"):
        paper_height_finder(np.ones((2, 256), complex), w, sensor_height=0.5, echo="late")
    with pytest.raises(ValidationError, match="FMCW"):
        height_finder(np.ones((2, 256), complex), "77 GHz", sensor_height=0.5)


def _detect_from_blocks(x, w, *, min_range=0.4, pfa=1e-4, max_spread=1.0, dyn=30.0):
    """detect_targets written with the public building blocks (its definition)."""
    xs = np.asarray(x) / np.abs(x).max()
    m = 4 * xs.shape[-1]
    spec = np.abs(range_profile(xs, window="hann", n_fft=m)) ** 2
    ranges = w.range_axis(m)
    if not w.complex_beat:
        spec = spec[: m // 2 + 1]
    spec = np.where(ranges >= min_range, spec, 0.0)
    cells = spec[::4][spec[::4] > 0]
    thr = max(float(adaptive_threshold(cells, pfa=pfa)[0]), spec.max() * 10 ** (-dyn / 10))
    idx, found = find_peaks(spec, min(64, spec.size // 3), circular=False, threshold=thr)
    idx = np.sort(idx[found])
    if idx.size == 0:
        return np.zeros(0)
    pos, _ = parabolic_interpolation(spec, idx[None, :], log=True, circular=False)
    r = np.interp(pos[0], np.arange(ranges.size), ranges)
    groups = [[0]]
    for i in range(1, r.size):
        if r[i] - r[groups[-1][0]] <= max_spread:
            groups[-1].append(i)
        else:
            groups.append([i])
    return np.array([r[g[int(np.argmax(spec[idx[g]]))]] for g in groups])


@pytest.mark.parametrize("complex_beat", [True, False])
def test_detect_targets_is_its_building_blocks_and_height_finder_their_chain(complex_beat):
    # oracle: the fused detector against the public profile / threshold / peak / parabola
    # functions it stands for, over random scenes of 1-4 targets (some within a spread of
    # each other); and height_finder against detect_targets + fit_multipath
    w = radar(complex_beat=complex_beat)
    rng = np.random.default_rng(11)
    for _ in range(12):
        pts = None
        for _ in range(int(rng.integers(1, 5))):
            p = Scatterers.point((0.0, float(rng.uniform(1.0, 9.0)), float(rng.uniform(0.1, 2.5))))
            pts = p if pts is None else pts + p
        data = fmcw_beat(Scene([Sensor((0, 0, HS))], pts, ground=GroundPlane()), w, frames=2,
                         snr_db=float(rng.uniform(5, 30)), rng=int(rng.integers(1 << 30)))
        x = integrate_frames(data.samples[:, 0])
        got = detect_targets(x, w)
        np.testing.assert_allclose(got, _detect_from_blocks(x, w), rtol=1e-12)
        chained = fit_multipath(x, w, sensor_height=HS, direct_guess=got)
        found = height_finder(data.samples[:, 0], w, sensor_height=HS)
        for name in ("direct", "indirect", "height", "height_std", "amplitudes", "status"):
            np.testing.assert_allclose(getattr(found, name), getattr(chained, name),
                                       rtol=1e-9, err_msg=name)


def test_detect_targets_rejects_bad_input():
    w = radar()
    x = np.ones(256, complex)
    with pytest.raises(ValidationError, match="1-D"):
        detect_targets(np.ones((2, 256), complex), w)
    with pytest.raises(ValidationError, match="finite"):
        detect_targets(np.full(256, np.nan), w)
    with pytest.raises(ValidationError, match="pfa"):
        detect_targets(x, w, pfa=2.0)
    with pytest.raises(ValidationError, match="min_range"):
        detect_targets(x, w, min_range="near")
    with pytest.raises(ValidationError, match="FMCW"):
        detect_targets(x, "77 GHz")
    with pytest.raises(ValidationError, match="pfa"):
        height_finder(np.ones((2, 256), complex), w, sensor_height=0.5, pfa=0.0)


def test_table1_reproduction_bars():
    # Issue 5 bars on the full Laribi 2017 grid (2 estimates a cell here; `radarloc reproduce
    # laribi-table1` runs 10): exact <= 0.05 m everywhere; the paper's eq 6 degrades at
    # short range and large height, as Laribi 2017's Table 1 does.
    res = laribi_table1(estimates=2, rng=0)
    assert res.snr_db_at_5m == pytest.approx(22.7, abs=0.05)
    assert np.nanmax(res.exact_rms) <= 0.05 and res.exact_missing.sum() == 0
    assert (np.abs(res.exact_method) <= res.exact_rms + 1e-12).all()
    paper = res.paper_method  # signed h - h_m, as Laribi 2017: eq 6 reads low, so positive
    assert paper[-1, -1] > 0.1  # 2 m, 1.44 m
    assert paper[-1, -1] > paper[0, -1] and paper[-1, -1] > paper[-1, 0]
    assert "radarloc exact" in res.format()


def test_a_lone_echo_has_its_range_and_no_height():
    # one echo and no ground paths (free space, or a scene that is not flat ground): the
    # beats from tests/tdm_oracle.py's geometry, not radarloc.simulation. The three-echo
    # model would call it a mixed path, a few millimetres to centimetres off, with a height
    # of tens of centimetres and status ok; the data show no ground path: no height
    import tdm_oracle as O

    w = FMCW(carrier=O.F0, bandwidth=O.SLOPE * O.N / O.FS, chirp_duration=O.N / O.FS,
             samples_per_chirp=O.N, sample_rate=O.FS, chirps_per_frame=O.LOOPS)
    ant = np.array([[0.0, 0.0, 1.0]])
    g = np.random.default_rng(5)
    for r, snr in ((3.0, 20.0), (6.0, 40.0), (10.0, 0.0), (14.0, 20.0)):
        x, _ = O.beats([((0, r, 1.0), (0, 0, 0), 1.0)], ant, ant, snr_db=snr, rng=g)
        res = height_finder(x[0, 0], w, sensor_height=1.0)
        assert len(res.direct) == 1
        assert abs(res.direct[0] - r) < 0.01 * w.range_resolution
        assert np.isnan(res.height[0]) and res.height_std[0] == np.inf
        assert res.status[0] == HeightStatus.NO_INDIRECT
        assert res.ground_distance[0] == res.direct[0]  # the slant range, said so
        trav = traversability(res.height, res.height_std, ground_clearance=0.15, vehicle_height=2.0)
        assert trav.label[0] == "unknown"
    # with its ground paths (reflection -0.7), the same echo has its height
    x, _ = O.beats([((0, 6.0, 1.3), (0, 0, 0), 1.0)], ant, ant, snr_db=20.0, rng=g, rho=-0.7)
    res = height_finder(x[0, 0], w, sensor_height=1.0)
    assert res.status[0] == HeightStatus.OK and abs(res.height[0] - 1.3) < 0.02
