"""Material parameters shared by every constitutive model.

All values in SI: Young's modulus and Lamé parameters in Pa, density in kg/m³.
"""
from dataclasses import dataclass

from .registry import get_model


@dataclass(frozen=True)
class Material:
    """Isotropic hyperelastic material.

    Parameters
    ----------
    youngs_modulus : float
        Young's modulus E in Pa (silicone rubbers: 1e5 to 1e6 Pa).
    poisson_ratio : float
        Poisson ratio ν in (-1, 0.5); silicone is nearly incompressible (0.45-0.49).
    density : float
        Mass density ρ in kg/m³ (silicone ≈ 1070).
    model : str
        Constitutive model: ``"stable_neo_hookean"`` (default, survives inversion) or
        ``"corotational"`` (SOFA's TetrahedronFEMForceField with ``method="polar"``:
        the polar rotation of F, not the first-edge frame of ``method="large"``), or
        ``"linear_elastic"`` (small strain, ``method="small"``: for comparisons with linear codes
        and small deformations, not rotation invariant), or any name
        added with :func:`softsim.material.register_model`.
    """

    youngs_modulus: float
    poisson_ratio: float = 0.45
    density: float = 1070.0
    model: str = "stable_neo_hookean"

    def __post_init__(self):
        if not self.youngs_modulus > 0:
            raise ValueError(f"youngs_modulus must be > 0 Pa, got {self.youngs_modulus}")
        if not -1.0 < self.poisson_ratio < 0.5:
            raise ValueError(f"poisson_ratio must lie in (-1, 0.5), got {self.poisson_ratio}")
        if not self.density > 0:
            raise ValueError(f"density must be > 0 kg/m^3, got {self.density}")
        get_model(self.model)  # ValueError naming the registered models

    @property
    def shear_modulus(self) -> float:
        """Shear modulus, the second Lamé parameter, μ = E / (2 (1 + ν)) in Pa."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def lame_lambda(self) -> float:
        """First Lamé parameter λ = E ν / ((1 + ν)(1 - 2ν)) in Pa."""
        nu = self.poisson_ratio
        return self.youngs_modulus * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
