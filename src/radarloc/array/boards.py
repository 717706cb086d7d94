"""Transmit and receive antenna positions of common TI mmWave evaluation boards.

A radar's configuration says which antennas are on, not where they are. The positions here are
in half-wavelengths (at the board's design frequency) in the board's plane, ``(x, z)``: ``x``
along the receive row, ``z`` up, the signs of TI's virtual-antenna tables (``antGeometry0`` /
``antGeometry1`` of the mmWave industrial toolbox configurations, where ``antPhaseRot`` also
gives each receiver's feed sign). TI's tables list the virtual antennas (``tx + rx``),
transmitter-major, relative to an arbitrary origin; they are split here into receivers and
transmitters with transmitter 1 at the origin and level with the receivers, as the boards'
user guides describe them (one transmitter raised half a wavelength), and a test rebuilds
TI's tables from them up to that constant. Angles depend on ``tx + rx`` alone; multipath
heights depend on each antenna's own height, so where that matters and the board is not one
of these, give a layout file.

Boards not listed (AWR2944EVM and AWR1843AOP among them) need a layout file: see
:func:`radarloc.io.load_layout`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import frozen
from ..errors import ValidationError
from ..results import short_repr

__all__ = ["Board", "BOARDS", "board"]


@dataclass(frozen=True, eq=False)
class Board:
    """An evaluation board's antennas.

    Attributes
    ----------
    name : str
    device : str
        Device family (DCA1000 lane layout), e.g. ``'xwr68xx'``.
    tx, rx : ndarray, shape (T, 2) and (R, 2)
        ``(x, z)`` positions in half-wavelengths, TX1.. and RX1.. in order.
    rx_sign : ndarray, shape (R,)
        +1 or -1: receivers whose feed is rotated by 180 degrees carry -1.
    source : str
        Where the numbers come from.
    unit : float or None
        Metres per unit of ``tx`` and ``rx``; None (the tables): half a wavelength of the
        waveform the positions are asked for.
    """

    name: str
    device: str
    tx: np.ndarray
    rx: np.ndarray
    rx_sign: np.ndarray
    source: str
    unit: float | None = None

    def positions(
        self, wavelength: float, *, tx: tuple[int, ...] | None = None,
        rx: tuple[int, ...] | None = None, origin: object = (0.0, 0.0, 0.0),
    ) -> tuple[np.ndarray, np.ndarray]:
        """Positions in metres, ``(x, y, z)`` with ``y`` the boresight, of chosen antennas.

        ``tx`` and ``rx`` are 0-based antenna indices (a TDM chirp order may repeat one);
        ``origin`` is where TX1's phase centre sits (e.g. ``(0, 0, mounting height)``).
        """
        if not (np.isfinite(wavelength) and 1e-4 <= wavelength <= 0.3):
            raise ValidationError(f"wavelength={wavelength!r} m is not a radar's (0.1 mm-30 cm)")
        o = np.asarray(origin, float).reshape(3)
        out = []
        for name, table, pick in (("tx", self.tx, tx), ("rx", self.rx, rx)):
            idx = range(len(table)) if pick is None else pick
            bad = [i for i in idx if not 0 <= i < len(table)]
            if bad:
                raise ValidationError(
                    f"{self.name} has {len(table)} {name} antennas; {name} {bad} is not one"
                )
            xz = table[list(idx)] * (wavelength / 2 if self.unit is None else self.unit)
            out.append(o + np.column_stack([xz[:, 0], np.zeros(len(xz)), xz[:, 1]]))
        return out[0], out[1]

    def virtual(self) -> np.ndarray:
        """Virtual antennas ``tx + rx`` (in the table's unit), shape (T * R, 2), TX-major."""
        return (self.tx[:, None, :] + self.rx[None, :, :]).reshape(-1, 2)


def _board(name, device, tx, rx, rx_sign, source) -> Board:
    return Board(
        name, device, frozen(np.asarray(tx, float)), frozen(np.asarray(rx, float)),
        frozen(np.asarray(rx_sign, float)), source,
    )


_ISK_SOURCE = (
    "TI mmWave industrial toolbox, 3D people tracking, IWR6843ISK configuration: antGeometry0 "
    "0 -1 -2 -3 -2 -3 -4 -5 -4 -5 -6 -7, antGeometry1 -1 -1 -1 -1 0 0 0 0 -1 -1 -1 -1, "
    "antPhaseRot all 1; IWR6843 EVM user guides: TX1-TX2 one wavelength in azimuth and half "
    "a wavelength in elevation, TX1-TX3 two wavelengths, RX half a wavelength apart"
)

_XWR14_SOURCE = (
    "TI mmWave SDK 2.x xwr14xx mmw demo (MmwDemo_parseProfileAndChirpConfig): TX1 and TX3 "
    "form the azimuth row (numTxAntAzim), TX2 the elevation row (validProfileHasElevation); "
    "the antenna board is the one AWR1843BOOST took over: TX1-TX3 two wavelengths apart in "
    "azimuth, TX2 one wavelength from TX1 and half a wavelength higher, RX half a "
    "wavelength apart; OpenRadar's IWR1443 frames (TX1, TX3 x RX1-4) as one 8-element row"
)
_XWR16_SOURCE = (
    "TI mmWave SDK xwr16xx mmw demo: two transmitters, both in azimuth, 8 virtual antennas "
    "in one row (numVirtualAntAzim = 2 x 4); TX1-TX2 two wavelengths apart, RX half a "
    "wavelength apart (virtual order TX1 RX1-4 then TX2 RX1-4, as the xwr package's "
    "AWR1642Boost array reads it)"
)

#: The boards radarloc knows, by upper-case name.
BOARDS: dict[str, Board] = {
    b.name: b
    for b in (
        _board("IWR6843ISK", "xwr68xx", [[0, 0], [-2, 1], [-4, 0]],
               [[0, 0], [-1, 0], [-2, 0], [-3, 0]], [1, 1, 1, 1], _ISK_SOURCE),
        _board("AWR1843BOOST", "xwr18xx", [[0, 0], [-2, 1], [-4, 0]],
               [[0, 0], [-1, 0], [-2, 0], [-3, 0]], [1, 1, 1, 1],
               "AWR1843BOOST user guide: TX1 and TX3 two wavelengths apart in azimuth, TX2 "
               "one wavelength from TX1 and half a wavelength higher, RX half a wavelength "
               "apart (the IWR6843ISK's layout, in TI's table convention)"),
        _board("IWR1843BOOST", "xwr18xx", [[0, 0], [-2, 1], [-4, 0]],
               [[0, 0], [-1, 0], [-2, 0], [-3, 0]], [1, 1, 1, 1],
               "as AWR1843BOOST (the same antenna board)"),
        _board("IWR1443BOOST", "xwr14xx", [[0, 0], [-2, 1], [-4, 0]],
               [[0, 0], [-1, 0], [-2, 0], [-3, 0]], [1, 1, 1, 1], _XWR14_SOURCE),
        _board("AWR1443BOOST", "xwr14xx", [[0, 0], [-2, 1], [-4, 0]],
               [[0, 0], [-1, 0], [-2, 0], [-3, 0]], [1, 1, 1, 1],
               "as IWR1443BOOST (the same antenna board)"),
        _board("IWR1642BOOST", "xwr16xx", [[0, 0], [-4, 0]],
               [[0, 0], [-1, 0], [-2, 0], [-3, 0]], [1, 1, 1, 1], _XWR16_SOURCE),
        _board("AWR1642BOOST", "xwr16xx", [[0, 0], [-4, 0]],
               [[0, 0], [-1, 0], [-2, 0], [-3, 0]], [1, 1, 1, 1],
               "as IWR1642BOOST (the same antenna board)"),
        _board("IWR6843AOP", "xwr68xx", [[0, 0], [-2, -2], [0, -2]],
               [[-1, -1], [-1, 0], [0, -1], [0, 0]], [1, -1, 1, -1],
               "TI mmWave industrial toolbox, 3D people tracking, IWR6843AOP configuration: "
               "antGeometry0 -1 -1 0 0 -3 -3 -2 -2 -1 -1 0 0, antGeometry1 -1 0 -1 0 -3 -2 -3 "
               "-2 -3 -2 -3 -2, antPhaseRot 1 -1 1 -1 1 -1 1 -1 1 -1 1 -1 (the split of these "
               "sums into transmitters and receivers is this table's: TI does not give it)"),
    )
}


def board(name: object) -> Board:
    """The :class:`Board` called ``name`` (case-insensitive), or a ValidationError listing them."""
    key = str(name).strip().upper()
    if key not in BOARDS:
        raise ValidationError(f"board={name!r}; expected one of {sorted(BOARDS)}")
    return BOARDS[key]


# results show their arrays by shape (a frame's arrays would fill the screen)
Board.__repr__ = short_repr  # type: ignore[method-assign]
