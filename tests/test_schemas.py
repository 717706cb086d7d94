"""The JSON Schemas shipped with radarloc agree with the files it writes and reads.

Validated with the `jsonschema` package (a test-only dependency): every output file
radarloc writes passes its schema, every example scenario passes, and documents the parsers
refuse for their keys or types the schemas refuse too.
"""

import json
import pathlib
import tomllib

import jsonschema
import numpy as np
import pytest
from referencing import Registry, Resource

from radarloc.cli import main
from radarloc.io import SCHEMAS, ScenarioError, json_schema, parse_scenario, schema_path

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"


def _validator(name):
    schemas = {n: json_schema(n) for n in SCHEMAS}
    registry = Registry().with_resources(
        (f"{n}.schema.json", Resource.from_contents(s)) for n, s in schemas.items()
    )
    cls = jsonschema.validators.validator_for(schemas[name])
    cls.check_schema(schemas[name])
    return cls(schemas[name], registry=registry)


def test_schemas_are_shipped_and_valid():
    for name in SCHEMAS:
        assert schema_path(name).is_file()
        _validator(name)


def test_results_json_of_every_run_kind(tmp_path, capsys):
    v = _validator("results")
    for args in ([], [str(EXAMPLES / "mimo.toml")], [str(EXAMPLES / "two_antennas.toml")]):
        out = tmp_path / f"o{len(list(tmp_path.iterdir()))}"
        assert main(["run", *args, "--out", str(out), "-q"]) == 0
        doc = json.loads((out / "results.json").read_text())
        v.validate(doc)
        assert doc["objects"]
    capsys.readouterr()
    bad = dict(doc, objects=[dict(doc["objects"][0], label="phantom")])
    with pytest.raises(jsonschema.ValidationError):
        v.validate(bad)


def test_objects_jsonl_lines(tmp_path, capsys):
    import tdm_oracle as O
    from radarloc.data import FMCWData
    from radarloc.io import write_dca1000
    from test_mimo import PAIRS, W, _object_at

    profile = (
        "channelCfg 15 7 0\nadcCfg 2 1\nadcbufCfg -1 0 0 1 1\n"
        "profileCfg 0 77 7 0 53 0 0 60 1 256 10000 0 0 30\n"
        "chirpCfg 0 0 0 0 0 0 0 1\nchirpCfg 1 1 0 0 0 0 0 2\nchirpCfg 2 2 0 0 0 0 0 4\n"
        "frameCfg 0 2 64 0 40 1 0\n"
    )
    (tmp_path / "p.cfg").write_text(profile)
    tx, rx = O.single_row(height=0.5)
    x, _ = O.beats([_object_at(6.0, 10.0)], tx, rx, snr_db=20.0, rng=1, frames=2, rho=-0.5)
    write_dca1000(tmp_path / "c.bin", FMCWData(np.round(x * 300), W, PAIRS, np.vstack([tx, rx])),
                  n_tx=3)
    assert main(["run", "--data", str(tmp_path / "c.bin"), "--radar-config",
                 str(tmp_path / "p.cfg"), "--sensor-height", "0.5", "--out",
                 str(tmp_path / "o"), "-q"]) == 0
    capsys.readouterr()
    v = _validator("objects")
    lines = (tmp_path / "o" / "objects.jsonl").read_text().splitlines()
    assert len(lines) == 2
    for line in lines:
        v.validate(json.loads(line))


def test_every_example_scenario_passes_and_bad_keys_fail_both():
    v = _validator("scenario")
    docs = {p.name: tomllib.loads(p.read_text()) for p in sorted(EXAMPLES.glob("*.toml"))}
    assert "mimo.toml" in docs
    for name, doc in docs.items():
        v.validate(doc)  # the schema takes it
        parse_scenario(doc, source=name)  # and so does radarloc
    base = docs["parking.toml"]
    edits = [
        lambda d: d.update(colour="red"),  # an unknown table
        lambda d: d["waveform"].update(carrier_ghz=77),  # an unknown key
        lambda d: d["waveform"].update(samples_per_chirp="256"),  # a string for a count
        lambda d: d["target"][0].update(kind="tree"),
        lambda d: d["simulation"].update(frames=0) if "simulation" in d else d.update(
            simulation={"frames": 0}),
        lambda d: d.update(radar={"board": "AWR1843BOOST", "position_m": [0, 0, 0.5],
                                  "chirp_period_s": 1e-4}),  # sensors and a radar
    ]
    for edit in edits:
        doc = json.loads(json.dumps(base))
        edit(doc)
        with pytest.raises(jsonschema.ValidationError):
            v.validate(doc)
        with pytest.raises(ScenarioError):
            parse_scenario(doc, source="edited")


def test_tof_json_and_objects_html(capsys):
    import skrf

    from radarloc.pipeline import ObjectList

    s1p = pathlib.Path(skrf.__file__).parent / "data" / "delay_short.s1p"
    assert main(["tof", str(s1p), "--order", "1", "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["echoes"][0]["s"] == "S11" and doc["echoes"][0]["delay_s"] > 0
    objs = ObjectList(np.array([[0.0, 5.0, 1.0]]), np.zeros((1, 3, 3)), np.array(["real"]),
                      np.zeros(1), np.array(["obstacle"]), np.array(["<height>"]))
    page = objs._repr_html_()
    assert page.count("<tr>") == 2 and "&lt;height&gt;" in page and "5.000" in page


def test_every_table_command_prints_json(capsys):
    assert main(["demo", "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["rows"] and {"target", "method", "error_m"} <= set(doc["rows"][0])
    assert main(["reproduce", "shishanov-table1", "--format", "json", "-q"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["reproduction"] == "shishanov-table1" and doc["rows"][0]["truth_m"] > 0
