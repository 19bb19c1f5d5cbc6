"""Noise that is not white, and traces that are no sum of damped sinusoids: no false lines,
stated sigmas that hold under correlated noise, warnings for growing and clipped lines."""
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers.extraction_cases import RECORD, SINGLE, TIME, N, clean, lines
from monofit.extraction import ExtractionWarning, extract_lines
from monofit.extraction._lines import _noise_model

RHO = 0.9  # lag-1 correlation of the AR(1) noise


def ar1(rng, n, innovation_sigma, rho=RHO):
    """AR(1) noise x[i] = rho x[i-1] + e[i], started in its stationary distribution."""
    e = rng.normal(0.0, innovation_sigma, n)
    x = np.empty(n)
    x[0] = e[0] / np.sqrt(1.0 - rho**2)
    for i in range(1, n):
        x[i] = rho * x[i - 1] + e[i]
    return x


def lag_one_correlation(phi):
    """Lag-1 autocorrelation of an AR(1) or AR(2) process (Yule-Walker): phi_1 / (1 - phi_2)."""
    return phi[0] / (1.0 - (phi[1] if len(phi) > 1 else 0.0))


@pytest.mark.parametrize("first", range(0, 20, 2))
def test_correlated_noise_alone_gives_no_line(first):
    # 20 traces (2 per case) of AR(1) noise, lag-1 correlation 0.9, no signal: its slow
    # wandering was taken for lines (sigma 0.2-1 MHz) by the white-noise criterion.
    for seed in range(first, first + 2):
        fit = extract_lines(TIME, ar1(np.random.default_rng(300 + seed), N, 0.01))
        assert fit.lines == (), (seed, fit.f_Hz)
        assert 1 <= len(fit.noise_ar) <= 2
        # Yule-Walker on the residual, the slow part partly taken by the background: low.
        assert abs(lag_one_correlation(fit.noise_ar) - RHO) < 0.12, fit.noise_ar


def test_the_noise_model_is_estimated_and_white_noise_is_white():
    rng = np.random.default_rng(12)
    assert_allclose(_noise_model(ar1(rng, 4000, 1.0)), [RHO], atol=0.02)
    # The whiteness test has level 1e-6: 30 white draws give no noise model.
    assert all(_noise_model(rng.normal(size=N)) is None for _ in range(30))


def test_a_step_gives_no_line():
    # A step is no damped sinusoid: its misfit by the background put a line at the lowest
    # frequency searched, 2 / T, pinned at the edge of the band.
    rng = np.random.default_rng(7)
    for seed in range(3):
        step = np.where(TIME > (0.3 + 0.2 * seed) * RECORD, 1.0, 0.0)
        fit = extract_lines(TIME, step + rng.normal(0, 0.01, N))
        assert fit.lines == (), fit.f_Hz


@pytest.mark.parametrize("seed", range(4))
def test_a_slightly_drifting_line_gets_no_companion(seed):
    # 200 MHz, FWHM 3 MHz, its frequency drifting by 0.5 MHz over the record, SNR 100.
    drift = 0.5e6 / RECORD
    phase = 2 * np.pi * (200e6 * TIME + 0.5 * drift * TIME**2)
    signal = np.exp(-np.pi * 3e6 * TIME) * np.cos(phase)
    fit = extract_lines(TIME, signal + np.random.default_rng(60 + seed).normal(0, 0.01, N))
    assert len(fit.lines) == 1, fit.f_Hz
    # Its frequency is the drifting one's, near the start of the record where it is strong.
    assert 200e6 <= fit.f_Hz[0] <= 200.5e6


def _pulls_in_correlated_noise(reps, seed):
    truth = lines([120e6], [4e6], [1.0], [0.7])
    rng = np.random.default_rng(seed)
    pulls = []
    for _ in range(reps):
        fit = extract_lines(TIME, clean(truth) + ar1(rng, N, 0.02))
        assert len(fit.lines) == 1, fit.f_Hz
        pulls.append([(fit.f_Hz[0] - 120e6) / fit.sigma_Hz[0],
                      (fit.fwhm_Hz[0] - 4e6) / fit.lines[0].fwhm_sigma_Hz])
    return np.abs(np.array(pulls))


@pytest.mark.slow
def test_a_line_in_correlated_noise_has_sane_intervals():
    # 30 draws: the stated 95 % intervals cover at least 80 % (binomial standard error
    # 0.04; measured 0.87 for f, 1.00 for the width; 68 %: 0.63, 0.73). With the white
    # noise model the same draws give false companions (the line count fails).
    pulls = _pulls_in_correlated_noise(30, seed=5)
    assert np.all((pulls < 1.959964).mean(axis=0) >= 0.8), pulls
    assert np.all((pulls < 1.0).mean(axis=0) >= 0.45), pulls


def test_a_growing_line_is_refused_with_a_warning():
    # Its width beyond the bound -1 / (pi N dt): fitted there with a meaningless sigma.
    growing = lines([150e6], [-8e6], [0.3], [0.2])
    signal = clean(growing) + np.random.default_rng(4).normal(0, 0.01, N)
    with pytest.warns(ExtractionWarning, match="growing faster than the record allows"):
        fit = extract_lines(TIME, signal)
    assert all(abs(line.f_Hz - 150e6) > 5e6 for line in fit.lines)


