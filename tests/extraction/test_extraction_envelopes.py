"""Lines with a Gaussian (walk-off) envelope on the thermal grating's own background.

The traces are written out here from their closed forms (numpy and scipy.special only, none
of the extraction's model code): one line ``a exp(-g t - (t / tau_g)^2) cos(2 pi f t + phi)``
(a surface-wave packet walking out of the probe spot) on the background of an impulsive
thermal grating, ``c1 erfc(q sqrt(alpha t)) + c2 exp(-alpha q^2 t) / sqrt(t / t_ref)``
(displacement and reflectivity parts), t from the pump, zero before it, white Gaussian noise.
The fit starts 5 ns after the pump, as a lab trace is fitted after the settling.
"""
import math
import warnings

import numpy as np
import pytest
from scipy.special import erfc

from monofit.extraction import extract_lines
from monofit.extraction._model import voigt_fwhm

DT = 50e-12
F_LINE = 660e6
TAU_G = 6e-9          # walk-off time (s)
GAMMA = 2e7           # exponential decay (1/s)
Q = 2 * math.pi / 4e-6
ALPHA = 6.8e-5        # thermal diffusivity (m^2/s), tungsten
START = 5e-9
NOISE = 0.01


def walkoff_trace(rng, noise=NOISE):
    """(time_s, signal) of one draw; the line's amplitude 1 at the pump."""
    time = -5e-9 + (np.arange(1400) + 0.5) * DT
    after = time > 0
    t = np.where(after, time, 1.0)
    line = np.exp(-GAMMA * t - (t / TAU_G) ** 2) * np.cos(2 * math.pi * F_LINE * t + 0.7)
    background = 2.0 * erfc(Q * np.sqrt(ALPHA * t)) + 0.5 * np.exp(-ALPHA * Q**2 * t) / np.sqrt(
        t / 1e-9)
    signal = np.where(after, line + background, 0.0) + noise * rng.standard_normal(time.size)
    return time, signal


def true_fwhm(rate=GAMMA):
    """FWHM (Hz) of the line as the extraction states it: the Fourier transform of its
    envelope about the pump made symmetric, exp(-rate abs(tau) - (tau / tau_g)^2), found
    here by brute force on a fine grid."""
    tau = np.linspace(-40 * TAU_G, 40 * TAU_G, 2**18)
    envelope = np.exp(-rate * np.abs(tau) - (tau / TAU_G) ** 2)
    spectrum = np.abs(np.fft.rfft(envelope))
    freq = np.fft.rfftfreq(tau.size, tau[1] - tau[0])
    half = np.flatnonzero(spectrum < 0.5 * spectrum[0])[0]
    f_half = np.interp(0.5 * spectrum[0], spectrum[half: half - 2: -1], freq[half: half - 2: -1])
    return 2 * f_half


def test_voigt_width_against_brute_force_transform():
    # Olivero-Longbothum within 0.02 % of the transform computed here; s = 0 gives g / pi
    # to 3e-6 (0.5346 + sqrt(0.2166) = 1.000003).
    rate, spread = (GAMMA + 2 * START / TAU_G**2) * DT, DT / TAU_G
    assert voigt_fwhm(rate, spread) / DT == pytest.approx(true_fwhm(rate / DT), rel=5e-4)
    assert voigt_fwhm(GAMMA * DT, spread) / DT == pytest.approx(true_fwhm(), rel=5e-4)
    assert voigt_fwhm(0.01, 0.0) == pytest.approx(0.01 / math.pi, rel=1e-5)
    width, d_g, d_s = voigt_fwhm(rate, spread, derivative=True)
    step = 1e-7
    assert d_g == pytest.approx((voigt_fwhm(rate + step, spread) - voigt_fwhm(rate - step, spread))
                                / (2 * step), rel=1e-6)
    assert d_s == pytest.approx((voigt_fwhm(rate, spread + step) - voigt_fwhm(rate, spread - step))
                                / (2 * step), rel=1e-6)


def _extract(seed):
    time, signal = walkoff_trace(np.random.default_rng(seed))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return extract_lines(time, signal, start_s=START, background="auto", envelope="auto")


def test_walkoff_line_is_one_gaussian_line_on_the_thermal_background():
    fit = _extract(1)
    assert fit.background == "thermal"
    assert len(fit.lines) == 1
    line = fit.lines[0]
    assert line.envelope == "gaussian"
    assert abs(line.f_Hz - F_LINE) < 4 * line.sigma_Hz
    assert line.gaussian_time_s == pytest.approx(TAU_G, rel=0.1)
    # The Gaussian is centred on the pump (t = 0 here, found as the step's first sample):
    # the stated width is the line's own (91.8 MHz), not that of its envelope continued from
    # t0 (149.7 MHz, what a Gaussian referred to t0 gave).
    assert abs(line.fwhm_Hz - true_fwhm(GAMMA + 2 * START / TAU_G**2)) > 20 * line.fwhm_sigma_Hz
    assert fit.pump_time_s == pytest.approx(0.5 * DT, abs=1e-15)
    assert abs(line.fwhm_Hz - true_fwhm()) < 4 * line.fwhm_sigma_Hz


