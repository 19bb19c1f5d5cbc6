"""The physical system: a monolayer of identical spheres on an isotropic half-space, bare
or coated with films (`models.layered`).

Units are SI: m, kg, N/m, Pa.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from ._checks import require_positive
from .contact import ContactStiffness, contact_stiffness, effective_modulus
from .layered import as_layers
from .materials import Material
from .particle import Sphere
from .substrate import HalfSpace, half_space_of

__all__ = ["Monolayer", "PACKINGS", "SPREAD_LIMITS", "packing_area"]

#: In-plane directions (rad) of the nearest neighbours of each packing, measured from the
#: propagation direction x, which runs along a lattice vector (paper Fig. 1b for "square").
PACKINGS = {
    "square": (0.0, 0.5 * math.pi, math.pi, 1.5 * math.pi),
    "hexagonal": tuple(j * math.pi / 3.0 for j in range(6)),
}

#: Exclusive upper bounds of a monolayer's spreads (`Monolayer.stiffness_spread`: sd of ln K
#: below 1, a factor e among the contacts; `Monolayer.diameter_spread`: sd of ln D below 0.5).
SPREAD_LIMITS = {"stiffness_spread": 1.0, "diameter_spread": 0.5}


def packing_area(packing: str, diameter: float) -> float:
    """Area of the primitive cell (m^2): D^2 (square) or sqrt(3)/2 D^2 (hexagonal)."""
    if packing not in PACKINGS:
        raise ValueError(f"`packing` must be one of {sorted(PACKINGS)}, got {packing!r}")
    try:
        square = diameter**2
    except OverflowError:
        square = math.inf
    area = square if packing == "square" else 0.5 * math.sqrt(3.0) * square
    return require_positive("primitive cell area", area, "m^2",
                            f"diameter = {diameter!r} m, packing = {packing!r}")


@dataclass(frozen=True)
class Monolayer:
    """Spheres of one diameter on an elastic half-space, coupled by linear springs.

    Parameters
    ----------
    sphere : Material
    substrate : Material, HalfSpace or LayeredHalfSpace
        The half-space (`models.substrate`): a substrate type is taken apart into its
        material (stored as `substrate`) and its films (stored as `layers`, which must then
        be empty); `half_space` gives the type back.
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
    layers : tuple of Layer
        Films on the half-space, top layer first (the spheres sit on it); `Layer` objects or
        (thickness in m, Material) pairs. Default: none, the bare half-space. Every elastic
        model then uses the exact surface stiffness of the layered half-space
        (`models.layered`). The contact springs are those of a contact with the top layer
        (`from_adhesion` uses its elastic constants): right when the top layer is thicker
        than the contact radius `contact_radius`, and increasingly wrong (the film is then
        squeezed, the contact feels the layers below) when it is thinner; a UserWarning says
        so. Layers of zero thickness are ignored.
    loss_factor : float
        Contact loss factor eta >= 0 (dimensionless): every spring K acts as K (1 + i eta)
        in the surface response and the leaky solve (`models.response`,
        `models.solve(..., leaky=True)`); the real branches (`leaky=False`) use K.
    stiffness_spread : float
        s_K in [0, 1): standard deviation of ln K among contacts of spheres of one diameter
        (all four springs of a contact scale together through its contact radius).
    diameter_spread : float
        s_D in [0, 0.5): standard deviation of ln D (the relative sd of D to first order;
        exactly sqrt(exp(s_D^2) - 1)); the springs follow as D^(2/3) (DMT), the masses as
        D^3. With a spread, `diameter` and the springs are the ensemble's means, and
        `models.response` averages the spheres' dynamic stiffness (`models.ensemble`:
        isolated spheres only; the real and leaky branches are those of the mean sphere,
        and `solve(..., leaky=True)` refuses a spread).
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
    layers: tuple = ()
    loss_factor: float = 0.0
    stiffness_spread: float = 0.0
    diameter_spread: float = 0.0

    def __post_init__(self) -> None:
        if isinstance(self.substrate, HalfSpace):
            if self.layers:
                raise ValueError("give the films either in the substrate type or in "
                                 f"`layers`, not both: got {self.substrate!r} and "
                                 f"layers = {self.layers!r}")
            object.__setattr__(self, "layers", self.substrate.layers)
            object.__setattr__(self, "substrate", self.substrate.material)
        if not isinstance(self.substrate, Material):
            raise TypeError(f"`substrate` must be a Material or a HalfSpace, got "
                            f"{self.substrate!r}")
        object.__setattr__(self, "layers", as_layers(self.layers))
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
        self._check_derived()
        kept = [la for la in self.layers if la.thickness > 0]
        top = kept[0] if kept else None
        if top is not None and top.thickness < self.contact_radius:
            warnings.warn(
                f"the top layer ({top.thickness:.3g} m) is thinner than the sphere-substrate "
                f"contact radius ({self.contact_radius:.3g} m): the contact springs, computed "
                f"with the top layer's elastic constants, neglect the layers below",
                UserWarning, stacklevel=3,
            )

    def _check_derived(self) -> None:
        """Mass, rotational mass and the squared frequencies spring / mass, where formed."""
        particle = self.particle  # checks m, I and I / R^2 where they are formed
        mass, rotational = particle.mass, particle.rotational_mass
        for name in ("K_N", "K_S", "G_N", "G_S"):
            value = getattr(self, name)
            if value == 0:
                continue
            for inertia, label in ((mass, "m"), (rotational, "I / R^2")):
                require_positive(f"squared frequency {name} / {label}", value / inertia,
                                 "rad^2/s^2", f"{name} = {value!r} N/m, {label} = {inertia!r} kg")
        if not (self.loss_factor >= 0 and math.isfinite(self.loss_factor)):
            raise ValueError(
                f"`loss_factor` must be non-negative and finite, got {self.loss_factor!r}")
        for name, limit in SPREAD_LIMITS.items():
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and 0.0 <= value < limit):
                raise ValueError(f"`{name}` must be a number in [0, {limit:g}), got {value!r}")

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
        layers=(),
    ) -> Monolayer:
        """A monolayer whose springs follow from DMT/Mindlin contact mechanics.

        With `layers` (top first) the sphere-substrate springs are those of a contact with
        the top layer's material (see the class docstring for when that fails).
        """
        if isinstance(substrate, HalfSpace):
            if layers:
                raise ValueError("give the films either in the substrate type or in "
                                 "`layers`, not both")
            substrate, layers = substrate.material, substrate.layers
        layers = as_layers(layers)
        contact_material = half_space_of(substrate, layers).contact_material
        springs = contact_stiffness(
            sphere, contact_material, diameter, work_of_adhesion, sphere_work_of_adhesion,
            interacting=interacting,
        )
        area = packing_area(packing, diameter) if area_per_sphere is None else area_per_sphere
        return cls(sphere, substrate, diameter, area, springs.K_N, springs.K_S,
                   springs.G_N, springs.G_S, packing, layers)

    def with_stiffness(self, **stiffness: float) -> Monolayer:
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

    @cached_property
    def half_space(self) -> HalfSpace:
        """The substrate as a type (`models.substrate`): `HalfSpace`, or `LayeredHalfSpace`
        when a layer has a thickness (made once per monolayer: the fields are frozen)."""
        return half_space_of(self.substrate, self.layers)

    @property
    def contact_material(self) -> Material:
        """The material the spheres touch: the top layer of non-zero thickness, or the
        half-space."""
        return self.half_space.contact_material

    @property
    def contact_radius(self) -> float:
        """Radius a = K_N / (2 E*) of the sphere-substrate contact (m), from the DMT normal
        spring K_N = 2 E* a (Eq. springConst) with E* of the sphere and `contact_material`."""
        return self.K_N / (2.0 * effective_modulus(self.sphere, self.contact_material))

    @cached_property
    def particle(self) -> Sphere:
        """The (mean) sphere as a rigid body (`models.particle`): its diameter and material,
        mass and moment of inertia (made once per monolayer: the fields are frozen)."""
        return Sphere(self.sphere, self.diameter)

    @property
    def radius(self) -> float:
        """Sphere radius R = D / 2 (m)."""
        return self.particle.radius

    @property
    def mass(self) -> float:
        """Sphere mass m = rho pi D^3 / 6 (kg)."""
        return self.particle.mass

    @property
    def moment_of_inertia(self) -> float:
        """I = (2/5) m R^2 of a solid sphere (kg m^2)."""
        return self.particle.moment_of_inertia

    @property
    def has_spread(self) -> bool:
        """Whether the spheres are an ensemble (a stiffness or diameter spread)."""
        return self.stiffness_spread > 0 or self.diameter_spread > 0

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
