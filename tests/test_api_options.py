"""Library options are checked as strictly as files: each bad value a ValidationError naming it."""

import json
import os

import numpy as np
import pytest

from radarloc import ValidationError
from radarloc.association import associate, two_antenna_model
from radarloc.geometry import MeasurementModel, multilaterate
from radarloc.multipath import detect_targets, height_finder
from radarloc.spectral import esprit, prony, relax
from radarloc.waveform import FMCW

S = np.array([[-0.2, 0.0], [0.0, 0.0], [0.2, 0.0]])
MODEL = MeasurementModel.monostatic(S)
Z = MODEL.predict([0.1, 5.0])


@pytest.mark.parametrize(
    "kw, says",
    [
        ({"max_iter": -1}, "max_iter=-1"),
        ({"max_iter": 0}, "max_iter=0"),
        ({"max_iter": 2.5}, "max_iter=2.5"),
        ({"xtol": np.nan}, "xtol"),
        ({"xtol": -1e-9}, "xtol"),
        ({"covariance": np.array([[1.0, 0.5, 0], [0, 1.0, 0], [0, 0, 1.0]]) * 1e-6},
         "symmetric"),
    ],
)
def test_multilaterate_options(kw, says):
    with pytest.raises(ValidationError, match=says):
        multilaterate(Z, MODEL, **kw)


def test_working_memory_is_estimated_before_allocating(monkeypatch):
    monkeypatch.setenv("RADARLOC_MAX_MEMORY", "64MiB")
    with pytest.raises(ValidationError, match=r"multilaterate on 1000000 positions would need "
                       r".* over the limit of 64.0 MiB .*chunks of at most \d+ positions"):
        multilaterate(np.broadcast_to(Z, (10**6, 3)), MODEL)
    g = np.random.default_rng(0)
    x = np.exp(2j * np.pi * 0.1 * np.arange(200_000)) + 0.1 * g.standard_normal(200_000)
    with pytest.raises(ValidationError, match="prony on 200000 samples .* over the limit"):
        prony(x, 2)
    with pytest.raises(ValidationError, match="esprit on 20000 samples .* method='relax'"):
        esprit(x[:20_000], 2)
    with pytest.raises(ValidationError, match="model-order estimate"):
        prony(x[:50_000], "mdl")
    model = two_antenna_model(np.array([[-0.5, 0.0], [0.5, 0.0]]))
    det = [np.sort(g.uniform(1, 30, 3000)) for _ in range(3)]
    says = r"associate with \[\d+, \d+, \d+\] detections a channel would need"
    with pytest.raises(ValidationError, match=says):
        associate(det, model, sigma=0.01)


def test_memory_limit_setting_is_checked(monkeypatch):
    from radarloc.limits import memory_limit

    monkeypatch.setenv("RADARLOC_MAX_MEMORY", "12 GiB")
    assert memory_limit() == 12 * 2**30
    monkeypatch.setenv("RADARLOC_MAX_MEMORY", "lots")
    with pytest.raises(ValidationError, match="RADARLOC_MAX_MEMORY='lots'"):
        memory_limit()
    monkeypatch.delenv("RADARLOC_MAX_MEMORY")
    assert 2**29 <= memory_limit() <= 8 * 2**30


def _det():
    model = two_antenna_model(np.array([[-0.5, 0.0], [0.5, 0.0]]))
    truth = np.array([[-3.0, 4.0], [2.5, 6.0]])
    return [np.sort(model.predict(truth)[:, m]) for m in range(3)], model


@pytest.mark.parametrize(
    "change, says",
    [
        (lambda d: [np.vstack([d[0], d[0]]), d[1], d[2]], r"detections\[0\] must be 1-D"),
        (lambda d: [None, d[1], d[2]], r"detections\[0\] is None"),
        (lambda d: None, "detections must be a sequence"),
    ],
)
def test_associate_detections(change, says):
    det, model = _det()
    with pytest.raises(ValidationError, match=says):
        associate(change(det), model, sigma=0.003)


@pytest.mark.parametrize(
    "kw, says",
    [
        ({"seed_rows": (0, 0)}, "two different row indices"),
        ({"seed_rows": (0, 7)}, "two different row indices in 0..2"),
        ({"seed_rows": None or "ab"}, "seed_rows='ab'"),
        ({"merge_distance": -1.0}, "merge_distance"),
        ({"share_cost": np.nan}, "share_cost"),
        ({"share_cost": -1.0}, "share_cost"),
        ({"gate": True}, "booleans"),
    ],
)
def test_associate_options(kw, says):
    det, model = _det()
    with pytest.raises(ValidationError, match=says):
        associate(det, model, sigma=0.003, **kw)


W = FMCW(carrier=77e9, bandwidth=3e9, chirp_duration=64e-6, samples_per_chirp=256,
         sample_rate=4e6)


def _beat():
    g = np.random.default_rng(1)
    t = np.arange(256)
    noise = g.standard_normal(256) + 1j * g.standard_normal(256)
    return np.exp(2j * np.pi * 0.1 * t) + 0.01 * noise


def test_height_finder_options():
    x = _beat()
    with pytest.raises(ValidationError, match="min_range"):
        height_finder(x[None], W, sensor_height=0.5, min_range=-1.0)
    with pytest.raises(ValidationError, match="samples are real but the waveform has complex"):
        height_finder(x.real[None], W, sensor_height=0.5)
    with pytest.raises(ValidationError, match="samples are real"):
        detect_targets(x.real, W)


@pytest.mark.parametrize("scale", [1e-310, 1e-300, 1e300])
def test_relax_is_scale_invariant_down_to_subnormal_samples(scale):
    k = np.arange(64)
    x = np.exp(2j * np.pi * 0.2 * k)
    ref = relax(x, 1)
    r = relax(x * scale, 1)
    assert r.valid.all()
    np.testing.assert_allclose(r.frequencies, ref.frequencies, atol=1e-12)
    np.testing.assert_allclose(r.amplitudes, ref.amplitudes * scale, rtol=1e-9)


@pytest.mark.parametrize("bad", ["Infinity", "-Infinity", "NaN", "1e400"])
def test_results_json_with_non_finite_numbers_is_refused(tmp_path, bad):
    from radarloc.io import read_results_json, write_results_json
    from radarloc.scenario import builtin_pipelines, builtin_scene

    objs = builtin_pipelines()[1].run(builtin_scene(rng=0).fmcw_data)
    p = write_results_json(tmp_path / "r.json", objs, meta={})
    doc = json.loads(p.read_text())
    doc["objects"][0]["y_m"] = "@"
    p.write_text(json.dumps(doc).replace('"@"', bad))
    with pytest.raises(ValidationError, match=r"objects\[0\].y_m|not JSON"):
        read_results_json(p)
    assert os.path.exists(p)
