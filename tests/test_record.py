"""``radarloc run --data CAPTURE --radar-config PROFILE``: every frame, resumable, on Dask."""

import json

import numpy as np
import pytest

from radarloc.cli import main
from radarloc.io import outdir, read_dca1000, read_ti_config
from radarloc.io import recording as rec
from radarloc.pipeline import Pipeline, PipelineConfig
from test_ti_capture import PROFILE, _encode, _packets, _signal


@pytest.fixture(scope="module")
def capture(tmp_path_factory):
    d = tmp_path_factory.mktemp("cap")
    (d / "p.cfg").write_text(PROFILE.format(swap=1, loops=8))
    x = _signal(20, 2, 4, 8, 64, seed=11)
    (d / "cap.bin").write_bytes(_packets(_encode(x, "non-interleaved", swap=True), drop=(9,)))
    return d


def _run(capture, out, *extra):
    return main(["run", "--data", str(capture / "cap.bin"), "--radar-config",
                 str(capture / "p.cfg"), "--board", "iwr1843boost", "--sensor-height", "0.5",
                 "--out", str(out), "-q", *extra])


def test_every_frame_to_jsonl_csv_and_summary(capture, tmp_path, capsys):
    assert _run(capture, tmp_path / "o") == 0
    o = tmp_path / "o"
    lines = (o / "objects.jsonl").read_text().splitlines()
    recs = [json.loads(line) for line in lines]
    assert [r["frame"] for r in recs] == list(range(20))
    assert recs[1]["time_s"] == pytest.approx(0.040)
    assert sum(r["lost_chirps"] > 0 for r in recs) == 1
    csv = (o / "objects.csv").read_text()
    assert csv.startswith("frame,time_s,x_m,y_m,z_m,") and "\r" not in csv
    assert len(csv.splitlines()) == 1 + sum(len(r["objects"]) for r in recs)
    summary = json.loads((o / "summary.json").read_text())
    assert summary["summary"]["frames"] == 20 and summary["frames_resumed"] == 0
    assert "1 UDP packets lost" in summary["report"][0]
    assert outdir.verify(o) == []
    assert "20 frames (20 now, 0 resumed" in capsys.readouterr().out
    # the same objects as the library, frame by frame
    cfg = read_ti_config(capture / "p.cfg")
    d = read_dca1000(capture / "cap.bin", config=cfg, board="IWR1843BOOST", origin=(0, 0, 0.5))
    pipe = Pipeline(PipelineConfig(sensor_height=0.5))
    for k, objs in pipe.run_frames(d):
        got = [np.nan if o["y_m"] is None else o["y_m"] for o in recs[k]["objects"]]
        np.testing.assert_allclose(got, objs.positions[:, 1], rtol=1e-9)


def test_frames_range_and_interrupted_run_resumes(capture, tmp_path, monkeypatch):
    monkeypatch.setattr(rec, "CHUNK_FRAMES", 4)  # frames 3-6, 7-10 finish, 11- is cut
    assert _run(capture, tmp_path / "whole", "--frames", "3:17") == 0
    whole = (tmp_path / "whole" / "objects.jsonl").read_bytes()
    assert [json.loads(x)["frame"] for x in whole.splitlines()] == list(range(3, 17))
    real = rec.process_frames

    def dies_at_frame_11(path, options, config, a, b, kernels):
        if a >= 11:
            raise KeyboardInterrupt
        return real(path, options, config, a, b, kernels)

    monkeypatch.setattr(rec, "process_frames", dies_at_frame_11)
    assert _run(capture, tmp_path / "o", "--frames", "3:17") == 130
    part = tmp_path / "o" / "objects.jsonl.partial"
    assert part.read_bytes() == whole[: len(part.read_bytes())] and part.stat().st_size
    with open(part, "ab") as fh:  # a line cut short by the crash
        fh.write(b'{"frame": 11, "ti')
    monkeypatch.setattr(rec, "process_frames", real)
    assert _run(capture, tmp_path / "o", "--frames", "3:17") == 0
    assert (tmp_path / "o" / "objects.jsonl").read_bytes() == whole
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["frames_resumed"] == 8 and summary["frames_processed_now"] == 6
    assert not part.exists() and outdir.verify(tmp_path / "o") == []


def test_dask_workers_give_the_serial_result(capture, tmp_path):
    pytest.importorskip("distributed")
    assert _run(capture, tmp_path / "serial") == 0
    assert _run(capture, tmp_path / "dask", "--workers", "2") == 0
    for name in ("objects.jsonl", "objects.csv"):
        assert (tmp_path / "serial" / name).read_bytes() == (tmp_path / "dask" / name).read_bytes()


@pytest.mark.parametrize(
    "extra, match",
    [
        (("--frames", "30:40"), "holds 20 frames"),
        (("--frames", "5:2"), "START < STOP"),
        (("--workers", "2", "--scheduler", "tcp://127.0.0.1:1"), "not both"),
    ],
)
def test_bad_record_options(capture, tmp_path, capsys, extra, match):
    try:
        code = _run(capture, tmp_path / "o", *extra)
    except SystemExit as exc:  # argparse refuses it
        code = exc.code
    assert code == 2
    assert match in capsys.readouterr().err


