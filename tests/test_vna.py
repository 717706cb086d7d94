"""Real-size VNA sweeps: 1,601-20,001 points of a lossy, dispersive line (tests/vna_oracle.py).

The sweeps are written from textbook microstrip formulas (Pozar; Getsinger's dispersion),
not from radarloc.simulation, into Touchstone files as VNAs write them (comment lines before
the option line, 1 MHz to 10 GHz, no DC point, |S11| 0.4 % above 1 after calibration). The
anchor is scikit-rf's own time-domain transform of the same file.
"""

import numpy as np
import pytest

import vna_oracle as V
from radarloc.io import read_touchstone
from radarloc.spectral import sweep_echoes
from radarloc.waveform import SteppedFrequency

F0, F1 = 1e6, 10e9


def _sweep(n, length=0.05, termination=-1.0, rng=1):
    f = np.linspace(F0, F1, n)
    s, tau = V.line_s11(f, length, termination=termination, rng=rng)
    return f, s, tau


@pytest.mark.parametrize("n", [1601, 10001, 20001])
@pytest.mark.parametrize("termination", [-1.0, 1.0], ids=["short", "open"])
def test_the_lines_end_is_one_echo_at_its_group_delay(n, termination):
    f, s, tau = _sweep(n, termination=termination)
    e = sweep_echoes(s, SteppedFrequency(F0, F1, n))
    echo = e.flags == "echo"
    assert echo.sum() == 1, (e.delays, e.flags)
    # the group delay at the band's middle, to a picosecond (a cell is 100 ps); the
    # exponential model's own echo of the dispersive line sits 10 ps early
    assert abs(e.delays[echo][0] - tau) < 1e-12
    assert 0.95 < abs(e.amplitudes[echo][0]) < 1.02
    assert set(e.flags[~echo]) <= {"dispersion", "below-noise", "below-threshold"}


def test_a_discontinuity_and_the_end_are_two_echoes():
    # a step to 35 ohm 20 mm in (reflection 0.18), then the short at 50 mm: two echoes four
    # resolution cells apart, each where the line puts it
    n = 10001
    f = np.linspace(F0, F1, n)
    eps_eff, alpha = V.microstrip()
    gam = alpha(f) + 2j * np.pi * f * np.sqrt(eps_eff(f)) / V.C
    g1 = (35 - 50) / (35 + 50)
    s = g1 * np.exp(-2 * gam * 0.02) + (1 - g1**2) * -1 * np.exp(-2 * gam * 0.05)
    s = s + 1e-3 * np.random.default_rng(2).standard_normal(n)
    e = sweep_echoes(s, SteppedFrequency(F0, F1, n))
    got = np.sort(e.delays[e.flags == "echo"])
    want = [V.line_s11(f, x, noise=0.0)[1] for x in (0.02, 0.05)]
    assert got.size == 2 and np.abs(got - want).max() < 5e-12, (e.delays, e.flags)


def test_decimated_fit_agrees_with_the_sweep_it_comes_from():
    f, s, tau = _sweep(10001)
    whole = sweep_echoes(s, SteppedFrequency(F0, F1, f.size))
    part = sweep_echoes(s[::40], SteppedFrequency(F0, f[::40][-1], s[::40].size))
    a, b = (r.delays[r.flags == "echo"] for r in (whole, part))
    assert a.size == b.size == 1 and abs(a[0] - b[0]) < 1e-12


def test_a_reflection_no_model_fits_is_reported_from_the_time_domain():
    # a calibration gone wrong: |S11| = 1.3 of a passive line. The model's echo is
    # unphysical; the reflection is still reported, from the windowed impulse response
    f, s, tau = _sweep(1601)
    e = sweep_echoes(1.3 * s, SteppedFrequency(F0, F1, f.size))
    td = e.flags == "time-domain"
    assert not (e.flags == "echo").any() and td.any()
    assert abs(e.delays[td][0] - tau) < 0.1 / (F1 - F0)  # a tenth of a resolution cell


