"""The command line, in-process and as subprocesses."""

import subprocess
import sys
from pathlib import Path

import numpy as np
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
    assert "radarloc global (2 antennas)" in out and "Rabe 2009 triangles" in out
    with pytest.raises(SystemExit) as exc:
        main(["reproduce", "laribi-table1", "--estimates", "0"])
    assert exc.value.code == 2
    assert "--estimates: 0 is out of range" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["reproduce", "no-such-figure"])


@pytest.mark.parametrize("name", ["shishanov-fig2", "shishanov-fig6", "shishanov-fig11",
                                  "rabe-fig3"])
def test_theory_reproductions_write_csv_and_png(name, tmp_path, capsys):
    assert main(["reproduce", name, "--out", str(tmp_path)]) == 0
    csv = (tmp_path / f"{name}.csv").read_text().splitlines()
    assert len(csv) > 10 and "," in csv[0]
    assert (tmp_path / f"{name}.png").read_bytes()[:4] == b"\x89PNG"


def test_000_fig2_conclusion_and_where_eq2_fails():
    # Shishanov 2019: "to measure the height of a pedestrian at a distance over 50 m, the signal
    # bandwidth should be 8 GHz or higher" (eq 2). The exact geometry says more: at 50 m
    # a 1.2 m-high point lies within one 8 GHz range cell (1.9 cm) of every lower point
    # at that ground range, so only 16 GHz resolves heights there (recorded in the docs).
    from radarloc.reproduce.shishanov2019 import fig2

    f = fig2()
    i50 = int(np.argmin(abs(f.x - 50)))
    assert np.isfinite(f.curves["eq 2, 8 GHz"][i50])
    assert np.isnan(f.curves["exact, 4 GHz"][i50]) and np.isnan(f.curves["exact, 8 GHz"][i50])
    assert np.isfinite(f.curves["exact, 16 GHz"][i50])


def test_000_fig12_by_simulation():
    from radarloc.reproduce.shishanov2019 import fig12

    f = fig12(samples=2, rng=3)
    for name in ("two circles", "circle and hyperbola"):
        np.testing.assert_allclose(f.curves[name], f.x, atol=2e-3)
