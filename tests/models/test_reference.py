"""Checks of the reference determinants (tests/helpers/reference.py) against limits and identities.

The reference is used to test the fast solver, so it is tested here on its own: the phase
change that makes it real, the structure of the printed matrices, a Hermitian form built
from the boundary conditions, closed-form limits, and 80-digit arithmetic.
"""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from helpers import reference as ref
from monofit.models.contact_resonances import omega_hr_rh_paper, resonances
from monofit.models.materials import Material
from monofit.models.rayleigh import rayleigh_speed
from monofit.models.system import Monolayer

SILICA = Material(2200.0, 73e9, 0.17)
#: Spheres 1e12 times lighter than silica: m / (rho A) -> 0, the substrate decouples.
WEIGHTLESS = Material(2200e-12, 73e9, 0.17)


@pytest.fixture(scope="module")
def silica():
    return Monolayer.from_adhesion(SILICA, SILICA, 1.08e-6, 0.063)


@pytest.fixture(scope="module")
def silica_isolated():
    return Monolayer.from_adhesion(SILICA, SILICA, 1.08e-6, 0.063, interacting=False)


@pytest.fixture(scope="module")
def weightless():
    return Monolayer.from_adhesion(WEIGHTLESS, SILICA, 1.08e-6, 0.063, interacting=False)


@pytest.fixture(scope="module")
def k_rh(silica):
    """Wavenumber (rad/m) where the Rayleigh line crosses omega_RH (the top avoided crossing)."""
    return 2 * math.pi * resonances(silica)["f_RH_Hz"] / rayleigh_speed(SILICA)


def random_points(mono, k_rh, n, seed):
    """n (k, omega) pairs with 0.05 k_RH < k < 1.5 k_RH, 0 < omega < c_T k."""
    rng = np.random.default_rng(seed)
    k = k_rh * rng.uniform(0.05, 1.5, n)
    return list(zip(k, mono.substrate.c_T * k * rng.uniform(0.0, 1.0, n)))


# --------------------------------------------------------------------------------------------
# Phase and structure of the printed matrices
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("full", [True, False])
def test_elastic_phase_change_makes_every_entry_real(silica, k_rh, full):
    for k, omega in random_points(silica, k_rh, 20, seed=1):
        check = ref.phase_check_elastic(silica, k, omega, full)
        assert check["max_abs_imag_entry"] == 0.0
        assert check["phase_product"] == 1.0
        assert check["imag_over_noise"] < 1.0
        assert check["difference_over_noise"] < 1.0
        assert abs(check["det"]) > check["noise"]   # the points are not at roots


@pytest.mark.parametrize("discrete", [True, False])
def test_rigid_matrices_are_hermitian_and_their_phase_change_real(silica, k_rh, discrete):
    for k, omega in random_points(silica, k_rh, 20, seed=2):
        M = ref.matrix_rigid(silica, k, omega, discrete)
        assert_array_equal(M, M.conj().T)
        check = ref.phase_check_rigid(silica, k, omega, discrete)
        assert check["max_abs_imag_entry"] == 0.0
        assert check["phase_product"] == 1.0
        assert check["imag_over_noise"] < 1.0
        # det M is taken without balancing, and its rounding can exceed that of real_det
        assert check["difference_over_noise"] < 10.0


def test_beta_parametrisation_is_the_same_matrix(silica, k_rh):
    for k, omega in random_points(silica, k_rh, 10, seed=3):
        beta = math.sqrt(1.0 - (omega / (silica.substrate.c_T * k)) ** 2)
        assert_allclose(ref.matrix_elastic_beta(silica, k, beta),
                        ref.matrix_elastic(silica, k, omega), rtol=1e-12, atol=0)
    k = k_rh   # beta = 0 is omega = c_T k exactly, and allowed
    assert_allclose(ref.matrix_elastic_beta(silica, k, 0.0),
                    ref.matrix_elastic(silica, k, silica.substrate.c_T * k), rtol=1e-14, atol=0)


