"""``monofit report`` and ``monofit demo``: the pages a physicist publishes from.

One function, :func:`generate_reports`: the fits of the scenes (made or reused,
:mod:`monofit.studies.report_fits`), each scene's page (:mod:`monofit.reporting.scene_page`)
and the index (:mod:`monofit.reporting.index_page`); a calibration study's page is
:mod:`monofit.reporting.calibration_page`'s. The names of those modules that callers of
this one used are importable from here as well.
"""
from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from pathlib import Path

from ..errors import InputError
from ..formats.benchmarks import PEAKS_DIR
from ..studies.report_fits import (
    BARE_FIT_FILE,
    DEFAULT_SEED,
    FIT_DIR,
    REPORTS_DIR,
    Echo,
    SceneJob,
    adopt_fit,
    film_bias,
    fit_folder_job,
    fit_inputs,
    fit_scenes,
    fit_without_layers,
    is_current,
    report_fit,
    scene_jobs,
)
from .calibration_page import write_calibration_report
from .figure_files import FIGURE_DPI
from .fit_result import save_fit
from .index_page import CALIBRATION_DIR, truth_coverage, write_index
from .scene_page import (
    BOUND_BRANCH,
    LEAKY_BRANCH,
    OUTLIER,
    PAGE_HTML,
    PAGE_MARKDOWN,
    REPORT_COMMAND,
    peak_status,
    scene_page,
    write_scene_report,
)

__all__ = [
    "BARE_FIT_FILE",
    "BOUND_BRANCH",
    "CALIBRATION_DIR",
    "DEFAULT_SEED",
    "FIT_DIR",
    "LEAKY_BRANCH",
    "OUTLIER",
    "PAGE_HTML",
    "PAGE_MARKDOWN",
    "REPORTS_DIR",
    "REPORT_COMMAND",
    "SceneJob",
    "film_bias",
    "fit_inputs",
    "fit_scenes",
    "fit_without_layers",
    "generate_reports",
    "is_current",
    "peak_status",
    "report_fit",
    "scene_jobs",
    "scene_page",
    "truth_coverage",
    "write_calibration_report",
    "write_index",
    "write_scene_report",
]


logger = logging.getLogger(__name__)


def _quiet(message: str) -> None:
    logger.info(message)


def generate_reports(scene_paths: Sequence[str | Path] | None = None, *,
                     reports_dir: str | Path = REPORTS_DIR, peaks_dir: str | Path = PEAKS_DIR,
                     seed: int | None = None,
                     max_steps: int | None = None, refit: bool = False,
                     scheduler: str | None = None, n_workers: int = 2, client=None,
                     echo: Echo = _quiet, command: str = REPORT_COMMAND,
                     dpi: int = FIGURE_DPI, peaks_path: str | Path | None = None,
                     fit_dirs: Sequence[str | Path] = (),
                     scene_path: str | Path | None = None) -> list[tuple[SceneJob, str, str]]:
    """``monofit report``: fit (or reuse), write every scene's page and the index;
    `command` is the command the pages say made them (``monofit demo`` for the demo),
    `dpi` the resolution of their PNGs (each has an SVG copy beside it).

    `peaks_path`: the peaks of the one scene of `scene_paths` (any file, instead of the
    committed ``<name>.csv``). `fit_dirs`: existing fit folders whose pages are written
    without refitting (:func:`~monofit.studies.report_fits.fit_folder_job`; their scene
    `scene_path`, or the one their ``inputs.json`` names, and their peaks `peaks_path` or
    the file the fit names); with `fit_dirs` and no `scene_paths` no scene is fitted.

    Returns the failed fits, as :func:`fit_scenes` (their pages are not written).
    """
    fit_dirs = [Path(d) for d in fit_dirs]
    adopted = [(fit_folder_job(d, scene_path=scene_path, peaks_path=peaks_path,
                               reports_dir=reports_dir), d) for d in fit_dirs]
    if scene_path is not None and not fit_dirs:
        raise InputError(f"--scene {scene_path}: the scene of a fit folder, and no fit "
                         "folder is given")
    jobs = [] if fit_dirs and not scene_paths else scene_jobs(
        scene_paths, reports_dir=reports_dir, peaks_dir=peaks_dir, seed=seed,
        max_steps=max_steps, peaks_path=None if fit_dirs else peaks_path)
    folders = [job.out_dir.resolve() for job in jobs] + [j.out_dir.resolve() for j, _ in adopted]
    if len(set(folders)) != len(folders):
        raise InputError("two of the scenes and fit folders given would write the same "
                         "report folder (each is named after its scene)")
    for job, directory in adopted:
        adopt_fit(job, directory)
        echo(f"{job.name}: the fit in {directory} is shown as it is (not refitted)")
    failures = fit_scenes(jobs, save=save_fit, refit=refit, scheduler=scheduler,
                          n_workers=n_workers, client=client, echo=echo)
    failed = {job.name for job, _, _ in failures}
    for job in [*jobs, *(job for job, _ in adopted)]:
        if job.name in failed:
            continue
        clock = time.perf_counter()
        write_scene_report(job, command=command, dpi=dpi)
        echo(f"{job.name}: report written to {job.out_dir / PAGE_HTML} and {PAGE_MARKDOWN} "
             f"({time.perf_counter() - clock:.1f} s)")
    write_index(reports_dir, command=command)
    echo(f"index: {Path(reports_dir) / PAGE_HTML}")
    return failures

