"""Where a trace's fit starts when the user does not say: after the pump and the settling.

A recorded trace begins with a pre-trigger baseline, then the pump arrives: an electronic and
scattered-light spike, the step of the thermal grating, and for a few transits of the grating
period the surface settles (bulk and leaky arrivals, the quasi-static deformation), which is
neither a damped sinusoid nor the background. The benchmark rule fits from
``SETTLING_TRANSITS`` shear-wave transits of the grating period after the pump,
4 * 2 pi / (c_T k) (:func:`monofit.studies.synth_traces.settling_time`), which needs the
substrate's c_T. From the data alone:

1. the pump arrives at the sample of largest |s - median(s)| (the spike, or the step of a
   trace that starts at the pump);
2. the transit time is bounded by the period of the strongest line after it: every surface
   wave the grating launches has a phase speed at most c_T (the Rayleigh-like branch of a
   monolayer and a substrate's Rayleigh wave are slower), so 1 / f = lambda / c >= lambda /
   c_T, and ``SETTLING_TRANSITS`` periods of that line are at least as long as the benchmark
   rule. The strongest line is the largest detected peak of the detection spectrum
   (:func:`monofit.extraction.detection_spectrum` from the pump on) weighted by f^2 (the
   spectrum of the derivative, as the open TG codes use): the misfit of a thermal
   background that is not exponential sits at low frequencies, and would otherwise be
   taken for the line (on the copper example of PyTGS the unweighted largest peak is at
   50 MHz, the SAW at 621 MHz; weighted, the largest is a 1019 MHz peak, so the start there
   is 3.9 ns after the pump instead of the SAW's 6.4 ns: the bound then holds only if that
   peak is a surface wave, and a start a few ns early is the cost of a rule without c_T).
3. the start is never later than half the record after the pump, so that at least half the
   samples are fitted; with no detected line it is the pump itself.
"""
from __future__ import annotations

import math

import numpy as np

from ._lines import detection_spectrum

__all__ = ["SETTLING_TRANSITS", "settling_start"]

#: Transits of the grating period (or periods of the strongest line) left out after the pump.
SETTLING_TRANSITS = 4
#: The start leaves at least this fraction of the samples after the pump.
_KEPT_FRACTION = 0.5


def settling_start(time_s, signal) -> float:
    """The time (s, the trace's clock) from which a trace is fitted by default.

    Parameters
    ----------
    time_s : array_like, shape (N,)
        Sample times (s), ascending and evenly spaced.
    signal : array_like, shape (N,)
        The trace.

    Returns
    -------
    float
        The pump's arrival plus ``SETTLING_TRANSITS`` periods of the strongest line
        (module docstring), at most half the record after the pump.

    Raises
    ------
    ValueError
        The trace is malformed (as :func:`monofit.extraction.extract_lines`).
    """
    time = np.asarray(time_s, dtype=float)
    values = np.asarray(signal, dtype=float)
    if time.ndim != 1 or values.shape != time.shape:
        raise ValueError(f"`time_s` and `signal` must be one-dimensional of one length, got "
                         f"shapes {time.shape} and {values.shape}")
    pump = int(np.argmax(np.abs(values - np.median(values))))
    latest_index = pump + int(_KEPT_FRACTION * (len(time) - pump))
    if len(time) - pump < 32:  # too little after the pump to look for a line
        return float(time[0])
    spectrum = detection_spectrum(time, values, start_s=float(time[pump]))
    peaks = np.asarray(spectrum.peaks_Hz, dtype=float)
    if peaks.size == 0:
        return float(time[pump])
    power = np.interp(peaks, spectrum.frequency_Hz, spectrum.power) * peaks**2
    strongest = float(peaks[int(np.argmax(power))])
    start = float(time[pump]) + SETTLING_TRANSITS / strongest
    latest = float(time[min(latest_index, len(time) - 1)])
    return start if math.isfinite(start) and start < latest else latest
