"""The fits of ``monofit report``: which scenes, with which peaks, into which folders, which
fits are current and which are refitted, and running them (here, or through dask).

For each scene (default: every benchmark scene, ``data_synthetic/scenes/*.toml``) with its
committed peaks (``data_synthetic/peaks/<name>.csv``) the fit lives in
``reports/<name>/fit/``: ``result.json``, ``chain.h5``, ``corner.png`` and ``corner.svg``
(the file names of :mod:`monofit.formats.record`) and ``inputs.json``, the digests of the
scene and peaks files and of the code, the seed, the chain cap and the monofit version the fit was
made from. A
fit whose ``inputs.json`` matches is reused as it is (regenerating the pages costs seconds);
any other is refitted, and its chain resumes where the same chain stopped (same
fingerprint, :mod:`monofit.inference.posterior`). The seed is ``--seed``, else the scene's
``fit.seed``, else 1: reports are reproducible. Several fits run through dask.distributed
(:mod:`monofit.studies.batch`: a local cluster of two worker processes, or ``--scheduler``);
a task carries the files' text and the chain in, and the result files out, so workers need
no shared file system. One fit runs here, with a progress bar.

The fit's files are written by a function passed in (``save``: the reporting layer draws
the corner plot); the pages are :mod:`monofit.reporting.scene_page`'s.
"""
from __future__ import annotations

import hashlib
import json
import logging
import math
import tempfile
import time
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..errors import FitError, InputError, Interrupted
from ..formats.benchmarks import PEAKS_DIR, SCENES_DIR, scene_files
from ..formats.files import display_path, write_bytes, write_json
from ..formats.parameters import FitConfig
from ..formats.paths import output_path, refuse_shared_slugs
from ..formats.peaks import Peaks
from ..formats.record import (
    BARE_FIT_FILE,
    CHAIN_FILE,
    CORNER_FILE,
    CORNER_VECTOR_FILE,
    INPUTS_FILE,
    REPORT_FIT_FOLDER,
    RESULT_FILE,
)
from ..formats.result import code_digest, write_result
from ..formats.scene import Scene, load_scene
from ..inference.model_choice import has_layers
from ..inference.posterior import stored_steps
from ..models import DispersionError
from ..version import __version__

__all__ = [
    "BARE_FIT_FILE",
    "DEFAULT_SEED",
    "FIT_DIR",
    "REPORTS_DIR",
    "SaveFit",
    "SceneJob",
    "covered",
    "adopt_fit",
    "film_bias",
    "fit_folder_job",
    "fit_inputs",
    "fit_scenes",
    "fit_without_layers",
    "is_current",
    "posterior_spread",
    "report_fit",
    "scene_jobs",
]

logger = logging.getLogger(__name__)

REPORTS_DIR = Path("reports")
FIT_DIR = REPORT_FIT_FOLDER
#: Seed of a report's fit when neither --seed nor the scene's fit.seed gives one.
DEFAULT_SEED = 1
_FIT_FILES = (RESULT_FILE, CHAIN_FILE, CORNER_FILE, CORNER_VECTOR_FILE)

Echo = Callable[[str], None]
#: Writes a finished fit (a :class:`monofit.inference.workflow.FitOutcome`) into a folder:
#: ``result.json``, ``chain.h5``, ``corner.png`` and ``corner.svg``.
SaveFit = Callable[[object, Path], None]


def _quiet(message: str) -> None:
    logger.info(message)


@dataclass(frozen=True)
class SceneJob:
    """One scene of a report run.

    Attributes
    ----------
    scene_path, peaks_path : Path
    name : str
        The scene's name (a label: its report folder is its slug,
        :attr:`monofit.formats.scene.Scene.slug`).
    out_dir : Path
        ``reports/<slug>``, checked to lie inside the reports folder.
    seed : int
    max_steps : int or None
        Cap on the chain (None: the scene's ``fit.max_steps``).
    """

    scene_path: Path
    peaks_path: Path
    name: str
    out_dir: Path
    seed: int
    max_steps: int | None = None

    @property
    def fit_dir(self) -> Path:
        return self.out_dir / FIT_DIR


