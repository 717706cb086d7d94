"""Hostile inputs: files and options written to break radarloc, each refused with exit 2.

Every case is built here (no large files in the repository) and run through the command
line in one child process with its address space capped (``RLIMIT_AS``) and an alarm per
case: a case that allocates what its declared sizes imply, hangs, or raises a traceback
fails. Passing means exit 2 and one line on stderr that names the key or the file, and no
objects on stdout.
"""

import json
import os
import struct
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest

from radarloc.errors import ValidationError

ROOT = Path(__file__).resolve().parents[1]
PARKING = (ROOT / "examples" / "parking.toml").read_text()
STEPPED = """schema = 1
[waveform]
kind = "stepped"
start_hz = 2e9
stop_hz = 18e9
points = 201
[[sensor]]
position_m = [0.0, 0.0, 0.5]
[[target]]
kind = "point"
position_m = [0.0, 3.0, 0.5]
"""


def _sub(old: str, new: str, base: str = PARKING) -> str:
    assert old in base, old
    return base.replace(old, new, 1)


WAVEFORM = PARKING[PARKING.index("[waveform]") : PARKING.index("[[sensor]]")]
PIPELINE = "[pipeline]\n"

#: (case id, scenario text, words the one-line error must contain)
SCENARIOS = [
    # type confusion
    ("waveform-int", _sub(WAVEFORM, "waveform = 3\n"), ["waveform"]),
    ("waveform-list", _sub(WAVEFORM, "waveform = [1, 2]\n"), ["waveform"]),
    ("sensor-int", _sub("[[sensor]]", "sensor = 3\n[[notsensor]]"), ["sensor"]),
    ("kind-table", _sub('kind = "fmcw"', "kind = {a = 1}"), ["waveform.kind"]),
    ("estimator-list", _sub(PIPELINE, '[pipeline]\nestimator = ["relax"]\n'), ["estimator"]),
    ("association-table", _sub(PIPELINE, "[pipeline]\nassociation = {a = 1}\n"),
     ["association"]),
    ("sigma-string", _sub(PIPELINE, '[pipeline]\nsigma_m = "x"\n'), ["sigma"]),
    ("sigma-list", _sub(PIPELINE, "[pipeline]\nsigma_m = [1, 2]\n"), ["sigma"]),
    ("sigma-bool", _sub(PIPELINE, "[pipeline]\nsigma_m = true\n"), ["sigma"]),
    ("gate-negative", _sub(PIPELINE, "[pipeline]\ngate = -1.0\n"), ["gate"]),
    ("gate-nan", _sub(PIPELINE, "[pipeline]\ngate = nan\n"), ["gate"]),
    ("order-negative", _sub(PIPELINE, "[pipeline]\norder = -1\n"), ["order"]),
    ("order-string", _sub(PIPELINE, '[pipeline]\norder = "x"\n'), ["order"]),
    ("order-huge", _sub(PIPELINE, "[pipeline]\norder = 1000000\n"), ["order"]),
    ("order-list", _sub(PIPELINE, "[pipeline]\norder = [2]\n"), ["order"]),
    ("pairs-strings", _sub("[simulation]", '[simulation]\npairs = ["0", "0"]'), ["pairs"]),
    ("pairs-string-items", _sub("[simulation]", '[simulation]\npairs = [["0", "0"]]'),
     ["pairs"]),
    ("pairs-floats", _sub("[simulation]", "[simulation]\npairs = [[0.5, 0.9]]"), ["pairs"]),
    ("name-table", _sub('name = "front radar"', "name = {a = 1}"), ["sensor[0].name"]),
    ("label-list", _sub('label = "curb edge"', "label = [1]"), ["target[0].label"]),
    ("role-int", _sub('name = "front radar"', 'name = "r"\nrole = 3'), ["role"]),
    ("complex-beat-string", _sub("chirps_per_frame = 16", 'chirps_per_frame = 16\n'
                                 'complex_beat = "False"'), ["complex_beat"]),
    ("samples-float", _sub("samples_per_chirp = 256", "samples_per_chirp = 256.9"),
     ["samples_per_chirp"]),
    ("schema-bool", _sub("schema = 1", "schema = true"), ["schema"]),
    ("schema-string", _sub("schema = 1", 'schema = "1"'), ["schema"]),
    ("nested-deep", _sub("[simulation]", "[simulation]\npairs = " + "[" * 100000
                         + "]" * 100000), ["TOML", "deep"]),
    ("spreading-list", "[scene]\nspreading = [1]\n" + PARKING, ["spreading"]),
    ("pattern-int", _sub('pattern = "gaussian"', "pattern = 3"), ["pattern"]),
    ("polarisation-int", _sub("permittivity_imag = -0.3", "permittivity_imag = -0.3\n"
                              "polarisation = 1"), ["polarisation"]),
    # sizes that would exhaust memory
    ("frames-1e8", _sub("[simulation]", "[simulation]\nframes = 100000000"),
     ["simulation.frames", "GiB"]),
    ("chirps-1e8", _sub("chirps_per_frame = 16", "chirps_per_frame = 100000000"),
     ["chirps_per_frame"]),
    ("samples-1e9", _sub("samples_per_chirp = 256", "samples_per_chirp = 1000000000"),
     ["samples_per_chirp"]),
    ("points-1e9", _sub("points = 201", "points = 1000000000", STEPPED), ["waveform.points"]),
    ("curb-1e9-points", _sub("[ground]", '[[target]]\nkind = "curb"\nstart_m = [-5.0, 4.0]\n'
                             "end_m = [5.0, 4.0]\nspacing_m = 1e-8\n\n[ground]"),
     ["target[2]", "points"]),
    ("sensors-2000", PARKING + "".join(
        f"\n[[sensor]]\nposition_m = [{i * 0.01}, 0.0, 0.5]\n" for i in range(2000)),
     ["sensor", "2001"]),
    # numeric extremes
    ("carrier-1e308", _sub("carrier_hz = 77e9", "carrier_hz = 1e308"), ["carrier_hz"]),
    ("bandwidth-1e-300", _sub("bandwidth_hz = 3e9", "bandwidth_hz = 1e-300"),
     ["bandwidth_hz"]),
    ("snr-1e308", _sub("snr_db = 25", "snr_db = 1e308"), ["snr_db"]),
    ("snr--1e308", _sub("snr_db = 25", "snr_db = -1e308"), ["snr_db"]),
    ("frames-2^53", _sub("[simulation]", "[simulation]\nframes = 9007199254740992"),
     ["simulation.frames"]),
    ("sensor-1e300-high", _sub("position_m = [0.0, 0.0, 0.56]", "position_m = [0.0, 0.0, 1e300]"),
     ["sensor[0].position_m"]),
    ("target-1e300-far", _sub("position_m = [0.0, 3.0, 0.15]", "position_m = [0.0, 1e300, 0.15]"),
     ["target[0].position_m"]),
    ("sample-rate-tiny", _sub("sample_rate_hz = 4e6", "sample_rate_hz = 1e-300"),
     ["sample_rate_hz"]),
    ("chirp-1e300-long", _sub("chirp_duration_s = 64e-6", "chirp_duration_s = 1e300"),
     ["chirp_duration_s"]),
    ("permittivity-huge", _sub("permittivity_real = 4.0", "permittivity_real = 1e308"),
     ["permittivity_real"]),
    ("coefficient-2", _sub("permittivity_real = 4.0\npermittivity_imag = -0.3",
                           "coefficient = 2.0"), ["coefficient"]),
    ("rcs-1e300", _sub("rcs_m2 = 1.0", "rcs_m2 = 1e300"), ["rcs_m2"]),
    ("seed-negative", _sub("seed = 1", "seed = -1"), ["seed"]),
    ("stepped-start-neg", _sub("start_hz = 2e9", "start_hz = -1e9", STEPPED), ["start_hz"]),
]


