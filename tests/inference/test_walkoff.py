"""The width a finite-spot record gives a dispersive line (monofit.inference.walkoff) against
closed forms, a numerical Voigt profile, the lab simulator's spot average, and the
likelihood's modelled FWHM against an independent central difference of the branches."""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import brentq
from scipy.special import voigt_profile

from monofit.formats.benchmarks import benchmark_files
from monofit.formats.peaks import read_peaks
from monofit.formats.scene import Measurement, load_scene
from monofit.inference.likelihood import PeakLikelihood
from monofit.inference.params import build_problem
from monofit.inference.walkoff import (
    LAB_SPOT_RADII_M,
    record_walkoff_width_m,
    voigt_fwhm,
    walkoff_fwhm,
)
from monofit.models import solve_batch
from monofit.models.bulk_lines import BULK_LINES
from monofit.studies.lab_traces import LAB_DEFAULTS, spot_quadrature, walkoff_width


def _fwhm_of(x: np.ndarray, y: np.ndarray) -> float:
    """FWHM of a single-peaked sampled curve, its half-maximum crossings by linear
    interpolation."""
    half = 0.5 * y.max()
    above = np.nonzero(y >= half)[0]
    i, j = above[0], above[-1]
    left = np.interp(half, [y[i - 1], y[i]], [x[i - 1], x[i]])
    right = np.interp(half, [y[j + 1], y[j]], [x[j + 1], x[j]])
    return float(right - left)


@pytest.mark.parametrize("ratio", [0.0, 0.1, 0.5, 1.0, 2.0, 10.0, math.inf])
def test_voigt_width_is_that_of_the_numerical_voigt_profile(ratio):
    # f_L / f_G = ratio; scipy's voigt_profile(x, sigma, gamma): Gaussian FWHM
    # 2 sigma sqrt(2 ln 2), Lorentzian FWHM 2 gamma. Olivero-Longbothum: within 0.02 %.
    f_G = 0.0 if ratio == math.inf else 1.0
    f_L = 1.0 if ratio == math.inf else ratio
    sigma, gamma = f_G / (2 * math.sqrt(2 * math.log(2))), f_L / 2
    peak = voigt_profile(0.0, sigma, gamma)
    half = brentq(lambda x: voigt_profile(x, sigma, gamma) - 0.5 * peak, 1e-9, 50.0,
                  xtol=1e-14)
    assert float(voigt_fwhm(f_L, f_G)) == pytest.approx(2 * half, rel=3e-4)


def test_voigt_width_limits_are_the_lorentzian_and_the_gaussian():
    f = np.array([0.3, 1.0, 7.0])
    # 0.5346 + sqrt(0.2166) = 1 + 3.05e-6: the coefficients' own rounding
    assert_allclose(voigt_fwhm(f, 0.0), f, rtol=3.1e-6)
    assert_allclose(voigt_fwhm(0.0, f), f, rtol=1e-15)
    assert np.isnan(voigt_fwhm(np.nan, 1.0)) and np.isnan(voigt_fwhm(1.0, np.nan))


@pytest.mark.parametrize("rate_per_s", [0.0, 2e7])
def test_spot_average_of_a_non_dispersive_wave_has_the_walk_off_width(rate_per_s):
    # The simulator's spot average (its own quadrature) of exp(i c k t - gamma t), t >= 0:
    # the line, Re of its one-sided Fourier transform, is a Voigt of f_L = gamma / pi and
    # f_G = 2 sqrt(ln 2) c / (pi w), by the closed form.
    c, q, pump, probe = 3400.0, 2 * math.pi / 6e-6, 150e-6, 50e-6
    w = walkoff_width(pump, probe)
    record = 8 * w / c
    k, weights = spot_quadrature(q, w, c, record)
    dt = 0.1e-9        # the line is at f = 0 (the carrier c q taken out)
    t = dt * np.arange(int(record / dt))
    signal = np.exp(1j * c * np.outer(t, k - q)) @ weights * np.exp(-rate_per_s * t)
    f = np.linspace(-30e6, 30e6, 601)
    line = (np.exp(-2j * math.pi * np.outer(f, t)) @ signal).real * dt
    line -= 0.5 * dt * signal[0].real       # trapezoid: half the t = 0 sample
    expected = voigt_fwhm(rate_per_s / math.pi, walkoff_fwhm(c, w))
    assert _fwhm_of(f, line) == pytest.approx(float(expected), rel=1e-3)
    assert float(walkoff_fwhm(c, w)) == pytest.approx(
        2 * math.sqrt(math.log(2)) * c / (math.pi * w), rel=1e-15)


