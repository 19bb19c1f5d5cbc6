"""The physical system: a monolayer of identical spheres on an isotropic half-space.

Units are SI: m, kg, N/m, Pa.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .contact import ContactStiffness, contact_stiffness
from .materials import Material

__all__ = ["Monolayer", "PACKINGS", "packing_area"]

#: In-plane directions (rad) of the nearest neighbours of each packing, measured from the
#: propagation direction x, which runs along a lattice vector (paper Fig. 1b for "square").
PACKINGS = {
    "square": (0.0, 0.5 * math.pi, math.pi, 1.5 * math.pi),
    "hexagonal": tuple(j * math.pi / 3.0 for j in range(6)),
}


def packing_area(packing: str, diameter: float) -> float:
    """Area of the primitive cell (m^2): D^2 (square) or sqrt(3)/2 D^2 (hexagonal)."""
    if packing == "square":
        return diameter**2
    if packing == "hexagonal":
        return 0.5 * math.sqrt(3.0) * diameter**2
    raise ValueError(f"`packing` must be one of {sorted(PACKINGS)}, got {packing!r}")


@dataclass(frozen=True)
class Monolayer:
    """Spheres of one diameter on an elastic half-space, coupled by linear springs.

    Parameters
    ----------
    sphere, substrate : Material
    diameter : float
        Sphere diameter D (m).
    area_per_sphere : float
        Substrate area A carried by one sphere (m^2).
    K_N, K_S : float
        Sphere-substrate normal and shear stiffness (N/m).
    G_N, G_S : float
        Sphere-sphere normal and shear stiffness (N/m); both zero for isolated spheres.
    packing : str
        Lattice whose nearest neighbours carry G_N and G_S: "square" or "hexagonal".
    loss_factor : float
        Contact loss factor eta >= 0 (dimensionless): every spring K acts as K (1 + i eta)
        in the surface response and the leaky solve (`models.response`,
        `models.solve(..., leaky=True)`); the real branches (`leaky=False`) use K.
    """

    sphere: Material
    substrate: Material
    diameter: float
    area_per_sphere: float
    K_N: float
    K_S: float
    G_N: float = 0.0
    G_S: float = 0.0
    packing: str = "square"
    loss_factor: float = 0.0

    def __post_init__(self) -> None:
        for name in ("diameter", "area_per_sphere"):
            value = getattr(self, name)
            if not (value > 0 and math.isfinite(value)):
                raise ValueError(f"`{name}` must be positive and finite, got {value!r}")
        for name in ("K_N", "K_S", "G_N", "G_S"):
            value = getattr(self, name)
            if not (value >= 0 and math.isfinite(value)):
                raise ValueError(f"`{name}` must be non-negative and finite, got {value!r}")
        if self.K_N == 0:
            raise ValueError("`K_N` must be positive: spheres with no normal contact float away")
        if self.packing not in PACKINGS:
            raise ValueError(f"`packing` must be one of {sorted(PACKINGS)}, got {self.packing!r}")
        if not (self.loss_factor >= 0 and math.isfinite(self.loss_factor)):
            raise ValueError(
                f"`loss_factor` must be non-negative and finite, got {self.loss_factor!r}")

    @classmethod
    def from_adhesion(
        cls,
        sphere: Material,
        substrate: Material,
        diameter: float,
        work_of_adhesion: float,
        sphere_work_of_adhesion: float | None = None,
        *,
        interacting: bool = True,
        packing: str = "square",
        area_per_sphere: float | None = None,
    ) -> "Monolayer":
        """A monolayer whose springs follow from DMT/Mindlin contact mechanics."""
        springs = contact_stiffness(
            sphere, substrate, diameter, work_of_adhesion, sphere_work_of_adhesion,
            interacting=interacting,
        )
        area = packing_area(packing, diameter) if area_per_sphere is None else area_per_sphere
        return cls(sphere, substrate, diameter, area, springs.K_N, springs.K_S,
                   springs.G_N, springs.G_S, packing)

    def with_stiffness(self, **stiffness: float) -> "Monolayer":
        """A copy with some of the springs K_N, K_S, G_N, G_S (N/m) replaced."""
        unknown = set(stiffness) - {"K_N", "K_S", "G_N", "G_S"}
        if unknown:
            raise ValueError(
                f"`with_stiffness` takes K_N, K_S, G_N, G_S only, got {sorted(unknown)}"
            )
        return replace(self, **stiffness)

    @property
    def stiffness(self) -> ContactStiffness:
        """The four contact springs (N/m)."""
        return ContactStiffness(self.K_N, self.K_S, self.G_N, self.G_S)

    @property
    def radius(self) -> float:
        """Sphere radius R = D / 2 (m)."""
        return 0.5 * self.diameter

    @property
    def mass(self) -> float:
        """Sphere mass m = rho pi D^3 / 6 (kg)."""
        return self.sphere.density * math.pi * self.diameter**3 / 6.0

    @property
    def moment_of_inertia(self) -> float:
        """I = (2/5) m R^2 of a solid sphere (kg m^2)."""
        return 0.4 * self.mass * self.radius**2

    @property
    def is_isolated(self) -> bool:
        return self.G_N == 0.0 and self.G_S == 0.0

    @property
    def neighbour_cosines(self) -> np.ndarray:
        """cos(phi) of every nearest-neighbour direction, shape (n_neighbours,)."""
        return np.cos(np.asarray(PACKINGS[self.packing]))

    @property
    def brillouin_zone_edge(self) -> float:
        """Wavenumber (rad/m) where the first Brillouin zone ends along x.

        pi/D for the square lattice (X point); 4 pi / (3 D) along a bond of the hexagonal
        lattice (K point).
        """
        if self.packing == "square":
            return math.pi / self.diameter
        return 4.0 * math.pi / (3.0 * self.diameter)
