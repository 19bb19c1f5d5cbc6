"""Covariances of least-squares parameters in coloured noise (monofit.extraction._uncertainty).

Oracle: the least squares of a line's two quadratures, A cos(2 pi f n) + B sin(2 pi f n), in
AR(1) noise e_n = rho e_(n-1) + w_n (w white of unit variance). The estimate is
A_hat = (2 / N) sum cos(2 pi f n) e_n to first order in 1 / N, so its variance is
2 S(f) / N with S(f) = 1 / |1 - rho exp(-2 pi i f)|^2 the noise's spectral density (cycles
per sample, two-sided): independent of the estimators' lag windows, periodograms and block
draws. At f = 0.02, rho = 0.8, S = 18.9 while the noise variance is 1 / (1 - rho^2) = 2.78:
the white-noise sigma is 2.6 times too small.
"""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.signal import lfilter

from monofit.extraction import UNCERTAINTIES, damped_sinusoids, extract_lines
from monofit.extraction._model import covariance_from_jacobian
from monofit.extraction._uncertainty import bandwidth, parameter_covariance

RHO, FREQUENCY, SIZE = 0.8, 0.02, 4000


def _quadratures(rng):
    n = np.arange(SIZE)
    design = np.column_stack((np.cos(2 * math.pi * FREQUENCY * n),
                              np.sin(2 * math.pi * FREQUENCY * n)))
    noise = lfilter([1.0], [1.0, -RHO], rng.standard_normal(SIZE))
    coef = np.linalg.lstsq(design, noise, rcond=None)[0]
    return design, noise - design @ coef


def _exact_sigma():
    density = 1.0 / abs(1.0 - RHO * np.exp(-2j * math.pi * FREQUENCY)) ** 2
    return math.sqrt(2.0 * density / SIZE)


@pytest.mark.parametrize("method", ["hac", "whittle", "bootstrap"])
def test_coloured_noise_sigma_matches_the_closed_form(method):
    rng = np.random.default_rng(20261217)
    sigmas = []
    for _ in range(6):
        design, residual = _quadratures(rng)
        covariance = parameter_covariance(design, residual, SIZE - 2, method,
                                          rng=np.random.default_rng(1))
        sigmas.append(np.sqrt(np.diag(covariance)))
    # Six draws, both quadratures: the estimators' own scatter is about 10 % a draw.
    assert_allclose(np.mean(sigmas, axis=0), _exact_sigma(), rtol=0.15)


def test_white_sigma_is_too_small_in_coloured_noise():
    design, residual = _quadratures(np.random.default_rng(5))
    white = np.sqrt(np.diag(parameter_covariance(design, residual, SIZE - 2, "white")))
    assert np.all(white < 0.5 * _exact_sigma())


def test_white_method_is_the_white_fisher_inverse():
    rng = np.random.default_rng(7)
    jac = rng.standard_normal((300, 5)) * [1.0, 10.0, 1e-3, 1.0, 1e4]
    residual = rng.standard_normal(300)
    expected = residual @ residual / 295 * np.linalg.inv(jac.T @ jac)
    assert_allclose(parameter_covariance(jac, residual, 295, "white"), expected, rtol=1e-9)
    assert_allclose(covariance_from_jacobian(jac, residual @ residual / 295), expected,
                    rtol=1e-9)


@pytest.mark.parametrize("method", ["hac", "whittle", "bootstrap"])
def test_white_noise_gives_the_white_sigma(method):
    # In white noise every method estimates s^2 (J^T J)^-1 (within its own scatter). The
    # offset's column lives at zero frequency, where the residual's periodogram is zero
    # (J^T r = 0) and a real signal's bins pair up: the Whittle estimate there rests on
    # about 16 independent bins (25 % in the density), so its tolerance is wider.
    rng = np.random.default_rng(11)
    n = np.arange(SIZE)
    design = np.column_stack((np.cos(0.3 * n), np.sin(0.3 * n), np.ones(SIZE)))
    noise = rng.standard_normal(SIZE)
    residual = noise - design @ np.linalg.lstsq(design, noise, rcond=None)[0]
    white = np.sqrt(np.diag(parameter_covariance(design, residual, SIZE - 3, "white")))
    other = np.sqrt(np.diag(parameter_covariance(design, residual, SIZE - 3, method)))
    assert_allclose(other[:2], white[:2], rtol=0.1)
    assert_allclose(other[2], white[2], rtol=0.3)


def test_bandwidth_follows_the_autocorrelation():
    rng = np.random.default_rng(3)
    white = rng.standard_normal(2000)
    red = lfilter([1.0], [1.0, -0.95], white)
    # Andrews' AR(1) plug-in at the generating rho = 0.95: alpha = 4 rho^2 / ((1 - rho)^2
    # (1 + rho)^2) = 379.8, L = 1.1447 (alpha N)^(1/3) = 104.4; the estimate uses the
    # sample's own lag-1 autocorrelation (0.948 here).
    assert bandwidth(red) == pytest.approx(104.4, rel=0.1)
    assert bandwidth(white) <= 3


def test_extract_lines_states_each_method_of_the_same_lines():
    rng = np.random.default_rng(2)
    time = np.arange(2000) * 1e-10
    signal = damped_sinusoids(time, np.array([600e6]), np.array([5e6]), np.array([1.0]),
                              np.array([0.3]))
    signal = signal + 0.03 * lfilter([0.1], [1.0, -0.9], rng.standard_normal(2000)) * 10
    fit = extract_lines(time, signal, background="constant")
    assert fit.uncertainty == "hac"
    for method in UNCERTAINTIES:
        restated = fit.with_uncertainty(method)
        assert restated.uncertainty == method
        assert_allclose(restated.f_Hz, fit.f_Hz, rtol=0)
        direct = extract_lines(time, signal, background="constant", uncertainty=method)
        assert_allclose(direct.sigma_Hz, restated.sigma_Hz, rtol=1e-12)
        assert np.all(np.isfinite(restated.sigma_Hz) & (restated.sigma_Hz > 0))


def test_unknown_uncertainty_is_refused_naming_it():
    time = np.arange(64) * 1e-9
    with pytest.raises(ValueError, match="`uncertainty` must be one of"):
        extract_lines(time, np.sin(time * 1e9), uncertainty="sandwich")


@pytest.mark.parametrize("method", ["white", "bootstrap", None])
def test_extract_command_states_the_chosen_sigma(tmp_path, method):
    from monofit.cli import main
    from monofit.formats.peaks import read_peaks

    rng = np.random.default_rng(4)
    time = np.arange(800) * 1e-10
    signal = damped_sinusoids(time, np.array([600e6]), np.array([5e6]), np.array([1.0]),
                              np.array([0.3])) + 0.02 * rng.standard_normal(800)
    path = tmp_path / "trace.csv"
    path.write_text("# wavelength_m: 4e-06\ntime_s,signal\n"
                    + "".join(f"{float(t)!r},{float(s)!r}\n" for t, s in zip(time, signal)))
    out = tmp_path / "peaks.csv"
    options = [] if method is None else ["--uncertainty", method]
    assert main(["-q", "extract", str(path), "--start", "first", "--out", str(out),
                 *options]) == 0
    expected = extract_lines(time, signal, uncertainty=method or "hac")
    peaks = read_peaks(out)
    assert_allclose(peaks.sigma_Hz, expected.sigma_Hz, rtol=1e-6)
    words = {"white": "white noise", "bootstrap": "bootstrap", None: "Newey-West"}[method]
    assert words in out.read_text().splitlines()[0]