def _npz(path: Path, **arrays) -> None:
    np.savez(path, **arrays)


def _fmcw_fields(samples, **over):
    f = {
        "schema": 1, "kind": "fmcw", "samples": samples, "pairs": np.array([[0, 0]]),
        "positions": np.array([[0.0, 0.0, 0.56]]), "waveform_carrier": 77e9,
        "waveform_bandwidth": 3e9, "waveform_chirp_duration": 64e-6,
        "waveform_samples_per_chirp": samples.shape[-1], "waveform_sample_rate": 4e6,
        "waveform_chirps_per_frame": samples.shape[-2], "waveform_complex_beat": True,
    }
    f.update(over)
    return f


def _huge_header_npz(path: Path) -> None:
    """An .npz whose samples.npy header declares 15 TiB (the data is a few bytes)."""
    shape = (1, 1, 16 * 1024**2, 65536)  # complex128: 16 TiB
    header = {"descr": "<c16", "fortran_order": False, "shape": shape}
    text = repr(header).encode("latin1")
    text += b" " * (63 - (len(text) + 10) % 64) + b"\n"
    npy = b"\x93NUMPY\x01\x00" + struct.pack("<H", len(text)) + text + b"\0" * 64
    base = _fmcw_fields(np.zeros((1, 1, 16, 256), complex))
    _npz(path, **{k: v for k, v in base.items() if k != "samples"})
    with zipfile.ZipFile(path, "a") as z:
        z.writestr("samples.npy", npy)


