"""`radarloc run --data CAPTURE --radar-config PROFILE`: frames a second, memory, workers.

A capture of the built-in scene's 77 GHz radar (a curb and a ceiling beam over a ground
plane, 25 dB), fresh noise each frame, as an IWR1843 with 2 TX x 4 RX would record it
(16 loops of 256 complex samples, I first, every channel the same radar), written in TI's
2-lane layout. Each run is a fresh process; its peak resident memory is read from
``/proc/self/status`` (VmHWM).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

PROFILE = """\
dfeDataOutputMode 1
channelCfg 15 5 0
adcCfg 2 1
adcbufCfg -1 0 0 1 1
profileCfg 0 77 10 0 64 0 0 46.875 1 256 4000 0 0 30
chirpCfg 0 0 0 0 0 0 0 1
chirpCfg 1 1 0 0 0 0 0 4
frameCfg 0 1 16 0 40 1 0
"""

HWM = (
    "def hwm():\n"
    "    for line in open('/proc/self/status'):\n"
    "        if line.startswith('VmHWM:'):\n"
    "            return int(line.split()[1]) / 1024\n"
)


def write_capture(path: Path, frames: int, seed: int) -> None:
    """``frames`` frames of the built-in radar scene, appended frame by frame."""
    from radarloc.simulation import GroundPlane, Scatterers, Scene, Sensor, fmcw_beat
    from radarloc.waveform import FMCW

    w = FMCW(carrier=77e9, bandwidth=3e9, chirp_duration=64e-6, samples_per_chirp=256,
             sample_rate=4e6, chirps_per_frame=16)
    targets = Scatterers.point((0.0, 3.0, 0.15), rcs=1.0, label="curb") + Scatterers.point(
        (0.0, 6.0, 2.4), rcs=10.0, label="ceiling beam"
    )
    scene = Scene([Sensor((0.0, 0.0, 0.56))], targets, ground=GroundPlane(permittivity=4 - 0.3j))
    gen = np.random.default_rng(seed)
    scale = None
    with open(path, "wb") as fh:
        for _ in range(frames):
            x = fmcw_beat(scene, w, snr_db=25.0, rng=gen).samples[0, 0]  # (loops, n)
            scale = scale or 2000.0 / np.abs(x).max()
            x = np.broadcast_to(x[:, None, None, :] * scale, (16, 2, 4, 256))
            g = np.empty((16, 2, 4, 128, 4))
            g[..., :2] = x.real.reshape(16, 2, 4, 128, 2)
            g[..., 2:] = x.imag.reshape(16, 2, 4, 128, 2)
            fh.write(np.rint(g).astype("<i2").tobytes())


def _run(data: Path, cfg: Path, out: Path, *extra: str) -> tuple[float, float]:
    """Wall time and peak RSS (MiB) of one ``radarloc run`` in a fresh process."""
    argv = ["run", "--data", str(data), "--radar-config", str(cfg), "--sensor-height", "0.56",
            "--out", str(out), "-q", *extra]
    code = HWM + (
        "import time\nt = time.perf_counter()\nfrom radarloc.cli import main\n"
        f"rc = main({argv!r})\nprint(time.perf_counter() - t, hwm(), rc)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    seconds, rss, rc = r.stdout.split()[-3:]
    if rc != "0":
        raise RuntimeError(f"radarloc run exited {rc}: {r.stderr[-2000:]}")
    return float(seconds), float(rss)


def case_recording(rows: list, frames: int = 1000, captures: int = 4) -> None:
    """Rows: frames/s and memory over 1/10 and all of a capture; 2 workers vs serial."""
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cfg = tmp / "profile.cfg"
        cfg.write_text(PROFILE)
        cap = tmp / "adc_data.bin"
        t0 = time.perf_counter()
        write_capture(cap, frames, seed=1)
        made = time.perf_counter() - t0
        part = max(frames // 10, 1)
        t_part, rss_part = _run(cap, cfg, tmp / "o-part", "--frames", f"0:{part}")
        t_all, rss_all = _run(cap, cfg, tmp / "o-all")
        doc = json.loads((tmp / "o-all" / "summary.json").read_text())
        summary = doc["summary"]
        rows.append(dict(
            case=f"recording: run --data, s/frame, {frames} vs {part} frames",
            ours_s=t_all / frames, ref_s=t_part / part, unit="s",
            ours_acc=float("nan"), ref_acc=float("nan"), acc="-",
            reference=f"the first {part} frames of the same capture",
            note=f"{frames} frames ({cap.stat().st_size / 2**20:.0f} MiB) in {t_all:.1f} s, "
            f"{frames / t_all:.1f} frames/s with start-up, {doc['frames_per_second']:.1f} "
            f"frames/s once started; peak RSS {rss_all:.0f} MiB against "
            f"{rss_part:.0f} MiB for {part} frames (one frame read at a time); "
            f"objects {summary['traversable']}; capture written in {made:.1f} s",
        ))
        fleet = tmp / "fleet"
        fleet.mkdir()
        per = max(frames // 2, 1)  # enough work a capture for the workers to pay their start
        for k in range(captures):
            write_capture(fleet / f"cap{k}.bin", per, seed=10 + k)
        t1, _ = _run(fleet, cfg, tmp / "f1")
        t2, _ = _run(fleet, cfg, tmp / "f2", "--workers", "2")
        same = all(
            (tmp / "f1" / f"cap{k}" / "objects.jsonl").read_bytes()
            == (tmp / "f2" / f"cap{k}" / "objects.jsonl").read_bytes()
            for k in range(captures)
        )
        rows.append(dict(
            case=f"recording: folder of {captures} x {per} frames, 2 workers",
            ours_s=t2, ref_s=t1, unit="s", ours_acc=float("nan"), ref_acc=float("nan"),
            acc="-", reference="the same folder in one process",
            note=f"{captures * per} frames: {t1:.1f} s serial, {t2:.1f} s on 2 Dask workers "
            f"(cluster start included); results {'identical' if same else 'DIFFERENT'}",
        ))
