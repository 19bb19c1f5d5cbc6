"""Reference implementation of the paper's dispersion determinants, for tests and benchmarks.

Deliberately straightforward and independent of the fast solver in ``models/``: the matrices
of Eqs. DRdet_disc, DRdet_cont_RB, DRdet and DRdet_reduced are written out entry by entry as
printed, their determinants are taken with ``numpy.linalg.det``, and roots are found by a
dense scan plus ``scipy.optimize.brentq``. Only the fields of the ``Monolayer`` and
``Material`` dataclasses are used (sphere and substrate materials, diameter, radius,
area_per_sphere, mass, moment_of_inertia, K_N, K_S, G_N, G_S); the matrices are those of the
paper's square lattice (the 4 G_S of omega_theta^2), whatever ``packing`` says.

Units are SI: k in rad/m, omega in rad/s, lengths in m, masses in kg.

Two rewritings that change no value (only rounding) are made so that zero stiffnesses and
extreme parameters are allowed:

- phi_X omega_X^2 is written omega_X^2 - omega^2 (X = N, S, theta), so K_S = 0 is legal, and
  the substrate-coupling entries (4,4), (5,3) of Eq. DRdet, c^2 k^2 + phi_X omega_X^2 -
  omega_X^2, are written c^2 k^2 - omega^2, which avoids cancelling omega_X^2 against itself;
- 1 - cos(kD) of Eq. DRdet_disc is written 2 sin^2(kD/2).

Phase of the determinants
-------------------------
For real alpha and beta (0 <= omega <= c_T k) every entry of the 5x5 matrix M of Eq. DRdet is
real or imaginary, with the pattern of a diagonal phase change: with
D_r = diag(1, i, 1, i, 1) (rows) and D_c = diag(-i, 1, 1, -i, 1) (columns; the unknowns
(phi_hat, psi_hat, Q, Z, theta)), every entry of D_r M D_c has an imaginary part that is
exactly zero, even in floating point, because multiplying by +-i only swaps real and
imaginary parts. det(D_r) det(D_c) = i * i * (-i) * (-i) = 1, so det M = det(D_r M D_c) is
real: its phase is 0 or pi (i^0). The same holds for Eq. DRdet_reduced, and for the rigid
3x3 matrices (Eqs. DRdet_disc, DRdet_cont_RB), which are Hermitian as printed, with
D_r = diag(1, i, 1), D_c = diag(1, -i, 1) making them real symmetric. The ``secular_*``
functions return det(D_r M D_c) computed in real arithmetic (``real_det``: LU after an exact
power-of-two balancing of rows and columns, whose entries span some 40 decades);
``phase_check_elastic`` and ``phase_check_rigid`` verify that the discarded imaginary part of
every entry is exactly 0. Numerically, angle(det M) came out 0 or pi at every point tried,
with |Im det M| below the rounding level.

Consistency of the printed matrices
-----------------------------------
Row 3 of Eqs. DRdet_cont_RB and DRdet (entry +i k c_S^2 at the Z column) follows from the
discrete equations of motion (Eq. EOM_Disc) and makes the matrices Hermitian; the printed
continuum equation (Eq. EOM_Cont) has "+ dZ/dx" in the theta equation, which would give
-i k c_S^2 there and a non-Hermitian matrix. The determinants are followed here.
Rows 4 and 5 of Eq. DRdet are the boundary conditions (Eq. BC), sigma_zz and sigma_zx
divided by rho c_T^2 k^2, with the spring forces K_N (Z - w0) and K_S (Q - u0 + R theta)
replaced through rows 2 and 1 (``row4 = bc_zz + mu * row2``, ``row5 = bc_zx + mu * row1``,
mu = m / (rho A c_T^2 k^2)); this leaves the determinant unchanged.
``hermitian_form_elastic`` builds the same system in the unknowns (Q, Z, theta, u0, w0),
where it is Hermitian exactly when the surface compliance of the half-space
(``surface_compliance``) is, as it must be for a lossless substrate below c_T k; and
det M = k^2 (1 - alpha beta) mu^2 det H, a positive factor for 0 < omega <= c_T k. The
factor 1 - alpha beta is why det M vanishes like omega^2 at omega -> 0 for every monolayer
(the potentials phi and psi become degenerate), which limits the scan at small omega.

Surface displacements
---------------------
With u = d(phi)/dx - d(psi)/dz, w = d(phi)/dz + d(psi)/dx (half-space z < 0, waves
exp(k alpha z + i (omega t - k x))), u0 = -i k phi - k beta psi and w0 = k alpha phi - i k psi:
row 1 of Eq. DRdet is omega_S^2 times (-u0) plus the sphere terms, row 2 is omega_N^2 times
(-w0) plus the sphere terms (``test_reference`` checks this against the matrix).
"""
from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from monofit.models.system import Monolayer

__all__ = [
    "ELASTIC_ROW_PHASE",
    "ELASTIC_COL_PHASE",
    "RIGID_ROW_PHASE",
    "RIGID_COL_PHASE",
    "Parameters",
    "RootScan",
    "parameters",
    "matrix_elastic",
    "matrix_elastic_beta",
    "matrix_elastic_stack",
    "det_elastic",
    "det_elastic_beta",
    "secular_elastic",
    "secular_elastic_beta",
    "phase_check_elastic",
    "matrix_rigid",
    "det_rigid",
    "secular_rigid",
    "phase_check_rigid",
    "surface_displacement_matrix",
    "surface_compliance",
    "hermitian_form_elastic",
    "real_det",
    "det_noise",
    "roots_from_scan",
    "reference_roots_elastic",
    "reference_roots_rigid",
    "baseline_roots",
    "baseline_roots_vectorized",
    "null_vector_elastic",
    "surface_amplitudes",
    "mode_shape_elastic",
    "null_vector_rigid",
    "mode_shape_rigid",
    "time_baselines",
]

logger = logging.getLogger(__name__)

EPS = np.finfo(float).eps

#: Row and column phases that make the matrix of Eq. DRdet (and DRdet_reduced) real for real
#: alpha, beta. Their product is 1, so the determinant is unchanged.
ELASTIC_ROW_PHASE = np.array([1.0, 1.0j, 1.0, 1.0j, 1.0])
ELASTIC_COL_PHASE = np.array([-1.0j, 1.0, 1.0, -1.0j, 1.0])
#: The same for the rigid-base matrices (Eqs. DRdet_disc, DRdet_cont_RB).
RIGID_ROW_PHASE = np.array([1.0, 1.0j, 1.0])
RIGID_COL_PHASE = np.array([1.0, -1.0j, 1.0])


