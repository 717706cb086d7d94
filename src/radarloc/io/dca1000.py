"""Raw ADC captures of the TI mmWave DCA1000 (``adc_data*.bin``), given the chirp set-up.

The DCA1000 streams the radar's LVDS lanes to a binary file of little-endian ``int16``
values, with no header: the capture's configuration (samples per chirp, chirp loops, the
enabled transmitters and receivers, real or complex ADC) lives in the mmWave Studio or SDK
configuration, so the reader is told it. Two lane layouts exist (TI's "mmWave Radar Device
ADC Raw Data Capture" note and mmWave Studio's reader scripts):

- ``'xwr16xx'`` / ``'xwr18xx'`` / ``'xwr68xx'`` (2 LVDS lanes, non-interleaved): each
  chirp holds every receiver's samples in turn; complex samples come in groups of four
  values ``I0 I1 Q0 Q1`` (two samples), real ones one value each.
- ``'xwr12xx'`` / ``'xwr14xx'`` (4 lanes, interleaved): sample ``n`` of all four lanes
  together; complex as ``I(rx0..rx3) Q(rx0..rx3)``, real as ``x(rx0..rx3)``. All four lanes
  are always present; receiver ``r`` is lane ``r``.

In both, chirps follow each other in time order: frame, then chirp loop, then transmitter
(time-division MIMO: one chirp per enabled transmitter in each loop).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .._validation import as_int, as_positions
from ..data import FMCWData
from ..errors import ValidationError
from ..waveform import FMCW
from .results import atomic_write_bytes

__all__ = ["DCA1000_DEVICES", "read_dca1000", "write_dca1000", "dca1000_frame_values"]

#: Device family -> lane layout.
DCA1000_DEVICES = {
    "xwr16xx": "non-interleaved",
    "xwr18xx": "non-interleaved",
    "xwr68xx": "non-interleaved",
    "xwr12xx": "interleaved",
    "xwr14xx": "interleaved",
}
_LANES = 4  # interleaved devices always stream four lanes


def _layout(device: str) -> str:
    if device not in DCA1000_DEVICES:
        raise ValidationError(f"device={device!r}; expected one of {sorted(DCA1000_DEVICES)}")
    return DCA1000_DEVICES[device]


def _check_config(waveform: FMCW, n_tx: int, n_rx: int, device: str) -> str:
    if not isinstance(waveform, FMCW):
        raise ValidationError(f"waveform must be an FMCW, got {type(waveform).__name__}")
    lay = _layout(device)
    if lay == "interleaved" and n_rx > _LANES:
        raise ValidationError(f"{device} has {_LANES} receive lanes; got {n_rx} receivers")
    if lay == "non-interleaved" and waveform.complex_beat and waveform.samples_per_chirp % 2:
        raise ValidationError(
            f"samples_per_chirp={waveform.samples_per_chirp}: complex {device} captures pack "
            "samples in pairs (I0 I1 Q0 Q1), so it must be even"
        )
    return lay


def dca1000_frame_values(waveform: FMCW, *, n_tx: int, n_rx: int, device: str) -> int:
    """Number of ``int16`` values one frame occupies in the capture file."""
    lay = _check_config(waveform, n_tx, n_rx, device)
    iq = 2 if waveform.complex_beat else 1
    lanes = n_rx if lay == "non-interleaved" else _LANES
    return waveform.chirps_per_frame * n_tx * lanes * waveform.samples_per_chirp * iq


def _decode(v: np.ndarray, w: FMCW, n_tx: int, n_rx: int, lay: str) -> np.ndarray:
    """Decode int values (frames * frame_values,) to samples (frames, n_tx * n_rx, loops, N)."""
    n, loops = w.samples_per_chirp, w.chirps_per_frame
    if lay == "non-interleaved":
        if w.complex_beat:
            g = v.reshape(-1, loops, n_tx, n_rx, n // 2, 4)
            x = (g[..., :2] + 1j * g[..., 2:]).reshape(-1, loops, n_tx, n_rx, n)
        else:
            x = v.reshape(-1, loops, n_tx, n_rx, n)
    else:
        if w.complex_beat:
            g = v.reshape(-1, loops, n_tx, n, 2, _LANES)
            x = g[..., 0, :n_rx] + 1j * g[..., 1, :n_rx]  # (f, loops, tx, n, rx)
        else:
            x = v.reshape(-1, loops, n_tx, n, _LANES)[..., :n_rx]
        x = np.moveaxis(x, -1, -2)  # (f, loops, tx, rx, n)
    x = np.moveaxis(x, 1, 3)  # (f, tx, rx, loops, n)
    return x.reshape(x.shape[0], n_tx * n_rx, loops, n)


def read_dca1000(
    path: str | os.PathLike,
    *,
    waveform: FMCW,
    tx_positions: object,
    rx_positions: object,
    device: str = "xwr18xx",
    adc_bits: int = 16,
    partial: str = "error",
    first_frame: int = 0,
    max_frames: int | None = None,
) -> FMCWData:
    """Read a DCA1000 raw capture into `FMCWData`.

    Parameters
    ----------
    path : path-like
        The ``.bin`` file (one of mmWave Studio's ``adc_data_Raw_k.bin`` pieces, or their
        concatenation).
    waveform : FMCW
        The chirp set-up: ``samples_per_chirp`` ADC samples, ``chirps_per_frame`` chirp
        loops per frame, ``complex_beat`` True for complex (I/Q) ADC output.
    tx_positions, rx_positions : array_like, shape (T, 3) and (R, 3)
        Positions of the enabled transmit and receive antennas, metres, in the order the
        capture holds them (TDM order; receive lanes 0..R-1).
    device : str
        Lane layout, one of :data:`DCA1000_DEVICES`.
    adc_bits : {16, 14, 12}
        ADC resolution; 12- and 14-bit values are sign-extended as mmWave Studio does.
    partial : {'error', 'drop'}
        What to do with a trailing incomplete frame (a capture stopped mid-frame): raise
        (default) or drop it.
    first_frame, max_frames : int
        Read only frames ``first_frame .. first_frame + max_frames - 1`` (memory-mapped).

    Returns
    -------
    FMCWData
        ``samples`` (frames, T * R, loops, N) in ADC counts; channel ``t * R + r`` is
        transmitter ``t`` and receiver ``r``; ``positions`` stacks the transmitters then the
        receivers, so ``pairs`` are ``(t, T + r)``.

    Raises
    ------
    ValidationError
        Missing, empty or odd-sized file; a size that is not a whole number of frames of
        this configuration (with ``partial='error'``); bad configuration values.
    """
    tx = as_positions("tx_positions", tx_positions, dims=(3,)).reshape(-1, 3)
    rx = as_positions("rx_positions", rx_positions, dims=(3,)).reshape(-1, 3)
    n_tx, n_rx = tx.shape[0], rx.shape[0]
    if n_tx == 0 or n_rx == 0:
        raise ValidationError("tx_positions and rx_positions need at least one antenna each")
    lay = _check_config(waveform, n_tx, n_rx, device)
    if adc_bits not in (12, 14, 16) or isinstance(adc_bits, bool):
        raise ValidationError(f"adc_bits={adc_bits!r}; expected 12, 14 or 16")
    if partial not in ("error", "drop"):
        raise ValidationError(f"partial={partial!r}; expected 'error' or 'drop'")
    first = as_int("first_frame", first_frame, 0)
    p = Path(path)
    if not p.is_file():
        raise ValidationError(f"{p}: no such file")
    size = p.stat().st_size
    per = dca1000_frame_values(waveform, n_tx=n_tx, n_rx=n_rx, device=device)
    what = (
        f"{n_tx} tx x {n_rx} rx, {waveform.chirps_per_frame} loops, "
        f"{waveform.samples_per_chirp} {'complex' if waveform.complex_beat else 'real'} "
        f"samples, {device}"
    )
    if size == 0:
        raise ValidationError(f"{p}: empty file")
    if size % 2:
        raise ValidationError(f"{p}: {size} bytes is not a whole number of int16 values")
    count = size // 2
    full, rest = divmod(count, per)
    if rest and partial == "error":
        raise ValidationError(
            f"{p}: {count} int16 values are {full} whole frames and {rest} values over; a "
            f"frame of this configuration ({what}) is {per} values. A truncated capture or "
            "a different chirp configuration? (partial='drop', radarloc run --drop-partial, "
            "keeps the whole frames)"
        )
    if full == 0:
        raise ValidationError(f"{p}: shorter than one frame ({count} of {per} values; {what})")
    if first >= full:
        raise ValidationError(f"first_frame={first}, but {p} holds {full} frames")
    n_frames = full - first
    if max_frames is not None:
        n_frames = min(n_frames, as_int("max_frames", max_frames, 1))
    raw = np.memmap(p, dtype="<i2", mode="r", offset=2 * first * per, shape=(n_frames * per,))
    v = np.asarray(raw, dtype=np.int32 if adc_bits < 16 else np.int16)
    if adc_bits < 16:
        v = v & ((1 << adc_bits) - 1)
        v = np.where(v > (1 << (adc_bits - 1)) - 1, v - (1 << adc_bits), v)
    x = _decode(v.astype(np.float64), waveform, n_tx, n_rx, lay)
    del raw
    pairs = np.array([(t, n_tx + r) for t in range(n_tx) for r in range(n_rx)], np.int64)
    return FMCWData(x, waveform, pairs, np.vstack([tx, rx]))


def write_dca1000(
    path: str | os.PathLike, data: FMCWData, *, n_tx: int, device: str = "xwr18xx"
) -> Path:
    """Write `FMCWData` as a DCA1000 capture (the inverse of :func:`read_dca1000`).

    ``data``'s channels must be ordered ``t * R + r`` as :func:`read_dca1000` returns them;
    samples are rounded to ``int16`` ADC counts (values outside it are an error). Useful
    for simulated captures and tests; written atomically.
    """
    if not isinstance(data, FMCWData):
        raise ValidationError(f"data must be FMCWData, got {type(data).__name__}")
    w = data.waveform
    n_tx = as_int("n_tx", n_tx, 1)
    frames, p, loops, n = data.samples.shape
    if p % n_tx:
        raise ValidationError(f"{p} channels are not n_tx={n_tx} transmitters x receivers")
    n_rx = p // n_tx
    lay = _check_config(w, n_tx, n_rx, device)
    x = data.samples.reshape(frames, n_tx, n_rx, loops, n)
    x = np.moveaxis(x, 3, 1)  # (f, loops, tx, rx, n)
    parts = [x.real, x.imag] if w.complex_beat else [x]
    if any(np.abs(q).max(initial=0) > 32767.5 for q in parts):
        raise ValidationError("samples exceed the int16 range of ADC counts; scale them first")
    if lay == "non-interleaved":
        if w.complex_beat:
            g = np.empty((*x.shape[:-1], n // 2, 4))
            g[..., :2] = x.real.reshape(*x.shape[:-1], n // 2, 2)
            g[..., 2:] = x.imag.reshape(*x.shape[:-1], n // 2, 2)
        else:
            g = x
    else:
        xi = np.moveaxis(x, -2, -1)  # (f, loops, tx, n, rx)
        lanes = np.zeros((*xi.shape[:-1], _LANES), xi.dtype)
        lanes[..., :n_rx] = xi
        g = np.stack([lanes.real, lanes.imag], axis=-2) if w.complex_beat else lanes.real
    return atomic_write_bytes(path, np.rint(g).astype("<i2").tobytes())