def test_tof_on_a_10001_point_file_against_scikit_rf(tmp_path, capsys):
    skrf = pytest.importorskip("skrf")
    from radarloc.cli import main

    f, s, tau = _sweep(10001)
    p = tmp_path / "line_short.s1p"
    V.write_s1p(p, f, s)
    d = read_touchstone(p)
    assert d.sweep.points == 10001 and d.sweep.start == pytest.approx(F0)
    assert main(["tof", str(p)]) == 0
    rows = [r.split() for r in capsys.readouterr().out.splitlines() if r.startswith("S11")]
    assert len(rows) == 1 and rows[0][-1] == "echo"
    ours = float(rows[0][1]) * 1e-12
    # scikit-rf's time-domain transform of the same file (the DC point extrapolated, as a
    # VNA's low-pass mode does): the impulse response's peak
    net = skrf.Network(str(p)).extrapolate_to_dc(kind="linear")
    t, y = net.impulse_response(window="hamming", pad=8 * f.size)
    early = (t >= 0) & (t < t.max() / 2)  # the positive delays before the mirror half
    peak = t[early][np.argmax(np.abs(y[early]))]
    assert abs(ours - tau) < 1e-12 and abs(peak - ours) < 30e-12, (ours, peak, tau)


@pytest.mark.parametrize("length", [0.1, 0.2])
def test_through_lines_transmission_is_one_echo_at_its_one_way_delay(length, tmp_path):
    # a matched through line's S21 = exp(-gamma l): one echo at the one-way group delay,
    # from a two-port file read as a VNA writes it (S21 = S12, S11 = S22 = noise)
    n = 10001
    f = np.linspace(F0, F1, n)
    eps_eff, alpha = V.microstrip()
    s21 = np.exp(-(alpha(f) + 2j * np.pi * f * np.sqrt(eps_eff(f)) / V.C) * length)
    g = np.random.default_rng(3)
    noise = [1e-3 * (g.standard_normal(n) + 1j * g.standard_normal(n)) for _ in range(4)]
    p = tmp_path / "through.s2p"
    lines = ["! through line", "# GHz S RI R 50"]
    for k in range(n):
        v = [noise[0][k], s21[k] + noise[1][k], s21[k] + noise[2][k], noise[3][k]]
        lines.append(f"{f[k] / 1e9:.9f} " + " ".join(f"{x.real:.9e} {x.imag:.9e}" for x in v))
    p.write_text("\n".join(lines) + "\n")
    d = read_touchstone(p)
    e = sweep_echoes(d.s[0, 1], d.sweep)  # S21 (pairs are (tx, rx): 0 -> 1)
    tau = V.line_s11(f, length / 2, noise=0.0)[1]  # a round trip of l/2: the one-way l
    echo = e.flags == "echo"
    assert echo.sum() == 1 and abs(e.delays[echo][0] - tau) < 2e-12, (e.delays, e.flags)


def test_tof_says_how_far_it_is_when_it_takes_over_a_second(tmp_path, capsys, monkeypatch):
    import time

    import radarloc.spectral as spectral
    from radarloc.cli import main

    f, s, _ = _sweep(401)
    p = tmp_path / "line.s2p"  # a two-port file: four S-parameters
    lines = ["# GHz S RI R 50"] + [
        f"{a / 1e9:.9f} " + " ".join(f"{v.real:.9e} {v.imag:.9e}" for v in (b, b, b, b))
        for a, b in zip(f, s, strict=True)
    ]
    p.write_text("\n".join(lines) + "\n")
    real = spectral.sweep_echoes

    def slow(*a, **k):  # a many-port file's worth of work
        time.sleep(0.4)
        return real(*a, **k)

    monkeypatch.setattr(spectral, "sweep_echoes", slow)
    assert main(["tof", str(p)]) == 0
    err = capsys.readouterr().err
    assert "radarloc tof: " in err and "4/4 S-parameters" in err
