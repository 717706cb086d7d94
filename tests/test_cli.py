"""The command line, in-process and as subprocesses."""

import subprocess
import sys
from pathlib import Path

import pytest

import radarloc
from radarloc.cli import main


def test_version_in_process(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"radarloc {radarloc.__version__}"


@pytest.mark.parametrize(
    "cmd",
    [
        [str(Path(sys.executable).with_name("radarloc")), "--version"],
        [sys.executable, "-m", "radarloc", "--version"],
    ],
    ids=["script", "module"],
)
def test_version_subprocess(cmd):
    if not Path(cmd[0]).exists():
        pytest.skip("console script not installed in this environment")
    out = subprocess.run(cmd, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == f"radarloc {radarloc.__version__}"


def test_demo_prints_every_method(capsys):
    assert main(["demo", "--seed", "1"]) == 0
    out = capsys.readouterr().out
    for name in (
        "two_circles",
        "circle_hyperbola",
        "circle_ellipse",
        "two_hyperbolas",
        "multilaterate",
    ):
        assert name in out


def test_demo_accuracy_matches_prediction():
    from radarloc.demo import trilateration_demo

    rows = trilateration_demo(rng=3)
    for r in rows:
        if r.method in ("two_circles", "circle_hyperbola", "multilaterate"):
            assert r.error < 5 * r.predicted_rmse  # 5 sigma


def test_bad_argument_exit_code():
    with pytest.raises(SystemExit) as exc:
        main(["demo", "--seed", "x"])
    assert exc.value.code == 2


def test_reproduce_commands(capsys):
    assert main(["reproduce", "rabe-fig7"]) == 0
    out = capsys.readouterr().out
    assert "radarloc global (2 antennas)" in out and "002 triangles" in out
    assert main(["reproduce", "laribi-table1", "--estimates", "0"]) == 2
    assert "estimates=0" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["reproduce", "no-such-figure"])
