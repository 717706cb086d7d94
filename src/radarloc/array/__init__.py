"""Antenna arrays of real radars: the boards' layouts as data, one MIMO radar's frame.

- :mod:`~radarloc.array.boards`: antenna positions of TI evaluation boards;
- :mod:`~radarloc.array.doppler`: range-Doppler maps per virtual channel, TDM phases;
- :mod:`~radarloc.array.mimo`: range, radial velocity and direction of every echo;
- :mod:`~radarloc.array.angle`: direction from a virtual row (beamforming);
- :mod:`~radarloc.array.calibration`: channel factors and range bias from a reflector;
- :mod:`~radarloc.array.bpm`: per-transmitter channels of BPM-coded chirp pairs;
- :mod:`~radarloc.array.slots`: which transmitter each TDM slot holds, from a still echo.
"""

from .angle import AzimuthResult, azimuth
from .boards import BOARDS, Board, board
from .bpm import decode_bpm
from .calibration import ChannelCalibration, calibrate_channels
from .doppler import RangeDopplerMap, range_doppler, tdm_compensate, velocity_axis
from .mimo import ANGLE_METHODS, MIMODetections, detect_mimo
from .slots import SlotRotation, slot_rotation

__all__ = [
    "BOARDS",
    "Board",
    "board",
    "AzimuthResult",
    "azimuth",
    "RangeDopplerMap",
    "range_doppler",
    "tdm_compensate",
    "velocity_axis",
    "MIMODetections",
    "detect_mimo",
    "ANGLE_METHODS",
    "ChannelCalibration",
    "calibrate_channels",
    "decode_bpm",
    "SlotRotation",
    "slot_rotation",
]
