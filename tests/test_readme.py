"""The README's code runs as written, top to bottom (it is the first thing a user reads)."""

import pathlib
import re

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)


def test_readme_blocks_run_in_order():
    namespace: dict = {}
    for i, block in enumerate(BLOCKS):
        exec(compile(block, f"README.md block {i}", "exec"), namespace)
    # the multipath tour's claims
    found = namespace["found"]
    assert abs(found.height - [0.15, 2.4]).max() < 0.02
    labels = namespace["traversability"](found.height, found.height_std,
                                         ground_clearance=0.18, vehicle_height=2.1).label
    assert labels.tolist() == ["drive_over", "drive_under"]


def test_readme_names_the_two_commands():
    text = README.read_text()
    assert "make demo" in text and "make test" in text
