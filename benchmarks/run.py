"""radarloc benchmarks: our median time against a reference measured in the same run.

Usage: ``python benchmarks/run.py [--quick] [--out results.json]`` (``make bench``). Every
row prints both times, their ratio and the accuracy of each side, so no speed-up can hide a
loss of accuracy. Set OPENBLAS_NUM_THREADS=1 (the Makefile does): per-frame work is
parallelised across frames, not inside BLAS (shared/NOTES.md).
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import references  # noqa: E402
from real_frames import case_real_frames  # noqa: E402
from recording import case_recording  # noqa: E402
from vna import case_vna  # noqa: E402

from radarloc import _accel  # noqa: E402
from radarloc.analysis import crb_tones  # noqa: E402
from radarloc.association import associate, detection_score  # noqa: E402
from radarloc.geometry import MeasurementModel, planar_points, two_circles  # noqa: E402
from radarloc.spectral import esprit, matrix_pencil, prony, relax  # noqa: E402


def measure_row(case, *, unit, acc, seconds=float("nan"), value=float("nan"), note=None):
    """A row with no same-run reference (pipeline time, memory): ours only."""
    row = dict(
        case=case,
        ours_s=seconds,
        ref_s=float("nan"),
        unit=unit,
        ours_acc=value,
        ref_acc=float("nan"),
        acc=acc,
        reference="-",
    )
    if note is not None:
        row["note"] = note
    return row


def median_time(fn, repeat: int) -> float:
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts))


def tones(f, a, n, frames, snr_db, rng):
    g = np.random.default_rng(rng)
    idx = np.arange(n)
    ph = np.exp(2j * np.pi * g.uniform(0, 1, (frames, len(f))))
    x = (a * ph)[:, None, :] * np.exp(2j * np.pi * np.asarray(f) * idx[:, None])
    x = x.sum(-1)
    s2 = 10 ** (-snr_db / 10)
    return x + np.sqrt(s2 / 2) * (g.standard_normal(x.shape) + 1j * g.standard_normal(x.shape)), s2


def rmse_ratio(est, f, a, n, s2):
    e = np.sort(est, axis=-1) - np.sort(f)
    crb = np.sqrt(crb_tones(np.sort(f), np.asarray(a)[np.argsort(f)], n, s2))
    return float(np.max(np.sqrt(np.mean(e**2, axis=0)) / crb))


def case_relax(name, f, frames, repeat, rows):
    from radarloc import _accel

    n, a = 256, np.ones(len(f))
    x, s2 = tones(f, a, n, frames, 20.0, 1)
    k = len(f)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ours = relax(x, k)
    ref = references.relax_reference(x, k)
    refb = references.relax_reference_batched(x, k)
    t_ours = median_time(lambda: relax(x, k), repeat) / frames
    t_ref = median_time(lambda: references.relax_reference(x, k), max(1, repeat // 2)) / frames
    t_refb = median_time(lambda: references.relax_reference_batched(x, k), repeat) / frames
    kind = "numba" if _accel.available() else "numpy"
    acc = rmse_ratio(ours.frequencies, f, a, n, s2)
    entries = [
        (f" ({kind})", t_ours, acc, t_ref, ref, "per-frame numpy RELAX (minimize_scalar)"),
        (
            f" ({kind}, batched ref)",
            t_ours,
            acc,
            t_refb,
            refb,
            "batched numpy RELAX (golden section, 1e-6 cost)",
        ),
    ]
    if _accel.available():  # the pure-numpy path against the same batched reference
        _accel.enabled = False
        try:
            slow = relax(x, k)
            t_slow = median_time(lambda: relax(x, k), repeat) / frames
        finally:
            _accel.enabled = True
        entries.append(
            (
                " (numpy path, batched ref)",
                t_slow,
                rmse_ratio(slow.frequencies, f, a, n, s2),
                t_refb,
                refb,
                "batched numpy RELAX (golden section, 1e-6 cost)",
            )
        )
    for label, t_o, acc_o, t, r, what in entries:
        rows.append(
            dict(
                case=name + label,
                ours_s=t_o,
                ref_s=t,
                unit="s/frame",
                ours_acc=acc_o,
                ref_acc=rmse_ratio(r, f, a, n, s2),
                acc="RMSE/sqrt(CRB)",
                reference=what,
            )
        )


def case_spectrum(name, f, frames, rows):
    """RELAX against the 'spectrum' package's estimators on the same frames (issue 7)."""
    import logging

    try:
        import spectrum  # noqa: F401
    except ImportError:  # `make bench` installs it (requirements/bench.txt)
        print(f"  {name}: the 'spectrum' package is not installed; skipped", file=sys.stderr)
        return
    root = logging.getLogger()
    handlers = list(root.handlers)
    try:
        _spectrum_rows(name, f, frames, rows)
    finally:  # its functions log through the root logger, which adds a handler that then
        root.handlers[:] = handlers  # prints every INFO line of Dask's loggers


