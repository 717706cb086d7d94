"""Channel calibration of a MIMO radar from a corner reflector at a known place.

Each virtual channel has its own gain and phase (feed lines, the transmitters' and
receivers' front ends), and the range reads long by a fixed bias (the delay inside the
chip). A strong point reflector at a known range and direction shows both: its channel
amplitudes should be the array's steering vector, its range the one measured with a tape.
:func:`calibrate_channels` measures the factors that make them so, in the form TI's mmWave
SDK takes (``compRangeBiasAndRxChanPhase``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from ..data import FMCWData
from ..errors import ValidationError
from ..results import short_repr
from .mimo import detect_mimo

__all__ = ["ChannelCalibration", "calibrate_channels"]


@dataclass(frozen=True, eq=False)
class ChannelCalibration:
    """Calibration factors of a radar's virtual channels.

    Attributes
    ----------
    range_bias : float
        Metres the radar's ranges read long (measured minus true).
    gain : ndarray of complex, shape (P,)
        The factor each channel's amplitudes are multiplied by, largest magnitude 1 (TI's
        Q15 fractions): ``FMCWData.channel_gain``.
    phase_std : ndarray, shape (P,)
        Spread (radians) of each channel's phase correction over the frames used.
    frames : int
        Frames the reflector was found in.
    snr_db : float
        Median SNR of the reflector's echo, dB.
    """

    range_bias: float
    gain: np.ndarray
    phase_std: np.ndarray
    frames: int
    snr_db: float

    def ti_command(
        self, *, tx: tuple[int, ...] | None = None, rx: tuple[int, ...] | None = None,
        device_tx: int = 3,
    ) -> str:
        """The mmWave SDK profile line that applies this calibration.

        Parameters
        ----------
        tx, rx : tuple of int, optional
            The transmitter of each TDM slot and the receivers (0-based), in the channels'
            order (``TIConfig.chirp_tx`` and ``TIConfig.rx``). With them the line is TI's
            table: a factor for every pair ``tx * 4 + rx`` of a device with ``device_tx``
            transmitters and 4 receivers (pairs not measured get 1), which the SDK's CLI
            requires; without them, one factor per channel in the channels' order (read
            back by :func:`radarloc.io.read_ti_config`, refused by TI's firmware).
        device_tx : int
            Transmitters of the device (2 on xwr16xx, 3 on xwr14xx/18xx/68xx).
        """
        gain = list(self.gain)
        if tx is not None and rx is not None:
            if len(tx) * len(rx) != len(gain) or max(tx) >= device_tx or max(rx) >= 4:
                raise ValidationError(
                    f"tx={tx}, rx={rx}: {len(tx)} x {len(rx)} channels of a device with "
                    f"{device_tx} TX x 4 RX, but the calibration has {len(gain)} channels"
                )
            table = [1.0 + 0j] * (device_tx * 4)
            for k, (t, r) in reversed(list(enumerate((t, r) for t in tx for r in rx))):
                table[t * 4 + r] = gain[k]  # a transmitter used twice keeps its first slot's
            gain = table
        parts = " ".join(f"{g.real:.5f} {g.imag:.5f}" for g in gain)
        return f"compRangeBiasAndRxChanPhase {self.range_bias:.5f} {parts}"


ChannelCalibration.__repr__ = short_repr  # type: ignore[method-assign]


def calibrate_channels(
    frames: FMCWData | Iterable[FMCWData],
    *,
    target_range: float,
    target_u: float = 0.0,
    search: float = 0.5,
) -> ChannelCalibration:
    """Channel factors and range bias from frames of a reflector at a known place.

    Parameters
    ----------
    frames : FMCWData or iterable of FMCWData
        The radar's frames (every frame of each); any calibration they carry is ignored.
    target_range : float
        The reflector's true range from the radar, metres.
    target_u : float
        Its direction cosine along the array row (``sin`` of its azimuth; 0 at boresight).
    search : float
        The reflector is the strongest echo within this many metres of ``target_range``.

    Returns
    -------
    ChannelCalibration

    Raises
    ------
    ValidationError
        No frame has an echo within ``search`` of ``target_range``.

    Notes
    -----
    In each frame the reflector's channel amplitudes ``a_c`` (Doppler and TDM-slot phases
    removed, :func:`~radarloc.array.mimo.detect_mimo`) are compared with the phases of its
    two-way paths ``s_c = exp(j k (|p - p_t| + |p - p_r|))`` from the place ``p`` given
    (``target_range`` from the array's phase centre in the direction ``target_u``), near
    field included; the factors
    ``s_c / a_c``, referred to channel 0, are averaged over the frames and scaled to a largest
    magnitude of 1. The range bias is the mean measured range less ``target_range``.
    """
    if not (np.isfinite(target_range) and 0 < target_range < 1e4):
        raise ValidationError(f"target_range={target_range!r} must be a range in metres")
    if not (np.isfinite(target_u) and -1 <= target_u <= 1):
        raise ValidationError(f"target_u={target_u!r} must be a direction cosine in [-1, 1]")
    if not (np.isfinite(search) and search > 0):
        raise ValidationError(f"search={search!r} must be > 0 m")
    batches = [frames] if isinstance(frames, FMCWData) else frames
    ratios, ranges, snrs, steer = [], [], [], None
    for data in batches:
        if not isinstance(data, FMCWData):
            raise ValidationError(f"frames must be FMCWData, got {type(data).__name__}")
        raw = dataclasses.replace(data, channel_gain=None, range_bias=0.0)
        if steer is None:
            k = 2 * np.pi / data.waveform.phase_wavelength()
            pt, pr = data.positions[data.pairs[:, 0]], data.positions[data.pairs[:, 1]]
            # the reflector where it is (not in the far field): its two-way path to each
            # channel, from the array's phase centre at target_range in the direction u
            d = np.array([target_u, np.sqrt(1 - target_u**2), 0.0])
            p = (pt + pr).mean(axis=0) / 2 + target_range * d
            path = np.linalg.norm(p - pt, axis=-1) + np.linalg.norm(p - pr, axis=-1)
            steer = np.exp(1j * k * (path - path[0]))  # the beat's phase: +2 pi f tau
        for f in range(data.samples.shape[0]):
            det = detect_mimo(raw, frame=f)
            near = np.nonzero(np.abs(det.range - target_range) <= search)[0]
            if not near.size:
                continue
            j = near[np.argmax(det.snr_db[near])]
            a = det.amplitudes[j]
            if not (np.abs(a) > 0).all():
                continue
            r = steer / a
            ratios.append(r / r[0])
            ranges.append(det.range[j])
            snrs.append(det.snr_db[j])
    if not ratios:
        raise ValidationError(
            f"no echo within {search:g} m of target_range={target_range:g} m in any frame"
        )
    r = np.array(ratios)
    mean = r.mean(axis=0)
    gain = mean / np.abs(mean).max()
    spread = np.angle(r / mean).std(axis=0)
    return ChannelCalibration(
        range_bias=float(np.mean(ranges) - target_range),
        gain=gain,
        phase_std=spread,
        frames=len(ratios),
        snr_db=float(np.median(snrs)),
    )
