"""Colour fields and colour maps: which value each drawn triangle corner gets, and its RGB.

Everything here is vectorised numpy (a lookup table indexed by the scaled values); no loop runs
over vertices or triangles.

Fields of a body (:data:`FIELDS`)::

    displacement     |u| per vertex, m          (point data displacement_m / displacement)
    von Mises        per tet, Pa                (cell data von_mises_Pa / von_mises)
    contact pressure per vertex, Pa             (point data contact_pressure_Pa; per tet in earlier files)
    region           per tet, categorical       (cell data region, named by region_names)
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: A body's colour when it is drawn in one colour (RGB 0-255).
BODY_RGB = (90, 160, 230)


@dataclass(frozen=True)
class Field:
    """A colour field: its label, unit, where it lives (``"point"``/``"cell"``) and the names
    it may have in a file (the first found is used); ``categorical`` fields (regions) use
    :data:`CATEGORY_RGB` rather than a continuous colour map."""

    label: str
    unit: str
    where: str
    names: tuple
    categorical: bool = False


FIELDS = {
    "displacement": Field("displacement magnitude", "m", "point", ("displacement_m", "displacement")),
    "von Mises": Field("von Mises stress", "Pa", "cell", ("von_mises_Pa", "von_mises")),
    "contact pressure": Field("contact pressure", "Pa", "point", ("contact_pressure_Pa",)),
    "region": Field("region", "", "cell", ("region",), categorical=True),
}

#: Ten distinct colours for categorical values (matplotlib's tab10), RGB 0-255.
CATEGORY_RGB = np.array([[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189],
                         [140, 86, 75], [227, 119, 194], [127, 127, 127], [188, 189, 34], [23, 190, 207]],
                        dtype=np.uint8)


def lookup_table(name: str = "viridis", n: int = 256) -> np.ndarray:
    """(n, 3) uint8 RGB samples of a matplotlib colour map."""
    from matplotlib import colormaps

    return (colormaps[name](np.linspace(0.0, 1.0, n))[:, :3] * 255.0 + 0.5).astype(np.uint8)


_TABLES: dict = {}


def colorize(values, lo: float, hi: float, cmap: str = "viridis") -> np.ndarray:
    """RGB (k, 3) uint8 of ``values`` on the colour map ``cmap`` over [lo, hi] (values outside are
    clipped; NaN gets grey; ``hi <= lo`` maps everything to the map's low end)."""
    if cmap not in _TABLES:
        _TABLES[cmap] = lookup_table(cmap)
    table = _TABLES[cmap]
    v = np.asarray(values, dtype=float)
    span = hi - lo
    t = (v - lo) / span if span > 0 else np.zeros_like(v)
    index = np.clip(np.nan_to_num(t, nan=0.0) * (len(table) - 1) + 0.5, 0, len(table) - 1).astype(np.int64)
    rgb = table[index]
    rgb[np.isnan(v)] = (128, 128, 128)
    return rgb


def categorical(values) -> np.ndarray:
    """RGB (k, 3) uint8 of integer categories (cycling through :data:`CATEGORY_RGB`)."""
    return CATEGORY_RGB[np.mod(np.asarray(values, dtype=np.int64), len(CATEGORY_RGB))]


def field_values(body, name: str):
    """``(values, where)`` of field ``name`` (a key of :data:`FIELDS`) on ``body``: per-vertex
    values for a point field, per-tet for a cell field; ``None`` values where the body lacks it."""
    field = FIELDS[name]
    if name == "displacement":
        return np.linalg.norm(body.displacement, axis=1), "point"
    other = "cell" if field.where == "point" else "point"
    for where in (field.where, other):      # contact pressure: point data now, cell data in earlier files
        source = body.point_fields if where == "point" else body.cell_fields
        for key in field.names:
            if key in source:
                values = np.asarray(source[key], dtype=float)
                return (values if values.ndim == 1 else np.linalg.norm(values, axis=1)), where
    return None, field.where


def value_range(values) -> tuple[float, float]:
    """(min, max) of the finite values (0, 0 when there are none)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return (float(v.min()), float(v.max())) if v.size else (0.0, 0.0)


def corner_colors(body, surface, name: str, lo: float, hi: float, cmap: str = "viridis") -> np.ndarray:
    """RGB (3 f, 3) uint8, one per corner of each boundary triangle of ``surface`` (the corners
    unshared, so a cell field colours whole triangles): field ``name`` on ``body`` over [lo, hi].
    A body without the field is drawn in :data:`BODY_RGB`."""
    values, where = field_values(body, name)
    n_corners = 3 * len(surface.faces)
    if values is None:
        return np.tile(np.array(BODY_RGB, dtype=np.uint8), (n_corners, 1))
    per_corner = values[surface.faces].ravel() if where == "point" else np.repeat(values[surface.cells], 3)
    if FIELDS[name].categorical:
        return categorical(per_corner)
    return colorize(per_corner, lo, hi, cmap)


def legend_html(name: str, lo: float, hi: float, region_names=None, cmap: str = "viridis") -> str:
    """A small HTML legend: a colour bar with its range and unit, or the region swatches."""
    field = FIELDS[name]
    if field.categorical:
        names = dict(region_names or {})
        items = "".join(
            f'<span style="display:inline-block;margin-right:8px"><span style="display:inline-block;width:12px;'
            f'height:12px;background:rgb{tuple(int(c) for c in CATEGORY_RGB[k % len(CATEGORY_RGB)])}"></span> '
            f'{names.get(k, f"region {k}")}</span>' for k in sorted(names) or [0])
        return f'<div style="font-size:12px">{items}</div>'
    stops = ", ".join(f"rgb{tuple(int(c) for c in rgb)}" for rgb in lookup_table(cmap, 8))
    return (f'<div style="font-size:12px">{field.label}'
            f'<div style="height:12px;background:linear-gradient(to right, {stops})"></div>'
            f'<div style="display:flex;justify-content:space-between"><span>{format_value(lo, field.unit)}</span>'
            f'<span>{format_value(hi, field.unit)}</span></div></div>')


def format_value(value: float, unit: str) -> str:
    """A value with an SI-prefixed unit: ``1.2 mm``, ``35 kPa``."""
    if unit == "m":
        return f"{value * 1e3:.3g} mm"
    if unit == "Pa":
        for scale, prefix in ((1e6, "MPa"), (1e3, "kPa")):
            if abs(value) >= scale:
                return f"{value / scale:.3g} {prefix}"
        return f"{value:.3g} Pa"
    return f"{value:.3g} {unit}".strip()
