"""Extraction: from transient-grating traces to dispersion peaks.

Pure numpy/scipy (pandas for the peaks table; threadpoolctl keeps BLAS on one thread).

May import: :mod:`monofit.errors`, :mod:`monofit.formats` (its benchmark,
:mod:`monofit._bench.extraction_bench`, reads trace files and draws figures; the line search
reads the peaks file's width limit from :mod:`monofit.formats.peaks`, so that it never returns
a line the file refuses). Units: times in s,
frequencies in Hz.
Convention: a line is ``a exp(-gamma (t - t0)) cos(2 pi f (t - t0) + phi)`` with t0 the
first sample; its power spectrum is a Lorentzian of full width at half maximum
``fwhm_Hz = gamma / pi``. With ``envelope="auto"`` a line may carry a Gaussian factor
``exp(-((t - t_p) / tau_g)^2)`` too, centred on the pump t_p (a Voigt line; ``fwhm_Hz`` is
the Voigt width), and
``background="thermal"`` is the erfc and exp / sqrt(t) decay of an impulsive thermal grating.

Public: :func:`extract_lines` (one trace -> :class:`LineFit` of :class:`LineEstimate`),
:func:`detection_spectrum` (the spectrum it detects lines in, :class:`DetectionSpectrum`),
:func:`extract_peaks` (several traces -> a peaks table), :func:`settling_start` (where a
trace is fitted from by default: after the pump and the settling), :func:`cramer_rao_bound` and
:func:`damped_sinusoids` (the bound and the signal of the same model),
:func:`fit_cramer_rao` (the bound of a fit's own model in coloured noise), and
:func:`fft_lorentzian` (the baseline of the open transient-grating codes).
"""
from ._lines import (
    CRITERIA,
    UNCERTAINTIES,
    DetectionSpectrum,
    ExtractionWarning,
    LineEstimate,
    LineFit,
    detection_spectrum,
    extract_lines,
)
from ._peaks import PEAK_TABLE_COLUMNS, ExtractedPeaks, extract_peaks
from ._start import settling_start
from .crb import CramerRao, cramer_rao_bound, damped_sinusoids, fit_cramer_rao

__all__ = [
    "CRITERIA",
    "UNCERTAINTIES",
    "PEAK_TABLE_COLUMNS",
    "CramerRao",
    "DetectionSpectrum",
    "ExtractedPeaks",
    "ExtractionWarning",
    "LineEstimate",
    "LineFit",
    "cramer_rao_bound",
    "fit_cramer_rao",
    "damped_sinusoids",
    "detection_spectrum",
    "extract_lines",
    "extract_peaks",
    "settling_start",
]
