"""The detection spectrum (monofit.extraction.detection_spectrum): the windowed, zero-padded,
background-free spectrum extract_lines detects lines in, against a direct sum and the
closed form of a windowed sinusoid."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from monofit.extraction import detection_spectrum, extract_lines

DT = 0.25e-9
N = 800
TIME = DT * np.arange(N)


def test_power_is_the_windowed_dft_and_the_closed_form():
    # An undamped line on an exact bin of the padded grid, no background and no noise.
    size = 1 << math.ceil(math.log2(8 * N))
    f0 = 150 / (size * DT)  # bin 150 of the padded grid, ~11.7 cycles over the record
    amplitude = 0.7
    signal = amplitude * np.cos(2 * np.pi * f0 * TIME + 0.3)
    spectrum = detection_spectrum(TIME, signal, background="none")
    assert_allclose(np.diff(spectrum.frequency_Hz), 1 / (size * DT), rtol=1e-12)
    # Independent route: the direct sum of the windowed signal at that frequency.
    window = np.hanning(N + 2)[1:-1]
    direct = abs(np.sum(window * signal * np.exp(-2j * np.pi * f0 * TIME))) ** 2
    assert spectrum.power[150] == pytest.approx(direct, rel=1e-10)
    # Closed form: (a / 2 * sum(window))^2, less the negative-frequency image's leakage.
    assert spectrum.power[150] == pytest.approx((amplitude / 2 * window.sum()) ** 2, rel=2e-3)
    assert_allclose(spectrum.background_removed, signal, rtol=0, atol=1e-12)


@pytest.mark.parametrize("background, rate", [("exponential", 2e7), ("constant", 0.0)])
def test_peaks_and_threshold_are_the_extractions(background, rate):
    rng = np.random.default_rng(5)
    signal = (np.exp(-3e6 * TIME) * np.cos(2 * np.pi * 310e6 * TIME)
              + 0.4 * np.exp(-5e6 * TIME) * np.cos(2 * np.pi * 640e6 * TIME + 1.0)
              + 2.0 * np.exp(-rate * TIME) + 0.01 * rng.standard_normal(N))
    spectrum = detection_spectrum(TIME, signal, background=background, start_s=5e-9)
    fit = extract_lines(TIME, signal, background=background, start_s=5e-9)
    assert spectrum.time_s[0] >= 5e-9 and spectrum.time_s[0] == fit.time_origin_s
    assert len(spectrum.peaks_Hz) == fit.n_detected == 2
    assert_allclose(np.sort(spectrum.peaks_Hz), [310e6, 640e6],
                    atol=2 / (len(spectrum.time_s) * DT))
    n = len(spectrum.time_s)
    low, high = spectrum.band_Hz
    assert low == pytest.approx(2 / (n * DT), rel=1e-12)
    independent = n * (high - low) * DT
    assert spectrum.threshold == pytest.approx(
        spectrum.noise_power * math.log(independent / 0.01), rel=1e-12)
    inside = (spectrum.frequency_Hz >= low) & (spectrum.frequency_Hz <= high)
    assert spectrum.noise_power == pytest.approx(
        np.median(spectrum.power[inside]) / math.log(2), rel=1e-12)


def test_bad_arguments_name_themselves():
    with pytest.raises(ValueError, match="background"):
        detection_spectrum(TIME, np.zeros(N), background="linear")
    with pytest.raises(ValueError, match="start_s"):
        detection_spectrum(TIME, np.zeros(N), start_s=TIME[-1])
