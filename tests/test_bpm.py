"""BPM-MIMO captures (``bpmCfg``) coded here from TI's documented scheme, against TDM twins.

TI's ``bpmCfg <subFrameIdx> 1 <chirp0Idx> <chirp1Idx>`` (mmWave SDK user guide): both chirps
transmit on the two transmitters of their ``txEnableMask``; ``chirp0`` with phase 0 on both
(TXa+ TXb+), ``chirp1`` with TXb turned by 180 degrees (TXa+ TXb-). The beats are written
here from the scene's geometry (plane waves, the Doppler phase at each chirp's start time,
range-Doppler coupling left to both captures alike), packed by tests/test_ti_profiles.py's
packer, and read back with the profile: the decoded channels must be the TDM capture's of the
same scene.
"""

import numpy as np
import pytest

from radarloc.array import decode_bpm, detect_mimo
from radarloc.errors import ValidationError
from radarloc.io import read_dca1000, read_ti_config
from test_ti_profiles import _pack

C = 299_792_458.0
F0, SLOPE, FS, N, LOOPS = 77e9, 30e12, 5e6, 128, 32
IDLE, RAMP = 20e-6, 40e-6
PERIOD = IDLE + RAMP

PROFILE = """\
sensorStop
flushCfg
dfeDataOutputMode 1
channelCfg 15 {tx_mask} 0
adcCfg 2 1
adcbufCfg -1 0 1 1 1
profileCfg 0 77 20 0 40 0 0 30 1 128 5000 0 0 30
{chirps}
frameCfg 0 {last} 32 0 40 1 0
{bpm}
lowPower 0 0
sensorStart
"""


def _profile(tmp_path, *, bpm: bool, third: bool = False, name="p.cfg"):
    """xwr16xx's BPM demo form (two chirps, TX1+TX2) or its TDM twin; ``third``: the ODS
    form of TI's 68xx people-tracking profiles, a BPM pair of TX1+TX2 and TX3 alone."""
    if bpm:
        chirps = ["chirpCfg 0 0 0 0 0 0 0 3", "chirpCfg 1 1 0 0 0 0 0 3"]
    else:
        chirps = ["chirpCfg 0 0 0 0 0 0 0 1", "chirpCfg 1 1 0 0 0 0 0 2"]
    if third:
        chirps.append("chirpCfg 2 2 0 0 0 0 0 4")
    text = PROFILE.format(tx_mask=7 if third else 3, chirps="\n".join(chirps),
                          last=len(chirps) - 1, bpm="bpmCfg -1 1 0 1" if bpm else "")
    p = tmp_path / name
    p.write_text(text)
    return read_ti_config(p)


def _tx_signal(targets, tx_x, rx_x, slot_time, frames, slots):
    """Beat of each transmitter at each receiver for chirps starting at ``slot_time``.

    Returns (frames, loops, T, R, N) complex: ``slot_time[s]`` is the start of slot ``s``
    within a loop; transmitter ``t`` is evaluated at slot ``t``'s time.
    """
    lam = C / F0
    n = np.arange(N) / FS
    out = np.zeros((frames, LOOPS, len(tx_x), len(rx_x), N), complex)
    for r0, v, u, amp in targets:
        for f in range(frames):
            for t, xt in enumerate(tx_x):
                start = (f * LOOPS + np.arange(LOOPS)) * slots * PERIOD + slot_time[t]
                r = r0 + v * start  # the range at each chirp's start
                fb = 2 * SLOPE * r0 / C + 2 * v / lam  # beat with its Doppler share
                ph = 4 * np.pi * r / lam  # two-way carrier phase
                space = 2 * np.pi * (xt + np.asarray(rx_x)) * u / lam
                beat = 2 * np.pi * fb * n[None, None, :]
                out[f, :, t] += amp * np.exp(1j * (ph[:, None, None] + space[None, :, None] + beat))
    return out


TX_X = np.array([0.0, -2.0]) * (C / F0)  # TX2 two wavelengths from TX1 (xwr16xx boards)
RX_X = -np.arange(4) * (C / F0) / 2


def _captures(tmp_path, targets, noise, rng, frames=2):
    tdm_cfg, bpm_cfg = _profile(tmp_path, bpm=False), _profile(tmp_path, bpm=True, name="b.cfg")
    tdm = _tx_signal(targets, TX_X, RX_X, [0.0, PERIOD], frames, 2)
    # BPM: both transmitters in each chirp, the second chirp with TX2 turned by 180 degrees
    at0 = _tx_signal(targets, TX_X, RX_X, [0.0, 0.0], frames, 2)
    at1 = _tx_signal(targets, TX_X, RX_X, [PERIOD, PERIOD], frames, 2)
    bpm = np.stack([at0[:, :, 0] + at0[:, :, 1], at1[:, :, 0] - at1[:, :, 1]], axis=2)

    def noisy(x):
        return x + noise * (rng.standard_normal(x.shape) + 1j * rng.standard_normal(x.shape))

    (tmp_path / "tdm.bin").write_bytes(_pack(noisy(tdm), interleaved=False, swap=True))
    (tmp_path / "bpm.bin").write_bytes(_pack(noisy(bpm), interleaved=False, swap=True))
    board = "IWR1642BOOST"  # TX_X and RX_X are its antennas
    return (read_dca1000(tmp_path / "tdm.bin", config=tdm_cfg, board=board),
            read_dca1000(tmp_path / "bpm.bin", config=bpm_cfg, board=board), at0)


