"""An FMCW multipath beat written from the physics alone, independent of radarloc.

Each point object at ground range ``d`` and height ``h`` in front of a radar at height
``HS`` over flat ground returns three echoes (Laribi 2017, Fig. 2): the direct path twice
(``2 AB``), direct one way and ground-bounced the other (``AB + ACB``, twice: amplitude
``2 rho``), and ground-bounced both ways (``2 ACB``, ``rho^2``), with
``AB = hypot(d, h - HS)`` and ``ACB = hypot(d, h + HS)`` (the image of the radar in the
ground). A round-trip delay ``tau`` gives the dechirped complex tone
``exp(2 pi i (f0 tau + S tau t - S tau^2 / 2))`` (``S`` the chirp slope). Nothing here
imports radarloc: the tests compare its finders with this.
"""

import numpy as np

C = 299792458.0
#: Laribi 2017's radar: 77 GHz, 3 GHz in 64 us, 256 complex samples at 4 MHz.
F0, BANDWIDTH, CHIRP, N, FS = 77e9, 3e9, 64e-6, 256, 4e6
#: Radar height above the ground, metres.
HS = 0.56


def paths(d, h, hs=HS):
    """One-way direct and ground-bounced path lengths ``(AB, ACB)``, metres."""
    return np.hypot(d, h - hs), np.hypot(d, h + hs)


def beat(objects, snr_db, rng, *, rho=-0.7, hs=HS):
    """Complex beat samples, shape (N,), of ``objects`` = [(d, h, amplitude), ...].

    ``snr_db`` is the per-sample SNR of the strongest object's direct echo; each object has
    its own random phase.
    """
    slope = BANDWIDTH / CHIRP
    t = np.arange(N) / FS
    x = np.zeros(N, complex)
    for d, h, a in objects:
        ab, acb = paths(d, h, hs)
        phase = np.exp(2j * np.pi * rng.uniform())
        for one_way, gain in ((ab, 1.0), ((ab + acb) / 2, 2 * rho), (acb, rho**2)):
            tau = 2 * one_way / C
            x += (
                a
                * gain
                * phase
                * np.exp(2j * np.pi * (F0 * tau + slope * tau * t - 0.5 * slope * tau**2))
            )
    sigma = max(abs(a) for _, _, a in objects) * 10 ** (-snr_db / 20)
    return x + sigma / np.sqrt(2) * (rng.standard_normal(N) + 1j * rng.standard_normal(N))