def _bomb_npz(path: Path) -> None:
    """1 MiB on disk, 1 GiB of zeros when inflated."""
    base = _fmcw_fields(np.zeros((1, 1, 16, 256), complex))
    _npz(path, **{k: v for k, v in base.items() if k != "samples"})
    n = 2**26  # complex128 values: 1 GiB
    shape = (1, 1, 16, n // 16)
    header = repr({"descr": "<c16", "fortran_order": False, "shape": shape}).encode()
    header += b" " * (63 - (len(header) + 10) % 64) + b"\n"
    with zipfile.ZipFile(path, "a", compression=zipfile.ZIP_DEFLATED) as z:
        with z.open("samples.npy", "w", force_zip64=True) as fh:
            fh.write(b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header)
            chunk = bytes(2**24)
            for _ in range(64):
                fh.write(chunk)


def _h5(path: Path, make) -> None:
    h5py = pytest.importorskip("h5py")
    fields = _fmcw_fields(np.zeros((1, 1, 16, 256), complex))
    with h5py.File(path, "w") as f:
        for k, v in fields.items():
            if k in ("pairs", "positions"):
                f[k] = v
            elif k != "samples":
                f.attrs[k] = v
        make(f, h5py)


def _external_link(f, h5py):
    f["samples"] = h5py.ExternalLink("/etc/passwd.h5", "/samples")


def _external_raw(f, h5py):
    f.create_dataset("samples", shape=(1, 1, 16, 256), dtype="<c16",
                     external=[("/etc/passwd", 0, h5py.h5f.UNLIMITED)])


def _virtual(f, h5py):
    layout = h5py.VirtualLayout(shape=(1, 1, 16, 256), dtype="<c16")
    layout[:] = h5py.VirtualSource("missing.h5", "samples", shape=(1, 1, 16, 256))
    f.create_virtual_dataset("samples", layout)


def _sparse_512g(f, h5py):
    f.create_dataset("samples", shape=(1, 1, 16, 2**31), dtype="<c16", chunks=(1, 1, 16, 4096))


def _data_cases(tmp: Path) -> list:
    """(case id, argv, words) for recorded-data files built here."""
    cases = []

    def npz(name, words, **fields):
        p = tmp / f"{name}.npz"
        _npz(p, **fields)
        cases.append((name, ["run", "--data", str(p)], words))

    z = np.zeros((1, 1, 16, 256), complex)
    npz("npz-bool", ["samples", "bool"], **_fmcw_fields(z.real > 0))
    npz("npz-constant", ["samples", "constant"], **_fmcw_fields(z + (3 + 1j)))
    npz("npz-zero", ["samples", "constant"], **_fmcw_fields(z))
    nan = z.copy()
    nan[0, 0, 3, 7] = np.nan
    npz("npz-nan", ["samples", "finite"], **_fmcw_fields(nan))
    npz("npz-zero-frames", ["frame"], **_fmcw_fields(np.zeros((0, 1, 16, 256), complex)))
    npz("npz-carrier-neg", ["carrier"], **_fmcw_fields(z + 1, waveform_carrier=-1.0))
    npz("npz-samples-str", ["samples"], **_fmcw_fields(np.array(["a"] * 4096).reshape(
        1, 1, 16, 256)))
    npz("npz-positions-huge", ["positions"], **_fmcw_fields(
        _noise(z), positions=np.array([[0.0, 0.0, 1e300]])))
    p = tmp / "plain.npy"
    np.save(p, np.zeros(4))
    q = tmp / "plain.npz"
    q.write_bytes(p.read_bytes())  # an .npy named .npz
    cases.append(("npy-as-npz", ["run", "--data", str(q)], ["plain.npz", "npz"]))
    p = tmp / "huge-header.npz"
    _huge_header_npz(p)
    cases.append(("npz-15TiB-header", ["run", "--data", str(p)], ["samples", "TiB"]))
    p = tmp / "bomb.npz"
    _bomb_npz(p)
    cases.append(("npz-bomb", ["run", "--data", str(p)], ["samples", "GiB"]))
    for name, make, words in (
        ("h5-external-link", _external_link, ["samples", "link"]),
        ("h5-external-raw", _external_raw, ["samples", "external"]),
        ("h5-virtual", _virtual, ["samples", "virtual"]),
        ("h5-sparse-512GiB", _sparse_512g, ["samples", "GiB"]),
    ):
        p = tmp / f"{name}.h5"
        _h5(p, make)
        cases.append((name, ["run", "--data", str(p)], words))
    p = tmp / "h5-zero-channels.h5"
    _h5_zero_channels(p)
    cases.append(("h5-zero-channels", ["run", "--data", str(p)], ["pairs", "channel"]))
    return cases


def _h5_zero_channels(path: Path) -> None:
    """An HDF5 capture with no channel: samples (1, 0, 16, 256), pairs (0, 2)."""
    h5py = pytest.importorskip("h5py")
    fields = _fmcw_fields(np.zeros((1, 0, 16, 256), complex), pairs=np.zeros((0, 2), int))
    with h5py.File(path, "w") as f:
        for k, v in fields.items():
            if k in ("pairs", "positions", "samples"):
                f[k] = v
            else:
                f.attrs[k] = v


def _noise(z):
    g = np.random.default_rng(0)
    return z + g.standard_normal(z.shape) + 1j * g.standard_normal(z.shape)


CHILD = textwrap.dedent(
    """
    import contextlib, io, json, resource, signal, sys
    resource.setrlimit(resource.RLIMIT_AS, (3 * 2**30, 3 * 2**30))
    from radarloc.cli import main
    def alarm(*a):
        raise TimeoutError("case took over 60 s")
    signal.signal(signal.SIGALRM, alarm)
    out = []
    for name, argv in json.load(open(sys.argv[1])):
        so, se = io.StringIO(), io.StringIO()
        signal.alarm(60)
        try:
            with contextlib.redirect_stdout(so), contextlib.redirect_stderr(se):
                try:
                    code = main(argv)
                except SystemExit as exc:
                    code = exc.code
        except BaseException as exc:
            code = f"{type(exc).__name__}: {exc}"[:300]
        signal.alarm(0)
        out.append([name, code, so.getvalue()[-2000:], se.getvalue()[-2000:]])
    json.dump(out, open(sys.argv[2], "w"))
    """
)


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("hostile")
    cases = []
    for name, text, _ in SCENARIOS:
        p = tmp / f"{name}.toml"
        p.write_text(text)
        cases.append((name, ["validate", str(p)]))
        cases.append((name + " (run)", ["run", str(p), "--out", str(tmp / "out" / name), "-q"]))
    data = _data_cases(tmp)
    for name, argv, _ in data:
        cases.append((name, [*argv, "--out", str(tmp / "out" / name), "-q"]))
    (tmp / "cases.json").write_text(json.dumps(cases))
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "RADARLOC_NUMBA": "off"}
    subprocess.run(
        [sys.executable, "-c", CHILD, str(tmp / "cases.json"), str(tmp / "out.json")],
        env=env, check=True, timeout=1800, cwd=tmp,
    )
    res = {name: (code, out, err) for name, code, out, err in json.loads(
        (tmp / "out.json").read_text())}
    words = {name: w for name, _, w in SCENARIOS} | {name: w for name, _, w in data}
    return res, words