def test_a_line_that_grows_within_the_bound_is_kept_with_a_warning():
    growing = lines([150e6], [-1e6], [0.3], [0.2])
    signal = clean(growing) + np.random.default_rng(4).normal(0, 0.003, N)
    with pytest.warns(ExtractionWarning, match=r"the line at 1\.5\d*e\+08 Hz grows"):
        fit = extract_lines(TIME, signal)
    assert len(fit.lines) == 1
    assert abs(fit.fwhm_Hz[0] + 1e6) <= 4 * fit.lines[0].fwhm_sigma_Hz


def test_a_clipped_line_is_flagged():
    clipped = np.clip(np.sin(2 * np.pi * 60e6 * TIME), -0.7, 0.7)
    with pytest.warns(ExtractionWarning, match="largest value 0.7 in 100 of 400 samples"):
        extract_lines(TIME, clipped, background="none")


def test_an_ordinary_trace_gives_no_warning():
    signal = clean(SINGLE) + np.random.default_rng(9).normal(0, 0.01, N)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ExtractionWarning)
        fit = extract_lines(TIME, signal)
    assert len(fit.lines) == 1 and fit.noise_ar == ()


def test_restricted_noise_model_recovers_the_correlation_the_fit_took():
    """AR(1) noise of lag-1 correlation 0.8 under one line and an offset, 120 samples, 200
    seeded draws: the lag-1 correlation of the fit's residual (Yule-Walker) is low by
    0.048 (10 standard errors: the fitted columns took the noise along them, at the line's
    frequency and at zero), the restricted likelihood's estimate is within 0.02 (what is
    left, about 2 rho / N, is the conditional likelihood's own small-sample bias)."""
    from scipy.signal import lfilter

    from monofit.extraction import _lines

    size, rho = 120, 0.8
    n = np.arange(size, dtype=float)
    truth = 0.3 + np.exp(-0.01 * n) * np.cos(2 * np.pi * 0.06 * n + 0.4)
    rng = np.random.default_rng(8)
    residual_based, restricted = [], []
    for _ in range(200):
        noise = 0.05 * lfilter([1.0], [1.0, -rho], rng.standard_normal(size + 200))[200:]
        setting = _lines._Setting(n, truth + noise, "constant", (2 / size, 0.5 - 2 / size),
                                  rate_max=1.0)
        fit = setting.refine([0.06], [0.01], None)
        r = setting.y - setting.model(fit)
        start = np.array([(r[:-1] @ r[1:]) / (r @ r)])
        residual_based.append(start[0])
        restricted.append(_lines._restricted_noise_model(setting, fit, start)[0])
    error = np.std(restricted) / np.sqrt(len(restricted))
    assert np.mean(residual_based) < rho - 0.035
    assert abs(np.mean(restricted) - rho) < 0.02
    assert error < 0.006


@pytest.mark.parametrize("seed", [3, 4])
def test_noise_model_inflation_matches_the_ar1_closed_form(seed):
    """One line at 0.02 cycles per sample and an offset in AR(1) noise of correlation 0.9,
    4000 samples, under the AR(1) noise model phi of the restricted likelihood. The
    autoregressive whitening of a column at angular frequency w divides its sd by
    |1 - phi e^(-iw)|, the profiled innovation variance is stationary in phi at the
    optimum, and var(phi) = (1 - phi^2) / N: var(ln sd) = g^2 (1 - phi^2) / N +
    1 / (2 (N - p - P)) with g = (cos w - phi) / (1 - 2 phi cos w + phi^2), and the factor
    is sqrt(nu / (nu - 2)), nu = 1 / (2 var). The line's four parameters share the line's
    g; the offset's is g at w = 0, 1 / (1 - phi)."""
    from scipy.signal import lfilter

    from monofit.extraction import _lines

    size, rho, f = 4000, 0.9, 0.02
    n = np.arange(size, dtype=float)
    truth = 0.3 + np.exp(-0.001 * n) * np.cos(2 * np.pi * f * n + 0.4)
    rng = np.random.default_rng(seed)
    noise = 0.05 * lfilter([1.0], [1.0, -rho], rng.standard_normal(size + 200))[200:]
    setting = _lines._Setting(n, truth + noise, "constant", (2 / size, 0.5 - 2 / size),
                              rate_max=1.0)
    fit = setting.refine([f], [0.001], None)
    r = setting.y - setting.model(fit)
    phi = _lines._restricted_noise_model(setting, fit, np.array([(r[:-1] @ r[1:]) / (r @ r)]))
    whitened = _lines.replace(setting, whiten=np.array([1.0, -phi[0]]))
    fit = whitened.refine([fit.theta[0]], [fit.theta[1]], None)
    factors = _lines._noise_model_inflation(whitened, fit)
    nu = 2 * factors**2 / (factors**2 - 1)
    dof = size - 1 - fit.size
    w = 2 * np.pi * fit.theta[0]
    p = phi[0]
    g_line = (np.cos(w) - p) / (1 - 2 * p * np.cos(w) + p**2)
    g_offset = 1.0 / (1.0 - p)
    expected = [1.0 / (2 * (g**2 * (1 - p**2) / size + 1.0 / (2 * dof)))
                for g in (g_line, g_offset)]
    assert_allclose(nu[:4], expected[0], rtol=0.05)
    assert_allclose(nu[4], expected[1], rtol=0.05)
    assert np.all(factors >= 1.0)
