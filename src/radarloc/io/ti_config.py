"""TI mmWave radar configurations: SDK CLI profiles (``.cfg``) and mmWave Studio JSON files.

A DCA1000 capture has no header: how its bytes become samples is in the configuration the
radar ran with. :func:`read_ti_config` reads it from

- an mmWave SDK CLI profile (``.cfg``, the lines sent to the radar's command port:
  ``channelCfg``, ``adcCfg``, ``adcbufCfg``, ``profileCfg``, ``chirpCfg``, ``frameCfg``,
  ``lvdsStreamCfg``, ...; `TI mmWave SDK user guide`, "Configuration (.cfg) file format"),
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

import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ValidationError
from ..limits import COUNTS, check_range
from ..waveform import FMCW

__all__ = ["TIConfig", "read_ti_config", "device_family"]

#: Largest configuration file read (a profile is a few kB; anything bigger is not one).
MAX_CONFIG_BYTES = 4 * 2**20

#: ``adcCfg`` numADCBits code -> bits.
_ADC_BITS = {0: 12, 1: 14, 2: 16}

#: Arguments of the CLI commands that shape the capture (mmWave SDK user guide).
_CFG_ARGS = {
    "dfeDataOutputMode": ("modeType",),
    "channelCfg": ("rxChannelEn", "txChannelEn", "cascading"),
    "adcCfg": ("numADCBits", "adcOutputFmt"),
    "adcbufCfg": ("subFrameIdx", "adcOutputFmt", "SampleSwap", "ChanInterleave",
                  "ChirpThreshold"),
    "profileCfg": ("profileId", "startFreq", "idleTime", "adcStartTime", "rampEndTime",
                   "txOutPower", "txPhaseShifter", "freqSlopeConst", "txStartTime",
                   "numAdcSamples", "digOutSampleRate", "hpfCornerFreq1", "hpfCornerFreq2",
                   "rxGain"),
    "chirpCfg": ("startIdx", "endIdx", "profileId", "startFreqVar", "freqSlopeVar",
                 "idleTimeVar", "adcStartTimeVar", "txEnableMask"),
    "frameCfg": ("chirpStartIdx", "chirpEndIdx", "numLoops", "numFrames",
                 "framePeriodicity", "triggerSelect", "frameTriggerDelay"),
    "lvdsStreamCfg": ("subFrameIdx", "enableHeader", "dataFmt", "enableSW"),
    "bpmCfg": ("subFrameIdx", "enabled", "chirp0Idx", "chirp1Idx"),
}  # fmt: skip
#: Arguments that are counts, indices, masks or codes: integers.
_INTEGER_ARGS = {
    *(f"channelCfg {n}" for n in _CFG_ARGS["channelCfg"]),
    *(f"adcCfg {n}" for n in _CFG_ARGS["adcCfg"]),
    *(f"adcbufCfg {n}" for n in _CFG_ARGS["adcbufCfg"]),
    *(f"lvdsStreamCfg {n}" for n in _CFG_ARGS["lvdsStreamCfg"]),
    *(f"bpmCfg {n}" for n in _CFG_ARGS["bpmCfg"]),
    "dfeDataOutputMode modeType", "profileCfg profileId", "profileCfg numAdcSamples",
    "profileCfg digOutSampleRate", "profileCfg txOutPower", "profileCfg txPhaseShifter",
    "profileCfg hpfCornerFreq1", "profileCfg hpfCornerFreq2", "profileCfg rxGain",
    "chirpCfg startIdx", "chirpCfg endIdx", "chirpCfg profileId", "chirpCfg txEnableMask",
    "frameCfg chirpStartIdx", "frameCfg chirpEndIdx", "frameCfg numLoops", "frameCfg numFrames",
}  # fmt: skip
#: How a note says that a command plays no part in the capture (the CLI counts these).
IGNORED_NOTE = "ignored (does not change the capture)"
#: Commands that change nothing in the capture and are not worth a note.
_QUIET = {"sensorStop", "flushCfg", "sensorStart"}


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
            f"{', ' + self.device if self.device else ''})"
        )


def device_family(name: object) -> str:
    """``'awr1843'``, ``'IWR6843AOP'``, ``'xwr18xx'`` -> the family ``'xwr18xx'``."""
    m = re.fullmatch(r"\s*[aix]wr(\d\d)(\d\d|xx)\w*\s*", str(name), re.IGNORECASE)
    if m is None:
        raise ValidationError(f"device={name!r}: not a TI mmWave device name (e.g. 'awr1843')")
    return f"xwr{m.group(1)}xx"


def _bits(mask: int) -> tuple[int, ...]:
    return tuple(i for i in range(32) if mask >> i & 1)


def _read_text(path: Path) -> str:
    if not path.is_file():
        raise ValidationError(f"{path}: no such configuration file")
    size = path.stat().st_size
    if size > MAX_CONFIG_BYTES:
        raise ValidationError(
            f"{path}: {size} bytes is not a radar configuration (at most {MAX_CONFIG_BYTES})"
        )
    try:
        return path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ValidationError(f"{path}: not text ({exc.reason} at byte {exc.start})") from None
    except OSError as exc:
        raise ValidationError(f"{path}: cannot read ({exc.strerror})") from None


class _Fields:
    """The capture-relevant values of one file, each with where it was read."""

    def __init__(self) -> None:
        self.values: dict[str, tuple[object, str]] = {}
        self.chirps: list[tuple[int, int, int, int, str]] = []  # start, end, profile, mask
        self.notes: list[str] = []

    def set(self, key: str, value: object, where: str) -> None:
        if key in self.values and self.values[key][0] != value:
            old, at = self.values[key]
            raise ValidationError(f"{where}: {key}={value!r} contradicts {key}={old!r} at {at}")
        self.values[key] = (value, where)

    def get(self, key: str, what: str, sources: str) -> tuple[object, str]:
        if key not in self.values:
            raise ValidationError(f"{sources}: no {what} (needed to read the capture)")
        return self.values[key]


#: The longest prefix C's ``atoi`` / ``atof`` convert (TI's CLI parses every number so).
_ATOI = re.compile(r"[+-]?\d+")
_ATOF = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


def _number(
    tok: str, where: str, name: str, *, integer: bool = False, notes: list[str] | None = None
) -> float:
    """A profile's number read as the mmWave SDK's CLI reads it.

    The SDK's CLI converts each argument with C's ``atoi`` (counts, indices, masks, codes)
    or ``atof`` (times, frequencies, slopes): the longest numeric prefix counts and the rest
    of the token is dropped, so ``4a`` is 4 and ``7.5`` as a count is 7. radarloc does the
    same and says so in a note naming the line. A token with no numeric prefix (which C
    reads as 0) is refused rather than read as 0; so is a non-finite value. ``0x..`` tokens
    are read as hexadecimal integers.
    """
    if tok.lower().startswith("0x"):
        try:
            return float(int(tok, 0))
        except ValueError:
            raise ValidationError(f"{where}: {name}={tok!r} is not a number") from None
    if tok.lstrip("+-").lower().startswith(("nan", "inf")):
        raise ValidationError(f"{where}: {name}={tok!r} must be finite")
    m = (_ATOI if integer else _ATOF).match(tok)
    if m is None:
        raise ValidationError(f"{where}: {name}={tok!r} is not a number")
    v = float(int(m.group())) if integer else float(m.group())
    if not math.isfinite(v):
        raise ValidationError(f"{where}: {name}={tok!r} must be finite")
    if m.end() != len(tok):
        if notes is None:
            raise ValidationError(f"{where}: {name}={tok!r} is not a number")
        c = "atoi" if integer else "atof"
        notes.append(f"{where}: {name}={tok!r} read as {v:g}, as TI's CLI reads it ({c})")
    return v


def _parse_cfg(text: str, path: Path, f: _Fields) -> None:
    profiles: dict[int, tuple] = {}
    for i, raw in enumerate(text.splitlines(), 1):
        line = raw.split("%", 1)[0].strip()
        if not line:
            continue
        cmd, *args = line.split()
        where = f"{path}:{i}"
        if cmd in _QUIET:
            continue
        if cmd == "compRangeBiasAndRxChanPhase":
            _calibration(args, where, f)
            continue
        if cmd not in _CFG_ARGS:
            f.notes.append(f"{where}: {cmd} {IGNORED_NOTE}")
            continue
        names = _CFG_ARGS[cmd]
        if cmd == "adcbufCfg" and len(args) == 4:  # SDK 1.x (xWR14xx): no subframe index
            args = ["-1", *args]
        if len(args) < len(names):
            raise ValidationError(
                f"{where}: {cmd} has {len(args)} values; expected {len(names)} "
                f"({' '.join(names)})"
            )
        vals = zip(names, args[: len(names)], strict=True)
        v = {n: _number(t, where, f"{cmd} {n}", integer=f"{cmd} {n}" in _INTEGER_ARGS,
                        notes=f.notes)
             for n, t in vals}  # fmt: skip
        if cmd == "dfeDataOutputMode":
            if v["modeType"] != 1:
                raise ValidationError(
                    f"{where}: dfeDataOutputMode {args[0]}: only frame mode (1) is supported; "
                    "continuous (2) and advanced-frame (3, sub-frames) captures are not"
                )
        elif cmd == "channelCfg":
            f.set("rx_mask", int(v["rxChannelEn"]), where)
            f.set("tx_mask", int(v["txChannelEn"]), where)
            if v["cascading"] != 0:
                raise ValidationError(f"{where}: channelCfg cascading={args[2]}: not supported")
        elif cmd == "adcCfg":
            bits = int(v["numADCBits"])
            if bits not in _ADC_BITS or v["adcOutputFmt"] not in (0, 1, 2):
                raise ValidationError(
                    f"{where}: adcCfg {args[0]} {args[1]}: expected numADCBits 0/1/2 (12/14/16 "
                    "bits) and adcOutputFmt 0 (real), 1 (complex 1x) or 2 (complex 2x)"
                )
            f.set("adc_bits", _ADC_BITS[bits], where)
            f.set("complex", v["adcOutputFmt"] != 0, where)
        elif cmd == "adcbufCfg":
            for n in ("adcOutputFmt", "SampleSwap", "ChanInterleave"):
                if v[n] not in (0, 1):
                    raise ValidationError(f"{where}: adcbufCfg {n}={v[n]:g}: expected 0 or 1")
            f.set("complex", v["adcOutputFmt"] == 0, where)  # 0 complex, 1 real here
            f.set("iq_swap", v["SampleSwap"] == 1, where)
            f.set("interleaved", v["ChanInterleave"] == 0, where)
        elif cmd == "profileCfg":
            pid = int(v["profileId"])
            if pid in profiles:
                raise ValidationError(f"{where}: profile {pid} defined twice")
            profiles[pid] = (v, where)
        elif cmd == "chirpCfg":
            for n in ("startFreqVar", "freqSlopeVar", "idleTimeVar", "adcStartTimeVar"):
                if v[n] != 0:
                    raise ValidationError(
                        f"{where}: chirpCfg {n}={v[n]:g}: per-chirp variations of the profile "
                        "are not supported (every chirp must have the same waveform)"
                    )
            f.chirps.append((int(v["startIdx"]), int(v["endIdx"]), int(v["profileId"]),
                             int(v["txEnableMask"]), where))  # fmt: skip
        elif cmd == "frameCfg":
            f.set("chirp_start", int(v["chirpStartIdx"]), where)
            f.set("chirp_end", int(v["chirpEndIdx"]), where)
            f.set("loops", int(v["numLoops"]), where)
            f.set("frames", int(v["numFrames"]), where)
            f.set("frame_period", v["framePeriodicity"] * 1e-3, where)
        elif cmd == "bpmCfg":
            if v["enabled"] not in (0, 1):
                raise ValidationError(f"{where}: bpmCfg enabled={args[1]}: expected 0 or 1")
            if v["enabled"] == 1:
                f.set("bpm", (int(v["chirp0Idx"]), int(v["chirp1Idx"])), where)
        elif cmd == "lvdsStreamCfg":
            f.set("lvds_header", v["enableHeader"] == 1, where)
            if v["dataFmt"] == 0:
                f.notes.append(f"{where}: lvdsStreamCfg dataFmt 0: LVDS streaming is off")
    _profiles(profiles, f)


def _calibration(args: list[str], where: str, f: _Fields) -> None:
    """``compRangeBiasAndRxChanPhase rangeBias Re00 Im00 Re01 Im01 ...`` (mmWave SDK).

    The range bias in metres, then complex factors, each part in [-1, 1] (the SDK's Q15
    fractions). Which factor belongs to which channel is decided once the chirps are known
    (:func:`_channel_factors`).
    """
    if len(args) < 3 or len(args) % 2 != 1:
        raise ValidationError(
            f"{where}: compRangeBiasAndRxChanPhase has {len(args)} values; expected the range "
            "bias and a (real, imaginary) pair per virtual channel"
        )
    name = "compRangeBiasAndRxChanPhase value"
    v = [_number(t, where, f"{name} {i + 1}", notes=f.notes) for i, t in enumerate(args)]
    if abs(v[0]) > 100.0:
        raise ValidationError(f"{where}: rangeBias={args[0]} m is outside +-100 m")
    parts = np.asarray(v[1:])
    if (np.abs(parts) > 1.0).any():
        raise ValidationError(f"{where}: compRangeBiasAndRxChanPhase factors must lie in [-1, 1]")
    gain = parts[0::2] + 1j * parts[1::2]
    if (gain == 0).any():
        k = int(np.argmax(gain == 0))
        raise ValidationError(f"{where}: the factor of virtual channel {k} is 0")
    f.set("range_bias", float(v[0]), where)
    f.set("channel_factors", tuple(complex(g) for g in gain), where)


def _profiles(profiles: dict[int, tuple], f: _Fields) -> None:
    """Set the waveform keys from the one profile the frame's chirps use."""
    used = {c[2] for c in f.chirps}
    for pid in used:
        if pid not in profiles:
            at = next(c[4] for c in f.chirps if c[2] == pid)
            raise ValidationError(f"{at}: chirpCfg uses profile {pid}, which is not defined")
    if len(used) > 1:
        raise ValidationError(
            f"{f.chirps[0][4]}: the chirps use profiles {sorted(used)}; one profile per capture "
            "is supported"
        )
    for pid, (v, where) in profiles.items():
        if v["numAdcSamples"] != int(v["numAdcSamples"]):
            n = v["numAdcSamples"]
            raise ValidationError(f"{where}: numAdcSamples={n:g} must be an integer")
        if used and pid not in used:
            f.notes.append(f"{where}: profile {pid} not used by any chirp")
            continue
        f.set("start_freq", v["startFreq"] * 1e9, where)
        f.set("idle_time", v["idleTime"] * 1e-6, where)
        f.set("adc_start", v["adcStartTime"] * 1e-6, where)
        f.set("ramp_end", v["rampEndTime"] * 1e-6, where)
        f.set("slope", v["freqSlopeConst"] * 1e12, where)  # MHz/us -> Hz/s
        f.set("samples", int(v["numAdcSamples"]), where)
        f.set("sample_rate", v["digOutSampleRate"] * 1e3, where)  # ksps


