"""Parsers of TI's radar configuration files into the values that shape a capture.

The mmWave SDK CLI profile (``.cfg``: the lines sent to the radar's command port; mmWave SDK
user guide, "Configuration (.cfg) file format") and mmWave Studio's ``*.mmwave.json`` /
``*.setup.json`` are read into one :class:`Fields`: each value with the file and line it came
from, so that :func:`radarloc.io.read_ti_config` can check them against each other and name
the line of any contradiction. Values an advanced-frame profile may give per sub-frame
(``adcbufCfg``, ``lvdsStreamCfg``, ``bpmCfg``) are kept with their sub-frame index.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from ..errors import ValidationError
from ._read import read_small

#: Largest configuration file read (a profile is a few kB; anything bigger is not one).
MAX_CONFIG_BYTES = 4 * 2**20

#: ``adcCfg`` numADCBits code -> bits.
ADC_BITS = {0: 12, 1: 14, 2: 16}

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
    "advFrameCfg": ("numOfSubFrames", "forceProfile", "numFrames", "triggerSelect",
                    "frameTrigDelay"),
    "subFrameCfg": ("subFrameNum", "forceProfileIdx", "chirpStartIdx", "numOfChirps",
                    "numLoops", "burstPeriodicity", "chirpStartIdxOffset", "numOfBurst",
                    "numOfBurstLoops", "subFramePeriodicity"),
}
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
    *(f"advFrameCfg {n}" for n in ("numOfSubFrames", "forceProfile", "numFrames",
                                   "triggerSelect")),
    *(f"subFrameCfg {n}" for n in ("subFrameNum", "forceProfileIdx", "chirpStartIdx",
                                   "numOfChirps", "numLoops", "chirpStartIdxOffset",
                                   "numOfBurst", "numOfBurstLoops")),
}
#: How a note says that a command plays no part in the capture (the CLI counts these).
IGNORED_NOTE = "ignored (does not change the capture)"
#: Commands that change nothing in the capture and are not worth a note.
_QUIET = {"sensorStop", "flushCfg", "sensorStart"}


def device_family(name: object) -> str:
    """``'awr1843'``, ``'IWR6843AOP'``, ``'xwr18xx'`` -> the family ``'xwr18xx'``."""
    m = re.fullmatch(r"\s*[aix]wr(\d\d)(\d\d|xx)\w*\s*", str(name), re.IGNORECASE)
    if m is None:
        raise ValidationError(f"device={name!r}: not a TI mmWave device name (e.g. 'awr1843')")
    return f"xwr{m.group(1)}xx"


def bits(mask: int) -> tuple[int, ...]:
    return tuple(i for i in range(32) if mask >> i & 1)


def read_text(path: Path) -> str:
    """A configuration file's text (a regular file of at most :data:`MAX_CONFIG_BYTES`)."""
    raw = read_small(path, "radar configuration", limit=MAX_CONFIG_BYTES)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ValidationError(f"{path}: not text ({exc.reason} at byte {exc.start})") from None


class Fields:
    """The capture-relevant values of the files read, each with where it was read.

    ``values``: key -> (value, where); ``chirps``: ``chirpCfg`` lines (start, end, profile,
    mask, where); ``profiles``: profile id -> (values, where); ``per_sub``: values a
    sub-frame may have of its own, (key, sub-frame index or -1, value, where);
    ``subframes``: ``subFrameCfg`` lines (values, where).
    """

    def __init__(self) -> None:
        self.values: dict[str, tuple[object, str]] = {}
        self.chirps: list[tuple[int, int, int, int, str]] = []  # start, end, profile, mask
        self.profiles: dict[int, tuple[dict, str]] = {}
        self.per_sub: list[tuple[str, int, object, str]] = []
        self.subframes: list[tuple[dict, str]] = []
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


