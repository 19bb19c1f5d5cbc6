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

The shape misfit
----------------
A record's line is fitted as a damped sinusoid a exp(-gamma t) cos(2 pi f t + phi) from the
settling time t_0 to the record's end T. For a line that is not a pole (a spread line) the
fit returns the pseudo-true values: the (f, gamma) of the exponential nearest the signal in
the least-squares sense over [t_0, T], the maximum over z = -gamma + 2 pi i f of ``|<exp(z
t), s>|^2 / ||exp(z t)||^2``. For an ensemble of damped sinusoids (a lognormal spread of
poles F_j = F exp(b xi_j), xi ~ N(0, 1)) that is a two-variable maximisation with closed-
form integrals; in the limit b -> 0 it returns the pole (the Lorentzian: f = Re F, FWHM = 2
Im F), and for small b the centre moves by Re F (b^2 / 2 - the chirp of the envelope, -(2
pi)^2 Re F Im F b^2 <t>, the spheres with higher f decaying faster), which depends on the
window: at s = 0.07 an exponential fitted from 2 ns reads the FWHM 11.0 MHz, from 21 ns
14.4 MHz (the envelope's log slope grows with t). The sample's record line is, however, no
ensemble of independent poles: the probe sees (1 - phi) w_0 + phi Z of the collective
response (the substrate's displacement interferes with the sphere tops'), whose line shape
depends on the detuning from the Rayleigh-like branch. Against the extraction of noiseless
lab traces of silica-spread-five-periods (29 sphere lines below) the ensemble-of-poles
record line with b = s / 2 (the free sphere, f ~ K^(1/2)), from the mean pole and over the
extraction's window, does better than the ``|<H>|^2`` peak and Voigt width at 2 to 8 um
(RMS 0.13 against 0.19 sigma_s in the centre, 0.15 against 0.27 in the FWHM) but two to
four times worse near the crossing at 14 and 20 um (0.39 and 1.1 against 0.12 and 0.31),
and it needs the record's window, which a measured peaks file does not state. So the
likelihood keeps the broadened line and states the misfit: per line an sd c_f sigma_s of
its centre and c_w sigma_s of its FWHM (:func:`spread_shape_misfit`), added in quadrature
to the peak's sigmas where the peaks come from records (trace-made or measured). The
offsets are +0.07 to +0.32 sigma_s on the sphere lines at 2 to 8 um (the line below the
Rayleigh-like branch) and -0.19 to +0.15 near the crossing (14, 20 um), so c_f is not a
random error of each line alone; it is the measured RMS.

The centre at the chain's SNR
-----------------------------
What the whole-chain fits see is the extraction of noisy traces, not of noiseless ones.
Measured with tests/helpers/spread_centre_offsets.py (silica-spread-five-periods, SNR 40, 15
to 20 noise draws at each of (w, s) = (0.04, 0.10), (0.063, 0.07), (0.1, 0.045)), the sphere
line lies above the ``|<H>|^2`` line by, in MHz (standard errors 0.02 to 0.15), +0.19 /
+0.23 / +0.39 at 2 um, +0.86 / +0.91 / +0.80 at 4 um, +0.77 / +0.80 / +0.72 at 8 um, -0.59 /
-0.08 / +0.16 at 14 um and -0.52 / -0.45 / -0.47 at 20 um: +0.5 to +4.3 of the lines' stated
sigmas at 2 to 8 um, the same sign at every w and s. A dataset of the likelihood's lines
moved by these mean offsets (centre and FWHM, the mean stated sigmas) fits w +1.15 % and s
-1.9 % from the truth, the bias of the committed chain study (w +1.15 % over its 100 fits):
the offsets are that bias. (The scatter of the centre over the draws is 0.3 to 0.6 of the
stated sigma at 2 to 8 um.)

They are not the noiseless extraction's offsets (it splits the line in two at 4 to 20 um),
but the pseudo-true line of the noiseless record under the noisy extraction's model: the
line count of the draws and their whitening by the fitted AR(1) noise model, residual r_n -
phi r_(n-1), phi 0.89 to 0.99. Refitted so, the noiseless record lies within 0.3 line sigma
of the draws' mean in 12 of the 15 (period, truth) cells, at most 0.9 (14 um at the centre
of the prior; -0.37 and +0.46 at 14 and 20 um, w 0.04). The metric matters: near phi = 0.9
that pseudo-true centre moves by 6 to 15 MHz per unit of phi at 2 to 4 um. So the offsets
move with the SNR, through the noise model and the line count: at 2 um +0.19, +0.23 and
+0.33 MHz (standard errors 0.08, 0.02, 0.02) at SNR 20, 40 and 100, whose AR(1) coefficients
0.880, 0.898 and 0.905 give the noiseless record's pseudo-true line +0.22, +0.29 and +0.34
MHz; at 20 um +0.10 MHz with one line (SNR 20) and -0.45 with two (SNR 40 and 100); at 4 and
8 um the line splits in some draws at SNR 100. But not as a weight across the line: the
whitening weights the residual's spectrum by ``|1 - phi exp(-i omega dt)|^2``, about f^1.6
to f^2 over a 130 MHz line at dt = 0.25 ns, which would move the centre by 1.6 to 2 sigma^2
/ f (+0.25 MHz at 2 um, s = 0.07), growing with s^2; the measured offsets at 2 um fall from
0.39 to 0.19 MHz from (w, s) = (0.1, 0.045) to (0.04, 0.1), where 1.6 sigma^2 / f rises from
0.11 to 0.48 MHz. The pseudo-true line of a lognormal ensemble of independent poles over the
window lies 0.46, 0.17 and 0.84 MHz above the draws at 2, 4 and 8 um (the centre of the
prior), and whitened with the draws' phi 0.13 to 0.16 MHz higher still: it over-corrects.
The pseudo-true line of the ensemble-averaged probe spectrum ((1 - phi_A) w_0 + phi_A Z,
phi_A the covered area fraction, times the step's 1 / (i omega), the 1 GHz detector and the
pump; whitened; over the window, without a background) misses the draws by -1.05, +0.19,
+0.15, -1.20 and -3.88 line sigmas at 2 to 20 um (the centre of the prior; the spectrum
taken from 40 MHz up: from 10 MHz up the 2 um centre moves +0.35 MHz): the centre depends on
what else the record holds (the settling and the thermal background under the fitted
background, a second line at 20 um), which only the record gives. So the likelihood keeps
the ``|<H>|^2`` line and the shape misfit; a centre good to 0.3 line sigma needs the
record's own pseudo-true line (a noiseless record of the scene's measurement per parameter
set and period, or a table of it over the prior), which a measured peaks file, stating
neither the record's length nor its instrument, cannot give.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.special import wofz

