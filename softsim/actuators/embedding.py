"""Embedding of points in a tetrahedral mesh: moved to the public :mod:`softsim.embedding`
(:class:`~softsim.embedding.EmbeddedPoints`); this module re-exports its functions."""
from ..embedding import EmbeddedPoints, PointOutsideMeshError, barycentric_coordinates, embed_points

__all__ = ["barycentric_coordinates", "embed_points", "EmbeddedPoints", "PointOutsideMeshError"]
