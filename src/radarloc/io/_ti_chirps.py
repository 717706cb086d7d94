"""How a TI profile's chirps become virtual channels: TDM slots, BPM pairs, calibration.

The parts of :func:`radarloc.io.read_ti_config` that read the chirps the frame holds: which
transmitter each TDM slot is (or which two a BPM-coded pair carries), and which factor of
``compRangeBiasAndRxChanPhase`` each virtual channel takes, as TI's mmWave SDK reads them.
"""

from __future__ import annotations

from ..errors import ValidationError
from ._ti_parse import bits

#: Transmitters of each device family: the SDK's ``SYS_COMMON_NUM_TX_ANTENNAS``.
DEVICE_TX = {"xwr12xx": 3, "xwr14xx": 3, "xwr16xx": 2, "xwr18xx": 3, "xwr68xx": 3}
#: Receivers of every family (``SYS_COMMON_NUM_RX_CHANNEL``).
DEVICE_RX = 4


def bpm_pair(bpm, at_b: str, start: int, end: int, masks: list, wheres: list):
    """The ``bpmCfg`` chirp pair as slots of the loop, checked, or None.

    Chirps with two transmitters are read only as the pair ``bpmCfg`` codes (TI's binary
    phase modulation: the first chirp TXa+ TXb+, the second TXa+ TXb-); any other chirp
    transmits on one.
    """
    if bpm is not None:
        c0, c1 = bpm
        if c0 == c1 or not (start <= c0 <= end and start <= c1 <= end):
            raise ValidationError(
                f"{at_b}: bpmCfg chirps {c0} and {c1} must be two chirps of the frame "
                f"({start}..{end})"
            )
        m0, m1 = masks[c0 - start], masks[c1 - start]
        if m0 != m1 or len(bits(m0)) != 2:
            raise ValidationError(
                f"{at_b}: bpmCfg codes chirps {c0} and {c1}, whose txEnableMask are {m0} and "
                f"{m1}; BPM needs both chirps on the same two transmitters"
            )
    pair = () if bpm is None else (bpm[0] - start, bpm[1] - start)
    for k, (mask, where) in enumerate(zip(masks, wheres, strict=True)):
        if k in pair:
            continue
        if len(bits(mask)) != 1:
            why = "a chirp pair that bpmCfg codes" if bpm is None else "the bpmCfg pair"
            raise ValidationError(
                f"{where}: txEnableMask={mask}: a chirp transmits on one transmitter (TDM) or "
                f"is one of {why} (BPM); simultaneous transmission without the code "
                "(beamforming), or none, is not read"
            )
    return None if bpm is None else pair


def virtual_slots(masks: list, pair: tuple[int, int] | None) -> tuple[list, list]:
    """Each chirp slot's transmitter once decoded, and the slot its timing refers to.

    A TDM chirp is its transmitter's, at its own time. A BPM pair ``(c0, c1)`` (slots of the
    loop) decodes into its lower transmitter in slot ``c0`` and its higher in slot ``c1``,
    both at the time of ``c0`` (the decoder aligns the second chirp on the first).
    """
    tx = [bits(m)[0] for m in masks]
    slot = list(range(len(masks)))
    if pair is not None:
        c0, c1 = pair
        tx[c1] = bits(masks[c1])[1]
        slot[c1] = c0
    return tx, slot


def channel_factors(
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
