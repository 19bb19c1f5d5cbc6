"""``monofit report`` and ``monofit demo``: the pages a physicist publishes from.

For each scene (default: every benchmark scene, ``data_synthetic/scenes/*.toml``) with its
committed peaks (``data_synthetic/peaks/<name>.csv``):

1. **The fit** lives in ``reports/<name>/fit/``: ``result.json``, ``chain.h5``,
   ``corner.png`` (:func:`monofit.inference.workflow.run_fit`) and ``inputs.json``, the digests of
   the scene and peaks files, the seed, the chain cap and the monofit version the fit was
   made from. A fit whose ``inputs.json`` matches is reused as it is (regenerating the
   pages costs seconds); any other is refitted, and its chain resumes where the same chain
   stopped (same fingerprint, :mod:`monofit.inference.posterior`). The seed is ``--seed``, else the
   scene's ``fit.seed``, else 1: reports are reproducible. Several fits run through
   dask.distributed (:mod:`monofit.studies.batch`: a local cluster of two worker processes, or
   ``--scheduler``); a task carries the files' text and the chain in, and the result files
   out, so workers need no shared file system. One fit runs here, with a progress bar.
2. **The page**, ``reports/<name>/index.html`` and ``README.md`` (the same content), with
   the figures beside them: the dispersion (peaks over the branches at the posterior
   median, a 95 % posterior-predictive band from 64 posterior draws, contact resonances
   dashed, c_R and c_T lines), the branch character (mode amplitudes along each branch),
   the corner plot, the residuals against k with the flagged outliers; one trace of the
   dataset and its spectrum with the extracted lines marked, when the peaks were made
   through simulated traces (:mod:`monofit.reporting.trace_panel`; a sentence says there
   is no trace for a dataset of the direct path); tables of the
   parameters (truth, least squares, posterior median and intervals, coverage of the
   truth), the diagnostics, timings, versions and seed; the model choice and why.
3. **The index**, ``reports/index.html`` and ``README.md``: every scene with a fit, with its
   headline numbers, and the calibration studies under ``reports/calibration/``.

Every number in a table is read from a JSON document (the fit's ``result.json``, a study's
``summary.json``); the HTML carries its source, key and exact value
(:mod:`monofit.reporting.document`), and the tests check each one.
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
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import FitError, InputError, Interrupted
from ..formats.benchmarks import PEAKS_DIR, SCENES_DIR, scene_description, scene_files
from ..formats.files import display_path, write_bytes, write_json, write_text
from ..formats.parameters import PARAMETER_TABLE, FitConfig
from ..formats.paths import output_path
from ..formats.peaks import Peaks, read_peaks
from ..formats.result import code_digest, write_result
from ..formats.scene import Scene, load_scene
from ..inference.likelihood import has_leaky_branches, peaks_above_shear_line
from ..inference.model_choice import has_layers, without_layers
from ..inference.params import FitProblem, build_problem
from ..inference.posterior import stored_steps
from ..inference.visibility import visibility_weight
from ..models import DispersionError, resonances, solve, solve_batch
from ..version import __version__
from .document import (
    Code,
    Figure,
    Heading,
    Link,
    Number,
    Paragraph,
    Preformatted,
    Table,
    dotted,
    to_html,
    to_markdown,
)
from .figure_files import FIGURE_DPI, write_figure
from .trace_panel import TRACE_FIGURE, TRACE_FILE, TracePanel, trace_panel

__all__ = [
    "BARE_FIT_FILE",
    "DEFAULT_SEED",
    "REPORTS_DIR",
    "SceneJob",
    "film_bias",
    "fit_scenes",
    "fit_without_layers",
    "generate_reports",
    "is_current",
    "report_fit",
    "scene_jobs",
    "write_calibration_report",
    "write_index",
    "write_scene_report",
]

logger = logging.getLogger(__name__)

REPORTS_DIR = Path("reports")
CALIBRATION_DIR = "calibration"
FIT_DIR = "fit"
INPUTS_FILE = "inputs.json"
PAGE_HTML = "index.html"
PAGE_MARKDOWN = "README.md"
#: Seed of a report's fit when neither --seed nor the scene's fit.seed gives one.
DEFAULT_SEED = 1
#: Wavenumbers of the branch figures, and posterior draws of the predictive band.
N_GRID = 300
N_BAND_DRAWS = 64
BAND_LEVEL = 0.95
_FIT_FILES = ("result.json", "chain.h5", "corner.png")
#: The result.json of the fit on the bare half-space (scenes with films only).
BARE_FIT_FILE = "without-layers.json"

Echo = Callable[[str], None]


def _quiet(message: str) -> None:
    logger.info(message)


# --------------------------------------------------------------------------- the fits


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
               seed: int | None = None, max_steps: int | None = None) -> list[SceneJob]:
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

    Raises
    ------
    InputError
        A scene that does not load, has no peaks file, shares its folder name with another,
        or whose folder would lie outside `reports_dir` (a symbolic link out of it).
    """
    paths = [Path(p) for p in scene_paths] if scene_paths else scene_files(SCENES_DIR)
    jobs, names = [], {}
    for path in paths:
        scene = load_scene(path)
        if scene.slug in names:
            raise InputError(f"{path}: name = {scene.name!r} gives the folder name "
                             f"{scene.slug!r} of {names[scene.slug]} too (each report folder "
                             "is named after its scene)")
        names[scene.slug] = path
        what = f"{path}: name = {scene.name!r} (folder {scene.slug!r})"
        out_dir = output_path(reports_dir, scene.slug, what=what)
        output_path(out_dir, FIT_DIR, what=what)
        candidates = [Path(peaks_dir) / f"{scene.slug}.csv",
                      path.parent.parent / "peaks" / f"{scene.slug}.csv",  # scenes/ -> peaks/
                      path.with_suffix(".csv")]
        peaks_path = next((c for c in candidates if c.is_file()), None)
        if peaks_path is None:
            raise InputError(f"{path}: no peaks file for scene {scene.name!r} (looked for "
                             f"{' and '.join(map(str, candidates))}; `monofit synth-all` "
                             "writes the benchmark ones)")
        config = scene.fit or FitConfig()
        job_seed = seed if seed is not None else (config.seed if config.seed is not None
                                                  else DEFAULT_SEED)
        jobs.append(SceneJob(path, peaks_path, scene.name, out_dir, int(job_seed), max_steps))
    return jobs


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
               progress: bool = False) -> dict:
    """One report fit (a dask task): the files' text and a chain in, the result files out.

    Returns
    -------
    dict
        ``ok``; with it ``files`` (name -> bytes of ``result.json``, ``chain.h5``,
        ``corner.png``, and for a scene with films ``without-layers.json``: the fit of
        :func:`fit_without_layers`), ``message`` and ``wall_s``; without it ``error`` and
        ``kind`` (``"input"`` or ``"method"``).
    """
    from ..inference.workflow import CHAIN_FILE, fit
    from .fit_result import FitResult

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
            (fit_dir / "chain.h5").write_bytes(chain)
        try:
            result = FitResult(fit(peaks_path, scene_path, chain_file=fit_dir / CHAIN_FILE,
                                   seed=seed, max_steps=max_steps, progress=progress))
            result.save(fit_dir)
            outcome = result.outcome
            if has_layers(outcome.scene.monolayer):
                bare = fit_without_layers(outcome.scene, outcome.peaks, outcome.result, seed)
                bare["film_bias"] = film_bias(json.loads((fit_dir / "result.json").read_text(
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


def _fit_arguments(job: SceneJob, progress: bool = False) -> tuple:
    chain_path = job.fit_dir / "chain.h5"
    chain = chain_path.read_bytes() if chain_path.is_file() else None
    return (job.scene_path.read_text(encoding="utf-8"), job.scene_path.name,
            job.peaks_path.read_text(encoding="utf-8"), job.peaks_path.name, chain, job.seed,
            job.max_steps, progress)


def _target(folder: Path, name: str, job: SceneJob) -> Path:
    """``folder / name``, refused unless inside `folder` (:func:`output_path`)."""
    return output_path(folder, name, what=f"{job.scene_path}: name = {job.name!r}")


def _store_fit(job: SceneJob, outcome: dict) -> None:
    """Write a finished fit's files into ``job.fit_dir``; ``inputs.json`` last."""
    job.fit_dir.mkdir(parents=True, exist_ok=True)
    result = json.loads(outcome["files"]["result.json"])
    result["peaks"]["file"] = display_path(job.peaks_path)
    write_bytes(_target(job.fit_dir, "chain.h5", job), outcome["files"]["chain.h5"])
    write_bytes(_target(job.fit_dir, "corner.png", job), outcome["files"]["corner.png"])
    bare = _target(job.fit_dir, BARE_FIT_FILE, job)
    if BARE_FIT_FILE in outcome["files"]:
        write_bytes(bare, outcome["files"][BARE_FIT_FILE])
    else:
        bare.unlink(missing_ok=True)
    write_json(_target(job.fit_dir, "result.json", job), result)
    write_json(_target(job.fit_dir, INPUTS_FILE, job), fit_inputs(job))


def _keep_interrupted(job: SceneJob, interruption: Interrupted) -> Interrupted:
    """Store the chain an interrupted fit made, and say where (one line)."""
    chain = interruption.saved.get("chain.h5")
    if not chain:
        return Interrupted(f"{job.name}: interrupted before the posterior's first step "
                           "(nothing to resume); rerun the same command to start again")
    job.fit_dir.mkdir(parents=True, exist_ok=True)
    path = _target(job.fit_dir, "chain.h5", job)
    # no longer the chain of a stored result: the next run refits (and resumes this chain)
    _target(job.fit_dir, INPUTS_FILE, job).unlink(missing_ok=True)
    write_bytes(path, chain)
    return Interrupted(f"{job.name}: interrupted at step {stored_steps(path)}; the chain is "
                       f"saved in {path}; rerun the same command to resume")


def fit_scenes(jobs: Sequence[SceneJob], *, refit: bool = False, scheduler: str | None = None,
               n_workers: int = 2, client=None, echo: Echo = _quiet) -> list[tuple[SceneJob, str, str]]:
    """Make (or reuse) the fit of every job.

    Fits not current (:func:`is_current`; all of them with `refit`) run through dask when
    there are several, or a `scheduler` or `client` is given; a single one runs here with a
    progress bar.

    Returns
    -------
    list of (SceneJob, kind, message)
        The fits that failed (kind ``"input"`` or ``"method"``); the others are stored.
    """
    from ..studies.batch import as_finished, dask_client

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
            outcome = report_fit(*_fit_arguments(job, progress=True))
        except Interrupted as interruption:
            raise _keep_interrupted(job, interruption) from None
        finish(job, outcome, 1)
        return failures
    echo(f"fitting {len(stale)} scenes through dask "
         f"({scheduler or f'a local cluster of {n_workers} workers'})")
    arguments = [_fit_arguments(job) for job in stale]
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
                        "covered95": _covered(e, "q02.5", "q97.5")}
        rows.append(row)
    return rows


# --------------------------------------------------------------------------- the page


def _fitted_scene(scene: Scene, result: dict) -> Scene:
    """`scene` as its fit saw it: the result's parameterisation and, where a comparison of
    parameterisations chose the interaction (``parameterisation_comparison``), its springs."""
    comparison = result.get("parameterisation_comparison")
    if isinstance(comparison, dict) and "interacting" in comparison:
        try:
            from ..inference.param_choice import Candidate, candidate_scene
        except ImportError:  # pragma: no cover - the comparison is optional
            pass
        else:
            return candidate_scene(scene, Candidate(result["parameterisation"],
                                                    bool(comparison["interacting"])))
    config = scene.fit or FitConfig()
    parameterisation = result.get("parameterisation", config.parameterisation)
    return replace(scene, fit=replace(config, parameterisation=parameterisation))


def _problem(scene: Scene, peaks: Peaks, result: dict) -> FitProblem:
    """The fit problem of a result: its model and parameterisation."""
    problem = build_problem(_fitted_scene(scene, result), peaks, result["model"])
    if result.get("substrate_layers", {}).get("in_fit") is False:  # auto dropped the films
        problem = replace(problem, monolayer=without_layers(problem.monolayer))
    expected = tuple(result["diagnostics"]["autocorr_time"])
    if problem.names != expected:
        raise InputError(f"{scene.path}: the scene's free parameters {problem.names} are not "
                         f"those of the fit's result {expected}: refit (--refit)")
    return problem


def _posterior_samples(chain_path: Path, result: dict, ndim: int) -> np.ndarray:
    """The burned-in, thinned samples of a stored chain (as :mod:`monofit.inference.posterior`)."""
    import emcee

    backend = emcee.backends.HDFBackend(str(chain_path), name="mcmc", read_only=True)
    chain = backend.get_chain()
    diagnostics = result["diagnostics"]
    if chain.shape[0] != diagnostics["n_steps"] or chain.shape[2] != ndim:
        raise InputError(f"{chain_path}: the chain ({chain.shape[0]} steps) is not the one of "
                         f"result.json ({diagnostics['n_steps']} steps): refit (--refit)")
    return chain[diagnostics["n_burn"]::diagnostics["thin"]].reshape(-1, ndim)


def _springs_grid(problem: FitProblem, u: np.ndarray, n: int) -> dict:
    springs = problem.springs(problem.values(u[None, :]))
    return {key: np.full(n, float(value[0])) for key, value in springs.items()}


def _noise_width(problem: FitProblem, peaks: Peaks, u: np.ndarray) -> np.ndarray:
    """Per-draw noise width (Hz) of a new peak: the peaks' median sigma and the jitter."""
    values = problem.values(u)
    width2 = np.zeros(u.shape[0])
    if peaks.sigma_Hz is not None:
        width2 += float(np.median(peaks.sigma_Hz)) ** 2
    if "jitter_Hz" in values:
        width2 += values["jitter_Hz"] ** 2
    return np.sqrt(width2)


def _batch_omega(problem: FitProblem, k: np.ndarray, u: np.ndarray) -> np.ndarray:
    """omega (rad/s), shape (n_draws, n_k, n_max) at draws `u`; a draw whose solve fails
    is all NaN (and logged)."""
    springs = problem.springs(problem.values(u))
    try:
        return solve_batch(problem.monolayer, k, problem.model, springs)
    except DispersionError:
        rows = []
        for i in range(u.shape[0]):
            try:
                rows.append(solve_batch(problem.monolayer, k, problem.model,
                                        {key: v[i:i + 1] for key, v in springs.items()})[0])
            except DispersionError as exc:
                logger.warning("predictive band: the forward model failed at a draw: %s", exc)
                rows.append(None)
        n_max = max((r.shape[-1] for r in rows if r is not None), default=1)
        out = np.full((u.shape[0], len(k), n_max), np.nan)
        for i, r in enumerate(rows):
            if r is not None:
                out[i, :, :r.shape[-1]] = r
        return out


def predictive_band(problem: FitProblem, peaks: Peaks, draws_u: np.ndarray, k: np.ndarray,
                    rng: np.random.Generator, level: float = BAND_LEVEL):
    """The posterior-predictive band of the branches on `k`.

    For each posterior draw the branches are solved and a noise N(0, s) is added (s: the
    peaks' median sigma with the jitter); at each k, over the draws with the most common
    number of roots there (a branch entering at the c_T line moves the numbering), the
    central `level` interval of each branch slot.
    """
    from .report_plots import Band

    f = _batch_omega(problem, k, draws_u) / (2.0 * math.pi)
    f = f + rng.standard_normal(f.shape) * _noise_width(problem, peaks, draws_u)[:, None, None]
    n_roots = np.sum(np.isfinite(f), axis=2)  # (draws, n_k)
    low = np.full(f.shape[1:], np.nan)
    high = np.full(f.shape[1:], np.nan)
    tail = 0.5 * (1.0 - level)
    for i in range(f.shape[1]):
        counts = np.bincount(n_roots[:, i])
        modal = int(np.argmax(counts))
        chosen = f[n_roots[:, i] == modal, i, :modal]
        if modal and chosen.shape[0] >= 8:
            low[i, :modal], high[i, :modal] = np.quantile(chosen, [tail, 1.0 - tail], axis=0)
    return Band(k=k, low_Hz=low, high_Hz=high, level=level)


@dataclass(frozen=True, eq=False)
class _Residuals:
    z: np.ndarray
    low: np.ndarray
    high: np.ndarray
    branch: np.ndarray
    halfwidth_Hz: np.ndarray  # Im f of each peak's branch at the median (0: bound)


def _residuals(problem: FitProblem, peaks: Peaks, scene: Scene, median_u: np.ndarray,
               draws_u: np.ndarray, rng: np.random.Generator) -> _Residuals:
    """Each peak's residual from its most probable branch at the posterior median, in units
    of its width, and the 95 % predictive interval of that residual over the draws."""
    from ..inference.likelihood import PeakLikelihood

    likelihood = PeakLikelihood(problem, peaks, visibility=scene.visibility)
    centre = likelihood.terms(median_u[None, :])
    branch = np.argmax(centre.branch_probability[0], axis=1)
    rows = np.arange(len(peaks))
    f_centre = centre.f_model_Hz[0, rows, branch]
    width = centre.width_Hz[0]
    z = (peaks.f_Hz - f_centre) / width
    spread = likelihood.terms(draws_u)
    f_draws = spread.f_model_Hz[:, rows, branch]
    predicted = (f_draws - f_centre) / width + rng.standard_normal(f_draws.shape) \
        * spread.width_Hz / width
    with np.errstate(invalid="ignore"):
        low, high = np.nanquantile(predicted, [0.025, 0.975], axis=0)
    return _Residuals(z=z, low=low, high=high, branch=branch,
                      halfwidth_Hz=centre.halfwidth_model_Hz[0, rows, branch])


def _value(document: dict, key: str):
    from .document import split_key

    value = document
    for part in split_key(key):
        value = value[int(part)] if isinstance(value, list) else value[part]
    return value


def _number(document: dict, *parts, source: str = "", **rounding) -> Number:
    """The number at `parts` of `document`, as a cell; `rounding`: ``uncertainty``,
    ``decimals`` or ``digits`` (:func:`monofit.reporting.document.format_value`)."""
    key = dotted(*map(str, parts))
    return Number(_value(document, key), key=key, source=source, **rounding)


#: How the report shows numbers that have no uncertainty of their own.
TIME_DIGITS = 3  # seconds
CRITERION_DECIMALS = 1  # ln L, AIC, BIC, their differences, ln Z
R_HAT_DECIMALS = 3
PROBABILITY_DIGITS = 2  # p-values, acceptance and outlier probabilities


def posterior_spread(entry: dict) -> float | None:
    """Half the posterior's central 68 % interval of a parameter (its unit), the
    uncertainty its values are rounded by; None where the interval is missing or empty."""
    low, high = entry.get("q16"), entry.get("q84")
    if low is None or high is None:
        return None
    spread = 0.5 * (float(high) - float(low))
    return spread if math.isfinite(spread) and spread > 0 else None


def _covered(entry: dict, low: str, high: str) -> str:
    if entry.get("truth") is None:
        return "\u2014"
    return "yes" if entry[low] <= entry["truth"] <= entry[high] else "no"


def truth_coverage(parameters: dict, low: str, high: str) -> tuple[int, int]:
    """(covered, counted): of the independent parameters with a truth, how many the central
    interval [`low`, `high`] covers.

    Independent are the free parameters. Derived ones (the springs computed from one work
    of adhesion) are covered or not together with what they derive from and are not counted
    again, except where that is their only truth: a single free parameter without a truth
    of its own (a scene that gives the springs, not the work of adhesion) counts once,
    covered when the intervals of all its derived parameters cover theirs.
    """
    free = [entry for entry in parameters.values() if not entry.get("derived")]
    with_truth = [entry for entry in free if entry.get("truth") is not None]
    if with_truth:
        return sum(_covered(e, low, high) == "yes" for e in with_truth), len(with_truth)
    derived = [entry for entry in parameters.values()
               if entry.get("derived") and entry.get("truth") is not None]
    if len(free) == 1 and derived:
        return int(all(_covered(e, low, high) == "yes" for e in derived)), 1
    return 0, 0


def scene_page(job: SceneJob, result: dict, *, rng_seed: int = 0):
    """The figures (name -> matplotlib Figure), the blocks of a scene's page, and the JSON
    documents (name -> dict) that its tables read beyond fit/result.json."""
    from .plots import axis_length_unit
    from .report_plots import (
        plot_branch_character,
        plot_fit_dispersion,
        plot_residuals,
        resonance_window,
    )

    scene = load_scene(job.scene_path)
    peaks = read_peaks(job.peaks_path)
    problem = _problem(scene, peaks, result)
    samples_u = _posterior_samples(job.fit_dir / "chain.h5", result, problem.ndim)
    if samples_u.shape[0] != result["diagnostics"]["n_samples"]:
        raise InputError(f"{job.fit_dir}: the chain's samples do not match result.json: "
                         "refit (--refit)")
    rng = np.random.default_rng(rng_seed)
    median_u = np.median(samples_u, axis=0)
    pick = np.unique(np.linspace(0, samples_u.shape[0] - 1, N_BAND_DRAWS).astype(int))
    draws_u = samples_u[pick]

    k_top = 1.1 * float(peaks.k_rad_per_m.max())
    k = k_top * np.arange(1, N_GRID + 1) / N_GRID
    dispersion = solve(problem.monolayer, k, problem.model,
                       springs=_springs_grid(problem, median_u, len(k)))
    above = peaks_above_shear_line(peaks.k_rad_per_m, peaks.f_Hz, problem.monolayer)
    leaky = None
    if above.any() and has_leaky_branches(problem.model, problem.monolayer) and not (
            problem.model == "stitched" and problem.monolayer.loss_factor > 0):
        try:
            leaky = solve(problem.monolayer, k, problem.model, leaky=True,
                          springs=_springs_grid(problem, median_u, len(k)))
        except DispersionError as exc:
            logger.warning("%s: the leaky branches of the figure failed: %s", scene.name, exc)
    fitted = problem.springs(problem.values(median_u[None, :]))
    monolayer = problem.monolayer.with_stiffness(**{key: float(v[0]) for key, v in fitted.items()})
    contact_resonances = resonances(monolayer)
    rule, threshold = scene.visibility
    band = predictive_band(problem, peaks, draws_u, k, rng)
    residuals = _residuals(problem, peaks, _fitted_scene(scene, result), median_u, draws_u,
                           rng)
    flagged = [peak["row"] - 1 for peak in result["peaks"]["flagged"]]

    crossover_k = dispersion.info.get("crossover_k_rad_per_m")
    figures = {
        "dispersion.png": plot_fit_dispersion(
            dispersion, peaks, band=band, resonances=contact_resonances, visibility=rule,
            threshold=threshold, crossover_k=crossover_k, leaky=leaky,
            title=f"{scene.name}: peaks over the fitted {result['model']} branches"),
        "modes.png": plot_branch_character(
            dispersion, visible=visibility_weight(dispersion.modes, rule) >= threshold,
            crossover_k=crossover_k,
            title=f"{scene.name}: mode amplitudes along each branch (posterior median; "
                  "grey: not seen by the probe)"),
        "residuals.png": plot_residuals(
            peaks.k_rad_per_m, residuals.z, band_low=residuals.low, band_high=residuals.high,
            flagged=flagged, title=f"{scene.name}: residuals from the most probable branch"),
    }
    inliers = np.setdiff1d(np.arange(len(peaks)), flagged)
    finite = inliers[np.isfinite(residuals.z[inliers])]
    rms = float(np.sqrt(np.mean(residuals.z[finite] ** 2))) if finite.size else math.nan
    zoomed = resonance_window(dispersion, peaks, contact_resonances) is not None
    crossover = None
    if crossover_k is not None:
        length_scale, length_unit = axis_length_unit(2.0 * math.pi / float(k.max()))
        crossover = (f"{crossover_k * length_scale:.3g} rad/{length_unit}",
                     f"{2.0 * math.pi / crossover_k / length_scale:.3g} {length_unit}")
    leaky_peaks = _leaky_document(peaks, above, residuals.halfwidth_Hz,
                                  peak_status(len(peaks), flagged, residuals.halfwidth_Hz))
    bare_path = job.fit_dir / BARE_FIT_FILE
    bare = (json.loads(bare_path.read_text(encoding="utf-8"))
            if has_layers(scene.monolayer) and bare_path.is_file() else None)
    panel = trace_panel(scene, peaks)
    if panel.figure is not None:
        figures[TRACE_FIGURE] = panel.figure
    blocks = _scene_blocks(job, scene, result, rms, len(finite), zoomed=zoomed,
                           crossover=crossover, bare=bare, leaky_peaks=leaky_peaks,
                           trace=panel, leaky=leaky is not None)
    documents = {LEAKY_PEAKS_FILE: leaky_peaks} if leaky_peaks["peaks"] else {}
    if panel.figure is not None:
        documents[TRACE_FILE] = panel.document
    return figures, blocks, documents


#: The page's table of leaky peaks is read from this file, next to the page.
LEAKY_PEAKS_FILE = "leaky_peaks.json"


#: A peak's one status on the page, from the likelihood's assignment (docs/reports.md).
OUTLIER, LEAKY_BRANCH, BOUND_BRANCH = "outlier", "leaky branch", "bound branch"


def peak_status(n_peaks: int, flagged: Sequence[int], halfwidth_Hz: np.ndarray) -> list[str]:
    """Each peak's one status: :data:`OUTLIER` where the fit flags it (posterior outlier
    probability above 0.5: the likelihood's outlier term, not a branch, explains it), else
    the kind of its most probable branch at the posterior median: :data:`LEAKY_BRANCH` where
    that branch has Im f > 0, :data:`BOUND_BRANCH` where Im f = 0 (or the branch is missing).

    Parameters
    ----------
    n_peaks : int
    flagged : sequence of int
        0-based indices of the flagged peaks.
    halfwidth_Hz : ndarray, shape (n_peaks,)
        Im f (Hz) of each peak's most probable branch (NaN where there is none).
    """
    halfwidth_Hz = np.asarray(halfwidth_Hz, dtype=float)
    out = set(int(i) for i in flagged)
    return [OUTLIER if i in out else
            LEAKY_BRANCH if np.isfinite(halfwidth_Hz[i]) and halfwidth_Hz[i] > 0 else
            BOUND_BRANCH for i in range(n_peaks)]


def _leaky_document(peaks: Peaks, above: np.ndarray, halfwidth_Hz: np.ndarray,
                    status: Sequence[str]) -> dict:
    """The peaks above the shear line, with their status (:func:`peak_status`), the measured
    FWHM (None where the peaks file has none) and the model's 2 Im f of the most probable
    branch at the posterior median (None for an outlier: no branch explains it): the source
    of the page's table."""
    def optional(column, i):
        return None if column is None or not math.isfinite(column[i]) else float(column[i])

    rows = []
    for i in np.flatnonzero(above):
        model = float(2.0 * halfwidth_Hz[i])
        explained = status[i] != OUTLIER and math.isfinite(model)
        rows.append({"row": int(i) + 1, "k_rad_per_m": float(peaks.k_rad_per_m[i]),
                     "f_Hz": float(peaks.f_Hz[i]), "sigma_Hz": optional(peaks.sigma_Hz, i),
                     "fwhm_Hz": optional(peaks.fwhm_Hz, i),
                     "fwhm_sigma_Hz": optional(peaks.fwhm_sigma_Hz, i),
                     "status": status[i],
                     "model_fwhm_Hz": model if explained else None})
    return {"what": "peaks above the shear line c_T k, each with its status (outlier, leaky "
                    "branch or bound branch) and the measured and model FWHM",
            "peaks": rows}


def _film_blocks(scene: Scene, result: dict, bare: dict) -> list:
    """The section on a fit that ignores the substrate's films: each parameter's shift of
    the median from the truth in posterior spreads, with and without the films."""
    source = f"{FIT_DIR}/{BARE_FIT_FILE}"
    layers = [layer for layer in scene.monolayer.layers if layer.thickness > 0]
    stack = ", ".join(f"{1e9 * layer.thickness:.4g} nm" for layer in layers)
    kept = result.get("substrate_layers", {}).get("in_fit", True)
    blocks = [Heading("Ignoring the film")]
    blocks.append(Paragraph((
        f"The substrate carries {len(layers)} film{'s' if len(layers) > 1 else ''} "
        f"({stack}, top first); the fit above {'includes' if kept else 'drops'} "
        f"{'them' if len(layers) > 1 else 'it'} (see the model choice). Here the same peaks "
        "are fitted again on the bare half-space (the films taken out of the substrate's "
        "stiffness; the same model, parameterisation and contact springs), in ",
        Code(source), ". Shift: the posterior median minus the truth, in units of the "
        "posterior spread (half the central 68% width) of that fit; |shift| > 2 is a bias "
        "the intervals do not cover.")))
    rows = []
    for i, row in enumerate(bare.get("film_bias", [])):
        def cell(*parts, i=i, **rounding):
            return _number(bare, "film_bias", i, *parts, source=source, **rounding)
        spread = row["with"]["spread"]
        rows.append([row["name"], cell("truth", uncertainty=spread),
                     cell("with", "median", uncertainty=spread),
                     cell("with", "shift_sd", decimals=1), row["with"]["covered95"],
                     cell("without", "median", uncertainty=row["without"]["spread"]),
                     cell("without", "shift_sd", decimals=1), row["without"]["covered95"]])
    blocks.append(Table(
        ["parameter", "truth", "median, with the film", "shift (sd), with",
         "truth in 95%, with", "median, without the film", "shift (sd), without",
         "truth in 95%, without"], rows, name="film_bias",
        caption="Each parameter's posterior median and its shift from the truth in "
                "posterior spreads, in the fit with the films (the page above) and in the "
                "fit on the bare half-space."))
    blocks.append(Table(
        ["fit", "model", "max ln L (least squares)"],
        [["with the film", result["model"],
          _number(result, "least_squares", "log_likelihood", source=f"{FIT_DIR}/result.json",
                  decimals=CRITERION_DECIMALS)],
         ["without the film", bare["model"],
          _number(bare, "least_squares", "log_likelihood", source=source,
                  decimals=CRITERION_DECIMALS)]], name="film_likelihood",
        caption="How well each fit explains the peaks: the log-likelihood at the "
                "least-squares optimum."))
    return blocks


def _scene_blocks(job: SceneJob, scene: Scene, result: dict, rms: float, n_inliers: int, *,
                  zoomed: bool = False, crossover: tuple[str, str] | None = None,
                  bare: dict | None = None, leaky_peaks: dict | None = None,
                  trace: TracePanel | None = None, leaky: bool = False):
    """The scene page, section by section."""
    blocks = _summary_blocks(job, result)
    blocks += _verdict_blocks(result)
    blocks += _figure_blocks(zoomed, crossover, leaky=leaky)
    if trace is not None:
        blocks += _trace_blocks(trace)
    blocks += _parameter_blocks(result)
    blocks += _residual_blocks(result, rms, n_inliers, leaky_peaks)
    blocks += _model_choice_blocks(result)
    if bare is not None:
        blocks += _film_blocks(scene, result, bare)
    blocks += _diagnostic_blocks(result)
    blocks += _provenance_blocks(result)
    return blocks


def _summary_blocks(job: SceneJob, result: dict) -> list:
    """What the page was made from, and a warning when the posterior did not converge."""
    diagnostics = result["diagnostics"]
    blocks = []
    description = scene_description(job.scene_path)
    summary = ("Scene file ", Code(display_path(job.scene_path)), ", peaks ",
               Code(display_path(job.peaks_path)),
               (f" ({result['peaks']['n_peaks']} peaks, {result['peaks']['n_labelled']} with "
                f"a branch label). Model {result['model']}, {result['parameterisation']} "
                f"parameterisation, seed {result['seed']}. Fit files in "), Code(f"{FIT_DIR}/"),
               " (", Code("result.json"), ", ", Code("chain.h5"), ", ", Code("corner.png"),
               ").")
    blocks.append(Paragraph(((description + "\n\n",) if description else ()) + summary))
    if not diagnostics["converged"]:
        blocks.append(Paragraph(f"WARNING: the posterior did not converge: "
                                f"{diagnostics['message']}. The intervals below are those of "
                                "a chain too short to trust."))
    return blocks


#: The held-fixed groups of result.json's ``held_fixed``, as the page names them.
_HELD_GROUPS = (("sphere", "sphere"), ("substrate", "substrate (half-space)"),
                ("monolayer", "monolayer"))


def _verdict_blocks(result: dict) -> list:
    """The fit's verdict (result.json's ``verdict``: peaks explained and flagged, parameters
    constrained, the goodness of fit) and the quantities held fixed beside the intervals
    (``held_fixed``: the intervals below hold only as far as these are exact)."""
    source = f"{FIT_DIR}/result.json"
    blocks = []
    verdict = result.get("verdict")
    if verdict is not None:
        blocks.append(Heading("Verdict"))
        blocks.append(Paragraph(f"The fit's verdict is {verdict['status']}: "
                                f"{verdict['message'].split(': ', 1)[-1]}."))
    held = result.get("held_fixed")
    if held:
        rows = [[f"{label}: {key}", _number(result, "held_fixed", group, key, source=source)]
                for group, label in _HELD_GROUPS
                for key, value in held.get(group, {}).items()
                if isinstance(value, (int, float)) and not isinstance(value, bool)]
        rows += [[f"film {i + 1} (from the top): {key}",
                  _number(result, "held_fixed", "films", i, key, source=source)]
                 for i, film in enumerate(held.get("films", ())) for key in film]
        blocks.append(Table(["held fixed", "value"], rows, name="held_fixed"))
        blocks.append(Paragraph(
            "Held fixed: the sphere, substrate and film properties above are taken as exact; "
            "the intervals below do not include their uncertainty."))
    return blocks


def _figure_blocks(zoomed: bool, crossover: tuple[str, str] | None, *,
                   leaky: bool = False) -> list:
    """The dispersion and branch-character figures with their captions."""
    blocks = []
    blocks.append(Heading("Dispersion"))
    blocks.append(Figure("dispersion.png", alt="dispersion", caption=(
        ("Left: all peaks; right: the resonance region (framed in red on the left) enlarged, "
         "where the Rayleigh-like branch crosses the contact resonances and the branches "
         "repel (avoided crossings). " if zoomed else "")
        + "Peaks (1-sigma error bars) over the branches at the posterior median, coloured by "
        "the probe's visibility weight (dotted: below the detection threshold); grey: the "
        f"{BAND_LEVEL:.0%} posterior-predictive band ({N_BAND_DRAWS} posterior draws with the "
        "peaks' noise; at this scale often narrower than the lines: the residuals below show "
        "it); dashed red: the contact resonances at the posterior median; grey "
        "lines: the substrate's Rayleigh (c_R k) and shear (c_T k) lines. Top axis: the "
        "wavelength 2\u03c0/k."
        + (" Dashed vertical line: the stitched model's crossover k_c (see the branch "
           "character below)." if crossover is not None and zoomed else "")
        + (" Purple: the leaky branches, a line at Re f in a band Re f \u00b1 Im f (the "
           "half width at half maximum), drawn only between wavenumbers where the solver "
           "finds the pole; an open purple circle marks where a pole's track starts or stops "
           "inside the figure (the pole is not found beyond it: it leaves the sheet "
           "searched, or merges into a bound branch at the shear line c_T k); a band "
           "narrowing to a line is a pole turning into a bound branch." if leaky else ""))))
    blocks.append(Heading("Branch character"))
    blocks.append(Figure("modes.png", alt="branch character", caption=(
        "Mode amplitudes along each branch at the posterior median: substrate surface "
        "u0 (horizontal), w0 (vertical), sphere Q (horizontal), Z (vertical), R theta "
        "(rotation), normalised to unit sum of squares; the vertical ones are i times the "
        "value shown. A mode's overall sign is arbitrary and kept continuous along the "
        "branch; grey stretches are not seen by the probe."
        + ("" if crossover is None else
           f" Dashed vertical line: the stitched model's crossover, k_c = {crossover[0]} "
           f"(wavelength {crossover[1]}). Below k_c the branches are the elastic effective "
           "medium's (elastic-full); from k_c on, the sphere-like branches are the "
           "rigid-base discrete lattice's, which is right where the lattice's discreteness "
           "matters and the substrate hardly moves. The two descriptions agree best at k_c "
           "but not exactly, so the amplitudes step there: the step is the switch of "
           "model, not physics."))))
    return blocks


def _trace_blocks(panel: TracePanel) -> list:
    """One trace of the dataset and its spectrum, with the extracted lines marked (numbers
    read from :data:`~monofit.reporting.trace_panel.TRACE_FILE`); or the sentence why
    there is none."""
    blocks = [Heading("Trace and spectrum")]
    if panel.figure is None:
        blocks.append(Paragraph(panel.reason))
        return blocks
    document = panel.document

    def cell(*parts, **rounding):
        return _number(document, *parts, source=TRACE_FILE, **rounding)

    blocks.append(Figure(TRACE_FIGURE, alt="trace and spectrum", caption=(
        "One simulated trace of the dataset, regenerated from the scene and the peaks' seed "
        "(bit for bit the dataset's; extracted again it gives the peaks file's lines), at "
        "the grating period with the most extracted lines. Top: the signal (thermal-grating "
        "background plus the acoustic lines, white noise), the extraction's fitted model "
        "(background plus damped sinusoids, dashed red) over the fitted span; the first "
        "shear-wave transits after the pump (shaded) are not fitted. Bottom: the spectrum "
        "the extraction detects lines in (the initial background removed, Hann window, "
        "zero-padded), its detection threshold dotted; broad red lines: the extracted "
        "lines; dashed blue: the true bound branches at this k (a red line without one is "
        "not on a bound branch: a leaky or bulk arrival).")))
    length = (["grating period (m)", cell("wavelength_m", digits=4)]
              if document["wavelength_m"] is not None else
              ["k (rad/m)", cell("k_rad_per_m", digits=6)])
    blocks.append(Table(["trace", "value"], [
        length, ["seed", cell("seed")], ["SNR", cell("snr", digits=3)],
        ["fitted from (s)", cell("start_s", digits=3)],
        ["record (s)", cell("record_s", digits=3)],
        ["sampling interval (s)", cell("sampling_interval_s", digits=3)],
        ["lines extracted", cell("n_lines")],
        ["candidate lines below the criterion", cell("n_rejected")]], name="trace"))
    rows = []
    for i, line in enumerate(document["lines"]):
        rounding = {"uncertainty": line["sigma_Hz"]} if line["sigma_Hz"] else {"digits": 6}
        rows.append([
            cell("lines", i, "row"), cell("lines", i, "f_Hz", **rounding),
            cell("lines", i, "sigma_Hz", digits=2),
            cell("lines", i, "nearest_branch_Hz", **rounding),
            cell("lines", i, "pull", decimals=1)])
    blocks.append(Table(
        ["data row", "f (Hz)", "sigma (Hz)", "nearest true branch (Hz)",
         "(f - branch) / sigma"], rows, name="trace_lines",
        caption="The lines of this trace: the peaks file's rows at this period, and the true "
                "bound branch nearest each (both rounded by the line's sigma; the last column "
                "the distance in sigmas)."))
    return blocks


def _parameter_blocks(result: dict) -> list:
    """The parameter table (rounded by uncertainty), priors, held values and the corner plot."""
    source = f"{FIT_DIR}/result.json"
    parameters = result["parameters"]
    blocks = []
    blocks.append(Heading("Parameters"))
    rows = []
    for name, entry in parameters.items():
        info = PARAMETER_TABLE[name]
        spread = posterior_spread(entry)
        lsq_error = entry.get("lsq_stderr")
        lsq_rounding = {"uncertainty": lsq_error} if lsq_error else {"uncertainty": spread}

        def cell(key, name=name, **rounding):
            return _number(result, "parameters", name, key, source=source, **rounding)

        cells = [name + (" (derived)" if entry.get("derived") else ""), info.description,
                 _unit_text(info.unit)]
        cells.append(cell("truth", uncertainty=spread) if "truth" in entry else "\u2014")
        cells += [cell("lsq", **lsq_rounding), cell("lsq_stderr", digits=2)]
        cells += [cell(key, uncertainty=spread)
                  for key in ("median", "q16", "q84", "q02.5", "q97.5")]
        cells += [_covered(entry, "q16", "q84"), _covered(entry, "q02.5", "q97.5"),
                  cell("constrained")]
        rows.append(cells)
    blocks.append(Table(
        ["parameter", "what", "unit", "truth", "least squares", "lsq std. error",
         "posterior median", "16%", "84%", "2.5%", "97.5%", "truth in 68%", "truth in 95%",
         "constrained"], rows, name="parameters",
        caption="Values in the unit of each row, rounded by their uncertainty: the least "
                "squares to the second significant digit of its standard error, the truth "
                "and the posterior columns to that of half the posterior's 68% width. 68% "
                "and 95% are the posterior's central intervals [16%, 84%] and [2.5%, 97.5%]; "
                "constrained: the posterior's 68% width is below half the prior's. Derived "
                "parameters follow from the free ones and are not counted in the index's "
                "coverage."))
    priors = [[name, entry["prior"]] for name, entry in parameters.items() if "prior" in entry]
    if priors:
        blocks.append(Table(["parameter", "prior"], priors, name="priors"))
    if result.get("fixed"):
        blocks.append(Table(["held parameter", "value"],
                            [[name, _number(result, "fixed", name, source=source)]
                             for name in result["fixed"]], name="fixed"))
    has_truth = any(entry.get("truth") is not None for entry in parameters.values())
    blocks.append(Figure(f"{FIT_DIR}/corner.png", alt="corner plot", caption=(
        "Posterior (corner plot): 2.5%, 50% and 97.5% quantiles dashed, "
        + ("the truth in blue, " if has_truth else "")
        + "the least-squares optimum in orange. Tick labels are the values themselves (no "
          "offset); panel titles: median and the distances to the 16% and 84% quantiles.")))
    return blocks


def _residual_blocks(result: dict, rms: float, n_inliers: int,
                     leaky_peaks: dict | None) -> list:
    """The residual figure, the flagged peaks and the leaky peaks."""
    source = f"{FIT_DIR}/result.json"
    blocks = []
    blocks.append(Heading("Residuals"))
    blocks.append(Figure("residuals.png", alt="residuals", caption=(
        "Residual of each peak from its most probable branch at the posterior median, in "
        "units of its width (sigma and jitter), against k; grey bars: the 95% "
        "posterior-predictive range of each residual; red crosses: peaks flagged as "
        f"outliers (posterior outlier probability > 0.5). RMS over the {n_inliers} other "
        f"peaks: {rms:.3g}.")))
    flagged = result["peaks"]["flagged"]
    if flagged:
        blocks.append(Table(
            ["data row", "k (rad/m)", "f (Hz)", "outlier probability"],
            [[_number(result, "peaks", "flagged", i, key, source=source,
                      digits=PROBABILITY_DIGITS if key == "outlier_probability" else None)
              for key in ("row", "k_rad_per_m", "f_Hz", "outlier_probability")]
             for i in range(len(flagged))], name="flagged",
            caption="Peaks no branch explains; none is dropped from the fit."))
    else:
        blocks.append(Paragraph("No peak is flagged as an outlier."))
    if leaky_peaks and leaky_peaks["peaks"]:
        blocks.append(_leaky_table(leaky_peaks))
    return blocks


def _model_choice_blocks(result: dict) -> list:
    """Why this model and this parameterisation (the comparison table)."""
    source = f"{FIT_DIR}/result.json"
    blocks = []
    blocks.append(Heading("Model choice"))
    blocks.append(Paragraph(f"Model: {result['model']}. Why: {result['model_choice']}"))
    comparison = result.get("parameterisation_comparison")
    text = f"Parameterisation: {result['parameterisation']}."
    if isinstance(comparison, dict):
        text += (f" Chosen among {len(comparison.get('rows', []))} candidates: "
                 f"{comparison.get('chosen', '')}, by {comparison.get('decided_by', '')}: "
                 f"{comparison.get('reason', '')}. Criterion: {comparison.get('criterion', '')}.")
    blocks.append(Paragraph(text))
    if isinstance(comparison, dict) and comparison.get("rows"):
        columns = [("n_free", "free parameters"), ("log_likelihood", "ln L"), ("aic", "AIC"),
                   ("bic", "BIC"), ("delta_bic", "dBIC"),
                   ("log_evidence_laplace", "ln Z (Laplace)")]
        if any(row.get("log_evidence_grid") is not None for row in comparison["rows"]):
            columns.append(("log_evidence_grid", "ln Z (grid)"))
        rows = []
        for i, row in enumerate(comparison["rows"]):
            cells = [row.get("candidate", ""), row.get("model") or "\u2014"]
            for key, _ in columns:
                cells.append(_number(result, "parameterisation_comparison", "rows", i, key,
                                     source=source, decimals=CRITERION_DECIMALS)
                             if key in row else "\u2014")
            cells.append("chosen" if row.get("chosen") else (row.get("error") or
                                                             row.get("evidence_note") or ""))
            rows.append(cells)
        blocks.append(Table(["candidate", "model"] + [label for _, label in columns] + [""],
                            rows, name="parameterisations",
                            caption="The least-squares comparison of the parameterisations "
                                    "(monofit.inference.param_choice); ln L, AIC, BIC and ln Z "
                                    "to 0.1 (a difference of 2 in BIC decides)."))
    return blocks


def _diagnostic_blocks(result: dict) -> list:
    """How the posterior was computed, its convergence, the sampler and the least squares."""
    source = f"{FIT_DIR}/result.json"
    diagnostics = result["diagnostics"]
    blocks = []
    blocks.append(Heading("Diagnostics"))
    if "method" in diagnostics:
        # how the posterior was computed (grid or emcee) and why, as result.json says
        blocks.append(Paragraph(f"Posterior: {diagnostics['method']} "
                                f"({diagnostics.get('method_reason') or 'no reason given'})."))
    blocks.append(Paragraph(f"Sampler: {diagnostics['message']}; moves: "
                            f"{diagnostics.get('moves', '')}."))
    blocks.append(Table(
        ["parameter", "autocorrelation time (steps)", "ESS (bulk)", "split R-hat"],
        [[name, _number(result, "diagnostics", "autocorr_time", name, source=source, digits=3),
          _number(result, "diagnostics", "ess", name, source=source, decimals=0),
          _number(result, "diagnostics", "r_hat", name, source=source,
                  decimals=R_HAT_DECIMALS)]
         for name in diagnostics["autocorr_time"]], name="convergence"))
    sampler_keys = [key for key in (
        "converged", "n_walkers", "n_steps", "n_burn", "thin", "n_samples",
        "acceptance_fraction", "max_steps", "tau_factor", "tau_rtol", "check_every",
        "resumed_from_step", "n_likelihood_calls", "n_solver_failures") if key in diagnostics]
    blocks.append(Table(["sampler", "value"],
                        [[key, _number(result, "diagnostics", key, source=source,
                                       digits=PROBABILITY_DIGITS if key == "acceptance_fraction"
                                       else None)]
                         for key in sampler_keys], name="sampler"))
    least = result["least_squares"]
    lsq_keys = [key for key in ("log_likelihood", "success", "n_starts", "n_agreeing",
                                "n_calls") if key in least]
    blocks.append(Table(["least squares", "value"],
                        [[key, _number(result, "least_squares", key, source=source,
                                       decimals=CRITERION_DECIMALS)]
                         for key in lsq_keys], name="least_squares",
                        caption=f"Least squares: {least.get('message', '')}"))
    blocks.append(Preformatted(least.get("fit_report", "")))
    return blocks


def _provenance_blocks(result: dict) -> list:
    """Timings, versions and seed."""
    source = f"{FIT_DIR}/result.json"
    blocks = []
    blocks.append(Heading("Timings, versions and seed"))
    timing = result["timing_s"]
    stages = [key for key in _TIMING_STAGES if key in timing]
    calls = [key for key in timing if key not in stages and key != "total"]

    def seconds(key):
        return _number(result, "timing_s", key, source=source, digits=TIME_DIGITS)

    rows = [[_TIMING_NAMES.get(key, key), seconds(key)] for key in stages]
    if "total" in timing:
        rows.append(["total (wall clock of the whole fit)", seconds("total")])
    blocks.append(Table(["timing", "seconds"], rows, name="timing", caption=(
        "The stages of the fit. The least squares (lsq) is the chosen parameterisation's, "
        "one of the fits the parameterisation comparison makes, so it is part of that "
        "stage, not added to it; posterior: sampling (resumed steps excluded). The total "
        "is the comparison plus the posterior plus what neither holds (reading and "
        "checking the inputs, the model choice, building the result).")))
    if calls:
        blocks.append(Table(["one call", "seconds"],
                            [[_TIMING_NAMES.get(key, key), seconds(key)] for key in calls],
                            name="call_timing", caption=(
            "Single-call times, not parts of the total: forward_call, one likelihood call "
            "of one parameter set; likelihood_batch_call, of half the walkers.")))
    blocks.append(Table(["", "value"],
                        [["seed", _number(result, "seed", source=source)]]
                        + [[name, _number(result, "versions", name, source=source)]
                           for name in result["versions"]],
                        name="versions"))
    return blocks


#: The timing keys of result.json that are stages of the fit (the others, but the total, are
#: single-call times), in the order the page lists them, and their names there.
_TIMING_STAGES = ("parameterisation_comparison", "lsq", "posterior")
_TIMING_NAMES = {"parameterisation_comparison": "parameterisation comparison",
                 "lsq": "of which: least squares (lsq) of the chosen parameterisation",
                 "posterior": "posterior",
                 "forward_call": "forward_call", "likelihood_batch_call": "likelihood_batch_call"}


def _unit_text(unit: str) -> str:
    """A unit of the parameter table as a page shows it: powers as superscripts (J/m²),
    ``1`` for a dimensionless parameter."""
    return (unit or "1").replace("^2", "\u00b2").replace("^3", "\u00b3")


def _leaky_table(document: dict) -> Table:
    """The peaks above the shear line c_T k, each with its one status (:func:`peak_status`)
    and the measured and the model's line widths (read from :data:`LEAKY_PEAKS_FILE`)."""
    def cell(i, key, **rounding):
        return _number(document, "peaks", i, key, source=LEAKY_PEAKS_FILE, **rounding)

    rows = []
    for i, peak in enumerate(document["peaks"]):
        fwhm_rounding = ({"uncertainty": peak["fwhm_sigma_Hz"]} if peak["fwhm_sigma_Hz"]
                         else {"digits": 3})
        rows.append([cell(i, "row"), cell(i, "k_rad_per_m", digits=6),
                     cell(i, "f_Hz", **({"uncertainty": peak["sigma_Hz"]} if peak["sigma_Hz"]
                                        else {"digits": 6})),
                     peak.get("status", "\u2014"),
                     cell(i, "fwhm_Hz", **fwhm_rounding), cell(i, "model_fwhm_Hz", digits=3)])
    counts = {name: sum(peak.get("status") == name for peak in document["peaks"])
              for name in (LEAKY_BRANCH, BOUND_BRANCH, OUTLIER)}
    return Table(
        ["data row", "k (rad/m)", "f (Hz)", "status", "measured FWHM (Hz)",
         "model FWHM 2 Im f (Hz)"],
        rows, name="leaky",
        caption=(f"Peaks above the shear line: {len(rows)} peaks lie above c_T k, where the "
                 "modes radiate into the substrate. Each has one status, the likelihood's "
                 f"assignment at the posterior median: {counts[LEAKY_BRANCH]} on a leaky "
                 "branch (purple bands in the dispersion figure: Re f \u00b1 Im f), "
                 f"{counts[BOUND_BRANCH]} on a bound branch (model FWHM 0 on loss-free "
                 f"contacts), {counts[OUTLIER]} outliers (flagged above: no branch explains "
                 "them, so no model FWHM). Frequencies rounded by their sigma, measured "
                 "widths by theirs; model FWHM of each peak's most probable branch."))


#: The command a page says made it, unless told otherwise.
REPORT_COMMAND = "monofit report"
#: The vector copy written beside each PNG of a page (and linked under the figure).
PAGE_VECTOR_FORMAT = "svg"


def _with_vector_links(blocks: list, figures: dict, vector: str) -> list:
    """`blocks` with, after each figure of `figures`, a line linking its vector copy."""
    out = []
    for block in blocks:
        out.append(block)
        if isinstance(block, Figure) and block.path in figures:
            copy = str(Path(block.path).with_suffix(f".{vector}"))
            out.append(Paragraph((f"Vector graphics ({vector.upper()}): ",
                                  Link(copy, copy), ".")))
    return out


def write_scene_report(job: SceneJob, *, command: str = REPORT_COMMAND,
                       dpi: int = FIGURE_DPI, vector: str | None = PAGE_VECTOR_FORMAT) -> dict:
    """Write ``job.out_dir``'s page (HTML, Markdown, figures); returns its result.json.
    `command`: the command the page says made it; `dpi`: the PNGs' resolution; `vector`:
    the format of the vector copy beside each PNG (``svg``, ``pdf``; None for none)."""
    result = json.loads((job.fit_dir / "result.json").read_text(encoding="utf-8"))
    figures, blocks, documents = scene_page(job, result)
    if vector is not None:
        blocks = _with_vector_links(blocks, figures, vector)
    blocks.append(Paragraph(("Made by ", Code(command), ".")))
    for name, figure in figures.items():
        write_figure(figure, _target(job.out_dir, name, job), dpi=dpi,
                     formats=("png", vector) if vector else None)
    for name, document in documents.items():
        write_json(_target(job.out_dir, name, job), document)
    for name in (TRACE_FIGURE, TRACE_FILE):  # a trace panel the page no longer shows
        if name not in figures and name not in documents:
            _target(job.out_dir, name, job).unlink(missing_ok=True)
    title = f"monofit report: {job.name}"
    write_text(_target(job.out_dir, PAGE_HTML, job), to_html(title, blocks))
    write_text(_target(job.out_dir, PAGE_MARKDOWN, job), to_markdown(title, blocks))
    return result


# --------------------------------------------------------------------------- the index


def write_index(reports_dir: str | Path = REPORTS_DIR, *,
                command: str = REPORT_COMMAND) -> list[str]:
    """Write ``reports/index.html`` and ``README.md``: every scene report (a folder with
    ``fit/result.json``) and every calibration study (``calibration/*/summary.json``);
    `command`: the command the index says made it (``monofit report`` or ``monofit demo``).

    Returns the scene names listed.
    """
    reports_dir = Path(reports_dir)
    rows, names = [], []
    for path in sorted(reports_dir.glob(f"*/{FIT_DIR}/result.json")):
        name = path.parent.parent.name
        result = json.loads(path.read_text(encoding="utf-8"))
        source = f"{name}/{FIT_DIR}/result.json"
        names.append(name)
        parameters = result["parameters"]
        in68, counted = truth_coverage(parameters, "q16", "q84")
        in95, _ = truth_coverage(parameters, "q02.5", "q97.5")
        d = result["diagnostics"]
        worst_rhat = max(d["r_hat"], key=d["r_hat"].get)
        worst_ess = min(d["ess"], key=d["ess"].get)
        headline = "K_N_N_per_m" if "K_N_N_per_m" in parameters else next(iter(parameters))
        spread = posterior_spread(parameters[headline])
        rows.append([
            Link(str(result.get("scene") or name), f"{name}/{PAGE_HTML}"), result["model"],
            result["parameterisation"],
            _number(result, "peaks", "n_peaks", source=source),
            _number(result, "parameters", headline, "median", source=source,
                    uncertainty=spread),
            _number(result, "parameters", headline, "truth", source=source,
                    uncertainty=spread)
            if parameters[headline].get("truth") is not None else "\u2014",
            f"{in68}/{counted}" if counted else "\u2014",
            f"{in95}/{counted}" if counted else "\u2014",
            _number(result, "diagnostics", "converged", source=source),
            _number(result, "diagnostics", "r_hat", worst_rhat, source=source,
                    decimals=R_HAT_DECIMALS),
            _number(result, "diagnostics", "ess", worst_ess, source=source, decimals=0),
            ", ".join(f"row {peak['row']}" for peak in result["peaks"]["flagged"]) or "none",
            _number(result, "timing_s", "total", source=source, digits=TIME_DIGITS),
        ])
    blocks = [Paragraph((
        "Generated by ", Code(command), *((" (every benchmark scene; ",
        Code("monofit report SCENE.toml"), " for some)") if command == REPORT_COMMAND else ()),
        (". Each scene's page shows the dispersion with the fitted branches and "
            "a posterior-predictive band, the branch character, the corner plot, the "
            "parameter table, diagnostics and residuals; its fit ("), Code("result.json"),
        ", ", Code("chain.h5"), ") is in its ", Code("fit/"), " folder.")),
        Heading("Scenes"),
        Table(["scene", "model", "parameterisation", "peaks", "K_N median (N/m)",
               "K_N truth (N/m)", "truth in 68%", "truth in 95%", "converged", "max R-hat",
               "min ESS", "flagged peaks", "fit time (s)"], rows, name="scenes",
              caption="K_N: the sphere-substrate normal contact stiffness (the first "
                      "parameter where a scene has no K_N), rounded by half its posterior 68% "
                      "width. Truth in 68% / 95%: free parameters whose central posterior "
                      "interval covers the truth (derived ones, such as the springs of one "
                      "work of adhesion, are not counted again).")]
    studies = []
    for path in sorted(reports_dir.glob(f"{CALIBRATION_DIR}/*/summary.json")):
        summary = json.loads(path.read_text(encoding="utf-8"))
        source = f"{CALIBRATION_DIR}/{path.parent.name}/summary.json"
        studies.append([Link(path.parent.name, f"{CALIBRATION_DIR}/{path.parent.name}/"
                                               f"{PAGE_HTML}"),
                        _number(summary, "n_fits", source=source),
                        _number(summary, "n_failed", source=source),
                        _number(summary, "calibrated", source=source), summary["verdict"]])
    if studies:
        blocks += [Heading("Calibration studies"),
                   Table(["scene", "fits", "failed", "calibrated", "verdict"], studies,
                         name="calibration")]
    others = [p.name for p in sorted(reports_dir.iterdir()) if p.is_dir()
              and p.name not in names and p.name != CALIBRATION_DIR] if reports_dir.is_dir() else []
    if others:
        parts: list = ["Other folders here: "]
        for i, other in enumerate(others):
            parts += [", " if i else "", Code(f"{other}/")]
        parts += [" (peaks: the benchmark datasets' figures; bench: ", Code("monofit bench"),
                  ")."]
        blocks.append(Paragraph(parts))
    title = "monofit reports"
    write_text(reports_dir / PAGE_HTML, to_html(title, blocks))
    write_text(reports_dir / PAGE_MARKDOWN, to_markdown(title, blocks))
    return names


def generate_reports(scene_paths: Sequence[str | Path] | None = None, *,
                     reports_dir: str | Path = REPORTS_DIR, peaks_dir: str | Path = PEAKS_DIR,
                     seed: int | None = None,
                     max_steps: int | None = None, refit: bool = False,
                     scheduler: str | None = None, n_workers: int = 2, client=None,
                     echo: Echo = _quiet, command: str = REPORT_COMMAND,
                     dpi: int = FIGURE_DPI) -> list[tuple[SceneJob, str, str]]:
    """``monofit report``: fit (or reuse), write every scene's page and the index;
    `command` is the command the pages say made them (``monofit demo`` for the demo),
    `dpi` the resolution of their PNGs (each has an SVG copy beside it).

    Returns the failed fits, as :func:`fit_scenes` (their pages are not written).
    """
    jobs = scene_jobs(scene_paths, reports_dir=reports_dir, peaks_dir=peaks_dir, seed=seed,
                      max_steps=max_steps)
    failures = fit_scenes(jobs, refit=refit, scheduler=scheduler, n_workers=n_workers,
                          client=client, echo=echo)
    failed = {job.name for job, _, _ in failures}
    for job in jobs:
        if job.name in failed:
            continue
        clock = time.perf_counter()
        write_scene_report(job, command=command, dpi=dpi)
        echo(f"{job.name}: report written to {job.out_dir / PAGE_HTML} and {PAGE_MARKDOWN} "
             f"({time.perf_counter() - clock:.1f} s)")
    write_index(reports_dir, command=command)
    echo(f"index: {Path(reports_dir) / PAGE_HTML}")
    return failures


# --------------------------------------------------------------------------- calibration

#: Rounding of the coverage table's columns: the fractions by their binomial standard error.
_BY_STDERR = ("fraction", "ci95_low", "ci95_high")
_CALIBRATION_ROUNDING = {"stderr": {"digits": 2}, "nominal_sd": {"digits": 2},
                         "p_value": {"digits": PROBABILITY_DIGITS}}


def write_calibration_report(summary, study: dict, out_dir: str | Path, batch=None) -> None:
    """Write a calibration study's page: ``summary.json``, figures, ``index.html``,
    ``README.md`` (:mod:`monofit.studies.calibration`)."""
    from ..studies.calibration import (
        LEVELS,
        TABLE_FILE,
        rank_bin_edges,
        rank_bin_probability,
    )
    from .calibration_plots import (
        plot_coverage,
        plot_pp,
        plot_rank_histogram,
        plot_recovery,
    )

    out_dir = Path(out_dir)
    document = summary.as_dict()
    write_json(out_dir / "summary.json", document)
    names = summary.names
    levels = [level for level, _, _, _ in LEVELS]
    by = {(c.name, c.level): c for c in summary.coverage}
    fraction = np.array([[by[n, lv].fraction for lv in levels] for n in names])
    stderr = np.array([[by[n, lv].stderr for lv in levels] for n in names])
    nominal_sd = np.array([[by[n, lv].nominal_sd for lv in levels] for n in names])
    title = f"{summary.scene}: {summary.n_fits} fits"
    figures = {
        "coverage.png": plot_coverage(names, levels, fraction, stderr, nominal_sd,
                                      title=f"{title}: interval coverage"),
        "pp.png": plot_pp(summary.cdf, title=f"{title}: P-P plot"),
        "ranks.png": plot_rank_histogram(
            summary.ranks, rank_bin_edges(summary.n_draws, summary.n_bins),
            rank_bin_probability(summary.n_draws, summary.n_bins),
            title=f"{title}: rank of the truth among {summary.n_draws} posterior draws"),
        "recovery.png": plot_recovery(summary.truth, summary.median, summary.q16, summary.q84,
                                      title=f"{title}: posterior against truth"),
    }
    for name, figure in figures.items():
        write_figure(figure, out_dir / name, formats=("png", PAGE_VECTOR_FORMAT))

    source = "summary.json"
    settings = study["settings"]
    blocks = [
        Paragraph((
            f"Simulation-based calibration of the posterior for scene {study['scene']} (",
            Code(study["scene_file"]), (
                "). For each fit i the true parameters are drawn from the fit's own prior "
                f"({study['parameterisation']} parameterisation), peaks are simulated from "
                "them as "), Code("monofit synth"), (
            " does for the scene (its wavenumbers, "
            "noise, detection threshold, drops and outliers), and the peaks are fitted "
            f"(least squares, then emcee with {settings['n_walkers']} walkers, at most "
            f"{settings['max_steps']} steps). The truth is covered by a calibrated "
            "posterior's 68% (95%) central interval in 68% (95%) of the fits, and its rank "
            f"among {settings['n_draws']} posterior draws is uniform. Fit i's seed is "
            f"SeedSequence([{study['study_seed']}, i]); the table "), Code(TABLE_FILE),
            " has one row per fit, written as it finished (the study resumes from it).")),
        Heading("Verdict"),
        Paragraph(summary.verdict() + (
            " Criterion: |coverage - nominal| <= 2 sqrt(nominal (1 - nominal) / n); the "
            f"exact binomial p-values below test the same, with {len(summary.coverage)} "
            "tests at once (one of them below 0.05 by chance is not unusual).")),
        Heading("Coverage"),
        Table(["parameter", "interval", "fits", "covering", "coverage", "std. error",
               "nominal", "nominal sd", "95% CI low", "95% CI high", "binomial p",
               "within binomial error"],
              [[c.name, f"{c.level:.0%}"] + [
                  _number(document, "coverage", c.name, f"{c.level:.2f}", key, source=source,
                          **_CALIBRATION_ROUNDING.get(key, {}) or (
                              {"uncertainty": c.stderr} if key in _BY_STDERR else {}))
                  for key in ("n", "k", "fraction", "stderr", "nominal", "nominal_sd",
                              "ci95_low", "ci95_high", "p_value", "within_binomial_error")]
               for c in summary.coverage], name="coverage",
              caption="std. error: sqrt(c (1 - c) / n) of the observed coverage c; nominal "
                      "sd: sqrt(p (1 - p) / n) for a calibrated posterior; 95% CI: "
                      "Clopper-Pearson; binomial p: exact two-sided test of coverage = "
                      "nominal."),
        Figure("coverage.png", "Observed coverage (binomial standard errors) against nominal "
                               "(grey: +- 2 binomial sd of a calibrated posterior)."),
        Heading("Uniformity of the ranks"),
        Table(["parameter", "rank histogram chi-square p", "P-P Kolmogorov-Smirnov p"],
              [[name, _number(document, "rank_chi2_p_value", name, source=source,
                              digits=PROBABILITY_DIGITS),
                _number(document, "pp_ks_p_value", name, source=source,
                        digits=PROBABILITY_DIGITS)] for name in names],
              name="uniformity",
              caption=f"Rank histogram: {summary.n_bins} bins over the ranks 0 ... "
                      f"{summary.n_draws}, chi-square against uniform; P-P: the posterior "
                      "CDF at the truth against uniform."),
        Figure("pp.png", "P-P plot: fraction of fits whose posterior CDF at the truth is "
                         "below x, against x (grey: the 95% simultaneous DKW band)."),
        Figure("ranks.png", "Rank of the truth among the posterior draws (grey: the 95% "
                            "binomial range of each bin for uniform ranks)."),
        Figure("recovery.png", "Posterior median and 68% interval against the truth."),
        Heading("The study"),
        Table(["", "value"], [
            ["fits summarised", _number(document, "n_fits", source=source)],
            ["failed fits", _number(document, "n_failed", source=source)],
            ["not converged (kept)", _number(document, "n_unconverged", source=source)],
            ["fit wall time, total (s)", _number(document, "fit_wall_s_total",
                                                 source=source, digits=TIME_DIGITS)],
        ], name="study"),
        Table(["parameter", "prior (truth drawn from it)"],
              [[name, prior] for name, prior in study["parameters"].items()], name="priors"),
    ]
    if batch is not None:
        blocks.append(Paragraph(
            f"Last run: {batch.n_done} fits done, {batch.n_skipped} already in the table, "
            f"{batch.n_lost} lost, in {batch.wall_s:.0f} s."))
    if summary.failures:
        blocks.append(Table(["fit", "why it failed"],
                            [[_number(document, "failures", j, "index", source=source),
                              message] for j, (_, message) in enumerate(summary.failures)],
                            name="failures"))
    page = f"monofit calibration: {summary.scene}"
    write_text(out_dir / PAGE_HTML, to_html(page, blocks))
    write_text(out_dir / PAGE_MARKDOWN, to_markdown(page, blocks))
