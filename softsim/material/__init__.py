"""Constitutive models: energy density Ψ(F), first Piola stress P(F) and ∂P/∂F.

Each model module defines three Taichi functions ``energy_density(F, mu, lam)``,
``first_piola(F, mu, lam)`` and ``stress_derivative(F, mu, lam)`` (9×9, row-major flattening of
F). :class:`Material` holds the SI parameters and names the model.
"""
from . import corotational, neohookean

MODELS = {"stable_neo_hookean": neohookean, "corotational": corotational}

from .base import Material  # noqa: E402

__all__ = ["Material", "MODELS"]
