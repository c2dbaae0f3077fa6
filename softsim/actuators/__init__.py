"""Actuators: cables embedded in the body."""
from .cable import Cable
from .embedding import barycentric_coordinates, embed_points

__all__ = ["Cable", "embed_points", "barycentric_coordinates"]
