"""A/B of the built-in frame: another commit's radarloc against this tree's, in one process.

This machine changes speed within minutes (1.6-2x); two processes timed one after the other,
even interleaved, cannot resolve a few per cent. Here the other commit's package is
extracted (``git archive``) under the name ``radarloc_ref`` (every import inside radarloc is
relative, so it runs as it is), and both pipelines run the built-in scene in alternating
blocks of frames, so both see the machine's speed of the moment. Usage::

    python benchmarks/ab_versions.py [COMMIT] [--rounds R] [--block B]

e.g. ``42afc3b`` (session 8 against session 7's last code: median ratio 0.87-0.95 over nine
runs of 20 rounds) or ``e7dae22`` (session 9 against session 8's: 0.84-0.90 over five
runs). The reference's numba kernels compile on the first run (~1 min; cached in the
extracted copy, which is removed afterwards).
"""

from __future__ import annotations

import argparse
import importlib
import io
import pathlib
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time

import numpy as np
from threadpoolctl import threadpool_limits

ROOT = pathlib.Path(__file__).resolve().parents[1]


def extract(commit: str, dest: pathlib.Path) -> None:
    """``src/radarloc`` of ``commit`` as ``dest / 'radarloc_ref'``."""
    data = subprocess.run(
        ["git", "archive", "--format=tar", commit, "src/radarloc"],
        cwd=ROOT, check=True, capture_output=True,
    ).stdout
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        tar.extractall(dest, filter="data")
    (dest / "src" / "radarloc").rename(dest / "radarloc_ref")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("commit", nargs="?", default="HEAD~1")
    ap.add_argument("--rounds", type=int, default=20)
    ap.add_argument("--block", type=int, default=15, help="frames of one side in a row")
    args = ap.parse_args()
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="radarloc-ab-"))
    try:
        extract(args.commit, tmp)
        sys.path.insert(0, str(tmp))
        sides = {}
        for name, pkg in (("ref", "radarloc_ref"), ("this", "radarloc")):
            scenario = importlib.import_module(pkg + ".scenario")
            scene = scenario.builtin_scene(rng=0)
            stack, radar = scenario.builtin_pipelines()
            sides[name] = (scene, stack, radar)
        times = {name: ([], [], []) for name in sides}
        with threadpool_limits(1):
            for scene, stack, radar in sides.values():  # compile, warm up
                for _ in range(10):
                    stack.run(scene.sweep_data)
                    radar.run(scene.fmcw_data)
            for r in range(args.rounds):
                for name in ("ref", "this") if r % 2 == 0 else ("this", "ref"):
                    scene, stack, radar = sides[name]
                    frame, st, ra = times[name]
                    for _ in range(args.block):
                        t0 = time.perf_counter()
                        stack.run(scene.sweep_data)
                        t1 = time.perf_counter()
                        radar.run(scene.fmcw_data)
                        t2 = time.perf_counter()
                        frame.append(t2 - t0)
                        st.append(t1 - t0)
                        ra.append(t2 - t1)
        for name, label in (("ref", args.commit), ("this", "this tree")):
            frame, st, ra = (np.array(v) * 1e3 for v in times[name])
            print(
                f"{label:>12}: frame median {np.median(frame):.2f} ms, min {frame.min():.2f}; "
                f"stack min {st.min():.2f}, radar min {ra.min():.2f}"
            )
        ratio = np.median(times["this"][0]) / np.median(times["ref"][0])
        print(f"this / {args.commit}: median ratio {ratio:.3f}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
