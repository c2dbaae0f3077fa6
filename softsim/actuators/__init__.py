"""Actuators: cables embedded in the body, pressurised cavities."""
from .cable import Cable
from .cavity_surface import CavitySurface
from .embedding import barycentric_coordinates, embed_points
from .pressure import PressureCavity

__all__ = ["Cable", "CavitySurface", "PressureCavity", "embed_points", "barycentric_coordinates"]
