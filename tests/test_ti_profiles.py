"""Real TI mmWave SDK profiles (tests/data/ti_profiles, sources in tests/data/README.md).

Each profile is read, and a capture of it is packed here with numpy from TI's documented
layouts (SWRA581: 2-lane non-interleaved complex values in groups ``I0 I1 Q0 Q1``, or
``Q0 Q1 I0 I1`` with ``adcbufCfg`` SampleSwap 1; 4-lane interleaved samples ``I(lane 0..3)
Q(lane 0..3)``; frame, loop, chirp slot, receiver in time order) with one echo at a known
range: the reader and the MIMO detector must put it at that range in every frame. The
packing is this file's own (not radarloc's writer) and is checked value by value against
the struct-based packer of tests/test_ti_capture.py.
"""

from pathlib import Path

import numpy as np
import pytest

from radarloc.array import detect_mimo
from radarloc.io import read_dca1000, read_ti_config

DATA = Path(__file__).parent / "data" / "ti_profiles"
PROFILES = sorted(DATA.glob("*.cfg"))
C = 299_792_458.0


def _pack(x: np.ndarray, *, interleaved: bool, swap: bool) -> bytes:
    """int16 bytes of complex samples (frames, loops, slots, rx, n) in TI's capture order."""
    x = np.rint(x.real) + 1j * np.rint(x.imag)
    first, second = (x.imag, x.real) if swap else (x.real, x.imag)
    if not interleaved:  # each receiver's chirp in turn, two samples a group of four values
        # (the pairs run on through the stream: SWRA581's reader takes values four at a time)
        f = x.shape[0]
        g = np.concatenate([first.reshape(f, -1, 2), second.reshape(f, -1, 2)], axis=-1)
    else:  # sample by sample, four lanes side by side (lanes past the receivers zero)
        lanes = np.zeros(x.shape[:3] + (4, x.shape[-1]))
        a, b = lanes.copy(), lanes.copy()
        a[..., : x.shape[3], :], b[..., : x.shape[3], :] = first, second
        g = np.concatenate([np.moveaxis(a, -2, -1), np.moveaxis(b, -2, -1)], axis=-1)
    return np.asarray(g, "<i2").tobytes()


def _echo(config, frames: int, r0: float, rng) -> np.ndarray:
    """One still echo at range r0 in every channel, (frames, loops, slots, rx, n)."""
    w = config.waveform
    n = np.arange(w.samples_per_chirp)
    fb = 2 * w.slope * r0 / C  # the beat of a point at r0
    shape = (frames, w.chirps_per_frame, len(config.chirp_tx), len(config.rx))
    phase = rng.uniform(0, 2 * np.pi, shape[2:])[None, None, :, :, None]
    x = 1500 * np.exp(2j * np.pi * fb * n / w.sample_rate + 1j * phase) * np.ones(shape + (1,))
    return x + 6 * (rng.standard_normal(x.shape) + 1j * rng.standard_normal(x.shape))


def test_the_packer_equals_the_value_by_value_one():
    from test_ti_capture import _encode

    g = np.random.default_rng(1)
    x = np.rint(g.normal(0, 300, (2, 3, 2, 4, 8)) + 1j * np.rint(g.normal(0, 300, (2, 3, 2, 4, 8))))
    for interleaved in (False, True):
        for swap in (False, True):
            lay = "interleaved" if interleaved else "non-interleaved"
            want = _encode(np.moveaxis(x, 1, 3), lay, swap=swap)  # (f, tx, rx, loops, n)
            assert _pack(x, interleaved=interleaved, swap=swap) == want


def test_the_corpus_holds_every_kind():
    kinds = {(read_ti_config(p).interleaved, len(read_ti_config(p).chirp_tx)) for p in PROFILES}
    assert len(PROFILES) >= 26 and {(True, 1), (True, 3), (False, 1), (False, 3)} <= kinds


