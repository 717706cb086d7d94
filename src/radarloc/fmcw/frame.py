"""One radar's view of one frame, and what every step of the FMCW stage reads from it.

:class:`RadarFrame` holds the data, the frame, the radar's channels, its position and height,
the frame's lost chirps, its range-Doppler detections and the chirp taper the averages use;
the functions here are the rules about the frame itself (which detections are the leakage's,
what the radar sees, how chirps are averaged).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..data import FMCWData

__all__ = ["RadarFrame", "LEAKAGE_CELLS", "detections", "in_view", "chirp_weights",
           "chirp_taper", "chirp_averages", "moves"]


@dataclass(frozen=True, eq=False)
class RadarFrame:
    """One radar's channels in one frame of ``data``.

    Attributes
    ----------
    data : FMCWData
    frame : int
    channel : int
        The (quasi-)monostatic channel the heights are found on.
    members : ndarray of int
        All the radar's channels (its virtual array).
    sensor : ndarray, shape (3,)
        The radar's position (the channel's midpoint), metres.
    sensor_height : float
        Its height above the ground, metres.
    lost : ndarray of bool, shape (P, chirps), or None
        The frame's lost chirps.
    det : MIMODetections or None
        Its range-Doppler detections (:func:`detections`; None: no chirp timing).
    weights : ndarray or None
        The taper of the channel's chirp average (:func:`chirp_weights`; None: the mean).
    """

    data: FMCWData
    frame: int
    channel: int
    members: np.ndarray
    sensor: np.ndarray
    sensor_height: float
    lost: np.ndarray | None
    det: object
    weights: np.ndarray | None

    @classmethod
    def of(cls, data: FMCWData, frame: int, channel: int, members, sensor, sensor_height: float,
           lost) -> RadarFrame:
        """The radar's frame with its detections and chirp taper."""
        det = detections(data, frame, members)
        kept = data.samples.shape[2] if lost is None else int((~lost[channel]).sum())
        return cls(data, frame, channel, np.asarray(members), np.asarray(sensor, float),
                   float(sensor_height), lost, det, chirp_weights(det, data, kept))

    def chirps(self) -> np.ndarray:
        """The channel's chirps the recording kept (chirps, N), tapered by :attr:`weights`."""
        x = self.data.samples[self.frame, self.channel]
        if self.lost is not None:  # chirps a recording lost are zeros, not measurements
            x = x[~self.lost[self.channel]]
        return x if self.weights is None else x * self.weights[:, None]


#: Range cells next to zero beat (and, for a complex beat, its wrap-around at the far end of
#: the range axis) hold the ADC's DC and the board's own leakage: no detection there is an
#: object (TI's firmware removes it with calibDcRangeSig).
LEAKAGE_CELLS = 2


def detections(data: FMCWData, frame: int, members):
    """:func:`~radarloc.array.mimo.detect_mimo` of a radar's channels, or None without timing.

    Detections within :data:`LEAKAGE_CELLS` range cells of zero beat are left out.
    """
    from ..array.mimo import detect_mimo

    if data.chirp_interval is None or data.waveform.chirps_per_frame < 2:
        return None
    det = detect_mimo(data, frame=frame, channels=members)
    cells = det.map.power.shape[-1]
    b = det.cell[:, 1]
    keep = b >= LEAKAGE_CELLS
    if data.waveform.complex_beat:
        keep &= b < cells - LEAKAGE_CELLS
    return det if keep.all() else det.take(keep)


def in_view(res, data: FMCWData) -> np.ndarray:
    """Which of the height finder's objects ``res`` lie where the radar sees (bool (T,)).

    Not within :data:`LEAKAGE_CELLS` range cells of zero beat, nor, for a complex beat,
    of the range axis' far end (where the leakage's negative beat wraps to) or past it: a
    fit of tones places echoes anywhere, the sampled beat does not tell ranges past it.
    """
    w = data.waveform
    edge = LEAKAGE_CELLS * w.range_resolution
    ok = np.asarray(res.direct) >= edge
    if w.complex_beat:
        ok &= np.asarray(res.direct) < w.max_range - edge
    return ok


def moves(data: FMCWData, velocity) -> np.ndarray:
    """Whether radial velocities (m/s) are half a Doppler bin or more (NaN: False).

    Such an echo turns its phase over the frame: it smears in a chirp average.
    """
    return np.abs(np.asarray(velocity, float)) >= _half_bin(data)


def _half_bin(data: FMCWData) -> float:
    """Half a Doppler bin, m/s."""
    w = data.waveform
    return w.wavelength / (4 * w.chirps_per_frame * data.chirp_interval)


def chirp_weights(det, data: FMCWData, chirps: int) -> np.ndarray | None:
    """Weights (mean 1) for averaging ``chirps`` chirps, or None for the plain mean.

    A mover's echo turns its phase from chirp to chirp; the plain mean leaks it into the
    average at the level of a rectangular window's sidelobes (-13 dB and slowly falling),
    where the height finder reads it as more echoes. With a mover in the frame (half a
    Doppler bin or more), a Hann taper over the chirps keeps its leakage 80 dB down at ten
    bins, for 1.8 dB of the static echoes' SNR.
    """
    if det is None or chirps < 3 or not moves(data, det.velocity).any():
        return None
    return chirp_taper(chirps)


def chirp_taper(chirps: int) -> np.ndarray:
    """The Hann taper over ``chirps`` chirps (no zero end points), mean 1."""
    w = np.hanning(chirps + 2)[1:-1]
    return w / w.mean()


def chirp_averages(fr: RadarFrame, chans) -> np.ndarray:
    """Each channel's chirp average (C, N) over the chirps it kept.

    The frame's ``weights`` (:func:`chirp_weights`, None: the plain mean) fall on the kept
    chirps of the first channel, as they did on those of the channel the heights came from.
    """
    data, frame, lost, weights = fr.data, fr.frame, fr.lost, fr.weights
    x = data.samples[frame, chans]  # (C, chirps, N)
    keep = np.ones(x.shape[:2]) if lost is None else (~lost[chans]).astype(float)
    if weights is not None:
        taper = np.zeros(x.shape[1])
        taper[np.nonzero(keep[0])[0][: len(weights)]] = weights
        keep = keep * taper[None, :]
    return np.einsum("cm,cmn->cn", keep / np.maximum(keep.sum(axis=1, keepdims=True), 1e-300), x)
