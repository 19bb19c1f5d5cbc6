"""A diameter spread and a stiffness spread of isolated spheres make the same lines to first
order (models/ensemble.py, equivalent_stiffness_spread and equivalent_stiffness_factor)."""
import dataclasses
import math

import numpy as np
from numpy.testing import assert_allclose

from helpers.cases import silica
from monofit.models import solve
from monofit.models.broadening import broadened_lines
from monofit.models.ensemble import equivalent_stiffness_factor, equivalent_stiffness_spread


def test_the_equivalent_spread_and_springs_in_closed_form():
    assert_allclose(equivalent_stiffness_spread(0.1, 0.03), math.hypot(0.1, 0.07), rtol=1e-15)
    assert equivalent_stiffness_spread(0.08, 0.0) == 0.08
    assert_allclose(equivalent_stiffness_factor(0.043), math.exp(4 * 0.043**2), rtol=1e-15)


def test_the_median_resonance_of_both_ensembles_is_the_same():
    """Sampled spheres (the ensemble's definition: E[D] = D, E[K] = K, K ~ D^(2/3) times the
    contact disorder, m ~ D^3): the median and the spread of ln (K / m) of a diameter
    ensemble equal those of the stiffness ensemble of the equivalent spread whose springs
    are equivalent_stiffness_factor times larger (seeded, 4e5 spheres)."""
    rng = np.random.default_rng(7)
    s_K, s_D, n = 0.05, 0.06, 400_000
    xi_K, xi_D = rng.standard_normal((2, n))
    D = np.exp(s_D * xi_D - 0.5 * s_D**2)                       # E[D] = 1
    K = np.exp(s_K * xi_K) * D ** (2 / 3) * math.exp(-0.5 * s_K**2 + s_D**2 / 9)
    assert abs(K.mean() - 1) < 4 * K.std() / math.sqrt(n)
    ln_ratio = np.log(K / D**3)
    s = equivalent_stiffness_spread(s_K, s_D)
    equivalent = math.log(equivalent_stiffness_factor(s_D)) - 0.5 * s * s  # ln K_0 - ln m
    assert_allclose(np.median(ln_ratio), equivalent, atol=4 * s / math.sqrt(n))
    assert_allclose(ln_ratio.std(), s, rtol=5e-3)


def test_the_lines_of_the_two_ensembles_agree_to_second_order():
    """broadened_lines of a diameter spread 3 s / 7 and of a stiffness spread s (springs times
    the equivalent factor), isolated silica, loss 0.02: the sphere lines (Q < 30) agree in
    Re f to 0.5 % of f (under 0.06 half widths) and in Im f to 6 % at s = 0.1; to 0.2 % and
    3 % at s = 0.05."""
    mean = dataclasses.replace(silica(interacting=False), loss_factor=0.02)
    k = 2 * math.pi / np.array([2e-6, 4e-6, 8e-6, 14e-6])
    poles = solve(mean, k, "elastic-full", leaky=True).f_Hz
    keep = np.isfinite(poles) & (poles.imag > 1e-4 * poles.real)
    k_lines = np.broadcast_to(k[:, None], poles.shape)[keep]
    poles = poles[keep]
    for s, f_tolerance, width_tolerance in ((0.05, 0.002, 0.03), (0.1, 0.005, 0.06)):
        s_D = 3 * s / 7
        factor = equivalent_stiffness_factor(s_D)
        stiff = broadened_lines(
            dataclasses.replace(mean, stiffness_spread=s, K_N=factor * mean.K_N,
                                K_S=factor * mean.K_S),
            k_lines, poles.real, "elastic-full", width_Hz=poles.imag)
        sizes = broadened_lines(dataclasses.replace(mean, diameter_spread=s_D), k_lines,
                                poles.real, "elastic-full", width_Hz=poles.imag)
        sphere = np.isfinite(stiff) & np.isfinite(sizes) & (stiff.real < 60 * stiff.imag)
        assert sphere.sum() >= 4
        assert_allclose(sizes.real[sphere], stiff.real[sphere], rtol=f_tolerance)
        assert_allclose(sizes.imag[sphere], stiff.imag[sphere], rtol=width_tolerance)
