"""Self-test of the compiled kernels: each against its numpy path, on this machine.

Run by :func:`radarloc._accel.build` (``radarloc compile``) in a child process, so that a
kernel that crashes the interpreter takes only the child down. Each check compiles the
kernels it needs (the signatures the library's own calls use) and compares their results
with the numpy path's on small inputs, with the tolerances of ``tests/test_accel.py``.
Prints ``ok NAME`` or ``FAIL NAME: reason`` per check, then ``done``; exit code 0 when
every check passed. The data comes from plain numpy formulas and fixed seeds.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from . import _accel, _linalg_kernel


def _both(fn):
    """``(fn() with kernels, fn() on the numpy path)``."""
    _accel.enabled = True
    fast = fn()
    _accel.enabled = False
    try:
        slow = fn()
    finally:
        _accel.enabled = True
    return fast, slow


def _tones(f, a, n, frames, snr_db, seed):
    g = np.random.default_rng(seed)
    k = np.arange(n)
    ph = np.exp(2j * np.pi * g.uniform(0, 1, (frames, len(f))))
    x = ((np.asarray(a) * ph)[:, None, :] * np.exp(2j * np.pi * np.outer(k, f))).sum(-1)
    s = 10 ** (-snr_db / 20) / np.sqrt(2)
    return x + s * (g.standard_normal(x.shape) + 1j * g.standard_normal(x.shape))


def check_closed_forms() -> None:
    """The four closed forms (Shishanov 2019 eqs 4, 11, 13, 16), both outputs, bit for bit."""
    from .geometry import METHODS, planar_points

    g = np.random.default_rng(0)
    p = np.c_[g.uniform(-3, 3, 3000), g.uniform(0.1, 8, 3000)]
    s = (0.0, -0.2, 0.2)
    r = [np.hypot(p[:, 0] - x, p[:, 1]) + g.normal(0, 1e-3, 3000) for x in s]
    r = [np.abs(v) for v in r]
    inputs = {
        "two_circles": (r[1], r[2], (-0.2, 0.2), 1),
        "circle_hyperbola": (r[0], r[1] - r[2], s, 2),
        "circle_ellipse": (r[0], r[1] + r[2], s, 2),
        "two_hyperbolas": (r[1] - r[0], r[2] - r[0], s, 1),
    }
    for name, (a, b, sensors, k) in inputs.items():
        fn = METHODS[name].solve
        fast, slow = _both(lambda fn=fn, a=a, b=b, sensors=sensors: fn(a, b, sensors=sensors))
        if not (np.array_equal(fast.valid, slow.valid) and np.array_equal(
            fast.points, slow.points, equal_nan=True
        )):
            raise AssertionError(f"{name} differs from its numpy path")
        for pts in (planar_points(a.size, k), np.empty((a.size, k, 2))):  # both layouts
            valid = np.empty((a.size, k), bool)
            _accel.enabled = True
            fn(a, b, sensors=sensors, out=(pts, valid))
            if not np.array_equal(pts, slow.points, equal_nan=True):
                raise AssertionError(f"{name} with out= differs from its numpy path")


def check_relax() -> None:
    """RELAX: separated tones, a close pair (the joint polish), the CFAR order."""
    from .spectral import relax

    cases = [
        ([0.1, 0.3], [1, 1], 2, {}),
        ([0.1, 0.1 + 0.8 / 256, 0.3, 0.35], [1, 1, 1, 1], 4, {}),
        ([0.2, 0.2 + 0.5 / 256, 0.7], [1, 0.5, 0.1], "cfar", {"pfa": 1e-4}),
    ]
    for f, a, order, kw in cases:
        x = _tones(f, a, 256, 8, 20.0, 5)
        fast, slow = _both(lambda x=x, order=order, kw=kw: relax(x, order, **kw))
        if not np.array_equal(fast.valid, slow.valid):
            raise AssertionError(f"relax order {order}: components found differ")
        df = np.nanmax(np.abs(fast.frequencies - slow.frequencies))
        if not df <= 1e-9:
            raise AssertionError(f"relax order {order}: frequencies differ by {df:.2e}")


def check_periodogram_peak() -> None:
    """Newton steps on periodogram peaks (the MIMO refinement), a batch of rows."""
    from .array.angle import periodogram_peak

    g = np.random.default_rng(4)
    f_true = g.uniform(-0.4, 0.4, 6)
    t = np.arange(64)
    y = np.exp(2j * np.pi * f_true[:, None, None] * t) * g.uniform(0.5, 2, (6, 3, 1))
    y = y + 0.05 * (g.standard_normal(y.shape) + 1j * g.standard_normal(y.shape))
    start = f_true + g.uniform(-0.3, 0.3, 6) / 64
    fast, slow = _both(lambda: periodogram_peak(y, t, start, 0.5 / 64))
    df = float(np.max(np.abs(fast - slow)))
    if not df <= 1e-9 / 64:
        raise AssertionError(f"periodogram_peak: frequencies differ by {df:.2e} cycles")


def check_cfar_map() -> None:
    """A MIMO frame's map: the channels' power, CA-CFAR training sums, the peak test."""
    from .array.mimo import _channel_power
    from .spectral import cfar_2d, peaks_2d

    g = np.random.default_rng(6)
    cube = g.standard_normal((4, 32, 64)) + 1j * g.standard_normal((4, 32, 64))
    cube = cube.astype(np.complex64)
    cube[:, 5, 9] += 300.0
    cube[:, :2, 30:33] = 3.0  # a plateau: ties
    fast, slow = _both(lambda: _channel_power(cube))
    if not np.allclose(fast, slow, rtol=1e-6):
        raise AssertionError("channel power differs from the numpy path's")
    for circ in ((True, False), (False, True)):
        (n1, d1, k1), (n2, d2, k2) = _both(lambda c=circ: (
            (r := cfar_2d(slow, guard=(2, 2), train=(4, 8), circular=c)).noise,
            r.detections, peaks_2d(slow, r.detections | (slow > 8.0), circular=c)))
        if not np.all(np.abs(n1 - n2) <= 1e-12 * slow.max()):
            raise AssertionError(f"cfar_2d {circ}: training sums differ")
        if not (np.array_equal(d1, d2) and np.array_equal(k1, k2)):
            raise AssertionError(f"cfar_2d {circ}: detections or peaks differ")


def check_multilaterate() -> None:
    """The compiled Levenberg-Marquardt of ``multilaterate`` (2-D and 3-D)."""
    from .geometry import MeasurementModel, multilaterate

    g = np.random.default_rng(2)
    for dim in (2, 3):
        s = g.uniform(-1, 1, (4, dim))
        model = MeasurementModel.monostatic(s) + MeasurementModel.bistatic(s[[0]], s[[1]])
        truth = g.uniform(-3, 3, (20, dim))
        truth[:, 1] += 6.0
        z = model.predict(truth) + 1e-3 * g.standard_normal((20, model.size))
        fast, slow = _both(lambda z=z, m=model: multilaterate(z, m, sigma=1e-3))
        # the same iteration; where two runs stop near the optimum differs by rounding
        ok = fast.converged & slow.converged
        dp = np.nanmax(np.abs(fast.position[ok] - slow.position[ok]), initial=0.0)
        if not (ok.mean() > 0.9 and dp <= 1e-6):
            raise AssertionError(f"multilaterate {dim}-D: positions differ by {dp:.2e} m")


def check_pipeline() -> None:
    """The built-in scene through both pipelines: association, RELAX, the multipath fit."""
    from .scenario import builtin_pipelines, builtin_scene

    scene = builtin_scene(rng=3)
    stack, radar = builtin_pipelines()
    for name, pipe, data in (("stack", stack, scene.sweep_data), ("radar", radar, scene.fmcw_data)):
        fast, slow = _both(lambda p=pipe, d=data: p.run(d))
        if len(fast) != len(slow):
            raise AssertionError(f"{name}: {len(fast)} objects against {len(slow)}")
        dp = np.nanmax(np.abs(fast.positions - slow.positions), initial=0.0)
        if not dp <= 1e-6:
            raise AssertionError(f"{name}: object positions differ by {dp:.2e} m")


def check_tall_svd() -> None:
    """QR + Jacobi SVD of the multipath kernels against LAPACK, incl. rank-deficient."""
    g = np.random.default_rng(4)
    for trial in range(20):
        m = int(g.integers(3, 100))
        k = int(g.integers(1, min(m, 6) + 1))
        a = g.standard_normal((m, k)) + 1j * g.standard_normal((m, k))
        if trial % 3 == 1 and k > 1:
            a[:, 1] = a[:, 0]
        _, s, _ = _linalg_kernel.tall_svd(a)
        s2 = np.linalg.svd(a, compute_uv=False)
        if not np.allclose(s, s2, rtol=1e-12, atol=1e-14 * s2[0]):
            raise AssertionError("singular values differ from LAPACK's")


CHECKS = {
    "closed_forms": check_closed_forms,
    "tall_svd": check_tall_svd,
    "multilaterate": check_multilaterate,
    "relax": check_relax,
    "periodogram_peak": check_periodogram_peak,
    "cfar_map": check_cfar_map,
    "pipeline": check_pipeline,
}


def main() -> int:
    """Run every check (kernels compiled in this process); 0 when all passed."""
    import warnings

    from threadpoolctl import threadpool_limits

    if not _accel.available():
        print("FAIL setup: compiled kernels are not available in this process", flush=True)
        return 1
    failed = 0
    with threadpool_limits(limits=1, user_api="blas"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name, fn in CHECKS.items():
            print(f"checking {name} ...", flush=True)
            t0 = time.perf_counter()
            try:
                fn()
            except Exception as exc:  # a mismatch or any error: that kernel is not trusted
                failed += 1
                print(f"FAIL {name}: {type(exc).__name__}: {exc}", flush=True)
            else:
                print(f"ok {name} ({time.perf_counter() - t0:.1f} s)", flush=True)
    print("done", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
