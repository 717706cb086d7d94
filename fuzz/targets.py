"""Fuzz targets: every parser and the public entry points, driven by hypothesis.

Each target draws one input and calls radarloc. A radarloc error (``RadarlocError``, the
documented rejection of bad input) or a result is fine; anything else (another exception, a
hang past the per-input limit, a memory blow-up past the address-space limit) is an
*unexpected* outcome and is recorded with the input. ``python fuzz/run.py`` runs them all.
"""

from __future__ import annotations

import io
import json
import tempfile
import warnings
from pathlib import Path

import numpy as np
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.toml"))
SWEEPS = sorted((ROOT / "examples" / "sweeps").glob("*.toml"))
TMP = Path(tempfile.mkdtemp(prefix="radarloc-fuzz-"))

finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
wild = st.one_of(
    finite,
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, -1e300, 5e-324, np.nan, np.inf]),
)
toml_values = st.recursive(
    st.booleans() | st.integers(-(10**12), 10**12) | wild | st.text(max_size=10),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=16,
)


def mutate(data, raw: bytes) -> bytes:
    """Flip, cut, insert or duplicate bytes of a valid file (1-6 edits)."""
    b = bytearray(raw)
    for _ in range(data.draw(st.integers(1, 6), label="edits")):
        op = data.draw(st.sampled_from(["flip", "cut", "insert", "dup", "digit"]), label="op")
        i = data.draw(st.integers(0, max(len(b) - 1, 0)), label="at")
        if op == "flip" and b:
            b[i] = data.draw(st.integers(0, 255))
        elif op == "cut":
            del b[i:]
        elif op == "insert":
            b[i:i] = data.draw(st.binary(max_size=16))
        elif op == "dup" and b:
            j = data.draw(st.integers(i, len(b)))
            b[j:j] = b[i:j][:4096]
        elif op == "digit":  # huge or odd numbers where digits were
            b[i:i] = data.draw(st.sampled_from([b"9" * 40, b"1e999", b"-", b"nan", b"\xff"]))
    return bytes(b)


def _file(name: str, raw: bytes) -> Path:
    p = TMP / name
    p.write_bytes(raw)
    return p


# --- parsers -----------------------------------------------------------------------------


def scenario_documents(data):
    from radarloc.io import parse_scenario

    keys = st.sampled_from(
        [
            "schema",
            "waveform",
            "sensor",
            "target",
            "ground",
            "simulation",
            "pipeline",
            "kind",
            "position_m",
            "rcs_m2",
            "points",
            "snr_db",
        ]
    )
    doc = data.draw(st.dictionaries(keys | st.text(max_size=6), toml_values, max_size=8))
    if data.draw(st.booleans()):
        doc["schema"] = 1
    parse_scenario(doc)


def scenario_files(data):
    from radarloc.io import load_scenario

    src = data.draw(st.sampled_from(EXAMPLES))
    load_scenario(_file("s.toml", mutate(data, src.read_bytes())))


#: Values that break a file by their type or size rather than their bytes.
_STRUCTURAL = st.one_of(
    st.sampled_from([True, False, "x", "", [], {}, [1, 2], {"a": 1}, [[1]], 10**15, 2**53,
                     -(2**63), 1e308, -1e308, 1e-300, float("nan"), float("inf")]),
    st.integers(10**6, 10**12),  # sizes that would exhaust memory before any check
    toml_values,
)


def _leaves(doc, path=()):
    """Every (path, value) of a nested dict / list document, tables and lists included."""
    yield path, doc
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from _leaves(v, (*path, i))


def structural(data, doc):
    """Swap 1-4 values of a parsed document for values of another type or a huge size."""
    import copy

    doc = copy.deepcopy(doc)
    for _ in range(data.draw(st.integers(1, 4), label="swaps")):
        spots = [p for p, _ in _leaves(doc) if p]
        path = data.draw(st.sampled_from(spots), label="where")
        parent = doc
        for k in path[:-1]:
            parent = parent[k]
        parent[path[-1]] = data.draw(_STRUCTURAL, label="value")
    return doc