# --------------------------------------------------------------------------------------------
# The paper's symbols
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Parameters:
    """The symbols of the paper's determinants, from one ``Monolayer`` (SI units).

    omega_N2, omega_S2, omega_theta2 : omega_N^2, omega_S^2, omega_theta^2 (rad^2/s^2).
    c_N2, c_S2, c_theta2 : c_N^2, c_S^2, c_theta^2 (m^2/s^2); c_theta2 = -m R^2 c_S^2 / I <= 0.
    m, I, R, D, A : mass (kg), moment of inertia (kg m^2), radius, diameter (m), area (m^2).
    rho, c_L, c_T : substrate density (kg/m^3) and bulk wave speeds (m/s).
    """

    m: float
    I: float
    R: float
    D: float
    A: float
    rho: float
    c_L: float
    c_T: float
    omega_N2: float
    omega_S2: float
    omega_theta2: float
    c_N2: float
    c_S2: float
    c_theta2: float


def parameters(mono: Monolayer) -> Parameters:
    """The paper's symbols (Eqs. DRdet_disc, DRdet) for `mono`."""
    m = mono.mass
    I = mono.moment_of_inertia
    R = mono.radius
    c_S2 = mono.G_S / m * (2.0 * R) ** 2
    return Parameters(
        m=m,
        I=I,
        R=R,
        D=mono.diameter,
        A=mono.area_per_sphere,
        rho=mono.substrate.density,
        c_L=mono.substrate.c_L,
        c_T=mono.substrate.c_T,
        omega_N2=mono.K_N / m,
        omega_S2=mono.K_S / m,
        omega_theta2=(mono.K_S + 4.0 * mono.G_S) * R**2 / I,
        c_N2=mono.G_N / m * (2.0 * R) ** 2,
        c_S2=c_S2,
        c_theta2=-m * R**2 * c_S2 / I,
    )


def _check_k(k: float) -> float:
    k = float(k)
    if not (k > 0 and math.isfinite(k)):
        raise ValueError(f"`k` must be positive and finite, got {k!r}")
    return k


def _alpha_beta_from_omega(p: Parameters, k: float, omega: float) -> tuple[float, float]:
    """alpha, beta (real) for 0 <= omega <= c_T k; 8 ulp of c_T k are let through as c_T k."""
    omega = float(omega)
    ratio2 = (omega / (p.c_T * k)) ** 2
    if not (omega >= 0 and ratio2 <= 1.0 + 16 * EPS):
        raise ValueError(
            f"`omega` must lie in [0, c_T k] = [0, {p.c_T * k!r}] (real alpha, beta), "
            f"got {omega!r}"
        )
    beta = math.sqrt(max(1.0 - ratio2, 0.0))
    alpha = math.sqrt(1.0 - (omega / (p.c_L * k)) ** 2)
    return alpha, beta


def _alpha_from_beta(p: Parameters, beta):
    """alpha = sqrt(1 - (c_T/c_L)^2 (1 - beta^2)), the same omega as beta."""
    kappa = (p.c_T / p.c_L) ** 2
    return np.sqrt(1.0 - kappa * (1.0 - np.asarray(beta) ** 2))


# --------------------------------------------------------------------------------------------
# Elastic substrate: Eq. DRdet (full) and Eq. DRdet_reduced
# --------------------------------------------------------------------------------------------
def _elastic_literal(p: Parameters, k: float, w2: float, alpha: float, beta: float,
                     full: bool) -> np.ndarray:
    """The 5x5 matrix of Eq. DRdet / DRdet_reduced, entry by entry (scalar arguments).

    w2 is omega^2. Rows: Q, Z, theta equations, sigma_zz, sigma_zx boundary conditions.
    Columns: phi_hat, psi_hat, Q, Z, theta.
    """
    R = p.R
    wS2, wN2 = p.omega_S2, p.omega_N2
    phiS_wS2 = wS2 - w2                   # phi_S omega_S^2
    phiN_wN2 = wN2 - w2                   # phi_N omega_N^2
    phiT_wT2 = p.omega_theta2 - w2        # phi_theta omega_theta^2
    I_m = p.I / p.m
    mu = p.m / (p.rho * p.A * p.c_T**2 * k**2)   # m / (rho A c_T^2 k^2)
    if full:
        cN2k2 = p.c_N2 * k**2
        cS2k2 = p.c_S2 * k**2
        cT2k2 = p.c_theta2 * k**2
        ikcS2 = 1j * k * p.c_S2
    else:  # Eq. DRdet_reduced: the spatial-derivative terms dropped
        cN2k2 = cS2k2 = cT2k2 = 0.0
        ikcS2 = 0.0j
    one_b2 = 1.0 + beta**2
    return np.array(
        [
            [1j * k * wS2, k * beta * wS2, cN2k2 + phiS_wS2, 0.0, R * wS2],
            [-k * alpha * wN2, 1j * k * wN2, 0.0, cS2k2 + phiN_wN2, -ikcS2],
            [1j * k * R * wS2, k * R * beta * wS2, R * wS2, ikcS2, I_m * (cT2k2 + phiT_wT2)],
            # (4,4): c_S^2 k^2 + phi_N omega_N^2 - omega_N^2 = c_S^2 k^2 - omega^2
            [one_b2, -2j * beta, 0.0, mu * (cS2k2 - w2), -mu * ikcS2],
            # (5,3): c_N^2 k^2 + phi_S omega_S^2 - omega_S^2 = c_N^2 k^2 - omega^2
            [-2j * alpha, -one_b2, mu * (cN2k2 - w2), 0.0, 0.0],
        ],
        dtype=complex,
    )


def matrix_elastic(mono: Monolayer, k: float, omega: float, full: bool = True) -> np.ndarray:
    """Matrix of Eq. DRdet (``full=True``) or Eq. DRdet_reduced (``full=False``).

    Parameters
    ----------
    mono : Monolayer
    k : float
        Wavenumber (rad/m), positive.
    omega : float
        Angular frequency (rad/s) in [0, c_T k], where alpha and beta are real.
    full : bool
        Keep the spatial-derivative terms (Eq. DRdet) or drop them (Eq. DRdet_reduced).

    Returns
    -------
    ndarray, shape (5, 5), complex
        Rows: Q, Z, theta equations, sigma_zz, sigma_zx; columns: phi_hat, psi_hat, Q, Z, theta.
    """
    p = parameters(mono)
    k = _check_k(k)
    alpha, beta = _alpha_beta_from_omega(p, k, omega)
    return _elastic_literal(p, k, float(omega) ** 2, alpha, beta, full)


