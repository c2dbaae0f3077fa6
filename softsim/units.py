"""The one place where units are converted.

Convention: SI (metres, kilograms, seconds, newtons, pascals, radians) everywhere inside the
simulator. Millimetres and degrees appear only at the edges: CAD files (STL/OBJ are read as
millimetres by default), trajectory CSV files (``*_mm``, ``*_deg`` columns) and printed reports.
"""
import numpy as np

MM = 1.0e-3  #: one millimetre in metres

LENGTH_SCALE = {"m": 1.0, "mm": 1.0e-3, "cm": 1.0e-2}


def length_scale(units: str) -> float:
    """Metres per unit of ``units`` (``"m"``, ``"cm"`` or ``"mm"``)."""
    try:
        return LENGTH_SCALE[units]
    except KeyError:
        raise ValueError(f"unknown length unit {units!r}; expected one of {sorted(LENGTH_SCALE)}") from None


def mm_to_m(value):
    """Millimetres to metres (scalars or arrays)."""
    return np.asarray(value, dtype=float) * MM if np.ndim(value) else float(value) * MM


def m_to_mm(value):
    """Metres to millimetres (scalars or arrays)."""
    return np.asarray(value, dtype=float) / MM if np.ndim(value) else float(value) / MM


def deg_to_rad(value):
    """Degrees to radians."""
    return np.deg2rad(value)


def rad_to_deg(value):
    """Radians to degrees."""
    return np.rad2deg(value)


def wrap_degrees(angle):
    """Wrap angles in degrees to the half-open interval (-180, 180]."""
    a = np.asarray(angle, dtype=float)
    w = 180.0 - np.mod(180.0 - a, 360.0)
    return float(w) if np.ndim(angle) == 0 else w


def wrap_radians(angle):
    """Wrap angles in radians to (-pi, pi]."""
    a = np.asarray(angle, dtype=float)
    w = np.pi - np.mod(np.pi - a, 2.0 * np.pi)
    return float(w) if np.ndim(angle) == 0 else w
