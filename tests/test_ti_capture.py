"""TI mmWave configurations and DCA1000 captures built byte by byte from TI's documents.

The captures here are written value by value with ``struct`` from the layouts of TI's
"mmWave Radar Device ADC Raw Data Capture" (SWRA581) and the DCA1000 user guide (UDP packets:
a little-endian uint32 sequence number from 1, a 48-bit byte count, the payload), not with
radarloc's writer; OpenRadar's ``organize`` (the ``openradar`` package, a test dependency) is
a second, independent reader of the 2-lane complex layout.
"""

import importlib.metadata
import importlib.util
import json
import struct

import numpy as np
import pytest

from radarloc.array import BOARDS, board
from radarloc.errors import RadarlocWarning, ValidationError
from radarloc.io import open_dca1000, read_dca1000, read_ti_config
from radarloc.pipeline import Pipeline

PROFILE = """\
% an IWR1843 profile as the mmWave SDK's visualizer writes it
sensorStop
flushCfg
dfeDataOutputMode 1
channelCfg 15 5 0
adcCfg 2 1
adcbufCfg -1 0 {swap} 1 1
profileCfg 0 77 7 6 60 0 0 60 1 64 2000 0 0 30
chirpCfg 0 0 0 0 0 0 0 1
chirpCfg 1 1 0 0 0 0 0 4
frameCfg 0 1 {loops} 0 40 1 0
lowPower 0 0
guiMonitor -1 1 1 0 0 0 1
cfarCfg -1 0 2 8 4 3 0 15 1
lvdsStreamCfg -1 0 1 0
sensorStart
"""


def _cfg(tmp_path, swap=1, loops=3, text=None, name="p.cfg"):
    p = tmp_path / name
    p.write_text(text if text is not None else PROFILE.format(swap=swap, loops=loops))
    return p


def _signal(frames, n_tx, n_rx, loops, n, complex_=True, seed=0):
    """Integer test samples (frames, tx, rx, loops, n): a tone per channel plus noise."""
    g = np.random.default_rng(seed)
    t = np.arange(n)
    f0 = 0.05 + 0.013 * np.arange(n_tx * n_rx).reshape(n_tx, n_rx)
    tone = 3000 * np.exp(2j * np.pi * f0[..., None, None] * t)
    x = tone[None] * np.exp(1j * g.uniform(0, 7, (frames, 1, 1, loops, 1)))
    x = x + 20 * (g.standard_normal(x.shape) + 1j * g.standard_normal(x.shape))
    x = np.rint(x.real) + 1j * np.rint(x.imag)
    return x if complex_ else x.real


def _encode(x, layout, swap=False):
    """Bytes of samples (frames, tx, rx, loops, n) in TI's capture order, value by value."""
    frames, n_tx, n_rx, loops, n = x.shape
    out = bytearray()
    put = lambda v: out.extend(struct.pack("<h", int(v)))  # noqa: E731
    cplx = np.iscomplexobj(x)
    for f in range(frames):
        for loop in range(loops):
            for t in range(n_tx):
                if layout == "non-interleaved":  # receivers in turn; pairs I0 I1 Q0 Q1
                    for r in range(n_rx):
                        s = x[f, t, r, loop]
                        for k in range(0, n, 2 if cplx else 1):
                            if not cplx:
                                put(s[k])
                                continue
                            first, second = (s.imag, s.real) if swap else (s.real, s.imag)
                            put(first[k]), put(first[k + 1]), put(second[k]), put(second[k + 1])
                else:  # four lanes side by side; unused lanes zero
                    for k in range(n):
                        lanes = [x[f, t, r, loop, k] if r < n_rx else 0 for r in range(4)]
                        if not cplx:
                            for v in lanes:
                                put(np.real(v))
                            continue
                        first = [np.imag(v) if swap else np.real(v) for v in lanes]
                        second = [np.real(v) if swap else np.imag(v) for v in lanes]
                        for v in first + second:
                            put(v)
    return bytes(out)


def _packets(stream, payload=1456, drop=(), swap=(), dup=()):
    """DCA1000 UDP records (header + payload) of a byte stream, with faults injected."""
    recs = []
    for i, a in enumerate(range(0, len(stream), payload)):
        head = struct.pack("<I", i + 1) + a.to_bytes(6, "little")
        recs.append(head + stream[a : a + payload])
    for i, j in swap:
        recs[i], recs[j] = recs[j], recs[i]
    for i in dup:
        recs.insert(i + 1, recs[i])
    return b"".join(r for k, r in enumerate(recs) if k not in drop)