def _hex(value: object, where: str) -> int:
    if isinstance(value, bool):
        raise ValidationError(f"{where}={value!r} must be an integer")
    if isinstance(value, int):
        return value
    if isinstance(value, str):
        try:
            return int(value, 0)
        except ValueError:
            pass
    raise ValidationError(f"{where}={value!r} must be an integer (or a hex string '0x..')")


def _num(d: dict, key: str, where: str) -> float:
    if not isinstance(d, dict) or key not in d:
        raise ValidationError(f"{where}: no {key}")
    v = d[key]
    if isinstance(v, str):
        return float(_hex(v, f"{where}.{key}"))
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValidationError(f"{where}.{key}={v!r} must be a finite number")
    return float(v)


def _int(d: dict, key: str, where: str) -> int:
    v = _num(d, key, where)
    if v != int(v):
        raise ValidationError(f"{where}.{key}={d[key]!r} must be an integer")
    return int(v)


def _node(d: object, key: str, where: str) -> dict:
    if not isinstance(d, dict) or not isinstance(d.get(key), dict):
        raise ValidationError(f"{where}: no {key} table")
    return d[key]


def _parse_mmwave_json(doc: object, path: Path, f: _Fields) -> None:
    devs = doc.get("mmWaveDevices") if isinstance(doc, dict) else None
    if not isinstance(devs, list) or not devs or not isinstance(devs[0], dict):
        raise ValidationError(f"{path}: no mmWaveDevices list (not an mmWave Studio .mmwave.json)")
    if len(devs) > 1:
        raise ValidationError(f"{path}: {len(devs)} cascaded devices; one device is supported")
    where = f"{path}: mmWaveDevices[0].rfConfig"
    rf = _node(devs[0], "rfConfig", f"{path}: mmWaveDevices[0]")
    ch = _node(rf, "rlChanCfg_t", where)
    f.set("rx_mask", _hex(ch.get("rxChannelEn"), f"{where}.rlChanCfg_t.rxChannelEn"), where)
    f.set("tx_mask", _hex(ch.get("txChannelEn"), f"{where}.rlChanCfg_t.txChannelEn"), where)
    fmt = _node(_node(rf, "rlAdcOutCfg_t", where), "fmt", f"{where}.rlAdcOutCfg_t")
    bits, out = _num(fmt, "b2AdcBits", where), _num(fmt, "b2AdcOutFmt", where)
    if bits not in _ADC_BITS or out not in (0, 1, 2):
        raise ValidationError(f"{where}.rlAdcOutCfg_t.fmt: b2AdcBits={bits:g} b2AdcOutFmt={out:g}")
    f.set("adc_bits", _ADC_BITS[int(bits)], where)
    f.set("complex", out != 0, where)
    profiles = {}
    for k, p in enumerate(rf.get("rlProfiles") or []):
        pc = _node(p, "rlProfileCfg_t", f"{where}.rlProfiles[{k}]")
        w = f"{where}.rlProfiles[{k}].rlProfileCfg_t"
        v = {
            "startFreq": _num(pc, "startFreqConst_GHz", w),
            "idleTime": _num(pc, "idleTimeConst_usec", w),
            "adcStartTime": _num(pc, "adcStartTimeConst_usec", w),
            "rampEndTime": _num(pc, "rampEndTime_usec", w),
            "freqSlopeConst": _num(pc, "freqSlopeConst_MHz_usec", w),
            "numAdcSamples": _num(pc, "numAdcSamples", w),
            "digOutSampleRate": _num(pc, "digOutSampleRate", w),
        }
        profiles[_int(pc, "profileId", w)] = (v, w)
    for k, c in enumerate(rf.get("rlChirps") or []):
        w = f"{where}.rlChirps[{k}].rlChirpCfg_t"
        cc = _node(c, "rlChirpCfg_t", f"{where}.rlChirps[{k}]")
        for n in ("startFreqVar_MHz", "freqSlopeVar_KHz_usec", "idleTimeVar_usec",
                  "adcStartTimeVar_usec"):  # fmt: skip
            if n in cc and _num(cc, n, w) != 0:
                raise ValidationError(f"{w}.{n}: per-chirp variations are not supported")
        f.chirps.append((_int(cc, "chirpStartIdx", w), _int(cc, "chirpEndIdx", w),
                         _int(cc, "profileId", w), _hex(cc.get("txEnable"), f"{w}.txEnable"),
                         w))  # fmt: skip
    fr = _node(rf, "rlFrameCfg_t", where)
    w = f"{where}.rlFrameCfg_t"
    f.set("chirp_start", _int(fr, "chirpStartIdx", w), w)
    f.set("chirp_end", _int(fr, "chirpEndIdx", w), w)
    f.set("loops", _int(fr, "numLoops", w), w)
    f.set("frames", _int(fr, "numFrames", w), w)
    f.set("frame_period", _num(fr, "framePeriodicity_msec", w) * 1e-3, w)
    if "numAdcSamples" in fr:
        f.set("frame_adc_values", _int(fr, "numAdcSamples", w), w)
    _profiles(profiles, f)
    raw = devs[0].get("rawDataCaptureConfig")
    if isinstance(raw, dict):
        w = f"{path}: mmWaveDevices[0].rawDataCaptureConfig"
        if isinstance(raw.get("rlDevDataFmtCfg_t"), dict):
            d = raw["rlDevDataFmtCfg_t"]
            if "iqSwapSel" in d:
                f.set("iq_swap", _num(d, "iqSwapSel", w) == 1, w)
            if "chInterleave" in d:
                f.set("interleaved", _num(d, "chInterleave", w) == 0, w)
        if isinstance(raw.get("rlDevLaneEnable_t"), dict):
            mask = _hex(raw["rlDevLaneEnable_t"].get("laneEn"), f"{w}.rlDevLaneEnable_t.laneEn")
            f.set("lanes", len(_bits(mask)), w)
    if "mmWaveDevice" in doc:
        f.set("device", device_family(doc["mmWaveDevice"]), f"{path}: mmWaveDevice")


