"""``monofit fit``: peaks and a scene in; least squares, posterior and result out.

Data flow: scene file -> :class:`~pipeline.params.FitProblem` -> likelihood ->
least squares (:mod:`pipeline.fit`; for ``parameterisation = "auto"`` one per candidate,
compared by :mod:`pipeline.param_choice`) -> posterior of the chosen one
(:mod:`pipeline.posterior`) -> result (:mod:`pipeline.result`). :func:`run_fit` writes,
in the output directory, ``result.json`` (atomically), ``chain.h5`` (emcee's HDF5
backend, resumable) and ``corner.png`` (atomically).

Seeds. The seed is ``--seed``, else the scene's ``fit.seed``, else drawn from the
operating system's entropy and reported; it spawns one stream for the least-squares starts
and one for the sampler, so the same seed gives the same result (timings aside).
"""
from __future__ import annotations

import hashlib
import json
import logging
import math
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from models import MODELS

from .errors import InputError
from .fit import LeastSquaresResult, least_squares
from .likelihood import LogPosterior, PeakLikelihood
from .params import PARAMETER_TABLE, FitConfig, FitProblem, build_problem
from .peaks import Peaks, read_peaks
from .posterior import PosteriorResult, SamplerSettings, sample_posterior
from .posterior_plots import plot_corner
from .result import CONSTRAINED_RATIO, interval_summary, versions, write_figure, write_json
from .scene import Scene, load_scene

__all__ = ["FitOutcome", "LeastSquaresFit", "fit_least_squares", "fit_model", "run_fit"]

logger = logging.getLogger(__name__)

RESULT_FILE = "result.json"
CHAIN_FILE = "chain.h5"
CORNER_FILE = "corner.png"
#: Posterior draws the per-peak outlier probabilities are averaged over.
_PEAK_DRAWS = 256


@dataclass(frozen=True, eq=False)
class FitOutcome:
    """What :func:`run_fit` computed and wrote.

    Attributes
    ----------
    result : dict
        The content of ``result.json``.
    problem : FitProblem
    least_squares : LeastSquaresResult
    posterior : PosteriorResult
    out_dir : Path
    """

    result: dict
    problem: FitProblem
    least_squares: LeastSquaresResult
    posterior: PosteriorResult
    out_dir: Path


def _choice_sigma(scene: Scene, peaks: Peaks) -> np.ndarray:
    """The sigma the model choice compares discrepancies with: the peaks' own, else the
    scene's measurement sigma, else 1 % of the median peak frequency."""
    if peaks.sigma_Hz is not None:
        return np.asarray(peaks.sigma_Hz, float)
    if scene.measurement is not None:
        return np.full(len(peaks.f_Hz), scene.measurement.sigma_Hz)
    return np.full(len(peaks.f_Hz), 0.01 * float(np.median(peaks.f_Hz)))


def fit_model(scene: Scene, peaks: Peaks | None = None, requested: str | None = None,
              parameters: dict | None = None) -> tuple[str, str]:
    """The model a scene is fitted with, and why (``model_choice``).

    Parameters
    ----------
    scene : Scene
    peaks : Peaks, optional
        The peaks to fit. With them ``auto`` is the cheapest model of the ladder whose
        branches stay within 0.1 sigma of the most complete model's at every peak
        (:func:`pipeline.model_choice.choose_model`); without them, the most complete
        model that applies.
    requested : str, optional
        A model name overriding the scene's ``[model] name`` (``monofit fit --model``).
    parameters : dict, optional
        Parameter sets the data allow (springs, arrays), for the choice; default: a cloud
        around the scene's starting values.

    Raises
    ------
    InputError
        The model is one :func:`models.solve` cannot run.
    """
    from .model_choice import choose_model, most_complete_model

    name = requested or scene.model
    where = "--model" if requested else "scene [model] name"
    if name == "auto":
        if peaks is None:
            model = most_complete_model(scene.monolayer)
            return model, f"{where} = 'auto' without peaks: the most complete model, {model!r}"
        choice = choose_model(scene.monolayer, peaks.k_rad_per_m, peaks.f_Hz,
                              _choice_sigma(scene, peaks), parameters=parameters)
        return choice.model, f"{where} = 'auto': {choice.summary()}"
    if name not in MODELS:
        raise InputError(
            f"{scene.path if not requested else '--model'}: model {name!r} is not available "
            f"for fitting (available: {', '.join(MODELS)})"
        )
    return name, f"{where} = {name!r}"


