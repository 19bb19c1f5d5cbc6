"""DMT/Mindlin contact springs (models/contact.py) against the paper's closed forms."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from monofit.models import Material, contact_stiffness
from monofit.models.contact import (
    dmt_mindlin_stiffness,
    effective_modulus,
    effective_shear_modulus,
)

DIAMETER = 1.08e-6
WORK = 0.063
SILICA = Material(2200.0, 73e9, 0.17)
POISSON_RATIOS = [0.0, 0.17, 0.3, 0.49, -0.5]


def nu_star(nu):
    return 2.0 * (1.0 - nu) / (2.0 - nu)


@pytest.mark.parametrize("nu", POISSON_RATIOS)
def test_identical_materials_follow_eq_spring_const_reduced(nu):
    material = Material(2200.0, 73e9, nu)
    springs = contact_stiffness(material, material, DIAMETER, WORK)
    assert_allclose(springs.G_N / springs.K_N, 2.0 ** (-2.0 / 3.0), rtol=1e-12)
    assert_allclose(springs.K_S / springs.K_N, nu_star(nu), rtol=1e-12)
    assert_allclose(springs.G_S / springs.K_N, 2.0 ** (-2.0 / 3.0) * nu_star(nu), rtol=1e-12)


@pytest.mark.parametrize("nu", POISSON_RATIOS)
def test_paper_printed_radii_would_violate_the_paper_ratios(nu):
    """The text's R_c = R (sphere-sphere), R/2 (sphere-substrate) gives G_N/K_N = 2^(+2/3)."""
    material = Material(2200.0, 73e9, nu)
    e_star = effective_modulus(material, material)
    g_star = effective_shear_modulus(material, material)
    radius = DIAMETER / 2.0
    K_N, K_S = dmt_mindlin_stiffness(e_star, g_star, radius / 2.0, WORK)  # as printed
    G_N, G_S = dmt_mindlin_stiffness(e_star, g_star, radius, WORK)  # as printed
    assert_allclose(G_N / K_N, 2.0 ** (2.0 / 3.0), rtol=1e-12)
    assert not math.isclose(G_N / K_N, 2.0 ** (-2.0 / 3.0), rel_tol=0.1)
    assert not math.isclose(G_S / K_N, 2.0 ** (-2.0 / 3.0) * nu_star(nu), rel_tol=0.1)
    assert_allclose(K_S / K_N, nu_star(nu), rtol=1e-12)  # unaffected: same R_c


def test_effective_moduli_are_symmetric():
    a = Material(2200.0, 73e9, 0.17)
    b = Material(7800.0, 210e9, 0.3)
    assert_allclose(effective_modulus(a, b), effective_modulus(b, a), rtol=1e-15)
    assert_allclose(effective_shear_modulus(a, b), effective_shear_modulus(b, a), rtol=1e-15)


def test_effective_moduli_of_two_materials():
    a = Material(2200.0, 73e9, 0.17)
    b = Material(7800.0, 210e9, 0.3)
    e_star = 1.0 / ((1 - 0.17**2) / 73e9 + (1 - 0.3**2) / 210e9)
    g_star = 1.0 / ((2 - 0.17) / (73e9 / 2.34) + (2 - 0.3) / (210e9 / 2.6))
    assert_allclose(effective_modulus(a, b), e_star, rtol=1e-14)
    assert_allclose(effective_shear_modulus(a, b), g_star, rtol=1e-14)


@pytest.mark.parametrize("nu", POISSON_RATIOS)
def test_effective_moduli_of_identical_materials(nu):
    material = Material(2200.0, 73e9, nu)
    shear_modulus = 73e9 / (2.0 * (1.0 + nu))
    assert_allclose(effective_modulus(material, material), 73e9 / (2.0 * (1.0 - nu**2)),
                    rtol=1e-14)
    assert_allclose(effective_shear_modulus(material, material),
                    shear_modulus / (2.0 * (2.0 - nu)), rtol=1e-14)


def test_silica_normal_stiffness_from_eq_spring_const():
    radius = DIAMETER / 2.0
    e_star = 73e9 / (2.0 * (1.0 - 0.17**2))
    force = 2.0 * math.pi * WORK * radius  # F_DMT
    expected = (6.0 * e_star**2 * radius * force) ** (1.0 / 3.0)
    springs = contact_stiffness(SILICA, SILICA, DIAMETER, WORK)
    assert_allclose(springs.K_N, expected, rtol=1e-12)
    assert_allclose(springs.K_N, 992.7, atol=0.05)


def test_silica_shear_stiffness_printed_form():
    radius = DIAMETER / 2.0
    e_star = 73e9 / (2.0 * (1.0 - 0.17**2))
    g_star = 73e9 / (2.0 * 1.17) / (2.0 * (2.0 - 0.17))
    force = 2.0 * math.pi * WORK * radius
    expected = 8.0 * (0.75 * g_star**3 / e_star * radius * force) ** (1.0 / 3.0)
    springs = contact_stiffness(SILICA, SILICA, DIAMETER, WORK)
    assert_allclose(springs.K_S, expected, rtol=1e-12)


def springs_array(diameter, work):
    s = contact_stiffness(SILICA, SILICA, diameter, work)
    return np.array([s.K_N, s.K_S, s.G_N, s.G_S])


@pytest.mark.parametrize("factor", [8.0, 0.125, 27.0])
def test_stiffness_scales_as_work_of_adhesion_to_one_third(factor):
    assert_allclose(springs_array(DIAMETER, factor * WORK),
                    factor ** (1.0 / 3.0) * springs_array(DIAMETER, WORK), rtol=1e-12)


@pytest.mark.parametrize("factor", [8.0, 0.125, 27.0])
def test_stiffness_scales_as_diameter_to_two_thirds(factor):
    assert_allclose(springs_array(factor * DIAMETER, WORK),
                    factor ** (2.0 / 3.0) * springs_array(DIAMETER, WORK), rtol=1e-12)


def test_isolated_spheres_have_no_sphere_springs():
    springs = contact_stiffness(SILICA, SILICA, DIAMETER, WORK, interacting=False)
    assert springs.G_N == 0.0 and springs.G_S == 0.0
    assert springs.K_N == contact_stiffness(SILICA, SILICA, DIAMETER, WORK).K_N


def test_sphere_work_of_adhesion_defaults_to_substrate_value():
    assert contact_stiffness(SILICA, SILICA, DIAMETER, WORK) == contact_stiffness(
        SILICA, SILICA, DIAMETER, WORK, WORK)
    other = contact_stiffness(SILICA, SILICA, DIAMETER, WORK, 8.0 * WORK)
    base = contact_stiffness(SILICA, SILICA, DIAMETER, WORK)
    assert_allclose([other.G_N, other.G_S], [2.0 * base.G_N, 2.0 * base.G_S], rtol=1e-12)
    assert (other.K_N, other.K_S) == (base.K_N, base.K_S)