def _spectrum_rows(name, f, frames, rows):
    n, a = 256, np.ones(len(f))
    x, s2 = tones(f, a, n, frames, 20.0, 2)
    k = len(f)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ours = relax(x, k)
        t_ours = median_time(lambda: relax(x, k), 3) / frames
        for label, fn in (
            ("spectrum modcovar(32) + roots", references.spectrum_modcovar),
            ("spectrum pmusic(20)", references.spectrum_music),
        ):
            est = fn(x, k)
            t_ref = median_time(lambda fn=fn: fn(x, k), 1) / frames
            rows.append(
                dict(
                    case=f"{name} vs {label}",
                    ours_s=t_ours,
                    ref_s=t_ref,
                    unit="s/frame",
                    ours_acc=rmse_ratio(ours.frequencies, f, a, n, s2),
                    ref_acc=rmse_ratio(np.nan_to_num(est, nan=0.5), f, a, n, s2),
                    acc="RMSE/sqrt(CRB)",
                    reference=label,
                )
            )


def case_subspace(frames, rows):
    """ESPRIT at N = 256 against a textbook covariance ESPRIT; the SVD route by size."""
    import scipy.sparse.linalg

    from radarloc.spectral._common import check_svd_size, hankel

    f, a, n = np.array([0.1, 0.1 + 1.0 / 256]), np.ones(2), 256
    x, s2 = tones(f, a, n, frames, 20.0, 5)
    ours = esprit(x, 2)
    t_ours = median_time(lambda: esprit(x, 2), 3) / frames
    ref = references.esprit_covariance_reference(x, 2)
    t_ref = median_time(lambda: references.esprit_covariance_reference(x, 2), 3) / frames
    rows.append(dict(
        case="esprit N=256 K=2 close pair vs covariance ESPRIT", ours_s=t_ours, ref_s=t_ref,
        unit="s/frame", ours_acc=rmse_ratio(ours.frequencies, f, a, n, s2),
        ref_acc=rmse_ratio(ref, f, a, n, s2), acc="RMSE/sqrt(CRB)",
        reference="forward-backward covariance (M = N/2), numpy eigh, LS shift invariance",
    ))
    notes = []
    for size, p in ((128, 2), (256, 2), (256, 8), (384, 2), (1601, 4)):
        # ESPRIT's own matrix: forward-backward windows of p tones at 20 dB
        y, _ = tones(np.linspace(0.1, 0.4, p), np.ones(p), size, 1, 20.0, 6)
        h = hankel(y, 2 * size // 3)
        h = np.concatenate([h, np.flip(h, axis=-2).conj()], axis=-1)[0]
        h = np.ascontiguousarray(h.conj().T)
        t_full = median_time(lambda h=h: np.linalg.svd(h, full_matrices=False), 3)
        v0 = np.ones(min(h.shape), complex)
        t_trunc = median_time(
            lambda h=h, p=p, v0=v0: scipy.sparse.linalg.svds(h, k=p, v0=v0, tol=1e-12), 3
        )
        pick = "full" if check_svd_size("bench", 1, *h.shape, p) else "truncated"
        notes.append(f"N={size} K={p}: full {t_full * 1e3:.1f} ms, truncated "
                     f"{t_trunc * 1e3:.1f} ms -> {pick}")
    rows[-1]["note"] = "SVD choice (one frame): " + "; ".join(notes)


def case_mp(frames, repeat, rows):
    n = 1601
    f = np.array([0.1, 0.1 + 1.5 / n, 0.3])
    a = np.array([1.0, 0.8, 0.5])
    x, s2 = tones(f, a, n, frames, 20.0, 2)
    ref = references.matrix_pencil_reference(x, 3)
    t_ref = median_time(lambda: references.matrix_pencil_reference(x, 3), repeat) / frames
    for name, fn in (("matrix_pencil", matrix_pencil), ("prony", prony), ("esprit", esprit)):
        ours = fn(x, 3)
        t_ours = median_time(lambda fn=fn: fn(x, 3), repeat) / frames
        rows.append(
            dict(
                case=f"{name} N=1601 K=3",
                ours_s=t_ours,
                ref_s=t_ref,
                unit="s/frame",
                ours_acc=rmse_ratio(ours.frequencies, f, a, n, s2),
                ref_acc=rmse_ratio(ref, f, a, n, s2),
                acc="RMSE/sqrt(CRB)",
                reference="full-SVD matrix pencil",
            )
        )


def case_pipeline(repeat, rows):
    """One frame of the built-in scene through both pipelines (the main job), one core."""
    from radarloc.scenario import builtin_pipelines, builtin_scene

    scene = builtin_scene(rng=0)
    stack, radar = builtin_pipelines()

    def frame():
        return stack.run(scene.sweep_data), radar.run(scene.fmcw_data)

    from radarloc.spectral import sweep_delays

    objs = frame()
    sd, cfg = scene.sweep_data, stack.config

    def relax_stage():
        return sweep_delays(sd.s[0], sd.sweep, method=cfg.estimator, order=cfg.order)

    # each part timed in turn in every round (the machine's speed drifts: parts timed in
    # separate loops gave a negative 'rest'); the rest is the median of per-round differences
    t_frame, t_st, t_rl, t_rd = interleaved_times(
        [frame, lambda: stack.run(sd), relax_stage, lambda: radar.run(scene.fmcw_data)], repeat
    )
    t, t_min = float(np.median(t_frame)), float(np.min(t_frame))
    t_stack, t_relax, t_radar = (float(np.median(v)) for v in (t_st, t_rl, t_rd))
    t_rest = float(np.median(np.subtract(t_st, t_rl)))
    rows.append(
        measure_row(
            "pipeline: built-in scene, one frame",
            seconds=t,
            value=float(sum(len(o) for o in objs)),
            unit="s/frame",
            acc="objects",
            note=f"{1 / t:.1f} frames/s (fastest frame {t_min * 1e3:.2f} ms: the machine's noise "
            f"shows in the gap); stack (3 x 1601-point sweeps) {t_stack * 1e3:.1f} ms "
            f"(RELAX + CFAR {t_relax * 1e3:.1f} ms, association and the rest "
            f"{t_rest * 1e3:.1f} ms), 77 GHz radar {1e3 * t_radar:.1f} ms alone; "
            f"a 20 Hz cycle is {100 * t * 20:.0f} % busy",
        )
    )


def case_mimo(repeat, rows, frames=200):
    """One TDM-MIMO frame (3 TX x 4 RX, 64 loops, 256 samples) against the TI-style numpy chain.

    Two moving objects at 10 dB per sample, from tests/tdm_oracle.py (independent of
    radarloc.simulation). Accuracy: the worst angle error of the two objects, degrees.
    """
    import tracemalloc

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    import tdm_oracle as O
    from radarloc.array.mimo import detect_mimo
    from radarloc.data import FMCWData
    from radarloc.waveform import FMCW

    w = FMCW(carrier=O.F0, bandwidth=O.SLOPE * O.N / O.FS, chirp_duration=O.N / O.FS,
             samples_per_chirp=O.N, sample_rate=O.FS, chirps_per_frame=O.LOOPS)
    tx, rx = O.single_row()
    pairs = [(i, 3 + j) for i in range(3) for j in range(4)]
    objs = [((2.0, 8.0, 0.0), (0.5, 1.0, 0.0), 1.0), ((-3.0, 12.0, 0.0), (0.0, -1.0, 0.0), 0.5)]
    x, _ = O.beats(objs, tx, rx, snr_db=10.0, rng=9)
    d = FMCWData(x, w, pairs, np.vstack([tx, rx]), chirp_interval=3 * O.TC,
                 chirp_offset=np.repeat(np.arange(3), 4) * O.TC)
    centre = (tx[:, None, 0] + rx[None, :, 0]).mean() / 2
    want = np.sort([np.degrees(np.arcsin((p[0] + v[0] * O.mid_time(3) - centre)
                    / np.linalg.norm(np.add(p, np.multiply(v, O.mid_time(3))) - [centre, 0, 0])))
                    for p, v, _ in objs])
    frame = d.samples[0]
    t_ours, t_ref = interleaved_medians(
        [lambda: detect_mimo(d), lambda: references.mimo_frame_reference(frame)], repeat
    )
    det = detect_mimo(d)
    ours_err = float(np.max(np.abs(np.sort(np.degrees(np.arcsin(det.u))) - want)))
    ref = references.mimo_frame_reference(frame)
    ref_deg = np.sort(np.degrees(np.arcsin((ref[:, 2] - 32) / 32)))
    ref_err = float(np.max(np.abs(ref_deg - want))) if len(ref) == 2 else float("nan")
    tracemalloc.start()
    peaks = []
    for k in range(frames):
        detect_mimo(d)
        if k in (0, frames - 1):
            peaks.append(tracemalloc.get_traced_memory()[1] / 2**20)
            tracemalloc.reset_peak()
    tracemalloc.stop()
    rows.append(dict(
        case="MIMO frame 3TX x 4RX, 64 x 256: detect_mimo vs TI-style numpy chain",
        ours_s=t_ours, ref_s=t_ref, unit="s/frame", ours_acc=ours_err, ref_acc=ref_err,
        acc="max angle error (deg)",
        reference="Hann range + Doppler FFT, CA-CFAR on range rows, 64-point angle FFT",
        note=f"ours {len(det)} detections, reference {len(ref)}; traced peak memory "
             f"{peaks[0]:.1f} MiB in frame 1, {peaks[1]:.1f} MiB in frame {frames}",
    ))


HWM = (
    "def hwm():\n"
    "    for line in open('/proc/self/status'):\n"
    "        if line.startswith('VmHWM:'):\n"
    "            return int(line.split()[1]) / 1024\n"
)


def case_memory(rows, frames=1000):
    """Peak resident memory of `radarloc run` and of a RELAX batch, each in a fresh process."""

    code = (
        HWM + "import numpy as np, tracemalloc\n"
        "from radarloc.spectral import relax\n"
        "g = np.random.default_rng(0); n = 256\n"
        "t = np.arange(n)\n"
        "def batch(m):\n"
        "    x = np.exp(2j*np.pi*0.1*t) + np.exp(2j*np.pi*0.3*t)\n"
        "    return x + 0.1 * (g.standard_normal((m, n)) + 1j * g.standard_normal((m, n)))\n"
        f"x = batch({frames}); relax(x, 2)\n"
        "tracemalloc.start(); peaks = []\n"
        "for _ in range(5):\n"
        "    tracemalloc.reset_peak(); relax(batch(100), 2)\n"
        "    peaks.append(tracemalloc.get_traced_memory()[1])\n"
        "print(hwm(), *peaks)\n"
    )
    tmp = Path(__file__).resolve().parent / ".bench-run-out"
    # Peak RSS from /proc (VmHWM): getrusage's ru_maxrss survives fork + exec, so a child
    # would report this benchmark's own peak.
    run_code = HWM + (
        f"from radarloc.cli import main\nmain(['run', '--out', {str(tmp)!r}, '-q'])\nprint(hwm())\n"
    )
    r = subprocess.run([sys.executable, "-c", run_code], capture_output=True, text=True, check=True)
    rss_run = float(r.stdout.split()[-1])
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    rss_relax, *peaks = (float(v) for v in out.stdout.split())
    growth = (max(peaks[1:]) - min(peaks[1:])) / max(peaks[1:])
    rows.append(
        measure_row(
            f"memory: relax batch of {frames} frames",
            value=rss_relax,
            unit="MiB",
            acc="peak RSS MiB",
            note=f"peak RSS {rss_relax:.0f} MiB; traced peak per 100-frame batch, 5 batches: "
            + ", ".join(f"{p / 2**20:.1f}" for p in peaks)
            + f" MiB (spread {100 * growth:.1f} %: no growth with frames processed)",
        )
    )
    rows.append(
        measure_row(
            "memory: radarloc run (built-in)", value=rss_run, unit="MiB", acc="peak RSS MiB"
        )
    )


def interleaved_times(fns, repeat: int) -> list[list[float]]:
    """Times of each function, run in turn ``repeat`` times (one phase of the machine for
    all: this sandbox changes speed by 1.6x for minutes at a time); each is called once
    first, outside the timing (compilation, first touch of fresh buffers)."""
    ts = [[] for _ in fns]
    for fn in fns:
        fn()
    for _ in range(repeat):
        for t, fn in zip(ts, fns, strict=True):
            t0 = time.perf_counter()
            fn()
            t.append(time.perf_counter() - t0)
    return ts


def interleaved_medians(fns, repeat: int) -> list[float]:
    """Median time of each function of :func:`interleaved_times`."""
    return [float(np.median(t)) for t in interleaved_times(fns, repeat)]


def closed_form_row(case, n, fns, a, b, k, repeat, **extra):
    """Rows for one closed form's timed calls against both floors, all timed interleaved.

    ``fns``: (label, fn) pairs of ours. Floors: the memory-copy loop over the same arrays
    (``references.copy_loop_setup``; the target's floor) and a ``memcpy`` of one buffer of the
    same bytes (streaming stores where glibc uses them: the stricter one).
    """
    loop, loop_kind = references.copy_loop_setup()
    pts, valid = np.empty((k, 2, n)), np.empty((k, n), bool)
    loop(a[:8], b[:8], pts[:, :, :8], valid[:, :8])  # compile
    src = np.ones(n * (16 + 17 * k) // 2, np.uint8)  # read 16 B, write 17 B a slot
    dst = np.empty_like(src)
    times = interleaved_medians(
        [lambda: loop(a, b, pts, valid), lambda: references.memcpy_floor(src, dst)]
        + [fn for _, fn in fns],
        repeat,
    )
    t_loop, t_memcpy = times[:2]
    rows = []
    for (label, _), t_ours in zip(fns, times[2:], strict=True):
        rows.append(
            dict(
                case=f"{case}{label}",
                ours_s=t_ours,
                ours_acc=n / t_ours / 1e6,
                acc="M pairs/s",
                floor_s=t_loop,
                floor_ratio=t_loop / t_ours,
                floor_kind=loop_kind,
                memcpy_s=t_memcpy,
                memcpy_ratio=t_memcpy / t_ours,
                **extra,
            )
        )
    return rows


def case_two_circles(npairs, repeat, rows):
    from radarloc import _accel

    g = np.random.default_rng(3)
    r1 = g.uniform(5, 6, npairs)
    r2 = r1 + g.uniform(-0.1, 0.1, npairs)
    out = (planar_points(npairs), np.empty((npairs, 1), bool))
    two_circles(r1[:10], r2[:10], sensors=(0.0, 0.2))  # compile the kernel first
    t_ref = median_time(lambda: references.two_circles_reference(r1, r2, 0.2), repeat)
    kind = "numba" if _accel.available() else "numpy"
    fns = [
        (f" ({kind})", lambda: two_circles(r1, r2, sensors=(0.0, 0.2))),
        (f" out= ({kind})", lambda: two_circles(r1, r2, sensors=(0.0, 0.2), out=out)),
    ]
    for row in closed_form_row(f"two_circles {npairs:.0e} pairs", npairs, fns, r1, r2, 1, repeat,
                               ref_s=t_ref, unit="s", reference="plain numpy eq 4"):
        row["ref_acc"] = npairs / t_ref / 1e6
        rows.append(row)


def case_three_sensor(npairs, repeat, rows):
    """The three-sensor closed forms against copies of the same bytes they move."""
    from radarloc import _accel, geometry

    g = np.random.default_rng(4)
    s = (0.0, -0.2, 0.2)
    x, y = g.uniform(-3, 3, npairs), g.uniform(1, 8, npairs)
    r = [np.hypot(x - xs, y) for xs in s]
    inputs = {
        "circle_hyperbola": (r[0], r[1] - r[2], 2),
        "circle_ellipse": (r[0], r[1] + r[2], 2),
        "two_hyperbolas": (r[1] - r[0], r[2] - r[0], 1),
    }
    kind = "numba" if _accel.available() else "numpy"
    for name, (a, b, k) in inputs.items():
        fn = getattr(geometry, name)
        fn(a[:10], b[:10], sensors=s)  # compile
        out = (planar_points(npairs, k), np.empty((k, npairs), bool).T)
        fns = [(f" out= ({kind})", lambda fn=fn, a=a, b=b, out=out: fn(a, b, sensors=s, out=out))]
        rows.extend(
            closed_form_row(f"{name} {npairs:.0e}", npairs, fns, a, b, k, repeat,
                            ref_s=float("nan"), ref_acc=float("nan"), unit="s",
                            reference="memory-copy loop of the same arrays")
        )


def case_association(sizes, rows):
    s = np.array([[-1.0, 0.0], [0.0, 0.0], [1.0, 0.0]])
    model = MeasurementModel.monostatic(s)
    g = np.random.default_rng(4)
    times, f1 = [], []
    for n in sizes:
        pts = np.column_stack([g.uniform(-20, 20, n), g.uniform(2, 40, n)])
        det = [L + 0.001 * g.standard_normal(n) for L in model.predict(pts).T]
        t = median_time(lambda det=det: associate(det, model, sigma=0.001), 3)
        res = associate(det, model, sigma=0.001)
        times.append(t)
        f1.append(detection_score(res.reported(), pts, gate=0.2).f1)
    slope = float(np.polyfit(np.log(sizes), np.log(times), 1)[0])
    for n, t, f in zip(sizes, times, f1, strict=True):
        rows.append(
            dict(
                case=f"associate {n} targets x 3 sensors",
                ours_s=t,
                ref_s=float("nan"),
                unit="s",
                ours_acc=f,
                ref_acc=float("nan"),
                acc="F1",
                reference="-",
                exponent=slope,
            )
        )


def case_sweep(trials, rows):
    """A CPU-bound sweep (association of random scenes) on 1 and 2 LocalCluster workers.

    Both runs include starting their cluster; the datasets must be identical.
    """
    from radarloc.sweep import SweepSpec, run_sweep

    spec = SweepSpec(
        "association",
        grid={"scatterers": [8, 10, 12, 14]},
        fixed={"method": "global3"},
        trials=trials,
        seed=3,
        chunk_trials=max(1, trials // 16),  # 64 tasks: the last ones leave a worker idle briefly
    )
    tasks = 4 * -(-trials // spec.chunk_trials)
    out = {}
    t = time.perf_counter()
    run_sweep(spec, scheduler="inprocess")
    t_inproc = time.perf_counter() - t
    for w in (1, 2):
        t = time.perf_counter()
        out[w] = run_sweep(spec, scheduler="local", workers=w)
        out[w + 10] = time.perf_counter() - t
    same = all(
        np.array_equal(out[1][v].values, out[2][v].values, equal_nan=True) for v in out[1].data_vars
    )
    rows.append(
        dict(
            case=f"sweep {tasks} tasks, 2 workers vs 1 ({'identical' if same else 'DIFFERENT'})",
            ours_s=out[12],
            ref_s=out[11],
            unit="s",
            ours_acc=float(out[2].f1.mean()),
            ref_acc=float(out[1].f1.mean()),
            acc="mean F1",
            reference="the same sweep on 1 worker",
            note=f"in-process (no cluster) {t_inproc:.2f} s; each cluster run includes "
            "starting it and importing radarloc in its workers (~2.4 s here)",
        )
    )


def case_cli(repeat, rows):
    """Latency a user feels: ``radarloc --help`` and a one-shot ``radarloc run``.

    Each a fresh process (imports included), median of ``repeat``; the run with the
    compiled kernels allowed (``RADARLOC_NUMBA=auto``, what an install with the ``fast``
    extra does) against the numpy paths (``off``): the ``fast`` extra must never make a
    one-shot command slower.
    """
    import os
    import tempfile

    exe = [sys.executable, "-m", "radarloc"]

    def once(args, numba):
        env = dict(os.environ, RADARLOC_NUMBA=numba)
        with tempfile.TemporaryDirectory() as tmp:
            argv = [a.replace("{tmp}", tmp) for a in args]
            t = time.perf_counter()
            subprocess.run(exe + argv, env=env, check=True, capture_output=True)
            return time.perf_counter() - t

    t_help = float(np.median([once(["--help"], "auto") for _ in range(repeat)]))
    rows.append(measure_row("cli: radarloc --help", seconds=t_help, unit="s", acc="-"))
    run = ["run", "--out", "{tmp}/out", "-q"]
    # in turn, so that both see the same phases of the machine
    pairs = [(once(run, "auto"), once(run, "off")) for _ in range(repeat)]
    t_auto, t_off = (float(np.median(v)) for v in zip(*pairs, strict=True))
    rows.append(
        dict(
            case="cli: one-shot radarloc run, kernels allowed vs numpy",
            ours_s=t_auto,
            ref_s=t_off,
            unit="s",
            ours_acc=float("nan"),
            ref_acc=float("nan"),
            acc="-",
            reference="the same run with RADARLOC_NUMBA=off",
        )
    )


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``; the platform's word elsewhere)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--quick", action="store_true", help="small sizes, for CI smoke use")
    p.add_argument("--out", default="benchmarks/results.json", help="JSON output path")
    args = p.parse_args(argv)
    q = args.quick
    rows: list[dict] = []
    case_relax("relax K=2 separated", np.array([0.1, 0.3]), 20 if q else 200, 3, rows)
    case_relax(
        "relax K=4 close pair",
        np.array([0.1, 0.1 + 0.8 / 256, 0.3, 0.35]),
        10 if q else 100,
        3,
        rows,
    )
    case_spectrum("relax K=2 separated", np.array([0.1, 0.3]), 5 if q else 40, rows)
    case_spectrum(
        "relax K=4 close pair", np.array([0.1, 0.1 + 0.8 / 256, 0.3, 0.35]), 5 if q else 40, rows
    )
    case_mp(2 if q else 10, 3, rows)
    case_subspace(5 if q else 40, rows)
    case_two_circles(10**5 if q else 10**7, 9, rows)
    case_three_sensor(10**5 if q else 10**7, 9, rows)
    case_association([10, 25] if q else [10, 25, 50, 100, 200], rows)
    case_pipeline(5 if q else 101, rows)  # ~2.5 s: medians of 9 moved by 2x with the machine
    case_mimo(5 if q else 51, rows, frames=20 if q else 200)
    case_real_frames(rows, interleaved_times, frames=20 if q else 1000, repeat=3 if q else 7)
    case_memory(rows, frames=100 if q else 1000)
    case_cli(3 if q else 5, rows)
    case_sweep(4 if q else 1200, rows)  # ~20 s of work: a cluster start is ~2.4 s a run
    case_recording(rows, frames=40 if q else 1000)
    case_vna(rows, sizes=(250, 1601) if q else (250, 1601, 10001, 20001), repeat=3 if q else 5)
    head = (
        f"{'case':<46} {'ours':>11} {'reference':>11} {'ratio':>7}  "
        f"{'ours acc':>9} {'ref acc':>9}  accuracy"
    )
    print(head)
    print("-" * len(head))
    for r in rows:
        ratio = r["ref_s"] / r["ours_s"] if np.isfinite(r["ref_s"]) else float("nan")
        r["speedup"] = ratio
        print(
            f"{r['case']:<46} {r['ours_s']:11.3e} {r['ref_s']:11.3e} {ratio:7.2f}  "
            f"{r['ours_acc']:9.3f} {r['ref_acc']:9.3f}  {r['acc']}"
        )
    extra = [r for r in rows if "floor_ratio" in r]
    for r in extra:
        print(
            f"  {r['case']}: memory-copy loop ({r['floor_kind']}) {r['floor_s']:.3e} s -> ours "
            f"at {r['floor_ratio']:.2f} of it; memcpy of the same bytes {r['memcpy_s']:.3e} s "
            f"-> {r['memcpy_ratio']:.2f}"
        )
    for r in rows:
        if "note" in r:
            print(f"  {r['case']}: {r['note']}")
    exps = [r for r in rows if "exponent" in r]
    if exps:
        print(
            f"  association time grows as N^{exps[-1]['exponent']:.2f} "
            f"(10..{exps[-1]['case'].split()[1]} targets)"
        )
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"  peak resident memory of this run: {peak:.0f} MiB")
    kernels = _accel.status()
    print(
        f"  machine: {cpu_model()}, numpy {np.__version__}; kernels: {kernels['state']} "
        f"(numba {kernels['numba']}, CPU {kernels['cpu']})"
    )
    meta = dict(
        machine=platform.machine(),
        processor=platform.processor(),
        cpu=cpu_model(),
        kernels=kernels,
        python=platform.python_version(),
        numpy=np.__version__,
        quick=q,
        peak_rss_mib=peak,
    )
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(dict(meta=meta, rows=rows), indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