def _parse_setup_json(doc: dict, path: Path, f: _Fields) -> None:
    dca = doc.get("DCA1000Config")
    if isinstance(dca, dict) and "lvdsMode" in dca:
        mode = _num(dca, "lvdsMode", f"{path}: DCA1000Config")
        if mode not in (1, 2):
            raise ValidationError(f"{path}: DCA1000Config.lvdsMode={mode:g}: expected 1 or 2")
        f.set("lanes", 4 if mode == 1 else 2, f"{path}: DCA1000Config.lvdsMode")
    if "mmWaveDevice" in doc:
        f.set("device", device_family(doc["mmWaveDevice"]), f"{path}: mmWaveDevice")
    if "configUsed" in doc:
        f.notes.append(f"{path}: configUsed not opened (give that file too to read it)")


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
        a missing command (naming it); configurations radarloc cannot read (sub-frames,
        simultaneous transmitters, per-chirp variations).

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
    f = _Fields()
    radar = 0
    for path in paths:
        p = Path(path)
        name = p.name.lower()
        text = _read_text(p)
        if name.endswith(".json"):
            try:
                doc = json.loads(text)
            except json.JSONDecodeError as exc:
                raise ValidationError(f"{p}:{exc.lineno}: not JSON ({exc.msg})") from None
            except RecursionError:
                raise ValidationError(f"{p}: JSON nested too deep for a configuration") from None
            if isinstance(doc, dict) and "mmWaveDevices" in doc:
                _parse_mmwave_json(doc, p, f)
                radar += 1
            elif isinstance(doc, dict) and ("DCA1000Config" in doc or "configUsed" in doc):
                _parse_setup_json(doc, p, f)
            else:
                raise ValidationError(f"{p}: neither an .mmwave.json nor a .setup.json file")
        else:
            _parse_cfg(text, p, f)
            radar += 1
    if radar != 1:
        raise ValidationError(
            f"{', '.join(map(str, paths))}: give exactly one radar configuration (.cfg or "
            f".mmwave.json), got {radar}"
        )
    return _build(f, tuple(str(p) for p in paths))


