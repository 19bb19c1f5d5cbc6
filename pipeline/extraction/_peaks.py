"""Peaks from several traces: one row per extracted line, the peaks file's columns."""
from __future__ import annotations

import logging
import math
import warnings
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..errors import FitError, InputError
from ._lines import ExtractionWarning, LineFit, extract_lines
from ._uncertainty import DESCRIPTIONS

__all__ = ["PEAK_TABLE_COLUMNS", "ExtractedPeaks", "extract_peaks"]

logger = logging.getLogger(__name__)

#: Columns of :attr:`ExtractedPeaks.table` after the length column (``k_rad_per_m`` or
#: ``wavelength_m``).
PEAK_TABLE_COLUMNS = ("f_Hz", "sigma_Hz", "fwhm_Hz", "fwhm_sigma_Hz")


@dataclass(frozen=True, eq=False)
class ExtractedPeaks:
    """The lines of several traces as a peaks table.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per line: ``wavelength_m`` (m) when every trace gives its grating period,
        else ``k_rad_per_m`` (rad/m); then ``f_Hz``, ``sigma_Hz``, ``fwhm_Hz``,
        ``fwhm_sigma_Hz`` (Hz). Sorted by wavenumber, then frequency.
    fits : tuple of LineFit
        The fit of each trace, in the order given.
    notes : tuple of str
        One-line comments for the peaks file: the method, the criterion and, per trace,
        the lines kept and the candidate lines below the criterion left out.
    n_rejected : int
        Candidate lines left out, all traces together.
    """

    table: pd.DataFrame
    fits: tuple[LineFit, ...]
    notes: tuple[str, ...]
    n_rejected: int

    def peak_columns(self) -> dict[str, np.ndarray]:
        """The table as the keyword arguments of a peaks file's columns: ``k_rad_per_m``
        (from ``wavelength_m`` = 2 pi / k where the traces give the grating period, which
        is then kept too), ``f_Hz``, ``sigma_Hz``, ``fwhm_Hz``, ``fwhm_sigma_Hz``."""
        table = self.table
        columns = {name: table[name].to_numpy(dtype=float) for name in PEAK_TABLE_COLUMNS}
        if "wavelength_m" in table:
            wavelength = table["wavelength_m"].to_numpy(dtype=float)
            return {"k_rad_per_m": 2.0 * np.pi / wavelength, "wavelength_m": wavelength,
                    **columns}
        return {"k_rad_per_m": table["k_rad_per_m"].to_numpy(dtype=float), **columns}


def extract_peaks(traces, *, start_s=None, **options) -> ExtractedPeaks:
    """Extract the lines of every trace (:func:`extract_lines`) into one peaks table.

    Parameters
    ----------
    traces : sequence of Trace
        Objects with ``time_s``, ``signal``, ``k_rad_per_m``, ``wavelength_m`` (None or m)
        and ``source`` (for messages), such as :class:`monofit.formats.traces.Trace`.
    start_s : float or sequence of float, optional
        Time (s) from which each trace is fitted (:func:`extract_lines`), one for all or
        one per trace.
    **options
        Passed to :func:`extract_lines` (``max_lines``, ``background``, ``criterion``,
        ``f_min_Hz``, ``f_max_Hz``, ...).

    Returns
    -------
    ExtractedPeaks
        ``table`` has the columns of a peaks file; write it with the lead's peaks writer
        (``sigma_Hz`` is always positive; ``fwhm_Hz`` of a line narrower than its
        uncertainty may be slightly negative).

    Raises
    ------
    InputError
        No traces, or an option is malformed (the message names it).
    FitError
        The least squares of a trace failed to converge (the message names the trace).
    """
    traces = list(traces)
    if not traces:
        raise InputError("no traces to extract peaks from")
    use_wavelength = all(getattr(t, "wavelength_m", None) is not None for t in traces)
    if start_s is None or np.ndim(start_s) == 0:
        starts = [start_s] * len(traces)
    else:
        starts = list(start_s)
        if len(starts) != len(traces):
            raise InputError(f"`start_s` gives {len(starts)} times for {len(traces)} traces")
    rows, fits, notes = [], [], []
    total_rejected = 0
    for index, trace in enumerate(traces):
        name = str(getattr(trace, "source", None) or f"trace {index}")
        try:
            start = None if starts[index] is None else float(starts[index])
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", ExtractionWarning)
                fit = extract_lines(trace.time_s, trace.signal, start_s=start, **options)
            for warning in caught:  # named after the trace they are about
                if issubclass(warning.category, ExtractionWarning):
                    warnings.warn(f"{name}: {warning.message}", ExtractionWarning, stacklevel=2)
                else:
                    warnings.warn_explicit(warning.message, warning.category, warning.filename,
                                           warning.lineno)
        except ValueError as exc:
            raise InputError(f"{name}: {exc}") from None
        except RuntimeError as exc:
            raise FitError(f"{name}: line extraction failed: {exc}") from None
        if not fit.success:
            raise FitError(f"{name}: least squares did not converge ({fit.message})")
        fits.append(fit)
        total_rejected += fit.n_rejected
        length = trace.wavelength_m if use_wavelength else trace.k_rad_per_m
        for line in fit.lines:
            rows.append((length, line.f_Hz, line.sigma_Hz, line.fwhm_Hz, line.fwhm_sigma_Hz))
        where = (f"wavelength_m = {trace.wavelength_m!r}" if trace.wavelength_m is not None
                 else f"k_rad_per_m = {trace.k_rad_per_m!r}")
        from_where = "" if starts[index] is None else f" (from t = {float(starts[index])!r} s)"
        noise = ("" if not fit.noise_ar else
                 f"; noise AR({len(fit.noise_ar)}) "
                 f"[{', '.join(f'{c:.4g}' for c in fit.noise_ar)}], fitted whitened")
        if fit.noise_cutoff_Hz is not None:
            noise += (f"; sigma under the detector's two-pole noise (f_c = "
                      f"{fit.noise_cutoff_Hz:.4g} Hz, {fit.noise_pretrigger_samples} "
                      f"pre-trigger samples)")
        notes.append(f"extraction: {where}{from_where}: {len(fit.lines)} lines kept, "
                     f"{fit.n_rejected} candidate lines below the criterion "
                     f"({fit.criterion.upper()}) left out{noise}")
        logger.info("%s: %d lines, %d rejected", name, len(fit.lines), fit.n_rejected)
    criterion = fits[0].criterion.upper()
    notes.insert(0, "extraction: matrix pencil + least squares of damped sinusoids and "
                    f"background; number of lines by {criterion}; sigma from "
                    f"{DESCRIPTIONS[fits[0].uncertainty]}; fwhm_Hz = decay rate / pi")
    notes.insert(1, f"extraction: {total_rejected} candidate lines below the criterion left "
                    f"out in {len(traces)} traces")
    length_column = "wavelength_m" if use_wavelength else "k_rad_per_m"
    table = pd.DataFrame(rows, columns=[length_column, *PEAK_TABLE_COLUMNS])
    if use_wavelength:
        table = table.assign(_k=2.0 * math.pi / table[length_column])
    else:
        table = table.assign(_k=table[length_column])
    table = table.sort_values(["_k", "f_Hz"], kind="stable").drop(columns="_k")
    table = table.reset_index(drop=True)
    return ExtractedPeaks(table=table, fits=tuple(fits), notes=tuple(notes),
                          n_rejected=total_rejected)
