"""The record's width of a spread line (monofit.inference.spread_widths): the Gaussian part
recovered from the |<H>|^2 half width, against brute-force Faddeeva profiles, and the Voigt
width it gives against the absorptive profile of the ensemble-averaged response itself."""
import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.special import wofz

import monofit.models as mm
from monofit import load_scene
from monofit.formats.benchmarks import benchmark_files
from monofit.inference.spread_widths import faddeeva_power_half_width, spread_gaussian_fwhm
from monofit.inference.walkoff import voigt_fwhm
from monofit.models.broadening import broadened_line


def _fwhm(x, y):
    """Full width at half maximum of the sampled profile y(x) (grid resolution)."""
    above = np.flatnonzero(y >= 0.5 * y.max())
    return x[above[-1]] - x[above[0]]


def test_faddeeva_power_half_width_limits():
    x = np.linspace(0.0, 5.0, 500001)
    brute = 0.5 * _fwhm(np.concatenate([-x[::-1], x[1:]]),
                        np.abs(wofz(np.concatenate([-x[::-1], x[1:]]))) ** 2)
    assert_allclose(faddeeva_power_half_width(0.0), brute, rtol=2e-5)
    assert_allclose(faddeeva_power_half_width(0.0), 1.0062, rtol=1e-4)
    assert_allclose(faddeeva_power_half_width([1e3, 1e4]), [1e3, 1e4], rtol=1e-6)  # Lorentzian


@pytest.mark.parametrize("sigma, lorentz", [(4.56, 1.956), (1.0, 0.0), (1.0, 0.3), (2.0, 6.0)])
def test_gaussian_part_from_the_power_half_width(sigma, lorentz):
    """h from a sampled |w|^2 of known sigma and L; the Gaussian FWHM 2 sqrt(2 ln 2) sigma back."""
    f = np.linspace(-80.0, 80.0, 1600001)
    power = np.abs(wofz((f + 1j * lorentz) / (np.sqrt(2.0) * sigma))) ** 2
    h = 0.5 * _fwhm(f, power)
    assert_allclose(spread_gaussian_fwhm(h, lorentz), 2.3548200450309493 * sigma, rtol=1e-3)


def test_no_gaussian_part_where_the_line_is_no_wider_than_its_pole():
    assert_allclose(spread_gaussian_fwhm([1.0, 2.0, np.nan], [1.0, 3.0, 1.0])[:2], [0.0, 0.0])
    assert np.isnan(spread_gaussian_fwhm([np.nan], [1.0])[0])


@pytest.mark.parametrize("wavelength, rtol", [(2e-6, 0.01), (6e-6, 0.025)])
def test_record_width_is_the_absorptive_profile_of_the_averaged_response(wavelength, rtol):
    """silica-isolated-spread's sphere line (s_K = 0.07, loss 0.03): the absorptive part of
    the averaged <Z> (phase taken at its peak: the transform of the record's real envelope)
    has the Voigt width built from the broadened line's h and the mean pole's L, 13-15 %
    below the |<Z>|^2 width 2 h the likelihood compared with before."""
    truth = load_scene(benchmark_files("silica-isolated-spread")[0]).monolayer
    mean = dataclasses.replace(truth, stiffness_spread=0.0)
    k = 2 * np.pi / wavelength
    poles = mm.solve(mean, [k], "elastic-full", leaky=True).f_Hz[0]
    pole = poles[np.nanargmin(np.abs(poles.real - 130e6))]
    line = broadened_line(truth, k, pole.real, "elastic-full")
    f = np.linspace(pole.real - 40e6, pole.real + 40e6, 8001)
    z = mm.response(truth, [k], f, "elastic-full")[0, :, 3]
    absorptive = (z * np.exp(-1j * np.angle(z[np.argmax(np.abs(z))]))).real
    record = voigt_fwhm(2 * pole.imag, spread_gaussian_fwhm(line.imag, pole.imag))
    assert_allclose(record, _fwhm(f, absorptive), rtol=rtol)
    assert 2 * line.imag > 1.12 * _fwhm(f, absorptive)         # the |<Z>|^2 width is wider
