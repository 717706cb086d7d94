"""Real frames: OpenRadar's IWR1443 room frame through radarloc against a plain numpy chain.

The frame (../shared/data/real/openradar/doppler_example_1.npy, Apache-2.0, PreSenseRadar/
OpenRadar's data folder; people walking in a room) is packed into a DCA1000 capture and read
back as tests/test_real_frames.py does. Rows, each timed in turn with the TI-style numpy chain
of ``references.mimo_frame_reference`` on the same frame in the same run (its ratio is the
column to read):

- ``detect_mimo``, ``Pipeline(height='none')``, the full pipeline without a budget and with
  the profile's 100 ms frame period as its budget (the median and the worst frame);
- a crowded frame: the real frame with 40 point echoes added (tests/tdm_oracle.py, not
  radarloc's simulation), 30-50 detections;
- a capture of many frames (the real frame, fresh noise and a walker moving through it in
  each) under the budget: the worst frame against the capture's median.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

TESTS = Path(__file__).resolve().parents[1] / "tests"


def _skip_row(rows: list, why: str) -> None:
    rows.append(dict(case=f"real frames: skipped ({why})", ours_s=float("nan"),
                     ref_s=float("nan"), unit="s/frame", ours_acc=float("nan"),
                     ref_acc=float("nan"), acc="-", reference="-"))


def _row(rows, case, ours, ref, note, acc=float("nan"), acc_name="detections"):
    rows.append(dict(case=case, ours_s=float(np.median(ours)), ref_s=float(np.median(ref)),
                     unit="s/frame", ours_acc=acc, ref_acc=float("nan"), acc=acc_name,
                     reference="TI-style numpy chain of the same frame (Hann range + Doppler "
                     "FFT, CA-CFAR, angle FFT)",
                     note=f"worst {max(ours) * 1e3:.1f} ms ({max(ours) / np.median(ref):.0f}x "
                     f"the chain's median); {note}"))


def case_real_frames(rows: list, timer, *, frames: int = 1000, repeat: int = 7) -> None:
    """Rows for the real frame, a crowded one and a capture (``timer``: interleaved_times)."""
    sys.path.insert(0, str(TESTS))
    import test_real_frames as T

    if not (T.FRAME / "doppler_example_1.npy").is_file():
        return _skip_row(rows, f"{T.FRAME} is not here")
    import references

    from radarloc.array import detect_mimo
    from radarloc.data import FMCWData
    from radarloc.pipeline import Pipeline

    with tempfile.TemporaryDirectory() as tmp:
        room = T._capture(T._frame(), Path(tmp))
    period = 0.1  # the profile's frameCfg: 100 ms
    full = Pipeline(sensor_height=1.0)
    cut = Pipeline(sensor_height=1.0, frame_budget=period)
    plain = Pipeline(height="none")
    chain = lambda d: (lambda: references.mimo_frame_reference(d.samples[0]))  # noqa: E731
    t = timer([chain(room), lambda: detect_mimo(room), lambda: plain.run(room),
               lambda: full.run(room), lambda: cut.run(room)], repeat)
    n_det = len(detect_mimo(room))
    o_full, o_cut = full.run(room), cut.run(room)
    what = f"{n_det} detections; {len(o_full)} objects ({len(o_cut)} under the budget)"
    _row(rows, "real IWR1443 room frame: detect_mimo", t[1], t[0], what, n_det)
    _row(rows, "real room frame: Pipeline(height='none')", t[2], t[0], what, n_det)
    _row(rows, "real room frame: Pipeline, no budget", t[3], t[0], what, n_det)
    _row(rows, f"real room frame: Pipeline, {period * 1e3:.0f} ms budget", t[4], t[0], what,
         n_det)

    # a crowded frame: 40 point echoes more, anywhere in range, angle and velocity
    g = np.random.default_rng(40)
    x = T._frame()
    noise = np.sqrt(np.median(np.abs(np.fft.fft(x[0, :, 0, 0], axis=-1)) ** 2) / 128)
    for _ in range(40):
        x = x + T._echo(room, g.uniform(0.6, 5.6), g.uniform(-50, 50), g.uniform(-3, 3),
                        noise * 10 ** g.uniform(-1, 0.3))
    with tempfile.TemporaryDirectory() as tmp:
        crowd = T._capture(x, Path(tmp))
    t = timer([chain(crowd), lambda: cut.run(crowd)], max(3, repeat // 2))
    t0 = time.perf_counter()
    o = full.run(crowd)
    t_full = time.perf_counter() - t0
    n_det = len(detect_mimo(crowd))
    _row(rows, f"crowded real frame (+40 echoes): Pipeline, {period * 1e3:.0f} ms budget",
         t[1], t[0], f"{n_det} detections; {len(o)} objects; no budget: one frame "
         f"{t_full:.2f} s", n_det)

    # a capture: every frame the real one with fresh noise and a walker moving through
    sigma = noise / np.sqrt(2)
    times = []
    base = room.samples[0]
    for k in range(frames):
        walker = T._echo(room, 1.0 + 4.0 * k / max(frames - 1, 1), 20.0, 1.0, noise)
        walker = walker[0].transpose(1, 2, 0, 3).reshape(base.shape)
        s = base + walker + sigma * (g.standard_normal(base.shape)
                                     + 1j * g.standard_normal(base.shape))
        d = FMCWData(s[None], room.waveform, room.pairs, room.positions,
                     chirp_interval=room.chirp_interval, chirp_offset=room.chirp_offset,
                     channel_gain=room.channel_gain)
        t0 = time.perf_counter()
        cut.run(d)
        times.append(time.perf_counter() - t0)
    med = float(np.median(times))
    rows.append(dict(
        case=f"{frames}-frame capture (real frame + noise + a walker), {period * 1e3:.0f} ms "
             "budget: worst frame vs median",
        ours_s=max(times), ref_s=med, unit="s/frame", ours_acc=float(np.percentile(times, 99)),
        ref_acc=float("nan"), acc="99th percentile (s)", reference="the capture's median frame",
        note=f"worst {max(times) / med:.2f}x the median; frames over 3x: "
             f"{int(np.sum(np.array(times) > 3 * med))}",
    ))