def _build(f: _Fields, sources: tuple[str, ...]) -> TIConfig:
    src = ", ".join(sources)

    def get(key: str, what: str):
        return f.get(key, what, src)

    rx_mask, at = get("rx_mask", "channelCfg (enabled receivers)")
    tx_mask, at_tx = get("tx_mask", "channelCfg (enabled transmitters)")
    rx, tx = _bits(rx_mask), _bits(tx_mask)
    if not rx or not tx or max(rx) > 3 or max(tx) > 3:
        raise ValidationError(
            f"{at}: rxChannelEn={rx_mask} txChannelEn={tx_mask}: expected masks of RX1-RX4 "
            "and TX1-TX4 with at least one bit each"
        )
    start, _ = get("chirp_start", "frameCfg")
    end, at_f = get("chirp_end", "frameCfg")
    if end < start:
        raise ValidationError(f"{at_f}: chirpEndIdx={end} < chirpStartIdx={start}")
    masks, wheres = [], []
    for k in range(start, end + 1):
        hits = [c for c in f.chirps if c[0] <= k <= c[1]]
        if not hits:
            raise ValidationError(f"{at_f}: chirp {k} of the frame has no chirpCfg")
        if len(hits) > 1:
            raise ValidationError(f"{hits[1][4]}: chirp {k} is configured twice")
        mask, where = hits[0][3], hits[0][4]
        off = [b for b in _bits(mask) if b not in tx]
        if off:
            raise ValidationError(
                f"{where}: the chirp transmits on TX{off[0] + 1}, which {at_tx} does not enable"
            )
        masks.append(mask)
        wheres.append(where)
    bpm = _bpm_pair(f, start, end, masks, wheres)
    bpm = None if bpm is None else (bpm[0] - start, bpm[1] - start)
    chirp_tx, chirp_slot = _virtual_slots(masks, bpm)
    complex_beat, _ = get("complex", "adcCfg / adcbufCfg (real or complex ADC)")
    n, at_p = get("samples", "profileCfg")
    fs = get("sample_rate", "profileCfg")[0]
    adc_start, ramp = get("adc_start", "profileCfg")[0], get("ramp_end", "profileCfg")[0]
    for name, value, kind in (("digOutSampleRate", fs, "sample_rate"),
                              ("rampEndTime", ramp, "chirp_duration")):  # fmt: skip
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
        f.notes.append(
            f"{at_p}: {n} samples at {fs / 1e3:g} ksps from adcStartTime "
            f"{adc_start * 1e6:g} us end at {(adc_start + n / fs) * 1e6:g} us, {late:.3g} us "
            f"after rampEndTime {ramp * 1e6:g} us: the last samples are not on the ramp"
        )
    if "frame_adc_values" in f.values:
        v, w = f.values["frame_adc_values"]
        if v != n * (2 if complex_beat else 1):
            raise ValidationError(f"{w}: numAdcSamples={v} but the profile has {n} samples")
    loops, at_l = get("loops", "frameCfg")
    if not 1 <= loops <= COUNTS["chirps_per_frame"]:
        raise ValidationError(
            f"{at_l}: frameCfg numLoops={loops} is outside 1 to {COUNTS['chirps_per_frame']}"
        )
    slope = get("slope", "profileCfg")[0]
    try:
        waveform = FMCW(
            # the beat's first sample is adcStartTime into the ramp: its frequency there is
            # the carrier of the sampled sweep
            carrier=get("start_freq", "profileCfg")[0] + slope * adc_start,
            bandwidth=slope * ramp,
            chirp_duration=ramp,
            samples_per_chirp=n,
            sample_rate=fs,
            chirps_per_frame=loops,
            complex_beat=bool(complex_beat),
        )
    except ValidationError as exc:
        raise ValidationError(f"{at_p}: {exc}") from None
    interleaved = bool(f.values.get("interleaved", (False, ""))[0])
    lanes = f.values.get("lanes", (None, ""))[0]
    device = f.values.get("device", (None, ""))[0]
    if device is not None:
        from .dca1000 import DCA1000_DEVICES

        if device not in DCA1000_DEVICES:
            raise ValidationError(f"{src}: device {device} is not one the DCA1000 reader knows")
        if (DCA1000_DEVICES[device] == "interleaved") != interleaved and "interleaved" in f.values:
            raise ValidationError(
                f"{f.values['interleaved'][1]}: channel interleave "
                f"{'on' if interleaved else 'off'} contradicts the {device} lane layout"
            )
        interleaved = DCA1000_DEVICES[device] == "interleaved"
    frames, _ = get("frames", "frameCfg")
    factors, at_g = f.values.get("channel_factors", ((), ""))
    gain = _channel_factors(factors, at_g, chirp_tx, rx, device, f.notes) if factors else ()
    return TIConfig(
        waveform=waveform,
        rx=rx,
        tx=tx,
        chirp_tx=tuple(chirp_tx),
        chirp_mask=tuple(masks),
        chirp_slot=tuple(chirp_slot),
        bpm=bpm,
        frames=int(frames),
        frame_period=float(get("frame_period", "frameCfg")[0]),
        idle_time=float(get("idle_time", "profileCfg")[0]),
        adc_start_time=float(adc_start),
        ramp_end_time=float(ramp),
        adc_bits=int(get("adc_bits", "adcCfg (ADC bits)")[0]),
        iq_swap=bool(f.values.get("iq_swap", (False, ""))[0]),
        interleaved=interleaved,
        lanes=None if lanes is None else int(lanes),
        lvds_header=bool(f.values.get("lvds_header", (False, ""))[0]),
        device=device,
        sources=sources,
        notes=tuple(f.notes),
        range_bias=float(f.values.get("range_bias", (0.0, ""))[0]),
        channel_gain=tuple(gain),
        channel_factors=tuple(factors),
    )