def matrix_elastic_beta(mono: Monolayer, k: float, beta: float, full: bool = True) -> np.ndarray:
    """Matrix of Eq. DRdet at omega = c_T k sqrt(1 - beta^2), beta in [0, 1].

    In beta the entries are analytic at omega = c_T k (beta = 0), where they have a square-root
    branch point in omega.
    """
    p = parameters(mono)
    k = _check_k(k)
    beta = float(beta)
    if not 0.0 <= beta <= 1.0:
        raise ValueError(f"`beta` must lie in [0, 1], got {beta!r}")
    w2 = (p.c_T * k) ** 2 * (1.0 - beta) * (1.0 + beta)
    return _elastic_literal(p, k, w2, float(_alpha_from_beta(p, beta)), beta, full)


def matrix_elastic_stack(p: Parameters, k: float, w2, alpha, beta,
                         full: bool = True) -> np.ndarray:
    """The matrices of Eq. DRdet for arrays of (omega^2, alpha, beta) at one k, stacked.

    The same entries as ``_elastic_literal``, filled by broadcasting.

    Parameters
    ----------
    p : Parameters
    k : float
        Wavenumber (rad/m).
    w2, alpha, beta : ndarray, shape (n,)
        omega^2 (rad^2/s^2) and the matching alpha, beta.

    Returns
    -------
    ndarray, shape (n, 5, 5), complex
    """
    w2 = np.asarray(w2, dtype=float)
    alpha = np.asarray(alpha, dtype=float)
    beta = np.asarray(beta, dtype=float)
    n = w2.shape[0]
    R = p.R
    wS2, wN2 = p.omega_S2, p.omega_N2
    mu = p.m / (p.rho * p.A * p.c_T**2 * k**2)
    if full:
        cN2k2, cS2k2, cT2k2 = p.c_N2 * k**2, p.c_S2 * k**2, p.c_theta2 * k**2
        ikcS2 = 1j * k * p.c_S2
    else:
        cN2k2 = cS2k2 = cT2k2 = 0.0
        ikcS2 = 0.0j
    M = np.zeros((n, 5, 5), dtype=complex)
    M[:, 0, 0] = 1j * k * wS2
    M[:, 0, 1] = k * beta * wS2
    M[:, 0, 2] = cN2k2 + (wS2 - w2)
    M[:, 0, 4] = R * wS2
    M[:, 1, 0] = -k * alpha * wN2
    M[:, 1, 1] = 1j * k * wN2
    M[:, 1, 3] = cS2k2 + (wN2 - w2)
    M[:, 1, 4] = -ikcS2
    M[:, 2, 0] = 1j * k * R * wS2
    M[:, 2, 1] = k * R * beta * wS2
    M[:, 2, 2] = R * wS2
    M[:, 2, 3] = ikcS2
    M[:, 2, 4] = p.I / p.m * (cT2k2 + (p.omega_theta2 - w2))
    M[:, 3, 0] = 1.0 + beta**2
    M[:, 3, 1] = -2j * beta
    M[:, 3, 3] = mu * (cS2k2 - w2)
    M[:, 3, 4] = -mu * ikcS2
    M[:, 4, 0] = -2j * alpha
    M[:, 4, 1] = -(1.0 + beta**2)
    M[:, 4, 2] = mu * (cN2k2 - w2)
    return M


def det_elastic(mono: Monolayer, k: float, omega: float, full: bool = True) -> complex:
    """Complex determinant of Eq. DRdet (or DRdet_reduced) at (k, omega); real in theory."""
    return complex(np.linalg.det(matrix_elastic(mono, k, omega, full)))


def det_elastic_beta(mono: Monolayer, k: float, beta: float, full: bool = True) -> complex:
    """Complex determinant of Eq. DRdet at omega = c_T k sqrt(1 - beta^2)."""
    return complex(np.linalg.det(matrix_elastic_beta(mono, k, beta, full)))


def _rotate(M: np.ndarray, row: np.ndarray, col: np.ndarray) -> np.ndarray:
    """D_r M D_c for diagonal phase matrices given by their diagonals (works on stacks)."""
    return row[:, None] * M * col[None, :]


