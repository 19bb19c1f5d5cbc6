"""The line count's significance rule asks whether the data need a line given the others
(step 4 of the extraction, :func:`monofit.extraction._lines._drop_significance`): a line is
kept when the model without it, the others refitted, is worse by the drop statistic that a
line alone at 4 sigma would give. Close lines whose amplitudes are correlated are kept; pure
noise and a background's misfit still give no line."""
import math
import warnings

import numpy as np
import pytest

from monofit._bench.lab_extraction_bench import _lab_pair, lab_noise
from monofit.extraction import ExtractionWarning, _lines, extract_lines, settling_start
from monofit.studies.lab_traces import LAB_BANDWIDTH_HZ
from tests.helpers.extraction_cases import DT, RECORD, TIME, N, clean, lines, pair


def _setting(y):
    n = np.arange(len(y), dtype=float)
    return _lines._Setting(n, y, "none", (2.0 / len(y), 0.5 - 2.0 / len(y)), rate_max=1.0)


@pytest.mark.parametrize("decay", [0.0, 0.002, 0.01, 0.05])
def test_kappa_is_the_closed_form_of_the_amplitude_decay_correlation(decay):
    # A line a exp(-g n) cos(2 pi f n + p) alone (no background): its amplitude column
    # e cos and its decay column -a n e cos are correlated, those of frequency and phase
    # (n e sin, e sin) are orthogonal to both up to terms oscillating at 2 f. So
    # kappa = 1 / (1 - rho^2), rho^2 = S1^2 / (S0 S2), S_m = sum n^m exp(-2 g n):
    # 4 for an undamped line, 2 for one that dies within the record.
    n = np.arange(1200, dtype=float)
    frequency = 0.11
    y = 2.0 * np.exp(-decay * n) * np.cos(2 * math.pi * frequency * n + 0.3)
    setting = _setting(y)
    fit = setting.refine([frequency], [decay], None)
    weight = np.exp(-2.0 * decay * n)
    s0, s1, s2 = (float(np.sum(n**m * weight)) for m in range(3))
    expected = 1.0 / (1.0 - s1 * s1 / (s0 * s2))
    np.testing.assert_allclose(_lines._self_information_ratio(fit, setting, 0), expected,
                               rtol=0.01)
    # The continuous limits, where the sums are near their integrals (g << 1 per sample).
    limit = {0.0: 4.0, 0.01: 2.0}.get(decay)
    if limit is not None:
        np.testing.assert_allclose(expected, limit, rtol=0.02)


@pytest.mark.parametrize("snr", [0.7, 1.5, 3.0])
def test_drop_significance_of_a_line_alone_is_its_marginal_significance(snr):
    # One line beside the exponential background in white noise: the drop test (the model
    # without the line refitted) scaled by kappa and the marginal Wald significance are
    # the same test, one nonlinear and one linearised; they agree to the nonlinearity,
    # which is small at 4-15 sigma.
    truth = lines([120e6], [3e6], [1.0], [0.7])
    rng = np.random.default_rng(20261218)
    y = clean(truth) + rng.standard_normal(N) / snr
    detection = _lines._detect(TIME, y, "exponential", None, None, None, 8, 0.01)
    setting = detection.setting
    fit = setting.refine([120e6 * DT], [math.pi * 3e6 * DT], detection.rate0)
    marginal = _lines._weakest(fit, setting.n_eff)
    assert 3.0 < marginal < 16.0
    np.testing.assert_allclose(_lines._drop_significance(fit, setting, 0), marginal,
                               rtol=0.02)


def test_close_pair_in_band_limited_noise_is_kept(monkeypatch):
    # Two lines 0.5 / T apart on the lab background and spike, through the lab pump and
    # detector, in the detector's band-limited noise at SNR 100 (the resolution case of
    # the lab benchmark, its draw that the marginal rule merged): the pair's marginal
    # significances fall below 4 (the amplitudes are correlated), the model without
    # either line is far worse.
    record = RECORD
    truth = pair(0.5 / record)
    time_s, signal = _lab_pair(np.random.default_rng(5), TIME, truth, 100.0)
    start = settling_start(time_s, signal)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExtractionWarning)
        fit = extract_lines(time_s, signal, start_s=start)
    assert fit.noise_ar  # coloured: the search ran on whitened samples
    found = sorted(line.f_Hz for line in fit.lines)
    assert len(found) == 2
    np.testing.assert_allclose(found, truth["f_Hz"], atol=0.25 * 0.5 / record)
    # The marginal rule alone (no drop test) merges the same trace into one line.
    monkeypatch.setattr(_lines, "_drop_significance", lambda fit, setting, j: 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExtractionWarning)
        merged = extract_lines(time_s, signal, start_s=start)
    assert len(merged.lines) == 1
    assert abs(merged.lines[0].f_Hz - 200e6) < 0.25 * 0.5 / record


@pytest.mark.parametrize("coloured", [False, True])
def test_pure_noise_gives_no_line(coloured):
    # The exponential background in white noise or in the lab detector's band-limited
    # noise (lag-1 correlation about 0.3 at 0.5 ns): six draws each, no line.
    truth = lines([], [], [], [])
    background = clean(truth)
    for seed in range(6):
        rng = np.random.default_rng(100 + seed)
        noise = (lab_noise(rng, N, DT, LAB_BANDWIDTH_HZ, 100.0) if coloured
                 else rng.standard_normal(N) / 100.0)
        fit = extract_lines(TIME, background + noise)
        assert fit.lines == (), (seed, [line.f_Hz for line in fit.lines])


def test_misfit_background_does_not_become_a_line():
    # A thermal grating (erfc(sqrt(t / tau)) and the reflectivity's 1 / sqrt(t)) fitted
    # with the exponential background at SNR 10^4: the residual's misfit is fitted as a
    # second candidate line, at the band's lower edge and overdamped, and refused; the
    # true line stays alone.
    from scipy.special import erfc

    truth = lines([120e6], [3e6], [1.0], [0.7])
    shifted = TIME + 2e-9
    y = (clean(truth, background="none") + 3.0 * erfc(np.sqrt(shifted / 30e-9))
         + 0.5 / np.sqrt(shifted / 1e-9)
         + np.random.default_rng(0).standard_normal(N) / 1e4)
    fit = extract_lines(TIME, y)
    assert fit.n_candidates >= 2
    assert len(fit.lines) == 1
    np.testing.assert_allclose(fit.lines[0].f_Hz, 120e6, atol=0.1 / RECORD)
