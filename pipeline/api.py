"""monofit's Python face: the functions :mod:`monofit` exports, each a thin layer over the
subpackages (and the command line a thin layer over these)."""
from __future__ import annotations

import math
import re
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .errors import FitError, InputError
from .extraction import ExtractedPeaks, extract_peaks, settling_start
from .formats.peaks import Peaks, format_peaks
from .formats.scene import Scene
from .formats.traces import TraceReading, read_traces
from .inference import workflow
from .reporting.fit_result import FitResult
from .reporting.report import REPORTS_DIR, generate_reports

__all__ = ["fit", "is_trace_source", "peaks_from_traces", "report", "trace_starts"]


def fit(peaks: str | Path | Peaks, scene: str | Path | Scene,
        options: workflow.FitOptions | None = None, **overrides) -> FitResult:
    """Fit a scene's contact parameters to measured (or synthetic) dispersion peaks.

    The model and the parameterisation are chosen from the peaks (unless the scene or the
    options say which), fitted by least squares, then the posterior is computed: on an
    adaptive quadrature grid for one or two free parameters, else sampled by emcee until
    converged. Everything stays in memory unless ``chain_file`` is given; write the
    files with :meth:`FitResult.save`.

    Parameters
    ----------
    peaks : str, Path or Peaks
        A peaks file (:func:`monofit.read_peaks`) or the loaded peaks.
    scene : str, Path or Scene
        A scene file (:func:`monofit.load_scene`) or the loaded scene.
    options : FitOptions, optional
        How the fit runs (:class:`monofit.FitOptions`): ``seed``, ``max_steps``,
        ``progress``, ``model``, ``parameterisation``, ``settings``, ``n_candidates``,
        ``pool``, ``verify``, ``posterior`` (``"auto"``, ``"grid"``, ``"importance"``,
        ``"emcee"``), ``comparison`` (``"fast"``, ``"full"``), ``drop_layers``.
        ``progress=True`` shows the fit's progress on stderr (the ``monofit`` logger's
        INFO messages and the posterior's progress), without configuring logging yourself.
    **overrides
        ``chain_file`` (HDF5, resumable), and any field of :class:`monofit.FitOptions` by
        name, replacing that of `options` (``monofit.fit(peaks, scene, seed=1)``).

    Returns
    -------
    FitResult
        Its ``verdict`` says whether the data answer: a fit that constrains no parameter or
        leaves most peaks unexplained has ``verdict.ok`` False (the command line exits 1).

    Raises
    ------
    monofit.InputError
        Bad scene, peaks or options.
    monofit.FitError
        The least squares failed.
    monofit.DispersionError
        The forward model fails at the starting parameters.

    Examples
    --------
    >>> scene_file, peaks_file = monofit.benchmark_files("silica-isolated")  # doctest: +SKIP
    >>> result = monofit.fit(peaks_file, scene_file, seed=1)                  # doctest: +SKIP
    >>> options = monofit.FitOptions(seed=1, posterior="emcee")              # doctest: +SKIP
    >>> result = monofit.fit(peaks_file, scene_file, options)                 # doctest: +SKIP
    >>> result.summary()                                                      # doctest: +SKIP
    >>> print(result.table())                       # value +- sd [95 %], verdict  # doctest: +SKIP
    """
    return FitResult(workflow.fit(peaks, scene, options, **overrides))


def report(scenes: Sequence[str | Path] | None = None, *, out: str | Path = REPORTS_DIR,
           **options) -> list:
    """Fit (or reuse the fits of) scenes' committed peaks and write their report pages.

    Parameters
    ----------
    scenes : sequence of paths, optional
        Scene files; default every benchmark scene.
    out : str or Path
        The reports folder (one subfolder a scene, and ``index.html``).
    **options
        Of :func:`monofit.reporting.report.generate_reports`: ``peaks_dir``, ``seed``,
        ``max_steps``, ``refit``, ``scheduler``, ``n_workers``, ``client``, ``echo``;
        ``peaks_path`` (any peaks file of the one scene), ``fit_dirs`` (existing fit
        folders, their pages written without a refit) and ``scene_path`` (their scene).

    Returns
    -------
    list of (job, kind, message)
        The fits that failed (their pages are not written); empty when all succeeded.
    """
    return generate_reports(scenes, reports_dir=out, **options)