_PARSED: dict = {}


def scenario_structure(data):
    """Valid example scenarios with values swapped for other types and huge sizes."""
    import tomllib

    from radarloc.io import parse_scenario

    if not _PARSED:
        _PARSED.update({p.name: tomllib.loads(p.read_text()) for p in EXAMPLES})
    name = data.draw(st.sampled_from(sorted(_PARSED)))
    parse_scenario(structural(data, _PARSED[name]))


def sweep_specs(data):
    from radarloc.io.sweep import load_sweep_spec, parse_sweep_spec

    if data.draw(st.booleans()):
        src = data.draw(st.sampled_from(SWEEPS))
        load_sweep_spec(_file("w.toml", mutate(data, src.read_bytes())))
    else:
        keys = st.sampled_from(
            ["schema", "study", "trials", "seed", "grid", "fixed", "chunk_trials", "mode"]
        )
        doc = data.draw(st.dictionaries(keys, toml_values, max_size=8))
        parse_sweep_spec(doc)


def _valid_touchstone() -> bytes:
    lines = ["! radarloc fuzz seed", "# GHz S RI R 50"]
    for k in range(12):
        f = 1 + k * 0.1
        vals = " ".join(f"{np.cos(k + j):.4f} {np.sin(k + j):.4f}" for j in range(4))
        lines.append(f"{f:.2f} {vals}")
    return ("\n".join(lines) + "\n").encode()


TOUCHSTONE = _valid_touchstone()


def touchstone(data):
    from radarloc.io import read_touchstone

    if data.draw(st.booleans()):
        raw = mutate(data, TOUCHSTONE)
    else:
        raw = ("# GHz S RI R 50\n" + data.draw(st.text(max_size=300))).encode("utf-8", "replace")
    ext = data.draw(st.sampled_from([".s2p", ".s1p", ".s3p", ".snp"]))
    read_touchstone(_file("t" + ext, raw))


def _valid_containers():
    from radarloc.data import FMCWData, SweepData
    from radarloc.io import save_hdf5, save_npz
    from radarloc.waveform import FMCW, SteppedFrequency

    w = FMCW(
        carrier=77e9,
        bandwidth=3e9,
        chirp_duration=64e-6,
        samples_per_chirp=16,
        sample_rate=16 / 64e-6,
        chirps_per_frame=2,
    )
    f = FMCWData(np.ones((1, 1, 2, 16), complex), w, [(0, 0)], [[0, 0, 0.5]])
    s = SweepData(
        np.ones((1, 1, 8), complex),
        SteppedFrequency(start=1e9, stop=2e9, points=8),
        [(0, 0)],
        [[0, 0, 0]],
    )
    out = {}
    for name, d in (("f", f), ("s", s)):
        out[f"{name}.npz"] = save_npz(TMP / f"valid-{name}.npz", d).read_bytes()
        out[f"{name}.h5"] = save_hdf5(TMP / f"valid-{name}.h5", d).read_bytes()
    return out


_CONTAINERS: dict = {}


def containers(data):
    from radarloc.io import load_hdf5, load_npz

    if not _CONTAINERS:
        _CONTAINERS.update(_valid_containers())
    name = data.draw(st.sampled_from(sorted(_CONTAINERS)))
    raw = (
        mutate(data, _CONTAINERS[name])
        if data.draw(st.booleans())
        else data.draw(st.binary(max_size=400))
    )
    path = _file("c" + name[1:], raw)
    (load_npz if name.endswith(".npz") else load_hdf5)(path)


