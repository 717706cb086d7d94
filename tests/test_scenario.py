"""Scenario TOML: the examples run; every kind of mistake is rejected with its key."""

from pathlib import Path

import pytest

from radarloc.cli import main
from radarloc.io import ScenarioError, load_scenario, parse_scenario, simulate_scenario
from radarloc.pipeline import Pipeline

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.toml"))

BASE = {
    "schema": 1,
    "waveform": {"kind": "stepped", "start_hz": 1e9, "stop_hz": 3e9, "points": 101},
    "sensor": [{"position_m": [-0.5, 0.0, 0.0]}, {"position_m": [0.5, 0.0, 0.0]}],
    "target": [{"kind": "point", "position_m": [0.0, 3.0, 0.0]}],
}


def with_(path, value):
    import copy

    doc = copy.deepcopy(BASE)
    node = doc
    for k in path[:-1]:
        node = node[k]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return doc


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_examples_validate_and_run(path, tmp_path, capsys):
    sc = load_scenario(path)
    objs = Pipeline(sc.pipeline).run(simulate_scenario(sc)).reported()
    assert len(objs) == len(sc.scene.scatterers)
    assert main(["validate", str(path)]) == 0
    assert main(["run", str(path), "--out", str(tmp_path)]) == 0
    assert (tmp_path / "results.json").exists()


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (("waveform", "colour"), "red", r"unknown key\(s\) \['colour'\]"),
        (("waveform", "points"), KeyError, r"missing key\(s\) \['points'\]"),
        (("waveform", "stop_hz"), "3 GHz", "waveform.stop_hz = '3 GHz' must be a finite number"),
        (("waveform", "stop_hz"), 0.5e9, "stop"),
        (("waveform", "kind"), "pulse", "waveform.kind"),
        (("sensor", 0, "position_m"), [0.0, 0.0], r"sensor\[0\].position_m"),
        (("target", 0, "position_m"), [0.5, 0.0, 0.0], r"sensor\[1\] .* is inside target"),
        (("target", 0, "rcs_m2"), -1.0,
         r"target\[0\].rcs_m2=-1.0 is outside the accepted 1e-12 to 1e\+06 m\^2"),
        (("target", 0, "kind"), "tree", r"target\[0\].kind"),
        (("schema",), 2, "schema 1"),
        (("pipeline",), {"estimator": "music"}, "estimator"),
        (("simulation",), {"pairs": [[0, 7]]}, "pairs"),
        (("simulation",), {"frames": 0}, "frames"),
    ],
)
def test_mistakes_are_named(path, value, message):
    with pytest.raises(ScenarioError, match=message):
        parse_scenario(with_(path, value), source="t.toml")


def test_file_level_errors(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("schema = 1\n[waveform\n")
    with pytest.raises(ScenarioError, match="TOML syntax error.*line 2"):
        load_scenario(bad)
    bad.write_bytes(b"\xff\xfe garbage")
    with pytest.raises(ScenarioError, match="not UTF-8"):
        load_scenario(bad)
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load_scenario(tmp_path / "missing.toml")
    assert main(["validate", str(tmp_path / "missing.toml")]) == 2
    assert "no such scenario file" in capsys.readouterr().err
    # an endless device, a folder, a file too large: refused before reading them
    for p, match in (("/dev/zero", "not a regular file"), (tmp_path, "a folder, not a scenario"),
                     (tmp_path / "huge.toml", r"\d+ bytes is not a scenario file")):
        if p == tmp_path / "huge.toml":
            with open(p, "wb") as fh:
                fh.truncate(5 * 2**20)  # sparse: no disk used
        with pytest.raises(ScenarioError, match=match):
            load_scenario(p)
        assert main(["validate", str(p)]) == 2
        assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_huge_integers_are_rejected_not_crashed(tmp_path):
    # Found by fuzz/run.py: a 41-digit integer reached np.isfinite and raised TypeError.
    from radarloc.io import ScenarioError, load_scenario

    src = (Path(__file__).resolve().parents[1] / "examples" / "parking.toml").read_text()
    bad = tmp_path / "big.toml"
    bad.write_text(src.replace("samples_per_chirp = 256", "samples_per_chirp = " + "9" * 41))
    with pytest.raises(ScenarioError, match="samples_per_chirp .* too large"):
        load_scenario(bad)
