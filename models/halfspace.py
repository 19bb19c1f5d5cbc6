"""Exact surface stiffness of an isotropic elastic half-space below the shear-wave line.

For a plane wave exp(i (omega t - k x)) with 0 <= omega <= c_T k, the traction that holds
the surface at the displacement (u0, w0 = i w0') is t = S(k, omega) (u0, w0'), with S real
symmetric (N/m^3; times the area per sphere it is a spring constant). Derivation: the
potentials phi ~ exp(k alpha z), psi ~ exp(k beta z) of the paper (z < 0 in the solid) give
u0 = -i k phi - k beta psi, w0 = k alpha phi - i k psi and
(sigma_zx, sigma_zz) = mu k^2 (-2 i alpha phi - (1 + beta^2) psi, (1 + beta^2) phi - 2 i beta psi)
(rows 1, 2, 4 and 5 of Eq. DRdet). Eliminating the potentials,

    S = mu k / (1 - alpha beta) [[alpha b, 1 + beta^2 - 2 alpha beta],
                                 [1 + beta^2 - 2 alpha beta, beta b]],    b = 1 - beta^2,

which in x = omega^2 / (c_T k)^2 = b and kappa = c_T^2 / c_L^2 is free of the 0/0 at
omega -> 0 (1 - alpha beta = x (1 + kappa - kappa x) / (1 + alpha beta)):

    S = mu k (1 + alpha beta) / (1 + kappa - kappa x)
        * [[alpha, kappa + x (1 - kappa)^2 / (alpha + beta)^2], [., beta]].

Checks (tests): at x = 0 it is the static plane-strain stiffness, whose inverse has the
normal compliance (1 - nu) / (mu k); det S = mu^2 k^2 [(1 + beta^2)^2 - 4 alpha beta] /
(alpha beta - 1) vanishes exactly at the Rayleigh wave; S is finite at beta = 0 and
decreases (negative definite d S / d omega^2) as befits a dynamic stiffness.
"""
from __future__ import annotations

import numpy as np

__all__ = ["surface_stiffness"]


def surface_stiffness(x, kappa: float):
    """Dimensionless surface stiffness S / (mu k) of the half-space.

    Parameters
    ----------
    x : ndarray
        omega^2 / (c_T k)^2, in [0, 1].
    kappa : float
        c_T^2 / c_L^2 of the substrate.

    Returns
    -------
    s_uu, s_uw, s_ww : ndarray
        Entries of S / (mu k) in the coordinates (u0, w0'), each shaped like `x`.
    """
    beta = np.sqrt(1.0 - x)
    alpha = np.sqrt(1.0 - kappa * x)
    common = (1.0 + alpha * beta) / (1.0 + kappa - kappa * x)
    s_uw = (kappa + x * (1.0 - kappa) ** 2 / (alpha + beta) ** 2) * common
    return alpha * common, s_uw, beta * common
