"""Linearised adhesive contact stiffness: DMT normal and Mindlin shear springs.

Units are SI: Pa, m, J/m^2, N/m.

The normal force of a Hertzian contact is F_N = (4/3) E* R_c^(1/2) delta^(3/2)
(Eq. contactForceN); under the DMT adhesive load F_DMT = 2 pi w R_c alone the contact settles
at delta_0 = [3 F_DMT / (4 E* R_c^(1/2))]^(2/3), contact radius a = (3 R_c F_DMT / 4 E*)^(1/3).
Linearising F_N and the Mindlin shear force F_S = 8 G* R_c^(1/2) delta_S delta_N^(1/2)
(Eq. contactForceS) about it gives (Eq. springConst)

    K_N = dF_N/d delta = 2 E* a = (6 E*^2 R_c F_DMT)^(1/3),
    K_S = 8 G* a = 8 (3/4 G*^3 / E* R_c F_DMT)^(1/3).

Effective radius (a correction to the paper's text). The paper says R_c = R for sphere-sphere
and R/2 for sphere-half-space contacts. That is swapped: 1/R_c = 1/R_1 + 1/R_2 gives R for a
sphere on a flat and R/2 for two equal spheres, and only this choice reproduces the paper's
own ratios (Eq. springConstReduced): for identical materials K ~ R_c^(2/3), so
G_N / K_N = (R_c,ss / R_c,sub)^(2/3) must be 2^(-2/3). The test suite checks those ratios
to 1e-12 with this module's functions and fails with the swapped radii.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ._checks import require_positive
from .materials import Material

__all__ = [
    "ContactStiffness",
    "effective_modulus",
    "effective_shear_modulus",
    "dmt_mindlin_stiffness",
    "contact_stiffness",
]


@dataclass(frozen=True)
class ContactStiffness:
    """Linearised contact springs of a monolayer (N/m).

    K_N, K_S: sphere-substrate normal and shear; G_N, G_S: sphere-sphere normal and shear.
    """

    K_N: float
    K_S: float
    G_N: float = 0.0
    G_S: float = 0.0


def effective_modulus(a: Material, b: Material) -> float:
    """E* = [(1 - nu_1^2)/E_1 + (1 - nu_2^2)/E_2]^-1 (Pa)."""
    e_star = 1.0 / (
        (1.0 - a.poisson_ratio**2) / a.youngs_modulus
        + (1.0 - b.poisson_ratio**2) / b.youngs_modulus
    )
    return require_positive("effective modulus E*", e_star, "Pa",
                            f"youngs_modulus = {a.youngs_modulus!r} and {b.youngs_modulus!r} Pa")


def effective_shear_modulus(a: Material, b: Material) -> float:
    """Mindlin's G* = [(2 - nu_1)/G_1 + (2 - nu_2)/G_2]^-1 (Pa)."""
    g_star = 1.0 / (
        (2.0 - a.poisson_ratio) / a.shear_modulus + (2.0 - b.poisson_ratio) / b.shear_modulus
    )
    return require_positive("effective shear modulus G*", g_star, "Pa",
                            f"shear moduli {a.shear_modulus!r} and {b.shear_modulus!r} Pa")


def dmt_mindlin_stiffness(
    e_star: float, g_star: float, radius: float, work_of_adhesion: float
) -> tuple[float, float]:
    """Normal and shear stiffness (N/m) of one adhesive contact (Eq. springConst).

    Parameters
    ----------
    e_star, g_star : float
        Effective Young's and shear moduli of the pair (Pa).
    radius : float
        Effective radius of curvature R_c of the contact (m).
    work_of_adhesion : float
        Work of adhesion w (J/m^2); zero gives a contact with no stiffness.

    Raises
    ------
    ValueError
        If an input is not positive and finite (w: non-negative), if a derived quantity
        (F_DMT, a, K_N, K_S) leaves the floating-point range, or if the contact radius a
        is not smaller than R_c, where the linearised Hertz contact does not apply.
    """
    if not (work_of_adhesion >= 0 and math.isfinite(work_of_adhesion)):
        raise ValueError(
            f"`work_of_adhesion` must be non-negative and finite (J/m^2), got {work_of_adhesion!r}"
        )
    for name, value, unit in (("e_star", e_star, "Pa"), ("g_star", g_star, "Pa"),
                              ("radius", radius, "m")):
        require_positive(f"`{name}`", value, unit, "the arguments")
    if work_of_adhesion == 0:
        return 0.0, 0.0
    inputs = (f"work_of_adhesion = {work_of_adhesion!r} J/m^2, R_c = {radius!r} m, "
              f"E* = {e_star!r} Pa")
    force = require_positive("DMT adhesive force F_DMT = 2 pi w R_c",
                             2.0 * math.pi * work_of_adhesion * radius, "N", inputs)
    contact_radius = require_positive(
        "contact radius a", (3.0 * radius * force / (4.0 * e_star)) ** (1.0 / 3.0), "m", inputs)
    if not contact_radius < radius:
        raise ValueError(
            f"contact radius a = {contact_radius!r} m, formed from {inputs}, is not smaller "
            "than the radius of curvature R_c: the linearised Hertz (DMT) contact does not apply"
        )
    K_N = require_positive("normal contact stiffness 2 E* a", 2.0 * e_star * contact_radius,
                           "N/m", inputs)
    K_S = require_positive("shear contact stiffness 8 G* a", 8.0 * g_star * contact_radius,
                           "N/m", f"{inputs}, G* = {g_star!r} Pa")
    return K_N, K_S


def contact_stiffness(
    sphere: Material,
    substrate: Material,
    diameter: float,
    work_of_adhesion: float,
    sphere_work_of_adhesion: float | None = None,
    *,
    interacting: bool = True,
) -> ContactStiffness:
    """DMT/Mindlin springs of a monolayer of spheres of one diameter on a flat substrate.

    Parameters
    ----------
    sphere, substrate : Material
    diameter : float
        Sphere diameter D (m).
    work_of_adhesion : float
        Sphere-substrate work of adhesion (J/m^2).
    sphere_work_of_adhesion : float, optional
        Sphere-sphere work of adhesion (J/m^2); defaults to `work_of_adhesion`.
    interacting : bool
        If False the spheres do not touch: G_N = G_S = 0.
    """
    if sphere_work_of_adhesion is None:
        sphere_work_of_adhesion = work_of_adhesion
    if not (diameter > 0 and math.isfinite(diameter)):
        raise ValueError(f"`diameter` must be positive and finite (m), got {diameter!r}")
    radius = diameter / 2.0
    K_N, K_S = dmt_mindlin_stiffness(
        effective_modulus(sphere, substrate),
        effective_shear_modulus(sphere, substrate),
        radius,  # sphere on a flat: R_c = R
        work_of_adhesion,
    )
    if not interacting:
        return ContactStiffness(K_N, K_S, 0.0, 0.0)
    G_N, G_S = dmt_mindlin_stiffness(
        effective_modulus(sphere, sphere),
        effective_shear_modulus(sphere, sphere),
        radius / 2.0,  # two equal spheres: R_c = R/2
        sphere_work_of_adhesion,
    )
    return ContactStiffness(K_N, K_S, G_N, G_S)
