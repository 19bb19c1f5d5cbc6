"""The signal model, its analytic Jacobian, and the Cramer-Rao bound helper."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers.extraction_cases import BACKGROUND, DT, THREE, TIME, N
from monofit.extraction import _model, cramer_rao_bound, damped_sinusoids


def test_damped_sinusoids_is_the_closed_form():
    t = TIME - TIME[0]
    expected = (BACKGROUND["offset"]
                + BACKGROUND["amplitude"] * np.exp(-BACKGROUND["rate_per_s"] * t))
    for f, w, a, phi in zip(*THREE.values()):
        expected = expected + a * np.exp(-np.pi * w * t) * np.cos(2 * np.pi * f * t + phi)
    got = damped_sinusoids(TIME, **THREE, background="exponential",
                           background_parameters=BACKGROUND)
    assert_allclose(got, expected, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("kind", ["none", "constant", "exponential"])
def test_analytic_jacobian_matches_finite_differences(kind):
    theta = _model.kernel_parameters(*THREE.values(), DT, kind, BACKGROUND)
    n = np.arange(N, dtype=float)
    _, jac = _model.model_jacobian(n, theta, 3, kind)
    numeric = np.empty_like(jac)
    for i in range(len(theta)):
        step = 1e-6 * max(abs(theta[i]), 1e-3)
        up, down = theta.copy(), theta.copy()
        up[i] += step
        down[i] -= step
        numeric[:, i] = (_model.model(n, up, 3, kind) - _model.model(n, down, 3, kind)) / (2 * step)
    scale = np.abs(jac).max(axis=0)
    assert_allclose(jac / scale, numeric / scale, rtol=0, atol=1e-6)


def test_bound_of_one_undamped_line_is_the_classical_one():
    # Real tone a cos(w n + phi) in white noise s2 (Rife & Boorstyn; Kay, Fundamentals I,
    # Example 3.14): var(w) >= 24 s2 / (a^2 N (N^2 - 1)), var(a) >= 2 s2 / N. The decay
    # is estimated too: the frequency decouples from it, the amplitude does not; at zero
    # decay a exp(-g n) ~ a - a g n is a straight line, whose intercept has 4 times the
    # variance of a mean: var(a) >= 8 s2 / N.
    a, sigma, n = 0.7, 0.05, 1000
    time = np.arange(n) * DT
    crb = cramer_rao_bound(time, [137e6], [0.0], [a], [0.4], sigma)
    omega = np.sqrt(24 * sigma ** 2 / (a ** 2 * n * (n ** 2 - 1)))
    assert_allclose(crb.sigma_Hz, [omega / (2 * np.pi * DT)], rtol=5e-3)
    assert_allclose(crb.amplitude_sigma, [np.sqrt(8 * sigma ** 2 / n)], rtol=5e-3)


def test_bound_scales_with_noise_and_amplitude():
    one = cramer_rao_bound(TIME, **THREE, noise_sigma=0.01)
    two = cramer_rao_bound(TIME, **THREE, noise_sigma=0.02)
    assert_allclose(two.sigma_Hz, 2 * one.sigma_Hz, rtol=1e-9)
    assert_allclose(two.fwhm_sigma_Hz, 2 * one.fwhm_sigma_Hz, rtol=1e-9)
    louder = dict(THREE, amplitude=2 * THREE["amplitude"])
    assert_allclose(cramer_rao_bound(TIME, **louder, noise_sigma=0.02).sigma_Hz,
                    one.sigma_Hz, rtol=1e-9)


def test_unknown_background_raises_the_bound_of_a_low_line():
    free = cramer_rao_bound(TIME, **THREE, noise_sigma=0.01)
    with_background = cramer_rao_bound(TIME, **THREE, noise_sigma=0.01,
                                       background="exponential",
                                       background_parameters=BACKGROUND)
    assert np.all(with_background.sigma_Hz >= free.sigma_Hz * (1 - 1e-9))
