"""Closed-form contact resonances (models/resonances.py) and the Rayleigh speed (rayleigh.py)."""
import math

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose

from monofit.models import Material, Monolayer, resonances
from monofit.models.rayleigh import rayleigh_speed
from monofit.models.resonances import (
    horizontal_rotational_resonances,
    omega_hr_rh_paper,
    rotational_lattice_stiffness,
)

SILICA = Material(2200.0, 73e9, 0.17)
DIAMETER = 1.08e-6
MASS = 2200.0 * math.pi * DIAMETER**3 / 6.0
GAMMAS = np.concatenate([np.logspace(-3, 2, 26), [0.5, 2.0 ** (-2.0 / 3.0), 1.0]])


def silica_monolayer(**kwargs):
    return Monolayer.from_adhesion(SILICA, SILICA, DIAMETER, 0.063, **kwargs)


def test_paper_printed_constants_for_identical_materials():
    """omega_RH = 3.018 nu*^(1/2) omega_N and omega_HR = 0.832 nu*^(1/2) omega_N."""
    nu = 0.17
    nu_star = 2.0 * (1.0 - nu) / (2.0 - nu)
    r = resonances(silica_monolayer())
    assert round(r["f_RH_Hz"] / (math.sqrt(nu_star) * r["f_N_Hz"]), 3) == 3.018
    assert round(r["f_HR_Hz"] / (math.sqrt(nu_star) * r["f_N_Hz"]), 3) == 0.832
    assert_allclose(r["f_RH_iso_Hz"] / r["f_N_Hz"], math.sqrt(3.5 * nu_star), rtol=1e-12)


def test_resonances_of_silica_monolayer():
    monolayer = silica_monolayer()
    r = resonances(monolayer)
    two_pi = 2.0 * math.pi
    assert_allclose(r["f_N_Hz"], math.sqrt(monolayer.K_N / MASS) / two_pi, rtol=1e-12)
    assert_allclose(r["f_S_Hz"], math.sqrt(monolayer.K_S / MASS) / two_pi, rtol=1e-12)
    omega_hr, omega_rh = omega_hr_rh_paper(monolayer.K_S, monolayer.G_S / monolayer.K_S, MASS)
    assert_allclose([r["f_RH_Hz"], r["f_HR_Hz"]], [omega_rh / two_pi, omega_hr / two_pi],
                    rtol=1e-12)
    assert r["c_T_m_per_s"] == SILICA.c_T and r["c_L_m_per_s"] == SILICA.c_L


@pytest.mark.parametrize("gamma", GAMMAS)
def test_general_inertia_form_agrees_with_paper_for_solid_spheres(gamma):
    K_S = 900.0
    omega_hr, omega_rh = horizontal_rotational_resonances(K_S, 4.0 * gamma * K_S, MASS,
                                                          0.4 * MASS)
    paper_hr, paper_rh = omega_hr_rh_paper(K_S, gamma, MASS)
    assert_allclose([omega_rh, omega_hr], [paper_rh, paper_hr], rtol=1e-12)


def test_isolated_spheres_gamma_zero():
    K_S = 900.0
    omega_s = math.sqrt(K_S / MASS)
    omega_hr, omega_rh = horizontal_rotational_resonances(K_S, 0.0, MASS, 0.4 * MASS)
    assert omega_hr == 0.0
    assert_allclose(omega_rh, math.sqrt(3.5) * omega_s, rtol=1e-14)
    paper_hr, paper_rh = omega_hr_rh_paper(K_S, 0.0, MASS)
    assert paper_hr == 0.0
    assert_allclose(paper_rh, math.sqrt(3.5) * omega_s, rtol=1e-14)
    r = resonances(silica_monolayer(interacting=False))
    assert r["f_HR_Hz"] == 0.0
    assert_allclose(r["f_RH_Hz"], r["f_RH_iso_Hz"], rtol=1e-14)


@pytest.mark.parametrize("gamma", [0.0, 0.63, 10.0])
def test_infinite_rotational_inertia(gamma):
    """Rotation frozen: a pure horizontal resonance at omega_S, the other mode at zero."""
    K_S = 900.0
    omega_s = math.sqrt(K_S / MASS)
    omega_hr, omega_rh = horizontal_rotational_resonances(K_S, 4.0 * gamma * K_S, MASS,
                                                          1e8 * MASS)
    assert_allclose(omega_rh, omega_s, rtol=1e-7)
    assert omega_hr / omega_s < 1e-3


def test_stiff_lattice_gamma_to_infinity():
    """Rotation locked by the lattice: omega_HR -> omega_S, omega_RH unbounded."""
    K_S = 900.0
    omega_s = math.sqrt(K_S / MASS)
    omegas = [horizontal_rotational_resonances(K_S, 4.0 * gamma * K_S, MASS, 0.4 * MASS)
              for gamma in (1e2, 1e4, 1e8)]
    assert_allclose(omegas[-1][0], omega_s, rtol=1e-7)
    errors = [abs(hr / omega_s - 1.0) for hr, _ in omegas]
    assert errors[0] > errors[1] > errors[2]
    assert omegas[0][1] < omegas[1][1] < omegas[2][1]


