"""Advanced frames (``dfeDataOutputMode 3``): sub-frames, each with its own profile and chirps.

The profile is written as TI's mmWave SDK user guide documents the commands (``advFrameCfg
<numOfSubFrames> <forceProfile> <numFrames> <triggerSelect> <frameTrigDelay>``,
``subFrameCfg <subFrameNum> <forceProfileIdx> <chirpStartIdx> <numOfChirps> <numLoops>
<burstPeriodicity> <chirpStartIdxOffset> <numOfBurst> <numOfBurstLoops>
<subFramePeriodicity>``), in the form of TI's short-range-radar demo: two sub-frames with
different profiles. The capture streams every sub-frame's chirps in turn, frame after frame;
it is packed here by tests/test_ti_profiles.py's packer.
"""

import json

import numpy as np
import pytest

from radarloc.array import detect_mimo
from radarloc.errors import ValidationError
from radarloc.io import open_dca1000, read_dca1000, read_ti_config
from test_ti_profiles import _echo, _pack

PROFILE = """\
sensorStop
flushCfg
dfeDataOutputMode 3
channelCfg 15 5 0
adcCfg 2 1
adcbufCfg -1 0 1 1 1
profileCfg 0 77 7 6 30 0 0 60 1 64 2500 0 0 30
profileCfg 1 77 7 6 60 0 0 20 1 128 2500 0 0 30
chirpCfg 0 0 0 0 0 0 0 1
chirpCfg 1 1 0 0 0 0 0 4
chirpCfg 2 2 1 0 0 0 0 1
chirpCfg 3 3 1 0 0 0 0 4
advFrameCfg 2 0 0 1 0
subFrameCfg 0 0 0 2 16 25 0 1 1 25
subFrameCfg 1 0 2 2 8 50 0 1 1 50
guiMonitor 0 1 1 0 0 0 1
guiMonitor 1 1 1 0 0 0 1
lvdsStreamCfg -1 0 1 0
sensorStart
"""


def _profile(tmp_path, text=PROFILE):
    p = tmp_path / "srr.cfg"
    p.write_text(text)
    return p


def test_subframes_are_read_each_with_its_profile(tmp_path):
    c = read_ti_config(_profile(tmp_path))
    assert len(c.subframes) == 2 and c.subframe == 0 and "sub-frame 0 of 2" in repr(c)
    a, b = c.subframes
    assert (a.waveform.samples_per_chirp, a.waveform.chirps_per_frame) == (64, 16)
    assert (b.waveform.samples_per_chirp, b.waveform.chirps_per_frame) == (128, 8)
    assert a.waveform.slope == pytest.approx(60e12) and b.waveform.slope == pytest.approx(20e12)
    assert a.chirp_tx == b.chirp_tx == (0, 2)
    assert a.chirp_period == pytest.approx(37e-6) and b.chirp_period == pytest.approx(67e-6)
    assert a.frame_period == b.frame_period == pytest.approx(0.075)
    assert (a.subframe_start, b.subframe_start) == (0.0, pytest.approx(0.025))


@pytest.mark.parametrize(
    "edit, match",
    [
        (("subFrameCfg 1 0 2 2 8 50 0 1 1 50\n", ""), r"advFrameCfg has 2 sub-frames; .*\[0\]"),
        (("subFrameCfg 1 0 2 2 8 50 0 1 1 50", "subFrameCfg 1 0 2 2 8 50 0 2 1 50"),
         "numOfBurst=2 .*one burst a sub-frame"),
        (("chirpCfg 3 3 1", "chirpCfg 3 3 0"), r"chirps use profiles \[0, 1\]"),
        (("advFrameCfg 2 0 0 1 0", "advFrameCfg 5 0 0 1 0"), "numOfSubFrames=5"),
        (("dfeDataOutputMode 3", "dfeDataOutputMode 1"), "subFrameCfg needs dfeDataOutputMode 3"),
    ],
)
def test_subframe_errors_name_the_line(tmp_path, edit, match):
    with pytest.raises(ValidationError, match=match):
        read_ti_config(_profile(tmp_path, PROFILE.replace(*edit)))


def _capture(tmp_path, config, r0, frames=3):
    rng = np.random.default_rng(4)
    parts = [_echo(c, frames, r0, rng) for c in config.subframes]
    # each frame: sub-frame 0's chirps, then sub-frame 1's
    stream = b"".join(
        _pack(x[f : f + 1], interleaved=False, swap=True) for f in range(frames) for x in parts
    )
    (tmp_path / "adc_data.bin").write_bytes(stream)
    return tmp_path / "adc_data.bin"


def test_each_subframe_of_a_capture_finds_the_echo(tmp_path):
    config = read_ti_config(_profile(tmp_path))
    cap = _capture(tmp_path, config, 2.0)
    with pytest.raises(ValidationError, match="2 sub-frames.*subframe=0..1"):
        read_dca1000(cap, config=config)
    for k, sub in enumerate(config.subframes):
        c = open_dca1000(cap, config=config, subframe=k)
        assert len(c) == 3
        d = c.read()
        w = sub.waveform
        assert d.samples.shape == (3, 8, w.chirps_per_frame, w.samples_per_chirp)
        assert d.chirp_interval == pytest.approx(2 * sub.chirp_period)
        for f in range(3):
            det = detect_mimo(d, frame=f)
            j = int(np.argmax(det.snr_db))
            assert abs(det.range[j] - 2.0) < w.range_resolution / 2
    with pytest.raises(ValidationError, match="subframe=2, but the advanced frame has 2"):
        open_dca1000(cap, config=config, subframe=2)


def test_run_reports_each_subframes_objects(tmp_path, capsys):
    from radarloc.cli import main

    config = read_ti_config(_profile(tmp_path))
    cap = _capture(tmp_path, config, 2.0, frames=2)
    out = tmp_path / "out"
    assert main(["run", "--data", str(cap), "--radar-config", str(tmp_path / "srr.cfg"),
                 "--sensor-height", "0.5", "--out", str(out), "--quiet"]) == 0
    for k in (0, 1):
        text = (out / f"subframe{k}" / "objects.jsonl").read_text()
        recs = [json.loads(line) for line in text.splitlines()]
        assert [r["frame"] for r in recs] == [0, 1] and {r["subframe"] for r in recs} == {k}
        assert recs[1]["time_s"] == pytest.approx(0.075 + 0.025 * k)
        objs = [o for r in recs for o in r["objects"] if o["label"] == "real"]
        ranges = np.array([np.hypot(o["x_m"] or 0.0, o["y_m"]) for o in objs])
        # one echo and no ground paths: at its range, no height, nothing to drive over
        near = objs[int(np.argmin(abs(ranges - 2.0)))]
        assert abs(np.hypot(near["x_m"] or 0.0, near["y_m"]) - 2.0) < 0.05
        assert near["z_m"] is None and near["traversable"] == "unknown"
        assert abs(near["range_m"] - 2.0) < 0.01  # every object carries its slant range
        head = (out / f"subframe{k}" / "objects.csv").read_text().splitlines()[0]
        assert head.endswith(",snr_db,range_m")
    top = json.loads((out / "summary.json").read_text())
    assert [c["folder"] for c in top["captures"]] == ["subframe0", "subframe1"]
