"""Paper reproductions: Shishanov 2019 figures and tables, and the CLI's `reproduce` machinery."""

import numpy as np
import pytest

from radarloc.analysis import detection_snr, range_std, rms_bandwidth
from radarloc.cli import _reproductions, main
from radarloc.reproduce import shishanov2019 as s
from radarloc.waveform import SteppedFrequency


def test_snr_for_q_gives_the_flat_sweep_range_bound():
    # Oracle: Shishanov 2019's sigma_tau = 1 / (q dw_eff) with the RMS bandwidth of the flat
    # sweep is
    # the delay CRB; sweeps simulated at _snr_for_q(q) must give matrix-pencil ranges whose
    # RMSE is that bound within Monte Carlo error (400 frames: +-7 % at 2 sigma) and the
    # estimator's ~1.07 efficiency.
    q = float(detection_snr(0.9, 1e-6))
    sweep = SteppedFrequency(start=2e9, stop=6e9, points=201)
    gen = np.random.default_rng(5)
    r = s._stack_ranges(
        (0.0,), [(0.0, 5.0)], sweep, snr_db=s._snr_for_q(q, 201), frames=400, rng=gen
    )[:, 0, 0]
    rmse = np.sqrt(np.mean((r - 5.0) ** 2))
    bound = float(range_std(q, rms_bandwidth(4e9)))
    assert 0.9 < rmse / bound < 1.25


def test_fig9_simulation_follows_the_crb_not_000s_optimistic_theory():
    c = s.fig9(samples=40, rng=1)
    big = c.x >= 0.1  # well above threshold: first-order theory holds
    for m in ("2c", "ch"):
        ratio = c.curves[f"{m} x sim"][big] / c.curves[f"{m} x crb"][big]
        assert np.all((ratio > 0.75) & (ratio < 1.45))  # 40 samples: +-22 % at 2 sigma
        np.testing.assert_allclose(
            c.curves[f"{m} x crb"] / c.curves[f"{m} x 000"], np.sqrt(12), rtol=1e-6
        )
    assert np.all(np.diff(c.curves["2c x crb"]) < 0)
    assert any("Shishanov 2019 (measured" in n for n in c.notes)


def test_fig10_error_falls_with_bandwidth():
    c = s.fig10(samples=20, rng=2)
    sim = c.curves["2c x sim"]
    assert sim[-1] < sim[0] / 8  # 1 -> 16 GHz: the bound falls 16x
    assert np.all(np.diff(c.curves["ch y crb"]) < 0)


@pytest.mark.parametrize("table, n", [("I", 2), ("II", 5)])
def test_mannequin_tables(table, n):
    t = s.mannequin_table(table, rng=3)
    assert t.truth.size == n and t.candidates == n * n
    # Both methods recover every reflection point's height (noise ~4 um in range).
    np.testing.assert_allclose(t.two_circles, t.truth, atol=5e-3)
    np.testing.assert_allclose(t.radarloc, t.truth, atol=5e-3)
    np.testing.assert_allclose(t.circle_hyperbola[:, 0], t.truth, atol=5e-3)
    # The mirror root is the reflection about the central sensor, as Shishanov 2019's pairs show
    # (they sum to 2 x 0.405 m); our mirrors match Shishanov 2019's listed ones within 1.1 cm.
    np.testing.assert_allclose(t.circle_hyperbola.sum(axis=1), 2 * s.MANNEQUIN_CENTRE, atol=0.01)
    paper = np.array(s.PAPER_CIRCLE_HYPERBOLA[table])[:, 1]
    assert np.max(abs(t.circle_hyperbola[1:, 1] - paper[1:])) < 0.011
    assert t.ghosts_radarloc == 0
    assert "Shishanov 2019 circle and hyperbola" in t.format()
    assert t.csv().count("\n") == n + 1


def test_every_reproduction_is_registered_with_csv_and_plot():
    table = _reproductions()
    assert {"shishanov-fig9", "shishanov-fig10", "shishanov-table1", "shishanov-table2"} <= set(
        table
    )
    for name, (desc, run) in table.items():
        assert desc and callable(run), name


@pytest.mark.parametrize(
    "argv",
    [
        ["shishanov-table1"],
        ["rabe-fig7"],
        ["rabe-fig8", "--estimates", "1"],
        ["laribi-table1", "--estimates", "1"],
    ],
)
def test_reproduce_writes_csv_and_png_for_tables(argv, tmp_path, capsys):
    assert main(["reproduce", *argv, "--out", str(tmp_path), "-q"]) == 0
    name = argv[0]
    rows = (tmp_path / f"{name}.csv").read_text().splitlines()
    assert len(rows) >= 2 and "," in rows[0]
    assert (tmp_path / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    assert f"wrote {tmp_path}" in capsys.readouterr().out
