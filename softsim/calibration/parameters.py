"""Model parameters a calibration fits: a material quantity shared by some regions of a body.

A :class:`MaterialParameter` names one value -- the Young's modulus or the Poisson ratio of a
group of regions (the inchworm's two end blocks share one modulus) -- and maps it to an
unconstrained coordinate θ the optimiser moves freely, so the value stays physical:

- Young's modulus E > 0: θ = ln(E / 1 Pa), dE/dθ = E;
- Poisson's ratio ν in (0, ½): θ = logit(2ν), dν/dθ = ν (1 − 2ν).
"""
from dataclasses import dataclass, replace

import numpy as np

from ..sensitivity.material import material_gradient

QUANTITIES = {"E": "youngs_modulus", "nu": "poisson_ratio"}
UNITS = {"youngs_modulus": "Pa", "poisson_ratio": ""}


@dataclass(frozen=True)
class MaterialParameter:
    """One fitted value: ``quantity`` of the materials of ``regions``.

    Parameters
    ----------
    name : str
        How tables and files call it, e.g. ``"grid.E"``.
    regions : tuple of int
        Region labels of the body that share the value.
    quantity : {"youngs_modulus", "poisson_ratio"}
    """

    name: str
    regions: tuple
    quantity: str

    def __post_init__(self):
        if self.quantity not in UNITS:
            raise ValueError(f"parameter {self.name!r}: unknown quantity {self.quantity!r}; expected one of "
                             f"{sorted(UNITS)}")
        if not self.regions:
            raise ValueError(f"parameter {self.name!r} names no region")
        object.__setattr__(self, "regions", tuple(int(r) for r in self.regions))

    @property
    def unit(self) -> str:
        return UNITS[self.quantity]

    # -- the unconstrained coordinate ----------------------------------------------------------
    def to_theta(self, value: float) -> float:
        if self.quantity == "youngs_modulus":
            if not value > 0:
                raise ValueError(f"{self.name}: Young's modulus must be > 0 Pa, got {value}")
            return float(np.log(value))
        if not 0 < value < 0.5:
            raise ValueError(f"{self.name}: a fitted Poisson ratio must lie in (0, 0.5), got {value}")
        return float(np.log(2 * value / (1 - 2 * value)))

    def from_theta(self, theta: float) -> float:
        if self.quantity == "youngs_modulus":
            return float(np.exp(theta))
        return float(0.5 / (1.0 + np.exp(-theta)))

    def dvalue_dtheta(self, value: float) -> float:
        return value if self.quantity == "youngs_modulus" else value * (1.0 - 2.0 * value)

    # -- the body --------------------------------------------------------------------------------
    def check(self, body):
        missing = [r for r in self.regions if r not in body.materials]
        if missing:
            raise ValueError(f"parameter {self.name!r}: the body has no region(s) {missing}; its regions are "
                             f"{sorted(body.materials)}")
        values = {getattr(body.materials[r], self.quantity) for r in self.regions}
        if len(values) != 1:
            raise ValueError(f"parameter {self.name!r}: regions {list(self.regions)} hold different "
                             f"{self.quantity} values {sorted(values)}; one parameter sets them all alike")

    def value(self, body) -> float:
        """The body's current value (of the first region; :meth:`check` says they agree)."""
        return float(getattr(body.materials[self.regions[0]], self.quantity))

    def materials(self, body, value) -> dict:
        """{region: Material} with the value set (for :meth:`SoftBody.set_materials`)."""
        return {r: replace(body.materials[r], **{self.quantity: float(value)}) for r in self.regions}

    def force_derivative(self, body) -> np.ndarray:
        """∂(elastic force residual)/∂value at the body's positions, (3 n,) N per unit: the sum of
        the regions' :func:`softsim.sensitivity.material_gradient` (they share the value; each
        region's own other constant enters its own term)."""
        return sum(material_gradient(body, r, self.quantity) for r in self.regions)


def parse_parameter(spec: str, region_groups: dict) -> MaterialParameter:
    """A parameter from ``"GROUP.E"`` or ``"GROUP.nu"``, GROUP a key of ``region_groups``
    (name -> region labels)."""
    group, _, short = str(spec).partition(".")
    if group not in region_groups or short not in QUANTITIES:
        raise ValueError(f"unknown parameter {spec!r}; expected GROUP.E or GROUP.nu with GROUP one of "
                         f"{sorted(region_groups)}")
    return MaterialParameter(spec, tuple(region_groups[group]), QUANTITIES[short])


def set_parameters(body, parameters, values):
    """Set each parameter's value on the body (one :meth:`SoftBody.set_materials` call)."""
    table = {}
    for p, v in zip(parameters, values):
        for region, mat in p.materials(body, v).items():
            table[region] = replace(table.get(region, mat), **{p.quantity: float(v)})
    body.set_materials(table)
