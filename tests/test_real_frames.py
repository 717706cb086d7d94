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


@pytest.fixture(scope="module")
def room(tmp_path_factory):
    path = FRAME / "doppler_example_1.npy"
    if not path.is_file():
        pytest.skip(f"{path} is not here (the shared real data)")
    raw = np.load(path)
    parts = [np.where(c > 32767, c - 65536, c) for c in (raw.real, raw.imag)]
    x = (parts[0] + 1j * parts[1]).reshape(128, 2, 4, 128)[None]  # (f, loops, tx, rx, n)
    d = tmp_path_factory.mktemp("room")
    (d / "p.cfg").write_text(PROFILE)
    (d / "c.bin").write_bytes(_pack(x, interleaved=True, swap=True))
    cfg = read_ti_config(d / "p.cfg")
    return read_dca1000(d / "c.bin", config=cfg, board="IWR1443BOOST", origin=(0, 0, 1.0))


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
    from radarloc.array import detect_mimo

    det = detect_mimo(room)
    near = (np.abs(det.range - 2.95) < 0.15) & (np.abs(det.velocity) > 0.3)
    # several people walking at about 3 m, towards and away (the frame's README)
    assert near.sum() >= 3 and (det.velocity[near] > 0).any() and (det.velocity[near] < 0).any()
