"""DCA1000 raw captures and HDF5 files: hand-built oracles, round trips and bad files."""

import numpy as np
import pytest

from radarloc.data import FMCWData, SweepData
from radarloc.errors import RadarlocWarning, ValidationError
from radarloc.io import (
    load_hdf5,
    load_npz,
    read_dca1000,
    save_hdf5,
    save_npz,
    write_dca1000,
)
from radarloc.io.dca1000 import DCA1000_DEVICES, dca1000_frame_values
from radarloc.waveform import FMCW, SteppedFrequency


def _wave(n=2, loops=1, complex_beat=True):
    return FMCW(
        carrier=77e9,
        bandwidth=3e9,
        chirp_duration=60e-6,
        samples_per_chirp=n,
        sample_rate=n / 50e-6,
        chirps_per_frame=loops,
        complex_beat=complex_beat,
    )


TX1 = [[0.0, 0.0, 0.5]]
RX2 = [[0.001, 0.0, 0.5], [0.003, 0.0, 0.5]]


def _bin(tmp_path, values, name="cap.bin"):
    p = tmp_path / name
    np.asarray(values, "<i2").tofile(p)
    return p


def test_non_interleaved_complex_by_hand(tmp_path):
    # TI's xWR16xx/18xx layout: per chirp, rx0's samples then rx1's, in groups I0 I1 Q0 Q1.
    p = _bin(tmp_path, [1, 2, 3, 4, 5, 6, 7, 8])
    d = read_dca1000(p, waveform=_wave(), tx_positions=TX1, rx_positions=RX2)
    assert d.samples.shape == (1, 2, 1, 2)
    np.testing.assert_array_equal(d.samples[0, 0, 0], [1 + 3j, 2 + 4j])
    np.testing.assert_array_equal(d.samples[0, 1, 0], [5 + 7j, 6 + 8j])
    assert d.pairs.tolist() == [[0, 1], [0, 2]]
    np.testing.assert_array_equal(d.positions, np.vstack([TX1, RX2]))


def test_interleaved_complex_by_hand(tmp_path):
    # xWR12xx/14xx: sample n of four lanes together, I of all lanes then Q of all lanes;
    # unused lanes carry zeros.
    p = _bin(tmp_path, [1, 2, 0, 0, 3, 4, 0, 0, 5, 6, 0, 0, 7, 8, 0, 0])
    d = read_dca1000(p, waveform=_wave(), tx_positions=TX1, rx_positions=RX2, device="xwr14xx")
    np.testing.assert_array_equal(d.samples[0, 0, 0], [1 + 3j, 5 + 7j])
    np.testing.assert_array_equal(d.samples[0, 1, 0], [2 + 4j, 6 + 8j])


def test_real_and_tdm_order_by_hand(tmp_path):
    # Two transmitters, one loop: chirp of tx0 (rx0, rx1), then chirp of tx1.
    p = _bin(tmp_path, [1, 2, 3, 4, 5, 6, 7, 8])
    d = read_dca1000(
        p,
        waveform=_wave(complex_beat=False),
        tx_positions=[[0, 0, 0.4], [0, 0, 0.6]],
        rx_positions=RX2,
    )
    assert d.samples.dtype.kind == "f" and d.samples.shape == (1, 4, 1, 2)
    np.testing.assert_array_equal(d.samples[0, :, 0], [[1, 2], [3, 4], [5, 6], [7, 8]])
    assert d.pairs.tolist() == [[0, 2], [0, 3], [1, 2], [1, 3]]


@pytest.mark.parametrize("device", sorted(DCA1000_DEVICES))
@pytest.mark.parametrize("complex_beat", [True, False])
def test_round_trip_every_layout(tmp_path, device, complex_beat):
    gen = np.random.default_rng(1)
    w = _wave(n=8, loops=3, complex_beat=complex_beat)
    n_tx, n_rx = 2, 3
    shape = (4, n_tx * n_rx, 3, 8)
    x = gen.integers(-2000, 2000, shape).astype(float)
    if complex_beat:
        x = x + 1j * gen.integers(-2000, 2000, shape)
    tx = [[0, 0, 0.4], [0, 0, 0.6]]
    rx = [[0.01 * i, 0, 0.5] for i in range(n_rx)]
    pos = np.vstack([tx, rx])
    pairs = [(t, n_tx + r) for t in range(n_tx) for r in range(n_rx)]
    p = write_dca1000(tmp_path / "c.bin", FMCWData(x, w, pairs, pos), n_tx=n_tx, device=device)
    per = dca1000_frame_values(w, n_tx=n_tx, n_rx=n_rx, device=device)
    assert p.stat().st_size == 2 * 4 * per
    back = read_dca1000(p, waveform=w, tx_positions=tx, rx_positions=rx, device=device)
    np.testing.assert_array_equal(back.samples, x)
    part = read_dca1000(
        p, waveform=w, tx_positions=tx, rx_positions=rx, device=device, first_frame=1,
        max_frames=2,
    )
    np.testing.assert_array_equal(part.samples, x[1:3])


