"""The Rayleigh surface wave of an isotropic half-space."""
from __future__ import annotations

import math

from scipy.optimize import brentq

from .materials import Material

__all__ = ["rayleigh_speed"]


def rayleigh_speed(material: Material) -> float:
    """Rayleigh wave speed c_R (m/s) from the classical Rayleigh equation.

    With xi = c^2 / c_T^2 and kappa = c_T^2 / c_L^2 the Rayleigh equation
    (2 - xi)^2 = 4 sqrt(1 - xi) sqrt(1 - kappa xi), rationalised and divided by its trivial
    root xi = 0, is the cubic xi^3 - 8 xi^2 + (24 - 16 kappa) xi - 16 (1 - kappa) = 0. It is
    negative at 0 and equals 1 at xi = 1, and has exactly one root in (0, 1) for every
    nu in (-1, 0.5); that root is the Rayleigh wave (the others are spurious roots of the
    rationalisation, with xi > 1 or complex).
    """
    kappa = (material.c_T / material.c_L) ** 2

    def cubic(xi: float) -> float:
        return ((xi - 8.0) * xi + (24.0 - 16.0 * kappa)) * xi - 16.0 * (1.0 - kappa)

    xi = brentq(cubic, 0.0, 1.0, xtol=1e-16, rtol=4 * 2.220446049250313e-16)
    return material.c_T * math.sqrt(xi)
