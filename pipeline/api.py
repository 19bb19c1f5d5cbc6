"""monofit's Python face: the functions :mod:`monofit` exports, each a thin layer over the
subpackages (and the command line a thin layer over these)."""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from .formats.peaks import Peaks
from .formats.scene import Scene
from .inference import workflow
from .reporting.fit_result import FitResult
from .reporting.report import REPORTS_DIR, generate_reports

__all__ = ["fit", "report"]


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
