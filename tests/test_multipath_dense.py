"""Several objects close in range, on samples from an independent generator.

The bar (issue 23): two objects 0.3 m or more apart at 20 dB are found as two, and where
the data cannot separate them the finder says so (``unresolved``, a widened sigma, never
``drive_under``). The trial counts here are small for the test's run time; the docs
(docs/multipath.md) state the figures measured on thousands of trials.
"""

import numpy as np
import pytest

import fmcw_oracle as oracle
from radarloc.data import FMCWData
from radarloc.multipath import height_finder, traversability
from radarloc.pipeline import Pipeline
from radarloc.results import HeightResult, HeightStatus
from radarloc.waveform import FMCW

RADAR = FMCW(carrier=oracle.F0, bandwidth=oracle.BANDWIDTH, chirp_duration=oracle.CHIRP,
             samples_per_chirp=oracle.N, sample_rate=oracle.FS)


def two_objects(gap, trials, seed):
    """Trials of two objects ``gap`` apart in ground range, the second 0-6 dB weaker."""
    rng = np.random.default_rng(seed)
    for _ in range(trials):
        d1, h1, h2 = rng.uniform(3, 10), rng.uniform(0.1, 2.5), rng.uniform(0.1, 2.5)
        a2 = 10 ** (-rng.uniform(0, 6) / 20)
        truth = np.array([[d1, h1], [d1 + gap, h2]])
        yield truth, oracle.beat([(d1, h1, 1.0), (d1 + gap, h2, a2)], 20.0, rng)


def z_scores(res, truth):
    """|height error| / sigma of each output against its nearest true object."""
    out = []
    for k in range(len(res)):
        j = np.argmin(np.abs(truth[:, 0] - res.ground_distance[k])
                      + np.abs(truth[:, 1] - res.height[k]))
        err = abs(res.height[k] - truth[j, 1])
        out.append(err / res.height_std[k] if res.height_std[k] > 0 else np.inf * (err > 0))
    return np.array(out)


@pytest.mark.parametrize("gap, found_min", [(0.3, 0.8), (1.0, 0.9)])
def test_two_close_objects_are_found_or_said_to_be_unresolved(gap, found_min):
    found = bad = outputs = 0
    trials = 30
    for truth, x in two_objects(gap, trials, seed=int(gap * 10)):
        res = height_finder(x, RADAR, sensor_height=oracle.HS)
        ok = res.status == HeightStatus.OK
        hits = [((np.abs(res.ground_distance - d) < 0.15) & (np.abs(res.height - h) < 0.1)
                 & ok).any() for d, h in truth]
        found += all(hits)
        # a height is vouched for only where the echoes fit a point above the ground
        assert np.isfinite(res.ground_distance[ok]).all(), res
        z = z_scores(res, truth)
        outputs += z.size
        bad += int((z > 5).sum())
        # never a clean, confident drive_under over a true obstacle that went missing
        lab = traversability(
            res.height, res.height_std, ground_clearance=0.18, vehicle_height=2.1
        ).label
        for (d, h), hit in zip(truth, hits, strict=True):
            near = np.abs(res.ground_distance - d) < 0.5
            if h < 2.1 and not hit and near.any():
                assert not (lab[near] == "drive_under").all(), (truth, res.height)
    assert found >= found_min * trials
    assert bad <= 0.02 * outputs


def test_blended_peaks_far_from_their_echoes_are_still_taken_apart():
    # two objects whose six echoes make two peaks, each a cell or more from the echoes
    # under it (direct echoes 6.673 m and 6.973 m): the search's first starts miss both
    rng = np.random.default_rng(3)
    objects = [(6.6725, 0.531, 1.0), (6.9534, 1.076, 0.83)]
    for _ in range(4):
        x = oracle.beat(objects, 20.0, rng)
        res = height_finder(x, RADAR, sensor_height=oracle.HS)
        for d, h, _a in objects:
            hit = ((np.abs(res.ground_distance - d) < 0.15) & (np.abs(res.height - h) < 0.1)
                   & (res.status == HeightStatus.OK))
            assert hit.any(), (res.ground_distance, res.height, res.reason())


