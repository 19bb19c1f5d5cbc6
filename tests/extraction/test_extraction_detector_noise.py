"""The detector's noise model (a two-pole low pass of white noise, band-limited at the Nyquist
frequency): its autocovariance against closed forms and the lab benchmark's own circulant,
the exact restricted likelihood against a dense computation, the covariance of the
whitened least squares under it, its fit on noise drawn by the benchmark's generator, the
delta-method factor against its closed form, and where the extraction uses it."""
import math
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.linalg import toeplitz
from scipy.signal import lfilter

from monofit._bench.lab_extraction_bench import lab_noise, lab_noise_autocovariance
from monofit.extraction import _detector_noise as dn
from monofit.extraction import _lines, extract_lines
from monofit.extraction._uncertainty import covariance_under

DT = 1.8266877808990658e-10  # the lab benchmark's sampling interval at 3 um (s)


def test_autocovariance_is_the_closed_form_where_the_band_limit_does_not_matter():
    # nu_c = 0.02: the power beyond the Nyquist frequency, 2 int_(1/2)^inf (nu_c / nu)^4 =
    # 8.5e-7, is 2.7e-5 of the whole (pi nu_c / 2), so the band-limited autocovariance is
    # that of the continuous process sampled, (1 + a l) exp(-a l), to about 3e-5.
    cutoff = 0.02
    lags = np.arange(60)
    a = 2 * math.pi * cutoff
    assert_allclose(dn.detector_autocovariance(cutoff, 60), (1 + a * lags) * np.exp(-a * lags),
                    atol=6e-5)


def test_autocovariance_is_the_lab_benchmarks_at_1_ghz():
    # The benchmark's noise is circular over its record (289 samples), its covariance the
    # inverse FFT of |H|^2 on the FFT's frequencies: an independent route (another grid).
    acov = lab_noise_autocovariance(289, DT, 1e9, 100.0)
    assert_allclose(dn.detector_autocovariance(1e9 * DT, 30), acov[:30] / acov[0], atol=2e-5)


@pytest.mark.parametrize("phi", [[0.6], [0.9], [0.8, -0.3], [1.2, -0.5]])
def test_ar_autocovariance_against_the_impulse_response(phi):
    impulse = lfilter([1.0], np.concatenate(([1.0], -np.asarray(phi))), np.eye(1, 4000)[0])
    expected = [impulse[: len(impulse) - lag] @ impulse[lag:] for lag in range(12)]
    assert_allclose(dn.ar_autocovariance(phi, 12), expected, rtol=1e-10)
    if len(phi) == 1:
        p = phi[0]
        assert_allclose(dn.ar_autocovariance(phi, 5), p ** np.arange(5) / (1 - p * p),
                        rtol=1e-12)


def test_restricted_likelihood_against_a_dense_computation():
    rng = np.random.default_rng(11)
    n, p = 80, 3
    columns = rng.standard_normal((n, p))
    residual = rng.standard_normal(n)
    acov = dn.detector_autocovariance(0.15, n)
    value, variance, dof = dn.restricted_likelihood(acov, [(columns, residual)])
    r_inv = np.linalg.inv(toeplitz(acov))
    information = columns.T @ r_inv @ columns
    projector = r_inv - r_inv @ columns @ np.linalg.solve(information, columns.T @ r_inv)
    rss = residual @ projector @ residual
    expected = (0.5 * (n - p) * (math.log(2 * math.pi * rss / (n - p)) + 1)
                + 0.5 * np.linalg.slogdet(toeplitz(acov))[1]
                + 0.5 * np.linalg.slogdet(information)[1])
    assert dof == n - p
    assert_allclose(value, expected, rtol=1e-10)
    assert_allclose(variance, rss / (n - p), rtol=1e-10)
    # Two blocks add their terms, one variance profiled over both.
    other = rng.standard_normal(40)
    two, variance_two, dof_two = dn.restricted_likelihood(
        acov, [(columns, residual), (np.ones((40, 1)), other)])
    inv_two = np.linalg.inv(toeplitz(acov[:40]))
    ones = np.ones(40)
    rss_two = other @ inv_two @ other - (ones @ inv_two @ other) ** 2 / (ones @ inv_two @ ones)
    assert dof_two == n - p + 39
    assert_allclose(variance_two, (rss + rss_two) / dof_two, rtol=1e-10)
    expected_two = (0.5 * dof_two * (math.log(2 * math.pi * variance_two) + 1)
                    + 0.5 * np.linalg.slogdet(toeplitz(acov))[1]
                    + 0.5 * np.linalg.slogdet(information)[1]
                    + 0.5 * np.linalg.slogdet(toeplitz(acov[:40]))[1]
                    + 0.5 * math.log(ones @ inv_two @ ones))
    assert_allclose(two, expected_two, rtol=1e-10)


