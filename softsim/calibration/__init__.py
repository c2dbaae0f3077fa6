"""Calibration: fit a model's material parameters to measured marker positions.

- :mod:`.stress_sensitivity`: ∂(elastic force)/∂(μ, λ, E, ν) per region, analytic;
- :mod:`.equilibrium_sensitivity`: d(equilibrium)/d(parameter) by the implicit function theorem
  (:class:`EquilibriumSensitivity`: one factorisation, forward and adjoint solves);
- :mod:`.parameters`: the fitted values (:class:`MaterialParameter`) and their positive coordinates;
- :mod:`.measurements`: the marker CSV format;
- :mod:`.setups`: what a fit needs of a robot (:class:`CalibrationSetup`), the finger's (the
  inchworm's is an application: :mod:`softsim.apps.inchworm.calibration_setup`);
- :mod:`.fit`: Levenberg–Marquardt with the analytic Jacobian, residuals and uncertainty.

(:mod:`softsim.apps.experiment.calibration` is unrelated: it times a data collection.)
"""
from .equilibrium_sensitivity import EquilibriumSensitivity
from .fit import CalibrationResult, calibrate, synthesize
from .measurements import MeasurementFileError, Measurements, read_marker_file, read_measurements
from .parameters import MaterialParameter, parse_parameter, set_parameters
from .setups import CalibrationSetup, finger_setup
from .stress_sensitivity import density_force_derivative, lame_force_derivatives, material_force_derivatives

__all__ = ["EquilibriumSensitivity", "MaterialParameter", "parse_parameter", "set_parameters", "CalibrationResult",
           "calibrate", "synthesize", "MeasurementFileError", "Measurements", "read_marker_file", "read_measurements",
           "CalibrationSetup", "finger_setup", "density_force_derivative", "lame_force_derivatives",
           "material_force_derivatives"]
