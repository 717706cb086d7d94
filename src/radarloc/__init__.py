"""radarloc: where is that object, how high is it, and is it real or a ghost.

Main entry points
-----------------
Geometry (:mod:`radarloc.geometry`)
    ``Circle``, ``Ellipse``, ``Hyperbola``, ``intersect``; the closed forms of Shishanov 2019
    ``two_circles``, ``circle_hyperbola``, ``circle_ellipse``, ``two_hyperbolas``;
    ``MeasurementModel`` and ``multilaterate`` (weighted least squares over any mix of
    monostatic, bistatic and difference measurements, 2-D or 3-D).
Signals (:mod:`radarloc.waveform`, :mod:`radarloc.simulation`, :mod:`radarloc.spectral`)
    ``FMCW``, ``SteppedFrequency``; ``Scene``, ``Sensor``, ``Scatterers``, ``GroundPlane``,
    ``fmcw_beat``, ``sweep_sparameters``; the estimator registry ``ESTIMATORS`` (``fft``,
    ``relax``, ``matrix_pencil``, ``esprit``, ``prony``), ``estimate_order``, ``cfar``,
    ``beat_ranges``, ``sweep_delays``.
Accuracy (:mod:`radarloc.analysis`)
    ``range_resolution``, ``height_resolution``, ``detection_snr``,
    ``detection_probability``, ``range_std``, ``method_covariance``,
    ``multilateration_covariance``, ``rmse_vs_baseline``, ``rmse_vs_cross_range``,
    ``ambiguity_area``, ``gdop_map``, ``crb_frequency``, ``crb_tones``.

Units are SI throughout the core (metres, seconds, hertz, radians).

References
----------
.. [Shishanov2019] A. Shishanov, D. Bystrov, E. Hoare, A. Stove, M. Gashinova,
   M. Cherniakov, N. Tran, P. Clarke, "Height-finding for automotive THz radars,"
   IEEE Trans. Intell. Transp. Syst. 20(3), 2019. doi:10.1109/TITS.2018.2845542
.. [Laribi2017] A. Laribi, M. Hahn, J. Dickmann, C. Waldschmidt, "A novel target-height
   estimation approach using radar-wave multipath propagation for automotive
   applications," Adv. Radio Sci. 15, 2017.
.. [Rabe2009] H. Rabe, E. Denicke, G. Armbrecht, T. Musch, I. Rolfes, "Considerations on
   radar localization in multi-target environments," Adv. Radio Sci. 7, 2009.
"""

from .errors import (
    ConvergenceWarning,
    DegenerateGeometryError,
    RadarlocError,
    RadarlocWarning,
    ValidationError,
)

__version__ = "0.1.0"

__all__ = [
    "__version__",
    "RadarlocError",
    "ValidationError",
    "DegenerateGeometryError",
    "RadarlocWarning",
    "ConvergenceWarning",
]
