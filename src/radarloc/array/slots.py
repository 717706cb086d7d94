"""Which transmitter each TDM slot holds, read from a still echo's channels.

A recording that starts inside a chirp loop puts chirp ``K`` of the loop in the first slot:
every slot then holds the transmitter of the slot ``K`` later, the same in every loop, and
nothing in the samples' timing shows it. The array does: a strong still echo's channels are a
plane wave over the virtual array only with the transmitters where they are.
:func:`slot_rotation` compares how well the channels fit a plane wave with the slots as
recorded and with each rotation of them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ValidationError

__all__ = ["SlotRotation", "slot_rotation"]

#: Direction-cosine step of the plane-wave scan (a tenth of an 8-element row's beamwidth).
SCAN_STEP = 0.01


@dataclass(frozen=True)
class SlotRotation:
    """How well a still echo's channels fit a plane wave, for each rotation of the slots.

    Attributes
    ----------
    coherence : ndarray, shape (S,)
        For rotation ``r`` (slot ``s`` holding the transmitter recorded for slot
        ``(s + r) % S``): the largest ``|a^H e|^2 / (|a|^2 |e|^2)`` over plane waves ``e``,
        1 for a perfect fit.
    best : int
        The rotation that fits best.
    first_chirp : int
        Chirps to skip at the recording's start so that the slots are as recorded in the
        profile (``(S - best) % S``).
    range_bin : int
        The range cell of the echo used.
    """

    coherence: np.ndarray
    best: int
    first_chirp: int
    range_bin: int


def slot_rotation(
    samples: np.ndarray, tx: np.ndarray, rx: np.ndarray, wavelength: float,
    *, gain: np.ndarray | None = None, skip: int = 2,
) -> SlotRotation | None:
    """The TDM slot rotation that makes the strongest still echo a plane wave.

    Parameters
    ----------
    samples : ndarray, shape (S * R, L, N)
        One frame, channels ``slot * R + r``.
    tx, rx : ndarray, shape (S, 3) and (R, 3)
        The slots' transmitters (as the profile orders them) and the receivers, metres.
    wavelength : float
        Metres.
    gain : ndarray of complex, shape (S * R,), optional
        The channels' calibration factors (slot-major, as recorded).
    skip : int
        Range cells next to zero left out (the ADC's DC and the board's leakage).

    Returns
    -------
    SlotRotation or None
        None where the array cannot tell (fewer than two slots, antennas all at one place,
        or two slots with one transmitter).
    """
    x = np.asarray(samples)
    s, r = tx.shape[0], rx.shape[0]
    if x.ndim != 3 or x.shape[0] != s * r:
        raise ValidationError(f"samples of shape {x.shape}: expected ({s * r}, loops, samples)")
    if s < 2 or np.ptp(np.vstack([tx, rx]), axis=0).max() == 0:
        return None
    if len({tuple(t) for t in np.round(tx, 9)}) < s:
        return None
    still = x.mean(axis=1)  # (P, N): what does not move
    spec = np.fft.fft(still - still.mean(axis=-1, keepdims=True), axis=-1)
    n = spec.shape[-1]
    cells = n if np.iscomplexobj(x) else n // 2
    power = (np.abs(spec[:, :cells]) ** 2).sum(axis=0)
    if cells <= skip + 1:
        return None
    k = skip + int(np.argmax(power[skip:cells]))
    a = spec[:, k]
    if gain is not None:
        a = a * gain
    energy = float(np.vdot(a, a).real)
    if not energy > 0:
        return None  # no echo at all
    # plane waves over the virtual array: x (across) and z (up) direction cosines
    g = np.arange(-1.0, 1.0 + SCAN_STEP / 2, SCAN_STEP)
    u, w = np.meshgrid(g, g, indexing="ij")
    keep = u**2 + w**2 <= 1.0
    dirs = np.column_stack([u[keep], w[keep]])  # (D, 2)
    coh = np.empty(s)
    for rot in range(s):
        t = tx[(np.arange(s) + rot) % s]
        v = (t[:, None, [0, 2]] + rx[None, :, [0, 2]]).reshape(-1, 2)  # (P, 2)
        flat = np.ptp(v[:, 1]) == 0
        d = dirs[np.abs(dirs[:, 1]) < SCAN_STEP / 2] if flat else dirs
        e = np.exp(2j * np.pi / wavelength * (v @ d.T))  # (P, D)
        fit = np.abs(a.conj() @ e) ** 2 / (energy * v.shape[0])
        coh[rot] = float(fit.max())
    best = int(np.argmax(coh))
    return SlotRotation(coherence=coh, best=best, first_chirp=(s - best) % s, range_bin=k)