def _want(x):
    """Expected FMCWData samples: (frames, tx * rx, loops, n)."""
    f, t, r, loop, n = x.shape
    return x.reshape(f, t * r, loop, n)


# -- configuration files ------------------------------------------------------------------


def test_sdk_profile_every_capture_field(tmp_path):
    c = read_ti_config(_cfg(tmp_path, swap=1, loops=3))
    w = c.waveform
    assert (c.rx, c.tx, c.chirp_tx) == ((0, 1, 2, 3), (0, 2), (0, 2))
    # 77 GHz at the ramp's start, 60 MHz/us, the ADC starting 6 us in
    assert w.carrier == pytest.approx(77.36e9) and w.chirp_duration == pytest.approx(60e-6)
    assert w.slope == pytest.approx(60e12) and w.sample_rate == pytest.approx(2e6)
    assert w.samples_per_chirp == 64 and w.chirps_per_frame == 3 and w.complex_beat
    assert c.iq_swap and not c.interleaved and c.adc_bits == 16 and not c.lvds_header
    assert c.frames == 0 and c.frame_period == pytest.approx(0.040)
    assert c.idle_time == pytest.approx(7e-6) and c.chirp_period == pytest.approx(67e-6)
    assert [n.split(": ")[1].split()[0] for n in c.notes] == ["lowPower", "guiMonitor", "cfarCfg"]
    assert "p.cfg:12" in c.notes[0]  # each note names its line
    assert "Q first" in repr(c) and "TX[1, 3]" in repr(c)


@pytest.mark.parametrize(
    "edit, match",
    [
        (("adcCfg 2 1", "adcCfg 2 0"), r"p.cfg:\d+: complex=True contradicts complex=False"),
        (("chirpCfg 1 1 0 0 0 0 0 4", "chirpCfg 1 1 0 0 0 0 0 2"), "TX2, which .* not enable"),
        (("chirpCfg 1 1 0 0 0 0 0 4", "chirpCfg 1 1 0 0 0 0 0 5"),
         r"p.cfg:10: txEnableMask=5: a chirp transmits on one transmitter \(TDM\)"),
        (("chirpCfg 1 1 0 0 0 0 0 4\n", ""), "chirp 1 of the frame has no chirpCfg"),
        (("profileCfg 0 77 7 6 60", "profileCfg 0 77 7 6 20"), "longer than the ramp"),
        (("profileCfg 0 77 7 6 60 0 0 60 1 64 2000 0 0 30", "profileCfg 0 77 7 6 60 0 0 60"),
         r"p.cfg:8: profileCfg has 8 values; expected 14"),
        (("adcCfg 2 1", "adcCfg 2 x1"), r"p.cfg:6: adcCfg adcOutputFmt='x1' is not a number"),
        (("dfeDataOutputMode 1", "dfeDataOutputMode 2"), "continuous mode \\(2\\) streams no"),
        (("dfeDataOutputMode 1", "dfeDataOutputMode 3"), "no advFrameCfg"),
        (("frameCfg 0 1 3 0 40 1 0\n", ""), "no frameCfg"),
        (("channelCfg 15 5 0", "channelCfg 0 5 0"), "at least one bit"),
        (("chirpCfg 0 0 0 0 0 0 0 1", "chirpCfg 0 0 0 5 0 0 0 1"), "per-chirp variations"),
        (("frameCfg 0 1 3", "frameCfg 0 1 0"), r"p.cfg:11: frameCfg numLoops=0"),
    ],
)
def test_sdk_profile_errors_name_the_line(tmp_path, edit, match):
    text = PROFILE.format(swap=1, loops=3).replace(*edit)
    with pytest.raises(ValidationError, match=match):
        read_ti_config(_cfg(tmp_path, text=text))


