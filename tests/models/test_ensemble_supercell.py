"""The dilute ensemble average against disordered periodic supercells of isolated spheres.

The supercell: n x n spheres on square cells of side sqrt(A), each with its own normal
spring (lognormal, mean K_N), vertical model, periodic with the Bloch wavenumber k along x.
Its surface is the sum of the n^2 plane waves q_p = (k + 2 pi n_x / L, 2 pi n_y / L) that the
sites can tell apart, each with the half-space's vertical compliance g(|q|, omega) (an
isotropic half-space: it depends on |q| only); the spheres act at their sites through their
exact dynamic stiffness Delta_j. With N = n^2 and the site phases e_pj = exp(i q_p . x_j),

    N A W_p / g_p + sum_j e_pj Delta_j sum_q conj(e_qj) W_q = N A sigma delta_p0,

solved exactly (multiple scattering included). Without disorder only W_0 is excited and it
is the homogeneous response; with disorder the average of W_0 over realisations is the
coherent response, which the dilute average approximates by <Delta> in place of Delta_j.
"""
import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from monofit.models import response
from monofit.models.surface_response import outgoing_surface_stiffness


def supercell_w0(mono, k, f, n_side, rng, n_realisations):
    """W_0 (m/Pa) of each realisation, shape (n_realisations, n_f)."""
    sub = mono.substrate
    kappa = (sub.c_T / sub.c_L) ** 2
    side = n_side * math.sqrt(mono.area_per_sphere)
    n = np.fft.fftfreq(n_side, 1.0 / n_side)
    nx, ny = (a.ravel() for a in np.meshgrid(n, n, indexing="ij"))
    jx, jy = (a.ravel() for a in np.meshgrid(np.arange(n_side), np.arange(n_side),
                                             indexing="ij"))
    q = np.hypot(k + 2 * np.pi * nx / side, 2 * np.pi * ny / side)
    phase = np.exp(2j * np.pi * (np.outer(nx, jx) + np.outer(ny, jy)) / n_side)
    N, area = n_side**2, mono.area_per_sphere
    p0 = int(np.flatnonzero((nx == 0) & (ny == 0))[0])
    rhs = np.zeros(N, complex)
    rhs[p0] = N * area
    s = mono.stiffness_spread
    out = np.empty((n_realisations, len(f)), complex)
    for r in range(n_realisations):
        K = (mono.K_N * np.exp(s * rng.standard_normal(N) - 0.5 * s * s)
             * (1 + 1j * mono.loss_factor))
        for i, omega in enumerate(2 * np.pi * np.asarray(f)):
            su, suw, sw = outgoing_surface_stiffness((omega / (sub.c_T * q)) ** 2, kappa)
            compliance = su / (su * sw - suw * suw) / (sub.shear_modulus * q)
            m_w2 = mono.mass * omega**2
            delta = K * m_w2 / (m_w2 - K)
            M = np.diag(N * area / compliance) + (phase * delta) @ phase.conj().T
            out[r, i] = np.linalg.solve(M, rhs)[p0]
    return out


def case(isolated, area_factor, spread):
    mono = dataclasses.replace(isolated, area_per_sphere=area_factor * isolated.area_per_sphere,
                               stiffness_spread=spread, loss_factor=0.01)
    f0 = math.sqrt(isolated.K_N / isolated.mass) / (2 * math.pi)
    k = 1.37 * 2 * math.pi * f0 / mono.substrate.c_T      # the line is bound, near the crossing
    return mono, k, f0 * np.array([0.7, 0.9, 0.95, 1.0, 1.05, 1.1, 1.3])


def test_homogeneous_supercell_is_the_response(isolated, rng):
    mono, k, f = case(isolated, 1.0, 0.0)
    cell = supercell_w0(mono, k, f, 8, rng, 1)[0]
    assert_allclose(cell, response(mono, [k], f, "vertical")[0, :, 1], rtol=1e-12)


def test_sparse_disordered_supercells_are_the_dilute_average(isolated, rng):
    # 100 cells per sphere, spread 0.1, loss 0.01: 64 spheres, 12 realisations; within 4
    # standard errors of the realisations (a relative 1e-3 or less here).
    mono, k, f = case(isolated, 100.0, 0.1)
    cells = supercell_w0(mono, k, f, 8, rng, 12)
    mean = cells.mean(axis=0)
    error = np.sqrt(cells.real.var(axis=0) + cells.imag.var(axis=0) + 1e-300) / math.sqrt(12)
    dilute = response(mono, [k], f, "vertical")[0, :, 1]
    assert np.all(np.abs(mean - dilute) < 4 * error + 1e-4 * np.abs(dilute))
    # The spread matters: the homogeneous sphere is far from the supercells at the line.
    single = response(dataclasses.replace(mono, stiffness_spread=0.0), [k], f, "vertical")
    assert np.max(np.abs(single[0, :, 1] - mean) / error) > 20


@pytest.mark.slow
@pytest.mark.parametrize("area_factor,bound", [(1.0, 0.08), (10.0, 0.02)])
def test_close_spheres_depart_from_the_dilute_average_by_a_few_percent(isolated, rng,
                                                                       area_factor, bound):
    # Close-packed (A = D^2) and 10 D^2: the incoherent field (waves scattered by one
    # sphere's deviation and received by another) moves the coherent response by up to
    # about 5 % (close-packed) and 1 % (10 D^2) of itself near the line (spread 0.1,
    # loss 0.01); the bounds include the sampling error of 100 realisations.
    mono, k, f = case(isolated, area_factor, 0.1)
    cells = supercell_w0(mono, k, f, 8, rng, 100)
    dilute = response(mono, [k], f, "vertical")[0, :, 1]
    assert np.all(np.abs(cells.mean(axis=0) - dilute) < bound * np.abs(dilute))
