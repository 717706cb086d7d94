"""Accuracy analysis: resolution, detection SNR, Cramer-Rao bounds, error propagation, GDOP.

References
----------
.. [Shishanov2019] A. Shishanov, D. Bystrov, E. Hoare, A. Stove, M. Gashinova,
   M. Cherniakov, N. Tran, P. Clarke, "Height-finding for automotive THz radars,"
   IEEE Trans. Intell. Transp. Syst. 20(3), 2019. doi:10.1109/TITS.2018.2845542
.. [Rabe2009] H. Rabe, E. Denicke, G. Armbrecht, T. Musch, I. Rolfes, "Considerations on
   radar localization in multi-target environments," Adv. Radio Sci. 7, 2009.
"""

from .ambiguity import ambiguity_area
from .crlb import crb_direction, crb_frequency, crb_tones, crb_velocity
from .detection import (
    detection_probability,
    detection_snr,
    radar_snr,
    range_std,
    rms_bandwidth,
    toa_std,
)
from .gdop import gdop, gdop_map
from .propagation import (
    measurement_covariance,
    method_covariance,
    method_jacobian,
    multilateration_covariance,
    paper_sensors,
    position_rmse,
    propagate,
    rmse_vs_baseline,
    rmse_vs_cross_range,
)
from .resolution import height_resolution, range_resolution

__all__ = [
    "ambiguity_area",
    "crb_frequency",
    "crb_tones",
    "crb_velocity",
    "crb_direction",
    "detection_probability",
    "detection_snr",
    "radar_snr",
    "range_std",
    "rms_bandwidth",
    "toa_std",
    "gdop",
    "gdop_map",
    "measurement_covariance",
    "method_covariance",
    "method_jacobian",
    "multilateration_covariance",
    "paper_sensors",
    "position_rmse",
    "propagate",
    "rmse_vs_baseline",
    "rmse_vs_cross_range",
    "height_resolution",
    "range_resolution",
]