def test_hostile_config_files(tmp_path):
    with pytest.raises(ValidationError, match="no such radar configuration file"):
        read_ti_config(tmp_path / "none.cfg")
    big = tmp_path / "big.cfg"
    big.write_bytes(b"% " + b"x" * (5 * 2**20))
    with pytest.raises(ValidationError, match="is not a radar configuration"):
        read_ti_config(big)
    binary = tmp_path / "bin.cfg"
    binary.write_bytes(b"\xff\xfe\x00channelCfg")
    with pytest.raises(ValidationError, match="not text"):
        read_ti_config(binary)
    deep = tmp_path / "deep.mmwave.json"
    deep.write_text("[" * 100000 + "]" * 100000)
    with pytest.raises(ValidationError, match="nested too deep|neither"):
        read_ti_config(deep)
    nan = PROFILE.format(swap=1, loops=3).replace("profileCfg 0 77", "profileCfg 0 nan")
    with pytest.raises(ValidationError, match="must be finite"):
        read_ti_config(_cfg(tmp_path, text=nan))
    with pytest.raises(ValidationError, match="exactly one radar configuration"):
        read_ti_config(_cfg(tmp_path, name="a.cfg"), _cfg(tmp_path, name="b.cfg"))


def _studio_json(swap=0, lanes="0x3", tx="0x5", bits=2):
    return {
        "mmWaveDevice": "awr1843",
        "mmWaveDevices": [{
            "rfConfig": {
                "rlChanCfg_t": {"rxChannelEn": "0xF", "txChannelEn": tx, "cascading": 0},
                "rlAdcOutCfg_t": {"fmt": {"b2AdcBits": bits, "b2AdcOutFmt": 1}},
                "rlProfiles": [{"rlProfileCfg_t": {
                    "profileId": 0, "startFreqConst_GHz": 77.0, "idleTimeConst_usec": 7.0,
                    "adcStartTimeConst_usec": 6.0, "rampEndTime_usec": 60.0,
                    "freqSlopeConst_MHz_usec": 60.0, "numAdcSamples": 64,
                    "digOutSampleRate": 2000.0}}],
                "rlChirps": [
                    {"rlChirpCfg_t": {"chirpStartIdx": 0, "chirpEndIdx": 0, "profileId": 0,
                                      "txEnable": "0x1"}},
                    {"rlChirpCfg_t": {"chirpStartIdx": 1, "chirpEndIdx": 1, "profileId": 0,
                                      "txEnable": "0x4"}}],
                "rlFrameCfg_t": {"chirpStartIdx": 0, "chirpEndIdx": 1, "numLoops": 3,
                                 "numFrames": 8, "framePeriodicity_msec": 40.0,
                                 "numAdcSamples": 128},
            },
            "rawDataCaptureConfig": {
                "rlDevDataFmtCfg_t": {"iqSwapSel": swap, "chInterleave": 1},
                "rlDevLaneEnable_t": {"laneEn": lanes},
            },
        }],
    }


def test_mmwave_studio_json_and_setup(tmp_path):
    mm = tmp_path / "cap.mmwave.json"
    mm.write_text(json.dumps(_studio_json()))
    setup = tmp_path / "cap.setup.json"
    setup.write_text(json.dumps({
        "configUsed": "C:\\elsewhere\\cap.mmwave.json", "mmWaveDevice": "awr1843",
        "DCA1000Config": {"lvdsMode": 2, "dataLoggingMode": "raw"},
    }))
    c = read_ti_config(mm, setup)
    assert (c.chirp_tx, c.rx, c.frames, c.lanes, c.device) == ((0, 2), (0, 1, 2, 3), 8, 2,
                                                               "xwr18xx")
    assert not c.iq_swap and c.waveform.samples_per_chirp == 64
    assert any("configUsed not opened" in n for n in c.notes)
    # the same radar as the .cfg (with I first)
    cfg = read_ti_config(_cfg(tmp_path, swap=0, loops=3))
    assert c.waveform == cfg.waveform and c.chirp_tx == cfg.chirp_tx
    setup.write_text(json.dumps({"DCA1000Config": {"lvdsMode": 1}}))
    with pytest.raises(ValidationError, match="lanes=4 contradicts lanes=2"):
        read_ti_config(mm, setup)
    bad = _studio_json()
    bad["mmWaveDevices"][0]["rfConfig"]["rlFrameCfg_t"]["numAdcSamples"] = 100
    mm.write_text(json.dumps(bad))
    with pytest.raises(ValidationError, match="numAdcSamples=100 but the profile has 64"):
        read_ti_config(mm)
    mm.write_text(json.dumps(_studio_json(tx=True)))
    with pytest.raises(ValidationError, match="txChannelEn=True must be an integer"):
        read_ti_config(mm)


# -- captures ------------------------------------------------------------------------------


