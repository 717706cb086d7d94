"""Binary phase modulation (BPM) MIMO: two transmitters at once, told apart by their code.

TI's mmWave devices can transmit a chirp pair on two transmitters together, the second chirp
with the second transmitter's phase turned by 180 degrees (``bpmCfg``: chirp ``c0`` is
``TXa+ TXb+``, chirp ``c1`` is ``TXa+ TXb-``). Every echo then arrives twice as strong as with
one transmitter a chirp, and the pair's sum and difference give each transmitter's channel:
``a = (s0 + s1) / 2``, ``b = (s0 - s1) / 2`` (a Hadamard code of order 2).

A moving echo turns its phase between the two chirps; the difference would then leak one
transmitter into the other. The second chirp is first moved onto the first chirp's time: in
the Doppler domain its bin ``k`` (of ``L`` loops, signed) is turned by
``exp(-2j pi k d / (L S))``, ``d`` the chirps between the pair and ``S`` the chirps of a
loop, as TI's demo compensates the "pong" chirp before it decodes (mmWave SDK, xwr16xx mmw
demo, ``dss_data_path.c``: "First do doppler compensation on Pong samples. Then do BPM
decoding in place: A=S1+S2 (PING), B=S1-S2 (PONG)"). Echoes whose Doppler aliases past the
loop's unambiguous band are turned by the wrong multiple of ``2 pi d / S`` and their
transmitters swap, as on TI's firmware.
"""

from __future__ import annotations

import numpy as np

from ..errors import ValidationError

__all__ = ["decode_bpm"]


def decode_bpm(
    samples: np.ndarray,
    *,
    pair: tuple[int, int],
    receivers: int,
    slots: int,
    lost: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Per-transmitter channels of a BPM-coded chirp pair, aligned on the first chirp's time.

    Parameters
    ----------
    samples : ndarray, shape (..., slots * receivers, L, N)
        Channels ``slot * receivers + r`` in the order they were recorded (chirp slot of the
        loop, then receiver), ``L`` chirp loops of ``N`` samples.
    pair : tuple of int
        The coded slots ``(c0, c1)``: ``c0`` transmits ``TXa+ TXb+``, ``c1`` ``TXa+ TXb-``.
    receivers, slots : int
        Receivers and chirp slots of a loop.
    lost : ndarray of bool, shape (..., slots * receivers, L), optional
        Chirps the recording lost (zeros in ``samples``).

    Returns
    -------
    samples : ndarray, same shape
        Slot ``c0`` holds TXa's channels and slot ``c1`` TXb's, both at ``c0``'s time; the
        other slots are unchanged (a new array).
    lost : ndarray or None
        A chirp of the pair lost in either chirp is lost in both decoded channels (its
        zeros also spread, weakly, into the neighbouring loops through the alignment).

    Examples
    --------
    >>> import numpy as np
    >>> a, b = np.ones((1, 8, 4)), 2 * np.ones((1, 8, 4))   # TXa's and TXb's echoes
    >>> x = np.concatenate([a + b, a - b])                  # slots 0 and 1, one receiver
    >>> y, _ = decode_bpm(x.astype(complex), pair=(0, 1), receivers=1, slots=2)
    >>> float(y[0].real.max()), float(y[1].real.max())
    (1.0, 2.0)
    """
    x = np.asarray(samples)
    c0, c1 = pair
    if not (0 <= c0 < slots and 0 <= c1 < slots and c0 != c1):
        raise ValidationError(f"pair={pair}: two different slots of {slots} are coded")
    if x.ndim < 3 or x.shape[-3] != slots * receivers:
        raise ValidationError(
            f"samples of shape {x.shape}: expected (..., {slots} slots x {receivers} "
            "receivers, loops, samples)"
        )
    loops = x.shape[-2]
    a, b = (slice(c * receivers, (c + 1) * receivers) for c in (c0, c1))  # the two slots
    s0, s1 = x[..., a, :, :], x[..., b, :, :]
    # move the second chirp onto the first chirp's time: a delay of (c1 - c0) / slots loops
    k = np.fft.fftfreq(loops, 1.0 / loops)  # signed Doppler bins
    turn = np.exp(-2j * np.pi * k * (c1 - c0) / (loops * slots))
    s1 = np.fft.ifft(np.fft.fft(s1, axis=-2) * turn[:, None], axis=-2)
    if np.isrealobj(x):  # a real ADC's chirps stay real (the delay of a real sequence)
        s1 = s1.real
    out = np.array(x, dtype=np.result_type(x.dtype, s1.dtype), copy=True)
    out[..., a, :, :] = (s0 + s1) / 2
    out[..., b, :, :] = (s0 - s1) / 2
    if lost is None:
        return out, None
    lost = np.array(lost, dtype=bool, copy=True)
    lost[..., a, :] = lost[..., b, :] = lost[..., a, :] | lost[..., b, :]
    return out, lost
