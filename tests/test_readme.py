"""The README's code runs as written, top to bottom (it is the first thing a user reads)."""

import pathlib
import re

import numpy as np

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)


def _run(i: int) -> dict:
    namespace: dict = {}
    exec(compile(BLOCKS[i], f"README.md block {i}", "exec"), namespace)
    return namespace


def test_readme_blocks_each_run_on_their_own():
    # a reader copies one block into a fresh session: each holds its own imports
    spaces = [_run(i) for i in range(len(BLOCKS))]
    found = next(ns["found"] for ns in spaces if "found" in ns)
    assert abs(found.height - [0.15, 2.4]).max() < 0.02
    ns = next(ns for ns in spaces if "traversability" in ns)
    labels = ns["traversability"](found.height, found.height_std,
                                  ground_clearance=0.18, vehicle_height=2.1).label
    assert labels.tolist() == ["drive_over", "drive_under"]
    # the ranges block: its comment names the columns as they come out
    ranges = next(ns for ns in spaces if "r" in ns and hasattr(ns["r"], "ranges"))
    truth = ranges["data"].truth.lengths[0, 0] / 2
    np.testing.assert_allclose(ranges["r"].ranges.mean(axis=0), truth[[1, 0, 3]], atol=0.01)
    # the MIMO block: the walker's radial velocity, the beam's height, its ground image
    objs = next(ns["objects"] for ns in spaces if "echoes" in ns)
    walker = int(np.argmin(np.abs(objs.velocity + 1.38)))
    assert abs(objs.velocity[walker] + 1.38) < 0.05
    real = objs.reported()
    assert np.nanmin(np.abs(real.positions[:, 2] - 2.4)) < 0.05
    assert (objs.label == "ghost").any()


def test_readme_names_the_two_commands():
    text = README.read_text()
    assert "make demo" in text and "make test" in text