def _check(res, words, name):
    code, out, err = res[name]
    lines = err.strip().splitlines()
    assert code == 2, f"{name}: exit {code!r}\n{err}"
    assert len(lines) == 1, f"{name}: {len(lines)} lines on stderr:\n{err}"
    base = name.removesuffix(" (run)")
    missing = [w for w in words[base] if w.lower() not in lines[0].lower()]
    assert not missing, f"{name}: {missing} not in {lines[0]!r}"
    assert "Objects" not in out and "drive" not in out


@pytest.mark.parametrize("name", [c[0] for c in SCENARIOS])
def test_hostile_scenarios_are_refused(outcomes, name):
    res, words = outcomes
    _check(res, words, name)
    _check(res, words, name + " (run)")


DATA_NAMES = [
    "npz-bool", "npz-constant", "npz-zero", "npz-nan", "npz-zero-frames", "npz-carrier-neg",
    "npz-samples-str", "npz-positions-huge", "npy-as-npz", "npz-15TiB-header", "npz-bomb",
    "h5-external-link", "h5-external-raw", "h5-virtual", "h5-sparse-512GiB",
    "h5-zero-channels",
]


@pytest.mark.parametrize("name", DATA_NAMES)
def test_hostile_data_files_are_refused(outcomes, name):
    res, words = outcomes
    _check(res, words, name)


