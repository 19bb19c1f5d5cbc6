"""The signal model, its analytic Jacobian, and the Cramer-Rao bound helper."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers.extraction_cases import BACKGROUND, DT, THREE, TIME, N
from monofit.extraction import (
    _model,
    cramer_rao_bound,
    damped_sinusoids,
    extract_lines,
    fit_cramer_rao,
)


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


def test_coloured_bound_of_a_fit_is_the_white_bound_in_the_white_limit():
    """fit_cramer_rao of the noiseless trace's own fit (the extraction's "decay" form of
    the background) in white noise, c = [sigma^2], against cramer_rao_bound of the true
    lines (the "exponential" form): the same function family, so the same line bounds."""
    truth_signal = damped_sinusoids(TIME, **THREE, background="exponential",
                                    background_parameters=BACKGROUND)
    fit = extract_lines(TIME, truth_signal, uncertainty="white")
    assert len(fit.lines) == 3
    sigma = 0.01
    coloured = fit_cramer_rao(fit, TIME, [sigma**2])
    white = cramer_rao_bound(TIME, **THREE, noise_sigma=sigma, background="exponential",
                             background_parameters=BACKGROUND)
    assert_allclose(coloured.sigma_Hz, white.sigma_Hz, rtol=1e-4)
    assert_allclose(coloured.fwhm_sigma_Hz, white.fwhm_sigma_Hz, rtol=1e-4)
    assert_allclose(coloured.amplitude_sigma, white.amplitude_sigma, rtol=1e-4)
    assert_allclose(coloured.phase_sigma_rad, white.phase_sigma_rad, rtol=1e-4)
    # Trailing zeros of the autocovariance are white noise too.
    padded = fit_cramer_rao(fit, TIME, [sigma**2, 0.0, 0.0])
    assert_allclose(padded.sigma_Hz, coloured.sigma_Hz, rtol=1e-12)


def test_coloured_bound_is_attained_by_generalised_least_squares():
    """One damped line on an offset in AR(1) noise of lag-1 correlation 0.9 (c_l = s^2 0.9^l):
    the frequency errors of generalised least squares (the residual whitened by the exact
    Cholesky factor of the noise covariance, the model written out here, numerical
    Jacobian) over 300 seeded draws have an RMS within 12 % (3 standard errors of an RMS of
    300 draws) of the coloured bound, which here is 1.21 times the white-noise bound of
    the same noise variance (the noise spectrum at the line, 0.06 cycles per sample, is
    (1 - rho^2) / abs(1 - rho exp(-i omega))^2 = 1.39 times its mean): the test can fail."""
    from scipy.linalg import cholesky, solve_triangular, toeplitz
    from scipy.optimize import least_squares

    size, dt, rho, sd = 200, 0.5e-9, 0.9, 0.05
    time = np.arange(size) * dt
    f0, rate0, amp0, phase0, offset0 = 120e6, 2e7, 1.0, 0.7, 0.3

    def signal(p):
        f, rate, amplitude, phase, offset = p
        return offset + amplitude * np.exp(-rate * time) * np.cos(2 * np.pi * f * time + phase)

    truth = np.array([f0, rate0, amp0, phase0, offset0])
    acov = sd**2 * rho ** np.arange(size)
    lower = cholesky(toeplitz(acov), lower=True)
    fit = extract_lines(time, signal(truth), background="constant", uncertainty="white")
    assert len(fit.lines) == 1
    bound = fit_cramer_rao(fit, time, acov).sigma_Hz[0]
    white = fit_cramer_rao(fit, time, [sd**2]).sigma_Hz[0]
    assert bound == pytest.approx(1.21 * white, rel=0.02)
    rng = np.random.default_rng(2026)
    errors = []
    scale = np.array([1e6, 1e6, 0.1, 0.1, 0.1])
    for _ in range(300):
        data = signal(truth) + lower @ rng.standard_normal(size)
        result = least_squares(
            lambda q: solve_triangular(lower, signal(truth + q * scale) - data, lower=True),
            np.zeros(5), xtol=1e-12, ftol=1e-12)
        errors.append(result.x[0] * scale[0])
    rms = float(np.sqrt(np.mean(np.square(errors))))
    assert rms == pytest.approx(bound, rel=0.12)
