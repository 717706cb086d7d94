"""Real frames recorded by others (../shared/data/real/, its README says what each is).

OpenRadar's IWR1443BOOST frame of a room with people walking (Apache-2.0, PreSenseRadar/
OpenRadar's data folder): 128 loops x (TX1, TX3) x 4 RX x 128 samples, stored as uint16
components. It is packed here into a DCA1000 capture in the xwr14xx layout with a profile
of its parameters, as a user with such a frame would, and run through the whole chain.
No ground truth: what needs none is tested.
"""

from pathlib import Path

import numpy as np
import pytest

import tdm_oracle as O
from radarloc.array import detect_mimo
from radarloc.io import read_dca1000, read_ti_config
from radarloc.pipeline import Pipeline
from test_ti_profiles import _pack

FRAME = Path(__file__).resolve().parents[2] / "shared" / "data" / "real" / "openradar"
PROFILE = """\
dfeDataOutputMode 1
channelCfg 15 5 0
adcCfg 2 1
adcbufCfg 0 1 0 1
profileCfg 0 77 30 7 62 0 0 60.012 1 128 2500 0 0 30
chirpCfg 0 0 0 0 0 0 0 1
chirpCfg 1 1 0 0 0 0 0 4
frameCfg 0 1 128 0 100 1 0
"""


#: The profile's sweep for tests/tdm_oracle.py: frequency at the first sample (77 GHz + the
#: slope over the 7 us ADC start), slope, sample rate, samples, loops, chirp interval (idle
#: 30 us + ramp end 62 us).
SWEEP = (77e9 + 60.012e12 * 7e-6, 60.012e12, 2.5e6, 128, 128, 92e-6)


def _frame() -> np.ndarray:
    """The room's frame as a capture holds it: (1, loops, tx, rx, samples), ADC counts."""
    path = FRAME / "doppler_example_1.npy"
    if not path.is_file():
        pytest.skip(f"{path} is not here (the shared real data)")
    raw = np.load(path)
    parts = [np.where(c > 32767, c - 65536, c) for c in (raw.real, raw.imag)]
    return (parts[0] + 1j * parts[1]).reshape(128, 2, 4, 128)[None]


def _capture(x: np.ndarray, where: Path):
    """``x`` (frames, loops, tx, rx, samples) packed as a DCA1000 capture and read back."""
    (where / "p.cfg").write_text(PROFILE)
    (where / "c.bin").write_bytes(_pack(np.rint(x.real) + 1j * np.rint(x.imag), interleaved=True,
                                        swap=True))
    cfg = read_ti_config(where / "p.cfg")
    return read_dca1000(where / "c.bin", config=cfg, board="IWR1443BOOST", origin=(0, 0, 1.0))


@pytest.fixture(scope="module")
def room(tmp_path_factory):
    return _capture(_frame(), tmp_path_factory.mktemp("room"))


def _echo(data, r: float, deg: float, v: float, amplitude: float) -> np.ndarray:
    """An echo of a point at slant range ``r``, azimuth ``deg`` at the radar's height,
    receding at ``v`` m/s, from tests/tdm_oracle.py (radarloc's simulation not used), in
    the capture's (1, loops, tx, rx, samples) layout, on the capture's antenna positions.
    """
    pos = np.asarray(data.positions)
    tx, rx = pos[:2], pos[2:]
    centre = 0.5 * (tx[:, None, :] + rx[None, :, :]).reshape(-1, 3).mean(axis=0)
    u = np.array([np.sin(np.radians(deg)), np.cos(np.radians(deg)), 0.0])
    x, _ = O.beats([(centre + r * u, v * u, amplitude)], tx, rx, snr_db=None, profile=SWEEP)
    return x.reshape(1, 2, 4, 128, 128).transpose(0, 3, 1, 2, 4)


def test_nothing_is_reported_from_the_leakage_region(room):
    objs = Pipeline(sensor_height=1.0).run(room)
    cell = room.waveform.range_resolution
    top = room.waveform.max_range
    rng = np.sqrt(np.nansum(objs.positions**2, axis=1))
    real = objs.label == "real"
    assert real.any()
    assert not (real & (rng < 2 * cell)).any(), rng[real]
    assert not (real & (rng > top - 2 * cell)).any(), rng[real]  # DC's wrap-around