def test_labels_cannot_inject_terminal_escapes(tmp_path, capsys):
    from radarloc.cli import main

    p = tmp_path / "s.toml"
    p.write_text(_sub('label = "curb edge"', 'label = "curb\\u001b[2J\\u001b[31m edge"'))
    assert main(["run", str(p), "--out", str(tmp_path / "o"), "-q"]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "curb\\x1b[2J\\x1b[31m edge" in out


def test_endless_and_overflowing_inputs_are_one_line_refusals(tmp_path, capsys):
    from radarloc.cli import main

    # an endless device as the scenario or the profile: refused before a byte is read
    for argv, words in (
        (["validate", "/dev/zero"], ["/dev/zero", "not a regular file"]),
        (["run", "--data", str(tmp_path / "c.bin"), "--radar-config", "/dev/zero",
          "--out", str(tmp_path / "o")], ["/dev/zero", "not a regular file"]),
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and all(w in err[0] for w in words), err
    # S-parameters no network has: named, not an overflow in the transform
    p = tmp_path / "big.s1p"
    p.write_text("# GHz S RI R 50\n" + "".join(f"{f} 1e308 1e308\n" for f in (1, 2, 3, 4)))
    assert main(["tof", str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "big.s1p" in err[0] and "|S| <= " in err[0], err


def test_heights_outside_the_physical_ranges_are_refused():
    from radarloc.multipath import height_finder, paper_height_finder
    from radarloc.waveform import FMCW

    w = FMCW(carrier=77e9, bandwidth=3e9, chirp_duration=64e-6, samples_per_chirp=256,
             sample_rate=4e6, chirps_per_frame=16)
    x = _noise(np.zeros((16, 256), complex))
    for finder in (height_finder, paper_height_finder):
        for bad in (1e300, -1.0, np.inf):
            with pytest.raises(ValidationError, match="sensor_height"):
                finder(x, w, sensor_height=bad)


MEMORY_CHILD = textwrap.dedent(
    """
    import resource, sys
    import numpy as np
    resource.setrlimit(resource.RLIMIT_AS, (8 * 2**30, 8 * 2**30))
    from radarloc.errors import ValidationError
    from radarloc.association import associate, two_antenna_model
    from radarloc.geometry import MeasurementModel, multilaterate
    from radarloc.spectral import esprit
    g = np.random.default_rng(0)
    s = np.array([[-0.2, 0.0], [0.2, 0.0]])
    cases = {
        "multilaterate": lambda: multilaterate(np.abs(g.normal(5, 0.1, (10**7, 2))),
                                               MeasurementModel.monostatic(s), sigma=1e-3),
        "esprit": lambda: esprit(np.exp(2j * np.pi * 0.1 * np.arange(20000)), order=1),
        "associate": lambda: associate([np.sort(g.uniform(1, 50, 3000)) for _ in range(3)],
                                       two_antenna_model(np.array([[-0.5, 0], [0.5, 0]])),
                                       sigma=0.003),
    }
    for name, call in cases.items():
        try:
            call()
            print(name, "ran")
        except ValidationError as exc:
            print(name, "refused:", str(exc).splitlines()[0])
    """
)


def test_api_requests_are_weighed_against_the_address_space_left():
    # under an 8 GB address-space limit the planned memory is refused before it is
    # allocated (the limit is at most half of what the process may still map)
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "RADARLOC_NUMBA": "off"}
    env.pop("RADARLOC_MAX_MEMORY", None)
    out = subprocess.run([sys.executable, "-c", MEMORY_CHILD], env=env, capture_output=True,
                         text=True, timeout=600, check=True).stdout.splitlines()
    assert len(out) == 3 and all("refused:" in line and "would need" in line for line in out), out
