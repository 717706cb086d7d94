"""``radarloc tof``'s estimator on real-size VNA sweeps, against scikit-rf's time domain.

A lossy, dispersive microstrip line ended in a short (tests/vna_oracle.py: textbook
formulas, not radarloc.simulation), 1 MHz - 10 GHz, at 250, 1,601, 10,001 and 20,001 points:
``sweep_echoes`` (the time-domain look, the model on what the echoes need, the dispersive
fit) against scikit-rf's ``extrapolate_to_dc`` + ``impulse_response`` of the same sweep (the
transform a VNA's time-domain option shows), each the median of a few calls in this run.
The accuracy column is the echo's delay error against the line's group delay, ps.
"""

from __future__ import annotations

import statistics
import sys
import timeit
from pathlib import Path

import numpy as np


def _median(fn, repeat: int) -> float:
    return statistics.median(timeit.repeat(fn, number=1, repeat=repeat))


def case_vna(rows: list, sizes=(250, 1601, 10001, 20001), repeat: int = 5) -> None:
    """Rows: seconds per sweep, ours against scikit-rf's impulse response; the growth."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    import skrf

    import vna_oracle as V
    from radarloc.spectral import sweep_echoes
    from radarloc.waveform import SteppedFrequency

    ours_t = {}
    for n in sizes:
        f = np.linspace(1e6, 10e9, n)
        s, tau = V.line_s11(f, 0.05, rng=1)
        sweep = SteppedFrequency(f[0], f[-1], n)
        net = skrf.Network(frequency=skrf.Frequency.from_f(f, unit="hz"), s=s)

        def ours(s=s, sweep=sweep):
            return sweep_echoes(s, sweep)

        def theirs(net=net, n=n):
            return net.extrapolate_to_dc(kind="linear").impulse_response(window="hamming",
                                                                         pad=8 * n)

        e = ours()
        t_ours, t_ref = _median(ours, repeat), _median(theirs, repeat)
        ours_t[n] = t_ours
        echo = e.delays[e.flags == "echo"]
        t, y = theirs()
        half = (t >= 0) & (t < t.max() / 2)
        peak = t[half][np.argmax(np.abs(y[half]))]
        rows.append(dict(
            case=f"vna: sweep_echoes, short, {n} points",
            ours_s=t_ours, ref_s=t_ref, unit="s",
            ours_acc=abs(echo[0] - tau) * 1e12 if echo.size else float("nan"),
            ref_acc=abs(peak - tau) * 1e12, acc="delay error ps",
            reference="scikit-rf extrapolate_to_dc + impulse_response (hamming, 8x pad)",
            note=f"{echo.size} echo(es) listed; {len(e.flags)} fitted; group delay "
            f"{tau * 1e12:.1f} ps",
        ))
    if 250 in ours_t and 10001 in ours_t:
        rows.append(dict(
            case="vna: 10,001 points against 250 (time ratio)",
            ours_s=ours_t[10001], ref_s=ours_t[250] * 60, unit="s",
            ours_acc=float("nan"), ref_acc=float("nan"), acc="-",
            reference="60 x the 250-point sweep's time (the bar)",
            note=f"10,001 points take {ours_t[10001] / ours_t[250]:.1f}x the 250-point time",
        ))