def test_the_walkers_are_detected_with_their_doppler(room):
    det = detect_mimo(room)
    near = (np.abs(det.range - 2.95) < 0.15) & (np.abs(det.velocity) > 0.3)
    # several people walking at about 3 m, towards and away (the frame's README)
    assert near.sum() >= 3 and (det.velocity[near] > 0).any() and (det.velocity[near] < 0).any()


def test_the_walkers_are_objects_not_images_of_a_still_one(room):
    # a ground image moves as its object does: the people walking at about 3 m
    # (+-0.5-0.8 m/s) are objects of their own, each with its velocity, whatever height
    # a still echo nearer by is fitted with
    objs = Pipeline(sensor_height=1.0).run(room)
    walk = (np.abs(objs.slant_range - 2.95) < 0.15) & (np.abs(objs.velocity) > 0.3)
    assert walk.sum() >= 3
    assert (objs.label[walk] == "real").all(), objs.label[walk]
    ghosts = objs.label == "ghost"
    assert not (np.abs(objs.velocity[ghosts]) > 0.3).any()  # (still objects' images only)
    # an object without a height is at its slant range: y from the range and x alone
    none = np.isnan(objs.positions[:, 2]) & (objs.label == "real")
    assert none.any()
    flat = np.hypot(objs.positions[none, 0], objs.positions[none, 1])
    np.testing.assert_allclose(flat, objs.slant_range[none], atol=0.03)


def test_an_echo_added_to_the_real_frame_is_found_and_nothing_else_moves(room, tmp_path):
    x = _frame()
    noise = np.sqrt(np.median(np.abs(np.fft.fft(x[0, :, 0, 0], axis=-1)) ** 2) / 128)
    r, deg, v = 4.1, 25.0, 1.3  # away from the room's echoes; receding
    added = _capture(x + _echo(room, r, deg, v, noise), tmp_path)
    before, after = detect_mimo(room), detect_mimo(added)
    cell = room.waveform.range_resolution
    v_bin = room.waveform.wavelength / (2 * 128 * room.chirp_interval)
    new = (np.abs(after.range - r) < cell) & (np.abs(after.velocity - v) < v_bin)
    assert new.sum() == 1, (after.range, after.velocity)
    j = int(np.argmax(new))
    assert abs(np.degrees(np.arcsin(after.u[j])) - deg) < 2.0
    # every detection of the frame is still there, where it was, and nothing else is new
    for i in range(len(before)):
        near = (np.abs(after.range - before.range[i]) < 0.5 * cell) & (
            np.abs(after.velocity - before.velocity[i]) < 0.5 * v_bin)
        assert near.any(), (before.range[i], before.velocity[i])
    assert len(after) <= len(before) + 1 + 2  # (the echo's own sidelobes at most)
    # and through the whole chain: one object more, where the echo was put
    objs = Pipeline(sensor_height=1.0, frame_budget=1.0).run(added)
    hit = (np.abs(objs.slant_range - r) < cell) & (np.abs(objs.velocity - v) < v_bin)
    assert hit.sum() == 1 and objs.label[hit][0] == "real"
    np.testing.assert_allclose(objs.positions[hit, 0], r * np.sin(np.radians(deg)), atol=0.1)
    # a point with no ground paths has no multipath height (its range walk over the frame
    # is not two echoes): z unknown, y its slant range less x
    assert np.isnan(objs.positions[hit, 2]).all() and objs.traversable[hit][0] == "unknown"
    np.testing.assert_allclose(objs.positions[hit, 1], r * np.cos(np.radians(deg)), atol=0.05)


def test_a_frame_budget_bounds_the_search_and_says_what_it_left(room):
    import time

    full = Pipeline(sensor_height=1.0).run(room)
    pipe = Pipeline(sensor_height=1.0, frame_budget=0.02)
    t = time.perf_counter()
    cut = pipe.run(room)
    spent = time.perf_counter() - t
    assert cut.details["out_of_budget"] and not full.details["out_of_budget"]
    assert spent < 0.5 * 1.5 or spent < 10 * 0.02  # (a loose bound: a busy machine)
    # the detections are all there; what was not searched has no height to act on
    moving = lambda o: np.sort(o.velocity[np.abs(o.velocity) > 0.3])  # noqa: E731
    np.testing.assert_allclose(moving(cut), moving(full))
    h = cut.source == "height:exact"
    assert ((cut.label[h] == "ambiguous") | ~np.isfinite(cut.positions[h, 2])).all()
    assert (cut.traversable[cut.label == "ambiguous"] == "unknown").all()
