"""Calibration: fit a model's material parameters to measured marker positions.

- :mod:`.stress_sensitivity`: ∂(elastic force)/∂(μ, λ, E, ν) per region, analytic;
- :mod:`.equilibrium_sensitivity`: d(equilibrium)/d(parameter) by the implicit function theorem
  (:class:`EquilibriumSensitivity`: one factorisation, forward and adjoint solves);
- :mod:`.parameters`: the fitted values (:class:`MaterialParameter`) and their positive coordinates;
- :mod:`.measurements`: the marker CSV format;
- :mod:`.setups`: calibration setups of the shipped robots (inchworm, finger);
- :mod:`.fit`: Levenberg–Marquardt with the analytic Jacobian, residuals and uncertainty.

(:mod:`softsim.apps.experiment.calibration` is unrelated: it times a data collection.)
"""
from .equilibrium_sensitivity import EquilibriumSensitivity
from .parameters import MaterialParameter, parse_parameter, set_parameters

__all__ = ["EquilibriumSensitivity", "MaterialParameter", "parse_parameter", "set_parameters"]
