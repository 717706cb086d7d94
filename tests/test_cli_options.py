"""The command line refuses bad options itself, installs without extras, owns its folders."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from radarloc.cli import DCA1000_DEVICE_NAMES, ESTIMATOR_NAMES, main
from radarloc.io.outdir import MANIFEST, verify

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "examples" / "parking.toml"


def _exit_2(argv, capsys):
    """Run ``argv``: exit 2 and one line on stderr; returns that line."""
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own refusal
        code = exc.code
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2, (argv, err)
    assert len(err) == 1, err
    return err[0]


@pytest.mark.parametrize(
    "argv, says",
    [
        (["run", "--seed", "-1"], "--seed: -1 is out of range"),
        (["demo", "--seed", "-1"], "--seed: -1 is out of range"),
        (["reproduce", "rabe-fig3", "--seed", "-1"], "--seed: -1 is out of range"),
        (["run", "--seed", str(2**70)], "out of range: expected 0 to"),
        (["run", "--seed", "1.5"], "'1.5' is not a seed"),
        (["tof", "x.s2p", "--order", "x"], "--order: 'x': expected mdl, aic"),
        (["tof", "x.s2p", "--order", "0"], "--order: 0: expected"),
        (["tof", "x.s2p", "--method", "foo"], "--method: invalid choice: 'foo'"),
        (["demo", "--bandwidth-ghz", "nan"], "--bandwidth-ghz: nan is out of range"),
        (["demo", "--bandwidth-ghz", "0"], "--bandwidth-ghz: 0 is out of range"),
        (["reproduce", "laribi-table1", "--snr-db", "1e308"], "--snr-db: 1e308 is out of range"),
        (["reproduce", "laribi-table1", "--estimates", "2.5"], "not an integer"),
        (["sweep", "x.toml", "--workers", "0"], "--workers: 0 is out of range"),
        (["run", "--device", "awr0"], "invalid choice: 'awr0'"),
        (["run", "--adc-bits", "13"], "invalid choice: 13"),
    ],
)
def test_bad_options_exit_2_with_one_line(argv, says, capsys):
    line = _exit_2(argv, capsys)
    assert says in line and line.startswith("radarloc")


def test_registries_behind_the_choices_are_the_parsers():
    from radarloc.io import DCA1000_DEVICES
    from radarloc.spectral import ESTIMATORS

    assert set(ESTIMATOR_NAMES) == set(ESTIMATORS)
    assert set(DCA1000_DEVICE_NAMES) == set(DCA1000_DEVICES)
    from radarloc.array import BOARDS
    from radarloc.cli import BOARD_NAMES

    assert set(BOARD_NAMES) == set(BOARDS)


def test_bad_output_folders_are_refused_before_any_work(tmp_path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("x")
    line = _exit_2(["reproduce", "rabe-fig3", "--out", str(afile)], capsys)
    assert "is a file" in line
    line = _exit_2(["run", "--out", str(afile / "below")], capsys)
    assert "lies below the file" in line
    (tmp_path / "res" / "results.json").mkdir(parents=True)
    line = _exit_2(["run", "--out", str(tmp_path / "res")], capsys)
    assert "results.json is a folder" in line
    if os.geteuid() != 0:  # root writes anywhere
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        try:
            assert "cannot write there" in _exit_2(["run", "--out", str(ro)], capsys)
        finally:
            ro.chmod(0o700)


def test_a_different_run_does_not_overwrite_a_folder_silently(tmp_path, capsys):
    out = str(tmp_path / "o")
    assert main(["run", "--out", out, "-q"]) == 0
    first = json.loads((tmp_path / "o" / MANIFEST).read_text())
    assert first["run"] == {"command": "run", "scene": "builtin"}
    assert set(first["files"]) == {"results.json", "objects.csv", "objects.png"}
    assert verify(out) == []
    capsys.readouterr()
    # the same run again (another seed) rewrites it; a scenario into it is refused
    assert main(["run", "--out", out, "-q", "--seed", "3"]) == 0
    line = _exit_2(["run", str(SCENARIO), "--out", out, "-q"], capsys)
    assert "holds the output of another run" in line and "--force" in line
    assert json.loads((tmp_path / "o" / MANIFEST).read_text())["run"] == first["run"]
    assert main(["run", str(SCENARIO), "--out", out, "-q", "--force"]) == 0
    doc = json.loads((tmp_path / "o" / MANIFEST).read_text())
    assert doc["run"]["scenario"] == str(SCENARIO.resolve()) and verify(out) == []
    # a file changed after the run is named
    (tmp_path / "o" / "objects.csv").write_text("tampered\n")
    assert verify(out) == ["objects.csv: not the file the manifest's run wrote"]


def test_stale_temporary_files_of_a_killed_run_are_removed(tmp_path):
    stale = tmp_path / f".results.json.{'a' * 32}.tmp"
    stale.write_text("half")
    keep = tmp_path / ".notes.tmp"  # not radarloc's
    keep.write_text("mine")
    assert main(["run", "--out", str(tmp_path), "-q"]) == 0
    assert not stale.exists() and keep.read_text() == "mine"


def test_seed_overrides_a_scenarios_seed(tmp_path, capsys):
    runs = {}
    for seed in (None, "5", "5"):
        argv = ["run", str(SCENARIO), "--out", str(tmp_path), "-q", "--format", "json"]
        argv += [] if seed is None else ["--seed", seed]
        assert main(argv) == 0
        runs.setdefault(seed, []).append(json.loads(capsys.readouterr().out))
    assert runs["5"][0] == runs["5"][1]
    assert runs["5"][0]["meta"]["seed"] == 5 and runs[None][0]["meta"]["seed"] != 5


def test_help_imports_nothing_heavy():
    code = (
        "import sys\n"
        "from radarloc.cli import _parser\n"
        "p = _parser(); p.format_help()\n"
        "for sub in p._subparsers._group_actions[0].choices.values(): sub.format_help()\n"
        "heavy = {'numpy', 'scipy', 'numba', 'matplotlib'} & set(sys.modules)\n"
        "assert not heavy, heavy\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


_BLOCK = """
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in {blocked!r}:
            raise ImportError('blocked for the test: ' + name)
