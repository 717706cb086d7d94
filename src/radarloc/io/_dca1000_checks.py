"""What a DCA1000 capture's own samples say about how it was recorded.

Checks of :class:`radarloc.io.dca1000.DCA1000Capture`, each a line of its report: a
clipped ADC, a mirrored spectrum (I and Q in the wrong order), a recording that starts
inside a chirp loop (the TDM slots rotated), and runs of exact zeros where a recorder cut or
zero-filled packets (whose chirps the reader flags lost).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..array.slots import slot_rotation

#: Fraction of values at the ADC's limits above which a capture is called clipped.
CLIPPED_FRACTION = 1e-3
#: Energy ratio far half / near half of the range axis above which I/Q order is doubted.
MIRROR_RATIO = 4.0
#: Exact zeros in a row (int16 values) taken for samples the recorder never got. An ADC's
#: noise makes a run of even a few exact zeros improbable (1e-13 for 16 values at a noise of
#: 2 counts); a UDP recorder that assumes another packet size, or zero-fills what it lost,
#: leaves hundreds.
MIN_ZERO_RUN = 16
#: A rotation of the TDM slots is reported where it fits the strongest still echo's
#: channels to a plane wave at least this well (1: perfectly) ...
ROTATED_FIT = 0.8
#: ... and by this much better than the slots as the profile orders them.
ROTATED_GAIN = 0.3


def zero_runs(v: np.ndarray) -> np.ndarray | None:
    """Values in runs of at least :data:`MIN_ZERO_RUN` exact zeros (a mask), or None."""
    z = v == 0
    if np.count_nonzero(z) < MIN_ZERO_RUN:
        return None
    edge = np.diff(np.concatenate(([0], z.view(np.int8), [0])))
    starts, ends = np.flatnonzero(edge == 1), np.flatnonzero(edge == -1)
    long = ends - starts >= MIN_ZERO_RUN
    if not long.any():
        return None
    marks = np.zeros(z.size + 1, np.int64)
    np.add.at(marks, starts[long], 1)
    np.add.at(marks, ends[long], -1)
    return np.cumsum(marks[:-1]) > 0


def zeros_note(path: Path, start: int, zeros: np.ndarray) -> str:
    """The report's line on the first frame of ``zeros`` (frames, values) with a run."""
    k = int(np.flatnonzero(zeros.any(axis=1))[0])
    return (
        f"{path}: frame {start + k} holds {np.count_nonzero(zeros[k])} values in runs of "
        f"{MIN_ZERO_RUN} or more exact zeros (packets a recorder cut or zero-filled); the "
        "chirps they fall in are flagged lost (FMCWData.lost), here and in every frame where "
        "they occur"
    )


def first_frame_notes(cap, ext: np.ndarray, x: np.ndarray, lost) -> list[str]:
    """What the first frame read says: clipping, mirrored I/Q, rotated TDM slots.

    ``cap``: the capture; ``ext``: the frame's sign-extended ADC values; ``x`` its samples
    (frames, P, loops, N) as recorded (before any BPM decoding); ``lost`` their lost chirps.
    """
    notes = []
    top = (1 << (cap.adc_bits - 1)) - 1
    clipped = np.count_nonzero((ext >= top) | (ext <= -top - 1)) / max(ext.size, 1)
    if clipped > CLIPPED_FRACTION:
        notes.append(
            f"{cap.path}: {clipped:.1%} of the values are at the {cap.adc_bits}-bit ADC's "
            "limits: the receiver saturates (lower the RX gain), or adc_bits is wrong for "
            "this capture"
        )
    if cap.waveform.complex_beat and cap.waveform.samples_per_chirp >= 16:
        xs = x[0] if lost is None else np.where(lost[0][..., None], 0, x[0])
        spec = (np.abs(np.fft.fft(xs - xs.mean(axis=-1, keepdims=True))) ** 2).sum((0, 1))
        n = spec.size
        near, far = spec[1 : n // 2].sum(), spec[n // 2 + 1 :].sum()
        if far > MIRROR_RATIO * max(near, 1e-300):
            notes.append(
                f"{cap.path}: {far / max(near, 1e-300):.1f}x more energy in the far half of "
                "the range axis than in the near half: a mirrored spectrum, as when I and Q "
                f"are read in the wrong order (now {'Q' if cap.iq_swap else 'I'} first; "
                "adcbufCfg SampleSwap / iq_swap)"
            )
    return notes + _rotated(cap, x, lost)


def _rotated(cap, x: np.ndarray, lost) -> list[str]:
    """A note where the channels fit the array only with the TDM slots rotated."""
    cfg = cap.config
    if cfg is None or cfg.bpm is not None or lost is not None:
        return []
    gain = np.asarray(cfg.channel_gain) if cfg.channel_gain else None
    if cap.rx_sign is not None:
        flip = np.tile(cap.rx_sign, cap.tx_positions.shape[0])
        gain = flip if gain is None else gain * flip
    rot = slot_rotation(x[0], cap.tx_positions, cap.rx_positions, cap.waveform.wavelength,
                        gain=gain)
    if rot is None or rot.best == 0:
        return []
    c0, cb = rot.coherence[0], rot.coherence[rot.best]
    if not (cb >= ROTATED_FIT and cb - c0 >= ROTATED_GAIN):
        return []
    return [
        f"{cap.path}: the strongest still echo (range cell {rot.range_bin}) fits a plane wave "
        f"over the array with the TX slots rotated by {rot.best} (fit {cb:.2f}, as the "
        f"profile orders them {c0:.2f}): a recording that starts {rot.best} chirps into a "
        f"loop? first_chirp={rot.first_chirp} (--first-chirp {rot.first_chirp}) realigns it"
    ]
