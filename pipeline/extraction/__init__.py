"""Extraction: from transient-grating traces to dispersion peaks.

Pure numpy/scipy (and pandas for the peaks table); imports nothing of the pipeline but
:mod:`..errors`, and no plotting outside :mod:`.bench`. Conventions: times in s,
frequencies in Hz; a line is ``a exp(-gamma (t - t0)) cos(2 pi f (t - t0) + phi)`` with t0
the first sample; its full width at half maximum is ``fwhm_Hz = gamma / pi``.
"""
from ._lines import CRITERIA, LineEstimate, LineFit, extract_lines

__all__ = ["CRITERIA", "LineEstimate", "LineFit", "extract_lines"]