def _springs_cloud(problem, lsq, n: int = 8) -> dict:
    """Springs at the least-squares optimum and n Latin-hypercube points within +-2 stderr
    (x/÷ 1.3 where a parameter has no standard error) in the sampling space."""
    rng = np.random.default_rng(0)
    stderr = np.where(np.isfinite(lsq.stderr_u), 2 * lsq.stderr_u, np.log(1.3))
    u = np.empty((n + 1, lsq.u.size))
    u[0] = lsq.u
    for j in range(lsq.u.size):
        grid = (rng.permutation(n) + rng.uniform(size=n)) / n
        u[1:, j] = lsq.u[j] + stderr[j] * (2 * grid - 1)
    u = np.clip(u, problem.u_lower, problem.u_upper)
    return problem.springs(problem.values(u))


@dataclass(frozen=True, eq=False)
class LeastSquaresFit:
    """The least-squares fit of a scene: the model, why, the problem and the optimum.

    Attributes
    ----------
    model : str
    model_choice : str
        The text of ``result.json``'s ``model_choice``.
    problem : FitProblem
    likelihood : PeakLikelihood
    lsq : LeastSquaresResult
    """

    model: str
    model_choice: str
    problem: FitProblem
    likelihood: PeakLikelihood
    lsq: LeastSquaresResult


def fit_least_squares(scene: Scene, peaks: Peaks, *, model: str | None = None,
                      seed=0, n_starts: int | None = None, n_candidates: int = 256,
                      verify: bool = True, start=None) -> LeastSquaresFit:
    """Choose the model and fit `scene`'s parameterisation to `peaks` by least squares.

    With ``auto`` the model is chosen from the peaks at the starting values, then
    re-checked over the region the least squares allows; if a more complete model is
    needed there, the fit is made again with it.

    Parameters
    ----------
    scene : Scene
        Its ``[fit]`` table gives the parameterisation (``auto``: the free springs, see
        :func:`pipeline.params.build_problem`).
    peaks : Peaks
    model : str, optional
        Overrides the scene's ``[model] name``.
    seed : int or numpy.random.SeedSequence
        Seed of the Latin-hypercube candidates (each least-squares run starts from it).
    n_starts : int, optional
        Nelder-Mead starts; default ``fit.n_starts``.
    n_candidates : int
        Latin-hypercube candidates.
    verify : bool
        The forward model's Wittrick-Williams root count (:func:`models.solve_batch`).
    start : Mapping of str to float, optional
        A second start (values in their units for the parameters they name, the scene's
        for the others, clipped to the bounds), e.g. the optimum of a nested simpler fit:
        a local search from it (Nelder-Mead on the exact likelihood) replaces the global
        one's optimum when it ends higher.

    Raises
    ------
    InputError, pipeline.errors.FitError, models.DispersionError
    """
    config = scene.fit or FitConfig()
    n_starts = config.n_starts if n_starts is None else n_starts
    auto = (model or scene.model) == "auto"
    model, model_choice = fit_model(scene, peaks, model)

    def run(name):
        problem = build_problem(scene, peaks, name)
        likelihood = PeakLikelihood(problem, peaks, verify=verify, visibility=_visibility(scene))
        lsq = least_squares(likelihood, np.random.default_rng(seed), n_starts=n_starts,
                            n_candidates=n_candidates)
        if start:
            start_u = problem.start_u
            for i, parameter in enumerate(problem.free):
                if parameter.name in start:
                    start_u[i] = np.clip(parameter.to_u(start[parameter.name]),
                                         *parameter.u_bounds)
            local = least_squares(likelihood, np.random.default_rng(seed), n_starts=1,
                                  n_candidates=0, schedule=(0.0, 0.0), start_u=start_u)
            if local.log_likelihood > lsq.log_likelihood:
                logger.info("least squares: the local search from the given start ends "
                            "higher (ln L %.6g against %.6g)", local.log_likelihood,
                            lsq.log_likelihood)
                lsq = local
        return problem, likelihood, lsq

    problem, likelihood, lsq = run(model)
    if auto:
        # Re-check the choice over the region the least squares allows; if a more complete
        # model is needed there, fit again with it.
        checked, why = fit_model(scene, peaks, None, _springs_cloud(problem, lsq))
        if checked != model:
            logger.info("model choice at the optimum: %s instead of %s", checked, model)
            model, model_choice = checked, why + f" (re-chosen at the least-squares optimum; " \
                f"the starting guess had given {model!r})"
            problem, likelihood, lsq = run(model)
    return LeastSquaresFit(model, model_choice, problem, likelihood, lsq)


