"""Broadened lines as complex frequencies (models/broadening.py): Re f the peak of |Z|^2 of
the averaged response, Im f its half width, against the mean sphere's pole (no spread) and
the closed-form Faddeeva line shape (spread with loss and radiation)."""
import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import brentq
from scipy.special import wofz

from monofit.models import DispersionError, solve
from monofit.models.broadening import broadened_line


def faddeeva_half_width(sigma_f, lorentz_hwhm):
    """Half width at half maximum (Hz) of |<1 / (f0' - f - i L)>|^2 over f0' ~ N(f0, sigma_f^2):
    |w((f - f0 + i L) / (sqrt(2) sigma_f))|^2."""
    y = lorentz_hwhm / (math.sqrt(2) * sigma_f)
    half = abs(wofz(1j * y)) ** 2 / 2
    x = brentq(lambda x: abs(wofz(x + 1j * y)) ** 2 - half, 0.0, 10.0 + 10.0 * y, xtol=1e-14)
    return x * math.sqrt(2) * sigma_f


@pytest.fixture
def sparse(isolated):
    # Sparse spheres (100 cells per sphere): a weakly coupled sphere line, flat drive.
    return dataclasses.replace(isolated, area_per_sphere=100 * isolated.area_per_sphere)


def case(sparse, where):
    f0 = math.sqrt(sparse.K_N / sparse.mass) / (2 * math.pi)
    # Below c_T k the line is bound (width from loss only); above it it radiates.
    factor = {"bound": 3.0, "leaky": 0.3}[where]
    return f0, factor * 2 * math.pi * f0 / sparse.substrate.c_T


def mean_sphere_pole(mono, k, f0):
    row = solve(mono, [k], "vertical", leaky=True).f_Hz[0]
    return row[np.argmin(np.abs(row.real - f0))]


@pytest.mark.parametrize("where,eta", [("bound", 0.01), ("leaky", 0.0), ("leaky", 0.01)])
def test_without_spread_the_line_is_the_pole(sparse, where, eta):
    mono = dataclasses.replace(sparse, loss_factor=eta)
    f0, k = case(mono, where)
    pole = mean_sphere_pole(mono, k, f0)
    line = broadened_line(mono, k, pole.real, "vertical")
    # Fractions of the width: the line is a Lorentzian up to the background.
    assert abs(line.real - pole.real) < 0.02 * pole.imag
    assert abs(line.imag - pole.imag) < 0.01 * pole.imag


@pytest.mark.parametrize("where,s,eta,rtol", [
    ("bound", 0.02, 0.0, 0.01), ("bound", 0.05, 0.02, 0.01), ("bound", 0.1, 0.0, 0.01),
    # Above c_T k the drive |w0|^2 itself varies by ~10 % across the line and skews it.
    ("leaky", 0.05, 0.02, 0.04),
])
def test_spread_loss_and_radiation_in_the_width(sparse, where, s, eta, rtol):
    mono = dataclasses.replace(sparse, loss_factor=eta)
    f0, k = case(mono, where)
    pole = mean_sphere_pole(mono, k, f0)           # loss and radiation: Lorentzian L
    line = broadened_line(dataclasses.replace(mono, stiffness_spread=s), k, pole.real,
                          "vertical")
    expected = faddeeva_half_width(s * pole.real / 2, pole.imag)   # sd of f0 ~ sqrt(K): s f0 / 2
    assert_allclose(line.imag, expected, rtol=rtol)
    # The spread, not the pole, sets the width here.
    assert line.imag > 1.5 * pole.imag


def test_a_loss_free_bound_line_has_no_width_to_measure(sparse):
    f0, k = case(sparse, "bound")
    pole = mean_sphere_pole(sparse, k, f0)
    assert pole.imag == 0
    with pytest.raises(DispersionError, match="real pole"):
        broadened_line(sparse, k, pole.real, "vertical", max_tries=3)


def test_a_line_that_the_column_does_not_show_is_not_replaced_by_another(isolated):
    # The horizontal-rotational line of isolated spheres barely moves Z; |Z|^2 peaks at the
    # vertical line instead, which must not be returned for it. Q shows it.
    spread = dataclasses.replace(isolated, stiffness_spread=0.1)
    k = 2 * math.pi / 6e-6
    row = solve(isolated, [k], "elastic-full", leaky=True).f_Hz[0]
    f_rh = row[np.argmin(np.abs(row.real - 232e6))].real
    with pytest.raises(DispersionError, match="another line's"):
        broadened_line(spread, k, f_rh, column="Z")
    line = broadened_line(spread, k, f_rh, column="Q")
    assert abs(line.real - f_rh) < 2 * line.imag
    # The Gaussian half width of a spread 0.1 (sd of f0: 5 %): within a factor 1.5.
    assert 0.7 < line.imag / (1.423 * 0.05 * f_rh) < 1.5