def parse_cfg(text: str, path: Path, f: Fields) -> None:
    """Read an mmWave SDK CLI profile's lines into ``f``."""
    profiles = f.profiles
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
             for n, t in vals}
        if cmd == "dfeDataOutputMode":
            if v["modeType"] not in (1, 3):
                raise ValidationError(
                    f"{where}: dfeDataOutputMode {args[0]}: frame (1) and advanced-frame (3, "
                    "sub-frames) captures are read; continuous mode (2) streams no frames"
                )
            f.set("advanced", v["modeType"] == 3, where)
        elif cmd == "advFrameCfg":
            f.set("subframe_count", int(v["numOfSubFrames"]), where)
            f.set("frames", int(v["numFrames"]), where)
        elif cmd == "subFrameCfg":
            f.subframes.append((v, where))
        elif cmd == "channelCfg":
            f.set("rx_mask", int(v["rxChannelEn"]), where)
            f.set("tx_mask", int(v["txChannelEn"]), where)
            if v["cascading"] != 0:
                raise ValidationError(f"{where}: channelCfg cascading={args[2]}: not supported")
        elif cmd == "adcCfg":
            code = int(v["numADCBits"])
            if code not in ADC_BITS or v["adcOutputFmt"] not in (0, 1, 2):
                raise ValidationError(
                    f"{where}: adcCfg {args[0]} {args[1]}: expected numADCBits 0/1/2 (12/14/16 "
                    "bits) and adcOutputFmt 0 (real), 1 (complex 1x) or 2 (complex 2x)"
                )
            f.set("adc_bits", ADC_BITS[code], where)
            f.set("complex", v["adcOutputFmt"] != 0, where)
        elif cmd == "adcbufCfg":
            for n in ("adcOutputFmt", "SampleSwap", "ChanInterleave"):
                if v[n] not in (0, 1):
                    raise ValidationError(f"{where}: adcbufCfg {n}={v[n]:g}: expected 0 or 1")
            sub = int(v["subFrameIdx"])
            f.per_sub.append(("complex", sub, v["adcOutputFmt"] == 0, where))  # 0 complex here
            f.per_sub.append(("iq_swap", sub, v["SampleSwap"] == 1, where))
            f.per_sub.append(("interleaved", sub, v["ChanInterleave"] == 0, where))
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
                             int(v["txEnableMask"]), where))
        elif cmd == "frameCfg":
            f.set("chirp_start", int(v["chirpStartIdx"]), where)
            f.set("chirp_end", int(v["chirpEndIdx"]), where)
            f.set("loops", int(v["numLoops"]), where)
            f.set("frames", int(v["numFrames"]), where)
            f.set("frame_period", v["framePeriodicity"] * 1e-3, where)
        elif cmd == "bpmCfg":
            if v["enabled"] not in (0, 1):
                raise ValidationError(f"{where}: bpmCfg enabled={args[1]}: expected 0 or 1")
            pair = (int(v["chirp0Idx"]), int(v["chirp1Idx"])) if v["enabled"] == 1 else None
            f.per_sub.append(("bpm", int(v["subFrameIdx"]), pair, where))
        elif cmd == "lvdsStreamCfg":
            f.per_sub.append(("lvds_header", int(v["subFrameIdx"]), v["enableHeader"] == 1, where))
            if v["dataFmt"] == 0:
                f.notes.append(f"{where}: lvdsStreamCfg dataFmt 0: LVDS streaming is off")
    check_profiles(f)


def _calibration(args: list[str], where: str, f: Fields) -> None:
    """``compRangeBiasAndRxChanPhase rangeBias Re00 Im00 Re01 Im01 ...`` (mmWave SDK).

    The range bias in metres, then complex factors, each part in [-1, 1] (the SDK's Q15
    fractions). Which factor belongs to which channel is decided once the chirps are known
    (``radarloc.io.ti_config``).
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


def check_profiles(f: Fields) -> None:
    """Every profile a chirp names is defined; each profile's sample count is whole."""
    for _, _, pid, _, at in f.chirps:
        if pid not in f.profiles:
            raise ValidationError(f"{at}: chirpCfg uses profile {pid}, which is not defined")
    for v, where in f.profiles.values():
        if v["numAdcSamples"] != int(v["numAdcSamples"]):
            n = v["numAdcSamples"]
            raise ValidationError(f"{where}: numAdcSamples={n:g} must be an integer")