def test_bpm_profiles_are_read_as_coded_pairs(tmp_path):
    c = _profile(tmp_path, bpm=True)
    assert c.bpm == (0, 1) and c.chirp_tx == (0, 1) and c.chirp_mask == (3, 3)
    assert c.chirp_slot == (0, 0) and "BPM" in repr(c)
    ods = _profile(tmp_path, bpm=True, third=True)
    assert ods.chirp_tx == (0, 1, 2) and ods.chirp_slot == (0, 0, 2) and ods.bpm == (0, 1)
    base = (tmp_path / "p.cfg").read_text()
    for edit, match in (
        (("bpmCfg -1 1 0 1", ""), r"txEnableMask=3: a chirp transmits on one transmitter"),
        (("chirpCfg 1 1 0 0 0 0 0 3", "chirpCfg 1 1 0 0 0 0 0 1"), "txEnableMask are 3 and 1"),
        (("bpmCfg -1 1 0 1", "bpmCfg -1 1 0 5"), "must be two chirps of the frame"),
        (("bpmCfg -1 1 0 1", "bpmCfg -1 2 0 1"), "bpmCfg enabled=2"),
    ):
        (tmp_path / "e.cfg").write_text(base.replace(*edit))
        with pytest.raises(ValidationError, match=match):
            read_ti_config(tmp_path / "e.cfg")


def test_decoding_gives_each_transmitter_at_the_first_chirps_time(tmp_path):
    # Dopplers on the loops' grid (a whole number of cycles over the frame): the alignment
    # of the second chirp is exact, so the decoded channels are each transmitter's alone
    lam = C / F0
    v_bin = lam / (2 * 2 * PERIOD * LOOPS)  # one Doppler cell, m/s
    targets = [(4.0, 3 * v_bin, 0.3, 1000.0), (7.5, -5 * v_bin, -0.2, 700.0)]
    _, bpm, at0 = _captures(tmp_path, targets, 0.0, np.random.default_rng(0), frames=1)
    want = np.moveaxis(at0, 1, 3).reshape(1, 8, LOOPS, N)  # (f, tx * rx, loops, n)
    # the capture holds int16 counts: the decoded channels to within their rounding
    assert np.abs(bpm.samples - want).max() < 1.0
    # every slot at the first chirp's time
    np.testing.assert_array_equal(bpm.chirp_offset, np.zeros(8))
    assert bpm.chirp_interval == pytest.approx(2 * PERIOD)


@pytest.mark.parametrize("speed", [0.0, 1.37, -4.1])
def test_bpm_capture_gives_the_tdm_captures_channels(tmp_path, speed):
    rng = np.random.default_rng(3)
    targets = [(5.3, speed, 0.25, 800.0)]
    tdm, bpm, _ = _captures(tmp_path, targets, 10.0, rng)
    for f in range(2):
        a, b = detect_mimo(tdm, frame=f), detect_mimo(bpm, frame=f)
        i, j = int(np.argmax(a.snr_db)), int(np.argmax(b.snr_db))
        assert abs(a.range[i] - b.range[j]) < 3 * np.hypot(a.range_std[i], b.range_std[j])
        # the scene's Doppler is at the carrier, radarloc's at the mean sample's frequency
        # (0.5 % higher here): both captures alike, within 1 %
        assert abs(a.velocity[i] - speed) < 0.01 * abs(speed) + 3 * a.velocity_std[i]
        assert abs(b.velocity[j] - speed) < 0.01 * abs(speed) + 3 * b.velocity_std[j]
        assert abs(abs(a.u[i]) - 0.25) < 3e-3 and abs(b.u[j] - a.u[i]) < 1e-3
        # the virtual channels themselves (TDM slot phases removed): the same to a few
        # per cent; BPM's decoded noise is half the power of one chirp's
        ra, rb = a.amplitudes[i], b.amplitudes[j]
        rel = np.abs(rb / rb[0] - ra / ra[0])
        assert rel.max() < 0.05, rel
        assert b.snr_db[j] > a.snr_db[i] + 1.5  # two chirps' energy in each channel


def test_decode_bpm_checks_its_arguments():
    x = np.zeros((4, 8, 16), complex)
    with pytest.raises(ValidationError, match="two different slots"):
        decode_bpm(x, pair=(0, 0), receivers=2, slots=2)
    with pytest.raises(ValidationError, match="expected"):
        decode_bpm(x, pair=(0, 1), receivers=3, slots=2)
    lost = np.zeros((4, 8), bool)
    lost[1, 3] = True  # slot 0, receiver 1, loop 3
    _, out = decode_bpm(x, pair=(0, 1), receivers=2, slots=2, lost=lost)
    assert out[1, 3] and out[3, 3] and out.sum() == 2
