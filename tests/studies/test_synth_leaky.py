"""Synthetic leaky lines (measurement.leaky_lines): which lines, the width-dependent noise
law (the Cramer-Rao bound of a damped sinusoid) and the widths written."""
import math
from dataclasses import replace

import mpmath as mp
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from helpers.paths import ROOT
from monofit import InputError, load_scene
from monofit.models import solve
from monofit.studies.synth import (
    frequency_noise_factor,
    record_length_s,
    synthesis_model,
    synthesize,
)

LEAKY = ROOT / "data_synthetic" / "scenes" / "silica-leaky.toml"


def crb_ratio(x):
    """var(omega | gamma T = x) / var(omega | 0) for A exp((i omega - gamma) t), t in [0, T],
    amplitude and phase unknown: the inverse of the (phase, omega) block of the Fisher
    information [[m0, m1], [m1, m2]], by mpmath quadrature."""
    m = [mp.quad(lambda t: t**n * mp.exp(-2 * x * t), [0, 1]) for n in range(3)]
    var = m[0] / (m[0] * m[2] - m[1] ** 2)
    return float(var / 12)  # var at x = 0: 1 / (1 - 1/4 ... ) = 12


def test_noise_factor_against_quadrature_and_limits():
    x = np.array([0.0, 1e-4, 0.05, 0.3, 1.0, 3.0, 10.0, 19.9, 20.1, 60.0])
    expected = np.sqrt([crb_ratio(v) if v > 0 else 1.0 for v in x])
    assert_allclose(frequency_noise_factor(x), expected, rtol=1e-9)
    big = np.array([30.0, 300.0])
    assert_allclose(frequency_noise_factor(big), np.sqrt(2 / 3) * big**1.5, rtol=1e-9)
    assert np.all(np.diff(frequency_noise_factor(np.linspace(0, 40, 401))) > 0)
    with pytest.raises(ValueError, match="decay_times_record"):
        frequency_noise_factor(-1.0)


def test_gamma_and_omega_bounds_are_equal():
    """The (log amplitude, gamma) block of the Fisher information, [[m0, -m1], [-m1, m2]],
    has the same inverse diagonal as the (phase, omega) block: sigma(FWHM) = 2 sigma(f)."""
    for x in (0.1, 2.0, 8.0):
        m = [mp.quad(lambda t: t**n * mp.exp(-2 * x * t), [0, 1]) for n in range(3)]
        fisher = mp.matrix([[m[0], 0, 0, -m[1]], [0, m[0], m[1], 0],
                            [0, m[1], m[2], 0], [-m[1], 0, 0, m[2]]])  # lnA, phi, omega, gamma
        inverse = fisher ** -1
        assert math.isclose(inverse[2, 2], inverse[3, 3], rel_tol=1e-12)
        assert abs(inverse[2, 3]) < 1e-12


@pytest.fixture(scope="module")
def leaky_scene():
    """silica-leaky on the direct path with a record of 100 ns (its dataset is made through
    traces with the default record): gamma T ~ 3.4 for its leaky lines, sigma_f ~ 5 sigma."""
    scene = load_scene(LEAKY)
    return replace(scene, measurement=replace(scene.measurement, trace_record_s=100e-9))


def test_leaky_lines_law_and_columns(leaky_scene):
    scene = leaky_scene
    peaks = synthesize(scene)
    m = scene.measurement
    f = solve(scene.monolayer, m.k_rad_per_m, synthesis_model(scene), leaky=True).f_Hz
    rows = np.searchsorted(np.sort(m.k_rad_per_m), peaks.k_rad_per_m)
    k_sorted = np.sort(m.k_rad_per_m)
    order = np.argsort(m.k_rad_per_m)
    f = f[order]
    above = peaks.f_Hz > scene.monolayer.substrate.c_T * peaks.k_rad_per_m / (2 * math.pi)
    assert above.sum() >= 8 and (~above).sum() >= 8
    # Each peak's line: the leaky branch nearest in frequency at its k.
    line = np.array([f[r][np.nanargmin(np.abs(f[r].real - fi))] for r, fi in
                     zip(rows, peaks.f_Hz)])
    assert np.all(line.real >= 3 * 2 * line.imag)            # Q >= 3
    assert np.all(line.imag[above] > 0) and np.all(line.imag[~above] == 0)
    record = np.array([record_length_s(scene, k) for k in k_sorted[rows]])
    assert_allclose(record, m.trace_record_s, rtol=0)
    sigma = m.sigma_Hz * frequency_noise_factor(2 * math.pi * line.imag * record)
    assert_allclose(peaks.sigma_Hz, sigma, rtol=0, atol=0.5 * 10 ** math.floor(
        math.log10(m.sigma_Hz / 1000)))
    assert np.all(peaks.sigma_Hz[above] > 1.05 * m.sigma_Hz)
    assert_allclose(peaks.fwhm_sigma_Hz, 2 * peaks.sigma_Hz, rtol=1e-6)
    z_f = (peaks.f_Hz - line.real) / peaks.sigma_Hz
    z_w = (peaks.fwhm_Hz - 2 * line.imag) / peaks.fwhm_sigma_Hz
    assert np.all(np.abs(z_f) < 5) and np.all(np.abs(z_w) < 5)


def test_width_noise_statistics(leaky_scene):
    """Over 40 seeds the standardised frequency and width residuals of the leaky peaks are
    N(0, 1): mean within 4 / sqrt(n), standard deviation within 10 %."""
    scene = leaky_scene
    m = scene.measurement
    k = np.array([2 * math.pi / 60e-6])
    scene = replace(scene, measurement=replace(m, k_rad_per_m=k, wavelengths_m=None))
    f = solve(scene.monolayer, k, synthesis_model(scene), leaky=True).f_Hz[0]
    z_f, z_w = [], []
    for seed in range(40):
        peaks = synthesize(scene, seed=seed)
        for fi, wi, si, ti in zip(peaks.f_Hz, peaks.fwhm_Hz, peaks.sigma_Hz,
                                  peaks.fwhm_sigma_Hz):
            b = np.nanargmin(np.abs(f.real - fi))
            z_f.append((fi - f[b].real) / si)
            z_w.append((wi - 2 * f[b].imag) / ti)
    for z in (np.array(z_f), np.array(z_w)):
        assert abs(z.mean()) < 4 / math.sqrt(z.size)
        assert abs(z.std() - 1) < 0.1 * math.sqrt(160 / z.size) + 0.1


def test_leaky_lines_off_is_the_old_generator(leaky_scene):
    """Without the key no leaky solve, no width columns, one sigma."""
    scene = replace(leaky_scene, measurement=replace(leaky_scene.measurement,
                                                     leaky_lines=False))
    peaks = synthesize(scene)
    assert peaks.fwhm_Hz is None and peaks.fwhm_sigma_Hz is None
    assert_array_equal(peaks.sigma_Hz, scene.measurement.sigma_Hz)
    assert np.all(peaks.f_Hz < scene.monolayer.substrate.c_T * peaks.k_rad_per_m
                  / (2 * math.pi))


def test_leaky_lines_need_leaky_branches(leaky_scene):
    scene = replace(leaky_scene, measurement=replace(leaky_scene.measurement,
                                                     model="rigid-effective"))
    with pytest.raises(InputError, match="leaky branches"):
        synthesize(scene)
