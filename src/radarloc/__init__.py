"""radarloc: where is that object, how high is it, and is it real or a ghost.

Main entry points
-----------------
Geometry (:mod:`radarloc.geometry`)
    ``Circle``, ``Ellipse``, ``Hyperbola``, ``intersect``; the closed forms of paper 000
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
