"""Closed-form contact resonances of the monolayer (paper Eq. Res_longwave).

Angular frequencies in rad/s unless a name ends in _Hz.
"""
from __future__ import annotations

import math

from .rayleigh import rayleigh_speed
from .system import Monolayer

__all__ = [
    "rotational_lattice_stiffness",
    "horizontal_rotational_resonances",
    "omega_hr_rh_paper",
    "resonances",
]


def rotational_lattice_stiffness(monolayer: Monolayer) -> float:
    """Stiffness (N/m, acting on R theta) of the sphere-sphere shear springs against a
    uniform rotation of every sphere.

    Each neighbour at in-plane angle phi sees its contact point slide by 2 R theta cos(phi);
    summing (1/2) G_S (2 R theta cos phi)^2 over the neighbours, half a contact each, gives
    2 G_S sum(cos^2 phi): 4 G_S for the square lattice (the paper's 4 G_S R^2 / I term of
    omega_theta^2) and 6 G_S for the hexagonal one.
    """
    return 2.0 * monolayer.G_S * float((monolayer.neighbour_cosines**2).sum())


def horizontal_rotational_resonances(
    K_S: float, rotational_stiffness: float, mass: float, rotational_mass: float
) -> tuple[float, float]:
    """(omega_HR, omega_RH) (rad/s) of Eq. EOM_Cont_noSD for any rotational inertia.

    The k = 0 horizontal-rotational pair solves
    det([[K_S - m w^2, K_S], [K_S, K_S + g - J w^2]]) = 0 with J = I / R^2 and g the lattice
    rotational stiffness: m J x^2 - b x + K_S g = 0 for x = w^2, b = m (K_S + g) + J K_S,
    solved divided by m J (so that neither m J nor b^2 can overflow). The lower root is
    taken as 2 K_S g / (b + sqrt(disc)) so that it stays accurate as K_S g -> 0 (isolated
    spheres: the rolling mode, omega_HR = 0).
    """
    m, J, g = mass, rotational_mass, rotational_stiffness
    # Divided by m J (no overflow for any m, J whose squared frequencies are finite):
    # x^2 - s x + p q = 0 with p = K_S / m, q = g / J, s = K_S / J + q + p.
    p, q = K_S / m, g / J
    s = K_S / J + q + p
    if s == 0:
        return 0.0, 0.0
    # 4 p q / s^2 <= 1, computed as a product of ratios that cannot overflow.
    root = s * math.sqrt(max(1.0 - 4.0 * (p / s) * (q / s), 0.0))
    x_high = 0.5 * (s + root)
    x_low = 2.0 * p * (q / (s + root))
    return math.sqrt(x_low), math.sqrt(x_high)


def omega_hr_rh_paper(K_S: float, gamma: float, mass: float) -> tuple[float, float]:
    """(omega_HR, omega_RH) as printed in Eq. Res_longwave, for I = (2/5) m R^2.

    Same order as `horizontal_rotational_resonances` (ascending). The printed difference
    20 gamma + 7 - sqrt(...) loses digits as gamma grows; use the general form for numbers.
    """
    root = math.sqrt(400.0 * gamma**2 + 120.0 * gamma + 49.0)
    scale = K_S / (4.0 * mass)
    return (
        math.sqrt(max(scale * (20.0 * gamma + 7.0 - root), 0.0)),
        math.sqrt(scale * (20.0 * gamma + 7.0 + root)),
    )


def resonances(monolayer: Monolayer) -> dict[str, float]:
    """Contact resonances, springs and substrate wave speeds of a monolayer.

    Returns
    -------
    dict
        ``f_N_Hz``, ``f_S_Hz``, ``f_RH_Hz``, ``f_HR_Hz``, ``f_RH_iso_Hz`` (Hz); the springs
        ``K_N_N_per_m``, ``K_S_N_per_m``, ``G_N_N_per_m``, ``G_S_N_per_m`` (N/m); and
        ``c_R_m_per_s``, ``c_T_m_per_s``, ``c_L_m_per_s`` of the substrate (m/s).
        f_RH_iso = sqrt(7/2) f_S is the horizontal-rotational resonance the same spheres
        would have if isolated (their second, rolling, mode has zero frequency).
    """
    m = monolayer.mass
    J = monolayer.moment_of_inertia / monolayer.radius**2
    omega_hr, omega_rh = horizontal_rotational_resonances(
        monolayer.K_S, rotational_lattice_stiffness(monolayer), m, J
    )
    omega_s = math.sqrt(monolayer.K_S / m)
    two_pi = 2.0 * math.pi
    for name, value in (("omega_HR", omega_hr), ("omega_RH", omega_rh)):
        if not math.isfinite(value):
            raise ValueError(
                f"{name} = {value!r} rad/s, formed from K_S = {monolayer.K_S!r} N/m, "
                f"G_S = {monolayer.G_S!r} N/m, m = {m!r} kg, I / R^2 = {J!r} kg, is not finite"
            )
    return {
        "f_N_Hz": math.sqrt(monolayer.K_N / m) / two_pi,
        "f_S_Hz": omega_s / two_pi,
        "f_RH_Hz": omega_rh / two_pi,
        "f_HR_Hz": omega_hr / two_pi,
        "f_RH_iso_Hz": math.sqrt(3.5) * omega_s / two_pi,
        "K_N_N_per_m": monolayer.K_N,
        "K_S_N_per_m": monolayer.K_S,
        "G_N_N_per_m": monolayer.G_N,
        "G_S_N_per_m": monolayer.G_S,
        "c_R_m_per_s": rayleigh_speed(monolayer.substrate),
        "c_T_m_per_s": monolayer.substrate.c_T,
        "c_L_m_per_s": monolayer.substrate.c_L,
    }
