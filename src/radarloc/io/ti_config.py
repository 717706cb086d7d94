"""TI mmWave radar configurations: SDK CLI profiles (``.cfg``) and mmWave Studio JSON files.

A DCA1000 capture has no header: how its bytes become samples is in the configuration the
radar ran with. :func:`read_ti_config` reads it from

- an mmWave SDK CLI profile (``.cfg``, the lines sent to the radar's command port:
  ``channelCfg``, ``adcCfg``, ``adcbufCfg``, ``profileCfg``, ``chirpCfg``, ``frameCfg`` or
  ``advFrameCfg`` + ``subFrameCfg``, ``bpmCfg``, ``lvdsStreamCfg``, ...; `TI mmWave SDK user
  guide`, "Configuration (.cfg) file format"),
- an mmWave Studio configuration (``*.mmwave.json``: ``rlChanCfg_t``, ``rlAdcOutCfg_t``,
  ``rlProfileCfg_t``, ``rlChirpCfg_t``, ``rlFrameCfg_t``, ``rlDevDataFmtCfg_t``,
  ``rlDevLaneEnable_t``),
- optionally with the capture's ``*.setup.json`` (the DCA1000's lane mode and the device);
  files it refers to are not opened: radarloc reads only the files it is given.

into one frozen :class:`TIConfig`. Every field that changes how bytes become samples (real or
complex ADC, bits, I/Q order, channel interleave, lanes, packet headers) is honoured by
:func:`radarloc.io.read_dca1000`, and so are the timing of the chirps (for Doppler) and the
calibration of ``compRangeBiasAndRxChanPhase``. Commands that do not touch the capture (CFAR,
GUI, tracking) are ignored and listed in :attr:`TIConfig.notes`; contradictory or missing
values are a `ValidationError` naming the file and line.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

from ..errors import ValidationError
from ..limits import COUNTS, check_range
from ..waveform import FMCW
from ._ti_chirps import DEVICE_TX, bpm_pair, channel_factors, virtual_slots
from ._ti_parse import (
    ADC_BITS,
    IGNORED_NOTE,
    MAX_CONFIG_BYTES,
    Fields,
    bits,
    device_family,
    parse_cfg,
    parse_mmwave_json,
    parse_setup_json,
    profile_values,
    read_text,
)

__all__ = [
    "TIConfig", "read_ti_config", "device_family", "IGNORED_NOTE", "MAX_CONFIG_BYTES",
    "DCA1000_DEVICES", "DEVICE_TX",
]
del ADC_BITS  # the parsers' own

#: Device family -> the DCA1000 lane layout its captures have (SWRA581): the profile's to
#: say, the capture reader's to follow.
DCA1000_DEVICES = {
    "xwr16xx": "non-interleaved",
    "xwr18xx": "non-interleaved",
    "xwr68xx": "non-interleaved",
    "xwr12xx": "interleaved",
    "xwr14xx": "interleaved",
}

@dataclass(frozen=True)
class TIConfig:
    """What a TI mmWave radar was configured to record.

    Attributes
    ----------
    waveform : FMCW
        ``carrier`` = the frequency at the first ADC sample (start frequency + slope x ADC
        start time, Hz), ``chirp_duration`` = ramp end time (s), ``bandwidth`` = slope x
        ramp end time, ``samples_per_chirp`` ADC samples at
        ``sample_rate``, ``chirps_per_frame`` = chirp loops per frame, ``complex_beat``.
    rx, tx : tuple of int
        Enabled receivers and transmitters (0-based: RX1 is 0).
    chirp_tx : tuple of int
        Transmitter of each chirp slot of one loop, in time order (time-division MIMO); a
        BPM pair's two slots hold its two transmitters (the lower first) once decoded.
    chirp_mask : tuple of int
        ``txEnableMask`` of each chirp of one loop, as transmitted.
    chirp_slot : tuple of int
        The slot each slot's timing refers to: its own for a TDM chirp, the pair's first
        for both transmitters of a BPM pair (decoded on the first chirp's time).
    bpm : tuple of int or None
        Slots of the BPM-coded chirp pair (``bpmCfg``): the first TXa+ TXb+, the second
        TXa+ TXb-; None without BPM.
    frames : int
        Frames the radar was told to record (0: until stopped).
    frame_period, idle_time, adc_start_time, ramp_end_time : float
        Seconds.
    adc_bits : {12, 14, 16}
    iq_swap : bool
        True when Q comes before I in each pair of values (``adcbufCfg`` SampleSwap = 1,
        ``iqSwapSel`` = 1).
    interleaved : bool
        Channel-interleaved capture (``ChanInterleave`` = 0; 4-lane xWR12xx/14xx devices).
    lanes : int or None
        LVDS lanes (from ``rlDevLaneEnable_t`` or the setup file), None if not stated.
    lvds_header : bool
        The SDK adds a header to each LVDS packet (``lvdsStreamCfg`` enableHeader = 1).
    device : str or None
        Device family (``'xwr18xx'``) where a file names it.
    sources : tuple of str
        The files read.
    notes : tuple of str
        Commands and keys ignored, one line each.
    range_bias : float
        Metres the ranges read long (``compRangeBiasAndRxChanPhase``; 0 without it).
    channel_gain : tuple of complex
        Each virtual channel's calibration factor, in the capture's channel order (TDM
        slot-major); empty without ``compRangeBiasAndRxChanPhase``.
    channel_factors : tuple of complex
        The factors as the profile lists them (TI's table: ``tx * 4 + rx`` of the device).
    subframe : int or None
        This sub-frame's index in an advanced frame (``dfeDataOutputMode 3``), else None.
    subframe_start : float
        Seconds from the frame's start to this sub-frame's (``frame_period`` is then the
        whole frame's: the sum of the sub-frames' periodicities).
    subframes : tuple of TIConfig
        An advanced-frame profile's sub-frames, each a whole configuration (its own
        profile, chirps and loops); empty in frame mode. The configuration itself holds
        sub-frame 0's values, and a capture is read one sub-frame at a time
        (``open_dca1000(..., subframe=k)``).
    """

    waveform: FMCW
    rx: tuple[int, ...]
    tx: tuple[int, ...]
    chirp_tx: tuple[int, ...]
    frames: int
    frame_period: float
    idle_time: float
    adc_start_time: float
    ramp_end_time: float
    adc_bits: int = 16
    iq_swap: bool = False
    interleaved: bool = False
    lanes: int | None = None
    lvds_header: bool = False
    device: str | None = None
    sources: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    range_bias: float = 0.0
    channel_gain: tuple[complex, ...] = ()
    chirp_mask: tuple[int, ...] = ()
    chirp_slot: tuple[int, ...] = ()
    bpm: tuple[int, int] | None = None
    channel_factors: tuple[complex, ...] = ()
    subframe: int | None = None
    subframe_start: float = 0.0
    subframes: tuple[TIConfig, ...] = ()

    def __post_init__(self) -> None:
        # a TDM configuration made by hand: each chirp its transmitter's, at its own time
        if not self.chirp_mask:
            object.__setattr__(self, "chirp_mask", tuple(1 << t for t in self.chirp_tx))
        if not self.chirp_slot:
            object.__setattr__(self, "chirp_slot", tuple(range(len(self.chirp_tx))))

    @property
    def chirp_period(self) -> float:
        """Time from one chirp's start to the next: idle + ramp end time, s."""
        return self.idle_time + self.ramp_end_time

    @property
    def family(self) -> str:
        """The device family a file names, else its lane layout's (xwr14xx or xwr18xx)."""
        return self.device or ("xwr14xx" if self.interleaved else "xwr18xx")

    @property
    def layout(self) -> str:
        """The DCA1000 lane layout: ``'interleaved'`` or ``'non-interleaved'``."""
        return "interleaved" if self.interleaved else "non-interleaved"

    def __repr__(self) -> str:
        w = self.waveform
        kind = "complex" if w.complex_beat else "real"
        bpm = f" (BPM slots {self.bpm[0]}, {self.bpm[1]})" if self.bpm else ""
        return (
            f"TIConfig({w.carrier / 1e9:g} GHz, slope {w.slope / 1e12:g} MHz/us, "
            f"{w.samples_per_chirp} {kind} samples at {w.sample_rate / 1e6:g} Msps, "
            f"{w.chirps_per_frame} loops x TX{[t + 1 for t in self.chirp_tx]}"
            f"{bpm}, "
            f"RX{[r + 1 for r in self.rx]}, {self.frames or 'unlimited'} frames every "
            f"{self.frame_period * 1e3:g} ms, {self.adc_bits}-bit"
            f"{', Q first' if self.iq_swap else ''}, {self.layout}"
            f"{', ' + self.device if self.device else ''}"
            f"{f', sub-frame {self.subframe} of {len(self.subframes)}' if self.subframes else ''})"
        )


def read_ti_config(*paths: str | Path) -> TIConfig:
    """Read a TI radar configuration: an SDK ``.cfg`` or an ``.mmwave.json`` [+ ``.setup.json``].

    Parameters
    ----------
    *paths : path-like
        One radar configuration (``.cfg`` or ``*.mmwave.json``) and optionally the capture's
        ``*.setup.json``. Values given in several files must agree.

    Returns
    -------
    TIConfig

    Raises
    ------
    ValidationError
        Missing, oversized or non-text file; a command with missing or non-numeric values;
        contradictory values (``adcCfg`` real but ``adcbufCfg`` complex, a chirp on a
        transmitter ``channelCfg`` does not enable, samples that do not fit in the ramp);
        a missing command (naming it); configurations radarloc cannot read (continuous
        mode, bursts within a sub-frame, simultaneous transmitters without BPM, per-chirp
        variations).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> cfg = pathlib.Path(tempfile.mkdtemp()) / "profile.cfg"
    >>> _ = cfg.write_text('''
    ... channelCfg 15 5 0
    ... adcCfg 2 1
    ... adcbufCfg -1 0 1 1 1
    ... profileCfg 0 77 7 6 60 0 0 60 1 256 5000 0 0 30
    ... chirpCfg 0 0 0 0 0 0 0 1
    ... chirpCfg 1 1 0 0 0 0 0 4
    ... frameCfg 0 1 32 100 40 1 0
    ... guiMonitor -1 1 1 0 0 0 1
    ... ''')
    >>> c = read_ti_config(cfg)
    >>> c.chirp_tx, c.rx, c.iq_swap, c.waveform.samples_per_chirp
    ((0, 2), (0, 1, 2, 3), True, 256)
    >>> round(c.waveform.range_resolution, 4), len(c.notes)
    (0.0488, 1)
    """
    if not paths:
        raise ValidationError("read_ti_config needs a .cfg or .mmwave.json file")
    f = Fields()
    radar = 0
    for path in paths:
        p = Path(path)
        name = p.name.lower()
        text = read_text(p)
        if name.endswith(".json"):
            try:
                doc = json.loads(text)
            except json.JSONDecodeError as exc:
                raise ValidationError(f"{p}:{exc.lineno}: not JSON ({exc.msg})") from None
            except RecursionError:
                raise ValidationError(f"{p}: JSON nested too deep for a configuration") from None
            if isinstance(doc, dict) and "mmWaveDevices" in doc:
                radar = _one_radar(radar, paths)
                parse_mmwave_json(doc, p, f)
            elif isinstance(doc, dict) and ("DCA1000Config" in doc or "configUsed" in doc):
                parse_setup_json(doc, p, f)
            else:
                raise ValidationError(f"{p}: neither an .mmwave.json nor a .setup.json file")
        else:
            radar = _one_radar(radar, paths)
            parse_cfg(text, p, f)
    if radar != 1:
        _one_radar(-1, paths)
    return _build(f, tuple(str(p) for p in paths))


def _one_radar(seen: int, paths) -> int:
    """Count a radar configuration among ``paths``; a second (or none: ``seen < 0``) raises."""
    if seen != 0:
        raise ValidationError(
            f"{', '.join(map(str, paths))}: give exactly one radar configuration (.cfg or "
            f".mmwave.json)"
        )
    return 1


def _build(f: Fields, sources: tuple[str, ...]) -> TIConfig:
    """The configuration of the frame, or of each sub-frame of an advanced frame."""
    src = ", ".join(sources)
    if not f.values.get("advanced", (False, ""))[0]:
        if f.subframes:
            raise ValidationError(
                f"{f.subframes[0][1]}: subFrameCfg needs dfeDataOutputMode 3 (advanced frames)"
            )
        start, _ = f.get("chirp_start", "frameCfg", src)
        end, at_f = f.get("chirp_end", "frameCfg", src)
        if end < start:
            raise ValidationError(f"{at_f}: chirpEndIdx={end} < chirpStartIdx={start}")
        frame = {"start": start, "end": end, "at": at_f, "loops": f.get("loops", "frameCfg", src),
                 "period": f.get("frame_period", "frameCfg", src)[0]}
        notes = list(f.notes)
        config, pid = _build_one(f, sources, -1, frame, notes)
        return dataclasses.replace(config, notes=tuple(notes + _unused_profiles(f, {pid})))
    count, at_c = f.get("subframe_count", "advFrameCfg (the advanced frame's sub-frames)", src)
    if not 1 <= count <= MAX_SUBFRAMES:
        raise ValidationError(f"{at_c}: numOfSubFrames={count}: expected 1 to {MAX_SUBFRAMES}")
    notes = list(f.notes)
    if "chirp_start" in f.values:
        notes.append(f"{f.values['chirp_start'][1]}: frameCfg ignored (advFrameCfg sets the frame)")
    subs: dict[int, tuple[dict, str]] = {}
    for v, where in f.subframes:
        k = int(v["subFrameNum"])
        if k in subs:
            raise ValidationError(f"{where}: sub-frame {k} configured twice")
        subs[k] = (v, where)
    missing = sorted(set(range(count)) - set(subs))
    if missing or len(subs) != count:
        raise ValidationError(
            f"{at_c}: advFrameCfg has {count} sub-frames; subFrameCfg gives "
            f"{sorted(subs) or 'none'}"
        )
    configs, used, start_time = [], set(), 0.0
    for k in range(count):
        v, where = subs[k]
        if v["numOfBurst"] != 1 or v["numOfBurstLoops"] != 1:
            raise ValidationError(
                f"{where}: subFrameCfg numOfBurst={v['numOfBurst']:g} numOfBurstLoops="
                f"{v['numOfBurstLoops']:g}: one burst a sub-frame is read (as the SDK's demos "
                "run), not bursts"
            )
        first, n_chirps = int(v["chirpStartIdx"]), int(v["numOfChirps"])
        if n_chirps < 1:
            raise ValidationError(f"{where}: subFrameCfg numOfChirps={n_chirps} must be >= 1")
        frame = {"start": first, "end": first + n_chirps - 1, "at": where,
                 "loops": (int(v["numLoops"]), where),
                 "period": v["subFramePeriodicity"] * 1e-3}
        c, pid = _build_one(f, sources, k, frame, list(notes))
        used.add(pid)
        configs.append(dataclasses.replace(c, subframe=k, subframe_start=start_time))
        start_time += frame["period"]
    configs = [dataclasses.replace(c, frame_period=start_time) for c in configs]
    every = list(dict.fromkeys(n for c in configs for n in c.notes)) + _unused_profiles(f, used)
    subframes = tuple(dataclasses.replace(c, notes=tuple(every)) for c in configs)
    return dataclasses.replace(subframes[0], subframes=subframes)


def _waveform(f: Fields, prof: dict, at_p: str, loops, complex_beat: bool, what: str,
              notes: list) -> FMCW:
    """The sampled sweep of a profile's values (SI), checked; a note where samples run late.

    ``loops``: (chirp loops a frame, where given); ``what``: the command that gave them.
    """
    n, fs = prof["samples"], prof["sample_rate"]
    adc_start, ramp = prof["adc_start"], prof["ramp_end"]
    for name, value, kind in (("digOutSampleRate", fs, "sample_rate"),
                              ("rampEndTime", ramp, "chirp_duration")):
        try:
            check_range(name, value, kind)
        except ValidationError as exc:
            raise ValidationError(f"{at_p}: {exc} (in SI units)") from None
    if not (0 <= adc_start < ramp and 1 <= n <= COUNTS["samples_per_chirp"]):
        raise ValidationError(
            f"{at_p}: adcStartTime {adc_start * 1e6:g} us and {n} samples: expected an ADC "
            f"start within the ramp and 1 to {COUNTS['samples_per_chirp']} samples"
        )
    if n / fs > ramp * (1 + 1e-9):
        raise ValidationError(
            f"{at_p}: {n} samples at {fs / 1e3:g} ksps last {n / fs * 1e6:g} us, longer than "
            f"the ramp (rampEndTime {ramp * 1e6:g} us)"
        )
    if adc_start + n / fs > ramp * (1 + 1e-9):
        # TI ships such profiles (the level-sensing demo's): the last samples are taken as
        # the synthesizer returns to the start frequency; read, and say so
        late = (adc_start + n / fs - ramp) * 1e6
        notes.append(
            f"{at_p}: {n} samples at {fs / 1e3:g} ksps from adcStartTime "
            f"{adc_start * 1e6:g} us end at {(adc_start + n / fs) * 1e6:g} us, {late:.3g} us "
            f"after rampEndTime {ramp * 1e6:g} us: the last samples are not on the ramp"
        )
    if "frame_adc_values" in f.values:
        v, w = f.values["frame_adc_values"]
        if v != n * (2 if complex_beat else 1):
            raise ValidationError(f"{w}: numAdcSamples={v} but the profile has {n} samples")
    loops, at_l = loops
    if not 1 <= loops <= COUNTS["chirps_per_frame"]:
        raise ValidationError(
            f"{at_l}: {what} numLoops={loops} is outside 1 to {COUNTS['chirps_per_frame']}"
        )
    slope = prof["slope"]
    try:
        waveform = FMCW(
            # the beat's first sample is adcStartTime into the ramp: its frequency there is
            # the carrier of the sampled sweep
            carrier=prof["start_freq"] + slope * adc_start,
            bandwidth=slope * ramp,
            chirp_duration=ramp,
            samples_per_chirp=n,
            sample_rate=fs,
            chirps_per_frame=loops,
            complex_beat=bool(complex_beat),
        )
    except ValidationError as exc:
        raise ValidationError(f"{at_p}: {exc}") from None
    return waveform


#: Sub-frames of an advanced frame (the mmWave front end's limit).
MAX_SUBFRAMES = 4


def _unused_profiles(f: Fields, used: set) -> list[str]:
    """A note for each profile no chirp of the frame uses."""
    return [f"{where}: profile {pid} not used by any chirp of the frame"
            for pid, (_, where) in f.profiles.items() if pid not in used]


def _sub_value(f: Fields, key: str, sub: int, default: object):
    """A value that may be given per sub-frame (``-1``: frame mode, every line), and where."""
    hits = [(v, w) for k, i, v, w in f.per_sub if k == key and (sub < 0 or i in (-1, sub))]
    if key in f.values:
        hits.insert(0, f.values[key])
    for v, w in hits[1:]:
        if v != hits[0][0]:
            old, at = hits[0]
            raise ValidationError(f"{w}: {key}={v!r} contradicts {key}={old!r} at {at}")
    return hits[0] if hits else (default, "")


def _build_one(f: Fields, sources: tuple[str, ...], sub: int, frame: dict, notes: list):
    """The configuration of one frame's chirps, and the profile they use.

    ``sub``: the sub-frame (-1 in frame mode); ``frame``: its chirps, loops and period;
    ``notes``: the notes so far, which this appends to.
    """
    src = ", ".join(sources)

    def get(key: str, what: str):
        return f.get(key, what, src)

    rx_mask, at = get("rx_mask", "channelCfg (enabled receivers)")
    tx_mask, at_tx = get("tx_mask", "channelCfg (enabled transmitters)")
    rx, tx = bits(rx_mask), bits(tx_mask)
    if not rx or not tx or max(rx) > 3 or max(tx) > 3:
        raise ValidationError(
            f"{at}: rxChannelEn={rx_mask} txChannelEn={tx_mask}: expected masks of RX1-RX4 "
            "and TX1-TX4 with at least one bit each"
        )
    start, end, at_f = frame["start"], frame["end"], frame["at"]
    masks, wheres, pids = [], [], set()
    for k in range(start, end + 1):
        hits = [c for c in f.chirps if c[0] <= k <= c[1]]
        if not hits:
            raise ValidationError(f"{at_f}: chirp {k} of the frame has no chirpCfg")
        if len(hits) > 1:
            raise ValidationError(f"{hits[1][4]}: chirp {k} is configured twice")
        _, _, pid, mask, where = hits[0]
        off = [b for b in bits(mask) if b not in tx]
        if off:
            raise ValidationError(
                f"{where}: the chirp transmits on TX{off[0] + 1}, which {at_tx} does not enable"
            )
        masks.append(mask)
        wheres.append(where)
        pids.add(pid)
    if not f.profiles:
        raise ValidationError(f"{src}: no profileCfg (needed to read the capture)")
    if len(pids) > 1:
        raise ValidationError(
            f"{at_f}: the frame's chirps use profiles {sorted(pids)}; one profile a frame "
            "(or a sub-frame) is read"
        )
    pid = pids.pop()
    prof, at_p = profile_values(f, pid)
    bpm, at_b = _sub_value(f, "bpm", sub, None)
    bpm = bpm_pair(bpm, at_b, start, end, masks, wheres)
    chirp_tx, chirp_slot = virtual_slots(masks, bpm)
    complex_beat, _ = _sub_value(f, "complex", sub, None)
    if complex_beat is None:
        get("complex", "adcCfg / adcbufCfg (real or complex ADC)")
    waveform = _waveform(f, prof, at_p, frame["loops"], bool(complex_beat),
                         "subFrameCfg" if sub >= 0 else "frameCfg", notes)
    adc_start, ramp = prof["adc_start"], prof["ramp_end"]
    interleaved, at_i = _sub_value(f, "interleaved", sub, False)
    interleaved = bool(interleaved)
    lanes = f.values.get("lanes", (None, ""))[0]
    device = f.values.get("device", (None, ""))[0]
    if device is not None:
        if device not in DCA1000_DEVICES:
            raise ValidationError(f"{src}: device {device} is not one the DCA1000 reader knows")
        if (DCA1000_DEVICES[device] == "interleaved") != interleaved and at_i:
            raise ValidationError(
                f"{at_i}: channel interleave {'on' if interleaved else 'off'} contradicts "
                f"the {device} lane layout"
            )
        interleaved = DCA1000_DEVICES[device] == "interleaved"
    frames, _ = get("frames", "frameCfg")
    factors, at_g = f.values.get("channel_factors", ((), ""))
    gain = channel_factors(factors, at_g, chirp_tx, rx, device, notes) if factors else ()
    config = TIConfig(
        waveform=waveform,
        rx=rx,
        tx=tx,
        chirp_tx=tuple(chirp_tx),
        chirp_mask=tuple(masks),
        chirp_slot=tuple(chirp_slot),
        bpm=bpm,
        frames=int(frames),
        frame_period=float(frame["period"]),
        idle_time=float(prof["idle_time"]),
        adc_start_time=float(adc_start),
        ramp_end_time=float(ramp),
        adc_bits=int(get("adc_bits", "adcCfg (ADC bits)")[0]),
        iq_swap=bool(_sub_value(f, "iq_swap", sub, False)[0]),
        interleaved=interleaved,
        lanes=None if lanes is None else int(lanes),
        lvds_header=bool(_sub_value(f, "lvds_header", sub, False)[0]),
        device=device,
        sources=sources,
        notes=tuple(dict.fromkeys(notes)),
        range_bias=float(f.values.get("range_bias", (0.0, ""))[0]),
        channel_gain=tuple(gain),
        channel_factors=tuple(factors),
    )
    return config, pid
