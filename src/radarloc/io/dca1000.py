"""Raw ADC captures of the TI mmWave DCA1000 (``adc_data*.bin``), read as the radar recorded them.

The DCA1000 streams the radar's LVDS lanes to a file of little-endian ``int16`` values with
no header of its own: the capture's layout lives in the radar's configuration
(:func:`radarloc.io.read_ti_config`) or is given by keyword. Two lane layouts exist (TI's
"mmWave Radar Device ADC Raw Data Capture", SWRA581, and mmWave Studio's reader scripts):

- ``'xwr16xx'`` / ``'xwr18xx'`` / ``'xwr68xx'`` (2 LVDS lanes, non-interleaved): each
  chirp holds every receiver's samples in turn; complex samples come in groups of four
  values ``I0 I1 Q0 Q1`` (two samples), ``Q0 Q1 I0 I1`` when the configuration swaps I and Q
  (``adcbufCfg`` SampleSwap = 1, the mmWave SDK's default), real ones one value each.
- ``'xwr12xx'`` / ``'xwr14xx'`` (4 lanes, interleaved): sample ``n`` of all four lanes
  together; complex as ``I(rx0..rx3) Q(rx0..rx3)`` (Q first when swapped), real as
  ``x(rx0..rx3)``. All four lanes are always present; receiver ``r`` is lane ``r``.

In both, chirps follow each other in time order: frame, then chirp loop, then transmitter
(time-division MIMO: one chirp per enabled transmitter in each loop).

A file of DCA1000 UDP packets (mmWave Studio's ``adc_data_Raw_k.bin``, a UDP recorder's
output: a 10-byte header of sequence number and byte count before each payload) is recognised
and read by the byte counts, so a lost packet zero-fills and flags the chirps it held
(:attr:`radarloc.data.FMCWData.lost`) instead of shifting every later sample.

:func:`open_dca1000` opens a capture for reading frame by frame by file offset (memory
stays flat however long the capture); :func:`read_dca1000` reads frames into one `FMCWData`.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from .._validation import as_int
from ..array.bpm import decode_bpm
from ..data import FMCWData
from ..errors import RadarlocWarning, ValidationError
from ..limits import check_bytes
from ..waveform import FMCW
from . import _dca1000_antennas as antennas
from . import _dca1000_checks as checks
from . import _dca1000_packets as packets_
from ._atomic import atomic_write_bytes
from .ti_config import DCA1000_DEVICES, TIConfig, read_ti_config

__all__ = [
    "DCA1000_DEVICES",
    "DCA1000Capture",
    "open_dca1000",
    "read_dca1000",
    "write_dca1000",
    "dca1000_frame_values",
]

_LANES = 4  # interleaved devices always stream four lanes
def _lanes(device: str) -> str:
    if device not in DCA1000_DEVICES:
        raise ValidationError(f"device={device!r}; expected one of {sorted(DCA1000_DEVICES)}")
    return DCA1000_DEVICES[device]


def _check_config(waveform: FMCW, n_tx: int, n_rx: int, device: str) -> str:
    if not isinstance(waveform, FMCW):
        raise ValidationError(f"waveform must be an FMCW, got {type(waveform).__name__}")
    lay = _lanes(device)
    if lay == "interleaved" and n_rx > _LANES:
        raise ValidationError(f"{device} has {_LANES} receive lanes; got {n_rx} receivers")
    per = waveform.chirps_per_frame * n_tx * n_rx * waveform.samples_per_chirp
    if lay == "non-interleaved" and waveform.complex_beat and per % 2:
        raise ValidationError(
            f"{per} complex samples a frame ({waveform.chirps_per_frame} loops x {n_tx} tx x "
            f"{n_rx} rx x {waveform.samples_per_chirp}): {device} captures pack samples in "
            "pairs (I0 I1 Q0 Q1), so a frame must hold an even number"
        )
    return lay


def dca1000_frame_values(waveform: FMCW, *, n_tx: int, n_rx: int, device: str) -> int:
    """Number of ``int16`` values one frame occupies in the capture file."""
    lay = _check_config(waveform, n_tx, n_rx, device)
    iq = 2 if waveform.complex_beat else 1
    lanes = n_rx if lay == "non-interleaved" else _LANES
    return waveform.chirps_per_frame * n_tx * lanes * waveform.samples_per_chirp * iq


def _decode(v: np.ndarray, w: FMCW, n_tx: int, n_rx: int, lay: str, swap: bool) -> np.ndarray:
    """Decode values (frames * frame_values,) to samples (frames, n_tx * n_rx, loops, N)."""
    n, loops = w.samples_per_chirp, w.chirps_per_frame
    i, q = (1, 0) if swap else (0, 1)
    if lay == "non-interleaved":
        if w.complex_beat:
            # pairs of samples run on through the stream (SWRA581's reader takes the file's
            # values four at a time), so an odd sample count pairs across chirps
            g = v.reshape(-1, 2, 2)
            x = (g[:, i, :] + 1j * g[:, q, :]).reshape(-1, loops, n_tx, n_rx, n)
        else:
            x = v.reshape(-1, loops, n_tx, n_rx, n)
    else:
        if w.complex_beat:
            g = v.reshape(-1, loops, n_tx, n, 2, _LANES)
            x = g[..., i, :n_rx] + 1j * g[..., q, :n_rx]  # (f, loops, tx, n, rx)
        else:
            x = v.reshape(-1, loops, n_tx, n, _LANES)[..., :n_rx]
        x = np.moveaxis(x, -1, -2)  # (f, loops, tx, rx, n)
    x = np.moveaxis(x, 1, 3)  # (f, tx, rx, loops, n)
    return x.reshape(x.shape[0], n_tx * n_rx, loops, n)


def _sign_extend(v: np.ndarray, bits: int) -> np.ndarray:
    if bits == 16:
        return v.astype(np.float64)
    u = v.astype(np.int32) & ((1 << bits) - 1)
    return np.where(u > (1 << (bits - 1)) - 1, u - (1 << bits), u).astype(np.float64)


class DCA1000Capture:
    """A DCA1000 capture opened for reading, frame by frame, by file offset.

    Made by :func:`open_dca1000`. ``len(capture)`` is the number of whole frames; frames are
    numbered from the start of the capture (a later piece of a split packet capture starts
    at the frame its first byte belongs to: :attr:`first_frame`).

    Attributes
    ----------
    path : Path
    config : TIConfig or None
    waveform : FMCW
    tx_positions, rx_positions : ndarray, shape (T, 3) and (R, 3)
        Metres, in the capture's TDM order and receiver order.
    device : str
    packets : bool
        True for a file of UDP packet records.
    first_frame : int
    rx_sign : ndarray or None
        The board's receiver feed signs for the capture's receivers (None: all +1); the
        frames read carry them in ``channel_gain``.
    report : tuple of str
        What the reader found: packets lost, reordered or duplicated, a dropped partial
        frame, clipping, a doubtful I/Q order.
    """

    def __init__(self, path, *, waveform, tx, rx, device, adc_bits, iq_swap, packets,
                 packet_bytes, partial, config, first_chirp=0, block=None) -> None:
        self.path = Path(path)
        self.config = config
        self.rx_sign = None  # receivers' feed signs of the board (open_dca1000 sets them)
        self.waveform = waveform
        self.tx_positions, self.rx_positions = tx, rx
        self.device = device
        self.adc_bits = adc_bits
        self.iq_swap = iq_swap
        n_tx, n_rx = tx.shape[0], rx.shape[0]
        self._lay = _check_config(waveform, n_tx, n_rx, device)
        self._per = dca1000_frame_values(waveform, n_tx=n_tx, n_rx=n_rx, device=device)
        # a sub-frame of an advanced frame: its values lie `off` values into each frame of
        # `stride` values (the sub-frames follow each other, each with its own chirps)
        self._off, self._stride = (0, self._per) if block is None else block
        self._what = (
            f"{n_tx} tx x {n_rx} rx, {waveform.chirps_per_frame} loops, "
            f"{waveform.samples_per_chirp} {'complex' if waveform.complex_beat else 'real'} "
            f"samples, {device}"
        )
        p = self.path
        if not p.is_file():
            raise ValidationError(f"{p}: no such file")
        size = p.stat().st_size
        if size == 0:
            raise ValidationError(f"{p}: empty file")
        self._mm = packets_.FileBytes(p)
        report = []
        if packets == "auto":
            packets = packets_.looks_like_packets(self._mm, packet_bytes)
        self.packets = bool(packets)
        fb = 2 * self._stride  # bytes a frame
        if self.packets:
            idx = packets_.index_packets(self._mm, p, packet_bytes)
            self._index = idx
            begin, end = idx.begin, idx.end
            if idx.lost or idx.reordered or idx.duplicates:
                report.append(
                    f"{p}: {idx.lost} UDP packets lost, {idx.reordered} out of order, "
                    f"{idx.duplicates} duplicated; the chirps they held are zero-filled and "
                    "flagged (FMCWData.lost)"
                )
        else:
            self._index = None
            begin, end = 0, size
            if size % 2:
                raise ValidationError(f"{p}: {size} bytes is not a whole number of int16 values")
        # a recording that starts inside a loop: frames start first_chirp chirps in
        lanes = n_rx if self._lay == "non-interleaved" else _LANES
        self._shift = first_chirp * lanes * waveform.samples_per_chirp * (
            2 if waveform.complex_beat else 1) * 2
        if self._shift >= end - begin:
            raise ValidationError(f"first_chirp={first_chirp}: {p} holds fewer chirps")
        self.first_frame = (begin - self._shift) // fb if begin > self._shift else 0
        head_partial = begin > self._shift and (begin - self._shift) % fb != 0
        if head_partial:
            self.first_frame += 1
        full, rest = divmod(end - self._shift - self.first_frame * fb, fb)
        if rest and partial == "error":
            raise ValidationError(
                f"{p}: {(end - begin) // 2} int16 values are {full} whole frames and "
                f"{rest // 2} values over; a frame of this configuration ({self._what}) is "
                f"{self._stride} values. A truncated capture or a different chirp configuration? "
                "(partial='drop', radarloc run --drop-partial, keeps the whole frames)"
            )
        if rest:
            report.append(f"{p}: a trailing partial frame ({rest // 2} values) dropped")
        if head_partial:
            report.append(f"{p}: the capture piece starts inside a frame; that frame skipped")
        if full <= 0:
            raise ValidationError(
                f"{p}: shorter than one frame ({(end - begin) // 2} of {self._stride} values; "
                f"{self._what})"
            )
        self._n = int(full)
        self.report: tuple[str, ...] = tuple(report)
        self._checked = False
        self._zeros_said = False

    def __len__(self) -> int:
        return self._n

    def __repr__(self) -> str:
        kind = "packets" if self.packets else "raw"
        return f"DCA1000Capture({str(self.path)!r}, {self._n} frames, {self._what}, {kind})"

    @property
    def frame_bytes(self) -> int:
        """Bytes one frame occupies in the stream (every sub-frame's)."""
        return 2 * self._stride

    def _raw(self, k: int, count: int) -> tuple[np.ndarray, np.ndarray | None]:
        """Values of frames ``first_frame + k ..`` and a lost-value mask (None if none)."""
        fb = self.frame_bytes
        a = self._shift + (self.first_frame + k) * fb
        if self._index is None:
            v = self._mm[a : a + count * fb].view("<i2")  # read by offset, not mapped
            return self._block(v), None
        b, holes = self._index.read(self._mm, a, a + count * fb)
        if not holes:
            return self._block(b.view("<i2")), None
        mask = np.zeros(count * self._stride, bool)
        for h0, h1 in holes:
            mask[(h0 - a) // 2 : (h1 - a + 1) // 2] = True
        return self._block(b.view("<i2")), self._block(mask)

    def _block(self, v: np.ndarray) -> np.ndarray:
        """The sub-frame's values of whole frames' values (all of them in frame mode)."""
        if self._per == self._stride:
            return v
        return v.reshape(-1, self._stride)[:, self._off : self._off + self._per].reshape(-1)

    def read(self, start: int = 0, stop: int | None = None) -> FMCWData:
        """Frames ``start .. stop - 1`` (0 is :attr:`first_frame`) as one `FMCWData`.

        Raises
        ------
        ValidationError
            A range outside the capture, or one larger than the memory limit.
        """
        start = as_int("first_frame", start, 0)
        if start >= self._n:
            raise ValidationError(f"first_frame={start}, but {self.path} holds {self._n} frames")
        stop = self._n if stop is None else min(as_int("stop", stop, start + 1), self._n)
        count = stop - start
        per_frame = self._per * (16 if self.waveform.complex_beat else 8) * 2
        check_bytes(
            f"{self.path}: {count} frames of {self._what}", count * per_frame,
            "read fewer frames at a time (first_frame/max_frames, or frames())",
        )
        v, mask = self._raw(start, count)
        ext = _sign_extend(v, self.adc_bits)
        x = _decode(
            ext, self.waveform, self.tx_positions.shape[0], self.rx_positions.shape[0],
            self._lay, self.iq_swap,
        )
        n_tx, n_rx = self.tx_positions.shape[0], self.rx_positions.shape[0]
        zeros = checks.zero_runs(v)
        if zeros is not None:  # a recorder's cut packets: zeros where samples were
            mask = zeros if mask is None else mask | zeros
            if not self._zeros_said:
                self._zeros_said = True
                self.report += (checks.zeros_note(self.path, start, zeros.reshape(count, -1)),)
        lost = None
        if mask is not None:
            m = _decode(mask.astype(np.float64), self.waveform, n_tx, n_rx, self._lay, False)
            lost = np.abs(m).max(axis=-1) > 0
        if not self._checked:
            self._checked = True
            notes = checks.first_frame_notes(self, ext, x, lost)
            for note in notes:
                warnings.warn(note, RadarlocWarning, stacklevel=2)
            self.report += tuple(notes)
        cfg = self.config
        if cfg is not None and cfg.bpm is not None:  # two transmitters a chirp, coded
            x, lost = decode_bpm(x, pair=cfg.bpm, receivers=n_rx, slots=n_tx, lost=lost)
        pairs = np.array([(t, n_tx + r) for t in range(n_tx) for r in range(n_rx)], np.int64)
        pos = np.vstack([self.tx_positions, self.rx_positions])
        interval = offset = gain = None
        bias = 0.0
        if cfg is not None:  # TDM: slot t of a loop starts t chirp periods in (BPM: its pair's)
            period = cfg.chirp_period
            interval = n_tx * period
            offset = np.asarray(cfg.chirp_slot, np.int64)[pairs[:, 0]] * period
            gain = np.asarray(self.config.channel_gain) if self.config.channel_gain else None
            bias = self.config.range_bias
        if self.rx_sign is not None:  # the board's turned feeds, as part of the calibration
            flip = np.tile(self.rx_sign, n_tx)
            gain = flip if gain is None else gain * flip
        return FMCWData(
            x, self.waveform, pairs, pos, lost=lost, chirp_interval=interval,
            chirp_offset=offset, channel_gain=gain, range_bias=bias,
        )

    def frames(self, start: int = 0, stop: int | None = None) -> Iterator[FMCWData]:
        """Frames ``start .. stop - 1``, one `FMCWData` each, read as they are asked for."""
        stop = self._n if stop is None else min(stop, self._n)
        for k in range(start, stop):
            yield self.read(k, k + 1)

def open_dca1000(
    path: str | os.PathLike,
    *,
    config: TIConfig | str | os.PathLike | None = None,
    waveform: FMCW | None = None,
    tx_positions: object = None,
    rx_positions: object = None,
    board: object = None,
    origin: object = (0.0, 0.0, 0.0),
    device: str | None = None,
    adc_bits: int | None = None,
    iq_swap: bool | None = None,
    packets: bool | str = "auto",
    packet_bytes: int = packets_.DEFAULT_PAYLOAD,
    partial: str = "error",
    first_chirp: int = 0,
    subframe: int | None = None,
) -> DCA1000Capture:
    """Open a DCA1000 capture for reading frame by frame (see :func:`read_dca1000`)."""
    if config is not None and not isinstance(config, TIConfig):
        config = read_ti_config(config)
    block = None
    if config is not None and (config.subframes or subframe is not None):
        config, block = _subframe(config, subframe, device)
        if first_chirp:
            raise ValidationError("first_chirp= is not read with sub-frames (their chirps differ)")
    elif subframe is not None:
        raise ValidationError("subframe= needs the configuration of an advanced frame")
    if config is not None:
        if waveform is not None:
            raise ValidationError("give config or waveform, not both")
        waveform = config.waveform
        n_tx, n_rx = len(config.chirp_tx), len(config.rx)
        if config.lvds_header:
            raise ValidationError(
                f"{config.sources[0]}: lvdsStreamCfg enables the HSI header in the LVDS "
                "stream; radarloc reads captures without it (enableHeader 0)"
            )
        dev = config.family
        if device is not None and DCA1000_DEVICES.get(device) != DCA1000_DEVICES[dev]:
            raise ValidationError(
                f"device={device!r} has the {_lanes(device)} lane layout, but the "
                f"configuration's is {DCA1000_DEVICES[dev]}"
            )
        device = device or dev
        for name, given, cfg in (("adc_bits", adc_bits, config.adc_bits),
                                 ("iq_swap", iq_swap, config.iq_swap)):
            if given is not None and given != cfg:
                raise ValidationError(f"{name}={given!r} contradicts the configuration's {cfg!r}")
        adc_bits, iq_swap = config.adc_bits, config.iq_swap
    else:
        if waveform is None:
            raise ValidationError("give config (a TIConfig or its file) or waveform")
        if tx_positions is None or rx_positions is None:
            raise ValidationError("without a config, give tx_positions and rx_positions")
        n_tx = n_rx = 0
        device = device or "xwr18xx"
        adc_bits = 16 if adc_bits is None else adc_bits
        iq_swap = False if iq_swap is None else iq_swap
    if not isinstance(waveform, FMCW):
        raise ValidationError(f"waveform must be an FMCW, got {type(waveform).__name__}")
    _lanes(device)
    if adc_bits not in (12, 14, 16) or isinstance(adc_bits, bool):
        raise ValidationError(f"adc_bits={adc_bits!r}; expected 12, 14 or 16")
    if not isinstance(iq_swap, bool):
        raise ValidationError(f"iq_swap={iq_swap!r} must be True or False")
    if partial not in ("error", "drop"):
        raise ValidationError(f"partial={partial!r}; expected 'error' or 'drop'")
    if packets not in ("auto", True, False):
        raise ValidationError(f"packets={packets!r}; expected 'auto', True or False")
    packet_bytes = as_int("packet_bytes", packet_bytes, 2)
    first_chirp = as_int("first_chirp", first_chirp, 0)
    antennas.check_board(board, config, device)
    tx, rx = antennas.positions(config, board, tx_positions, rx_positions, n_tx, n_rx,
                        waveform.wavelength, origin)
    if tx.shape[0] == 0 or rx.shape[0] == 0:
        raise ValidationError("tx_positions and rx_positions need at least one antenna each")
    cap = DCA1000Capture(
        path, waveform=waveform, tx=tx, rx=rx, device=device, adc_bits=adc_bits,
        iq_swap=iq_swap, packets=packets, packet_bytes=packet_bytes, partial=partial,
        config=config, first_chirp=first_chirp, block=block,
    )
    cap.rx_sign = antennas.rx_sign(board, config, rx.shape[0])
    return cap


def _subframe(config: TIConfig, k, device) -> tuple[TIConfig, tuple[int, int]]:
    """Sub-frame ``k``'s configuration and its place ``(offset, frame)`` in each frame's values."""
    subs = config.subframes
    if not subs:
        raise ValidationError("subframe= needs the configuration of an advanced frame")
    if k is None:
        raise ValidationError(
            f"{config.sources[0]}: an advanced frame of {len(subs)} sub-frames, each with its "
            f"own chirps: read one at a time (subframe=0..{len(subs) - 1}; radarloc run "
            "processes each)"
        )
    k = as_int("subframe", k, 0)
    if k >= len(subs):
        raise ValidationError(f"subframe={k}, but the advanced frame has {len(subs)} sub-frames")
    sizes = []
    for c in subs:
        fam = device or c.family
        sizes.append(dca1000_frame_values(c.waveform, n_tx=len(c.chirp_tx), n_rx=len(c.rx),
                                          device=fam))
    return subs[k], (sum(sizes[:k]), sum(sizes))


def read_dca1000(
    path: str | os.PathLike,
    *,
    first_frame: int = 0,
    max_frames: int | None = None,
    **options: object,
) -> FMCWData:
    """Read a DCA1000 raw capture into `FMCWData`.

    Parameters
    ----------
    path : path-like
        The ``.bin`` file: a headerless capture (``adc_data.bin``, the DCA1000 CLI's raw
        files) or a file of UDP packet records (mmWave Studio's ``adc_data_Raw_0.bin``).
    config : TIConfig or path-like, optional
        The radar's configuration (:func:`radarloc.io.read_ti_config`, or the ``.cfg`` /
        ``.mmwave.json`` file): waveform, TDM order, receivers, bits, I/Q order and lane
        layout all come from it.
    waveform : FMCW, optional
        Without a config: ``samples_per_chirp``, ``chirps_per_frame`` chirp loops per frame,
        ``complex_beat``.
    tx_positions, rx_positions : array_like, shape (T, 3) and (R, 3), optional
        Positions of the transmitters (in TDM chirp order) and receivers, metres. Needed
        without a config; with one they replace the board's.
    board : str or Board, optional
        An evaluation board of :data:`radarloc.array.BOARDS` (or a layout file's, from
        :func:`radarloc.io.load_layout`): antenna positions from its table (at the
        waveform's wavelength) around ``origin``. With neither positions nor a
        board, every antenna sits at ``origin`` (enough for range and multipath height).
    origin : array_like, shape (3,)
        Where the board's TX1 is, metres (e.g. ``(0, 0, mounting height)``).
    device : str, optional
        Lane layout, one of :data:`DCA1000_DEVICES` (default from the config, else
        ``'xwr18xx'``).
    adc_bits : {16, 14, 12}, optional
        ADC resolution (default from the config, else 16); 12- and 14-bit values are
        sign-extended as mmWave Studio does.
    iq_swap : bool, optional
        Q before I in each pair (default from the config, else False).
    packets : {'auto', True, False}
        Whether the file holds UDP packet records; ``'auto'`` recognises their headers.
    packet_bytes : int
        Payload bytes of each packet (the DCA1000's default 1456).
    partial : {'error', 'drop'}
        What to do with a trailing incomplete frame (a capture stopped mid-frame): raise
        (default) or drop it (reported in the capture's ``report``).
    subframe : int, optional
        With an advanced-frame configuration (``dfeDataOutputMode 3``): the sub-frame to
        read (each has its own profile, chirps and loops; the frames read are its part of
        every frame). Required there.
    first_chirp : int
        Chirps (each with all its receivers) to skip at the start of the recording, for one
        whose first frame does not start at chirp 0 of a loop (the reader warns where the
        channels look rotated among the transmitters); a whole frame's worth skips frames.
    first_frame, max_frames : int
        Read only frames ``first_frame .. first_frame + max_frames - 1`` (only those are read).

    Returns
    -------
    FMCWData
        ``samples`` (frames, T * R, loops, N) in ADC counts; channel ``t * R + r`` is the
        ``t``-th chirp of a loop and receiver ``r``; ``positions`` stacks the transmitters then
        the receivers, so ``pairs`` are ``(t, T + r)``; ``lost`` flags chirps of lost packets.

    Raises
    ------
    ValidationError
        Missing, empty or odd-sized file; a size that is not a whole number of frames of
        this configuration (with ``partial='error'``); packet headers that do not fit;
        bad or contradictory configuration values; a read over the memory limit.

    Warns
    -----
    RadarlocWarning
        A clipped capture, or a spectrum that looks mirrored (I/Q in the wrong order).
    """
    cap = open_dca1000(path, **options)  # type: ignore[arg-type]
    first = as_int("first_frame", first_frame, 0)
    stop = None if max_frames is None else first + as_int("max_frames", max_frames, 1)
    return cap.read(first, stop)


def write_dca1000(
    path: str | os.PathLike, data: FMCWData, *, n_tx: int, device: str = "xwr18xx"
) -> Path:
    """Write `FMCWData` as a headerless DCA1000 capture (the inverse of :func:`read_dca1000`).

    ``data``'s channels must be ordered ``t * R + r`` as :func:`read_dca1000` returns them;
    samples are rounded to ``int16`` ADC counts (values outside it are an error); I comes
    before Q. Useful for simulated captures; written atomically.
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
        if w.complex_beat:  # pairs of samples through the frame's stream (odd n pairs across)
            g = np.empty((frames, x[0].size // 2, 4))
            g[..., :2] = x.real.reshape(frames, -1, 2)
            g[..., 2:] = x.imag.reshape(frames, -1, 2)
        else:
            g = x
    else:
        xi = np.moveaxis(x, -2, -1)  # (f, loops, tx, n, rx)
        lanes = np.zeros((*xi.shape[:-1], _LANES), xi.dtype)
        lanes[..., :n_rx] = xi
        g = np.stack([lanes.real, lanes.imag], axis=-2) if w.complex_beat else lanes.real
    return atomic_write_bytes(path, np.rint(g).astype("<i2").tobytes())