sys.meta_path.insert(0, Block())
import importlib.util
_find = importlib.util.find_spec
importlib.util.find_spec = lambda n, *a: None if n.split('.')[0] in {blocked!r} else _find(n, *a)
sys.argv = ['radarloc', *{argv!r}]
from radarloc.cli import entry
entry()
"""


def _without(blocked, argv, cwd):
    code = _BLOCK.format(blocked=set(blocked), argv=list(argv))
    return subprocess.run(
        [sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True, timeout=300
    )


def test_run_without_matplotlib_writes_all_but_the_figure(tmp_path):
    out = _without({"matplotlib"}, ["run", "--out", "o"], tmp_path)
    assert out.returncode == 0, out.stderr
    assert "ceiling beam" in out.stdout
    assert "pip install 'radarloc[plot]'" in out.stderr
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == [
        "manifest.json", "objects.csv", "results.json"
    ]


def test_commands_without_their_extra_name_it(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(
        'schema = 1\nstudy = "trilateration"\ntrials = 20\n[grid]\nspacing_m = [0.1, 0.2]\n'
    )
    out = _without({"distributed"}, ["sweep", str(spec), "--out", "sw", "-q"], tmp_path)
    assert out.returncode == 0, out.stderr  # in-process instead of a cluster
    assert (tmp_path / "sw" / "sweep.csv").exists()
    out = _without({"xarray"}, ["sweep", str(spec), "--out", "sw2"], tmp_path)
    assert out.returncode == 2 and "pip install 'radarloc[sweep]'" in out.stderr
    out = _without({"skrf"}, ["tof", "x.s2p"], tmp_path)
    assert out.returncode == 2 and "pip install 'radarloc[io]'" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_ctrl_c_stops_a_sweep_quietly_and_says_what_is_stored(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(
        'schema = 1\nstudy = "association"\ntrials = 4000\nchunk_trials = 5\n'
        "[grid]\nscatterers = [4, 8]\n"
    )
    exe = Path(sys.executable).with_name("radarloc")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "radarloc"]
    proc = subprocess.Popen(
        [*cmd, "sweep", str(spec), "--out", str(tmp_path / "sw"), "--workers", "2"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.monotonic() + 120
    tasks = tmp_path / "sw" / "tasks"
    while time.monotonic() < deadline and len(list(tasks.glob("*.npz"))) < 20:
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C does: the whole process group
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    lines = err.strip().splitlines()
    assert "Traceback" not in err and len(lines) <= 6, err
    saved = len(list(tasks.glob("*.npz")))
    assert f"{saved} of 1600 tasks in {tasks}" in lines[-1] and saved >= 20


def test_every_commands_help_shows_real_defaults_only(capsys):
    for cmd in ("run", "tof", "sweep", "calibrate", "reproduce", "validate", "compile", "demo"):
        with pytest.raises(SystemExit) as e:
            main([cmd, "--help"])
        assert e.value.code == 0
        text = " ".join(capsys.readouterr().out.split())
        assert "(default: None)" not in text and "(default: False)" not in text, cmd
        assert text.count("(default") == text.count("(default:"), cmd  # argparse's own only