#: Transmitters of each device family: the SDK's ``SYS_COMMON_NUM_TX_ANTENNAS``.
DEVICE_TX = {"xwr12xx": 3, "xwr14xx": 3, "xwr16xx": 2, "xwr18xx": 3, "xwr68xx": 3}
#: Receivers of every family (``SYS_COMMON_NUM_RX_CHANNEL``).
DEVICE_RX = 4


def _bpm_pair(f: _Fields, start: int, end: int, masks: list, wheres: list):
    """The ``bpmCfg`` chirp pair (absolute chirp indices), checked, or None.

    Chirps with two transmitters are read only as the pair ``bpmCfg`` codes (TI's binary
    phase modulation: the first chirp TXa+ TXb+, the second TXa+ TXb-); any other chirp
    transmits on one.
    """
    bpm, at_b = f.values.get("bpm", (None, ""))
    if bpm is not None:
        c0, c1 = bpm
        if c0 == c1 or not (start <= c0 <= end and start <= c1 <= end):
            raise ValidationError(
                f"{at_b}: bpmCfg chirps {c0} and {c1} must be two chirps of the frame "
                f"({start}..{end})"
            )
        m0, m1 = masks[c0 - start], masks[c1 - start]
        if m0 != m1 or len(_bits(m0)) != 2:
            raise ValidationError(
                f"{at_b}: bpmCfg codes chirps {c0} and {c1}, whose txEnableMask are {m0} and "
                f"{m1}; BPM needs both chirps on the same two transmitters"
            )
    pair = () if bpm is None else (bpm[0] - start, bpm[1] - start)
    for k, (mask, where) in enumerate(zip(masks, wheres, strict=True)):
        if k in pair:
            continue
        if len(_bits(mask)) != 1:
            why = "a chirp pair that bpmCfg codes" if bpm is None else "the bpmCfg pair"
            raise ValidationError(
                f"{where}: txEnableMask={mask}: a chirp transmits on one transmitter (TDM) or "
                f"is one of {why} (BPM); simultaneous transmission without the code "
                "(beamforming), or none, is not read"
            )
    return bpm