def test_bad_captures_name_the_problem(tmp_path):
    kw = dict(waveform=_wave(), tx_positions=TX1, rx_positions=RX2)
    with pytest.raises(ValidationError, match="no such file"):
        read_dca1000(tmp_path / "none.bin", **kw)
    (tmp_path / "empty.bin").write_bytes(b"")
    with pytest.raises(ValidationError, match="empty"):
        read_dca1000(tmp_path / "empty.bin", **kw)
    (tmp_path / "odd.bin").write_bytes(b"\x00" * 17)
    with pytest.raises(ValidationError, match="17 bytes"):
        read_dca1000(tmp_path / "odd.bin", **kw)
    p = _bin(tmp_path, np.arange(8 * 3 + 5))  # three frames and 5 values of a fourth
    with pytest.raises(ValidationError, match="3 whole frames and 5 values over.*8 values"):
        read_dca1000(p, **kw)
    assert read_dca1000(p, partial="drop", **kw).samples.shape[0] == 3
    with pytest.raises(ValidationError, match="device="):
        read_dca1000(p, device="awr9999", **kw)
    with pytest.raises(ValidationError, match="adc_bits"):
        read_dca1000(p, adc_bits=10, **kw)
    with pytest.raises(ValidationError, match="first_frame=3"):
        read_dca1000(p, partial="drop", first_frame=3, **kw)
    # complex pairs run through the stream: an odd count a chirp pairs across chirps, an odd
    # count a frame cannot be
    with pytest.raises(ValidationError, match="3 complex samples a frame .* must hold an even"):
        read_dca1000(p, waveform=_wave(n=3), tx_positions=TX1, rx_positions=[[0, 0, 0]])
    with pytest.raises(ValidationError, match="4 receive lanes"):
        read_dca1000(p, waveform=_wave(), tx_positions=TX1, rx_positions=[[0, 0, 0]] * 5,
                     device="xwr14xx")


def test_12_bit_sign_extension(tmp_path):
    p = _bin(tmp_path, [4095, 2047, 2048, 1, 0, 0, 0, 0])
    with pytest.warns(RadarlocWarning, match="25.0% of the values are at the 12-bit ADC's"):
        d = read_dca1000(p, waveform=_wave(), tx_positions=TX1, rx_positions=RX2, adc_bits=12)
    np.testing.assert_array_equal(d.samples[0, 0, 0], [-1 - 2048j, 2047 + 1j])


def test_hdf5_round_trip_and_npz_agree(tmp_path):
    gen = np.random.default_rng(0)
    w = _wave(n=16, loops=2)
    x = gen.normal(size=(3, 2, 2, 16)) + 1j * gen.normal(size=(3, 2, 2, 16))
    f = FMCWData(x, w, [(0, 1), (0, 2)], np.vstack([TX1, RX2]))
    sw = SteppedFrequency(start=1e9, stop=3e9, points=11)
    s = SweepData(gen.normal(size=(1, 1, 11)) + 0j, sw, [(0, 0)], [[0, 0, 0]])
    for d in (f, s):
        a = load_hdf5(save_hdf5(tmp_path / "d.h5", d))
        b = load_npz(save_npz(tmp_path / "d.npz", d))
        for back in (a, b):
            assert type(back) is type(d)
            np.testing.assert_array_equal(back.pairs, d.pairs)
            np.testing.assert_array_equal(back.positions, d.positions)
        arr = "samples" if isinstance(d, FMCWData) else "s"
        np.testing.assert_array_equal(getattr(a, arr), getattr(d, arr))
    assert load_hdf5(save_hdf5(tmp_path / "g.h5", f, group="run1"), group="run1").waveform == w


def test_bad_hdf5_files(tmp_path):
    import h5py

    with pytest.raises(ValidationError, match="no such file"):
        load_hdf5(tmp_path / "none.h5")
    (tmp_path / "junk.h5").write_bytes(b"not hdf5 at all")
    with pytest.raises(ValidationError, match="not a readable HDF5"):
        load_hdf5(tmp_path / "junk.h5")
    with h5py.File(tmp_path / "partial.h5", "w") as fh:
        fh.attrs["schema"] = 1
        fh.attrs["kind"] = "fmcw"
    with pytest.raises(ValidationError, match="missing field"):
        load_hdf5(tmp_path / "partial.h5")
    with pytest.raises(ValidationError, match="no group"):
        load_hdf5(tmp_path / "partial.h5", group="nope")
