"""Signals with known lines for the extraction tests (shared by its test modules)."""
import numpy as np

from monofit.extraction import cramer_rao_bound, damped_sinusoids

DT = 0.5e-9  # s
N = 400
TIME = np.arange(N) * DT
RECORD = N * DT  # T = 200 ns: FFT resolution 1 / T = 5 MHz
BACKGROUND = {"offset": 0.2, "amplitude": 3.0, "rate_per_s": 1.0 / 300e-9}


def lines(f_Hz, fwhm_Hz, amplitude, phase_rad):
    return {"f_Hz": np.asarray(f_Hz, float), "fwhm_Hz": np.asarray(fwhm_Hz, float),
            "amplitude": np.asarray(amplitude, float), "phase_rad": np.asarray(phase_rad, float)}


def clean(truth, time=TIME, background="exponential", parameters=BACKGROUND):
    return damped_sinusoids(time, **truth, background=background,
                            background_parameters=parameters)


def bound(truth, sigma, time=TIME, background="exponential", parameters=BACKGROUND):
    return cramer_rao_bound(time, **truth, noise_sigma=sigma, background=background,
                            background_parameters=parameters)


THREE = lines([80e6, 150e6, 310e6], [3e6, 5e6, 8e6], [1.0, 0.6, 0.4], [0.3, -1.2, 2.5])
SINGLE = lines([120e6], [4e6], [1.0], [0.7])


def pair(separation_Hz, f_center_Hz=200e6, fwhm_Hz=3e6):
    half = 0.5 * separation_Hz
    return lines([f_center_Hz - half, f_center_Hz + half], [fwhm_Hz, fwhm_Hz], [1.0, 1.0],
                 [0.4, -1.9])