def test_stacked_matrices_equal_the_literal_ones(silica, k_rh):
    p = ref.parameters(silica)
    for full in (True, False):
        for k, omega in random_points(silica, k_rh, 5, seed=4):
            alpha, beta = ref._alpha_beta_from_omega(p, k, omega)
            stacked = ref.matrix_elastic_stack(p, k, [omega**2], [alpha], [beta], full)[0]
            assert_array_equal(stacked, ref.matrix_elastic(silica, k, omega, full))
    for discrete in (True, False):
        w2 = np.array([0.0, 1e17, 3e18])
        stacked = ref._rigid_stack(p, 2e6, w2, discrete)
        for i, x in enumerate(w2):
            assert_array_equal(stacked[i], ref.matrix_rigid(silica, 2e6, math.sqrt(x), discrete))


def test_monolayer_block_of_drdet_is_the_rigid_effective_medium_matrix(silica, k_rh):
    for k, omega in random_points(silica, k_rh, 5, seed=5):
        full = ref.matrix_elastic(silica, k, omega, full=True)
        reduced = ref.matrix_elastic(silica, k, omega, full=False)
        assert_array_equal(full[:3, 2:], ref.matrix_rigid(silica, k, omega, discrete=False))
        assert_array_equal(reduced[:3, 2:], ref.matrix_rigid(silica, 0.0, omega, discrete=False))


def test_reduced_equals_full_for_isolated_spheres(silica_isolated, k_rh):
    for k, omega in random_points(silica_isolated, k_rh, 5, seed=6):
        assert_array_equal(ref.matrix_elastic(silica_isolated, k, omega, full=False),
                           ref.matrix_elastic(silica_isolated, k, omega, full=True))


def test_sphere_rows_see_the_substrate_through_u0_and_w0(silica, k_rh):
    """Rows 1-3, columns phi, psi: -omega_S^2 u0, -omega_N^2 w0, -R omega_S^2 u0."""
    p = ref.parameters(silica)
    for k, omega in random_points(silica, k_rh, 5, seed=7):
        M = ref.matrix_elastic(silica, k, omega)
        C = ref.surface_displacement_matrix(silica, k, omega)
        assert_allclose(M[0, :2], -p.omega_S2 * C[0], rtol=1e-15)
        assert_allclose(M[1, :2], -p.omega_N2 * C[1], rtol=1e-15)
        assert_allclose(M[2, :2], -silica.radius * p.omega_S2 * C[0], rtol=1e-15)


def test_boundary_rows_are_eq_bc_plus_sphere_rows(silica, k_rh):
    """Rows 4, 5 = (sigma - spring force / A) / (rho c_T^2 k^2) + mu * (rows 2, 1)."""
    p = ref.parameters(silica)
    for k, omega in random_points(silica, k_rh, 5, seed=8):
        M = ref.matrix_elastic(silica, k, omega)
        C = ref.surface_displacement_matrix(silica, k, omega)
        _, beta = ref._alpha_beta_from_omega(p, k, omega)
        alpha = ref._alpha_beta_from_omega(p, k, omega)[0]
        scale = 1.0 / (p.rho * p.c_T**2 * k**2 * p.A)
        mu = p.m * scale
        # sigma_zz = (K_N / A)(Z - w0), sigma_zx = (K_S / A)(Q - u0 + R theta)
        bc_zz = np.array([1 + beta**2, -2j * beta, 0, 0, 0], dtype=complex)
        bc_zz[:2] += silica.K_N * scale * C[1]
        bc_zz[3] -= silica.K_N * scale
        bc_zx = np.array([-2j * alpha, -(1 + beta**2), 0, 0, 0], dtype=complex)
        bc_zx[:2] += silica.K_S * scale * C[0]
        bc_zx[2] -= silica.K_S * scale
        bc_zx[4] -= silica.K_S * scale * silica.radius
        row_scale = np.max(np.abs(bc_zz))
        assert_allclose(M[3], bc_zz + mu * M[1], rtol=0, atol=1e-12 * row_scale)
        assert_allclose(M[4], bc_zx + mu * M[0], rtol=0, atol=1e-12 * row_scale)


