"""The bulk-wave lines: square-root branch points of the surface response at the half-space's
c_T k and c_L k, none at a film's speeds (models/bulk_lines.py)."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers.cases import DIAMETER, SILICA, silica
from monofit.models import Layer, Material, Monolayer, response
from monofit.models.bulk_lines import bulk_line_frequencies, bulk_line_speeds

ALUMINIUM = Material(density=2700.0, youngs_modulus=70e9, poisson_ratio=0.35)
POLYSTYRENE = Material(density=1050.0, youngs_modulus=3.4e9, poisson_ratio=0.34)
STEPS = np.array([1e-8, 1e-7, 1e-6])


def _coated() -> Monolayer:
    """Polystyrene spheres on silica under 200 nm of aluminium (the film benchmark)."""
    return Monolayer.from_adhesion(POLYSTYRENE, SILICA, 1.5e-6, 0.07, interacting=False,
                                   area_per_sphere=4.5e-12,
                                   layers=(Layer(200e-9, ALUMINIUM),))


def _exponents(monolayer, k, f_b, side):
    """Slopes of ln |H(f) - H(f_b)| over ln |f - f_b| between the steps of STEPS, H the
    probed signal (1 - phi) w0 + phi Z of the trace simulator."""
    phi = min(1.0, math.pi * monolayer.radius**2 / monolayer.area_per_sphere)
    f = f_b * np.concatenate([[1.0], 1.0 + side * STEPS])
    H = response(monolayer, [k], f, "elastic-full")[0]
    probe = (1 - phi) * H[:, 1] + phi * H[:, 3]
    return np.diff(np.log(np.abs(probe[1:] - probe[0]))) / np.diff(np.log(STEPS))


def test_the_line_frequencies_are_c_k_over_2_pi():
    mono = silica(interacting=False)
    k = np.array([1e5, 3e5, 1e6])
    assert bulk_line_speeds(mono) == (SILICA.c_T, SILICA.c_L)
    assert_allclose(bulk_line_frequencies(mono, k),
                    np.stack([SILICA.c_T * k, SILICA.c_L * k], axis=1) / (2 * math.pi),
                    rtol=1e-15)
    # a film changes nothing: the lines are the half-space's
    assert bulk_line_speeds(_coated()) == (SILICA.c_T, SILICA.c_L)


@pytest.mark.parametrize("coated", [False, True])
@pytest.mark.parametrize("speed", ["c_T", "c_L"])
@pytest.mark.parametrize("side", [1, -1])
def test_the_half_space_speeds_are_square_root_branch_points(coated, speed, side):
    """|H - H(f_b)| ~ |f - f_b|^(1/2) on either side of c_T k and c_L k, bare and coated."""
    mono = _coated() if coated else Monolayer.from_adhesion(
        SILICA, SILICA, DIAMETER, 0.063, interacting=False)
    k = 2 * math.pi / 20e-6
    f_b = getattr(SILICA, speed) * k / (2 * math.pi)
    slopes = _exponents(mono, k, f_b, side)
    assert_allclose(slopes[0], 0.5, atol=0.005)     # the smallest steps: the singular part
    assert_allclose(slopes, 0.5, atol=0.03)


@pytest.mark.parametrize("speed", ["c_T", "c_L"])
def test_a_film_speed_is_no_branch_point(speed):
    """Across the film's c_T k and c_L k the response is analytic: |H - H(f_b)| ~ |f - f_b|."""
    mono = _coated()
    k = 2 * math.pi / 20e-6
    f_b = getattr(ALUMINIUM, speed) * k / (2 * math.pi)
    for side in (1, -1):
        assert_allclose(_exponents(mono, k, f_b, side), 1.0, atol=0.01)