def test_covariance_under_is_the_dense_sandwich():
    rng = np.random.default_rng(5)
    n, p = 60, 4
    whiten = np.array([1.0, -0.7, 0.2])
    filter_matrix = np.zeros((n - 2, n))
    for lag, tap in enumerate(whiten):
        filter_matrix[np.arange(n - 2), np.arange(2, n) - lag] = tap
    jac = filter_matrix @ (rng.standard_normal((n, p)) * [1.0, 1e3, 1e-2, 5.0])
    acov = 0.3 * dn.detector_autocovariance(0.2, n)
    bread = np.linalg.inv(jac.T @ jac)
    expected = bread @ jac.T @ filter_matrix @ toeplitz(acov) @ filter_matrix.T @ jac @ bread
    assert_allclose(covariance_under(jac, whiten, acov), expected, rtol=1e-8)
    # White noise and no filter: the Fisher inverse s^2 (J^T J)^-1.
    white = np.zeros(n)
    white[0] = 0.3
    plain = rng.standard_normal((n, p))
    assert_allclose(covariance_under(plain, np.array([1.0]), white),
                    0.3 * np.linalg.inv(plain.T @ plain), rtol=1e-10)


def test_fit_detector_recovers_the_cutoff_of_the_benchmarks_noise():
    # 30 runs of 300 samples of the lab benchmark's noise (its own generator: two records
    # through the detector, circularly), an offset the only column: nu_c within 4 % on
    # average (standard error about 1.5 %), the variance within 5 %.
    rng = np.random.default_rng(2026)
    cutoffs, variances = [], []
    for _ in range(30):
        x = lab_noise(rng, 300, DT, 1e9, 100.0)
        cutoff, variance, value = dn.fit_detector([(np.ones((300, 1)) / math.sqrt(300), x)])
        assert math.isfinite(value)
        cutoffs.append(cutoff / (1e9 * DT))
        variances.append(variance * 100.0**2)
    assert abs(np.mean(cutoffs) - 1.0) < 0.04, np.mean(cutoffs)
    assert abs(np.mean(variances) - 1.0) < 0.05, np.mean(variances)


def test_inflation_matches_the_closed_form_of_a_line_in_detector_noise():
    """One line at 0.02 cycles per sample and an offset in the detector's noise (nu_c =
    0.1), 1000 samples. For a Gaussian stationary noise of spectrum s^2 R(nu; eta), eta =
    ln nu_c, the Whittle Fisher information of eta, (N / 2) mean_nu((d ln S / d eta)^2),
    becomes with ln s^2 profiled out (N / 2) var_nu(d ln R / d eta), the variance over the
    band, the profiled variance moves as -mean_nu(d ln R / d eta), and a
    narrow line's sd goes as sqrt(s^2 R(nu_line)): g = (d ln R(nu_line) - mean d ln R) / 2,
    var ln sd = g^2 / I + 1 / (2 (N - P)) and the factor sqrt(nu / (nu - 2)), nu = 1 / (2
    var). The offset's g is that at nu = 0."""
    size, cutoff, f = 1000, 0.1, 0.02
    n = np.arange(size, dtype=float)
    truth = 0.3 + np.exp(-0.001 * n) * np.cos(2 * np.pi * f * n + 0.4)
    rng = np.random.default_rng(8)
    grid = np.fft.fftfreq(8 * size)
    gain = 1.0 / (1.0 + 1j * grid / cutoff) ** 2
    noise = np.fft.ifft(np.fft.fft(rng.standard_normal(8 * size)) * gain).real[:size]
    setting = _lines._Setting(n, truth + 0.05 * noise / noise.std(), "constant",
                              (2 / size, 0.5 - 2 / size), rate_max=1.0)
    whitened = _lines.replace(setting, whiten=np.array([1.0, -0.8, 0.2]))
    fit = whitened.refine([f], [0.001], None)
    blocks = [_lines._unit_columns(whitened, fit)]
    fitted, variance, _ = dn.fit_detector(blocks)
    _, _, dof = dn.restricted_likelihood(dn.detector_autocovariance(fitted, size), blocks)
    choice = dn.NoiseChoice(cutoff=fitted, variance=variance, count=size,
                            pretrigger_samples=0, dof=dof, bic_detector=0.0, bic_ar=0.0)
    factors = dn.inflation(blocks, choice, fit.jacobian, whitened.whiten, 3.0)
    band = np.linspace(-0.5, 0.5, 200001)
    x2 = (band / fitted) ** 2
    derivative = 4 * x2 / (1 + x2)  # d ln R / d eta, R = (1 + (nu / nu_c)^2)^-2
    information = 0.5 * size * np.var(derivative)

    def expected(nu_line):
        line = 4 * (nu_line / fitted) ** 2 / (1 + (nu_line / fitted) ** 2)
        g = 0.5 * (line - np.mean(derivative))
        return 1.0 / (2 * (g**2 / information + 1.0 / (2 * dof)))

    nu = 2 * factors**2 / (factors**2 - 1)
    assert_allclose(nu[:2], expected(fit.theta[0]), rtol=0.1)
    assert_allclose(nu[4], expected(0.0), rtol=0.1)
    assert np.all(factors >= 1.0)


