"""`radarloc run --data`: recorded files (npz, HDF5, DCA1000) through the pipeline and CLI."""

import json
from pathlib import Path

import numpy as np
import pytest

from radarloc.cli import main
from radarloc.data import FMCWData
from radarloc.io import load_scenario, save_hdf5, save_npz, simulate_scenario, write_dca1000

CAPTURE = Path(__file__).parent / "data" / "capture.toml"


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """The capture scenario simulated, then saved as a DCA1000 .bin (ADC counts), npz, h5."""
    d = tmp_path_factory.mktemp("rec")
    sc = load_scenario(CAPTURE)
    data = simulate_scenario(sc)
    x = data.samples / np.abs(data.samples).max() * 3000
    counts = FMCWData(np.rint(x.real) + 1j * np.rint(x.imag), data.waveform, data.pairs,
                      data.positions)
    return {
        "bin": write_dca1000(d / "cap.bin", counts, n_tx=1),
        "npz": save_npz(d / "cap.npz", data),
        "h5": save_hdf5(d / "cap.h5", data),
    }


@pytest.mark.parametrize("kind", ["bin", "npz", "h5"])
def test_run_on_recorded_data_finds_the_beam(recorded, kind, tmp_path, capsys):
    argv = ["run", str(CAPTURE), "--data", str(recorded[kind]), "--out", str(tmp_path), "-q",
            "--format", "json"]
    assert main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["schema"] == 1 and doc["meta"]["data"] == str(recorded[kind])
    (obj,) = doc["objects"]
    # Quantised to 12 bits of ADC counts or not, the beam at 6 m / 2.4 m is found within
    # 1 cm (the simulation's own accuracy is ~0.3 mm).
    assert abs(obj["y_m"] - 6.0) < 0.01 and abs(obj["z_m"] - 2.4) < 0.01
    assert obj["traversable"] == "drive_under"
    assert json.loads((tmp_path / "results.json").read_text()) == doc


def test_run_formats_and_self_describing_data(recorded, tmp_path, capsys):
    assert main(["run", "--data", str(recorded["h5"]), "--out", str(tmp_path), "--format",
                 "csv", "-q"]) == 0
    rows = capsys.readouterr().out.splitlines()
    assert rows[0].startswith("x_m,y_m,z_m") and len(rows) == 2
    # another input into the same folder: refused (the folder holds the h5 run's results)
    assert main(["run", "--data", str(recorded["npz"]), "--out", str(tmp_path)]) == 2
    assert "holds the output of another run" in capsys.readouterr().err
    assert main(["run", "--data", str(recorded["npz"]), "--out", str(tmp_path), "--force"]) == 0
    cap = capsys.readouterr()
    assert "Objects:" in cap.out and "wrote" in cap.err


def test_run_says_which_frame_of_several_it_processed(recorded, tmp_path, capsys):
    """Recorded data of several frames: the object list is of the first, and the run says
    so (also with -q) and records it in the results' meta: no frame is dropped silently."""
    from radarloc.io import load_npz

    one = load_npz(recorded["npz"])
    two = FMCWData(np.concatenate([one.samples, one.samples[:, ::-1]]), one.waveform,
                   one.pairs, one.positions)
    path = save_npz(tmp_path / "two.npz", two)
    assert main(["run", str(CAPTURE), "--data", str(path), "--out", str(tmp_path / "o"), "-q",
                 "--format", "json"]) == 0
    cap = capsys.readouterr()
    doc = json.loads(cap.out)
    assert "holds 2 frames; the object list is of the first" in cap.err
    assert doc["meta"]["frame"] == 0 and doc["meta"]["frames_in_data"] == 2
    assert main(["run", str(CAPTURE), "--data", str(recorded["npz"]), "--out",
                 str(tmp_path / "p"), "-q", "--format", "json"]) == 0
    cap = capsys.readouterr()
    assert "frames" not in cap.err and json.loads(cap.out)["meta"]["frames_in_data"] == 1


def test_run_rejects_bad_data_with_exit_2(recorded, tmp_path, capsys):
    trunc = tmp_path / "trunc.bin"
    trunc.write_bytes(recorded["bin"].read_bytes()[:1000])
    cases = [
        (["run", str(CAPTURE), "--data", str(trunc)], "whole frames"),
        (["run", "--data", str(recorded["bin"])], "no header"),
        (["run", "--data", str(tmp_path / "x.wav")], "unknown data format"),
        (["run", "--data", str(tmp_path / "none.npz")], "no such file"),
    ]
    for argv, msg in cases:
        assert main([*argv, "--out", str(tmp_path)]) == 2, argv
        assert msg in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:  # refused by the parser, before any work
        main(["run", str(CAPTURE), "--data", str(recorded["bin"]), "--device", "awr0"])
    assert exc.value.code == 2 and "invalid choice: 'awr0'" in capsys.readouterr().err
    # A whole frame plus a partial one: --drop-partial keeps the frame.
    more = tmp_path / "more.bin"
    more.write_bytes(recorded["bin"].read_bytes() + b"\x00\x01" * 10)
    assert main(["run", str(CAPTURE), "--data", str(more), "--out", str(tmp_path)]) == 2
    capsys.readouterr()
    assert main(["run", str(CAPTURE), "--data", str(more), "--drop-partial", "--out",
                 str(tmp_path), "-q"]) == 0