def test_the_spots_of_a_scene_are_the_lab_simulator_s():
    assert LAB_SPOT_RADII_M == (LAB_DEFAULTS["pump_radius_m"], LAB_DEFAULTS["probe_radius_m"])
    base = dict(k_rad_per_m=np.array([1e6]), sigma_Hz=1e6)
    assert record_walkoff_width_m(None) is None
    assert record_walkoff_width_m(Measurement(**base)) is None
    assert record_walkoff_width_m(Measurement(**base, realism="ideal")) is None
    assert record_walkoff_width_m(Measurement(**base, realism="lab")) == pytest.approx(
        walkoff_width(150e-6, 50e-6), rel=1e-15)
    assert record_walkoff_width_m(Measurement(**base, pump_radius_m=80e-6)) == pytest.approx(
        walkoff_width(80e-6, 50e-6), rel=1e-15)
    assert record_walkoff_width_m(Measurement(**base, realism="lab", probe_radius_m=20e-6)) \
        == pytest.approx(walkoff_width(150e-6, 20e-6), rel=1e-15)


def _aluminium_glass():
    scene_path, peaks_path = benchmark_files("polystyrene-on-aluminium-glass-240MHz")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)   # the contact wider than the film
        scene = load_scene(scene_path)
        problem = build_problem(scene, read_peaks(peaks_path), "elastic-longwave")
    return scene, read_peaks(peaks_path), problem


def test_modelled_width_is_the_voigt_of_the_loss_and_an_independent_group_velocity():
    scene, peaks, problem = _aluminium_glass()
    w = record_walkoff_width_m(scene.measurement)
    assert w == pytest.approx(walkoff_width(150e-6, 50e-6), rel=1e-15)
    u = problem.start_u[None, :]
    plain = PeakLikelihood(problem, peaks, visibility=scene.visibility).terms(u)
    spots = PeakLikelihood(problem, peaks, visibility=scene.visibility,
                           walkoff_width_m=w).terms(u)
    # the line frequencies are the sample's, untouched
    assert_allclose(spots.f_model_Hz, plain.f_model_Hz, rtol=0, atol=0)
    # v_g by a central difference of the leaky solve (another step, another pairing)
    k = np.unique(peaks.k_rad_per_m)
    springs = {name[:3]: np.array([value]) for name, value in
               zip(problem.names, np.exp(problem.start_u))}
    h = 1e-4
    lo, hi = (solve_batch(problem.monolayer, k * (1 + s), problem.model, springs,
                          leaky=True) for s in (-h, h))
    index = np.searchsorted(k, peaks.k_rad_per_m)
    n_model = plain.f_model_Hz.shape[-1] - len(BULK_LINES)   # the bulk lines keep the peak's
    assert plain.bulk_line_probability is not None
    for i in range(len(peaks)):
        for b in range(n_model):
            f_b = plain.f_model_Hz[0, i, b]
            if not np.isfinite(f_b):
                continue
            pair = [row[0, index[i]][np.nanargmin(np.abs(row[0, index[i]].real
                                                         - 2 * math.pi * f_b))].real
                    for row in (lo, hi)]
            velocity = (pair[1] - pair[0]) / (2 * h * k[index[i]])
            expected = voigt_fwhm(2 * plain.halfwidth_model_Hz[0, i, b],
                                  walkoff_fwhm(velocity, w))
            assert 2 * spots.halfwidth_model_Hz[0, i, b] == pytest.approx(
                float(expected), rel=2e-4), (i, b)
    # the Rayleigh-like lines away from the crossings: about 16 MHz (v_g near c_R)
    assert_allclose(2 * spots.halfwidth_model_Hz[0, -1, 2], 16.0e6, rtol=0.02)
    # which the measured widths are (peaks explained), where without the spots none is
    assert spots.log_likelihood[0] > plain.log_likelihood[0] + 100
    assert np.all(spots.outlier_probability[0] < 0.5)
    assert np.mean(plain.outlier_probability[0] > 0.5) > 0.8


def test_infinite_spots_give_the_sample_s_width():
    scene, peaks, problem = _aluminium_glass()
    u = problem.start_u[None, :]
    plain = PeakLikelihood(problem, peaks, visibility=scene.visibility).terms(u)
    wide = PeakLikelihood(problem, peaks, visibility=scene.visibility,
                          walkoff_width_m=1e3).terms(u)   # f_G ~ 1e-3 Hz
    assert_allclose(wide.halfwidth_model_Hz, plain.halfwidth_model_Hz, rtol=3.1e-6, atol=1e-3)
    with pytest.raises(ValueError, match="walkoff_width_m"):
        PeakLikelihood(problem, peaks, walkoff_width_m=-1.0)
