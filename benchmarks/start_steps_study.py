"""Study: how many LM steps the multipath fit's grid starts need (issue 7).

``fit_multipath`` refines the best few grid optima of each target (``_grid_init``) and keeps
the plausible one of least cost; the joint fit then polishes it. This script runs
``height_finder`` on random one- and two-target frames (77 GHz, 256 x 16 samples, ground
permittivity 4 - 0.3j) with each cap on those refinement steps, and compares every height
against the truth and against the first cap's. Usage::

    python benchmarks/start_steps_study.py FRAMES CAPS [SEED] [--min-sep M] [--snr LO,HI]

e.g. ``2000 10,6,5,4 7`` (session 7: 0 of 2000 frames changed at 6, 1 at 5 and at 4, both
worse), ``1500 10,6 11 --min-sep 0.05 --snr 5,25`` (0 of 1500 changed), and the runs named
in docs/multipath.md with ``--max-targets 3`` and ``--real``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from threadpoolctl import threadpool_limits

from radarloc.multipath import grid as _grid
from radarloc.multipath import height_finder
from radarloc.simulation import GroundPlane, Scatterers, Scene, Sensor, fmcw_beat
from radarloc.waveform import FMCW


def frames(
    count: int, seed: int, min_sep: float, snr: tuple[float, float], most: int, real: bool
):
    w = FMCW(carrier=77e9, bandwidth=3e9, chirp_duration=64e-6, samples_per_chirp=256,
             sample_rate=4e6, chirps_per_frame=16, complex_beat=not real)
    g = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        t = int(g.integers(1, most + 1))
        ys = np.sort(g.uniform(2, 8, t))
        for k in range(1, t):
            ys[k] = max(ys[k], ys[k - 1] + min_sep)
        hh = g.uniform(0.1, 2.5, t)
        sc = Scatterers.point((0.0, ys[0], hh[0]), rcs=float(10 ** g.uniform(-1, 1)))
        for k in range(1, t):
            sc = sc + Scatterers.point((0.0, ys[k], hh[k]), rcs=float(10 ** g.uniform(-1, 1)))
        scene = Scene([Sensor((0, 0, 0.56))], sc, ground=GroundPlane(permittivity=4 - 0.3j))
        d = fmcw_beat(scene, w, snr_db=float(g.uniform(*snr)), rng=g)
        out.append((d.samples[:, 0], hh))
    return w, out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("frames", type=int)
    p.add_argument("caps", help="comma-separated step caps; the first is the baseline")
    p.add_argument("seed", type=int, nargs="?", default=0)
    p.add_argument("--min-sep", type=float, default=0.3, help="closest two targets, m")
    p.add_argument("--snr", default="10,30", help="SNR range in dB")
    p.add_argument("--max-targets", type=int, default=2, help="targets a frame: 1 to this")
    p.add_argument("--real", action="store_true", help="real beat samples (the numpy LM)")
    a = p.parse_args(argv)
    threadpool_limits(1)
    caps = [int(c) for c in a.caps.split(",")]
    lo, hi = (float(v) for v in a.snr.split(","))
    w, data = frames(a.frames, a.seed, a.min_sep, (lo, hi), a.max_targets, a.real)
    saved = _grid._START_STEPS
    heights = {}
    try:
        for cap in caps:
            _grid._START_STEPS = cap
            t0 = time.perf_counter()
            heights[cap] = [
                np.asarray(height_finder(x, w, sensor_height=0.56).height) for x, _ in data
            ]
            dt = (time.perf_counter() - t0) / len(data)
            pairs = zip(data, heights[cap], strict=True)
            err = np.array(
                [np.min(np.abs(h - t)) if h.size else np.inf for (_, hh), h in pairs for t in hh]
            )
            print(f"cap {cap}: {dt * 1e3:.2f} ms a frame; {err.size} targets, median |dh| "
                  f"{np.median(err):.4f} m, p90 {np.quantile(err, 0.9):.4f} m, "
                  f"> 0.1 m: {int(np.sum(err > 0.1))}")
    finally:
        _grid._START_STEPS = saved
    base = heights[caps[0]]
    for cap in caps[1:]:
        changed = better = worse = 0
        for (_, hh), h0, h1 in zip(data, base, heights[cap], strict=True):
            if h0.shape == h1.shape and np.allclose(h0, h1, atol=1e-3):
                continue
            changed += 1
            e0 = sum(np.min(np.abs(h0 - t)) if h0.size else np.inf for t in hh)
            e1 = sum(np.min(np.abs(h1 - t)) if h1.size else np.inf for t in hh)
            better += e1 < e0 - 1e-3
            worse += e1 > e0 + 1e-3
        print(f"cap {cap} vs {caps[0]}: {changed} of {len(data)} frames changed "
              f"(closer to the truth {better}, farther {worse})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