def scene_jobs(scene_paths: Sequence[str | Path] | None = None, *,
               reports_dir: str | Path = REPORTS_DIR, peaks_dir: str | Path = PEAKS_DIR,
               seed: int | None = None, max_steps: int | None = None,
               peaks_path: str | Path | None = None) -> list[SceneJob]:
    """The jobs of a report run: each scene with its committed peaks.

    Parameters
    ----------
    scene_paths : sequence of path, optional
        Default: every benchmark scene (:func:`monofit.formats.benchmarks.scene_files`).
    reports_dir : path
    peaks_dir : path
        Where ``<slug>.csv`` is looked for (the scene's file name,
        :attr:`monofit.formats.scene.Scene.slug`); then ``../peaks/<slug>.csv`` from the
        scene file (the layout of ``data_synthetic/``), then ``<scene stem>.csv`` beside it.
    seed, max_steps : int, optional
    peaks_path : path, optional
        The peaks file of the one scene of `scene_paths` (any name, anywhere), instead of
        the committed peaks looked for under `peaks_dir`.

    Raises
    ------
    InputError
        A scene that does not load, has no peaks file, shares its folder name with another,
        or whose folder would lie outside `reports_dir` (a symbolic link out of it); a
        `peaks_path` that is no file, or given with other than one scene.
    """
    paths = [Path(p) for p in scene_paths] if scene_paths else scene_files(SCENES_DIR)
    if peaks_path is not None:
        if len(paths) != 1:
            raise InputError(f"--peaks {peaks_path}: one peaks file is for one scene, "
                             f"got {len(paths)} scenes")
        if not Path(peaks_path).is_file():
            raise InputError(f"--peaks {peaks_path}: no such file")
    jobs = []
    scenes = [load_scene(path) for path in paths]
    refuse_shared_slugs(scenes, what="folder name",
                        why="each report folder is named after its scene")
    for path, scene in zip(paths, scenes):
        what = f"{path}: name = {scene.name!r} (folder {scene.slug!r})"
        out_dir = output_path(reports_dir, scene.slug, what=what)
        output_path(out_dir, FIT_DIR, what=what)
        candidates = [Path(peaks_dir) / f"{scene.slug}.csv",
                      path.parent.parent / "peaks" / f"{scene.slug}.csv",  # scenes/ -> peaks/
                      path.with_suffix(".csv")]
        if peaks_path is not None:
            candidates = [Path(peaks_path)]
        found = next((c for c in candidates if c.is_file()), None)
        if found is None:
            raise InputError(f"{path}: no peaks file for scene {scene.name!r} (looked for "
                             f"{' and '.join(map(str, candidates))}; `monofit synth-all` "
                             "writes the benchmark ones)")
        config = scene.fit or FitConfig()
        job_seed = seed if seed is not None else (config.seed if config.seed is not None
                                                  else DEFAULT_SEED)
        jobs.append(SceneJob(path, found, scene.name, out_dir, int(job_seed), max_steps))
    return jobs


