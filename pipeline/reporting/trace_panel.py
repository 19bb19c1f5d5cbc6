"""The trace panel of a scene's report page: one simulated trace and its spectrum.

When the scene's peaks were made through simulated traces
(:func:`monofit.studies.synth_traces.made_through_traces`), the page shows the trace of one
grating period, regenerated from the scene and the peaks' seed
(:func:`monofit.studies.synth_traces.trace_at`: the same bits as the dataset's), at the
period with the most extracted lines (ties: the middle one of them, by ascending k). The
trace is extracted again as the dataset was (:func:`monofit.extraction.extract_lines` from
:func:`monofit.studies.synth_traces.settling_time` on, the defaults of
:func:`monofit.extraction.extract_peaks`), and the figure is drawn only when that
reproduces the peaks file's lines at that period (same count, frequencies
within 1 % of their stated sigma): otherwise the page says why there is no figure.

The numbers the page shows are written to :data:`TRACE_FILE` next to the page.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..extraction import detection_spectrum, extract_lines
from ..formats.peaks import Peaks
from ..formats.scene import Scene
from ..models import DispersionError
from ..studies.synth import true_branches
from ..studies.synth_traces import (
    default_settings,
    made_through_traces,
    settling_time,
    trace_at,
)
from .plots import axis_length_unit, plot_trace_spectrum

__all__ = ["DIRECT_NOTE", "REPRODUCE_SIGMA", "TRACE_FIGURE", "TRACE_FILE", "TracePanel",
           "chosen_period", "trace_panel"]

logger = logging.getLogger(__name__)

#: The figure and the JSON document of the panel, next to the page.
TRACE_FIGURE = "trace.png"
TRACE_FILE = "trace.json"
#: How the note of a direct-path dataset (:func:`monofit.studies.synth.synthesize`) begins.
DIRECT_NOTE = "synthetic peaks of scene file "
#: The regenerated trace's lines must equal the peaks file's within this fraction of their
#: stated sigma (the tolerance of the committed-dataset test: other BLAS builds change the
#: last bits of the extraction's least squares, nothing that matters).
REPRODUCE_SIGMA = 1e-2


@dataclass(frozen=True, eq=False)
class TracePanel:
    """What the page shows of a scene's traces.

    Attributes
    ----------
    document : dict
        The numbers (:data:`TRACE_FILE`): ``through_traces`` (bool); with a figure also
        ``index`` (of the period in the scene's ``[measurement]``), ``wavelength_m`` (or
        None), ``k_rad_per_m``, ``seed``, ``snr``, ``start_s``, ``record_s``,
        ``sampling_interval_s``, ``n_lines``, ``n_rejected``, ``lines`` (the peaks file's
        rows at that period: ``row`` 1-based, ``f_Hz``, ``sigma_Hz``, ``nearest_branch_Hz``,
        ``pull``, the distance to the nearest true branch in sigmas), ``branches_Hz`` (the
        true bound branches at that k).
    figure : matplotlib.figure.Figure or None
    reason : str or None
        Why there is no figure (one sentence), or None.
    """

    document: dict
    figure: object | None
    reason: str | None


def chosen_period(peaks: Peaks) -> float:
    """The wavenumber (rad/m) of the grating period with the most peaks; among ties the
    middle one by ascending k (the lower of the two middle ones for an even count)."""
    k, counts = np.unique(peaks.k_rad_per_m, return_counts=True)
    tied = k[counts == counts.max()]
    return float(tied[(len(tied) - 1) // 2])


def trace_panel(scene: Scene, peaks: Peaks) -> TracePanel:
    """The panel of `scene` with its dataset `peaks` (module docstring)."""
    if not made_through_traces(peaks):
        if any(note.startswith(DIRECT_NOTE) for note in peaks.notes):
            return TracePanel({"through_traces": False}, None,
                              "No trace is shown: this dataset is the direct path's (peaks "
                              "straight from the forward model's branches plus noise), not "
                              "extracted from simulated traces.")
        return TracePanel({"through_traces": False}, None,
                          "No trace is shown: these peaks were not made from simulated "
                          "traces by monofit (measured, or made elsewhere).")
    measurement = scene.measurement
    k = chosen_period(peaks)
    index = None
    if measurement is not None:
        matches = np.flatnonzero(np.isclose(measurement.k_rad_per_m, k, rtol=1e-12, atol=0.0))
        index = int(matches[0]) if matches.size else None
    if index is None or peaks.seed is None:
        why = "no seed" if peaks.seed is None else "a grating period the scene does not list"
        return TracePanel({"through_traces": True}, None,
                          f"No trace is shown: the peaks file has {why}, so its traces "
                          "cannot be regenerated from the scene.")
    settings = default_settings(scene)
    try:
        trace = trace_at(scene, index, settings, seed=peaks.seed)
        start = settling_time(scene, trace.k_rad_per_m)
        fit = extract_lines(trace.time_s, trace.signal, start_s=start)
    except (InputError, DispersionError, ValueError, RuntimeError) as exc:
        logger.warning("%s: the trace at k = %r rad/m could not be regenerated: %s",
                       scene.name, k, exc)
        return TracePanel({"through_traces": True}, None,
                          "No trace is shown: the trace of this period could not be "
                          f"regenerated from the scene ({exc}).")
    k_trace = trace.k_rad_per_m
    rows = np.flatnonzero(peaks.k_rad_per_m == k)
    f_file = peaks.f_Hz[rows]
    f_trace = fit.f_Hz
    tolerance = REPRODUCE_SIGMA * (peaks.sigma_Hz[rows] if peaks.sigma_Hz is not None
                                   else 1e-9 * np.abs(f_file))
    if len(f_trace) != len(f_file) or np.any(np.abs(f_trace - f_file) > tolerance):
        logger.warning("%s: the regenerated trace at k = %r rad/m gives lines %s Hz, the "
                       "peaks file %s Hz", scene.name, k, f_trace.tolist(), f_file.tolist())
        return TracePanel({"through_traces": True}, None,
                          "No trace is shown: the trace regenerated from the scene and the "
                          "peaks' seed does not reproduce the peaks file's lines (the "
                          "dataset was made from another scene file or other code: make it "
                          "again with monofit synth-all).")
    spectrum = detection_spectrum(trace.time_s, trace.signal, start_s=start)
    branches = _bound_branches(scene, k_trace)
    sigma = peaks.sigma_Hz[rows] if peaks.sigma_Hz is not None else np.full(len(rows), np.nan)
    lines = []
    for row, f, s in zip(rows, f_file, sigma):
        nearest = float(branches[np.argmin(np.abs(branches - f))]) if branches.size else None
        pull = (float((f - nearest) / s) if nearest is not None and math.isfinite(s) and s > 0
                else None)
        lines.append({"row": int(row) + 1, "f_Hz": float(f),
                      "sigma_Hz": float(s) if math.isfinite(s) else None,
                      "nearest_branch_Hz": nearest, "pull": pull})
    wavelength = trace.wavelength_m
    document = {
        "what": "the trace of one grating period, regenerated from the scene and the peaks' "
                "seed, and the lines extracted from it (the peaks file's rows)",
        "through_traces": True,
        "scene": scene.name,
        "index": index,
        "wavelength_m": wavelength,
        "k_rad_per_m": float(k_trace),
        "seed": int(peaks.seed),
        "snr": float(settings.snr),
        "start_s": float(start),
        "record_s": float(trace.time_s[-1] - trace.time_s[0] + settings.sampling_interval_s),
        "sampling_interval_s": float(settings.sampling_interval_s),
        "n_lines": len(lines),
        "n_rejected": int(fit.n_rejected),
        "lines": lines,
        "branches_Hz": [float(f) for f in branches],
    }
    fitted_time = trace.time_s[trace.time_s >= start]
    if wavelength is not None:
        length_scale, length_unit = axis_length_unit(wavelength)
        period = f"grating period {wavelength / length_scale:.4g} {length_unit}"
    else:
        period = f"k = {k_trace:.4g} rad/m"
    figure = plot_trace_spectrum(
        trace.time_s, trace.signal, start_s=start, fitted_time_s=fitted_time,
        fitted_signal=fit.evaluate(fitted_time), frequency_Hz=spectrum.frequency_Hz,
        power=spectrum.power, threshold=spectrum.threshold, lines_Hz=f_file,
        branches_Hz=branches,
        title=f"{scene.name}: {period}, {len(lines)} lines extracted, SNR {settings.snr:g}")
    return TracePanel(document, figure, None)


def _bound_branches(scene: Scene, k: float) -> np.ndarray:
    """The true bound branches (Hz) of `scene` at `k` (rad/m), ascending; empty where the
    forward model cannot answer (the figure is then drawn without them)."""
    try:
        f = true_branches(scene, k, n=2).f_Hz[-1]
    except DispersionError as exc:
        logger.warning("%s: no true branches at k = %r rad/m: %s", scene.name, k, exc)
        return np.empty(0)
    f = np.asarray(f, dtype=float)
    return np.sort(f[np.isfinite(f)])