def _hostile_h5(data, path: Path) -> None:
    """A radarloc HDF5 file whose samples point elsewhere or declare a huge size."""
    import h5py

    fields = {
        "schema": 1, "kind": "fmcw", "waveform_carrier": 77e9, "waveform_bandwidth": 3e9,
        "waveform_chirp_duration": 64e-6, "waveform_samples_per_chirp": 16,
        "waveform_sample_rate": 16 / 64e-6, "waveform_chirps_per_frame": 2,
        "waveform_complex_beat": True,
    }
    kind = data.draw(st.sampled_from(["external_link", "soft_loop", "external_raw", "virtual",
                                      "huge", "strings", "attr_array", "group"]))
    with h5py.File(path, "w") as f:
        for k, v in fields.items():
            f.attrs[k] = v
        f["pairs"] = np.array([[0, 0]])
        f["positions"] = np.array([[0.0, 0.0, 0.5]])
        shape = (1, 1, 2, 16)
        if kind == "external_link":
            f["samples"] = h5py.ExternalLink(str(TMP / "other.h5"), "/samples")
        elif kind == "soft_loop":
            f["samples"] = h5py.SoftLink("/samples")
        elif kind == "external_raw":
            f.create_dataset("samples", shape=shape, dtype="<c16",
                             external=[("/etc/hostname", 0, h5py.h5f.UNLIMITED)])
        elif kind == "virtual":
            lay = h5py.VirtualLayout(shape=shape, dtype="<c16")
            lay[:] = h5py.VirtualSource("missing.h5", "samples", shape=shape)
            f.create_virtual_dataset("samples", lay)
        elif kind == "huge":
            n = data.draw(st.integers(17, 2**40))
            f.create_dataset("samples", shape=(1, 1, 2, n), dtype="<c16", chunks=(1, 1, 2, 16))
        elif kind == "strings":
            f["samples"] = np.array([b"radar"] * 32).reshape(shape)
        elif kind == "attr_array":
            f.attrs["waveform_carrier"] = np.zeros(data.draw(st.integers(2, 8000)))
            f["samples"] = np.ones(shape, complex)
        else:
            f.create_group("samples")


def hostile_files(data):
    """HDF5 files with links and huge declared sizes; npz headers declaring terabytes."""
    import struct
    import zipfile

    from radarloc.io import load_hdf5, load_npz

    if data.draw(st.booleans()):
        path = TMP / "hostile.h5"
        _hostile_h5(data, path)
        load_hdf5(path)
        return
    if not _CONTAINERS:
        _CONTAINERS.update(_valid_containers())
    path = _file("hostile.npz", _CONTAINERS["f.npz"])
    dims = data.draw(st.lists(st.integers(0, 2**40), min_size=0, max_size=5), label="shape")
    dtype = data.draw(st.sampled_from(["<c16", "<f8", "|b1", "<U4", "|O"]))
    header = repr({"descr": dtype, "fortran_order": False, "shape": tuple(dims)}).encode()
    header += b" " * (63 - (len(header) + 10) % 64) + b"\n"
    body = b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header + bytes(64)
    member = data.draw(st.sampled_from(["samples.npy", "pairs.npy", "waveform_carrier.npy"]))
    with zipfile.ZipFile(path, "w") as z:
        with zipfile.ZipFile(TMP / "valid-f.npz") as src:
            for info in src.infolist():
                if info.filename != member:
                    z.writestr(info, src.read(info))
        z.writestr(member, body)
    load_npz(path)


def dca1000(data):
    from radarloc.io import DCA1000_DEVICES, read_dca1000
    from radarloc.waveform import FMCW

    n = data.draw(st.sampled_from([1, 2, 3, 4, 8, 16, 64]))
    loops = data.draw(st.integers(1, 4))
    cplx = data.draw(st.booleans())
    w = FMCW(
        carrier=77e9,
        bandwidth=1e9,
        chirp_duration=20e-6,
        samples_per_chirp=n,
        sample_rate=n / 20e-6,
        chirps_per_frame=loops,
        complex_beat=cplx,
    )
    n_tx, n_rx = data.draw(st.integers(1, 3)), data.draw(st.integers(1, 5))
    device = data.draw(st.sampled_from(sorted(DCA1000_DEVICES) + ["bogus"]))
    if data.draw(st.booleans()):
        raw = data.draw(st.binary(max_size=2048))
    else:  # about whole frames of the drawn configuration, give or take a few values
        lanes = n_rx if DCA1000_DEVICES.get(device) != "interleaved" else 4
        per = loops * n_tx * lanes * n * (2 if cplx else 1)
        count = per * data.draw(st.integers(1, 3)) + data.draw(st.sampled_from([0, 0, 1, -1, 7]))
        vals = data.draw(st.lists(st.integers(-32768, 32767), min_size=1, max_size=64))
        raw = np.resize(np.array(vals, "<i2"), max(count, 0)).tobytes()
        if data.draw(st.integers(0, 9)) == 0:
            raw = raw[:-1]  # an odd byte count
    read_dca1000(
        _file("a.bin", raw),
        waveform=w,
        tx_positions=[[0, 0, 0.5 + 0.01 * i] for i in range(n_tx)],
        rx_positions=[[0.002 * i, 0, 0.5] for i in range(n_rx)],
        device=device,
        adc_bits=data.draw(st.sampled_from([12, 14, 16, 10])),
        partial=data.draw(st.sampled_from(["error", "drop"])),
        first_frame=data.draw(st.integers(0, 3)),
    )