@pytest.mark.parametrize("swap", [0, 1])
def test_two_lane_complex_capture_by_hand(tmp_path, swap):
    cfg = read_ti_config(_cfg(tmp_path, swap=swap, loops=3))
    x = _signal(2, 2, 4, 3, 64)
    p = tmp_path / "adc_data.bin"
    p.write_bytes(_encode(x, "non-interleaved", swap=bool(swap)))
    d = read_dca1000(p, config=cfg)
    np.testing.assert_array_equal(d.samples, _want(x))
    assert d.pairs.tolist() == [[t, 2 + r] for t in range(2) for r in range(4)]
    assert d.lost is None
    # TDM: TX1 then TX3, each chirp idle 7 us + ramp 60 us: a channel chirps every 134 us
    assert d.chirp_interval == pytest.approx(134e-6, rel=1e-12)
    np.testing.assert_allclose(d.chirp_offset, [0.0] * 4 + [67e-6] * 4, rtol=1e-12)
    # read with the wrong I/Q order, the spectrum is mirrored: the reader says so
    wrong = _cfg(tmp_path, swap=1 - swap, loops=3, name="wrong.cfg")
    with pytest.warns(RadarlocWarning, match="mirrored spectrum"):
        read_dca1000(p, config=wrong)


def _openradar_organize():
    """OpenRadar's DCA1000.organize, loaded from its file (its package imports scikit-learn)."""
    try:
        dist = importlib.metadata.distribution("openradar")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("openradar (a test dependency) is not installed")
    spec = importlib.util.spec_from_file_location(
        "openradar_adc", dist.locate_file("mmwave/dataloader/adc.py")
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.DCA1000.organize


def test_agrees_with_openradar(tmp_path):
    organize = _openradar_organize()
    cfg = read_ti_config(_cfg(tmp_path, swap=0, loops=3))
    x = _signal(2, 2, 4, 3, 64, seed=3)
    raw = _encode(x, "non-interleaved")
    p = tmp_path / "adc_data.bin"
    p.write_bytes(raw)
    d = read_dca1000(p, config=cfg)
    values = np.frombuffer(raw, "<i2")
    per = values.size // 2
    for f in range(2):
        theirs = organize(values[f * per : (f + 1) * per].astype(float), 3 * 2, 4, 64)
        # theirs: (loops * tx, rx, n) in time order; ours (tx * rx, loops, n)
        ours = d.samples[f].reshape(2, 4, 3, 64).transpose(2, 0, 1, 3).reshape(6, 4, 64)
        np.testing.assert_array_equal(ours, theirs)


@pytest.mark.parametrize("complex_", [True, False])
@pytest.mark.parametrize("swap", [False, True])
def test_four_lane_interleaved_capture_by_hand(tmp_path, complex_, swap):
    text = PROFILE.format(swap=int(swap), loops=2).replace(f"adcbufCfg -1 0 {int(swap)} 1 1",
                        f"adcbufCfg -1 {0 if complex_ else 1} {int(swap)} 0 1")
    text = text.replace("adcCfg 2 1", "adcCfg 2 1" if complex_ else "adcCfg 2 0")
    text = text.replace("channelCfg 15 5 0", "channelCfg 7 5 0")  # three receivers
    cfg = read_ti_config(_cfg(tmp_path, text=text))
    assert cfg.interleaved and cfg.rx == (0, 1, 2)
    x = _signal(2, 2, 3, 2, 64, complex_=complex_, seed=5)
    p = tmp_path / "adc_data.bin"
    p.write_bytes(_encode(x, "interleaved", swap=swap))
    d = read_dca1000(p, config=cfg, device="xwr14xx")
    np.testing.assert_array_equal(d.samples, _want(x))
    with pytest.raises(ValidationError, match="lane layout"):
        read_dca1000(p, config=cfg, device="xwr18xx")


def test_packets_lost_reordered_duplicated(tmp_path):
    cfg = read_ti_config(_cfg(tmp_path, swap=1, loops=3))
    x = _signal(4, 2, 4, 3, 64, seed=7)
    stream = _encode(x, "non-interleaved", swap=True)
    frame_bytes = len(stream) // 4  # 6144: packets of 1456 bytes straddle chirps and frames
    p = tmp_path / "adc_data_Raw_0.bin"
    p.write_bytes(_packets(stream, drop=(5,), swap=((2, 3),), dup=(8,)))
    cap = open_dca1000(p, config=cfg)
    assert cap.packets and len(cap) == 4
    assert "1 UDP packets lost, 1 out of order, 1 duplicated" in cap.report[0]
    d = cap.read()
    # packet 5 (0-based) held stream bytes 7280..8736: frame 1, bytes 1136..2592 of it
    a, b = 5 * 1456 - frame_bytes, 6 * 1456 - frame_bytes
    chirp_bytes = 4 * 64 * 4  # one chirp of four receivers, complex int16
    hit = set(range(a // chirp_bytes, (b - 1) // chirp_bytes + 1))  # chirps (loop, tx) in time
    want_lost = np.zeros((4, 8, 3), bool)
    for c in hit:
        loop, t = divmod(c, 2)
        rx_bytes = 64 * 4
        for r in range(4):
            lo, hi = c * chirp_bytes + r * rx_bytes, c * chirp_bytes + (r + 1) * rx_bytes
            if lo < b and hi > a:
                want_lost[1, t * 4 + r, loop] = True
    np.testing.assert_array_equal(d.lost, want_lost)
    good = ~d.lost[..., None] & np.ones(64, bool)
    np.testing.assert_array_equal(d.samples[good], _want(x)[good])  # nothing shifted
    # the lost packet's bytes, and only those, read as zeros
    holed = tmp_path / "holed.bin"
    holed.write_bytes(stream[: 5 * 1456] + bytes(1456) + stream[6 * 1456 :])
    np.testing.assert_array_equal(d.samples, read_dca1000(holed, config=cfg).samples)
    # frame by frame gives the same, with the loss only on frame 1
    per = list(cap.frames())
    assert [f.lost is not None for f in per] == [False, True, False, False]
    np.testing.assert_array_equal(np.concatenate([f.samples for f in per]), d.samples)
    # the same stream without headers reads the same where nothing was lost
    raw = tmp_path / "adc_data.bin"
    raw.write_bytes(stream)
    np.testing.assert_array_equal(read_dca1000(raw, config=cfg).samples, _want(x))


def test_packets_of_another_size_and_truncation(tmp_path):
    cfg = read_ti_config(_cfg(tmp_path, swap=1, loops=3))
    x = _signal(2, 2, 4, 3, 64, seed=8)
    stream = _encode(x, "non-interleaved", swap=True)
    p = tmp_path / "raw.bin"
    p.write_bytes(_packets(stream, payload=1024))
    d = read_dca1000(p, config=cfg, packet_bytes=1024)
    np.testing.assert_array_equal(d.samples, _want(x))
    with pytest.raises(ValidationError, match="byte count .* 1456"):
        read_dca1000(p, config=cfg, packets=True)
    p.write_bytes(_packets(stream)[:-100])  # the last frame cut short
    with pytest.raises(ValidationError, match="1 whole frames"):
        read_dca1000(p, config=cfg)
    d = read_dca1000(p, config=cfg, partial="drop")
    np.testing.assert_array_equal(d.samples, _want(x)[:1])


def test_boards_rebuild_tis_virtual_tables_and_place_antennas(tmp_path):
    aop = board("iwr6843aop").virtual()
    np.testing.assert_array_equal(aop[:, 0], [-1, -1, 0, 0, -3, -3, -2, -2, -1, -1, 0, 0])
    np.testing.assert_array_equal(aop[:, 1], [-1, 0, -1, 0, -3, -2, -3, -2, -3, -2, -3, -2])
    isk = board("IWR6843ISK").virtual()  # TI's table up to a constant (TX1 level with RX)
    np.testing.assert_array_equal(isk[:, 0], [0, -1, -2, -3, -2, -3, -4, -5, -4, -5, -6, -7])
    np.testing.assert_array_equal(isk[:, 1] - 1, [-1] * 4 + [0] * 4 + [-1] * 4)
    assert {"AWR1843BOOST", "IWR1843BOOST", "IWR6843ISK", "IWR6843AOP"} <= set(BOARDS)
    cfg = read_ti_config(_cfg(tmp_path, swap=1, loops=3))
    x = _signal(1, 2, 4, 3, 64)
    p = tmp_path / "adc_data.bin"
    p.write_bytes(_encode(x, "non-interleaved", swap=True))
    d = read_dca1000(p, config=cfg, board="awr1843boost", origin=(0, 0, 0.5))
    lam = cfg.waveform.wavelength
    tx, rx = d.positions[:2], d.positions[2:]
    np.testing.assert_allclose(tx[1] - tx[0], [-2 * lam, 0, 0])  # TX1 and TX3: 2 wavelengths
    np.testing.assert_allclose(np.diff(rx[:, 0]), -lam / 2)
    assert tx[0, 2] == pytest.approx(0.5) and (rx[:, 2] == 0.5).all()  # TX1 level with RX
    with pytest.raises(ValidationError, match="expected one of"):
        read_dca1000(p, config=cfg, board="AWR9999")


def test_pipeline_leaves_lost_chirps_out(tmp_path):
    cfg = read_ti_config(_cfg(tmp_path, swap=1, loops=3))
    x = _signal(2, 2, 4, 3, 64, seed=9)
    p = tmp_path / "r.bin"
    p.write_bytes(_packets(_encode(x, "non-interleaved", swap=True), drop=(1,)))
    d = read_dca1000(p, config=cfg, origin=(0, 0, 0.5))
    assert d.lost is not None and d.lost[0, 0].any()
    frames = list(Pipeline().run_frames(d))
    assert [k for k, _ in frames] == [0, 1]


def test_layout_file_equals_the_board_table(tmp_path):
    from radarloc.io import load_layout

    lay = tmp_path / "mine.toml"
    lay.write_text(
        'schema = 1\nname = "copy of the 1843 boost"\nunits = "wavelengths"\n'
        "tx = [[0, 0], [-1, 0.5], [-2, 0]]\nrx = [[0, 0], [-0.5, 0], [-1, 0], [-1.5, 0]]\n"
    )
    b = load_layout(lay)
    np.testing.assert_array_equal(b.virtual(), board("AWR1843BOOST").virtual())
    cfg = read_ti_config(_cfg(tmp_path, swap=1, loops=3))
    p = tmp_path / "adc_data.bin"
    p.write_bytes(_encode(_signal(1, 2, 4, 3, 64), "non-interleaved", swap=True))
    a = read_dca1000(p, config=cfg, board=b, origin=(0, 0, 0.5)).positions
    want = read_dca1000(p, config=cfg, board="AWR1843BOOST", origin=(0, 0, 0.5)).positions
    np.testing.assert_allclose(a, want, rtol=0, atol=1e-15)
    lay.write_text('units = "m"\ntx = [[0, 0]]\nrx = [[0.002, 0], [0.004, 0]]\n')
    np.testing.assert_allclose(load_layout(lay).positions(0.004)[1][:, 0], [0.002, 0.004])
    for text, match in [
        ('tx = [[0, 0]]\nrx = [[0, 0]]\nfoo = 1\n', "unknown keys"),
        ('tx = [[0, 0]]\nrx = [[0, "a"]]\n', r"rx\[0\]"),
        ('tx = [[0, 0]]\nrx = [[0, 0]]\nrx_sign = [2]\n', "rx_sign"),
        ('tx = [[0, 0]]\nrx = [[0, 0]]\nunits = "feet"\n', "units"),
        ("rx = [[0, 0]]\n", "tx must be a list"),
        ('tx = [[0, 0]]\nrx = [[0, 1e300]]\n', r"rx\[0\]"),
    ]:
        lay.write_text(text)
        with pytest.raises(ValidationError, match=match):
            load_layout(lay)


@pytest.mark.parametrize(
    "edit, match",
    [
        (("0 60 1 64 2000", "0 60 1 1000000000 2000"), r"p.cfg:8: .*1000000000 samples"),
        (("frameCfg 0 1 3 0", "frameCfg 0 1 1000000000000 0"), r"p.cfg:11: frameCfg numLoops"),
        (("profileCfg 0 77 7 6 60 0 0 60", "profileCfg 0 77 7 6 60 0 0 1e300"), "p.cfg:8"),
        (("profileCfg 0 77", "profileCfg 0 1e308"), r"p.cfg:8: carrier"),
        (("0 60 1 64 2000", "0 60 1 64 0"), "p.cfg:8"),
        (("channelCfg 15 5 0", "channelCfg -1 5 0"), "rxChannelEn=-1"),
        (("channelCfg 15 5 0", "channelCfg 15 4.5 0"), "TX1, which .* not enable"),  # atoi: 4
        (("frameCfg 0 1 3", "frameCfg 0 100000 3"), "chirp 2 of the frame has no chirpCfg"),
    ],
)
def test_extreme_config_values_are_one_line_errors(tmp_path, capsys, edit, match):
    from radarloc.cli import main

    text = PROFILE.format(swap=1, loops=3).replace(*edit)
    cfg = _cfg(tmp_path, text=text)
    with pytest.raises(ValidationError, match=match):
        read_ti_config(cfg)
    (tmp_path / "c.bin").write_bytes(bytes(64))
    code = main(["run", "--data", str(tmp_path / "c.bin"), "--radar-config", str(cfg),
                 "--sensor-height", "0.5", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("radarloc: error: ")


# -- what real recorders and boards add ---------------------------------------------------


def test_runs_of_exact_zeros_are_lost_chirps(tmp_path):
    # a UDP recorder that assumes another packet size leaves a frame's tail as zeros
    x = _signal(3, 2, 4, 3, 64)
    raw = bytearray(_encode(x, "non-interleaved", swap=True))
    frame = len(raw) // 3
    cut = 1000  # bytes of frame 1's end never written
    raw[2 * frame - cut : 2 * frame] = bytes(cut)
    # a real capture's own zeros (a value now and then, runs under 16 values) are samples
    raw[10:14] = bytes(4)
    (tmp_path / "c.bin").write_bytes(bytes(raw))
    cap = open_dca1000(tmp_path / "c.bin", config=_cfg(tmp_path))
    d = cap.read()
    assert d.lost is not None and not d.lost[0].any() and not d.lost[2].any()
    # frame 1's last 500 values: the last loop's TX3 chirp of RX2-RX4 (64 complex samples =
    # 128 values each) and RX1's last 116 values of that chirp
    want = np.zeros((8, 3), bool)
    want[4:, 2] = True
    np.testing.assert_array_equal(d.lost[1], want)
    assert any("frame 1 holds 500 values in runs" in r for r in cap.report)


def test_boards_must_fit_the_profile(tmp_path):
    cfg = _cfg(tmp_path)  # xwr18xx-style: TX1 and TX3, non-interleaved
    with pytest.raises(ValidationError, match="IWR1642BOOST has 2 tx antennas; tx \\[2\\]"):
        open_dca1000(tmp_path / "x.bin", config=cfg, board="IWR1642BOOST")
    inter = PROFILE.format(swap=1, loops=3).replace("adcbufCfg -1 0 1 1 1", "adcbufCfg 0 1 0 1")
    cfg14 = _cfg(tmp_path, text=inter, name="p14.cfg")
    with pytest.raises(ValidationError, match="IWR1843BOOST .*non-interleaved lanes; a "
                       "profile with the interleaved layout"):
        open_dca1000(tmp_path / "x.bin", config=cfg14, board="IWR1843BOOST")
    x = _signal(1, 2, 4, 3, 64)
    (tmp_path / "c.bin").write_bytes(_encode(x, "interleaved", swap=True))  # SampleSwap 1
    d = read_dca1000(tmp_path / "c.bin", config=cfg14, board="IWR1443BOOST")
    lam = d.waveform.wavelength
    np.testing.assert_allclose(d.positions[:2, 0], [0.0, -2 * lam])  # TX1, TX3: 2 lambda


def test_a_profiles_sign_table_is_not_applied_twice(tmp_path):
    from pathlib import Path

    data = Path(__file__).parent / "data" / "ti_profiles"
    x = _signal(1, 3, 4, 32, 256)
    (tmp_path / "c.bin").write_bytes(_encode(x, "non-interleaved", swap=True))
    # TI's out-of-box AOP profile writes the turned feeds (RX2, RX4) into its factors
    aop = read_ti_config(data / "rospkg-ethz-asl_6843AOP_shortRange_30fps.cfg")
    d = read_dca1000(tmp_path / "c.bin", config=aop, board="IWR6843AOP")
    np.testing.assert_array_equal(d.channel_gain, np.tile([1, -1, 1, -1], 3))
    # the people-tracking profile's factors are all 1 (its antPhaseRot holds the signs)
    pt = read_ti_config(data / "toolbox_AOP_6m_default.cfg")
    w = pt.waveform
    y = _signal(1, 3, 4, w.chirps_per_frame, w.samples_per_chirp)
    (tmp_path / "p.bin").write_bytes(_encode(y, "non-interleaved", swap=True))
    d = read_dca1000(tmp_path / "p.bin", config=pt, board="IWR6843AOP")
    np.testing.assert_array_equal(d.channel_gain, np.tile(board("IWR6843AOP").rx_sign, 3))


def test_calibration_line_is_tis_table(tmp_path):
    from radarloc.array import ChannelCalibration

    g = np.exp(1j * np.linspace(0, 2, 8)) * np.linspace(1, 0.5, 8)
    cal = ChannelCalibration(0.031, g, np.zeros(8), 5, 30.0)
    line = cal.ti_command(tx=(0, 2), rx=(0, 1, 2, 3), device_tx=3)
    assert len(line.split()) == 2 + 2 * 12  # the command, the bias, 12 pairs
    cfg = _cfg(tmp_path, text=PROFILE.format(swap=1, loops=3) + line + "\n")
    c = read_ti_config(cfg)
    np.testing.assert_allclose(c.channel_gain, g, atol=1e-5)  # printed to 5 decimals
    assert c.channel_factors[4:8] == (1 + 0j,) * 4  # TX2 not used: 1
    with pytest.raises(ValidationError, match="2 x 4 channels of a device with 2 TX"):
        cal.ti_command(tx=(0, 2), rx=(0, 1, 2, 3), device_tx=2)


def test_cli_counts_the_commands_it_ignores(tmp_path, capsys):
    from radarloc.cli import main

    x = _signal(2, 2, 4, 3, 64)
    (tmp_path / "c.bin").write_bytes(_encode(x, "non-interleaved", swap=True))
    cfg = _cfg(tmp_path)
    args = ["run", "--data", str(tmp_path / "c.bin"), "--radar-config", str(cfg),
            "--sensor-height", "0.5"]
    assert main([*args, "--out", str(tmp_path / "o1")]) == 0
    err = capsys.readouterr().err
    assert "3 commands that do not change the capture ignored; --verbose lists them" in err
    assert "guiMonitor" not in err
    assert main([*args, "--out", str(tmp_path / "o2"), "--verbose"]) == 0
    err = capsys.readouterr().err
    assert "guiMonitor ignored" in err and "--verbose lists them" not in err


def test_a_recording_started_inside_a_loop_is_found_and_realigned(tmp_path):
    import tdm_oracle as O
    from radarloc.array import detect_mimo
    from test_ti_profiles import _pack

    text = (
        "channelCfg 15 7 0\nadcCfg 2 1\nadcbufCfg -1 0 1 1 1\n"
        "profileCfg 0 77 30 0 30 0 0 60 1 256 10000 0 0 30\n"
        "chirpCfg 0 0 0 0 0 0 0 1\nchirpCfg 1 1 0 0 0 0 0 4\nchirpCfg 2 2 0 0 0 0 0 2\n"
        "frameCfg 0 2 64 0 40 1 0\n"
    )
    cfg = read_ti_config(_cfg(tmp_path, text=text))
    tx, rx = board("IWR1843BOOST").positions(O.LAMBDA, tx=cfg.chirp_tx, rx=cfg.rx)
    az = np.deg2rad(30.0)
    x, _ = O.beats([((8 * np.sin(az), 8 * np.cos(az), 0.0), (0, 0, 0), 1.0)], tx, rx,
                   snr_db=30.0, rng=5, frames=3)
    x = np.moveaxis((800 * x).reshape(3, 3, 4, O.LOOPS, O.N), 3, 1)  # (f, loops, tx, rx, n)
    stream = _pack(x, interleaved=False, swap=True)
    chirp = 4 * O.N * 2 * 2  # bytes of one chirp of all four receivers
    (tmp_path / "c.bin").write_bytes(stream[chirp:])  # the recording starts at chirp 1
    with pytest.warns(RadarlocWarning, match="TX slots rotated by 1 .*first_chirp=2"):
        open_dca1000(tmp_path / "c.bin", config=cfg, board="IWR1843BOOST",
                     partial="drop").read(0, 1)
    cap = open_dca1000(tmp_path / "c.bin", config=cfg, board="IWR1843BOOST", partial="drop",
                       first_chirp=2)
    d = cap.read(0, 1)  # no warning: the slots are the profile's
    assert len(cap) == 2 and not any("rotated" in r for r in cap.report)
    det = detect_mimo(d)
    j = int(np.argmax(det.snr_db))
    assert abs(abs(det.u[j]) - np.sin(az)) < 0.01 and abs(det.range[j] - 8.0) < 0.05