@pytest.mark.parametrize("path", PROFILES, ids=lambda p: p.stem)
def test_each_real_profile_reads_and_its_capture_finds_the_echo(tmp_path, path):
    config = read_ti_config(path)
    w = config.waveform
    assert config.rx and config.chirp_tx and w.samples_per_chirp >= 1
    if config.channel_factors:  # TI's table of the device: the enabled pairs picked
        assert len(config.channel_gain) == len(config.chirp_tx) * len(config.rx)
    # an echo at 40 % of the unambiguous range, at least 8 range cells out
    r0 = max(0.4 * w.max_range, 8 * w.range_resolution)
    rng = np.random.default_rng(abs(hash(path.name)) % 2**32)
    frames = 2
    cap = tmp_path / "adc_data.bin"
    cap.write_bytes(_pack(_echo(config, frames, r0, rng), interleaved=config.interleaved,
                          swap=config.iq_swap))
    data = read_dca1000(cap, config=config)
    assert data.samples.shape == (frames, len(config.chirp_tx) * len(config.rx),
                                  w.chirps_per_frame, w.samples_per_chirp)
    assert data.lost is None
    for f in range(frames):
        det = detect_mimo(data, frame=f)
        j = int(np.argmax(det.snr_db))
        assert abs(det.range[j] - r0) < w.range_resolution / 2, (f, det.range, r0)


def test_ti_table_of_channel_factors_is_read_by_the_enabled_pairs(tmp_path):
    # an xwr18xx profile with TX1, TX3, TX2 in time order and RX1, RX3, RX4: TI's 12-pair
    # table is indexed tx * 4 + rx whatever is enabled
    text = (DATA / "rospkg-radar-lab_1843es1_long_range_3d.cfg").read_text()
    table = [complex(0.1 * (t + 1), 0.01 * (r + 1)) for t in range(3) for r in range(4)]
    line = "compRangeBiasAndRxChanPhase 0.05 " + " ".join(f"{g.real:g} {g.imag:g}" for g in table)
    text = text.replace("channelCfg 15 7 0", "channelCfg 13 7 0")
    text = text.replace("compRangeBiasAndRxChanPhase 0.0" + " 1 0" * 12, line)
    p = tmp_path / "p.cfg"
    p.write_text(text)
    c = read_ti_config(p)
    assert c.chirp_tx == (0, 2, 1) and c.rx == (0, 2, 3)
    want = [table[t * 4 + r] for t in (0, 2, 1) for r in (0, 2, 3)]
    np.testing.assert_allclose(c.channel_gain, want, rtol=0, atol=1e-12)
    assert c.range_bias == 0.05
    assert any("as TI's SDK reads it" in n for n in c.notes)


def test_numbers_read_as_tis_cli_reads_them(tmp_path):
    c = read_ti_config(DATA / "rospkg-radar-lab_1443es1_mid_range_3d.cfg")  # 'chirpCfg ... 4a'
    assert c.chirp_tx == (0, 2, 1)
    note = [n for n in c.notes if "'4a'" in n]
    assert len(note) == 1 and "1443es1_mid_range_3d.cfg:24" in note[0] and "atoi" in note[0]
    text = (DATA / "toolbox_AOP_6m_default.cfg").read_text().replace("60.75 30.00", "60.75 30.0x")
    p = tmp_path / "p.cfg"
    p.write_text(text)
    c = read_ti_config(p)
    assert c.idle_time == pytest.approx(30e-6)
    assert any("idleTime='30.0x' read as 30, as TI's CLI reads it (atof)" in n for n in c.notes)
    from radarloc.errors import ValidationError

    for bad, match in (("60.75 x30", "idleTime='x30' is not a number"),
                       ("60.75 nan", "idleTime='nan' must be finite")):
        p.write_text(text.replace("60.75 30.0x", bad))
        with pytest.raises(ValidationError, match=match):
            read_ti_config(p)


def test_samples_past_the_ramp_are_read_with_a_note():
    c = read_ti_config(DATA / "toolbox_level_sense_1443.cfg")  # TI's: 7 + 136.5 > 139.33 us
    assert c.waveform.samples_per_chirp == 1024
    assert any("after rampEndTime 139.33 us" in n for n in c.notes)