#: c_f: the sd of the misfit between the centre a damped-sinusoid fit reports for a spread
#: line and the model's broadened line (the peak of ``|<H>|^2``), over the spheres'
#: frequency sd sigma_s = s f / 2 (module docstring, "The shape misfit"): the RMS of
#: (f_extracted - f_model) / sigma_s over noiseless lab traces of
#: silica-spread-five-periods (29 lines: w 0.04 to 0.1 J/m^2, s 0.03 to 0.15, 2 to 20 um;
#: mean +0.10, largest 0.32).
SHAPE_CENTRE_MISFIT = 0.17
#: c_w: the same for the FWHM against the Voigt width of :func:`spread_gaussian_fwhm`
#: (RMS 0.28; mean +0.04, largest 0.66).
SHAPE_WIDTH_MISFIT = 0.28
#: The misfit tapers linearly to zero on lines whose spread Gaussian sd is below this
#: fraction of sigma_s (Rayleigh-like lines the spread hardly broadens).
SHAPE_TAPER = 0.1

__all__ = ["GAUSS_FWHM_PER_SD", "SHAPE_CENTRE_MISFIT", "SHAPE_TAPER", "SHAPE_WIDTH_MISFIT",
           "faddeeva_power_half_width", "spread_gaussian_fwhm", "spread_shape_misfit"]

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


def spread_shape_misfit(spread, pole_f_Hz, gaussian_fwhm_Hz):
    """The sds (Hz) of the shape misfit of spread lines (module docstring, "The shape
    misfit"), element-wise.

    Parameters
    ----------
    spread : array_like
        s, the sd of ln K (``stiffness_spread``).
    pole_f_Hz : array_like
        Re f of the mean sphere's pole (Hz).
    gaussian_fwhm_Hz : array_like
        The spread's Gaussian FWHM of the line (:func:`spread_gaussian_fwhm`; 0 for a line
        without a Gaussian part), broadcast together.

    Returns
    -------
    centre_sd, fwhm_sd : ndarray
        c_f w sigma_s and c_w w sigma_s, sigma_s = s Re f / 2 the spheres' frequency sd and
        w = min(1, sigma_G / (SHAPE_TAPER sigma_s)) the taper (sigma_G the Gaussian sd);
        0 where there is no Gaussian part or no spread; NaN where the pole is NaN.
    """
    nominal = 0.5 * np.abs(np.asarray(spread, float)) * np.asarray(pole_f_Hz, float)
    sigma_g = np.asarray(gaussian_fwhm_Hz, float) / GAUSS_FWHM_PER_SD
    with np.errstate(invalid="ignore", divide="ignore"):
        weight = np.where(nominal > 0, np.clip(sigma_g / (SHAPE_TAPER * nominal), 0.0, 1.0),
                          0.0)
    scale = np.where(np.isnan(nominal), np.nan, weight * np.nan_to_num(nominal))
    return SHAPE_CENTRE_MISFIT * scale, SHAPE_WIDTH_MISFIT * scale
