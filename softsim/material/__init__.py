"""Constitutive models: energy density Ψ(F), first Piola stress P(F) and ∂P/∂F.

Each model module defines three Taichi functions ``energy_density(F, mu, lam)``,
``first_piola(F, mu, lam)`` and ``stress_derivative(F, mu, lam)`` (9×9, row-major flattening of
F) and declares its capabilities (``supports_inversion``, ``has_analytic_eigensystem``); models
are looked up in :mod:`softsim.material.registry`. :class:`Material` holds the SI parameters and
names the model.
"""
from .base import Material
from .registry import CAPABILITIES, MODELS, capabilities, get_model, register_model, unregister_model

__all__ = ["Material", "MODELS", "CAPABILITIES", "capabilities", "get_model", "register_model", "unregister_model"]
