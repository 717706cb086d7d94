"""Fuzzing the parsers: random and mutated files give a radarloc error, never another one.

The CI profile runs a bounded budget; RADARLOC_HYPOTHESIS=dev runs 500 examples a target.
"""

import tomllib
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from radarloc import RadarlocError
from radarloc.io import load_npz, load_scenario, parse_scenario, read_touchstone

EXAMPLE = (Path(__file__).resolve().parents[1] / "examples" / "parking.toml").read_bytes()

toml_values = st.recursive(
    st.none().map(lambda _: 0) | st.booleans() | st.integers(-10**6, 10**6)
    | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner,
                                                                 max_size=4),
    max_leaves=12,
)
keys = st.sampled_from(["schema", "waveform", "sensor", "target", "ground", "simulation",
                        "pipeline", "scene", "kind", "position_m", "rcs_m2", "points"])


def _ok_or_radarloc_error(fn):
    try:
        fn()
    except RadarlocError:
        pass


@settings(suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(doc=st.dictionaries(keys, toml_values, max_size=8))
def test_random_scenario_documents(doc):
    _ok_or_radarloc_error(lambda: parse_scenario(doc))


@settings(suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_mutated_scenario_files(tmp_path_factory, data):
    raw = bytearray(EXAMPLE)
    for _ in range(data.draw(st.integers(1, 6))):
        op = data.draw(st.sampled_from(["flip", "cut", "insert"]))
        i = data.draw(st.integers(0, len(raw) - 1))
        if op == "flip":
            raw[i] = data.draw(st.integers(0, 255))
        elif op == "cut":
            del raw[i:]
            if not raw:
                raw = bytearray(b"x")
        else:
            raw[i:i] = data.draw(st.binary(max_size=8))
    path = tmp_path_factory.mktemp("fuzz") / "s.toml"
    path.write_bytes(bytes(raw))
    try:
        load_scenario(path)
    except RadarlocError:
        pass
    except tomllib.TOMLDecodeError as exc:  # must never escape
        raise AssertionError(f"raw TOML error escaped: {exc}") from exc


@settings(suppress_health_check=[HealthCheck.function_scoped_fixture], max_examples=30)
@given(blob=st.binary(max_size=300), text=st.text(max_size=300))
def test_garbage_npz_and_touchstone(tmp_path_factory, blob, text):
    d = tmp_path_factory.mktemp("fuzz")
    (d / "x.npz").write_bytes(blob)
    _ok_or_radarloc_error(lambda: load_npz(d / "x.npz"))
    (d / "x.s2p").write_text("# GHz S RI R 50\n" + text)
    _ok_or_radarloc_error(lambda: read_touchstone(d / "x.s2p"))