def _balance(R: np.ndarray, sweeps: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Scale rows and columns of real R (stacked or single) by powers of two to near-unit norms.

    Returns (B, e) with det R = det B * 2**e exactly: a power-of-two scaling changes no digit,
    and it makes the pivoting of the LU factorisation, and the SVD of ``det_noise``, insensitive
    to the units of the rows and columns (entries of Eq. DRdet span some 40 decades).
    """
    r = np.zeros(R.shape[:-1], dtype=int)
    c = np.zeros(R.shape[:-2] + R.shape[-1:], dtype=int)
    for _ in range(sweeps):
        B = np.ldexp(R, r[..., :, None] + c[..., None, :])
        r -= np.frexp(np.linalg.norm(B, axis=-1))[1]
        B = np.ldexp(R, r[..., :, None] + c[..., None, :])
        c -= np.frexp(np.linalg.norm(B, axis=-2))[1]
    return np.ldexp(R, r[..., :, None] + c[..., None, :]), -(r.sum(axis=-1) + c.sum(axis=-1))


def real_det(R: np.ndarray):
    """det of real R (stacked or single) by LU after an exact power-of-two balancing."""
    B, e = _balance(R)
    return np.ldexp(np.linalg.det(B), e)


def secular_elastic(mono: Monolayer, k: float, omega: float, full: bool = True) -> float:
    """Real secular function of Eq. DRdet: det(D_r M D_c), which equals det M (module doc).

    Its sign changes in (0, c_T k) are the roots of the dispersion relation.
    """
    M = _rotate(matrix_elastic(mono, k, omega, full), ELASTIC_ROW_PHASE, ELASTIC_COL_PHASE)
    return float(real_det(M.real))


def secular_elastic_beta(mono: Monolayer, k: float, beta: float, full: bool = True) -> float:
    """``secular_elastic`` at omega = c_T k sqrt(1 - beta^2); analytic in beta on [0, 1]."""
    M = _rotate(matrix_elastic_beta(mono, k, beta, full), ELASTIC_ROW_PHASE, ELASTIC_COL_PHASE)
    return float(real_det(M.real))


def phase_check_elastic(mono: Monolayer, k: float, omega: float, full: bool = True) -> dict:
    """Evidence that ``secular_elastic`` discards nothing.

    Returns
    -------
    dict
        ``max_abs_imag_entry``: largest |Im| of an entry of D_r M D_c (exactly 0.0 expected);
        ``phase_product``: det(D_r) det(D_c) (exactly 1); ``det``: complex det M;
        ``secular``: the real function; ``noise``: its rounding level (``det_noise``);
        ``imag_over_noise``: |Im det M| / noise and ``difference_over_noise``:
        |det M - secular| / noise (below 1 when only rounding separates them).
    """
    M = matrix_elastic(mono, k, omega, full)
    return _phase_report(M, ELASTIC_ROW_PHASE, ELASTIC_COL_PHASE)


def _phase_report(M: np.ndarray, row: np.ndarray, col: np.ndarray) -> dict:
    rotated = _rotate(M, row, col)
    det = complex(np.linalg.det(M))
    secular = float(real_det(rotated.real))
    noise = float(det_noise(rotated.real))
    return {
        "max_abs_imag_entry": float(np.max(np.abs(rotated.imag))),
        "phase_product": complex(np.prod(row) * np.prod(col)),
        "det": det,
        "secular": secular,
        "noise": noise,
        "imag_over_noise": abs(det.imag) / noise,
        "difference_over_noise": abs(det - secular) / noise,
    }


# --------------------------------------------------------------------------------------------
# Rigid base: Eq. DRdet_disc (discrete) and Eq. DRdet_cont_RB (effective medium)
# --------------------------------------------------------------------------------------------
def _rigid_literal(p: Parameters, k: float, w2: float, discrete: bool) -> np.ndarray:
    """The 3x3 matrix of Eq. DRdet_disc or DRdet_cont_RB; w2 = omega^2. Columns Q, Z, theta."""
    R = p.R
    wS2 = p.omega_S2
    phiS_wS2 = wS2 - w2
    phiN_wN2 = p.omega_N2 - w2
    phiT_wT2 = p.omega_theta2 - w2
    I_m = p.I / p.m
    if discrete:
        one_minus_cos = 2.0 * math.sin(0.5 * k * p.D) ** 2   # 1 - cos(kD)
        i_sin = 1j * math.sin(k * p.D)
        return np.array(
            [
                [p.c_N2 / (2 * R**2) * one_minus_cos + phiS_wS2, 0.0, R * wS2],
                [0.0, p.c_S2 / (2 * R**2) * one_minus_cos + phiN_wN2, -p.c_S2 / (2 * R) * i_sin],
                [R * wS2, p.c_S2 / (2 * R) * i_sin,
                 I_m * (p.c_theta2 / (2 * R**2) * one_minus_cos + phiT_wT2)],
            ],
            dtype=complex,
        )
    return np.array(
        [
            [p.c_N2 * k**2 + phiS_wS2, 0.0, R * wS2],
            [0.0, p.c_S2 * k**2 + phiN_wN2, -1j * k * p.c_S2],
            [R * wS2, 1j * k * p.c_S2, I_m * (p.c_theta2 * k**2 + phiT_wT2)],
        ],
        dtype=complex,
    )


def _rigid_stack(p: Parameters, k: float, w2: np.ndarray, discrete: bool) -> np.ndarray:
    """``_rigid_literal`` for an array of omega^2 (shape (n,)), stacked: shape (n, 3, 3)."""
    w2 = np.asarray(w2, dtype=float)
    R = p.R
    wS2 = p.omega_S2
    I_m = p.I / p.m
    if discrete:
        one_minus_cos = 2.0 * math.sin(0.5 * k * p.D) ** 2
        lat_N = p.c_N2 / (2 * R**2) * one_minus_cos
        lat_S = p.c_S2 / (2 * R**2) * one_minus_cos
        lat_T = p.c_theta2 / (2 * R**2) * one_minus_cos
        coupling = p.c_S2 / (2 * R) * (1j * math.sin(k * p.D))
    else:
        lat_N, lat_S, lat_T = p.c_N2 * k**2, p.c_S2 * k**2, p.c_theta2 * k**2
        coupling = 1j * k * p.c_S2
    M = np.zeros((w2.shape[0], 3, 3), dtype=complex)
    M[:, 0, 0] = lat_N + (wS2 - w2)
    M[:, 0, 2] = R * wS2
    M[:, 1, 1] = lat_S + (p.omega_N2 - w2)
    M[:, 1, 2] = -coupling
    M[:, 2, 0] = R * wS2
    M[:, 2, 1] = coupling
    M[:, 2, 2] = I_m * (lat_T + (p.omega_theta2 - w2))
    return M


def matrix_rigid(mono: Monolayer, k: float, omega: float, discrete: bool = True) -> np.ndarray:
    """Matrix of Eq. DRdet_disc (``discrete=True``) or Eq. DRdet_cont_RB.

    Parameters
    ----------
    k : float
        Wavenumber (rad/m), >= 0.
    omega : float
        Angular frequency (rad/s).

    Returns
    -------
    ndarray, shape (3, 3), complex (Hermitian)
        Rows: Q, Z, theta equations; columns Q, Z, theta.
    """
    k = float(k)
    if not (k >= 0 and math.isfinite(k)):
        raise ValueError(f"`k` must be non-negative and finite, got {k!r}")
    return _rigid_literal(parameters(mono), k, float(omega) ** 2, discrete)


def det_rigid(mono: Monolayer, k: float, omega: float, discrete: bool = True) -> complex:
    """Complex determinant of Eq. DRdet_disc / DRdet_cont_RB; real in theory (Hermitian)."""
    return complex(np.linalg.det(matrix_rigid(mono, k, omega, discrete)))


def secular_rigid(mono: Monolayer, k: float, omega: float, discrete: bool = True) -> float:
    """Real secular function of the rigid-base determinant: det(D_r M D_c) = det M."""
    M = _rotate(matrix_rigid(mono, k, omega, discrete), RIGID_ROW_PHASE, RIGID_COL_PHASE)
    return float(real_det(M.real))


def phase_check_rigid(mono: Monolayer, k: float, omega: float, discrete: bool = True) -> dict:
    """As ``phase_check_elastic``, for the rigid-base matrices."""
    return _phase_report(matrix_rigid(mono, k, omega, discrete), RIGID_ROW_PHASE, RIGID_COL_PHASE)


# --------------------------------------------------------------------------------------------
# A Hermitian form of the elastic problem (consistency check of the printed matrix)
# --------------------------------------------------------------------------------------------
def surface_displacement_matrix(mono: Monolayer, k: float, omega: float) -> np.ndarray:
    """C with (u0, w0) = C (phi_hat, psi_hat): rows [-i k, -k beta], [k alpha, -i k].

    From u = d(phi)/dx - d(psi)/dz and w = d(phi)/dz + d(psi)/dx at z = 0 (module doc).

    Returns
    -------
    ndarray, shape (2, 2), complex (1/m)
    """
    p = parameters(mono)
    k = _check_k(k)
    alpha, beta = _alpha_beta_from_omega(p, k, omega)
    return np.array([[-1j * k, -k * beta], [k * alpha, -1j * k]])


def surface_compliance(mono: Monolayer, k: float, omega: float) -> np.ndarray:
    """Surface compliance G of the half-space: (u0, w0) = G (sigma_zx, sigma_zz).

    From the potentials of the paper (u0, w0 as in the module doc, sigma_zx, sigma_zz as rows
    4, 5 of Eq. DRdet times rho c_T^2 k^2). Hermitian and finite except at the Rayleigh
    root for 0 < omega < c_T k.

    Returns
    -------
    ndarray, shape (2, 2), complex (m/Pa)
    """
    p = parameters(mono)
    k = _check_k(k)
    alpha, beta = _alpha_beta_from_omega(p, k, omega)
    mu_k2 = p.rho * p.c_T**2 * k**2
    displacement = surface_displacement_matrix(mono, k, omega)             # (u0, w0)
    traction = mu_k2 * np.array([[-2j * alpha, -(1 + beta**2)],            # sigma_zx
                                 [1 + beta**2, -2j * beta]])               # sigma_zz
    return displacement @ np.linalg.inv(traction)


def hermitian_form_elastic(mono: Monolayer, k: float, omega: float,
                           full: bool = True) -> np.ndarray:
    """The elastic-substrate problem in the unknowns (Q, Z, theta, u0, w0), per unit mass.

    [[M_rb, -E^T K / m], [-K E / m, (A G^-1 + K) / m]], with M_rb the effective-medium
    rigid-base matrix (Eq. DRdet_cont_RB, or its k = 0 form if not `full`), E (Q, Z, theta) =
    (Q + R theta, Z) the contact-point displacement, K = diag(K_S, K_N) and G the
    ``surface_compliance``. Built from Eq. BC, not from the printed 5x5 matrix; Hermitian if
    and only if G is, and singular exactly where Eq. DRdet is (away from the Rayleigh root).

    Returns
    -------
    ndarray, shape (5, 5), complex
    """
    p = parameters(mono)
    rigid = _rigid_literal(p, k if full else 0.0, float(omega) ** 2, discrete=False)
    E = np.array([[1.0, 0.0, p.R], [0.0, 1.0, 0.0]])
    K = np.diag([mono.K_S, mono.K_N])
    G_inv = np.linalg.inv(surface_compliance(mono, k, omega))
    H = np.zeros((5, 5), dtype=complex)
    H[:3, :3] = rigid
    H[:3, 3:] = -E.T @ K / p.m
    H[3:, :3] = -K @ E / p.m
    H[3:, 3:] = (p.A * G_inv + K) / p.m
    return H


# --------------------------------------------------------------------------------------------
# Roots
# --------------------------------------------------------------------------------------------
def det_noise(R: np.ndarray) -> np.ndarray:
    """Rounding-error scale of ``real_det`` for real matrices, stacked or single.

    4 n eps sum_ij |R_ij| |adj(R)_ji|: four times the first-order change of det R under a
    relative perturbation eps of every entry, with the adjugate taken from the SVD (of the
    balanced matrix, see ``_balance``) so that it is exact also where det R = 0. Compared with
    80-digit arithmetic for Eq. DRdet (silica, and weightless isolated spheres, k from 1e5 to
    2.9e6 rad/m, 160 points), the actual error of ``real_det`` stayed below 1/10 of it; a
    value of the secular function smaller than it has no reliable sign.

    Parameters
    ----------
    R : ndarray, shape (..., n, n), real

    Returns
    -------
    ndarray, shape (...)
    """
    B, e = _balance(R)
    return np.ldexp(_first_order_noise(B), e)


def _first_order_noise(B: np.ndarray) -> np.ndarray:
    """``det_noise`` of balanced B (stacked or single), before the power-of-two rescaling."""
    n = B.shape[-1]
    U, s, Vh = np.linalg.svd(B)
    others = np.where(np.eye(n, dtype=bool), 1.0, s[..., None, :])
    P = np.prod(others, axis=-1)                    # prod_{j != l} s_j
    sign = np.linalg.det(U) * np.linalg.det(Vh)
    adj = sign[..., None, None] * np.einsum("...ji,...i,...ki->...jk", Vh, P, U)
    first_order = np.sum(np.abs(B) * np.abs(np.swapaxes(adj, -1, -2)), axis=(-2, -1))
    return 4 * n * EPS * first_order


def det_and_noise(R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``real_det`` and a rounding scale of a stack of real matrices, shape (m, n, n), that
    decides every sign as ``det_noise`` does, with one balancing and the SVD only where needed.

    By Hadamard's inequality every minor of B deleting row i is at most prod_{r != i} |B_r|
    (row norms), so sum_ij |B_ij| |adj(B)_ji| <= sum_i (sum_j |B_ij|) prod_{r != i} |B_r|:
    ``det_noise`` is at most 4 n eps times that bound. Where |det| exceeds twice the bound (the
    factor 2 covers the SVD's rounding of the adjugate) the sign is reliable whatever the exact
    noise, and the bound is returned; elsewhere the exact ``det_noise``. The comparisons
    |det| > noise, and so the roots and the unreliable stretches of a scan, are those of
    ``det_noise`` (asserted on a whole scan in tests/models/test_reference.py).
    """
    B, e = _balance(R)
    values = np.ldexp(np.linalg.det(B), e)
    n = B.shape[-1]
    rows = np.linalg.norm(B, axis=-1)
    others = np.where(np.eye(n, dtype=bool), 1.0, rows[..., None, :])
    bound = 2 * 4 * n * EPS * np.sum(np.abs(B).sum(axis=-1) * np.prod(others, axis=-1),
                                     axis=-1)
    noise = np.ldexp(bound, e)
    near = np.flatnonzero(np.abs(values) <= noise)
    if near.size:
        noise[near] = np.ldexp(_first_order_noise(B[near]), e[near])
    return values, noise


def roots_from_scan(f, grid: np.ndarray, values: np.ndarray, noise: np.ndarray | None = None,
                    noise_f=None, *, xtol: float = 1e-300, rtol: float = 4 * EPS,
                    pole_ratio: float = 1e-6):
    """Refine every sign change of a scanned real function with brentq; reject poles.

    Scan points whose |f| does not exceed `noise` are skipped, so a sign change is taken only
    between the nearest two scan points whose signs are reliable (a root in a noisy stretch
    is then located to within that stretch). A converged point x0 is a root if
    |f(x0)| < pole_ratio * max(|f(a)|, |f(b)|) of its bracket [a, b], or if |f(x0)| is at the
    rounding level ``noise_f(x0)``; otherwise f changed sign through a pole and x0 is
    rejected.

    Parameters
    ----------
    f : callable
        Scalar real function of the scan variable.
    grid : ndarray, shape (n,)
        Increasing scan points.
    values : ndarray, shape (n,)
        f at `grid`.
    noise : ndarray, shape (n,), optional
        Rounding-error scale of f at `grid` (``det_noise``); None trusts every nonzero value.
    noise_f : callable, optional
        Rounding-error scale of f at one point.

    Returns
    -------
    roots : list of float
    rejected : list of tuple
        (x0, |f(x0)| / max(|f(a)|, |f(b)|)) of every rejected sign change.
    """
    values = np.asarray(values, dtype=float)
    if noise is None:
        noise = np.zeros_like(values)
    reliable = np.flatnonzero(np.abs(values) > noise)
    signs = np.sign(values[reliable])
    changes = np.flatnonzero(signs[1:] != signs[:-1])   # consecutive reliable points
    roots, rejected = [], []
    for i, j in zip(reliable[changes], reliable[changes + 1]):
        a, b = float(grid[i]), float(grid[j])
        x0 = brentq(f, a, b, xtol=xtol, rtol=rtol)
        f0 = abs(f(x0))
        ratio = f0 / max(abs(values[i]), abs(values[j]))
        if ratio < pole_ratio or (noise_f is not None and f0 <= noise_f(x0)):
            roots.append(x0)
            if j > i + 1:
                logger.info("root %r located only to [%r, %r]: rounding noise between", x0, a, b)
        else:
            rejected.append((x0, ratio))
            logger.info("sign change at %r rejected: |f| ratio %.3g (a pole)", x0, ratio)
    return sorted(roots), rejected


@dataclass(frozen=True)
class RootScan:
    """Roots of one scan, with what the scan could not see.

    roots : ndarray, shape (n,)
        Angular frequencies (rad/s), increasing.
    rejected : tuple of (float, float)
        (omega, |f(omega)| / |f| at the bracket ends) of sign changes rejected as poles.
    unreliable : tuple of (float, float)
        (omega_low, omega_high) stretches where the secular function is below its rounding
        level (``det_noise``) at every scan point: an odd number of roots there is found to
        within the stretch, an even number is not seen.
    """

    roots: np.ndarray
    rejected: tuple
    unreliable: tuple


def _unreliable_stretches(omega: np.ndarray, unreliable: np.ndarray) -> tuple:
    """Maximal runs of unreliable scan points, as (omega at the reliable point before, after)."""
    stretches = []
    i, n = 0, omega.size
    while i < n:
        if not unreliable[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and unreliable[j + 1]:
            j += 1
        stretches.append((float(omega[max(i - 1, 0)]), float(omega[min(j + 1, n - 1)])))
        i = j + 1
    return tuple(stretches)


def _finish(what: str, omega_grid: np.ndarray, unreliable: np.ndarray, roots: np.ndarray,
            rejected: list, span: float) -> RootScan:
    stretches = _unreliable_stretches(omega_grid, unreliable)
    wide = [s for s in stretches if s[1] - s[0] > 1e-3 * span]
    if wide:
        logger.warning("%s: the determinant is below its rounding level for omega in %s rad/s; "
                       "roots there may be missed", what, wide)
    return RootScan(roots, tuple(rejected), stretches)


def _elastic_scan_angles(n_scan: int, n_log: int, t_min: float) -> np.ndarray:
    """Scan angles theta in (0, pi/2], beta = cos(theta), omega / (c_T k) = sin(theta).

    Uniform in beta on [0, 1) (beta = 0 included), plus log-spaced omega / (c_T k) from
    `t_min` to 0.1 for the region omega -> 0 that a uniform beta grid covers coarsely.
    """
    beta = np.linspace(0.0, 1.0, n_scan + 1)[:-1]
    t_log = np.logspace(math.log10(t_min), -1.0, n_log)
    theta = np.concatenate([np.arccos(beta), np.arcsin(t_log)])
    return np.unique(theta)


def reference_roots_elastic(mono: Monolayer, k: float, full: bool = True, n_scan: int = 20000,
                            n_log: int = 2000, t_min: float = 1e-4,
                            return_scan: bool = False):
    """All roots omega in (0, c_T k) of Eq. DRdet (or DRdet_reduced) at one k.

    A dense scan of ``secular_elastic`` uniform in beta (plus log-spaced points for small
    omega / (c_T k), down to `t_min`), then brentq (rtol = 4 eps) on every sign change
    between scan points whose sign is above the rounding level (``det_noise``), then
    rejection of sign changes that are poles (``roots_from_scan``). The refinement runs in
    the angle theta with beta = cos(theta), omega = c_T k sin(theta): the determinant is
    analytic in theta on [0, pi/2], and omega keeps full relative precision at both ends.
    Roots below t_min c_T k, and pairs of roots closer than the scan spacing, are not seen.

    Rounding: at omega -> 0, alpha, beta -> 1 and the phi and psi columns become parallel, so
    det M vanishes like omega^2 for every monolayer while its rounding error stays near eps
    times its size at omega ~ c_T k (relative error ~1e-8 at omega = 1e-4 c_T k, checked
    against 60-digit arithmetic; the sign is noise below ~1e-7 c_T k). For isolated spheres
    much lighter than the substrate (omega_S >> c_T k) the rolling block of the Q and theta
    columns cancels as well, by (omega / omega_S)^2. Such stretches are logged (a warning if
    wider than 1e-3 c_T k) and listed in the ``RootScan``.

    Parameters
    ----------
    k : float
        Wavenumber (rad/m).
    n_scan : int
        Number of scan points uniform in beta.

    Returns
    -------
    ndarray, shape (n_roots,)
        Increasing angular frequencies (rad/s); a ``RootScan`` if `return_scan`.
    """
    p = parameters(mono)
    k = _check_k(k)
    kappa = (p.c_T / p.c_L) ** 2
    ctk = p.c_T * k

    def real_matrix(theta: float) -> np.ndarray:
        t, beta = math.sin(theta), math.cos(theta)
        M = _elastic_literal(p, k, (ctk * t) ** 2, math.sqrt(1.0 - kappa * t * t), beta, full)
        return _rotate(M, ELASTIC_ROW_PHASE, ELASTIC_COL_PHASE).real

    def f(theta: float) -> float:
        return float(real_det(real_matrix(theta)))

    def noise_f(theta: float) -> float:
        return float(det_noise(real_matrix(theta)))

    theta = _elastic_scan_angles(n_scan, n_log, t_min)
    t, beta = np.sin(theta), np.cos(theta)
    stack = matrix_elastic_stack(p, k, (ctk * t) ** 2, np.sqrt(1.0 - kappa * t * t), beta, full)
    stack = _rotate(stack, ELASTIC_ROW_PHASE, ELASTIC_COL_PHASE).real
    values, noise = det_and_noise(stack)
    roots, rejected = roots_from_scan(f, theta, values, noise, noise_f)
    omega = ctk * np.sin(np.asarray(roots, dtype=float))
    scan = _finish(f"Eq. {'DRdet' if full else 'DRdet_reduced'} at k = {k!r} rad/m",
                   ctk * t, np.abs(values) <= noise, omega,
                   [(ctk * math.sin(x), r) for x, r in rejected], ctk)
    return scan if return_scan else omega


def reference_roots_rigid(mono: Monolayer, k: float, discrete: bool = True, n_scan: int = 20000,
                          n_log: int = 2000, return_scan: bool = False):
    """All roots omega > 0 of Eq. DRdet_disc (or DRdet_cont_RB) at one k, by root finding.

    The determinant is a cubic in x = omega^2 whose real roots are bounded by the Gershgorin
    radius g of D^-1/2 K D^-1/2 (D = diag(1, 1, I/m), K the matrix at omega = 0). The real
    secular function is scanned in x, uniform on (0, 1.001 g] plus log-spaced from 1e-16 g,
    and each sign change refined by brentq (rtol = 4 eps); no eigen-solver is used. Roots
    x < 0 (the effective medium is unstable at large k, where c_theta^2 k^2 < 0 wins) are not
    returned.

    Returns
    -------
    ndarray, shape (n_roots,)
        Increasing angular frequencies (rad/s); a root at omega = 0 (the rolling mode of
        isolated spheres) is not returned. A ``RootScan`` if `return_scan`.
    """
    p = parameters(mono)
    k = float(k)
    if not (k >= 0 and math.isfinite(k)):
        raise ValueError(f"`k` must be non-negative and finite, got {k!r}")

    def real_matrix(x: float) -> np.ndarray:
        return _rotate(_rigid_literal(p, k, x, discrete), RIGID_ROW_PHASE, RIGID_COL_PHASE).real

    def f(x: float) -> float:
        return float(real_det(real_matrix(x)))

    def noise_f(x: float) -> float:
        return float(det_noise(real_matrix(x)))

    # Gershgorin bound on the eigenvalues of D^-1/2 K D^-1/2 (K the static matrix, made real
    # symmetric by the phase change; D = diag(1, 1, I/m)): every root x = omega^2 is below it.
    # (The trace is no bound: at large k the effective medium's K has a negative eigenvalue.)
    static = _rotate(_rigid_literal(p, k, 0.0, discrete), RIGID_ROW_PHASE, RIGID_COL_PHASE).real
    inv_sqrt_d = np.array([1.0, 1.0, math.sqrt(p.m / p.I)])
    scaled = inv_sqrt_d[:, None] * static * inv_sqrt_d[None, :]
    x_max = 1.001 * float(np.max(np.sum(np.abs(scaled), axis=1)))
    grid = np.unique(np.concatenate([
        np.linspace(0.0, x_max, n_scan + 1)[1:],
        np.logspace(math.log10(1e-16 * x_max), math.log10(1e-3 * x_max), n_log),
    ]))
    stack = _rotate(_rigid_stack(p, k, grid, discrete), RIGID_ROW_PHASE, RIGID_COL_PHASE).real
    values, noise = det_and_noise(stack)
    roots, rejected = roots_from_scan(f, grid, values, noise, noise_f)
    omega = np.sqrt(np.asarray(roots, dtype=float))
    scan = _finish(f"Eq. {'DRdet_disc' if discrete else 'DRdet_cont_RB'} at k = {k!r} rad/m",
                   np.sqrt(grid), np.abs(values) <= noise, omega,
                   [(math.sqrt(x), r) for x, r in rejected], math.sqrt(x_max))
    return scan if return_scan else omega


# --------------------------------------------------------------------------------------------
# The speed benchmark's baseline
# --------------------------------------------------------------------------------------------
def baseline_roots(mono: Monolayer, k_values, n_freq: int = 400) -> list[np.ndarray]:
    """Benchmark baseline: roots of Eq. DRdet the way a physicist would first write it.

    For each k, the determinant of the full matrix (``det_elastic``, real part) at
    omega_i = c_T k i / n_freq, i = 1..n_freq, in a Python loop; brentq with its default
    tolerances on every sign change. Nothing is rejected, and pairs of roots between two
    samples are missed.

    Parameters
    ----------
    k_values : array_like, shape (n_k,)
        Wavenumbers (rad/m).

    Returns
    -------
    list of ndarray
        Roots omega (rad/s) at each k, increasing.
    """
    c_T = mono.substrate.c_T
    out = []
    for k in k_values:
        k = float(k)

        def f(omega: float) -> float:
            return det_elastic(mono, k, omega, True).real

        omegas = [c_T * k * i / n_freq for i in range(1, n_freq + 1)]
        values = [f(w) for w in omegas]
        roots = []
        for i in range(n_freq - 1):
            if values[i] * values[i + 1] < 0:
                roots.append(brentq(f, omegas[i], omegas[i + 1]))
        out.append(np.array(roots))
    return out


def baseline_roots_vectorized(mono: Monolayer, k_values, n_freq: int = 400) -> list[np.ndarray]:
    """``baseline_roots`` with the n_freq determinants of each k in one batched det call."""
    p = parameters(mono)
    out = []
    for k in k_values:
        k = float(k)

        def f(omega: float) -> float:
            return det_elastic(mono, k, omega, True).real

        omegas = p.c_T * k * np.arange(1, n_freq + 1) / n_freq
        ratio2 = np.minimum((omegas / (p.c_T * k)) ** 2, 1.0)
        beta = np.sqrt(1.0 - ratio2)
        alpha = np.sqrt(1.0 - (omegas / (p.c_L * k)) ** 2)
        values = np.linalg.det(matrix_elastic_stack(p, k, omegas**2, alpha, beta, True)).real
        roots = [brentq(f, omegas[i], omegas[i + 1])
                 for i in np.flatnonzero(values[:-1] * values[1:] < 0)]
        out.append(np.array(roots))
    return out


def time_baselines(mono: Monolayer, k_values, n_freq: int = 400) -> dict:
    """Wall-clock seconds and root counts of both baselines (for a benchmark to print)."""
    t0 = time.perf_counter()
    loop = baseline_roots(mono, k_values, n_freq)
    t1 = time.perf_counter()
    vec = baseline_roots_vectorized(mono, k_values, n_freq)
    t2 = time.perf_counter()
    return {
        "loop_s": t1 - t0,
        "vectorized_s": t2 - t1,
        "loop_n_roots": int(sum(r.size for r in loop)),
        "vectorized_n_roots": int(sum(r.size for r in vec)),
        "loop": loop,
        "vectorized": vec,
    }


# --------------------------------------------------------------------------------------------
# Mode shapes
# --------------------------------------------------------------------------------------------
def _equilibrated_null_vector(M: np.ndarray) -> tuple[np.ndarray, float]:
    """Right null vector of M by SVD after row/column equilibration; (x, s_min / s_max)."""
    r = np.ones(M.shape[0])
    c = np.ones(M.shape[1])
    for _ in range(8):   # alternate row and column scaling to unit 2-norms
        S = r[:, None] * M * c[None, :]
        r /= np.linalg.norm(S, axis=1)
        S = r[:, None] * M * c[None, :]
        c /= np.linalg.norm(S, axis=0)
    S = r[:, None] * M * c[None, :]
    _, s, vh = np.linalg.svd(S)
    x = c * vh[-1].conj()
    return x / np.linalg.norm(x), float(s[-1] / s[0])


def null_vector_elastic(mono: Monolayer, k: float, omega: float, full: bool = True,
                        return_singular_ratio: bool = False):
    """Null vector (phi_hat, psi_hat, Q, Z, theta) of the matrix of Eq. DRdet at a root.

    The right singular vector of the smallest singular value (after equilibrating rows and
    columns, undone afterwards), unit 2-norm, arbitrary phase.

    Returns
    -------
    ndarray, shape (5,), complex
        With `return_singular_ratio`, also s_min / s_max of the equilibrated matrix (small
        at a root).
    """
    x, ratio = _equilibrated_null_vector(matrix_elastic(mono, k, omega, full))
    return (x, ratio) if return_singular_ratio else x


def surface_amplitudes(mono: Monolayer, k: float, omega: float, null_vector: np.ndarray) -> tuple:
    """(u0, w0) from (phi_hat, psi_hat): u0 = -i k phi - k beta psi, w0 = k alpha phi - i k psi."""
    u0, w0 = surface_displacement_matrix(mono, k, omega) @ np.asarray(null_vector)[:2]
    return complex(u0), complex(w0)


def mode_shape_elastic(mono: Monolayer, k: float, omega: float, full: bool = True,
                       reported: bool = False) -> np.ndarray:
    """Mode shape (u0, w0, Q, Z, R theta) at a root of Eq. DRdet, unit sum of |.|^2.

    The global phase is chosen so that the horizontal amplitudes u0, Q, R theta are real and
    the largest of the five (in modulus) is positive; w0 and Z are then imaginary (90 degrees
    out of phase). With `reported`, the README convention: a real array
    (u0, w0 / i, Q, Z / i, R theta).

    Returns
    -------
    ndarray, shape (5,), complex (real if `reported`)
    """
    x = null_vector_elastic(mono, k, omega, full)
    u0, w0 = surface_amplitudes(mono, k, omega, x)
    shape = np.array([u0, w0, x[2], x[3], mono.radius * x[4]])
    shape /= np.linalg.norm(shape)
    horizontal = shape[[0, 2, 4]]
    j = int(np.argmax(np.abs(horizontal)))
    if abs(horizontal[j]) > 0:
        shape *= abs(horizontal[j]) / horizontal[j]
    else:   # purely vertical mode: make w0 / i real
        j = int(np.argmax(np.abs(shape[[1, 3]])))
        shape *= 1j * abs(shape[[1, 3]][j]) / shape[[1, 3]][j]
    real_form = np.array([shape[0], shape[1] / 1j, shape[2], shape[3] / 1j, shape[4]])
    if real_form.real[np.argmax(np.abs(real_form))] < 0:
        shape, real_form = -shape, -real_form
    return real_form.real.copy() if reported else shape


def null_vector_rigid(mono: Monolayer, k: float, omega: float,
                      discrete: bool = True) -> np.ndarray:
    """Null vector (Q, Z, theta) of the rigid-base matrix at a root, unit 2-norm (theta in rad)."""
    x, _ = _equilibrated_null_vector(matrix_rigid(mono, k, omega, discrete))
    return x


def mode_shape_rigid(mono: Monolayer, k: float, omega: float, discrete: bool = True) -> np.ndarray:
    """Mode shape (Q, Z, R theta) at a root of the rigid-base determinant, unit sum of |.|^2.

    Phase as in ``mode_shape_elastic``: Q and R theta real, Z imaginary, the largest positive.
    """
    Q, Z, theta = null_vector_rigid(mono, k, omega, discrete)
    shape = np.array([Q, Z, mono.radius * theta])
    shape /= np.linalg.norm(shape)
    j = int(np.argmax(np.abs(shape)))
    shape *= abs(shape[j]) / shape[j] * (1j if j == 1 else 1.0)
    return shape