# --------------------------------------------------------------------------------------------
# The Hermitian form built from Eq. BC
# --------------------------------------------------------------------------------------------
def test_surface_compliance_is_hermitian_with_the_static_limit(silica, k_rh):
    p = ref.parameters(silica)
    for k, omega in random_points(silica, k_rh, 10, seed=9):
        G = ref.surface_compliance(silica, k, omega)
        assert_allclose(G, G.conj().T, rtol=0, atol=1e-9 * np.max(np.abs(G)))
    # omega -> 0, the static plane-strain half-space: mu k G_xx = mu k G_zz = 1 - nu (a pull
    # lifts the surface), and mu k G_xz = +-i (1 - 2 nu) / 2 (its sign follows exp(-i k x))
    nu = SILICA.poisson_ratio
    k = k_rh
    G = ref.surface_compliance(silica, k, 1e-3 * p.c_T * k) * p.rho * p.c_T**2 * k
    assert_allclose([G[0, 0], G[1, 1]], [1 - nu, 1 - nu], rtol=1e-5)
    assert G[0, 1].real == 0.0
    assert_allclose(abs(G[0, 1]), 0.5 * (1 - 2 * nu), rtol=1e-5)


@pytest.mark.parametrize("full", [True, False])
def test_hermitian_form_has_the_determinant_of_drdet(silica, k_rh, full):
    """det M = k^2 (1 - alpha beta) mu^2 det H, mu = m / (rho A c_T^2 k^2): same roots, signs."""
    p = ref.parameters(silica)
    for k, omega in random_points(silica, k_rh, 10, seed=10):
        H = ref.hermitian_form_elastic(silica, k, omega, full)
        assert_allclose(H, H.conj().T, rtol=0, atol=1e-12 * np.max(np.abs(H)))
        alpha, beta = ref._alpha_beta_from_omega(p, k, omega)
        mu = p.m / (p.rho * p.A * p.c_T**2 * k**2)
        factor = k**2 * (1 - alpha * beta) * mu**2
        assert_allclose(ref.det_elastic(silica, k, omega, full) / np.linalg.det(H), factor,
                        rtol=1e-8)


# --------------------------------------------------------------------------------------------
# Roots: closed-form limits
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("full", [True, False])
def test_weightless_isolated_spheres_leave_only_the_rayleigh_wave(weightless, k_rh, full):
    c_R = rayleigh_speed(SILICA)
    for k in (k_rh, 2.9e6):
        roots = ref.reference_roots_elastic(weightless, k, full=full)
        assert_allclose(roots, [c_R * k], rtol=1e-8)


def test_rigid_discrete_long_wave_limit_is_eq_res_longwave(silica, silica_isolated):
    k = 1e-6 / silica.diameter
    res = resonances(silica)
    expected = 2 * math.pi * np.array([res["f_HR_Hz"], res["f_N_Hz"], res["f_RH_Hz"]])
    for discrete in (True, False):
        assert_allclose(ref.reference_roots_rigid(silica, k, discrete), np.sort(expected),
                        rtol=1e-8)
    omega_hr, omega_rh = omega_hr_rh_paper(silica.K_S, silica.G_S / silica.K_S, silica.mass)
    assert_allclose(ref.reference_roots_rigid(silica, k)[[0, 2]], [omega_hr, omega_rh], rtol=1e-8)
    # isolated spheres: omega_HR = 0 (rolling, not returned), omega_RH = sqrt(7/2) omega_S
    omega_s = math.sqrt(silica.K_S / silica.mass)
    omega_n = math.sqrt(silica.K_N / silica.mass)
    assert_allclose(ref.reference_roots_rigid(silica_isolated, k),
                    np.sort([omega_n, math.sqrt(3.5) * omega_s]), rtol=1e-8)


