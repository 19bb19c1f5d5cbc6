"""The line estimator on signals with known lines: frequency, width and count recovered
within tolerances set by the Cramer-Rao bound, resolution below 1 / T, calibrated sigmas."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers.extraction_cases import (
    BACKGROUND,
    RECORD,
    SINGLE,
    THREE,
    TIME,
    N,
    bound,
    clean,
    lines,
    pair,
)
from monofit.extraction import extract_lines

# An estimate within 4.5 of its bound's sigma: a miss by chance has probability < 1e-5.
Z = 4.5


def assert_recovered(fit, truth, crb):
    assert len(fit.lines) == len(truth["f_Hz"]), fit.scores
    assert_allclose(fit.f_Hz, truth["f_Hz"], rtol=0, atol=Z * crb.sigma_Hz.max())
    assert np.all(np.abs(fit.f_Hz - truth["f_Hz"]) <= Z * crb.sigma_Hz)
    assert np.all(np.abs(fit.fwhm_Hz - truth["fwhm_Hz"]) <= Z * crb.fwhm_sigma_Hz)
    amplitude = np.array([line.amplitude for line in fit.lines])
    assert np.all(np.abs(amplitude - truth["amplitude"]) <= Z * crb.amplitude_sigma)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_three_lines_on_a_background(seed):
    sigma = 0.01  # SNR 100 for the strongest line (amplitude / noise sigma per sample)
    rng = np.random.default_rng(seed)
    fit = extract_lines(TIME, clean(THREE) + rng.normal(0, sigma, N))
    crb = bound(THREE, sigma)
    assert_recovered(fit, THREE, crb)
    # The white-noise Fisher sigmas are the bound at the estimate, the noise estimated:
    # within 15 %. The default sandwich estimates the same from the residual's
    # autocorrelation, a noisier estimate: over seeds 1-15 its sigma / bound was 0.95 on
    # average, 0.64 to 1.2 per line (the white one 0.91 to 1.06).
    assert_allclose(fit.with_uncertainty("white").sigma_Hz, crb.sigma_Hz, rtol=0.15)
    assert fit.uncertainty == "hac"
    assert_allclose(fit.sigma_Hz, crb.sigma_Hz, rtol=0.4)
    assert_allclose(fit.noise_sigma, sigma, rtol=0.15)
    assert fit.n_rejected == fit.n_candidates - 3 >= 0
    assert fit.success
    assert_allclose(fit.background_parameters["rate_per_s"], BACKGROUND["rate_per_s"],
                    rtol=0.05)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("decay_over_record", [0.01, 0.1])
def test_a_background_that_hardly_decays(seed, decay_over_record):
    # b N << 1: c0 + c1 exp(-b n) is nearly a straight line; fitted as c0, c1, b the least
    # squares wandered down the valley c0 = -c1 -> infinity, b -> 0 and ran out of
    # evaluations (4 of these 12 seeded cases). The fitted form d0 + d1 h(n; b) stays finite.
    sigma = 0.01
    parameters = {"offset": 0.0, "amplitude": 3.0, "rate_per_s": decay_over_record / RECORD}
    rng = np.random.default_rng(seed)
    signal = clean(THREE, parameters=parameters) + rng.normal(0, sigma, N)
    fit = extract_lines(TIME, signal)
    assert fit.success, fit.message
    assert_recovered(fit, THREE, bound(THREE, sigma, parameters=parameters))
    background = clean(lines([], [], [], []), parameters=parameters)
    assert_allclose(fit.evaluate(TIME) - fit.evaluate(TIME, background=False), background,
                    rtol=0, atol=3 * sigma)
    assert_allclose(fit.background_parameters["value_at_t0"], 3.0, rtol=0, atol=3 * sigma)


def test_start_leaves_out_a_settling_transient():
    # 20 samples of a fast drop that is neither a line nor the background, then the lines
    # (their t0 the first sample kept): from `start_s` on, the lines are recovered against
    # the bound of the samples kept.
    sigma = 0.01
    m = 20
    kept_time = TIME[m:]
    rng = np.random.default_rng(41)
    settling = 4.0 * np.exp(-np.arange(m) / 4.0) - 2.0
    signal = np.concatenate([settling, clean(THREE, time=kept_time)]) + rng.normal(0, sigma, N)
    fit = extract_lines(TIME, signal, start_s=TIME[m])
    assert fit.time_origin_s == TIME[m]
    assert_recovered(fit, THREE, bound(THREE, sigma, time=kept_time))
    assert_allclose(fit.evaluate(kept_time), clean(THREE, time=kept_time), rtol=0,
                    atol=5 * sigma)
    with pytest.raises(ValueError, match="`start_s` = .* leaves fewer than 16 samples"):
        extract_lines(TIME, signal, start_s=TIME[-10])
    with pytest.raises(ValueError, match="`start_s` must be a finite number"):
        extract_lines(TIME, signal, start_s=float("nan"))


def test_phases_and_the_fitted_signal():
    sigma = 0.01
    rng = np.random.default_rng(7)
    signal = clean(THREE) + rng.normal(0, sigma, N)
    fit = extract_lines(TIME, signal)
    crb = bound(THREE, sigma)
    phase = np.array([line.phase_rad for line in fit.lines])
    assert np.all(np.abs(phase - THREE["phase_rad"]) <= Z * crb.phase_sigma_rad)
    assert_allclose(fit.evaluate(TIME), clean(THREE), rtol=0, atol=5 * sigma)
    lines_only = clean(THREE, background="none")
    assert_allclose(fit.evaluate(TIME, background=False), lines_only, rtol=0, atol=5 * sigma)


@pytest.mark.parametrize("seed", [11, 12, 13, 14])
def test_two_lines_at_half_the_fft_resolution_are_resolved(seed):
    sigma = 0.01  # SNR 100
    truth = pair(0.5 / RECORD)
    rng = np.random.default_rng(seed)
    fit = extract_lines(TIME, clean(truth) + rng.normal(0, sigma, N))
    assert_recovered(fit, truth, bound(truth, sigma))


@pytest.mark.parametrize("seed", range(5))
def test_noise_and_background_alone_give_no_line(seed):
    rng = np.random.default_rng(100 + seed)
    no_lines = lines([], [], [], [])
    fit = extract_lines(TIME, clean(no_lines) + rng.normal(0, 0.01, N))
    assert fit.lines == ()
    assert fit.n_rejected == fit.n_candidates


def test_a_weak_line_below_the_criterion_is_left_out_and_counted():
    sigma = 0.01
    truth = lines([120e6, 260e6], [4e6, 4e6], [1.0, 0.0005], [0.7, 0.0])
    fit = extract_lines(TIME, clean(truth) + np.random.default_rng(5).normal(0, sigma, N))
    assert len(fit.lines) == 1
    assert abs(fit.lines[0].f_Hz - 120e6) < Z * bound(truth, sigma).sigma_Hz[0]


def test_background_none_and_constant():
    sigma = 0.01
    rng = np.random.default_rng(8)
    for kind, parameters in (("none", None), ("constant", {"offset": 1.5})):
        signal = clean(SINGLE, background=kind, parameters=parameters)
        fit = extract_lines(TIME, signal + rng.normal(0, sigma, N), background=kind)
        assert_recovered(fit, SINGLE, bound(SINGLE, sigma, background=kind,
                                            parameters=parameters))


def test_time_origin_and_units_do_not_matter():
    sigma = 0.01
    noise = np.random.default_rng(9).normal(0, sigma, N)
    signal = clean(SINGLE) + noise
    base = extract_lines(TIME, signal)
    shifted = extract_lines(TIME + 1e-6, 1e3 * signal)
    assert_allclose(shifted.f_Hz, base.f_Hz, rtol=1e-8)
    assert_allclose(shifted.sigma_Hz, base.sigma_Hz, rtol=1e-6)
    assert_allclose(shifted.lines[0].amplitude, 1e3 * base.lines[0].amplitude, rtol=1e-6)


def _coverage(reps, seed, max_lines):
    """Fractions of |estimate - truth| / stated sigma below 1 and 1.96, for f and fwhm."""
    sigma = 0.05
    rng = np.random.default_rng(seed)
    signal = clean(SINGLE)
    z = []
    for _ in range(reps):
        fit = extract_lines(TIME, signal + rng.normal(0, sigma, N), max_lines=max_lines)
        assert len(fit.lines) == 1
        line = fit.lines[0]
        z.append([(line.f_Hz - SINGLE["f_Hz"][0]) / line.sigma_Hz,
                  (line.fwhm_Hz - SINGLE["fwhm_Hz"][0]) / line.fwhm_sigma_Hz])
    z = np.abs(np.array(z))
    return (z < 1.0).mean(axis=0), (z < 1.959964).mean(axis=0)


def _within_binomial(observed, p, reps, k=3.0):
    return np.all(np.abs(observed - p) <= k * np.sqrt(p * (1 - p) / reps))


def test_stated_intervals_cover():
    reps = 120  # SNR 20, one line allowed: a few seconds
    inside68, inside95 = _coverage(reps, seed=21, max_lines=1)
    assert _within_binomial(inside68, 0.6827, reps), inside68
    assert _within_binomial(inside95, 0.9545, reps), inside95


@pytest.mark.slow
def test_stated_intervals_cover_long_study():
    reps = 1500
    inside68, inside95 = _coverage(reps, seed=22, max_lines=6)
    assert _within_binomial(inside68, 0.6827, reps), inside68
    assert _within_binomial(inside95, 0.9545, reps), inside95


@pytest.mark.parametrize("kwargs, match", [
    ({"background": "linear"}, "`background` must be one of"),
    ({"criterion": "mdl2"}, "`criterion` must be one of"),
    ({"max_lines": -1}, "`max_lines` must be a non-negative integer"),
    ({"false_alarm": 0.0}, "`false_alarm` must lie in"),
    ({"pad_factor": 0}, "`pad_factor` must be a positive integer"),
    ({"f_min_Hz": 2e9}, "the band `f_min_Hz`, `f_max_Hz`"),
])
def test_arguments_are_validated(kwargs, match):
    with pytest.raises(ValueError, match=match):
        extract_lines(TIME, clean(SINGLE), **kwargs)


def test_malformed_traces_are_refused():
    with pytest.raises(ValueError, match="evenly spaced"):
        extract_lines(TIME ** 1.01, clean(SINGLE))
    with pytest.raises(ValueError, match="`signal` must be finite"):
        extract_lines(TIME, np.where(TIME > 1e-7, np.nan, 0.0))
    with pytest.raises(ValueError, match="one length"):
        extract_lines(TIME, clean(SINGLE)[:-1])
    with pytest.raises(ValueError, match="at least 16"):
        extract_lines(TIME[:8], clean(SINGLE)[:8])


def test_a_silent_trace_gives_no_line():
    fit = extract_lines(TIME, np.zeros(N), background="none")
    assert fit.lines == () and fit.noise_sigma == 0.0


def test_aic_also_recovers_three_lines():
    sigma = 0.01
    fit = extract_lines(TIME, clean(THREE) + np.random.default_rng(31).normal(0, sigma, N),
                        criterion="aic")
    assert_recovered(fit, THREE, bound(THREE, sigma))


@pytest.mark.parametrize("factor", [1e200, 1e300, 1e-300])
def test_a_trace_of_extreme_scale_gives_the_same_lines(factor):
    # Mean and spread are taken of the trace divided by its largest magnitude: squares of
    # 1e200 overflow and of 1e-300 underflow, which gave "no line" before.
    signal = clean(SINGLE) + np.random.default_rng(3).normal(0, 0.01, N)
    base = extract_lines(TIME, signal)
    scaled = extract_lines(TIME, factor * signal)
    assert len(base.lines) == len(scaled.lines) == 1
    assert_allclose(scaled.f_Hz, base.f_Hz, rtol=1e-9)
    assert_allclose(scaled.fwhm_Hz, base.fwhm_Hz, rtol=1e-9)
    assert_allclose(scaled.sigma_Hz, base.sigma_Hz, rtol=1e-9)
    for ours, theirs in zip(scaled.lines, base.lines):
        assert_allclose([ours.amplitude, ours.amplitude_sigma],
                        [factor * theirs.amplitude, factor * theirs.amplitude_sigma], rtol=1e-9)
    assert_allclose(scaled.noise_sigma, factor * base.noise_sigma, rtol=1e-9)
