"""Study: objects close in range through ``height_finder`` (docs/multipath.md).

Frames come from ``tests/fmcw_oracle.py``, a generator written from the physics without
radarloc. Two objects ``--gap`` apart in range (the radar's: their direct echoes, the first
at 3-10 m; heights 0.1-2.5 m, the second 0-6 dB weaker; ``--ground-gap``: apart in ground
distance instead, where a tall and a low object's direct echoes can coincide), or one
object with ``--one``, at ``--snr`` dB per sample. Prints the fraction of frames where every
object is found as one of its own (an output with status ok within 0.15 m in ground
distance), found with its height (and within 0.1 m of it; and within max(0.1 m, 3 sigma)),
the outputs more than 5 sigma from the nearest truth, the unresolved outputs and the time a
frame. Usage::

    python benchmarks/multipath_dense.py --gap 0.3 --trials 500 --seed 2026
    python benchmarks/multipath_dense.py --ground-gap --gap 0.3 --trials 500 --seed 2026
    python benchmarks/multipath_dense.py --one --snr 10 --trials 200 --seed 2026
"""

from __future__ import annotations

import argparse
import itertools
import os
import sys
import time
import warnings

import numpy as np
from threadpoolctl import threadpool_limits

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))

import fmcw_oracle as oracle  # noqa: E402
from radarloc.multipath import height_finder  # noqa: E402
from radarloc.results import HeightStatus  # noqa: E402
from radarloc.waveform import FMCW  # noqa: E402


def as_own(gd, truth_d, tol=0.15) -> bool:
    """Every true object has an output of its own within ``tol`` in ground distance."""
    return any(
        all(abs(gd[p[k]] - d) < tol for k, d in enumerate(truth_d))
        for p in itertools.permutations(range(gd.size), len(truth_d))
    )


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gap", type=float, default=0.3, help="range gap, metres")
    ap.add_argument("--ground-gap", action="store_true", help="the gap in ground distance")
    ap.add_argument("--one", action="store_true", help="one object a frame")
    ap.add_argument("--snr", type=float, default=20.0, help="dB per sample")
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--show", action="store_true", help="print every frame that misses")
    a = ap.parse_args(argv)
    w = FMCW(carrier=oracle.F0, bandwidth=oracle.BANDWIDTH, chirp_duration=oracle.CHIRP,
             samples_per_chirp=oracle.N, sample_rate=oracle.FS)
    rng = np.random.default_rng(a.seed)
    two = found = found3 = bad = outputs = unresolved = 0
    warnings.simplefilter("ignore")  # (the kernels' not-built notice)
    elapsed = 0.0
    for i in range(a.trials):
        if a.one:
            d, h = rng.uniform(2, 12), rng.uniform(0.1, 2.5)
            truth, objects = np.array([[d, h]]), [(d, h, 1.0)]
        else:
            r, h1, h2 = rng.uniform(3, 10), rng.uniform(0.1, 2.5), rng.uniform(0.1, 2.5)
            a2 = 10 ** (-rng.uniform(0, 6) / 20)
            if a.ground_gap:
                d1, d2 = r, r + a.gap
            else:  # direct echoes r and r + gap
                d1 = np.sqrt(r**2 - (h1 - oracle.HS) ** 2)
                d2 = np.sqrt((r + a.gap) ** 2 - (h2 - oracle.HS) ** 2)
            truth = np.array([[d1, h1], [d2, h2]])
            objects = [(d1, h1, 1.0), (d2, h2, a2)]
        x = oracle.beat(objects, a.snr, rng)
        t0 = time.perf_counter()
        r = height_finder(x, w, sensor_height=oracle.HS)
        elapsed += time.perf_counter() - t0
        ok = r.status == HeightStatus.OK
        near = [np.abs(r.ground_distance - dd) < 0.15 for dd in truth[:, 0]]
        err = [np.abs(r.height - hh) for hh in truth[:, 1]]
        hit = [(n & (e < 0.1) & ok).any() for n, e in zip(near, err, strict=True)]
        hit3 = [(n & (e < np.maximum(0.1, 3 * r.height_std)) & ok).any()
                for n, e in zip(near, err, strict=True)]
        two += as_own(r.ground_distance[ok], truth[:, 0])
        found += all(hit)
        found3 += all(hit3)
        unresolved += int((r.status == HeightStatus.UNRESOLVED).sum())
        for k in range(len(r)):
            j = np.argmin(np.abs(truth[:, 0] - r.ground_distance[k])
                          + np.abs(truth[:, 1] - r.height[k]))
            e, s = abs(r.height[k] - truth[j, 1]), r.height_std[k]
            outputs += 1
            bad += bool(e > 5 * s) if s > 0 else bool(e > 0)
        if a.show and not all(hit):
            got = "  ".join(
                f"({r.ground_distance[k]:.2f}, {r.height[k]:.2f} +- {r.height_std[k]:.3f} "
                f"{r.reason()[k]})"
                for k in range(len(r))
            )
            print(f"{i}: truth {np.round(truth, 2).tolist()} -> {got}")
    what = "one object" if a.one else f"{'ground ' if a.ground_gap else ''}gap {a.gap} m"
    print(
        f"{what}, {a.snr:g} dB, {a.trials} trials, seed {a.seed}: found as "
        f"{'one' if a.one else 'two'} {two / a.trials:.3f}, with height {found / a.trials:.3f}, "
        f"within 3 sigma {found3 / a.trials:.3f}, bad {bad}/{outputs} "
        f"({bad / max(outputs, 1):.4f}), unresolved {unresolved}, "
        f"{1e3 * elapsed / a.trials:.1f} ms a frame"
    )


if __name__ == "__main__":
    with threadpool_limits(1):
        main()
