"""Radar data containers shared by simulation and file readers.

Simulated and recorded data produce the same types, so every estimator and pipeline stage
accepts both.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ._validation import as_positions, frozen
from .errors import ValidationError
from .limits import RANGES, check_range
from .waveform import FMCW, SteppedFrequency

__all__ = ["FMCWData", "SweepData"]


def _samples(name: str, value: object, *, complex_only: bool = False) -> np.ndarray:
    """Radar samples: a numeric array (not boolean, not text) of finite values, >= 1 frame."""
    x = np.asarray(value)
    kinds = "c" if complex_only else "iufc"
    if x.dtype.kind not in kinds:
        want = "complex" if complex_only else "numbers (integer, real or complex)"
        raise ValidationError(f"{name} must be {want}, got dtype {x.dtype}")
    if x.ndim >= 1 and x.shape[0] == 0:
        raise ValidationError(f"{name} hold no frame (shape {x.shape})")
    if x.dtype.kind in "fc" and not np.isfinite(x).all():
        bad = np.argwhere(~np.isfinite(x))[0].tolist()
        raise ValidationError(f"{name} must be finite; the first non-finite sample is at {bad}")
    return x


def _n(k: int, noun: str) -> str:
    return f"{k} {noun}{'s' * (k != 1)}"


def _positions(value: object) -> np.ndarray:
    pos = as_positions("positions", value, dims=(3,)).reshape(-1, 3)
    low, high, _ = RANGES["coordinate"]
    if pos.size and not (low <= pos.min() and pos.max() <= high):
        raise ValidationError(
            f"positions must lie within {low:g} to {high:g} m, got {pos.tolist()[:4]}"
        )
    return pos


def _pairs(pairs: object, n_sensors: int) -> np.ndarray:
    pr = np.asarray(pairs)
    if pr.ndim != 2 or pr.shape[-1] != 2 or pr.dtype.kind not in "iu":
        raise ValidationError(f"pairs must be integer (P, 2) indices, got {pairs!r}")
    if pr.shape[0] == 0:
        raise ValidationError("pairs is empty: the data need at least one channel (tx, rx)")
    if (pr < 0).any() or (pr >= n_sensors).any():
        raise ValidationError(f"pairs {pr.tolist()} index sensors outside 0..{n_sensors - 1}")
    return frozen(pr.astype(np.int64))


def _pair_index(pairs: np.ndarray, tx: int, rx: int) -> int:
    hit = np.nonzero((pairs[:, 0] == tx) & (pairs[:, 1] == rx))[0]
    if hit.size == 0:
        raise ValidationError(
            f"no channel with transmitter {tx} and receiver {rx}; pairs are {pairs.tolist()}"
        )
    return int(hit[0])


@dataclass(frozen=True, eq=False)
class FMCWData:
    """FMCW beat samples of several transmitter-receiver channels.

    Attributes
    ----------
    samples : ndarray, shape (frames, P, chirps, samples_per_chirp)
        Beat samples, complex for an I/Q receiver, real otherwise.
    waveform : FMCW
    pairs : ndarray of int, shape (P, 2)
        ``(transmitter, receiver)`` sensor indices of each channel.
    positions : ndarray, shape (S, 3)
        Sensor positions, metres.
    truth : object, optional
        What produced simulated data (the :class:`radarloc.simulation.Echoes`), else None.
    lost : ndarray of bool, shape (frames, P, chirps), optional
        Chirps a recording lost (zero-filled where a capture's packets went missing); the
        pipeline leaves them out. None when nothing was lost.
    chirp_interval : float, optional
        Seconds from one chirp of a channel to its next (the slow-time sampling interval
        that Doppler is measured in; a TDM-MIMO loop of ``T`` transmitters makes it ``T``
        chirp periods). None when unknown: no velocity is measured.
    chirp_offset : ndarray, shape (P,), optional
        Seconds from the start of a loop to each channel's chirp (its time-division slot);
        zeros by default (every channel chirps at once). Only with ``chirp_interval``.
    channel_gain : ndarray of complex, shape (P,), optional
        Calibration: the factor each channel's echo amplitudes are multiplied by to undo
        its gain and phase offset (TI's ``compRangeBiasAndRxChanPhase``,
        :func:`radarloc.array.calibrate_channels`); None: the channels match.
    range_bias : float
        Calibration: metres the radar's ranges read long (subtracted from them); 0 by
        default.
    """

    samples: np.ndarray
    waveform: FMCW
    pairs: np.ndarray
    positions: np.ndarray
    truth: Any = None
    lost: np.ndarray | None = None
    chirp_interval: float | None = None
    chirp_offset: np.ndarray | None = None
    channel_gain: np.ndarray | None = None
    range_bias: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.waveform, FMCW):
            raise ValidationError(f"waveform must be an FMCW, got {self.waveform!r}")
        x = _samples("samples", self.samples)
        w = self.waveform
        want = (w.chirps_per_frame, w.samples_per_chirp)
        if x.ndim != 4 or x.shape[2:] != want:
            raise ValidationError(
                f"samples must have shape (frames, P, {want[0]}, {want[1]}), got {x.shape}"
            )
        if (x.dtype.kind == "c") != w.complex_beat:
            raise ValidationError(
                f"samples dtype {x.dtype} does not match complex_beat={w.complex_beat}"
            )
        pos = _positions(self.positions)
        pr = _pairs(self.pairs, pos.shape[0])
        if pr.shape[0] != x.shape[1]:
            raise ValidationError(f"{pr.shape[0]} pairs for {x.shape[1]} channels in samples")
        if self.lost is not None:
            lost = np.asarray(self.lost)
            if lost.dtype != bool or lost.shape != x.shape[:3]:
                raise ValidationError(
                    f"lost must be boolean with shape {x.shape[:3]}, got {lost.dtype} {lost.shape}"
                )
            object.__setattr__(self, "lost", frozen(lost) if lost.any() else None)
        self._timing(pr.shape[0])
        self._calibration(pr.shape[0])
        object.__setattr__(self, "samples", frozen(x))
        object.__setattr__(self, "pairs", pr)
        object.__setattr__(self, "positions", frozen(pos))

    def _timing(self, p: int) -> None:
        """Check ``chirp_interval`` and ``chirp_offset`` (``p`` channels)."""
        if self.chirp_interval is None:
            if self.chirp_offset is not None:
                raise ValidationError("chirp_offset needs chirp_interval")
            return
        dt = check_range("chirp_interval", self.chirp_interval)
        w = self.waveform
        if dt < w.samples_per_chirp / w.sample_rate * (1 - 1e-12):
            raise ValidationError(
                f"chirp_interval={dt:g} s is shorter than the {w.samples_per_chirp} samples "
                f"of a chirp ({w.samples_per_chirp / w.sample_rate:g} s)"
            )
        off = np.zeros(p) if self.chirp_offset is None else np.asarray(self.chirp_offset)
        if off.dtype.kind not in "iuf" or off.shape != (p,):
            raise ValidationError(f"chirp_offset must be {p} numbers (s), got {off!r}")
        off = off.astype(float)
        if not (np.isfinite(off).all() and (off >= 0).all() and (off < dt).all()):
            raise ValidationError(
                f"chirp_offset must lie in [0, chirp_interval={dt:g} s), got {off.tolist()}"
            )
        object.__setattr__(self, "chirp_interval", dt)
        object.__setattr__(self, "chirp_offset", frozen(off))

    def _calibration(self, p: int) -> None:
        """Check ``channel_gain`` (``p`` channels) and ``range_bias``."""
        bias = self.range_bias
        if isinstance(bias, bool) or not isinstance(bias, (int, float, np.floating, np.integer)):
            raise ValidationError(f"range_bias={bias!r} must be a number of metres")
        if not (np.isfinite(bias) and abs(bias) <= 100.0):
            raise ValidationError(f"range_bias={bias!r} must be finite, within +-100 m")
        object.__setattr__(self, "range_bias", float(bias))
        if self.channel_gain is None:
            return
        g = np.asarray(self.channel_gain)
        if g.dtype.kind not in "iufc" or g.shape != (p,):
            raise ValidationError(f"channel_gain must be {p} complex numbers, got {g!r}")
        g = g.astype(complex)
        if not (np.isfinite(g).all() and (np.abs(g) > 0).all()):
            raise ValidationError(f"channel_gain must be finite and nonzero, got {g.tolist()}")
        object.__setattr__(self, "channel_gain", frozen(g))

    def __repr__(self) -> str:
        f, p, loops, n = self.samples.shape
        w = self.waveform
        lost = "" if self.lost is None else f", {int(self.lost.sum())} chirps lost"
        return (
            f"FMCWData({_n(f, 'frame')} x {_n(p, 'channel')} x {_n(loops, 'chirp')} x {n} "
            f"{'complex' if w.complex_beat else 'real'} samples; {w.carrier / 1e9:g} GHz, "
            f"{w.bandwidth / 1e9:g} GHz in {w.chirp_duration * 1e6:g} us, "
            f"{w.sample_rate / 1e6:g} Msps; {_n(self.positions.shape[0], 'antenna')}{lost})"
        )

    def channel(self, tx: int, rx: int) -> np.ndarray:
        """Samples of one channel, shape (frames, chirps, samples_per_chirp)."""
        return self.samples[:, _pair_index(self.pairs, tx, rx)]

    def integrated(self) -> np.ndarray:
        """Chirps averaged coherently (Laribi 2017 sums them), shape (frames, P, samples_per_chirp).

        Averaging ``M`` identical chirps raises the per-sample SNR by ``M`` (10 log10 M dB).
        """
        return self.samples.mean(axis=2)


@dataclass(frozen=True, eq=False)
class SweepData:
    """Stepped-frequency S-parameters of several channels (a VNA measurement).

    Attributes
    ----------
    s : ndarray of complex, shape (frames, P, points)
        ``S_rx,tx(f)`` of each channel: ``(i, i)`` a reflection ``S_ii``, ``(j, i)`` the
        transmission ``S_ij`` from port ``j`` to port ``i``.
    sweep : SteppedFrequency
    pairs : ndarray of int, shape (P, 2)
        ``(transmitter, receiver)`` port indices.
    positions : ndarray, shape (S, 3)
    truth : object, optional
    """

    s: np.ndarray
    sweep: SteppedFrequency
    pairs: np.ndarray
    positions: np.ndarray
    truth: Any = None

    def __post_init__(self) -> None:
        if not isinstance(self.sweep, SteppedFrequency):
            raise ValidationError(f"sweep must be a SteppedFrequency, got {self.sweep!r}")
        x = _samples("s", self.s, complex_only=True)
        if x.ndim != 3 or x.shape[-1] != self.sweep.points:
            raise ValidationError(
                f"s must be complex with shape (frames, P, {self.sweep.points}), "
                f"got {x.dtype} {x.shape}"
            )
        low, high, _ = RANGES["s_parameter"]
        big = np.abs(x) > high
        if big.any():
            at = np.argwhere(big)[0].tolist()
            raise ValidationError(
                f"s must be S-parameters, |S| <= {high:g} (120 dB of gain); s{at} = "
                f"{complex(x[tuple(at)])!r}"
            )
        pos = _positions(self.positions)
        pr = _pairs(self.pairs, pos.shape[0])
        if pr.shape[0] != x.shape[1]:
            raise ValidationError(f"{pr.shape[0]} pairs for {x.shape[1]} channels in s")
        object.__setattr__(self, "s", frozen(x))
        object.__setattr__(self, "pairs", pr)
        object.__setattr__(self, "positions", frozen(pos))

    def __repr__(self) -> str:
        f, p, n = self.s.shape
        sw = self.sweep
        return (
            f"SweepData({_n(f, 'frame')} x {_n(p, 'channel')} x {n} points; "
            f"{sw.start / 1e9:g}-{sw.stop / 1e9:g} GHz; {_n(self.positions.shape[0], 'port')})"
        )

    def sparam(self, receiver: int, transmitter: int) -> np.ndarray:
        """``S_receiver,transmitter`` (0-based ports), shape (frames, points)."""
        return self.s[:, _pair_index(self.pairs, transmitter, receiver)]