def profile_values(f: Fields, pid: int) -> tuple[dict, str]:
    """The waveform values (SI) of profile ``pid`` and where it was defined."""
    v, where = f.profiles[pid]
    return {
        "start_freq": v["startFreq"] * 1e9,
        "idle_time": v["idleTime"] * 1e-6,
        "adc_start": v["adcStartTime"] * 1e-6,
        "ramp_end": v["rampEndTime"] * 1e-6,
        "slope": v["freqSlopeConst"] * 1e12,  # MHz/us -> Hz/s
        "samples": int(v["numAdcSamples"]),
        "sample_rate": v["digOutSampleRate"] * 1e3,  # ksps
    }, where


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


def parse_mmwave_json(doc: object, path: Path, f: Fields) -> None:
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
    code, out = _num(fmt, "b2AdcBits", where), _num(fmt, "b2AdcOutFmt", where)
    if code not in ADC_BITS or out not in (0, 1, 2):
        raise ValidationError(f"{where}.rlAdcOutCfg_t.fmt: b2AdcBits={code:g} b2AdcOutFmt={out:g}")
    f.set("adc_bits", ADC_BITS[int(code)], where)
    f.set("complex", out != 0, where)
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
        f.profiles[_int(pc, "profileId", w)] = (v, w)
    for k, c in enumerate(rf.get("rlChirps") or []):
        w = f"{where}.rlChirps[{k}].rlChirpCfg_t"
        cc = _node(c, "rlChirpCfg_t", f"{where}.rlChirps[{k}]")
        for n in ("startFreqVar_MHz", "freqSlopeVar_KHz_usec", "idleTimeVar_usec",
                  "adcStartTimeVar_usec"):
            if n in cc and _num(cc, n, w) != 0:
                raise ValidationError(f"{w}.{n}: per-chirp variations are not supported")
        f.chirps.append((_int(cc, "chirpStartIdx", w), _int(cc, "chirpEndIdx", w),
                         _int(cc, "profileId", w), _hex(cc.get("txEnable"), f"{w}.txEnable"),
                         w))
    fr = _node(rf, "rlFrameCfg_t", where)
    w = f"{where}.rlFrameCfg_t"
    f.set("chirp_start", _int(fr, "chirpStartIdx", w), w)
    f.set("chirp_end", _int(fr, "chirpEndIdx", w), w)
    f.set("loops", _int(fr, "numLoops", w), w)
    f.set("frames", _int(fr, "numFrames", w), w)
    f.set("frame_period", _num(fr, "framePeriodicity_msec", w) * 1e-3, w)
    if "numAdcSamples" in fr:
        f.set("frame_adc_values", _int(fr, "numAdcSamples", w), w)
    check_profiles(f)
    raw = devs[0].get("rawDataCaptureConfig")
    if isinstance(raw, dict):
        w = f"{path}: mmWaveDevices[0].rawDataCaptureConfig"
        if isinstance(raw.get("rlDevDataFmtCfg_t"), dict):
            d = raw["rlDevDataFmtCfg_t"]
            if "iqSwapSel" in d:
                f.per_sub.append(("iq_swap", -1, _num(d, "iqSwapSel", w) == 1, w))
            if "chInterleave" in d:
                f.per_sub.append(("interleaved", -1, _num(d, "chInterleave", w) == 0, w))
        if isinstance(raw.get("rlDevLaneEnable_t"), dict):
            mask = _hex(raw["rlDevLaneEnable_t"].get("laneEn"), f"{w}.rlDevLaneEnable_t.laneEn")
            f.set("lanes", len(bits(mask)), w)
    if "mmWaveDevice" in doc:
        f.set("device", device_family(doc["mmWaveDevice"]), f"{path}: mmWaveDevice")


def parse_setup_json(doc: dict, path: Path, f: Fields) -> None:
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