def _valid_results() -> bytes:
    from radarloc.io import results_json
    from radarloc.pipeline import ObjectList

    o = ObjectList(
        positions=np.array([[np.nan, 6.0, 2.4], [0.1, 3.0, 0.15]]),
        covariance=np.full((2, 3, 3), 1e-6),
        label=np.array(["real", "ghost"]),
        score=np.array([1.0, -2.0]),
        traversable=np.array(["drive_under", "drive_over"]),
        source=np.array(["height:exact", "association:global"]),
    )
    return results_json(o, meta={"scene": "fuzz"}).encode()


RESULTS = _valid_results()


def results_files(data):
    from radarloc.io import read_results_json

    if data.draw(st.booleans()):
        raw = mutate(data, RESULTS)
    else:
        raw = json.dumps(
            data.draw(
                toml_values
                | st.dictionaries(
                    st.sampled_from(["schema", "objects", "meta"]), toml_values, max_size=3
                )
            )
        ).encode()
    read_results_json(_file("r.json", raw))


# --- public functions --------------------------------------------------------------------


def arrays(data, *, max_len=64):
    """A real or complex array with leading batch axes and wild values."""
    kind = data.draw(st.sampled_from(["real", "complex"]))
    n = data.draw(st.integers(0, max_len))
    lead = data.draw(st.sampled_from([(), (1,), (2,), (2, 1)]))
    vals = data.draw(
        st.lists(
            wild,
            min_size=2 * n * int(np.prod(lead or (1,))),
            max_size=2 * n * int(np.prod(lead or (1,))),
        )
    )
    v = np.array(vals, float).reshape(*lead, n, 2) if n else np.zeros((*lead, 0, 2))
    if kind == "real":
        return v[..., 0].copy()
    z = np.empty(v.shape[:-1], complex)
    z.real, z.imag = v[..., 0], v[..., 1]
    return z


