"""pytest setup for the whole repository (tests/ and the doctests in src/)."""

import os

# The tests exercise the compiled kernels (compiled on first use) beside the numpy paths,
# whatever the self-test state of this machine: RADARLOC_NUMBA=auto would use the numpy
# paths only until `radarloc compile` has run. Set before radarloc is imported.
os.environ.setdefault("RADARLOC_NUMBA", "on")