def test_echoes_another_object_can_explain_widen_the_sigma():
    # a low object whose direct echo lies on a tall one's mixed echo: its echoes fit as
    # well one role along (the direct on the tall one's mixed, a spread twice as large);
    # whichever the fit picks, the sigma must cover the truth
    rng = np.random.default_rng(4)
    truth = np.array([[9.3215, 1.996], [9.6215, 0.560]])
    for _ in range(4):
        x = oracle.beat([(9.3215, 1.996, 1.0), (9.6215, 0.560, 0.76)], 20.0, rng)
        res = height_finder(x, RADAR, sensor_height=oracle.HS)
        assert (z_scores(res, truth) <= 5).all(), (res.height, res.height_std)


def test_an_obstacle_beside_a_beam_is_not_hidden_by_it():
    # the report that motivated the finder: objects 2.30 m and 0.38 m high a short way
    # apart came back as one at 6.3 m, labelled drive_under, the obstacle gone
    rng = np.random.default_rng(7)
    for _ in range(10):
        x = oracle.beat([(6.0, 2.30, 1.0), (6.3, 0.38, 0.8)], 20.0, rng)
        res = height_finder(x, RADAR, sensor_height=oracle.HS)
        lab = traversability(
            res.height, res.height_std, ground_clearance=0.18, vehicle_height=2.1
        ).label
        low = (np.abs(res.height - 0.38) < 0.15) & (res.status == HeightStatus.OK)
        assert low.any() or "drive_under" not in lab, (res.height, res.height_std, lab)


def test_one_object_is_one_object_at_low_snr():
    rng = np.random.default_rng(3)
    extra = bad = 0
    for _ in range(40):
        d, h = rng.uniform(2, 12), rng.uniform(0.1, 2.5)
        res = height_finder(oracle.beat([(d, h, 1.0)], 10.0, rng), RADAR,
                            sensor_height=oracle.HS)
        near = np.abs(res.ground_distance - d) < 1.0
        extra += int(near.sum()) - 1
        bad += int((z_scores(res, np.array([[d, h]]))[near] > 5).sum())
    assert extra <= 1 and bad == 0


def test_unresolved_heights_are_ambiguous_and_of_unknown_traversability(monkeypatch):
    import radarloc.pipeline as pipeline

    def finder(x, w, *, sensor_height, budget=None):
        n = 2
        return HeightResult(
            direct=np.array([6.0, 6.3]), indirect=np.array([6.4, 6.5]),
            height=np.array([3.0, 3.1]), ground_distance=np.array([6.0, 6.3]),
            height_std=np.array([0.01, 0.01]), amplitudes=np.ones((n, 3), complex),
            status=np.array([HeightStatus.UNRESOLVED, HeightStatus.OK]),
            method="stub",
        )

    monkeypatch.setattr(pipeline, "height_finder", finder)
    x = oracle.beat([(6.0, 3.0, 1.0)], 20.0, np.random.default_rng(0))
    data = FMCWData(
        samples=x[None, None, None, :],
        waveform=RADAR,
        positions=np.array([[0.0, 0.0, oracle.HS]]),
        pairs=np.array([[0, 0]]),
    )
    objs = Pipeline().run(data)
    assert objs.label.tolist() == ["ambiguous", "real"]
    assert objs.traversable.tolist() == ["unknown", "drive_under"]


@pytest.mark.parametrize("snr, cells", [(30.0, (2.1, 2.9)), (10.0, (0.5, 1.9))])
def test_close_echoes_get_a_sigma_that_matches_their_errors(snr, cells):
    # one object whose echoes lie within three cells: its sigma comes from the cost's
    # profile along the spread; over 40 objects the errors divided by it have an RMS near
    # one (0.3-1.5: the Gauss-Newton sigma adds to it), none beyond 5, and from two cells
    # up it falls with the noise (the grid's width gave 0.0056 m a metre of range)
    rng = np.random.default_rng(int(snr))
    z, ratio = [], []
    for _ in range(40):
        d, c = rng.uniform(3, 12), rng.uniform(*cells)
        h = c * RADAR.range_resolution * d / (2 * oracle.HS)
        res = height_finder(oracle.beat([(d, h, 1.0)], snr, rng), RADAR, sensor_height=oracle.HS)
        k = int(np.argmin(np.abs(res.ground_distance - d)))
        if res.status[k] != HeightStatus.OK:  # (merged echoes at 10 dB: no height given)
            continue
        z.append((res.height[k] - h) / res.height_std[k])
        ratio.append(res.height_std[k] / (0.0056 * d))
    z = np.array(z)
    assert z.size >= 30
    assert 0.3 <= np.sqrt(np.mean(z**2)) <= 1.5 and np.abs(z).max() <= 5, z
    if cells[0] >= 2:
        assert np.median(ratio) < 0.3, ratio