def estimators(data):
    from radarloc.spectral import ESTIMATORS, estimate

    x = arrays(data)
    method = data.draw(st.sampled_from(sorted(ESTIMATORS)))
    order = data.draw(st.sampled_from([0, 1, 2, 3, 5, -1, "mdl", "aic", 2.5, None]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        estimate(x, method, order)


def closed_forms(data):
    from radarloc.geometry import METHODS, solve_from_ranges

    method = data.draw(st.sampled_from(sorted(METHODS)))
    k = METHODS[method].n_sensors
    r = data.draw(st.lists(wild, min_size=k, max_size=k))
    sensors = tuple(data.draw(st.lists(wild, min_size=k, max_size=k)))
    res = solve_from_ranges(method, r, sensors=sensors)
    pts = res.points[res.valid]
    assert np.isfinite(pts).all(), "a valid candidate that is not finite"


def conics(data):
    from radarloc.geometry import Circle, Ellipse, Hyperbola, intersect

    def conic():
        kind = data.draw(st.sampled_from(["c", "e", "h"]))
        p = [data.draw(wild), data.draw(wild)]
        q = [data.draw(wild), data.draw(wild)]
        level = data.draw(wild)
        if kind == "c":
            return Circle(p, level)
        return (Ellipse if kind == "e" else Hyperbola)(p, q, level)

    res = intersect(conic(), conic())
    assert np.isfinite(res.points[res.valid]).all()


def association(data):
    from radarloc.association import (
        associate,
        phantom_rejection,
        triangle_search,
        two_antenna_model,
    )

    det = [np.array(data.draw(st.lists(wild, max_size=6))) for _ in range(3)]
    sigma = data.draw(wild)
    ants = np.array([[-0.5, 0.0], [0.5, 0.0]])
    which = data.draw(st.sampled_from(["global", "triangles", "phantom"]))
    if which == "global":
        associate(det, two_antenna_model(ants), sigma=sigma)
    elif which == "triangles":
        triangle_search(det, ants)
    else:
        phantom_rejection(det, sensors=(0.0, -0.5, 0.5), sigma_range=sigma)


def multipath(data):
    from radarloc.multipath import height_finder, paper_height_finder
    from radarloc.waveform import FMCW

    x = arrays(data, max_len=48)
    n = x.shape[-1]
    w = FMCW(
        carrier=77e9,
        bandwidth=3e9,
        chirp_duration=64e-6,
        samples_per_chirp=max(n, 2),
        sample_rate=max(n, 2) / 64e-6,
        chirps_per_frame=1,
        complex_beat=data.draw(st.booleans()),
    )
    hs = data.draw(wild)
    fn = data.draw(st.sampled_from([height_finder, paper_height_finder]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fn(x, w, sensor_height=hs)


def cli(data):
    from radarloc.cli import main

    words = [
        "run",
        "validate",
        "tof",
        "reproduce",
        "sweep",
        "demo",
        "--out",
        "--data",
        "--format",
        "json",
        "csv",
        "--seed",
        "-1",
        "nan",
        "x",
        str(TMP / "none.toml"),
        str(EXAMPLES[0]),
        "--estimates",
        "0",
        "--snr-db",
        "1e999",
        "--workers",
        "0",
        "--device",
        "awr",
        "--adc-bits",
        "--list",
        "rabe-fig3",
        "--help",
        "",
    ]
    argv = data.draw(st.lists(st.sampled_from(words), max_size=5))
    if argv[:1] == ["reproduce"] and "rabe-fig3" not in argv:
        argv = argv[:1]  # only the fast reproduction; others are minutes
    if argv[:1] == ["run"] and len(argv) == 1:
        argv.append(str(TMP / "none.toml"))  # the built-in scene: covered by the tests
    if "demo" in argv[:1]:
        argv = ["demo", "--seed", "x"]
    if argv[:1] == ["sweep"] and "--list" not in argv:
        argv = ["sweep", str(TMP / "none.toml")]
    with redirect():
        try:
            code = main([*argv, "--out", str(TMP / "cli-out")] if argv[:1] in (["run"],) else argv)
        except SystemExit as exc:  # argparse: usage errors exit 2, --help exits 0
            code = exc.code
    assert code in (0, 2, None), f"exit code {code} for {argv}"


class redirect:
    """Silence stdout and stderr while the CLI runs."""

    def __enter__(self):
        import contextlib

        self._stack = contextlib.ExitStack()
        self._stack.enter_context(contextlib.redirect_stdout(io.StringIO()))
        self._stack.enter_context(contextlib.redirect_stderr(io.StringIO()))
        return self

    def __exit__(self, *exc):
        self._stack.close()
        return False


TARGETS = {
    "scenario documents": scenario_documents,
    "scenario files (mutated)": scenario_files,
    "scenario structure": scenario_structure,
    "hostile hdf5 / npz": hostile_files,
    "sweep specs": sweep_specs,
    "touchstone": touchstone,
    "npz / hdf5": containers,
    "dca1000": dca1000,
    "results json": results_files,
    "estimators": estimators,
    "closed forms": closed_forms,
    "conic intersection": conics,
    "association": association,
    "multipath height": multipath,
    "command line": cli,
}
