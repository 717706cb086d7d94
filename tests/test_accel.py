"""Compiled kernels (numba) and their pure-numpy paths give the same results (issue 7)."""

import numpy as np
import pytest

from radarloc import ValidationError, _accel
from radarloc.geometry import planar_points, two_circles


def _cases():
    g = np.random.default_rng(0)
    r1 = g.uniform(0.0, 10.0, 5000)
    r2 = r1 + g.uniform(-0.5, 0.5, 5000)
    r2 = np.abs(r2)
    r1[:10] = 0.0  # degenerate: a target at a sensor
    r2[10:20] = r1[10:20] + 0.2  # |r1 - r2| = d: tangent circles (y = 0)
    r1[20:30], r2[20:30] = 0.01, 5.0  # circles that do not meet
    return r1, r2


@pytest.mark.skipif(not _accel.available(), reason="numba not installed")
def test_two_circles_kernel_equals_numpy_bit_for_bit(monkeypatch):
    r1, r2 = _cases()
    for sensors in ((0.0, 0.2), (-0.1, 0.1), (3.0, -1.5)):
        fast = two_circles(r1, r2, sensors=sensors)
        monkeypatch.setattr(_accel, "enabled", False)
        slow = two_circles(r1, r2, sensors=sensors)
        monkeypatch.setattr(_accel, "enabled", True)
        np.testing.assert_array_equal(fast.valid, slow.valid)
        np.testing.assert_array_equal(fast.points, slow.points)  # NaNs in the same places
        assert not fast.points.flags.writeable and fast.valid.any() and not fast.valid.all()


@pytest.mark.parametrize("planar", [True, False])
@pytest.mark.parametrize("accel", [True, False])
def test_two_circles_out_and_errors_on_both_paths(monkeypatch, accel, planar):
    monkeypatch.setattr(_accel, "enabled", accel)
    r1, r2 = _cases()
    pts = planar_points(r1.size) if planar else np.empty((r1.size, 1, 2))
    assert pts.shape == (r1.size, 1, 2) and pts.flags.c_contiguous != planar
    valid = np.empty((r1.size, 1), bool)
    res = two_circles(r1, r2, sensors=(0.0, 0.2), out=(pts, valid))
    assert res.points is pts and res.valid is valid and pts.flags.writeable
    ref = two_circles(r1, r2, sensors=(0.0, 0.2))
    np.testing.assert_array_equal(pts, ref.points)
    np.testing.assert_array_equal(valid, ref.valid)
    bad = r1.copy()
    bad[7] = -1.0
    with pytest.raises(ValidationError, match="r1"):
        two_circles(bad, r2, sensors=(0.0, 0.2))
    bad[7] = np.nan
    with pytest.raises(ValidationError, match="r1"):
        two_circles(bad, r2, sensors=(0.0, 0.2), out=(pts, valid))
    with pytest.raises(ValidationError, match="out points"):
        two_circles(r1, r2, sensors=(0.0, 0.2), out=(pts[:-1], valid))
    with pytest.raises(ValidationError, match="pair"):
        two_circles(r1, r2, sensors=(0.0, 0.2), out=pts)
