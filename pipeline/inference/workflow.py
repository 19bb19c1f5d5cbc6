"""The whole fit: peaks and a scene in; least squares, posterior and result out.

Data flow: scene file -> :class:`~monofit.inference.params.FitProblem` -> likelihood ->
least squares (:mod:`monofit.inference.least_squares`; for ``parameterisation = "auto"``
one per candidate, compared by :mod:`monofit.inference.param_choice`) -> posterior of the
chosen one (:mod:`monofit.inference.posterior`) -> result (:mod:`monofit.formats.result`).
:func:`fit` keeps everything in memory (the chain in emcee's in-memory backend unless a
chain file is asked for); :func:`run_fit` fits with a resumable chain file in a folder and
writes ``result.json`` beside it.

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

from ..errors import InputError
from ..formats.files import display_path
from ..formats.parameters import PARAMETER_TABLE, FitConfig
from ..formats.peaks import Peaks, read_peaks
from ..formats.result import CONSTRAINED_RATIO, interval_summary, versions, write_result
from ..formats.scene import Scene, load_scene
from .least_squares import LeastSquaresResult
from .likelihood import LogPosterior, PeakLikelihood
from .param_choice import compare_parameterisations
from .params import FitProblem
from .posterior import PosteriorResult, SamplerSettings, sample_posterior

__all__ = ["FitOutcome", "fit", "run_fit"]

logger = logging.getLogger(__name__)

RESULT_FILE = "result.json"
CHAIN_FILE = "chain.h5"
#: Posterior draws the per-peak outlier probabilities are averaged over.
_PEAK_DRAWS = 256


@dataclass(frozen=True, eq=False)
class FitOutcome:
    """What :func:`fit` computed.

    Attributes
    ----------
    result : dict
        The content of ``result.json``.
    scene : Scene
        The scene of the chosen parameterisation.
    peaks : Peaks
    problem : FitProblem
    least_squares : LeastSquaresResult
    posterior : PosteriorResult
    chain_file : Path or None
        The chain's HDF5 file; None when it was kept in memory.
    """

    result: dict
    scene: Scene
    peaks: Peaks
    problem: FitProblem
    least_squares: LeastSquaresResult
    posterior: PosteriorResult
    chain_file: Path | None = None

    def samples(self) -> dict[str, np.ndarray]:
        """Posterior samples of the free and derived parameters, in their units."""
        return _physical_samples(self.problem, self.posterior.samples_u)


def fit(
    peaks: str | Path | Peaks,
    scene: str | Path | Scene,
    *,
    chain_file: str | Path | None = None,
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
    """Fit `peaks` with the model of `scene`, in memory.

    Parameters
    ----------
    peaks : path or Peaks
    scene : path or Scene
    chain_file : path, optional
        Keep the chain in this HDF5 file (emcee's layout); a chain of the same fit there is
        resumed. Default: in memory only.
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
        Fit with this model instead of the scene's (see :func:`monofit.inference.scene_fit.fit_model`).
    pool : object with ``map``, optional
        Evaluate walkers over it instead of vectorised (:mod:`monofit.inference.posterior`).
    parameterisation : str, optional
        Overrides the scene's ``fit.parameterisation``: ``auto`` compares the candidates
        by least squares (:func:`monofit.inference.param_choice.compare_parameterisations`)
        and samples the chosen one; a name fits that one.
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
    monofit.errors.FitError
        Least squares failed.
    monofit.models.DispersionError
        The forward model fails at the starting parameters.
    """
    clock = time.perf_counter()
    scene = scene if isinstance(scene, Scene) else load_scene(scene)
    peaks = peaks if isinstance(peaks, Peaks) else read_peaks(peaks)
    seed = _seed(scene, seed)
    settings = _settings(scene, settings, max_steps, progress)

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
    forward_call, batch_call = _call_times(likelihood, lsq.u, settings.n_walkers // 2)

    failures_before = likelihood.n_failures
    posterior = sample_posterior(
        LogPosterior(likelihood), lsq.u, lsq.stderr_u,
        None if chain_file is None else Path(chain_file), settings,
        int(posterior_seed.generate_state(1)[0]),
        fingerprint=_fingerprint(problem, peaks, settings, seed, lsq), pool=pool,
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
    return FitOutcome(result=result, scene=scene, peaks=peaks, problem=problem,
                      least_squares=lsq, posterior=posterior,
                      chain_file=None if chain_file is None else Path(chain_file))


def run_fit(peaks: str | Path | Peaks, scene: str | Path | Scene, out_dir: str | Path,
            **options) -> FitOutcome:
    """:func:`fit` with its chain in ``out_dir/chain.h5`` (resumed if it is of the same
    fit), then ``out_dir/result.json`` written; `options` as for :func:`fit`."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    outcome = fit(peaks, scene, chain_file=out_dir / CHAIN_FILE, **options)
    write_result(out_dir / RESULT_FILE, outcome.result)
    return outcome


def _seed(scene: Scene, seed: int | None) -> int:
    """`seed`, else the scene's ``fit.seed``, else one drawn from the OS (and logged)."""
    if seed is None:
        seed = (scene.fit or FitConfig()).seed
    if seed is None:
        seed = int(np.random.SeedSequence().generate_state(1)[0])
        logger.info("no seed given: drew seed %d", seed)
    return seed


def _settings(scene: Scene, settings: SamplerSettings | None, max_steps: int | None,
              progress: bool | None) -> SamplerSettings:
    """The sampler settings: given, else the scene's ``n_walkers`` and ``max_steps``."""
    config = scene.fit or FitConfig()
    if max_steps is not None and max_steps < 1:
        raise InputError(f"--max-steps must be positive, got {max_steps!r}")
    settings = settings or SamplerSettings(n_walkers=config.n_walkers,
                                           max_steps=config.max_steps, progress=progress)
    if max_steps is not None:
        settings = replace(settings, max_steps=max_steps)
    return settings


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
            "file": None if peaks.source is None else display_path(peaks.source),
            "n_peaks": len(peaks),
            "n_labelled": int(np.count_nonzero(peaks.branch >= 0)),
            "window_Hz": list(likelihood.window_Hz),
            "visibility": list(scene.visibility),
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
