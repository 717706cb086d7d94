"""Time of flight on a measured file: scikit-rf's WR-10 delay short (`delay_short.s1p`).

The file ships with scikit-rf (BSD-3-Clause; tests/data/README.md) and is read from the
installed package. It is a short at the end of a length of WR-10 waveguide (cut-off
c / 2a = 59.01 GHz for a = 2.54 mm) measured over 75-110 GHz: |S11| = 1, a phase slope of
9.24 ps round trip over the band, dispersive (the group delay runs from 11.4 to 8.3 ps).
"""

import importlib.resources

import numpy as np
import pytest

from radarloc.cli import main
from radarloc.spectral import sweep_echoes
from radarloc.waveform import SteppedFrequency

skrf = pytest.importorskip("skrf")
FC = 2.99792458e8 / (2 * 2.54e-3)  # WR-10 cut-off, Hz


@pytest.fixture(scope="module")
def short():
    from radarloc.io import read_touchstone

    path = importlib.resources.files("skrf") / "data" / "delay_short.s1p"
    d = read_touchstone(path)
    return path, d.s[0, 0], d.sweep


def test_the_phase_slope_is_what_the_file_says(short):
    # an independent look: the unwrapped phase's least-squares slope over the band
    _, s, sweep = short
    slope = np.polyfit(sweep.frequencies, np.unwrap(np.angle(s)), 1)[0]
    assert -slope / (2 * np.pi) == pytest.approx(9.24e-12, abs=0.02e-12)


def test_one_short_not_a_dozen_echoes(short):
    _, s, sweep = short
    for method in ("prony", "esprit", "matrix_pencil"):
        e = sweep_echoes(s, sweep, method=method)
        assert e.real.sum() == 1, (method, e.flags)
        k = int(np.argmax(e.real))
        assert 9.0e-12 < e.delays[k] < 9.6e-12  # the band's phase slope, 9.24 ps
        assert abs(e.amplitudes[k]) == pytest.approx(1.0, abs=0.02)


def test_waveguide_dispersion_removed(short):
    # in sqrt(f^2 - fc^2) the short is one undamped echo: |a| = 1 and the free-space
    # equivalent delay 2 l / c; its group delay tau f / sqrt(f^2 - fc^2) averaged over the
    # band is the phase slope's 9.24 ps, and runs 11.4 -> 8.3 ps across it
    _, s, sweep = short
    e = sweep_echoes(s, sweep, cutoff=FC)
    assert e.real.sum() == 1
    assert abs(e.amplitudes[0]) == pytest.approx(1.0, abs=1e-3)
    f = sweep.frequencies
    group = e.delays[0] * f / np.sqrt(f**2 - FC**2)
    assert 9.15e-12 < group.mean() < 9.35e-12
    assert group[0] == pytest.approx(11.4e-12, abs=0.1e-12)
    assert group[-1] == pytest.approx(8.3e-12, abs=0.1e-12)
    with pytest.raises(Exception, match="below the sweep's start"):
        sweep_echoes(s, sweep, cutoff=80e9)


def test_impossible_echoes_are_flagged_not_listed(short):
    _, s, sweep = short
    e = sweep_echoes(s, sweep, method="relax", order=3)  # a fixed order, fitted as asked
    big = np.abs(e.amplitudes) > 1.02
    assert big.any() and (e.flags[big] == "unphysical").all()


def test_mirror_images_at_the_window_edge():
    # a negative delay (the reference plane behind the reflector) aliases to the end of
    # the window 1 / df: flagged, not listed as a real echo 40 ns away
    sweep = SteppedFrequency(1e9, 3e9, 201)
    f = sweep.frequencies
    s = 0.5 * np.exp(-2j * np.pi * f * 2e-9) + 0.2 * np.exp(+2j * np.pi * f * 0.3e-9)
    e = sweep_echoes(s, sweep, order=2)
    assert sorted(e.flags.tolist()) == ["echo", "window-edge"]
    assert e.delays[e.real][0] == pytest.approx(2e-9, rel=1e-6)


def test_tof_command_on_the_measured_file(short, capsys):
    path, _, _ = short
    assert main(["tof", str(path)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "one-way m" in out[1] and "dB" in out[1]
    assert len([line for line in out if line.startswith("S11")]) == 1
    assert main(["tof", str(path), "--method", "relax", "--order", "3"]) == 0
    out = capsys.readouterr().out
    assert "unphysical" in out and "--all lists them" in out
    assert main(["tof", str(path), "--waveguide-cutoff-ghz", "59.01", "--threshold-db", "60"]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("S11")]
    assert len(rows) == 1 and "7.02" in rows[0]


@pytest.mark.filterwarnings("default")
def test_cli_warnings_are_one_line(short, capsys):
    path, _, _ = short
    assert main(["tof", str(path), "--method", "relax", "--waveguide-cutoff-ghz", "59.01"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err and all(line.startswith("radarloc: warning: relax: ") for line in err)