def _virtual_slots(masks: list, pair: tuple[int, int] | None) -> tuple[list, list]:
    """Each chirp slot's transmitter once decoded, and the slot its timing refers to.

    A TDM chirp is its transmitter's, at its own time. A BPM pair ``(c0, c1)`` (slots of the
    loop) decodes into its lower transmitter in slot ``c0`` and its higher in slot ``c1``,
    both at the time of ``c0`` (the decoder aligns the second chirp on the first).
    """
    tx = [_bits(m)[0] for m in masks]
    slot = list(range(len(masks)))
    if pair is not None:
        c0, c1 = pair
        tx[c1] = _bits(masks[c1])[1]
        slot[c1] = c0
    return tx, slot


def _channel_factors(
    factors: tuple, where: str, chirp_tx: list, rx: tuple, device: str | None, notes: list
) -> tuple[complex, ...]:
    """Each virtual channel's factor (slot-major, as the capture's channels) from the line.

    TI's CLI takes a fixed count of factors, ``SYS_COMMON_NUM_TX_ANTENNAS x
    SYS_COMMON_NUM_RX_CHANNEL`` (12 on xwr14xx/18xx/68xx, 8 on xwr16xx), whatever
    ``channelCfg`` enables, one for each physical pair ``tx * 4 + rx``; the demo gives its
    virtual channel (slot ``t``, ``r``-th enabled receiver) the factor
    ``rxChPhaseComp[txAntOrder[t] * SYS_COMMON_NUM_RX_CHANNEL + rxAntOrder[r]]``, where
    ``txAntOrder`` are the chirps' transmitters in time order and ``rxAntOrder`` the
    enabled receivers (mmWave SDK 2.x, xwr14xx mmw demo, ``MmwDemo_parseProfileAndChirpConfig``,
    "Copy the Rx channel compensation coefficients from common area to data path
    structure"). A line with one factor per virtual channel that is not such a table (what
    radarloc's own ``calibrate`` wrote before it wrote TI's table) is read slot-major.
    """
    n, p = len(factors), len(chirp_tx) * len(rx)
    dev_tx = DEVICE_TX.get(device) if device is not None else None
    full = n % DEVICE_RX == 0 and (n // DEVICE_RX == dev_tx if dev_tx else n // DEVICE_RX in (2, 3))
    if full and max(chirp_tx) < n // DEVICE_RX:
        if n != p or any(t != k for k, t in enumerate(chirp_tx)) or rx != tuple(range(len(rx))):
            notes.append(
                f"{where}: compRangeBiasAndRxChanPhase read as TI's SDK reads it: {n} factors "
                f"of TX1-TX{n // DEVICE_RX} x RX1-RX4, those of the enabled pairs used"
            )
        return tuple(factors[t * DEVICE_RX + r] for t in chirp_tx for r in rx)
    if n == p:
        notes.append(
            f"{where}: compRangeBiasAndRxChanPhase has one factor per virtual channel; read "
            "in the capture's channel order (TI's firmware takes a factor for every TX x RX "
            "pair of the device)"
        )
        return tuple(factors)
    fam = f"{device} has {dev_tx} TX x 4 RX = {dev_tx * DEVICE_RX}" if dev_tx else (
        "8 (2 TX x 4 RX, xwr16xx) or 12 (3 TX x 4 RX)")
    raise ValidationError(
        f"{where}: compRangeBiasAndRxChanPhase has {n} channel factors; expected TI's table "
        f"({fam}, covering TX{max(chirp_tx) + 1}) or one per virtual channel of the capture "
        f"({len(chirp_tx)} chirps a loop x {len(rx)} receivers = {p})"
    )
