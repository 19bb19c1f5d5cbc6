"""The baseline of the open transient-grating codes: FFT peak plus a Lorentzian fit.

What those codes do (and what the extraction benchmark compares against): differentiate
the trace (which suppresses the slowly decaying thermal-grating background), zero-pad it,
take the power spectrum, smooth it with a moving average, pick its peaks, fit a Lorentzian
to each (within 1.5 / T of it) with ``scipy.optimize.curve_fit`` and quote the square root of the
covariance's diagonal as the uncertainty. Padded and smoothed spectral bins are not independent, so
that covariance is not a valid uncertainty; and two lines closer than about 1 / T merge into
one peak.
"""
from __future__ import annotations

import logging
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import OptimizeWarning, curve_fit
from scipy.signal import find_peaks

__all__ = ["BaselinePeak", "fft_lorentzian", "lorentzian"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class BaselinePeak:
    """One peak of the baseline: frequency and full width at half maximum of the fitted
    Lorentzian (Hz), and the square roots of the covariance of ``curve_fit`` (Hz)."""

    f_Hz: float
    sigma_Hz: float
    fwhm_Hz: float
    fwhm_sigma_Hz: float


def lorentzian(f, height, center, fwhm, floor):
    """``height / (1 + ((f - center) / (fwhm / 2))**2) + floor`` (f, center, fwhm in Hz)."""
    return height / (1.0 + ((f - center) / (0.5 * fwhm)) ** 2) + floor


def fft_lorentzian(time_s, signal, *, pad_factor: int = 8, smooth_bins: int | None = None,
                   max_lines: int = 6, f_min_Hz: float | None = None,
                   f_max_Hz: float | None = None, threshold: float = 10.0):
    """Peaks of the smoothed, zero-padded power spectrum of the derivative, Lorentzian fits.

    Parameters
    ----------
    time_s, signal : array_like, shape (N,)
        The trace: times (s), evenly spaced, and signal.
    pad_factor : int
        Zero padding to `pad_factor` times N samples.
    smooth_bins : int, optional
        Width of the centred moving average (padded bins, made odd so that it does not
        shift the peaks); default `pad_factor` + 1, about one natural bin 1 / T.
    max_lines : int
        Most peaks fitted, strongest first.
    f_min_Hz, f_max_Hz : float, optional
        Band (Hz); defaults 2 / T and the Nyquist frequency less 2 / T.
    threshold : float
        A peak counts when it exceeds `threshold` times the median of the spectrum in the
        band and a tenth of the highest peak (leakage side lobes do not count), at least
        one natural bin 1 / T from a higher one.

    Returns
    -------
    tuple of BaselinePeak
        By ascending frequency; a fit that fails is left out (logged).
    """
    time = np.asarray(time_s, dtype=float)
    values = np.asarray(signal, dtype=float)
    n = len(time)
    dt = (time[-1] - time[0]) / (n - 1)
    record = n * dt
    f_lo = 2.0 / record if f_min_Hz is None else f_min_Hz
    f_hi = 0.5 / dt - 2.0 / record if f_max_Hz is None else f_max_Hz
    smooth = pad_factor + 1 if smooth_bins is None else max(1, int(smooth_bins))
    smooth += 1 - smooth % 2
    derivative = np.gradient(values, dt)
    size = pad_factor * n
    power = np.abs(np.fft.rfft(derivative - derivative.mean(), size)) ** 2
    power = np.convolve(power, np.ones(smooth) / smooth, mode="same")
    frequency = np.fft.rfftfreq(size, dt)
    inside = (frequency >= f_lo) & (frequency <= f_hi)
    floor = np.median(power[inside])
    banded = np.where(inside, power, 0.0)
    height = max(threshold * floor, 0.1 * banded.max())
    hits, _ = find_peaks(banded, height=height, distance=pad_factor)
    hits = hits[np.argsort(power[hits])[::-1][:max_lines]]
    peaks = []
    for hit in hits:
        center = frequency[hit]
        # Fit within 1.5 natural bins of the peak, and short of halfway to the next one.
        others = np.abs(frequency[hits] - center)
        others = others[others > 0]
        half_window = min(1.5 / record, 0.5 * others.min()) if others.size else 1.5 / record
        near = np.abs(frequency - center) <= half_window
        start = (power[hit] - floor, center, 1.0 / record, floor)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", OptimizeWarning)
                popt, pcov = curve_fit(lorentzian, frequency[near], power[near], p0=start,
                                       maxfev=2000)
        except RuntimeError as exc:
            logger.debug("baseline fit at %g Hz failed: %s", center, exc)
            continue
        errors = np.sqrt(np.abs(np.diag(pcov)))
        if not np.all(np.isfinite(errors)):
            continue
        peaks.append(BaselinePeak(float(popt[1]), float(errors[1]), float(abs(popt[2])),
                                  float(errors[2])))
    return tuple(sorted(peaks, key=lambda peak: peak.f_Hz))
