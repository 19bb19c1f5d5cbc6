"""Compiled inner loop of the isolated spheres' ensemble average (numba): the mean vertical
and horizontal dynamic stiffness and the mean vertical amplitude, one pass over
(frequency, node) without temporaries; for one monolayer (`isolated_mean_stiffness`) or
for rows of frequencies each of its own monolayer (`isolated_mean_stiffness_rows`: many
parameter sets in one call), and with the bare half-space's outgoing stiffness the mean
vertical amplitude per unit stress (`isolated_vertical_response_rows`: the whole of
`models.broadening`'s window evaluation).

Same mathematics as `models.ensemble.sphere_stiffness` averaged by
`models.ensemble.isolated_average` (tests compare the two element by element): at node n
with conditional mean springs K_N s_n, K_S s_n and mass m_n,

    Delta_w = -m_n omega^2 K_N s_n / (K_N s_n - m_n omega^2),
    Delta_u = -mu_n omega^2 K_S s_n / (K_S s_n - mu_n omega^2),   mu_n = 2 m_n / 7,
    Z / w0  = K_N s_n / (K_N s_n - m_n omega^2) = 1 / (1 - c_n omega^2),  c_n = m_n / (K_N s_n),

each summed with the node's complex weight. A shear spring of zero drives nothing
(Delta_u = 0). A division by zero (a contact resonance of identical loss-free spheres on
the real axis) gives inf or NaN, as NumPy's, and the caller raises.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ._numba_cache import ensure_cache_location
from .halfspace import sheet_terms

__all__ = ["isolated_mean_stiffness", "isolated_mean_stiffness_rows",
           "isolated_vertical_response_rows"]

ensure_cache_location()  # before the first cached kernel is decorated

_REDUCED = 2.0 / 7.0


@njit(cache=True, error_model="numpy")
def isolated_mean_stiffness(omega, K_N, K_S, scale, mass, weights, vertical_only):
    """(<Delta_w>, <Delta_u>, <Z / w0>) at each omega (module docstring).

    Parameters
    ----------
    omega : ndarray, shape (n_f,), float
        Angular frequencies (rad/s), real (the real frequency axis of a spectrum).
    K_N, K_S : complex
        Mean springs with their loss, K (1 + i eta) (N/m).
    scale, mass, weights : ndarray, shape (n,), complex
        `models.ensemble.ensemble_nodes`: stiffness scale, mass (kg) and weight per node.
    vertical_only : bool
        No horizontal contact (<Delta_u> = 0).

    Returns
    -------
    tuple of ndarray, shape (n_f,), complex
    """
    n_f = omega.shape[0]
    n = weights.shape[0]
    vertical = np.empty(n_f, np.complex128)
    horizontal = np.zeros(n_f, np.complex128)
    Z = np.empty(n_f, np.complex128)
    # K s / (K s - m omega^2) = 1 / (1 - c omega^2), c = m / (K s): one real division per
    # term at real omega; the weights times the masses carry Delta's m omega^2.
    c_n = mass / (K_N * scale)
    weighted_mass = weights * mass
    shear = (not vertical_only) and K_S != 0
    c_s = _REDUCED * mass / (K_S * scale) if shear else c_n
    for j in range(n_f):
        w2 = omega[j] * omega[j]
        sum_z = 0j
        sum_w = 0j
        sum_u = 0j
        for i in range(n):
            re = 1.0 - c_n[i].real * w2
            im = -c_n[i].imag * w2
            inv = 1.0 / (re * re + im * im)
            ratio = complex(re * inv, -im * inv)
            sum_z += weights[i] * ratio
            sum_w += weighted_mass[i] * ratio
            if shear:
                re = 1.0 - c_s[i].real * w2
                im = -c_s[i].imag * w2
                inv = 1.0 / (re * re + im * im)
                sum_u += weighted_mass[i] * complex(re * inv, -im * inv)
        vertical[j] = -w2 * sum_w
        Z[j] = sum_z
        if shear:
            horizontal[j] = -_REDUCED * w2 * sum_u
    return vertical, horizontal, Z


@njit(cache=True, error_model="numpy")
def isolated_mean_stiffness_rows(omega, set_of_row, c_n, c_s, weights, weighted_mass, shear):
    """`isolated_mean_stiffness` for rows of frequencies, each of its own parameter set.

    Parameters
    ----------
    omega : ndarray, shape (n_rows, n_f), float
        Angular frequencies (rad/s) of each row.
    set_of_row : ndarray, shape (n_rows,), int
        The parameter set of each row.
    c_n, c_s : ndarray, shape (n_sets, n), complex
        m_n / (K_N s_n) and (2/7) m_n / (K_S s_n) per set and node (s^2/(rad^2)); `c_s` is
        not read where `shear` is False.
    weights, weighted_mass : ndarray, shape (n_sets, n), complex
        The nodes' weights, and the weights times the nodes' masses (kg).
    shear : ndarray, shape (n_sets,), bool
        The set has a horizontal contact (K_S != 0, not the vertical model).

    Returns
    -------
    tuple of ndarray, shape (n_rows, n_f), complex
        <Delta_w>, <Delta_u>, <Z / w0>.
    """
    n_rows, n_f = omega.shape
    n = weights.shape[1]
    vertical = np.empty((n_rows, n_f), np.complex128)
    horizontal = np.zeros((n_rows, n_f), np.complex128)
    Z = np.empty((n_rows, n_f), np.complex128)
    for r in range(n_rows):
        p = set_of_row[r]
        for j in range(n_f):
            w2 = omega[r, j] * omega[r, j]
            sum_z = 0j
            sum_w = 0j
            sum_u = 0j
            for i in range(n):
                re = 1.0 - c_n[p, i].real * w2
                im = -c_n[p, i].imag * w2
                inv = 1.0 / (re * re + im * im)
                ratio = complex(re * inv, -im * inv)
                sum_z += weights[p, i] * ratio
                sum_w += weighted_mass[p, i] * ratio
                if shear[p]:
                    re = 1.0 - c_s[p, i].real * w2
                    im = -c_s[p, i].imag * w2
                    inv = 1.0 / (re * re + im * im)
                    sum_u += weighted_mass[p, i] * complex(re * inv, -im * inv)
            vertical[r, j] = -w2 * sum_w
            Z[r, j] = sum_z
            if shear[p]:
                horizontal[r, j] = -_REDUCED * w2 * sum_u
    return vertical, horizontal, Z


@njit(cache=True, error_model="numpy")
def isolated_vertical_response_rows(omega, set_of_row, k, c_n, c_s, weights, weighted_mass,
                                    shear, kappa, c_T, mu_area, area):
    """<Z> per unit vertical stress (m/Pa) of isolated spheres on a bare half-space at
    (k_r, omega_rj), row r of set ``set_of_row[r]``: the 2 x 2 surface system

        D = mu k A S(x) + diag(<Delta_u>, <Delta_w>),   x = (omega / c_T k)^2,
        w0 = A D_uu / det D,   <Z> = <Z / w0> w0,

    S / (mu k) the outgoing stiffness on the real axis (`models.halfspace.outgoing_stiffness`:
    the proper sheet below x = 1, the shear-leaky one below x = 1 / kappa, the leaky one
    above; the same compiled forms as `models.halfspace.sheet_terms`).

    Parameters
    ----------
    omega : ndarray, shape (n_rows, n_f), float
        Angular frequencies (rad/s).
    set_of_row : ndarray, shape (n_rows,), int
    k : ndarray, shape (n_rows,)
        Wavenumber of each row (rad/m).
    c_n, c_s, weights, weighted_mass, shear
        As `isolated_mean_stiffness_rows`.
    kappa, c_T, mu_area, area : ndarray, shape (n_sets,)
        Per set: c_T^2 / c_L^2, c_T (m/s), shear modulus times area per sphere (N m) and
        the area per sphere (m^2).

    Returns
    -------
    Z : ndarray, shape (n_rows, n_f), complex
    first_bad : int
        Flat index of the first (row, frequency) whose mean stiffness is not finite, or -1.
    """
    n_rows, n_f = omega.shape
    vertical, horizontal, ratio_z = isolated_mean_stiffness_rows(
        omega, set_of_row, c_n, c_s, weights, weighted_mass, shear)
    out = np.empty((n_rows, n_f), np.complex128)
    first_bad = -1
    for r in range(n_rows):
        p = set_of_row[r]
        muA = mu_area[p] * k[r]
        scale = 1.0 / (c_T[p] * k[r])
        for j in range(n_f):
            v, h, z = vertical[r, j], horizontal[r, j], ratio_z[r, j]
            if first_bad < 0 and not (np.isfinite(v) and np.isfinite(h) and np.isfinite(z)):
                first_bad = r * n_f + j
            x = (omega[r, j] * scale) ** 2
            if x < 1.0:
                sheet = 0
            elif kappa[p] * x < 1.0:
                sheet = 1
            else:
                sheet = 2
            su, suw, sw = sheet_terms(complex(x, 0.0), kappa[p], sheet)
            d_uu = muA * su + h
            d_uw = muA * suw
            d_ww = muA * sw + v
            out[r, j] = z * (area[p] * d_uu / (d_uu * d_ww - d_uw * d_uw))
    return out, first_bad
