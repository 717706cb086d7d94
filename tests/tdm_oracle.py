"""TDM-MIMO FMCW beats of moving point objects, written from the geometry alone.

Transmitter ``t`` fires chirp ``m`` of a loop at ``m T_loop + t T_c``; at every fast-time
sample the object has moved on (``p(time) = p0 + v time``), and the round-trip delay
``tau = (|p - p_tx| + |p - p_rx| ) / c`` gives the dechirped tone
``exp(2 pi i (f0 tau + S tau t - S tau^2 / 2))``. Over flat ground each antenna also has
its image below the ground (reflection ``rho``), so every channel carries the four paths.
Nothing here imports radarloc; the tests compare its MIMO stage with this.
"""

import numpy as np

C = 299792458.0
#: An AWR1843-like profile: 77 GHz, 60 MHz/us, 256 complex samples at 10 Msps, 64 loops.
F0, SLOPE, FS, N, LOOPS, TC = 77e9, 60e12, 10e6, 256, 64, 60e-6
PROFILE = (F0, SLOPE, FS, N, LOOPS, TC)
#: The wavelength at the middle of the sampled sweep.
LAMBDA = C / (F0 + SLOPE * N / (2 * FS))


def single_row(n_tx=3, n_rx=4, height=0.0):
    """``(tx, rx)`` positions (metres) of a single-row array: RX lambda/2 apart, TX n_rx lambda/2.

    The virtual array ``tx + rx`` is a uniform row of ``n_tx n_rx`` elements lambda/2 apart.
    """
    lam = C / F0
    rx = np.arange(n_rx) * lam / 2
    tx = np.arange(n_tx) * n_rx * lam / 2
    z = lambda a: np.column_stack([a, 0 * a, 0 * a + height])  # noqa: E731
    return z(tx), z(rx)


def beats(objects, tx, rx, *, snr_db=20.0, rng=None, rho=None, frames=1, profile=None):
    """Samples (frames, T R, LOOPS, N), channels transmitter-major, and the noise sigma.

    ``objects`` = [((x, y, z), (vx, vy, vz), amplitude), ...]; ``snr_db`` is the per-sample
    SNR of an echo of amplitude 1; ``rho`` the ground's reflection (None: no ground);
    ``profile`` ``(F0, SLOPE, FS, N, LOOPS, TC)`` of another radar (F0 the frequency at
    the first sample; default this module's). ``snr_db=None``: no noise.
    """
    F0, SLOPE, FS, N, LOOPS, TC = profile if profile is not None else PROFILE
    g = np.random.default_rng(rng)
    n_tx = len(tx)
    t = np.arange(N) / FS
    x = np.zeros((len(tx) * len(rx), LOOPS, N), complex)
    mirror = np.array([1.0, 1.0, -1.0])
    for p0, v, a in objects:
        p0, v = np.asarray(p0, float), np.asarray(v, float)
        for i, pt in enumerate(tx):
            time = (np.arange(LOOPS)[:, None] * n_tx * TC + i * TC) + t[None, :]
            p = p0 + v * time[..., None]  # (LOOPS, N, 3)
            for j, pr in enumerate(rx):
                ways = [(pt, pr, 1.0)]
                if rho is not None:
                    ways += [(pt * mirror, pr, rho), (pt, pr * mirror, rho),
                             (pt * mirror, pr * mirror, rho**2)]
                for src, dst, gain in ways:
                    tau = (np.linalg.norm(p - src, axis=-1) + np.linalg.norm(p - dst, axis=-1)) / C
                    ph = F0 * tau + SLOPE * tau * t - 0.5 * SLOPE * tau**2
                    x[i * len(rx) + j] += a * gain * np.exp(2j * np.pi * ph)
    if snr_db is None:
        return np.repeat(x[None], frames, axis=0), 0.0
    sigma = 10 ** (-snr_db / 20)
    shape = (frames,) + x.shape
    noise = sigma / np.sqrt(2) * (g.standard_normal(shape) + 1j * g.standard_normal(shape))
    return x[None] + noise, sigma


def mid_time(n_tx):
    """The mean time of a frame's samples (a moving object's range there is what is measured)."""
    return (LOOPS - 1) / 2 * n_tx * TC + (n_tx - 1) / 2 * TC + (N - 1) / (2 * FS)
