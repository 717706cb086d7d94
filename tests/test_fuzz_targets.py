"""The fuzz targets of fuzz/ with a bounded budget (CI); `make fuzz` runs 1000 a target."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "fuzz"))

import run  # noqa: E402
import targets  # noqa: E402


@pytest.mark.parametrize("name", sorted(targets.TARGETS))
def test_fuzz_target_has_no_unexpected_outcome(name):
    c = run.run_target(name, targets.TARGETS[name], examples=40, seed=0, timeout=20.0)
    assert c["inputs"] >= 40
    assert c["unexpected"] == 0, "\n".join(c["examples_of_failures"])
