"""The width a record shows for a line broadened by a spread, from the broadened line's
``|H|^2`` half width.

Units: frequencies and widths in Hz.

The derivation
--------------
A line of Lorentzian half width L (loss and radiation: the mean sphere's pole, Im f) whose
frequency is spread by a Gaussian of sd sigma (a stiffness spread s gives sigma = s f / 2 on
an isolated sphere's line, f ~ K^(1/2)) has the ensemble-averaged amplitude

    <1 / (f_0' - f - i L)>  ~  w(z),   z = (f - f_0 + i L) / (sqrt(2) sigma),

w the Faddeeva function. Its transform to time, the record's line, is
exp(i 2 pi f_0 t) exp(-2 pi L t - 2 pi^2 sigma^2 t^2): a real envelope, so the record's line
(the transform of that envelope, as for the walk-off, :mod:`monofit.inference.walkoff`) is
Re w, the Voigt profile of FWHM V(2 L, 2 sqrt(2 ln 2) sigma). The broadened line of
:func:`monofit.models.broadening.broadened_lines` is the peak of ``|<H>|^2``, whose half
width h = sqrt(2) sigma x_h(y), y = L / (sqrt(2) sigma), with ``|w(x_h + i y)|^2 =
|w(i y)|^2 / 2``, keeps the dispersive part Im w as well: loss-free, h = 1.423 sigma against
the Voigt (Gaussian) half width 1.177 sigma, 21 % wider; at the realistic scenes' s = 0.07,
loss factor 0.03 (y = 0.30), 15 % wider. A likelihood that compared the measured widths
with 2 h would read the spread that much too low.

So with h and L known, the ratio r = L / h = y / x_h(y) (0 for a pure Gaussian, 1 for a pure
Lorentzian, increasing) gives y, hence sigma = h / (sqrt(2) x_h(y)), and the record's width.
:func:`spread_gaussian_fwhm` does that by interpolation in a table of r(y) (y from 1e-4 to
1e4, 401 points; the Faddeeva half widths by bisection to 1e-13). It is exact for a Voigt
line; for a line near an avoided crossing, which is not one, it maps the ``|H|^2`` width by
the same rule. A line narrower than its mean pole (h <= L: a hybrid line near a crossing)
has no Gaussian part: it keeps its half width h.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.special import wofz

__all__ = ["GAUSS_FWHM_PER_SD", "faddeeva_power_half_width", "spread_gaussian_fwhm"]

#: FWHM of a Gaussian over its standard deviation, 2 sqrt(2 ln 2).
GAUSS_FWHM_PER_SD = 2.0 * math.sqrt(2.0 * math.log(2.0))


def faddeeva_power_half_width(y) -> np.ndarray:
    """x_h(y) >= 0 with ``|w(x_h + i y)|^2 = |w(i y)|^2 / 2`` (module docstring), element-wise,
    y >= 0; by bisection to 1e-13 relative. x_h(0) = 1.0062, x_h -> y for y >> 1."""
    y = np.atleast_1d(np.asarray(y, float))
    half = 0.5 * np.abs(wofz(1j * y)) ** 2
    low = np.zeros_like(y)
    high = 2.0 * (1.0 + y)     # |w|^2 falls below half there (Lorentzian bound: x = y)
    for _ in range(100):
        mid = 0.5 * (low + high)
        above = np.abs(wofz(mid + 1j * y)) ** 2 > half
        low = np.where(above, mid, low)
        high = np.where(above, high, mid)
        if np.all(high - low <= 1e-13 * high):
            break
    return 0.5 * (low + high)


_Y = np.concatenate([[0.0], np.logspace(-4.0, 4.0, 400)])
_X = faddeeva_power_half_width(_Y)
_R = _Y / _X                                   # r(y) = L / h, increasing from 0 to 1


def spread_gaussian_fwhm(power_half_width_Hz, lorentz_half_width_Hz) -> np.ndarray:
    """The FWHM (Hz) of the Gaussian part of a broadened line (module docstring).

    Parameters
    ----------
    power_half_width_Hz : array_like
        h: the half width of the line's ``|<H>|^2`` (Im f of the broadened line).
    lorentz_half_width_Hz : array_like
        L: the half width of the mean sphere's pole (Im f), same shape.

    Returns
    -------
    ndarray
        2 sqrt(2 ln 2) sigma; 0 where h <= L (no Gaussian part), NaN where h is NaN.
    """
    h = np.asarray(power_half_width_Hz, float)
    lorentz = np.clip(np.asarray(lorentz_half_width_Hz, float), 0.0, None)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.where(h > 0, lorentz / h, 1.0)
    y = np.interp(np.clip(r, 0.0, _R[-1]), _R, _Y)
    x_h = np.interp(y, _Y, _X)
    sigma = h / (math.sqrt(2.0) * x_h)
    return np.where(np.isnan(h), np.nan, np.where(r < 1.0, GAUSS_FWHM_PER_SD * sigma, 0.0))