@pytest.mark.parametrize("discrete", [True, False])
def test_rigid_roots_are_the_generalised_eigenvalues(silica, silica_isolated, discrete):
    """Across the zone (kD up to pi, where the effective medium has a negative eigenvalue)."""
    from scipy.linalg import eigh
    for mono in (silica, silica_isolated):
        p = ref.parameters(mono)
        for kD in (0.3, 1.0, 2.0, math.pi - 1e-6):
            k = kD / mono.diameter
            K = ref._rotate(ref.matrix_rigid(mono, k, 0.0, discrete), ref.RIGID_ROW_PHASE,
                            ref.RIGID_COL_PHASE).real
            x = eigh(K, np.diag([1.0, 1.0, p.I / p.m]), eigvals_only=True)
            expected = np.sqrt(x[x > 1e-9 * x.max()])
            roots = ref.reference_roots_rigid(mono, k, discrete, n_scan=4000)
            assert_allclose(roots, expected, rtol=1e-10)


def test_effective_medium_agrees_with_discrete_at_small_k(silica):
    """Roots agree to (kD)^2; the difference in fact falls off as (kD)^4."""
    diffs = []
    for kD in (0.2, 0.1, 0.05):
        k = kD / silica.diameter
        discrete = ref.reference_roots_rigid(silica, k, discrete=True)
        effective = ref.reference_roots_rigid(silica, k, discrete=False)
        assert_allclose(effective, discrete, rtol=kD**2)
        diffs.append(np.abs(effective / discrete - 1))
    assert np.all((diffs[1] / diffs[2] > 14) & (diffs[1] / diffs[2] < 18))


# --------------------------------------------------------------------------------------------
# Roots: the scan machinery and its accuracy
# --------------------------------------------------------------------------------------------
def test_roots_from_scan_rejects_a_pole():
    def f(x):
        return (x - 0.3) / (x - 0.7)

    grid = np.linspace(0.0, 1.0, 1001)[1:]
    roots, rejected = ref.roots_from_scan(f, grid, np.array([f(x) for x in grid]))
    assert_allclose(roots, [0.3], rtol=1e-14)
    assert len(rejected) == 1 and abs(rejected[0][0] - 0.7) < 1e-12


def test_noise_below_rounding_gives_no_spurious_roots(weightless):
    """At k = 1e4 rad/m weightless spheres cancel the whole determinant: nothing is trusted."""
    scan = ref.reference_roots_elastic(weightless, 1e4, return_scan=True)
    assert scan.roots.size == 0
    assert scan.unreliable


def mp_secular(mp, p, k, beta, full=True):
    """Eq. DRdet in mpmath at omega = c_T k sqrt(1 - beta^2), typed in again."""
    I = mp.mpc(0, 1)
    k, beta = mp.mpf(k), mp.mpf(beta)
    t2 = (1 - beta) * (1 + beta)                     # (omega / (c_T k))^2
    alpha = mp.sqrt(1 - (mp.mpf(p.c_T) / p.c_L) ** 2 * t2)
    w2 = (p.c_T * k) ** 2 * t2
    R, wS2, wN2 = mp.mpf(p.R), mp.mpf(p.omega_S2), mp.mpf(p.omega_N2)
    mu = mp.mpf(p.m) / (mp.mpf(p.rho) * p.A * mp.mpf(p.c_T) ** 2 * k**2)
    s = 1 if full else 0
    cN2k2, cS2k2, cT2k2 = s * p.c_N2 * k**2, s * p.c_S2 * k**2, s * p.c_theta2 * k**2
    ikc = s * I * k * p.c_S2
    M = mp.matrix([
        [I * k * wS2, k * beta * wS2, cN2k2 + wS2 - w2, 0, R * wS2],
        [-k * alpha * wN2, I * k * wN2, 0, cS2k2 + wN2 - w2, -ikc],
        [I * k * R * wS2, k * R * beta * wS2, R * wS2, ikc,
         mp.mpf(p.I) / p.m * (cT2k2 + p.omega_theta2 - w2)],
        [1 + beta**2, -2 * I * beta, 0, mu * (cS2k2 - w2), -mu * ikc],
        [-2 * I * alpha, -(1 + beta**2), mu * (cN2k2 - w2), 0, 0],
    ])
    return mp.re(mp.det(M))


