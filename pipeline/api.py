"""monofit's Python face: the functions :mod:`monofit` exports, each a thin layer over the
subpackages (and the command line a thin layer over these)."""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from .errors import FitError, InputError
from .extraction import ExtractedPeaks, extract_peaks
from .formats.peaks import Peaks
from .formats.scene import Scene
from .formats.traces import read_traces
from .inference import workflow
from .reporting.fit_result import FitResult
from .reporting.report import REPORTS_DIR, generate_reports

__all__ = ["fit", "is_trace_source", "peaks_from_traces", "report"]


def fit(peaks: str | Path | Peaks, scene: str | Path | Scene, **options) -> FitResult:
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
    **options
        Of :func:`monofit.inference.workflow.fit`: ``chain_file`` (HDF5, resumable),
        ``seed``, ``max_steps``, ``progress``, ``model``, ``parameterisation``,
        ``settings``, ``n_candidates``, ``pool``, ``verify``, ``posterior`` (``"auto"``,
        ``"grid"``, ``"emcee"``), ``comparison`` (``"fast"``, ``"full"``).

    Returns
    -------
    FitResult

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
    >>> result.summary()                                                      # doctest: +SKIP
    """
    return FitResult(workflow.fit(peaks, scene, **options))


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
        ``max_steps``, ``refit``, ``scheduler``, ``n_workers``, ``client``, ``echo``.

    Returns
    -------
    list of (job, kind, message)
        The fits that failed (their pages are not written); empty when all succeeded.
    """
    return generate_reports(scenes, reports_dir=out, **options)


def peaks_from_traces(sources, **options) -> tuple[Peaks, ExtractedPeaks]:
    """Extract the lines of trace files into peaks (the lines' frequencies with sigma_Hz).

    Parameters
    ----------
    sources : str, Path or sequence of them
        Trace files and folders of them (:func:`monofit.formats.traces.read_traces`).
    **options
        Of :func:`monofit.extraction.extract_peaks` (``start_s``) and
        :func:`monofit.extraction.extract_lines`.

    Returns
    -------
    peaks : Peaks
        ``wavelength_m`` when every trace gives its grating period, ``f_Hz`` and
        ``sigma_Hz``, ``fwhm_Hz`` and ``fwhm_sigma_Hz`` (Hz); the extraction's notes; the
        scene name when every trace names the same scene.
    extracted : ExtractedPeaks
        The full extraction (table with the widths, fits, rejected-line count).

    Raises
    ------
    monofit.InputError
        Bad trace files or options; no line found in any trace.
    monofit.FitError
        The least squares of a trace failed, or gave a line no peaks file may hold (a width
        above 2 f, or negative beyond 10 of its uncertainty).
    """
    traces = read_traces(sources)
    extracted = extract_peaks(traces, **options)
    if extracted.table.empty:
        raise InputError("no line was extracted from the traces (no peaks to write)")
    scenes = {trace.scene for trace in traces}
    try:
        peaks = Peaks(**extracted.peak_columns(), notes=extracted.notes,
                      scene=scenes.pop() if len(scenes) == 1 else None)
    except ValueError as exc:  # a line no peaks file may hold (a width beyond its bounds)
        raise FitError(f"the extraction gave a line that is no peak: {exc}") from None
    return peaks, extracted


def is_trace_source(path: str | Path) -> bool:
    """Whether `path` is a folder (of trace files) or a file whose header is ``time_s,...``."""
    path = Path(path)
    if path.is_dir():
        return True
    if not path.is_file():
        return False
    with open(path, encoding="utf-8", errors="replace") as stream:
        for line in stream:
            stripped = line.strip()
            if stripped and not stripped.startswith("#"):
                return stripped.replace(" ", "").startswith("time_s,")
    return False