def fit_folder_job(fit_dir: str | Path, *, scene_path: str | Path | None = None,
                   peaks_path: str | Path | None = None,
                   reports_dir: str | Path = REPORTS_DIR) -> SceneJob:
    """The job of a page for an existing fit folder (one with ``result.json``, ``chain.h5``
    and the corner plot, as ``monofit fit`` or ``monofit report`` writes it), never refitted.

    The scene and the peaks the fit was made from are `scene_path` and `peaks_path` where
    given, else the files the folder's ``inputs.json`` names (a report's fit), else the
    peaks file ``result.json`` names (``peaks.file``); the page goes to
    ``reports_dir/<scene slug>/``, its fit in ``fit/`` there (:func:`adopt_fit` copies it).

    Raises
    ------
    InputError
        No fit there, a fit without its chain, or no scene (peaks) file to be found.
    """
    from ..formats.record import load_record

    fit_dir = Path(fit_dir)
    if not (fit_dir / RESULT_FILE).is_file() and (fit_dir / FIT_DIR / RESULT_FILE).is_file():
        fit_dir = fit_dir / FIT_DIR  # a report's scene folder
    record = load_record(fit_dir)
    for name in (CHAIN_FILE, CORNER_FILE):
        if not (fit_dir / name).is_file():
            raise InputError(f"{fit_dir}: the fit folder has no {name} (a page needs the "
                             "fit's chain and corner plot: refit it)")
    stored = {}
    if (fit_dir / INPUTS_FILE).is_file():
        try:
            stored = json.loads((fit_dir / INPUTS_FILE).read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise InputError(f"{fit_dir / INPUTS_FILE}: not readable: {exc}") from exc
    peaks_named = record.peaks_file

    def located(given, named, what, option):
        if given is not None:
            if not Path(given).is_file():
                raise InputError(f"{option} {given}: no such file")
            return Path(given)
        for candidate in (named, stored.get(f"{what}_file")):
            if candidate and Path(candidate).is_file():
                return Path(candidate)
        raise InputError(f"{fit_dir}: the fit's {what} file is not at hand (its "
                         f"{INPUTS_FILE} or {RESULT_FILE} names "
                         f"{stored.get(f'{what}_file') or named or 'none'}); give it with "
                         f"{option}")

    scene_file = located(scene_path, None, "scene", "--scene")
    peaks_file = located(peaks_path, peaks_named, "peaks", "--peaks")
    scene = load_scene(scene_file)
    what = f"{scene_file}: name = {scene.name!r} (folder {scene.slug!r})"
    out_dir = output_path(reports_dir, scene.slug, what=what)
    output_path(out_dir, FIT_DIR, what=what)
    seed = record.seed if record.seed is not None else DEFAULT_SEED
    return SceneJob(scene_file, peaks_file, scene.name, out_dir, int(seed),
                    stored.get("max_steps"))


def adopt_fit(job: SceneJob, fit_dir: str | Path) -> None:
    """Copy the fit in `fit_dir` into ``job.fit_dir`` (nothing where they are one folder):
    ``result.json``, ``chain.h5``, the corner plot (and its copy), and ``without-layers.json``
    and ``inputs.json`` where the folder has them. A copy without ``inputs.json`` is never
    taken as current: a later ``monofit report`` of the scene refits."""
    source = Path(fit_dir)
    if not (source / RESULT_FILE).is_file() and (source / FIT_DIR / RESULT_FILE).is_file():
        source = source / FIT_DIR
    if source.resolve() == job.fit_dir.resolve():
        return
    job.fit_dir.mkdir(parents=True, exist_ok=True)
    for name in (*_FIT_FILES, BARE_FIT_FILE, INPUTS_FILE):
        target = _target(job.fit_dir, name, job)
        if (source / name).is_file():
            write_bytes(target, (source / name).read_bytes())
        else:
            target.unlink(missing_ok=True)


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def fit_inputs(job: SceneJob) -> dict:
    """What a report's fit was made from (``fit/inputs.json``)."""
    return {
        "scene_file": display_path(job.scene_path),
        "scene_sha256": _digest(job.scene_path),
        "peaks_file": display_path(job.peaks_path),
        "peaks_sha256": _digest(job.peaks_path),
        "seed": job.seed,
        "max_steps": job.max_steps,
        "monofit": __version__,
        "code_sha256": code_digest(),
    }


def is_current(job: SceneJob) -> bool:
    """The fit in ``job.fit_dir`` was made from the job's inputs (and is complete)."""
    stamp = job.fit_dir / INPUTS_FILE
    if not stamp.is_file() or not all((job.fit_dir / f).is_file() for f in _FIT_FILES):
        return False
    try:
        stored = json.loads(stamp.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    current = fit_inputs(job)
    keys = ("scene_sha256", "peaks_sha256", "seed", "max_steps", "monofit", "code_sha256")
    return all(stored.get(key) == current[key] for key in keys)


def report_fit(scene_text: str, scene_file: str, peaks_text: str, peaks_file: str,
               chain: bytes | None, seed: int, max_steps: int | None,
               progress: bool = False, save: SaveFit | None = None) -> dict:
    """One report fit (a dask task): the files' text and a chain in, the result files out.

    `save` writes the fit's files (``result.json``, ``chain.h5``, the corner plot) into its
    folder (:data:`SaveFit`; a module-level function, so that the task pickles): the
    reporting layer's :func:`monofit.reporting.fit_result.save_fit`.

    Returns
    -------
    dict
        ``ok``; with it ``files`` (name -> bytes of ``result.json``, ``chain.h5``,
        ``corner.png``, ``corner.svg``, and for a scene with films ``without-layers.json``: the fit
        of :func:`fit_without_layers`), ``message`` and ``wall_s``; without it ``error`` and
        ``kind`` (``"input"`` or ``"method"``).
    """
    from ..inference.workflow import fit

    if save is None:
        raise ValueError("`save` is required: the function that writes a fit's files")
    clock = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="monofit-report-") as directory:
        directory = Path(directory)
        scene_path = directory / Path(scene_file).name
        peaks_path = directory / Path(peaks_file).name
        scene_path.write_text(scene_text, encoding="utf-8")
        peaks_path.write_text(peaks_text, encoding="utf-8")
        fit_dir = directory / FIT_DIR
        fit_dir.mkdir()
        if chain is not None:
            (fit_dir / CHAIN_FILE).write_bytes(chain)
        try:
            outcome = fit(peaks_path, scene_path, chain_file=fit_dir / CHAIN_FILE,
                          seed=seed, max_steps=max_steps, progress=progress)
            save(outcome, fit_dir)
            if has_layers(outcome.scene.monolayer):
                bare = fit_without_layers(outcome.scene, outcome.peaks, outcome.result, seed)
                bare["film_bias"] = film_bias(json.loads((fit_dir / RESULT_FILE).read_text(
                    encoding="utf-8")), bare)
                write_result(fit_dir / BARE_FIT_FILE, bare)
        except KeyboardInterrupt:  # the chain made so far goes back with the interruption
            chain_path = fit_dir / CHAIN_FILE
            saved = {CHAIN_FILE: chain_path.read_bytes()} if chain_path.is_file() else {}
            raise Interrupted("interrupted", saved) from None
        except InputError as exc:
            return {"ok": False, "kind": "input", "error": str(exc).replace(str(directory), ".")}
        except (FitError, DispersionError) as exc:
            return {"ok": False, "kind": "method", "error": f"{type(exc).__name__}: {exc}"}
        files = {name: (fit_dir / name).read_bytes() for name in _FIT_FILES
                 + (BARE_FIT_FILE,) if (fit_dir / name).is_file()}
    return {"ok": True, "files": files, "message": outcome.posterior.message,
            "converged": outcome.posterior.converged, "wall_s": time.perf_counter() - clock}


def _fit_arguments(job: SceneJob, progress: bool = False, save: SaveFit | None = None) -> tuple:
    chain_path = job.fit_dir / CHAIN_FILE
    chain = chain_path.read_bytes() if chain_path.is_file() else None
    return (job.scene_path.read_text(encoding="utf-8"), job.scene_path.name,
            job.peaks_path.read_text(encoding="utf-8"), job.peaks_path.name, chain, job.seed,
            job.max_steps, progress, save)


def _target(folder: Path, name: str, job: SceneJob) -> Path:
    """``folder / name``, refused unless inside `folder` (:func:`output_path`)."""
    return output_path(folder, name, what=f"{job.scene_path}: name = {job.name!r}")


def _store_fit(job: SceneJob, outcome: dict) -> None:
    """Write a finished fit's files into ``job.fit_dir``; ``inputs.json`` last."""
    job.fit_dir.mkdir(parents=True, exist_ok=True)
    result = json.loads(outcome["files"][RESULT_FILE])
    result["peaks"]["file"] = display_path(job.peaks_path)
    write_bytes(_target(job.fit_dir, CHAIN_FILE, job), outcome["files"][CHAIN_FILE])
    write_bytes(_target(job.fit_dir, CORNER_FILE, job), outcome["files"][CORNER_FILE])
    write_bytes(_target(job.fit_dir, CORNER_VECTOR_FILE, job),
                outcome["files"][CORNER_VECTOR_FILE])
    bare = _target(job.fit_dir, BARE_FIT_FILE, job)
    if BARE_FIT_FILE in outcome["files"]:
        write_bytes(bare, outcome["files"][BARE_FIT_FILE])
    else:
        bare.unlink(missing_ok=True)
    write_json(_target(job.fit_dir, RESULT_FILE, job), result)
    write_json(_target(job.fit_dir, INPUTS_FILE, job), fit_inputs(job))


def _keep_interrupted(job: SceneJob, interruption: Interrupted) -> Interrupted:
    """Store the chain an interrupted fit made, and say where (one line)."""
    chain = interruption.saved.get(CHAIN_FILE)
    if not chain:
        return Interrupted(f"{job.name}: interrupted before the posterior's first step "
                           "(nothing to resume); rerun the same command to start again")
    job.fit_dir.mkdir(parents=True, exist_ok=True)
    path = _target(job.fit_dir, CHAIN_FILE, job)
    # no longer the chain of a stored result: the next run refits (and resumes this chain)
    _target(job.fit_dir, INPUTS_FILE, job).unlink(missing_ok=True)
    write_bytes(path, chain)
    return Interrupted(f"{job.name}: interrupted at step {stored_steps(path)}; the chain is "
                       f"saved in {path}; rerun the same command to resume")


def fit_scenes(jobs: Sequence[SceneJob], *, save: SaveFit, refit: bool = False,
               scheduler: str | None = None, n_workers: int = 2, client=None,
               echo: Echo = _quiet) -> list[tuple[SceneJob, str, str]]:
    """Make (or reuse) the fit of every job; `save` writes a finished fit's files
    (:func:`report_fit`).

    Fits not current (:func:`is_current`; all of them with `refit`) run through dask when
    there are several, or a `scheduler` or `client` is given; a single one runs here with a
    progress bar.

    Returns
    -------
    list of (SceneJob, kind, message)
        The fits that failed (kind ``"input"`` or ``"method"``); the others are stored.
    """
    from .batch import as_finished, dask_client

    stale = [job for job in jobs if refit or not is_current(job)]
    for job in jobs:
        if job not in stale:
            echo(f"{job.name}: fit is up to date ({job.fit_dir}), reused")
    failures = []

    def finish(job, outcome, count):
        if outcome["ok"]:
            _store_fit(job, outcome)
            echo(f"[{count}/{len(stale)}] {job.name}: fitted in {outcome['wall_s']:.1f} s, "
                 f"{outcome['message']}")
        else:
            failures.append((job, outcome["kind"], outcome["error"]))
            echo(f"[{count}/{len(stale)}] {job.name}: FAILED: {outcome['error']}")

    if not stale:
        return failures
    if len(stale) == 1 and scheduler is None and client is None:
        job = stale[0]
        echo(f"[1/1] {job.name}: least squares, then the posterior (progress below)")
        try:
            outcome = report_fit(*_fit_arguments(job, progress=True, save=save))
        except Interrupted as interruption:
            raise _keep_interrupted(job, interruption) from None
        finish(job, outcome, 1)
        return failures
    echo(f"fitting {len(stale)} scenes through dask "
         f"({scheduler or f'a local cluster of {n_workers} workers'})")
    arguments = [_fit_arguments(job, save=save) for job in stale]
    token = uuid.uuid4().hex[:8]  # unique per run (see monofit.studies.batch.run_batch)
    keys = [f"report-fit-{job.out_dir.name}-{job.seed}-{token}" for job in stale]
    finished = [0]

    def run(on):
        results = as_finished(report_fit, arguments, client=on, keys=keys)
        try:
            for count, (position, value, ok) in enumerate(results, start=1):
                if not ok:
                    value = {"ok": False, "kind": "method",
                             "error": f"task lost: {type(value).__name__}: {value}"}
                finish(stale[position], value, count)
                finished[0] = count
        finally:
            results.close()

    try:
        if client is not None:
            run(client)
        else:
            with dask_client(scheduler, n_workers=n_workers) as own:
                run(own)
    except KeyboardInterrupt:
        raise Interrupted(f"interrupted after {finished[0]} of the {len(stale)} fits (those "
                          "are saved; the others start again); rerun the same command to "
                          "resume") from None
    return failures


def fit_without_layers(scene: Scene, peaks: Peaks, result: dict, seed: int) -> dict:
    """The result.json of a fit that ignores the substrate's films: the same peaks, the
    model and parameterisation of `result`, on the bare half-space (the films taken out of
    the substrate's stiffness; the contact springs, and so the adhesion parameterisation's
    springs per work of adhesion, stay those of a contact with the top layer), its
    posterior on the grid where it has at most two free parameters (else emcee).

    Parameters
    ----------
    scene : Scene
        The scene as the fit saw it (``FitOutcome.scene``), with its films.
    peaks : Peaks
    result : dict
        The fit with the films (result.json).
    seed : int
    """
    from ..inference.workflow import fit

    if not has_layers(scene.monolayer):
        raise ValueError(f"`scene` {scene.name!r} has no films on its substrate")
    outcome = fit(peaks, scene, seed=seed, model=result["model"],
                  parameterisation=result["parameterisation"], drop_layers=True)
    return outcome.result


def film_bias(with_film: dict, without_film: dict) -> list[dict]:
    """Each parameter's shift of the posterior median from the truth, in units of its
    posterior spread (half the central 68 % width), in the fit with the films and in the
    one without (result.json documents).

    Returns
    -------
    list of dict
        One per parameter with a truth in both: ``name``, ``truth``, and for ``"with"`` and
        ``"without"`` the ``median``, ``spread`` and ``shift_sd`` = (median - truth) /
        spread (None where the spread is zero or missing), ``covered95``.
    """
    rows = []
    for name, entry in with_film["parameters"].items():
        other = without_film["parameters"].get(name)
        if other is None or entry.get("truth") is None or other.get("truth") is None:
            continue
        row = {"name": name, "truth": float(entry["truth"])}
        for key, e in (("with", entry), ("without", other)):
            spread = posterior_spread(e)
            shift = None if spread is None else (float(e["median"]) - row["truth"]) / spread
            row[key] = {"median": float(e["median"]), "spread": spread, "shift_sd": shift,
                        "covered95": covered(e, "q02.5", "q97.5")}
        rows.append(row)
    return rows


def posterior_spread(entry: dict) -> float | None:
    """Half the posterior's central 68 % interval of a parameter (its unit), the
    uncertainty its values are rounded by; None where the interval is missing or empty."""
    low, high = entry.get("q16"), entry.get("q84")
    if low is None or high is None:
        return None
    spread = 0.5 * (float(high) - float(low))
    return spread if math.isfinite(spread) and spread > 0 else None


def covered(entry: dict, low: str, high: str) -> str:
    """Whether the interval [`low`, `high`] of a parameter entry covers its truth:
    ``yes``, ``no``, or a dash where there is no truth."""
    if entry.get("truth") is None:
        return "\u2014"
    return "yes" if entry[low] <= entry["truth"] <= entry[high] else "no"
