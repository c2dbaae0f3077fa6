"""Calibration: fit a model's material parameters to measured marker positions.

- the derivatives come from :mod:`softsim.sensitivity` (:func:`~softsim.sensitivity.equilibrium_kkt`
  for d(equilibrium)/d(parameter), :func:`~softsim.sensitivity.material_gradient` for ∂r/∂(E, ν));
- :mod:`.parameters`: the fitted values (:class:`MaterialParameter`) and their positive coordinates;
- :mod:`.measurements`: the marker CSV format;
- :mod:`.setups`: what a fit needs of a robot (:class:`CalibrationSetup`), the finger's (the
  inchworm's is an application: :mod:`softsim.apps.inchworm.calibration_setup`);
- :mod:`.fit`: Levenberg–Marquardt with the analytic Jacobian, residuals and uncertainty.

(:mod:`softsim.apps.experiment.calibration` is unrelated: it times a data collection.)
"""
from .fit import CalibrationResult, calibrate, synthesize
from .measurements import MeasurementFileError, Measurements, read_marker_file, read_measurements
from .parameters import MaterialParameter, parse_parameter, set_parameters
from .setups import CalibrationSetup, finger_setup

__all__ = ["MaterialParameter", "parse_parameter", "set_parameters", "CalibrationResult",
           "calibrate", "synthesize", "MeasurementFileError", "Measurements", "read_marker_file", "read_measurements",
           "CalibrationSetup", "finger_setup"]
