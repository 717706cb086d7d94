"""Property tests: any finite input of a valid shape gives a result or a radarloc error."""

import warnings

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from radarloc import RadarlocError, RadarlocWarning
from radarloc.association import associate, triangle_search, two_antenna_model
from radarloc.spectral import ESTIMATORS, estimate, estimate_order

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False, width=64)
signals = st.one_of(
    hnp.arrays(np.float64, st.integers(1, 40), elements=finite),
    hnp.arrays(np.complex128, st.integers(1, 40),
               elements=st.complex_numbers(max_magnitude=1e3, allow_nan=False,
                                           allow_infinity=False)),
)


@pytest.mark.parametrize("method", sorted(ESTIMATORS))
@given(x=signals, order=st.integers(1, 4))
def test_estimators_never_crash(method, x, order):
    try:
        with warnings.catch_warnings():  # a ConvergenceWarning is a legitimate answer
            warnings.simplefilter("ignore", RadarlocWarning)
            r = estimate(x, method, order)
    except RadarlocError:
        return
    assert r.frequencies.shape[-1] >= 1
    f = r.frequencies[r.valid]
    assert np.isfinite(f).all()
    assert ((f >= 0) & (f <= (0.5 if r.real else 1.0) + 1e-12)).all()
    assert np.isfinite(r.cost).all() and (r.cost >= -1e-9).all()


@given(x=signals)
def test_order_estimation_never_crashes(x):
    try:
        k = estimate_order(x)
    except RadarlocError:
        return
    assert k.shape == () and k >= 0


lengths = st.lists(st.floats(0.0, 40.0, allow_nan=False), min_size=0, max_size=6)


@given(d1=lengths, d2=lengths, dt=lengths)
def test_association_never_crashes(d1, d2, dt):
    ants = np.array([[-0.5, 0.0], [0.5, 0.0]])
    model = two_antenna_model(ants)
    for fn in (lambda: associate([d1, d2, dt], model, sigma=0.01),
               lambda: triangle_search([d1, d2, dt], ants)):
        try:
            res = fn()
        except RadarlocError:
            continue
        assert res.positions.shape[1] == 2 and len(res.label) == len(res)
        assert set(res.label.tolist()) <= {"real", "ghost", "ambiguous"}


points = st.lists(
    st.tuples(st.floats(-8.0, 8.0), st.floats(1.0, 12.0)), min_size=1, max_size=5, unique=True
)


@given(pts=points, perm_seed=st.integers(0, 2**16))
def test_association_is_invariant_to_the_order_of_detections(pts, perm_seed):
    """Permuting each channel's detections permutes nothing in the output set."""
    from radarloc.geometry import MeasurementModel

    truth = np.array(pts)
    s = np.array([[-0.5, 0.0], [0.0, 0.0], [0.5, 0.0]])
    model = MeasurementModel.monostatic(s)
    det = [model.predict(truth)[:, m] for m in range(3)]
    rng = np.random.default_rng(perm_seed)
    shuffled = [d[rng.permutation(d.size)] for d in det]
    a = associate(det, model, sigma=0.005)
    b = associate(shuffled, model, sigma=0.005)

    def as_set(res):
        order = np.lexsort((res.positions[:, 1], res.positions[:, 0], res.label))
        return res.label[order].tolist(), np.round(res.positions[order], 9)

    la, pa = as_set(a)
    lb, pb = as_set(b)
    assert la == lb
    np.testing.assert_allclose(pa, pb, atol=1e-8)
