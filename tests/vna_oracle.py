"""S11 of a microstrip line ended in a short or an open, from textbook formulas alone.

Nothing here imports radarloc. The line (Pozar, "Microwave Engineering", 4th ed., Sect 3.8:
quasi-static ``eps_eff``, conductor and dielectric attenuation) is made dispersive with
Getsinger's model, ``eps_eff(f) = eps_r - (eps_r - eps_eff0) / (1 + G (f / f_p)^2)``,
``f_p = Z0 / (2 mu0 h)``, ``G = 0.6 + 0.009 Z0``; the conductor loss grows as ``sqrt(f)``
(skin effect), the dielectric loss as ``f``. The line is matched to the port (50 ohm), so
the port sees ``S11(f) = Gamma exp(-2 gamma(f) l)``, with a calibration's small gain error
and a VNA's noise on top. Its echo is the round trip at the group delay
``tau_g(f) = 2 l d(f sqrt(eps_eff(f)) / c) / df``.
"""

import numpy as np

C = 299792458.0
MU0 = 4e-7 * np.pi


def microstrip(eps_r=6.15, h=0.635e-3, tan_d=0.0027, sigma=5.8e7):
    """``eps_eff(f)`` and ``alpha(f)`` (Np/m) of a 50-ohm line on a substrate (W/h for 50 ohm)."""
    z0 = 50.0
    a = z0 / 60 * np.sqrt((eps_r + 1) / 2) + (eps_r - 1) / (eps_r + 1) * (0.23 + 0.11 / eps_r)
    wh = 8 * np.exp(a) / (np.exp(2 * a) - 2)  # Pozar eq 3.197, W/d < 2
    if wh > 2:
        b = 377 * np.pi / (2 * z0 * np.sqrt(eps_r))
        wh = 2 / np.pi * (b - 1 - np.log(2 * b - 1) + (eps_r - 1) / (2 * eps_r)
                          * (np.log(b - 1) + 0.39 - 0.61 / eps_r))
    e0 = (eps_r + 1) / 2 + (eps_r - 1) / 2 / np.sqrt(1 + 12 / wh)  # Pozar eq 3.195
    w = wh * h
    fp = z0 / (2 * MU0 * h)
    g = 0.6 + 0.009 * z0

    def eps_eff(f):
        return eps_r - (eps_r - e0) / (1 + g * (f / fp) ** 2)

    def alpha(f):
        ee = eps_eff(f)
        k0 = 2 * np.pi * f / C
        a_d = k0 * eps_r * (ee - 1) * tan_d / (2 * np.sqrt(ee) * (eps_r - 1))  # eq 3.198
        rs = np.sqrt(2 * np.pi * f * MU0 / (2 * sigma))
        a_c = rs / (z0 * w)  # eq 3.199
        return a_d + a_c

    return eps_eff, alpha


def line_s11(f, length, *, termination=-1.0, gain=1.004, noise=1e-3, rng=None, **substrate):
    """S11 (complex, shape of ``f``) of the line of ``length`` metres, and its group delay (s).

    ``termination``: -1 a short, +1 an open; ``gain``: the calibration's residual |S11|
    error (|S11| slightly above 1 at low frequency, as measured); ``noise``: the VNA's
    complex noise per point.
    """
    g = np.random.default_rng(rng)
    eps_eff, alpha = microstrip(**substrate)
    f = np.asarray(f, float)
    beta = 2 * np.pi * f * np.sqrt(eps_eff(f)) / C
    s = gain * termination * np.exp(-2 * (alpha(f) + 1j * beta) * length)
    s = s + noise / np.sqrt(2) * (g.standard_normal(f.shape) + 1j * g.standard_normal(f.shape))
    # group delay of the round trip at the band's middle: d(2 beta l)/d(omega)
    fm = 0.5 * (f[0] + f[-1])
    df = 1e-6 * fm
    phase = [2 * np.pi * x * np.sqrt(eps_eff(x)) / C * 2 * length for x in (fm - df, fm + df)]
    tau = (phase[1] - phase[0]) / (2 * np.pi * 2 * df)
    return s, float(tau)


def write_s1p(path, f, s) -> None:
    """A Touchstone 1.0 file (GHz, RI), comment lines before the option line as VNAs write."""
    lines = ["! measured with a vector network analyser", "! calibration: SOLT", "# GHz S RI R 50"]
    lines += [f"{a / 1e9:.9f} {b.real:.9e} {b.imag:.9e}" for a, b in zip(f, s, strict=True)]
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")