def _visibility(scene: Scene) -> tuple[str, float]:
    """The probe's visibility rule and detection threshold (the scene's [measurement],
    default "vertical" and 0.1), for the likelihood's branch weights."""
    if scene.measurement is None:
        return "vertical", 0.1
    return scene.measurement.visibility, scene.measurement.detection_threshold


def run_fit(
    peaks: str | Path | Peaks,
    scene: str | Path | Scene,
    out_dir: str | Path,
    *,
    seed: int | None = None,
    max_steps: int | None = None,
    progress: bool | None = None,
    settings: SamplerSettings | None = None,
    n_candidates: int = 256,
    model: str | None = None,
    pool=None,
    parameterisation: str | None = None,
    verify: bool = True,
) -> FitOutcome:
    """Fit `peaks` with the model of `scene`; write the result files into `out_dir`.

    Parameters
    ----------
    peaks : path or Peaks
    scene : path or Scene
    out_dir : path
        Created if needed. A ``chain.h5`` of the same fit there is resumed.
    seed : int, optional
        Overrides the scene's ``fit.seed`` (module docstring).
    max_steps : int, optional
        Overrides the scene's ``fit.max_steps``.
    progress : bool, optional
        Progress bar; default when stderr is a terminal.
    settings : SamplerSettings, optional
        Sampler settings; ``n_walkers`` and ``max_steps`` default to the scene's.
    n_candidates : int
        Latin-hypercube candidates of the least-squares search.
    model : str, optional
        Fit with this model instead of the scene's (see :func:`fit_model`).
    pool : object with ``map``, optional
        Evaluate walkers over it instead of vectorised (:mod:`pipeline.posterior`).
    parameterisation : str, optional
        Overrides the scene's ``fit.parameterisation``: ``auto`` compares the candidates
        by least squares (:func:`pipeline.param_choice.compare_parameterisations`) and
        samples the chosen one; a name fits that one.
    verify : bool
        Check every forward solve's roots against the Wittrick-Williams count (default;
        ``False`` is faster and what ``monofit bench`` compares with).

    Returns
    -------
    FitOutcome

    Raises
    ------
    InputError
        Bad scene, peaks or options.
    pipeline.errors.FitError
        Least squares failed.
    models.DispersionError
        The forward model fails at the starting parameters.
    """
    clock = time.perf_counter()
    scene = scene if isinstance(scene, Scene) else load_scene(scene)
    peaks = peaks if isinstance(peaks, Peaks) else read_peaks(peaks)
    config = scene.fit or FitConfig()
    if seed is None:
        seed = config.seed
    if seed is None:
        seed = int(np.random.SeedSequence().generate_state(1)[0])
        logger.info("no seed given: drew seed %d", seed)
    if max_steps is not None and max_steps < 1:
        raise InputError(f"--max-steps must be positive, got {max_steps!r}")
    settings = settings or SamplerSettings(n_walkers=config.n_walkers,
                                           max_steps=config.max_steps, progress=progress)
    if max_steps is not None:
        settings = replace(settings, max_steps=max_steps)
    from .param_choice import compare_parameterisations

    lsq_seed, posterior_seed = np.random.SeedSequence(seed).spawn(2)
    comparison = compare_parameterisations(
        scene, peaks, parameterisation=parameterisation, model=model, seed=lsq_seed,
        n_candidates=n_candidates, verify=verify)
    scene, fitted = comparison.chosen_scene, comparison.chosen_fit
    model, model_choice = fitted.model, fitted.model_choice
    problem, likelihood, lsq = fitted.problem, fitted.likelihood, fitted.lsq
    if settings.n_walkers < 2 * problem.ndim:
        raise InputError(
            f"{scene.path}: fit.n_walkers = {settings.n_walkers} must be at least twice the "
            f"{problem.ndim} free parameters"
        )
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    forward_call, batch_call = _call_times(likelihood, lsq.u, settings.n_walkers // 2)

    log_posterior = LogPosterior(likelihood)
    failures_before = likelihood.n_failures
    fingerprint = _fingerprint(problem, peaks, settings, seed, lsq)
    posterior = sample_posterior(
        log_posterior, lsq.u, lsq.stderr_u, out_dir / CHAIN_FILE, settings,
        int(posterior_seed.generate_state(1)[0]), fingerprint=fingerprint, pool=pool,
    )
    n_failures = likelihood.n_failures - failures_before
    if n_failures:
        logger.warning("the forward model failed at %d parameter sets during sampling "
                       "(ln L = -inf there): %s", n_failures, likelihood.first_failure)

    result = _result(scene, peaks, problem, model, model_choice, likelihood, lsq, posterior,
                     settings, seed, n_failures)
    result["parameterisation_comparison"] = comparison.to_dict()
    result["timing_s"] = {
        "lsq": lsq.wall_s,
        "parameterisation_comparison": comparison.wall_s,
        "posterior": posterior.wall_s,
        "forward_call": forward_call,
        "likelihood_batch_call": batch_call,
        "total": time.perf_counter() - clock,
    }
    write_json(out_dir / RESULT_FILE, result)
    samples = _physical_samples(problem, posterior.samples_u)
    figure = plot_corner(
        np.column_stack([samples[name] for name in problem.names]),
        problem.names,
        truths=dict(peaks.truth),
        lsq=dict(lsq.values),
        title=f"{scene.name}: {model}, {problem.parameterisation} parameterisation",
    )
    write_figure(out_dir / CORNER_FILE, figure)
    return FitOutcome(result=result, problem=problem, least_squares=lsq,
                      posterior=posterior, out_dir=out_dir)


# --------------------------------------------------------------------------- helpers


def _call_times(likelihood: PeakLikelihood, u: np.ndarray, batch: int) -> tuple[float, float]:
    """Median wall time (s) of one single-set and one `batch`-set likelihood call."""
    single, many = [], []
    points = np.tile(u, (batch, 1))
    for _ in range(7):
        start = time.perf_counter()
        likelihood(u[None, :])
        single.append(time.perf_counter() - start)
        start = time.perf_counter()
        likelihood(points)
        many.append(time.perf_counter() - start)
    return float(np.median(single)), float(np.median(many))


def _fingerprint(problem: FitProblem, peaks: Peaks, settings: SamplerSettings, seed: int,
                 lsq: LeastSquaresResult) -> str:
    """Hash of everything that defines the chain (a chain file of another fit is not resumed)."""
    digest = hashlib.sha256()
    for array in (peaks.k_rad_per_m, peaks.f_Hz, peaks.branch,
                  peaks.sigma_Hz if peaks.sigma_Hz is not None else np.zeros(0)):
        digest.update(np.ascontiguousarray(array).tobytes())
    description = {
        "parameterisation": problem.parameterisation,
        "model": problem.model,
        "monolayer": repr(problem.monolayer),
        "free": [(p.name, p.prior.describe(), p.log) for p in problem.free],
        "fixed": dict(problem.fixed),
        "n_walkers": settings.n_walkers,
        "ball_scale": settings.ball_scale,
        "moves": "DE 0.8 + DESnooker 0.2",
        "seed": seed,
        "start": [float(x).hex() for x in lsq.u],
    }
    digest.update(json.dumps(description, sort_keys=True).encode())
    return digest.hexdigest()


def _physical_samples(problem: FitProblem, samples_u: np.ndarray) -> dict[str, np.ndarray]:
    values = problem.values(samples_u)
    values.update(problem.derived(values))
    return values


def _result(scene, peaks, problem, model, model_choice, likelihood, lsq, posterior, settings,
            seed, n_failures) -> dict:
    samples = _physical_samples(problem, posterior.samples_u)
    truth = dict(peaks.truth)
    parameters = {}
    for i, parameter in enumerate(problem.free):
        name = parameter.name
        entry = _entry(name, lsq, samples[name], truth)
        low_u, high_u = parameter.prior_quantiles_u([0.16, 0.84])
        post_low, post_high = np.quantile(posterior.samples_u[:, i], [0.16, 0.84])
        prior_width = float(high_u - low_u)
        ratio = float(post_high - post_low) / prior_width if prior_width > 0 else math.nan
        entry["prior"] = parameter.prior.describe()
        entry["prior_width_ratio"] = ratio
        entry["constrained"] = bool(ratio < CONSTRAINED_RATIO)
        parameters[name] = entry
    for name in problem.derived_names:
        entry = _entry(name, lsq, samples[name], truth)
        entry["derived"] = True
        source = problem.derived_source(name)
        entry["constrained"] = parameters[source]["constrained"] if source in parameters else True
        parameters[name] = entry

    outlier = _posterior_outlier_probability(likelihood, posterior.samples_u)
    flagged = [
        {"row": int(i + 1), "k_rad_per_m": float(peaks.k_rad_per_m[i]),
         "f_Hz": float(peaks.f_Hz[i]), "outlier_probability": float(outlier[i])}
        for i in np.nonzero(outlier > 0.5)[0]
    ]
    names = problem.names
    correlation = {
        a: {b: float(lsq.correlation[i, j]) for j, b in enumerate(names)}
        for i, a in enumerate(names)
    }
    return {
        "scene": scene.name,
        "model": model,
        "model_choice": model_choice,
        "parameters": parameters,
        "diagnostics": {
            "n_walkers": settings.n_walkers,
            "n_steps": posterior.n_steps,
            "autocorr_time": dict(zip(names, map(float, posterior.tau))),
            "acceptance_fraction": posterior.acceptance_fraction,
            "converged": posterior.converged,
            "ess": dict(zip(names, map(float, posterior.ess))),
            "r_hat": dict(zip(names, map(float, posterior.r_hat))),
            "n_burn": posterior.n_burn,
            "thin": posterior.thin,
            "n_samples": int(posterior.samples_u.shape[0]),
            "tau_factor": settings.tau_factor,
            "tau_rtol": settings.tau_rtol,
            "check_every": settings.check_every,
            "max_steps": settings.max_steps,
            "resumed_from_step": posterior.resumed_from,
            "moves": "emcee DEMove (0.8) + DESnookerMove (0.2), vectorised",
            "n_likelihood_calls": posterior.n_calls,
            "n_solver_failures": int(n_failures),
            "message": posterior.message,
        },
        "timing_s": {},
        "versions": versions(),
        "seed": int(seed),
        "parameterisation": problem.parameterisation,
        "fixed": dict(problem.fixed),
        "peaks": {
            "file": None if peaks.source is None else str(peaks.source),
            "n_peaks": len(peaks),
            "n_labelled": int(np.count_nonzero(peaks.branch >= 0)),
            "window_Hz": list(likelihood.window_Hz),
            "visibility": list(_visibility(scene)),
            "outlier_probability": [float(q) for q in outlier],
            "flagged": flagged,
        },
        "least_squares": {
            "log_likelihood": lsq.log_likelihood,
            "success": lsq.success,
            "message": lsq.message,
            "n_starts": len(lsq.starts),
            "n_agreeing": lsq.n_agreeing,
            "n_calls": lsq.n_calls,
            "correlation": correlation,
            "fit_report": lsq.fit_report,
        },
    }


def _entry(name, lsq, samples, truth) -> dict:
    entry = {"lsq": lsq.values[name], "lsq_stderr": lsq.stderr.get(name)}
    entry.update(interval_summary(samples))
    ordered = {key: entry[key] for key in
               ("lsq", "lsq_stderr", "median", "q02.5", "q16", "q84", "q97.5")}
    if name in truth:
        ordered["truth"] = truth[name]
    ordered["unit"] = PARAMETER_TABLE[name].unit
    return ordered


def _posterior_outlier_probability(likelihood, samples_u) -> np.ndarray:
    """Posterior mean of each peak's outlier probability, over up to 256 draws."""
    n = samples_u.shape[0]
    index = np.unique(np.linspace(0, n - 1, min(n, _PEAK_DRAWS)).astype(int))
    total = np.zeros(likelihood.n_peaks)
    for batch in np.array_split(samples_u[index], max(1, len(index) // 64)):
        total += likelihood.terms(batch).outlier_probability.sum(axis=0)
    return total / len(index)
