"""Isotropic elastic materials.

Units are SI throughout: Pa, kg/m^3, m/s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ._checks import require_positive

__all__ = ["Material"]


@dataclass(frozen=True)
class Material:
    """An isotropic, linear elastic material.

    Parameters
    ----------
    density : float
        Mass density (kg/m^3).
    youngs_modulus : float
        Young's modulus E (Pa).
    poisson_ratio : float
        Poisson's ratio nu, in (-1, 0.5).
    """

    density: float
    youngs_modulus: float
    poisson_ratio: float

    def __post_init__(self) -> None:
        if not (self.density > 0 and math.isfinite(self.density)):
            raise ValueError(f"`density` must be positive and finite, got {self.density!r}")
        if not (self.youngs_modulus > 0 and math.isfinite(self.youngs_modulus)):
            raise ValueError(
                f"`youngs_modulus` must be positive and finite, got {self.youngs_modulus!r}"
            )
        if not (-1.0 < self.poisson_ratio < 0.5):
            raise ValueError(f"`poisson_ratio` must lie in (-1, 0.5), got {self.poisson_ratio!r}")
        elastic = (f"youngs_modulus = {self.youngs_modulus!r} Pa, "
                   f"poisson_ratio = {self.poisson_ratio!r}")
        require_positive("shear modulus mu", self.shear_modulus, "Pa", elastic)
        with_density = f"{elastic}, density = {self.density!r} kg/m^3"
        require_positive("shear wave speed c_T", self.c_T, "m/s", with_density)
        require_positive("longitudinal wave speed c_L", self.c_L, "m/s", with_density)

    @property
    def shear_modulus(self) -> float:
        """Shear modulus mu = E / (2 (1 + nu)) (Pa)."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def c_T(self) -> float:
        """Transverse (shear) bulk wave speed sqrt(mu / rho) (m/s)."""
        return math.sqrt(self.shear_modulus / self.density)

    @property
    def c_L(self) -> float:
        """Longitudinal bulk wave speed (m/s): c_L^2 / c_T^2 = 2 (1 - nu) / (1 - 2 nu)."""
        nu = self.poisson_ratio
        return self.c_T * math.sqrt(2.0 * (1.0 - nu) / (1.0 - 2.0 * nu))
