"""Where a DCA1000 capture's antennas are: a board's table, a layout file, or positions.

The capture holds no geometry; :func:`radarloc.io.open_dca1000` takes it from a board of
:data:`radarloc.array.BOARDS` (checked against the profile's device family), a layout file
or explicit positions, with the board's turned feeds as part of the calibration.
"""

from __future__ import annotations

import numpy as np

from .._validation import as_positions
from ..errors import ValidationError
from .ti_config import DCA1000_DEVICES

__all__ = ["positions", "check_board", "rx_sign"]


def positions(config, board, tx_positions, rx_positions, n_tx, n_rx, wavelength, origin):
    """The transmitters' (TDM slot order) and receivers' positions, (T, 3) and (R, 3), m."""
    from ..array import Board
    from ..array import board as get_board

    if tx_positions is not None or rx_positions is not None:
        if tx_positions is None or rx_positions is None:
            raise ValidationError("give both tx_positions and rx_positions, or a board")
        tx = as_positions("tx_positions", tx_positions, dims=(3,)).reshape(-1, 3)
        rx = as_positions("rx_positions", rx_positions, dims=(3,)).reshape(-1, 3)
        if config is not None and (tx.shape[0], rx.shape[0]) != (n_tx, n_rx):
            raise ValidationError(
                f"{tx.shape[0]} tx and {rx.shape[0]} rx positions, but the configuration has "
                f"{n_tx} chirps a loop and {n_rx} receivers"
            )
        return tx, rx
    o = np.asarray(origin, float).reshape(3)
    if board is None:  # the aperture (millimetres) is below what a range or height resolves
        return np.tile(o, (n_tx, 1)), np.tile(o, (n_rx, 1))
    b = board if isinstance(board, Board) else get_board(board)
    if config is not None:
        return b.positions(wavelength, tx=config.chirp_tx, rx=config.rx, origin=o)
    return b.positions(wavelength, tx=tuple(range(n_tx)), rx=tuple(range(n_rx)), origin=o)


def check_board(board, config, device: str) -> None:
    """A board of another device family than the capture's is an error, not a guess."""
    from ..array import BOARDS, Board
    from ..array import board as get_board

    if board is None:
        return
    b = board if isinstance(board, Board) else get_board(board)
    if BOARDS.get(b.name) is not b:
        return  # a layout file's device is a default unless it says one
    fam = config.device if config is not None and config.device is not None else None
    if fam is not None and fam != b.device:
        raise ValidationError(f"board {b.name} is an {b.device} board; the capture's is {fam}")
    if DCA1000_DEVICES[b.device] != DCA1000_DEVICES[device]:
        what = "a profile" if config is not None else "a capture"
        raise ValidationError(
            f"board {b.name} ({b.device}) streams {DCA1000_DEVICES[b.device]} lanes; "
            f"{what} with the {DCA1000_DEVICES[device]} layout ({device}) cannot come from it"
        )


def rx_sign(board, config, n_rx: int) -> np.ndarray | None:
    """The board's receiver feed signs for the capture's receivers, None where all are +1.

    A receiver whose feed is turned by 180 degrees (IWR6843AOP: RX2, RX4) sees every echo
    with the opposite sign: angles need it undone. A profile whose
    ``compRangeBiasAndRxChanPhase`` is not all ones (a measured calibration, or TI's
    out-of-box AOP profiles, which write the feeds' signs there) already undoes it.
    """
    from ..array import Board
    from ..array import board as get_board

    if board is None:
        return None
    b = board if isinstance(board, Board) else get_board(board)
    if config is not None and any(g != 1 for g in config.channel_factors):
        # a measured calibration (TI's measureRangeBiasAndRxChanPhase, radarloc calibrate)
        # or a profile's own sign table already holds the turned feeds: not turned twice
        return None
    pick = list(config.rx) if config is not None else list(range(n_rx))
    sign = np.asarray(b.rx_sign, float)[pick]
    return None if (sign == 1).all() else sign