def test_one_noise_for_the_residual_and_the_pretrigger_unless_the_residual_holds_more():
    # The benchmark's noise in both blocks: the likelihood-ratio statistic of one detector
    # model against two is chi-square of 2 degrees of freedom (mean 2; 40 draws: within
    # 0.8 of it, its standard error 0.32), and the detector's model is chosen. A misfit in the
    # residual block only, a 25 MHz cosine of 5 noise sd: statistic 31, refused (the test's
    # power is limited: at 2 sd the statistic is 4, at 3 sd 13, below the 13.8 of 1e-3).
    rng = np.random.default_rng(77)
    statistics = []
    for _ in range(40):
        first = lab_noise(rng, 150, DT, 1e9, 100.0)
        second = lab_noise(rng, 130, DT, 1e9, 100.0)
        blocks = [(np.ones((150, 1)) / math.sqrt(150), first),
                  (np.ones((130, 1)) / math.sqrt(130), second)]
        _, _, joint = dn.fit_detector(blocks)
        statistics.append(dn.consistency_statistic(blocks, joint))
    assert abs(np.mean(statistics) - 2.0) < 0.8, np.mean(statistics)
    assert dn.choose_noise_model(blocks, np.array([0.8, -0.2])) is not None
    drift = 5e-2 * np.cos(2 * np.pi * 25e6 * DT * np.arange(150))
    misfit = [(blocks[0][0], blocks[0][1] + drift), blocks[1]]
    assert dn.choose_noise_model(misfit, np.array([0.8, -0.2])) is None


def test_pretrigger_ends_four_rise_widths_before_the_pump():
    head = np.zeros(120)
    head[100:110] = [0.1, 0.6, 1.0, 0.7, 0.3, 0.2, 0.1, 0.1, 0.1, 0.1]
    # Median 0; half the peak (0.5) first exceeded at 101: rise width 2 samples, end 102 - 8.
    assert_allclose(_lines._pretrigger(head, 102), head[:94])
    assert _lines._pretrigger(head[:30], 18) is None  # 14 samples left, fewer than 16


def _lab_like_trace(rng, pretrigger):
    """A line at 0.13 cycles per ns (131 MHz) on a decay, from t = 0, after `pretrigger`
    samples of nothing and a spike at t = 0, sampled every DT, in the benchmark's noise."""
    after = 300
    t = DT * np.arange(-pretrigger, after)
    signal = np.where(t >= 0, np.exp(-t / 40e-9) * np.cos(2 * np.pi * 131e6 * t)
                      + 0.5 * np.exp(-t / 60e-9), 0.0)
    signal = signal + 3.0 * np.exp(-0.5 * (t / 0.4e-9) ** 2)
    return t, signal + lab_noise(rng, len(t), DT, 1e9, 100.0)


def test_the_extraction_states_lab_sigmas_under_the_detector_model():
    rng = np.random.default_rng(4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t, signal = _lab_like_trace(rng, 120)
        fit = extract_lines(t, signal, start_s=5e-9)
        short_t, short_signal = _lab_like_trace(rng, 0)
        without = extract_lines(short_t, short_signal, start_s=5e-9)
    assert fit.noise_ar and without.noise_ar
    assert abs(fit.noise_cutoff_Hz / 1e9 - 1.0) < 0.3, fit.noise_cutoff_Hz
    # The pre-trigger: the samples before the spike less four rise widths.
    assert 100 <= fit.noise_pretrigger_samples <= 116
    assert without.noise_pretrigger_samples == 0 and without.noise_cutoff_Hz is not None
    # Other methods keep their residual-based sigmas and say so.
    restated = fit.with_uncertainty("whittle")
    assert restated.noise_cutoff_Hz is None and restated.noise_pretrigger_samples == 0
    assert_allclose(restated.f_Hz, fit.f_Hz, rtol=0)


def test_white_noise_fits_no_detector_model():
    rng = np.random.default_rng(9)
    t = DT * np.arange(400)
    signal = np.exp(-t / 40e-9) * np.cos(2 * np.pi * 131e6 * t) + rng.normal(0, 0.01, 400)
    fit = extract_lines(t, signal)
    assert fit.noise_ar == () and fit.noise_cutoff_Hz is None