def test_roots_and_noise_bound_against_80_digit_arithmetic(silica, k_rh):
    mp = pytest.importorskip("mpmath")
    with mp.workdps(80):
        _check_against_mpmath(mp, silica, k_rh)


def _check_against_mpmath(mp, silica, k_rh):
    p = ref.parameters(silica)
    k = k_rh
    roots = ref.reference_roots_elastic(silica, k)
    assert roots.size == 4
    for omega in roots:
        beta = math.sqrt(1 - (omega / (p.c_T * k)) ** 2)
        beta_exact = mp.findroot(lambda b: mp_secular(mp, p, k, b), mp.mpf(beta))
        omega_exact = p.c_T * k * mp.sqrt(1 - beta_exact**2)
        assert abs(float(omega_exact) - omega) <= 1e-14 * omega
    for beta in (1 - 1e-8, 0.9, 0.5, 0.1, 1e-3, 0.0):   # omega from 1e-4 c_T k to c_T k
        rotated = ref._rotate(ref.matrix_elastic_beta(silica, k, beta), ref.ELASTIC_ROW_PHASE,
                              ref.ELASTIC_COL_PHASE).real
        error = abs(ref.secular_elastic_beta(silica, k, beta) - float(mp_secular(mp, p, k, beta)))
        assert error <= ref.det_noise(rotated)



def test_scan_noise_decides_every_sign_as_det_noise(silica, weightless, k_rh):
    """The scans' det_and_noise against real_det and det_noise on whole scans (6000 angles
    down to omega = 1e-4 c_T k, both elastic determinants; 6000 omega^2 up to 9 omega_RH^2,
    both rigid-base ones): the same determinants bit for bit, never a noise scale below
    det_noise's, and the same reliable points. Silica's elastic scan is reliable everywhere
    (the Hadamard bound decides it); the weightless spheres' rolling block cancels at small
    omega, so their scan takes the exact branch as well: both branches compared."""
    theta = ref._elastic_scan_angles(5000, 1000, 1e-4)
    t, beta = np.sin(theta), np.cos(theta)
    stacks = []
    for mono in (silica, weightless):
        p = ref.parameters(mono)
        kappa = (p.c_T / p.c_L) ** 2
        for full in (True, False):
            stack = ref.matrix_elastic_stack(p, k_rh, (p.c_T * k_rh * t) ** 2,
                                             np.sqrt(1.0 - kappa * t * t), beta, full)
            stacks.append(ref._rotate(stack, ref.ELASTIC_ROW_PHASE, ref.ELASTIC_COL_PHASE).real)
    p = ref.parameters(silica)
    w2 = np.linspace(0.0, 1.0, 6001)[1:] * (3 * 2 * math.pi * resonances(silica)["f_RH_Hz"])**2
    for discrete in (True, False):
        stacks.append(ref._rotate(ref._rigid_stack(p, k_rh, w2, discrete), ref.RIGID_ROW_PHASE,
                                  ref.RIGID_COL_PHASE).real)
    exact_points = bound_points = 0
    for stack in stacks:
        values, noise = ref.det_and_noise(stack)
        exact = ref.det_noise(stack)
        assert_array_equal(values, ref.real_det(stack))
        assert np.all(noise >= exact)
        assert_array_equal(np.abs(values) > noise, np.abs(values) > exact)
        exact_points += int(np.sum(noise == exact))
        bound_points += int(np.sum(noise > exact))
    assert exact_points > 0 and bound_points > 0