def peaks_from_traces(sources, *, reading: TraceReading | None = None, start_s="auto",
                      **options) -> tuple[Peaks, ExtractedPeaks]:
    """Extract the lines of trace files into peaks (the lines' frequencies with sigma_Hz).

    Parameters
    ----------
    sources : str, Path or sequence of them
        Trace files and folders of them, the documented CSV, lab exports (POS/NEG pairs
        combined) or scope tables (:func:`monofit.formats.traces.read_traces`).
    reading : TraceReading, optional
        Grating period, time unit, columns and explicit POS/NEG pairs where the files do not
        say (:class:`monofit.formats.traces.TraceReading`).
    start_s : "auto", None, float, or sequence of them (one per trace)
        Where each trace's fit starts (s, the trace's clock): ``"auto"`` (default) after the
        pump and the settling, found from the data
        (:func:`monofit.extraction.settling_start`); None from the first sample; a number
        from that time.
    **options
        Of :func:`monofit.extraction.extract_peaks` and
        :func:`monofit.extraction.extract_lines`.

    Returns
    -------
    peaks : Peaks
        ``wavelength_m`` when every trace gives its grating period, ``f_Hz`` and
        ``sigma_Hz``, ``fwhm_Hz`` and ``fwhm_sigma_Hz`` (Hz); the extraction's notes; the
        scene name when every trace names the same scene, and the origin (``# origin:``,
        ``"simulated"`` for traces of ``monofit synth-traces``) when every trace states the
        same one. They pass the checks of a peaks
        file (:func:`monofit.read_peaks`), their messages naming the trace files.
    extracted : ExtractedPeaks
        The full extraction (table with the widths, fits, rejected-line count).

    Raises
    ------
    monofit.InputError
        Bad trace files or options; no line found in any trace; extracted peaks that no
        peaks file could hold (times in ns read as s, say).
    monofit.FitError
        The least squares of a trace failed, or gave a line no peaks file may hold (a width
        above 2 f, or negative beyond 10 of its uncertainty).
    """
    traces = read_traces(sources, reading)
    starts = trace_starts(traces, start_s)
    extracted = extract_peaks(traces, start_s=starts, **options)
    names = _trace_names(traces)
    if extracted.table.empty:
        raise InputError(f"{names}: no line was extracted from the traces (no peaks to write)")
    _same_lines(traces, extracted.fits)
    scenes = {trace.scene for trace in traces}
    origins = {trace.origin for trace in traces}  # one origin only when every trace says it
    try:
        peaks = Peaks(**extracted.peak_columns(), notes=extracted.notes + _reading_notes(traces),
                      scene=scenes.pop() if len(scenes) == 1 else None,
                      origin=origins.pop() if len(origins) == 1 else None)
    except ValueError as exc:  # a line no peaks file may hold (a width beyond its bounds)
        raise FitError(f"the extraction gave a line that is no peak: {exc}") from None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            format_peaks(peaks)  # the checks of a peaks file, on what was extracted
    except (InputError, ValueError) as exc:
        message = re.sub(r"row (\d+) \(line \d+\)", r"extracted peak \1",
                         str(exc).removeprefix("<peaks to write>: "))
        message = re.sub(r" \(line \d+\)", "", message)
        slow = [trace for trace in traces if trace.sampling_interval_s > 1e-3]
        hint = (" (the sampling interval exceeds 1 ms: are the times in ns or us? give "
                "--time-unit)" if slow else "")
        raise InputError(f"{names}: the peaks extracted from these traces fail the peaks-file "
                         f"checks: {message}{hint}") from None
    return peaks, extracted


def trace_starts(traces, start_s="auto") -> list:
    """Where each trace's fit starts (s): `start_s` (``"auto"``, None, a number, or one of
    them per trace) resolved, ``"auto"`` by :func:`monofit.extraction.settling_start`."""
    if isinstance(start_s, (str, type(None))) or np.ndim(start_s) == 0:
        starts = [start_s] * len(traces)
    else:
        starts = list(start_s)
        if len(starts) != len(traces):
            raise InputError(f"`start_s` gives {len(starts)} times for {len(traces)} traces")
    resolved = []
    for trace, start in zip(traces, starts):
        if isinstance(start, str):
            if start != "auto":
                raise InputError(f"`start_s` must be 'auto', None or a number, got {start!r}")
            resolved.append(settling_start(trace.time_s, trace.signal))
        elif start is None:
            resolved.append(None)
        elif isinstance(start, bool) or not isinstance(start, (int, float, np.integer,
                                                               np.floating)):
            raise InputError(f"`start_s` must be 'auto', None or a number, got {start!r}")
        elif not math.isfinite(float(start)):
            raise InputError(f"`start_s` must be finite, got {start!r}")
        else:
            resolved.append(float(start))
    return resolved


#: Trace notes of how a trace was read that the peaks file repeats (provenance).
_READING_NOTES = ("POS - NEG of ", "times as written rounded")


def _reading_notes(traces) -> tuple[str, ...]:
    """The notes of how each trace was read (a POS/NEG pair combined, rounded times
    replaced by their grid), for the peaks file."""
    return tuple(f"trace {trace.source.name if trace.source else index}: {note}"
                 for index, trace in enumerate(traces) for note in trace.notes
                 if note.startswith(_READING_NOTES))


def _same_lines(traces, fits) -> None:
    """Two traces of one grating period giving the very same line are one trace given twice
    (under two names), or a copy: bad input naming both files."""
    seen: dict[tuple[float, float], object] = {}
    for trace, fit in zip(traces, fits):
        for line in fit.lines:
            key = (trace.k_rad_per_m, line.f_Hz)
            if key in seen and seen[key] is not trace:
                first = seen[key]
                raise InputError(
                    f"{first.source} and {trace.source}: the same line (f_Hz = "
                    f"{line.f_Hz!r} at k_rad_per_m = {trace.k_rad_per_m!r}) extracted from "
                    "both: the same trace twice? (their peaks would repeat each other)")
            seen[key] = trace


def _trace_names(traces) -> str:
    names = [str(trace.source) for trace in traces if trace.source is not None]
    if len(names) <= 3:
        return ", ".join(names) or "the traces"
    return f"{', '.join(names[:2])} and {len(names) - 2} more traces"


def is_trace_source(path: str | Path, reading: TraceReading | None = None) -> bool:
    """Whether `path` holds traces: a folder (of trace files), a file whose first line that
    is not a comment (a byte-order mark aside) is ``time_s,...``, a lab export (a first line
    of tab-separated key and value), or any file when `reading` says how to read a scope
    table (``columns`` or ``time_unit``)."""
    path = Path(path)
    if path.is_dir():
        return True
    if not path.is_file():
        return False
    if reading is not None and (reading.columns is not None or reading.time_unit is not None
                                or reading.pairs):
        return True
    with open(path, encoding="utf-8-sig", errors="replace") as stream:
        for line in stream:
            stripped = line.strip()
            if stripped and not stripped.startswith("#"):
                return ("\t" in line or
                        stripped.replace(" ", "").startswith("time_s,"))
    return False
