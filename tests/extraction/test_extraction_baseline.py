"""The FFT-Lorentzian baseline finds an isolated line and merges two within 1 / T."""
import numpy as np

from helpers.extraction_cases import RECORD, SINGLE, TIME, N, clean, pair
from monofit.extraction.baseline import fft_lorentzian, lorentzian


def test_lorentzian_half_width():
    assert lorentzian(10.0, 2.0, 10.0, 4.0, 0.5) == 2.5
    assert lorentzian(12.0, 2.0, 10.0, 4.0, 0.0) == 1.0


def test_isolated_line_is_found():
    signal = clean(SINGLE) + np.random.default_rng(4).normal(0, 0.01, N)
    peaks = fft_lorentzian(TIME, signal)
    assert len(peaks) == 1
    assert abs(peaks[0].f_Hz - SINGLE["f_Hz"][0]) < 0.1 / RECORD
    assert peaks[0].sigma_Hz > 0


def test_two_lines_at_half_the_resolution_merge():
    truth = pair(0.5 / RECORD)
    signal = clean(truth) + np.random.default_rng(5).normal(0, 0.01, N)
    assert len(fft_lorentzian(TIME, signal)) == 1