def test_baselines_agree_with_each_other_and_the_reference(silica, k_rh):
    k_values = k_rh * np.array([0.3, 1.0, 1.4])
    loop = ref.baseline_roots(silica, k_values)
    batched = ref.baseline_roots_vectorized(silica, k_values)
    for k, a, b in zip(k_values, loop, batched):
        reference = ref.reference_roots_elastic(silica, k)
        assert_allclose(a, b, rtol=1e-13)
        assert_allclose(a, reference, rtol=1e-12)


# --------------------------------------------------------------------------------------------
# Mode shapes
# --------------------------------------------------------------------------------------------
def test_weightless_spheres_ride_the_rayleigh_wave(weightless):
    """Massless spheres: Z = w0, Q + R theta = u0 with R theta = (5/2) Q (I = 2/5 m R^2)."""
    k = 2.9e6
    (omega,) = ref.reference_roots_elastic(weightless, k)
    u0, w0, Q, Z, R_theta = ref.mode_shape_elastic(weightless, k, omega)
    assert_allclose([Q / u0, R_theta / u0], [2 / 7, 5 / 7], rtol=1e-4)
    assert_allclose(Z / w0, 1.0, rtol=1e-8)
    # Rayleigh ellipticity from sigma_zz = 0 alone: w0 / u0 = -i (1 + b^2 - 2ab) / (b (1 - b^2))
    p = ref.parameters(weightless)
    a, b = ref._alpha_beta_from_omega(p, k, omega)
    assert_allclose(w0 / u0, -1j * (1 + b * b - 2 * a * b) / (b * (1 - b * b)), rtol=1e-8)


def test_mode_shapes_agree_with_the_hermitian_form(silica, k_rh):
    for k in (0.5 * k_rh, k_rh):
        for omega in ref.reference_roots_elastic(silica, k):
            shape = ref.mode_shape_elastic(silica, k, omega)
            assert_allclose(np.linalg.norm(shape), 1.0, rtol=1e-14)
            assert np.max(np.abs(shape[[0, 2, 4]].imag)) < 1e-12   # horizontal: real
            assert np.max(np.abs(shape[[1, 3]].real)) < 1e-12      # vertical: imaginary
            reported = ref.mode_shape_elastic(silica, k, omega, reported=True)
            assert_allclose(reported, [shape[0].real, shape[1].imag, shape[2].real,
                                       shape[3].imag, shape[4].real], rtol=1e-14)
            y, ratio = ref._equilibrated_null_vector(ref.hermitian_form_elastic(silica, k, omega))
            assert ratio < 1e-13
            other = np.array([y[3], y[4], y[0], y[1], silica.radius * y[2]])
            other /= np.linalg.norm(other)
            assert abs(abs(np.vdot(other, shape)) - 1.0) < 1e-10


def test_rigid_long_wave_modes(silica):
    """k -> 0: omega_N is pure Z; omega_RH and omega_HR have no Z and opposite rotation sense."""
    k = 1e-6 / silica.diameter
    omega_hr, omega_n, omega_rh = ref.reference_roots_rigid(silica, k)
    Q, Z, R_theta = ref.mode_shape_rigid(silica, k, omega_n)
    assert_allclose(Z, 1j, rtol=0, atol=1e-6)
    signs = []
    for omega in (omega_rh, omega_hr):
        Q, Z, R_theta = ref.mode_shape_rigid(silica, k, omega)
        assert abs(Z) < 1e-6
        assert abs(Q.imag) < 1e-12 and abs(R_theta.imag) < 1e-12
        signs.append(np.sign(R_theta.real / Q.real))
    assert signs == [-1.0, 1.0] or signs == [1.0, -1.0]
