"""One sphere of the monolayer as a rigid body: its size, mass and moment of inertia.

Units are SI: m, kg, kg m^2, N/m, Hz.

The mass m = rho pi D^3 / 6 and the moment of inertia of a solid sphere
I = (2/5) m R^2 = m D^2 / 10 are what every model divides a spring by: the rigid-base
frequencies sqrt(K / m) (f_N of Eq. Res_longwave for K = K_N) and sqrt(K / (I / R^2)). Each
is checked where it is formed (finite, positive, a normal float), so that a diameter or
density that passes its own range but makes D^3 overflow or m D^2 underflow is named here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ._checks import require_positive
from .materials import Material

__all__ = ["Sphere"]


@dataclass(frozen=True)
class Sphere:
    """A homogeneous solid sphere.

    Parameters
    ----------
    material : Material
    diameter : float
        Diameter D (m), positive and finite.

    Raises
    ------
    ValueError
        `diameter` not positive and finite, or its mass, moment of inertia or rotational
        mass I / R^2 not a positive normal float (the message names the quantity and the
        density and diameter it was formed from).
    """

    material: Material
    diameter: float

    def __post_init__(self) -> None:
        if not isinstance(self.material, Material):
            raise TypeError(f"`material` must be a Material, got {self.material!r}")
        if not (self.diameter > 0 and math.isfinite(self.diameter)):
            raise ValueError(f"`diameter` must be positive and finite, got {self.diameter!r}")
        sizes = (f"density = {self.material.density!r} kg/m^3, diameter = "
                 f"{self.diameter!r} m")
        try:
            mass = self.mass
        except OverflowError:  # D**3 beyond the float range
            mass = math.inf
        require_positive("sphere mass m = rho pi D^3 / 6", mass, "kg", sizes)
        require_positive("moment of inertia I = m D^2 / 10", self.moment_of_inertia,
                         "kg m^2", sizes)
        require_positive("rotational mass I / R^2 = 2 m / 5", self.rotational_mass, "kg",
                         sizes)

    @property
    def radius(self) -> float:
        """R = D / 2 (m)."""
        return 0.5 * self.diameter

    @property
    def mass(self) -> float:
        """m = rho pi D^3 / 6 (kg)."""
        return self.material.density * math.pi * self.diameter**3 / 6.0

    @property
    def moment_of_inertia(self) -> float:
        """I = (2/5) m R^2 of a solid sphere about a diameter (kg m^2)."""
        return 0.4 * self.mass * self.radius**2

    @property
    def rotational_mass(self) -> float:
        """I / R^2 (kg): the mass of the coordinate R theta."""
        return self.moment_of_inertia / self.radius**2

    def spring_frequency(self, stiffness: float) -> float:
        """sqrt(K / m) / 2 pi (Hz): the sphere on one spring K (N/m) to a rigid base, the
        contact resonance f_N of Eq. Res_longwave for K = K_N. NaN for a negative K."""
        if stiffness < 0:
            return math.nan
        return math.sqrt(stiffness / self.mass) / (2.0 * math.pi)