def _coverage(draws):
    inside = {"f": 0, "fwhm": 0}
    for seed in range(draws):
        fit = _extract(100 + seed)
        near = [line for line in fit.lines if abs(line.f_Hz - F_LINE) < 20e6]
        assert len(near) == 1, f"seed {100 + seed}: {len(near)} lines near the walk-off line"
        line = near[0]
        inside["f"] += abs(line.f_Hz - F_LINE) < 1.96 * line.sigma_Hz
        inside["fwhm"] += (abs(line.fwhm_Hz - true_fwhm())
                           < 1.96 * line.fwhm_sigma_Hz)
    return {key: value / draws for key, value in inside.items()}


@pytest.mark.slow
def test_walkoff_coverage_within_binomial_error():
    draws = 100
    coverage = _coverage(draws)
    error = math.sqrt(0.95 * 0.05 / draws)
    assert abs(coverage["f"] - 0.95) < 3 * error, coverage
    assert abs(coverage["fwhm"] - 0.95) < 3 * error, coverage


def test_two_lines_half_a_bin_apart_are_not_merged_into_one_gaussian_line():
    # Two exponential lines 0.5 / T apart beat as cos(pi df t) over the record: half a beat
    # period, which one line with a Gaussian envelope also fits. Grown from that Gaussian
    # line alone the ladder never reached the two lines (6 of these 10 draws merged, 3
    # resolved); with the exponential fits' own ladder beside it, 9 of 10 are resolved
    # (each line within a quarter of the separation) and none merged. The lines are
    # written out from their closed form; white noise, SNR 100 per line.
    size, dt = 400, 0.5e-9
    record = size * dt
    half = 0.25 / record
    time = np.arange(size) * dt
    truth = np.array([200e6 - half, 200e6 + half])
    rate = math.pi * 3e6  # FWHM 3 MHz
    clean = sum(np.exp(-rate * time) * np.cos(2 * math.pi * f * time + phase)
                for f, phase in zip(truth, (0.4, -1.9)))
    resolved = merged = 0
    for seed in range(10):
        rng = np.random.default_rng(seed)
        fit = extract_lines(time, clean + rng.normal(0, 0.01, size), envelope="auto",
                            background="constant")
        near = sorted(line.f_Hz for line in fit.lines if abs(line.f_Hz - 200e6) < 2 / record)
        resolved += len(near) == 2 and all(abs(f - t) < 0.5 * half
                                           for f, t in zip(near, truth))
        merged += len(near) == 1 and any(line.envelope == "gaussian" for line in fit.lines)
    assert resolved >= 8
    assert merged <= 1


def test_spot_average_of_a_non_dispersive_wave_gives_its_walkoff_time():
    """The lab simulator's spot average (its own wavenumber quadrature) of cos(c k t) is
    cos(c q t) exp(-(c t / w)^2) (a Gaussian centred on the pump, no exponential part):
    fitted from 10 ns after the pump, the extraction's Gaussian time is w / c and its FWHM
    the Gaussian's 2 sqrt(ln 2) c / (pi w). Referred to t0 instead of the pump, the envelope's
    slope at t0, 2 t0 / tau_g^2, became an exponential part and the FWHM came out 16.8
    against 14.2 MHz."""
    from monofit.studies.lab_traces import spot_quadrature, walkoff_width

    speed, wavelength = 3000.0, 4e-6
    width = walkoff_width(150e-6, 50e-6)
    tau_g = width / speed                                    # 37.3 ns
    dt = 0.1e-9
    time = dt * np.arange(-50, 1000)
    wavenumbers, weights = spot_quadrature(2 * math.pi / wavelength, width, speed, time[-1])
    after = np.maximum(time, 0.0)
    wave = np.cos(speed * np.outer(after, wavenumbers)) @ weights
    closed = np.cos(speed * 2 * math.pi / wavelength * after) * np.exp(-(after / tau_g) ** 2)
    np.testing.assert_allclose(wave, closed, rtol=0, atol=1e-10)
    signal = np.where(time >= 0, wave, 0.0) + 0.01 * np.random.default_rng(5).standard_normal(
        time.size)
    fit = extract_lines(time, signal, start_s=10e-9, envelope="auto", background="constant")
    assert len(fit.lines) == 1
    line = fit.lines[0]
    assert fit.pump_time_s == 0.0
    assert line.envelope == "gaussian"
    assert line.f_Hz == pytest.approx(speed / wavelength, rel=1e-4)
    assert line.gaussian_time_s == pytest.approx(tau_g, rel=0.02)
    f_gauss = 2 * math.sqrt(math.log(2)) * speed / (math.pi * width)
    assert abs(line.fwhm_Hz - f_gauss) < 3 * line.fwhm_sigma_Hz
    assert abs(line.fwhm_Hz - f_gauss) < 0.02 * f_gauss
