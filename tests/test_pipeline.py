"""The main job: simulated frames through the pipeline, and `radarloc run`."""

import json

import numpy as np
import pytest

from radarloc import ValidationError
from radarloc.cli import main
from radarloc.pipeline import Pipeline, PipelineConfig, run_pipeline
from radarloc.scenario import builtin_scene


@pytest.fixture(scope="module")
def scene():
    return builtin_scene(rng=0)


def test_vertical_stack_finds_every_point_with_heights(scene):
    objs = Pipeline(estimator="matrix_pencil", sigma=0.001).run(scene.sweep_data).reported()
    truth = scene.truth["stack"]["positions"]
    assert len(objs) == len(truth)
    for p in truth:
        d = np.hypot(objs.positions[:, 1] - p[1], objs.positions[:, 2] - p[2])
        assert d.min() < 0.01
    assert np.isnan(objs.positions[:, 0]).all()  # a vertical stack does not see cross-range


def test_fmcw_heights_and_traversability(scene):
    objs = run_pipeline(scene.fmcw_data, ground_clearance=0.18, vehicle_height=2.1)
    np.testing.assert_allclose(objs.positions[:, 2], [0.15, 2.4], atol=0.01)
    assert objs.traversable.tolist() == ["drive_over", "drive_under"]


def test_config_rejects_unknown_stages():
    with pytest.raises(ValidationError, match="estimator"):
        PipelineConfig(estimator="music")
    with pytest.raises(ValidationError, match="association"):
        PipelineConfig(association="hungarian")
    with pytest.raises(ValidationError, match="SweepData or FMCWData"):
        Pipeline().run(np.zeros(4))
    # the traversability limits and the sensor height are checked when configured, not at
    # the first frame
    with pytest.raises(ValidationError, match="vehicle_height"):
        PipelineConfig(ground_clearance=2.5, vehicle_height=2.0)
    with pytest.raises(ValidationError, match="ground_clearance"):
        PipelineConfig(ground_clearance=-0.1)
    with pytest.raises(ValidationError, match="sensor_height"):
        PipelineConfig(sensor_height=0.0)


def test_radarloc_run_writes_results(tmp_path, capsys):
    assert main(["run", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "ceiling beam" in out and "drive_under" in out
    doc = json.loads((tmp_path / "results.json").read_text())
    assert doc["schema"] == 1 and len(doc["objects"]) >= 6
    rows = (tmp_path / "objects.csv").read_text().splitlines()
    assert rows[0].startswith("x_m,y_m,z_m") and len(rows) == len(doc["objects"]) + 1
    assert (tmp_path / "objects.png").read_bytes()[:4] == b"\x89PNG"
    assert not list(tmp_path.glob(".*"))  # no temporary files left behind
    assert main(["run", "scene.toml"]) == 2


def test_results_show_themselves_briefly():
    # a frame's repr was kilobytes of array dump; now a line (data) or a short table
    import pytest

    from radarloc.scenario import builtin_pipelines, builtin_scene

    scene = builtin_scene(rng=0)
    stack, radar = builtin_pipelines()
    assert repr(scene.fmcw_data).startswith("FMCWData(1 frame x 1 channel x 16 chirps x 256")
    assert len(repr(scene.sweep_data)) < 120
    objs = radar.run(scene.fmcw_data)
    text = repr(objs)
    assert text.splitlines()[0].startswith("ObjectList: 2 objects") and "drive_under" in text
    heights = repr(objs.details["heights"][(0, 0)])
    assert heights.startswith("HeightResult(") and len(heights) < 600
    pd = pytest.importorskip("pandas")
    df = objs.to_dataframe()
    assert isinstance(df, pd.DataFrame) and len(df) == 2
    assert list(df.columns[:6]) == ["x_m", "y_m", "z_m", "sigma_x_m", "sigma_y_m", "sigma_z_m"]
    np.testing.assert_allclose(df["z_m"], objs.positions[:, 2])


def test_objects_csv_lines_end_with_newline_only():
    from radarloc.io import objects_csv
    from radarloc.scenario import builtin_pipelines, builtin_scene

    _, radar = builtin_pipelines()
    text = objects_csv(radar.run(builtin_scene(rng=0).fmcw_data))
    assert "\r" not in text and text.endswith("\n") and len(text.splitlines()) == 3


def test_no_heights_needs_the_chirps_timing():
    from radarloc.data import FMCWData
    from radarloc.waveform import FMCW

    w = FMCW(carrier=77e9, bandwidth=1e9, chirp_duration=40e-6, samples_per_chirp=64,
             sample_rate=2e6, chirps_per_frame=8)
    g = np.random.default_rng(0)
    x = g.standard_normal((1, 1, 8, 64)) + 1j * g.standard_normal((1, 1, 8, 64))
    d = FMCWData(x, w, np.array([[0, 0]]), np.zeros((1, 3)))
    with pytest.raises(ValidationError, match="height='none' lists the MIMO detections"):
        Pipeline(height="none").run(d)
