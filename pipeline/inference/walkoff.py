"""The width a finite-spot measurement records for a dispersive line: the sample's Lorentzian
and the walk-off Gaussian of its group velocity, combined as a Voigt.

Units are SI: speeds in m/s, lengths in m, frequencies and widths in Hz.

The derivation
--------------
Pump and probe are Gaussian spots of 1/e^2 intensity radii W_p and W_r. The pump writes the
grating's wavenumber q with the spectrum exp(-(k - q)^2 W_p^2 / 8), the heterodyne probe reads
each wavenumber with the weight exp(-(k - q)^2 W_r^2 / 8) (:mod:`monofit.studies.lab_traces`),
so the record is the plane-wave signal averaged over a Gaussian g(dk) of variance
sigma_k^2 = 2 / w^2, w^2 = (W_p^2 + W_r^2) / 2. A line of branch b, A exp(i omega_b(k) t) with
omega_b = 2 pi (Re f_b + i Im f_b), has to first order in dk omega_b(q + dk) = omega_b(q) +
v_g dk, v_g = d Re omega_b / d k its group velocity, and

    int g(dk) exp(i v_g dk t) d(dk) = exp(-sigma_k^2 v_g^2 t^2 / 2) = exp(-(v_g t / w)^2):

the record of the line is exp(i 2 pi Re f_b t) exp(-2 pi Im f_b t) exp(-(v_g t / w)^2). A
one-sided signal's line is the real part of its Fourier transform, the transform of the even
envelope: the convolution of the Lorentzian of FWHM f_L = 2 Im f_b (the sample's, loss and
radiation) with the Gaussian of exp(-(v_g t / w)^2), exp(-(pi f w / v_g)^2) in frequency,

    f_G = 2 sqrt(ln 2) abs(v_g) / (pi w)        (FWHM, Hz),

a Voigt profile, whose FWHM (Olivero and Longbothum, JQSRT 17, 233, 1977; 0.02 % accurate)
is

    f_V = 0.5346 f_L + sqrt(0.2166 f_L^2 + f_G^2).

Limits: f_G = 0 (infinite spots, or a flat branch) gives f_L; f_L = 0 gives f_G (exactly:
0.5346 + sqrt(0.2166) = 1.0000); for a non-dispersive wave cos(c q t) the average is exactly
cos(c q t) exp(-(c t / w)^2), f_G = 2 sqrt(ln 2) c / (pi w).

Neglected, each small behind the spots these scenes use: the second order of the dispersion,
which multiplies the envelope by (1 - i omega'' sigma_k^2 t)^(-1/2) (a relative correction
2 omega'' / (w v_g) at the envelope's 1/e time); the variation of the line's amplitude over
dk (a phase of order t sigma_k^2 d ln A / dk); the transverse direction (relative 1 / (q w)^2,
:mod:`monofit.studies.lab_traces`). The extraction's Gaussian envelope is centred on the
pump, so that a record fitted from a start t_0 > 0 states this width. It fits damped
sinusoids, not Voigt
profiles, so its FWHM of a Gaussian-like line is this width only roughly (docs: fit.md,
"Widths of a finite-spot record", gives the agreement measured on lab traces).

Which scenes have spots
-----------------------
A scene's record has finite spots where its ``[measurement]`` gives ``realism = "lab"`` or
``pump_radius_m`` / ``probe_radius_m`` (a radius not given takes the lab default,
:data:`LAB_SPOT_RADII_M`, the simulator's: :data:`monofit.studies.lab_traces.LAB_DEFAULTS`).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["LAB_SPOT_RADII_M", "OLIVERO_LONGBOTHUM", "record_walkoff_width_m",
           "voigt_fwhm", "walkoff_fwhm"]

#: The lab defaults of the pump's and the probe's 1/e^2 intensity radii (m), those of the lab
#: simulator (a test keeps them equal).
LAB_SPOT_RADII_M = (150e-6, 50e-6)
#: Olivero and Longbothum's coefficients (a, b) of f_V = a f_L + sqrt(b f_L^2 + f_G^2).
OLIVERO_LONGBOTHUM = (0.5346, 0.2166)


def record_walkoff_width_m(measurement) -> float | None:
    """w = sqrt((W_p^2 + W_r^2) / 2) (m) of a scene's ``[measurement]`` (module docstring),
    or None where its record has no finite spots (no measurement, an ideal trace)."""
    if measurement is None:
        return None
    pump = getattr(measurement, "pump_radius_m", None)
    probe = getattr(measurement, "probe_radius_m", None)
    if getattr(measurement, "realism", None) != "lab" and pump is None and probe is None:
        return None
    pump = LAB_SPOT_RADII_M[0] if pump is None else float(pump)
    probe = LAB_SPOT_RADII_M[1] if probe is None else float(probe)
    return math.sqrt(0.5 * (pump * pump + probe * probe))


def walkoff_fwhm(group_velocity_m_s, width_m: float) -> np.ndarray:
    """f_G = 2 sqrt(ln 2) abs(v_g) / (pi w) (Hz): the FWHM of the line whose envelope is
    exp(-(v_g t / w)^2).

    Parameters
    ----------
    group_velocity_m_s : array_like
        v_g (m/s).
    width_m : float
        w (m), :func:`record_walkoff_width_m`.
    """
    return (2.0 * math.sqrt(math.log(2.0)) / (math.pi * width_m)
            * np.abs(np.asarray(group_velocity_m_s, float)))


def voigt_fwhm(lorentz_fwhm_Hz, gauss_fwhm_Hz) -> np.ndarray:
    """f_V = 0.5346 f_L + sqrt(0.2166 f_L^2 + f_G^2) (Hz): the FWHM of a Lorentzian of FWHM
    f_L convolved with a Gaussian of FWHM f_G (Olivero and Longbothum), element-wise; NaN
    where either is NaN (a branch that is not there)."""
    a, b = OLIVERO_LONGBOTHUM
    f_L = np.asarray(lorentz_fwhm_Hz, float)
    f_G = np.asarray(gauss_fwhm_Hz, float)
    return a * f_L + np.sqrt(b * f_L * f_L + f_G * f_G)