@pytest.mark.parametrize("seed", range(5))
def test_against_generalised_eigenproblem(seed):
    """K v = omega^2 M v in (Q, R theta), Eq. EOM_Cont_noSD at k = 0."""
    rng = np.random.default_rng(seed)
    K_S, G_S = rng.uniform(10.0, 2000.0, size=2)
    J = rng.uniform(0.1, 1.0) * MASS  # hollow to solid-ish spheres
    g = 4.0 * G_S
    stiffness = np.array([[K_S, K_S], [K_S, K_S + g]])
    inertia = np.diag([MASS, J])
    expected = np.sqrt(scipy.linalg.eigh(stiffness, inertia, eigvals_only=True))
    assert_allclose(horizontal_rotational_resonances(K_S, g, MASS, J), expected, rtol=1e-10)


def test_lattice_rotational_stiffness():
    square = silica_monolayer()
    hexagonal = silica_monolayer(packing="hexagonal")
    assert_allclose(rotational_lattice_stiffness(square), 4.0 * square.G_S, rtol=1e-12)
    assert_allclose(rotational_lattice_stiffness(hexagonal), 6.0 * hexagonal.G_S, rtol=1e-12)
    assert rotational_lattice_stiffness(silica_monolayer(interacting=False)) == 0.0


def test_hexagonal_resonances_use_six_neighbours():
    monolayer = silica_monolayer(packing="hexagonal")
    r = resonances(monolayer)
    omega_hr, omega_rh = horizontal_rotational_resonances(
        monolayer.K_S, 6.0 * monolayer.G_S, monolayer.mass, 0.4 * monolayer.mass)
    assert_allclose([r["f_RH_Hz"], r["f_HR_Hz"]],
                    np.array([omega_rh, omega_hr]) / (2 * math.pi), rtol=1e-12)


RAYLEIGH_NUS = np.round(np.linspace(-0.9, 0.49, 40), 6)


@pytest.mark.parametrize("nu", RAYLEIGH_NUS)
def test_rayleigh_speed_solves_rayleigh_equation(nu):
    material = Material(2700.0, 70e9, float(nu))
    c_R = rayleigh_speed(material)
    xi = (c_R / material.c_T) ** 2
    kappa = (material.c_T / material.c_L) ** 2
    assert 0.0 < xi < 1.0
    residual = (2.0 - xi) ** 2 - 4.0 * math.sqrt(1.0 - xi) * math.sqrt(1.0 - kappa * xi)
    assert abs(residual) < 1e-13
    roots = np.roots([1.0, -8.0, 24.0 - 16.0 * kappa, -16.0 * (1.0 - kappa)])
    physical = [r.real for r in roots if abs(r.imag) < 1e-12 and 0.0 < r.real < 1.0]
    assert len(physical) == 1
    assert_allclose(xi, physical[0], rtol=1e-12)


@pytest.mark.parametrize(("nu", "xi"), [(0.0, 3.0 - math.sqrt(5.0)),
                                       (0.25, 2.0 - 2.0 / math.sqrt(3.0))])
def test_rayleigh_speed_exact_cases(nu, xi):
    """nu = 0 and nu = 1/4 factor the cubic: xi = 3 - sqrt(5) and 2 - 2/sqrt(3)."""
    material = Material(2700.0, 70e9, nu)
    assert_allclose(rayleigh_speed(material) / material.c_T, math.sqrt(xi), rtol=1e-14)


@pytest.mark.parametrize("nu", np.linspace(0.0, 0.49, 15))
def test_rayleigh_speed_viktorov_and_bergmann_approximations(nu):
    """Viktorov's (0.862 + 1.14 nu)/(1 + nu) is within 0.5% only for nu >~ 0.14 (1.4% low
    at nu = 0, where the exact c_R/c_T is sqrt(3 - sqrt 5) = 0.8740); Bergmann's
    (0.87 + 1.12 nu)/(1 + nu) is within 0.5% over the whole of [0, 0.49]."""
    material = Material(2700.0, 70e9, float(nu))
    ratio = rayleigh_speed(material) / material.c_T
    viktorov = (0.862 + 1.14 * nu) / (1.0 + nu)
    bergmann = (0.87 + 1.12 * nu) / (1.0 + nu)
    assert_allclose(ratio, viktorov, rtol=5e-3 if nu >= 0.14 else 1.5e-2)
    assert_allclose(ratio, bergmann, rtol=5e-3)


def test_resonances_keys():
    assert set(resonances(silica_monolayer())) == {
        "f_N_Hz", "f_S_Hz", "f_RH_Hz", "f_HR_Hz", "f_RH_iso_Hz", "K_N_N_per_m", "K_S_N_per_m",
        "G_N_N_per_m", "G_S_N_per_m", "c_R_m_per_s", "c_T_m_per_s", "c_L_m_per_s",
    }