def test_without_a_sensor_height_every_detection_is_listed(tmp_path, capsys):
    import tdm_oracle as O
    from radarloc.array import board
    from test_ti_profiles import _pack

    (tmp_path / "p.cfg").write_text(
        "channelCfg 15 7 0\nadcCfg 2 1\nadcbufCfg -1 0 1 1 1\n"
        "profileCfg 0 77 30 0 30 0 0 60 1 256 10000 0 0 30\n"
        "chirpCfg 0 0 0 0 0 0 0 1\nchirpCfg 1 1 0 0 0 0 0 4\nchirpCfg 2 2 0 0 0 0 0 2\n"
        "frameCfg 0 2 64 0 40 1 0\n"
    )
    tx, rx = board("IWR1843BOOST").positions(O.LAMBDA, tx=(0, 2, 1))
    az, r0 = np.deg2rad(20.0), 6.0
    still = (r0 * np.sin(az), r0 * np.cos(az), 0.8)  # 0.8 m above the radar
    mover = ((-2.0, 9.0, 0.0), (0.0, -3.0, 0.0), 0.7)
    x, _ = O.beats([(still, (0, 0, 0), 1.0), mover], tx, rx, snr_db=25.0, rng=2, frames=2)
    x = np.moveaxis((600 * x).reshape(2, 3, 4, O.LOOPS, O.N), 3, 1)
    (tmp_path / "c.bin").write_bytes(_pack(x, interleaved=False, swap=True))
    out = tmp_path / "o"
    assert main(["run", "--data", str(tmp_path / "c.bin"), "--radar-config",
                 str(tmp_path / "p.cfg"), "--board", "IWR1843BOOST", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert err.count("no --sensor-height") == 1
    recs = [json.loads(line) for line in (out / "objects.jsonl").read_text().splitlines()]
    for r in recs:
        objs = r["objects"]
        assert {o["source"] for o in objs} == {"mimo"}
        assert {o["traversable"] for o in objs} == {"unknown"}
        rng = [np.sqrt(o["x_m"] ** 2 + o["y_m"] ** 2 + o["z_m"] ** 2) for o in objs]
        j = int(np.argmin(np.abs(np.array(rng) - np.linalg.norm(still))))
        o = objs[j]
        assert abs(rng[j] - np.linalg.norm(still)) < 0.01 and abs(o["x_m"] - still[0]) < 0.05
        assert abs(o["z_m"] - still[2]) < 0.1  # from TX2's half-wavelength rise
        assert abs(o["y_m"] - still[1]) < 0.1
        assert abs(o["range_m"] - np.linalg.norm(still)) < 0.01
        assert any(abs(p["velocity_m_s"] + 3.0 * 9 / np.hypot(2, 9)) < 0.1 for p in objs)


def test_folder_of_captures_serial_and_on_dask(capture, tmp_path):
    folder = tmp_path / "fleet"
    folder.mkdir()
    for name, seed in (("a", 1), ("b", 2)):
        x = _signal(9, 2, 4, 8, 64, seed=seed)
        (folder / f"{name}.bin").write_bytes(_encode(x, "non-interleaved", swap=True))
    (folder / "notes.txt").write_text("not a capture")
    args = ["run", "--data", str(folder), "--radar-config", str(capture / "p.cfg"),
            "--sensor-height", "0.5", "-q"]
    assert main([*args, "--out", str(tmp_path / "serial")]) == 0
    top = json.loads((tmp_path / "serial" / "summary.json").read_text())
    assert [c["folder"] for c in top["captures"]] == ["a", "b"]
    assert top["total"]["frames"] == 18
    for name in ("a", "b"):
        alone = tmp_path / f"alone-{name}"
        assert main(["run", "--data", str(folder / f"{name}.bin"), "--radar-config",
                     str(capture / "p.cfg"), "--sensor-height", "0.5", "-q", "--out",
                     str(alone)]) == 0
        got = (tmp_path / "serial" / name / "objects.jsonl").read_bytes()
        assert got == (alone / "objects.jsonl").read_bytes()
        assert outdir.verify(tmp_path / "serial" / name) == []
    assert outdir.verify(tmp_path / "serial") == []
    pytest.importorskip("distributed")
    assert main([*args, "--out", str(tmp_path / "dask"), "--workers", "2"]) == 0
    for name in ("a", "b"):
        for f in ("objects.jsonl", "objects.csv"):
            want = (tmp_path / "serial" / name / f).read_bytes()
            assert (tmp_path / "dask" / name / f).read_bytes() == want


def test_netcdf_objects_with_units(capture, tmp_path):
    xr = pytest.importorskip("xarray")
    pytest.importorskip("h5netcdf")
    assert _run(capture, tmp_path / "o", "--netcdf", "--frames", "0:6") == 0
    ds = xr.open_dataset(tmp_path / "o" / "objects.nc", engine="h5netcdf")
    recs = [json.loads(x) for x in (tmp_path / "o" / "objects.jsonl").read_text().splitlines()]
    ys = [np.nan if o["y_m"] is None else o["y_m"] for r in recs for o in r["objects"]]
    np.testing.assert_array_equal(ds["y_m"].values, ys)
    assert ds["y_m"].attrs == {"long_name": "range", "units": "m"}
    assert ds["time_s"].attrs["units"] == "s" and ds["label"].attrs["long_name"]
    assert ds["frame"].values.tolist() == [r["frame"] for r in recs for _ in r["objects"]]
    ds.close()
    assert outdir.verify(tmp_path / "o") == []


def test_progress_names_frames_a_second(capture, tmp_path, capsys):
    code = main(["run", "--data", str(capture / "cap.bin"), "--radar-config",
                 str(capture / "p.cfg"), "--sensor-height", "0.5",
                 "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 0 and "20/20 frames" in err and "frames/s" in err and "s left" in err
