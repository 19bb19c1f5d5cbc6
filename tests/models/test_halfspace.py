"""Surface stiffness of the half-space against independent routes."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from monofit.models import Material
from monofit.models.halfspace import surface_stiffness
from monofit.models.rayleigh import rayleigh_speed


def kappa_of(nu):
    return (1 - 2 * nu) / (2 * (1 - nu))


def stiffness_from_potentials(x, kappa):
    """S / (mu k) straight from the potentials, complex, then the w0 = i w0' phase change."""
    beta = np.sqrt(1 - x)
    alpha = np.sqrt(1 - kappa * x)
    P = np.array([[-1j, -beta], [alpha, -1j]])                   # (u0, w0) / k per (phi, psi)
    T = np.array([[-2j * alpha, -(1 + beta**2)], [1 + beta**2, -2j * beta]])  # traction / (mu k^2)
    S = T @ np.linalg.inv(P)
    phase = np.diag([1, 1j])
    return phase.conj().T @ S @ phase


@pytest.mark.parametrize("nu", [-0.5, 0.0, 0.17, 0.3, 0.49])
def test_matches_potentials_route(nu):
    kappa = kappa_of(nu)
    for x in [1e-3, 0.1, 0.5, 0.87, 0.999, 1.0]:
        suu, suw, sww = surface_stiffness(np.array(x), kappa)
        S = stiffness_from_potentials(x, kappa)
        assert_allclose(S.imag, 0, atol=1e-12)
        # The potentials route cancels 0/0 as x -> 0: compare to 1e-12 of the matrix norm.
        scale = np.abs(S).max()
        assert_allclose([suu, suw, sww], [S[0, 0].real, S[0, 1].real, S[1, 1].real],
                        rtol=1e-12, atol=1e-12 * scale)
        assert_allclose(S[1, 0].real, S[0, 1].real, rtol=1e-12, atol=1e-12 * scale)


@pytest.mark.parametrize("nu", [0.0, 0.17, 0.49])
def test_static_limit_is_plane_strain_compliance(nu):
    suu, suw, sww = surface_stiffness(np.array(0.0), kappa_of(nu))
    C = np.linalg.inv([[suu, suw], [suw, sww]])          # compliance times mu k
    assert_allclose(C[1, 1], 1 - nu, rtol=1e-13)        # w = (1 - nu) p / (mu k)
    assert_allclose(C[0, 0], 1 - nu, rtol=1e-13)
    assert_allclose(abs(C[0, 1]), (1 - 2 * nu) / 2, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("nu", [-0.5, 0.0, 0.17, 0.3, 0.49])
def test_determinant_vanishes_at_rayleigh_wave(nu):
    mat = Material(2000.0, 1e10, nu)
    kappa = (mat.c_T / mat.c_L) ** 2
    x_r = (rayleigh_speed(mat) / mat.c_T) ** 2
    for x, sign in [(x_r * (1 - 1e-6), 1), (x_r * (1 + 1e-6), -1)]:
        suu, suw, sww = surface_stiffness(np.array(x), kappa)
        assert np.sign(suu * sww - suw**2) == sign
    suu, suw, sww = surface_stiffness(np.array(x_r), kappa)
    assert abs(suu * sww - suw**2) < 1e-12 * (suu * sww)


@pytest.mark.parametrize("nu", [0.0, 0.17, 0.49])
def test_eigenvalues_fall_with_frequency(nu):
    x = np.linspace(0, 1, 2001)
    suu, suw, sww = surface_stiffness(x, kappa_of(nu))
    mean, spread = (suu + sww) / 2, np.hypot((suu - sww) / 2, suw)
    assert np.all(np.diff(mean + spread) < 0)
    assert np.all(np.diff(mean - spread) < 0)
