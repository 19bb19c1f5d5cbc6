"""The whole fit: peaks and a scene in; least squares, posterior and result out.

Data flow: scene file -> :class:`~monofit.inference.params.FitProblem` -> likelihood ->
least squares (:mod:`monofit.inference.least_squares`; for ``parameterisation = "auto"``
one per candidate, compared by :mod:`monofit.inference.param_choice`) -> posterior of the
chosen one (:mod:`monofit.inference.posterior`) -> result (:mod:`monofit.formats.result`).
:func:`fit` keeps everything in memory (the chain in emcee's in-memory backend unless a
chain file is asked for); :func:`run_fit` fits with a resumable chain file in a folder and
writes ``result.json`` beside it. How either runs is one frozen :class:`FitOptions`, built by
the caller (the command line, :func:`monofit.fit`) or from keyword arguments
(:func:`fit_options`); the chain file is passed beside it, as storage.

Seeds. The seed is ``--seed``, else the scene's ``fit.seed``, else drawn from the
operating system's entropy and reported; it spawns one stream for the least-squares starts
and one for the sampler, so the same seed gives the same result (timings aside).
"""
from __future__ import annotations

import hashlib
import json
import logging
import math
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np

from ..errors import FitError, InputError
from ..formats.checks import check_peaks_against_scene
from ..formats.files import display_path
from ..formats.parameters import PARAMETER_TABLE, POSTERIOR_METHODS, FitConfig
from ..formats.peaks import Peaks, read_peaks
from ..formats.record import CHAIN_FILE, RESULT_FILE, FitRecord, held_fixed_values
from ..formats.result import CONSTRAINED_RATIO, interval_summary, versions, write_result
from ..formats.scene import Scene, load_scene
from .grid import GRID_MAX_DIM, grid_posterior
from .identifiability import identifiability, with_identifiability
from .importance import QUANTILES as _IMPORTANCE_QUANTILES
from .importance import importance_posterior, weighted_quantiles
from .least_squares import LeastSquaresResult
from .likelihood import LogPosterior, PeakLikelihood
from .model_choice import has_layers
from .param_choice import compare_parameterisations
from .params import FitProblem
from .posterior import (
    PosteriorResult,
    SamplerSettings,
    describe_moves,
    grid_posterior_result,
    importance_posterior_result,
    sample_posterior,
    settings_for_dimension,
    write_draws,
)
from .timing import call_times
from .verdict import best_least_squares, fit_verdict, goodness_of_fit

__all__ = ["COMPARISON_MODES", "POSTERIOR_METHODS", "FitOptions", "FitOutcome", "fit",
           "fit_options", "run_fit"]

logger = logging.getLogger(__name__)

#: Choices of :class:`FitOptions`' ``comparison``.
COMPARISON_MODES = ("fast", "full")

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
    record : FitRecord or None
        `result` typed (:class:`monofit.formats.record.FitRecord`), its verdict included.
    """

    result: dict
    scene: Scene
    peaks: Peaks
    problem: FitProblem
    least_squares: LeastSquaresResult
    posterior: PosteriorResult
    chain_file: Path | None = None
    record: FitRecord | None = None

    def samples(self) -> dict[str, np.ndarray]:
        """Posterior samples of the free and derived parameters, in their units."""
        return _physical_samples(self.problem, self.posterior.samples_u)


@dataclass(frozen=True)
class FitOptions:
    """How :func:`fit` runs: every choice but the data and where the chain is kept.

    Frozen: build one (``FitOptions(seed=1, posterior="emcee")``) and pass it to
    :func:`fit`, :func:`run_fit` or :func:`monofit.fit`; ``dataclasses.replace`` (or keyword
    arguments of :func:`fit` beside it) changes a copy. The choices are checked when it is
    made.

    Attributes
    ----------
    seed : int or None
        Overrides the scene's ``fit.seed`` (module docstring).
    max_steps : int or None
        Overrides the scene's ``fit.max_steps``; positive.
    progress : bool or None
        True: the fit's progress on stderr (the ``monofit`` logger's INFO messages: its
        stages, the least squares, the posterior; and emcee's progress bar). Default: the
        bar when stderr is a terminal; off a terminal the sampler logs a line every
        :data:`~monofit.inference.posterior.PROGRESS_INTERVAL_S` seconds instead.
    settings : SamplerSettings or None
        Sampler settings; ``n_walkers`` and ``max_steps`` default to the scene's (the
        emcee settings below).
    n_candidates : int
        Latin-hypercube candidates of the least-squares search (default 256).
    model : str or None
        Fit with this model instead of the scene's (see
        :func:`monofit.inference.scene_fit.fit_model`).
    pool : object with ``map``, or None
        Evaluate walkers over it instead of vectorised (:mod:`monofit.inference.posterior`).
    parameterisation : str or None
        Overrides the scene's ``fit.parameterisation``: ``auto`` compares the candidates
        by least squares (:func:`monofit.inference.param_choice.compare_parameterisations`)
        and samples the chosen one; a name fits that one.
    verify : bool
        Check every forward solve's roots against the Wittrick-Williams count (default;
        ``False`` is faster and what ``monofit bench`` compares with).
    posterior : {"auto", "grid", "importance", "emcee"}
        ``auto`` (default): deterministic quadrature on an adaptive grid
        (:mod:`monofit.inference.grid`) for at most two free parameters; beyond,
        importance sampling from the Laplace proposal (:mod:`monofit.inference.importance`),
        accepted on its Pareto k-hat and ESS, else emcee started from that proposal;
        ``emcee`` forces the sampler, ``grid`` the grid (an error beyond two),
        ``importance`` the importance draws (reported ``converged: false`` when not
        accepted; a ``FitError`` when there is no proposal).
    comparison : {"fast", "full"}
        How ``auto`` compares the parameterisations
        (:func:`monofit.inference.param_choice.compare_parameterisations`): ``fast``
        (default) reuses nested optima, searches 1- and 2-D candidates with fewer
        Latin-hypercube points and skips decided ones; ``full`` refits every candidate
        with the whole global search.
    drop_layers : bool
        Fit on the bare half-space whatever the model choice says about the substrate's
        films (the same springs and contact): the fit that ignores the films, whose bias a
        report shows (:func:`monofit.inference.scene_fit.fit_least_squares`).

    Emcee settings. Given `settings` are used as they are; otherwise, where the scene
    leaves ``fit.n_walkers`` out, walkers and checks are chosen from the
    dimension (:func:`monofit.inference.posterior.settings_for_dimension`), else the
    scene's ``n_walkers`` is kept; ``diagnostics.emcee_settings`` says which.

    Raises
    ------
    InputError
        `posterior` or `comparison` not one of their choices, `max_steps` below 1.
    """

    seed: int | None = None
    max_steps: int | None = None
    progress: bool | None = None
    settings: SamplerSettings | None = None
    n_candidates: int = 256
    model: str | None = None
    pool: object = None
    parameterisation: str | None = None
    verify: bool = True
    posterior: str = "auto"
    comparison: str = "fast"
    drop_layers: bool = False

    def __post_init__(self) -> None:
        if self.posterior not in POSTERIOR_METHODS:
            raise InputError(f"posterior {self.posterior!r} is not one of "
                             f"{', '.join(POSTERIOR_METHODS)}")
        if self.comparison not in COMPARISON_MODES:
            raise InputError(f"comparison {self.comparison!r} is not one of "
                             f"{', '.join(COMPARISON_MODES)}")
        if self.max_steps is not None and self.max_steps < 1:
            raise InputError(f"--max-steps must be positive, got {self.max_steps!r}")


#: The names :func:`fit` accepts as keyword arguments beside (or instead of) `options`.
_OPTION_NAMES = frozenset(field.name for field in fields(FitOptions))


def fit_options(options: FitOptions | None = None, **overrides) -> FitOptions:
    """`options` (default :class:`FitOptions`) with the fields named in `overrides` replaced.

    Raises
    ------
    TypeError
        A keyword that is no field of :class:`FitOptions`, or `options` of another type.
    InputError
        A choice :class:`FitOptions` refuses.
    """
    unknown = sorted(set(overrides) - _OPTION_NAMES)
    if unknown:
        raise TypeError(f"fit() got unexpected keyword argument{'s' if len(unknown) > 1 else ''} "
                        f"{', '.join(map(repr, unknown))} (the options are "
                        f"{', '.join(sorted(_OPTION_NAMES))})")
    if options is None:
        return FitOptions(**overrides)
    if not isinstance(options, FitOptions):
        raise TypeError(f"`options` must be a FitOptions, got {type(options).__name__}")
    return replace(options, **overrides) if overrides else options


def fit(
    peaks: str | Path | Peaks,
    scene: str | Path | Scene,
    options: FitOptions | None = None,
    *,
    chain_file: str | Path | None = None,
    **overrides,
) -> FitOutcome:
    """Fit `peaks` with the model of `scene`, in memory.

    The steps, each a function of what it needs: the inputs read and checked against each
    other; the model and parameterisation chosen by least squares; the posterior's method
    planned (the grid or the importance draws where they answer, else emcee) and the
    posterior computed; the result assembled and typed (:class:`FitOutcome`).

    Parameters
    ----------
    peaks : path or Peaks
    scene : path or Scene
    options : FitOptions, optional
        How the fit runs (its attributes: seed, max_steps, progress, settings,
        n_candidates, model, pool, parameterisation, verify, posterior, comparison,
        drop_layers). Default: ``FitOptions()``.
    chain_file : path, optional
        Keep the chain in this HDF5 file (emcee's layout); a chain of the same fit there is
        resumed. Default: in memory only.
    **overrides
        Fields of :class:`FitOptions` by name (``seed=1, posterior="emcee"``), replacing
        those of `options`: ``fit(peaks, scene, seed=1)`` is
        ``fit(peaks, scene, FitOptions(seed=1))``.

    Returns
    -------
    FitOutcome

    Raises
    ------
    InputError
        Bad scene, peaks or options.
    TypeError
        A keyword argument that is no field of :class:`FitOptions`.
    monofit.errors.FitError
        Least squares failed.
    monofit.models.DispersionError
        The forward model fails at the starting parameters.
    """
    options = fit_options(options, **overrides)
    with _progress_shown(options.progress):
        return _fit(peaks, scene, options, chain_file)


@contextmanager
def _progress_shown(progress: bool | None) -> Iterator[None]:
    """With ``progress=True``, the ``monofit`` logger's INFO messages (the fit's stages, the
    posterior's progress) on stderr for the fit's duration, unless a handler of the
    ``monofit`` logger already shows them (the command line's)."""
    package_logger = logging.getLogger("monofit")
    if not progress or package_logger.handlers:
        yield
        return
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("monofit: %(message)s"))
    handler.setLevel(logging.INFO)
    level = package_logger.level
    package_logger.addHandler(handler)
    if package_logger.getEffectiveLevel() > logging.INFO:
        package_logger.setLevel(logging.INFO)
    try:
        yield
    finally:
        package_logger.removeHandler(handler)
        package_logger.setLevel(level)


@dataclass(frozen=True, eq=False)
class _PosteriorPlan:
    """How the posterior is computed (:func:`_plan_posterior`).

    Attributes
    ----------
    method : {"grid", "importance", "emcee"}
    reason : str
        ``diagnostics.method_reason``.
    settings : SamplerSettings
    rule : str
        How `settings` were chosen (``diagnostics.emcee_settings.rule``).
    grid : GridPosterior or None
        The quadrature grid: the posterior for ``grid``; for emcee after a grid that did
        not converge, that grid (reported).
    importance : ImportanceResult or None
        The importance draws, likewise.
    emcee_start : tuple of ndarray
        Centre and widths (sampling space) of emcee's initial ball.
    """

    method: str
    reason: str
    settings: SamplerSettings
    rule: str
    grid: object = None
    importance: object = None
    emcee_start: tuple = ()


def _fit(peaks, scene, options: FitOptions, chain_file) -> FitOutcome:
    """:func:`fit` without the progress handler."""
    clock = time.perf_counter()
    scene, peaks = _inputs(peaks, scene)
    logger.info("fit: %d peaks, scene %r: choosing the model and parameterisation by least "
                "squares", len(peaks), scene.name)
    seed = _seed(scene, options.seed)
    settings = _settings(scene, options.settings, options.max_steps, options.progress)
    lsq_seed, posterior_seed = np.random.SeedSequence(seed).spawn(2)

    compared = _least_squares(scene, peaks, options, lsq_seed)
    scene, fitted = compared.chosen_scene, compared.chosen_fit
    problem, likelihood, lsq = fitted.problem, fitted.likelihood, fitted.lsq
    logger.info("fit: parameterisation %r chosen (%s), model %r; %d free parameters",
                compared.chosen_candidate.name, compared.decided_by, fitted.model, problem.ndim)

    method, reason = _method(options.posterior, problem.ndim)
    settings, rule = _emcee_settings(scene, settings, options.settings, problem.ndim)
    if method == "emcee":
        _check_walkers(scene, settings, problem.ndim)
    forward_call, batch_call = _call_times(likelihood, lsq.u, settings.n_walkers // 2)
    failures_before = likelihood.n_failures
    fingerprint = _fingerprint(problem, peaks, settings, seed, lsq)
    plan = _plan_posterior(compared, options.posterior, method, reason, settings, rule,
                           posterior_seed)
    posterior = _posterior(plan, scene, likelihood, chain_file, fingerprint, posterior_seed,
                           options.pool)
    n_failures = likelihood.n_failures - failures_before
    if n_failures:
        logger.warning("the forward model failed at %d parameter sets during sampling "
                       "(ln L = -inf there): %s", n_failures, likelihood.first_failure)

    timing = {"lsq": lsq.wall_s, "parameterisation_comparison": compared.wall_s,
              "posterior": posterior.wall_s, "forward_call": forward_call,
              "likelihood_batch_call": batch_call}
    lsq, refined_from = best_least_squares(likelihood, lsq, posterior.samples_u, seed)
    record = _assemble(scene, peaks, compared, posterior, plan, seed, n_failures, timing, clock,
                       lsq, refined_from)
    result = record.to_json()
    verdict = record.verdict
    logger.info("fit: done in %.0f s; verdict %s (%d of %d peaks explained, constrained: %s)",
                result["timing_s"]["total"], verdict.status, verdict.n_explained,
                verdict.n_peaks, ", ".join(verdict.constrained) or "none")
    return FitOutcome(result=result, scene=scene, peaks=peaks, problem=problem,
                      least_squares=lsq, posterior=posterior,
                      chain_file=None if chain_file is None else Path(chain_file),
                      record=record)


def _inputs(peaks: str | Path | Peaks, scene: str | Path | Scene) -> tuple[Scene, Peaks]:
    """The scene and the peaks, read where paths are given, checked against each other."""
    scene = scene if isinstance(scene, Scene) else load_scene(scene)
    peaks = peaks if isinstance(peaks, Peaks) else read_peaks(peaks)
    check_peaks_against_scene(peaks, scene)
    return scene, peaks


def _least_squares(scene: Scene, peaks: Peaks, options: FitOptions,
                   seed: np.random.SeedSequence):
    """The model and parameterisation chosen, each candidate fitted by least squares
    (:func:`monofit.inference.param_choice.compare_parameterisations`); the chosen one is
    the comparison's ``chosen_fit``."""
    return compare_parameterisations(
        scene, peaks, parameterisation=options.parameterisation, model=options.model,
        seed=seed, n_candidates=options.n_candidates, verify=options.verify,
        fast=options.comparison == "fast", drop_layers=options.drop_layers)


def _check_walkers(scene: Scene, settings: SamplerSettings, ndim: int) -> None:
    """Emcee's affine-invariant moves need at least two walkers a dimension."""
    if settings.n_walkers < 2 * ndim:
        raise InputError(
            f"{scene.path}: fit.n_walkers = {settings.n_walkers} must be at least twice the "
            f"{ndim} free parameters"
        )


def _plan_posterior(compared, requested: str, method: str, reason: str,
                    settings: SamplerSettings, rule: str,
                    seed: np.random.SeedSequence) -> _PosteriorPlan:
    """The posterior's method, with the grid or the importance draws it uses.

    For ``grid`` the comparison's grid (else one computed here); a grid that does not
    converge within its node cap hands over to emcee under ``auto``. For ``importance``
    the comparison's draws (else drawn here with `seed`); none, or draws not accepted
    under ``auto``, hand over to emcee started from the Laplace proposal where there is one.
    """
    chosen = compared.fits[compared.chosen]
    problem, likelihood, lsq = chosen.fit.problem, chosen.fit.likelihood, chosen.fit.lsq
    grid = None
    if method == "grid":
        grid = chosen.grid
        if grid is None:
            grid = grid_posterior(LogPosterior(likelihood), problem.names, lsq.u,
                                  _grid_sd(chosen, lsq), problem.u_lower, problem.u_upper)
        if not grid.converged and requested == "auto":
            # the grid cannot resolve this posterior within its node cap (a second mode,
            # a width far from the least squares'): the sampler instead
            method = "emcee"
            reason = (f"{reason}, but {grid.message}: emcee instead "
                      f"({grid.n_evaluations} grid evaluations spent)")
            logger.warning("%s", reason)
    importance, emcee_start = None, (lsq.u, lsq.stderr_u)
    if method == "importance":
        importance = chosen.importance   # the comparison's draws
    if method == "importance" and importance is None:
        importance = importance_posterior(
            LogPosterior(likelihood), problem.names, lsq.u, problem.u_lower, problem.u_upper,
            np.random.default_rng(seed), stderr_u=lsq.stderr_u)
        if importance is None and requested == "importance":
            raise FitError("posterior = 'importance' has no proposal: the Hessian of "
                           "ln L + ln pi at the least-squares optimum is not usable (a "
                           "parameter the data do not constrain, or an optimum at a prior "
                           "bound); use posterior = 'emcee'")
        if importance is None or (not importance.accepted and requested == "auto"):
            # a poor Laplace proposal (k-hat too large, too few effective draws) or none:
            # the sampler, its walkers started from the proposal where there is one
            why = ("no Laplace proposal (the Hessian of ln L + ln pi is not negative "
                   "definite, or the optimum lies at a prior bound)" if importance is None
                   else importance.message)
            method = "emcee"
            reason = f"{reason}, but {why}: emcee instead"
            logger.warning("%s", reason)
            if importance is not None:
                emcee_start = (importance.proposal.mode_u, importance.proposal.sd_u)
    return _PosteriorPlan(method=method, reason=reason, settings=settings, rule=rule,
                          grid=grid, importance=importance, emcee_start=emcee_start)


def _posterior(plan: _PosteriorPlan, scene: Scene, likelihood: PeakLikelihood, chain_file,
               fingerprint: str, seed: np.random.SeedSequence, pool) -> PosteriorResult:
    """The posterior by `plan`'s method: draws from the grid or resampled importance draws
    (stored in `chain_file` in the chain's layout where one is given), or emcee's chain
    (resumed from `chain_file` when it holds this fit's, `fingerprint`)."""
    settings = plan.settings
    logger.info("fit: posterior by %s", {
        "grid": "quadrature on a grid",
        "importance": "importance sampling from the Laplace proposal"}.get(
            plan.method,
            f"emcee ({settings.n_walkers} walkers, at most {settings.max_steps} steps)"))
    if plan.method == "grid":
        posterior = grid_posterior_result(plan.grid, np.random.default_rng(seed))
        if chain_file is not None:
            write_draws(chain_file, posterior, fingerprint)
        return posterior
    if plan.method == "importance":
        posterior = importance_posterior_result(
            plan.importance, np.random.default_rng(seed.spawn(1)[0]))
        if chain_file is not None:
            write_draws(chain_file, posterior, fingerprint)
        return posterior
    _check_walkers(scene, settings, likelihood.problem.ndim)
    return sample_posterior(
        LogPosterior(likelihood), *plan.emcee_start,
        None if chain_file is None else Path(chain_file), settings,
        int(seed.generate_state(1)[0]), fingerprint=fingerprint, pool=pool,
    )


def _assemble(scene: Scene, peaks: Peaks, compared, posterior: PosteriorResult,
              plan: _PosteriorPlan, seed: int, n_failures: int, timing: dict,
              clock: float, lsq: LeastSquaresResult, refined_from: dict | None) -> FitRecord:
    """The result (``result.json``'s content, typed): the parameters, diagnostics and
    verdict of the chosen fit at its least-squares optimum `lsq` (the search's, or the one
    from the posterior median, `refined_from`: :func:`~monofit.inference.verdict.
    best_least_squares`), the comparison, the films, the stages' times (`timing`, and the
    total since `clock`, a ``time.perf_counter`` reading)."""
    fitted = compared.chosen_fit
    problem, likelihood = fitted.problem, fitted.likelihood
    result = _result(scene, peaks, problem, fitted.model, fitted.model_choice, likelihood,
                     lsq, posterior, plan.settings, seed, n_failures)
    result["least_squares"]["refined_from"] = refined_from
    result["diagnostics"].update(_method_diagnostics(posterior, plan.reason, plan.settings,
                                                     plan.rule, plan.grid, plan.importance))
    result["parameterisation_comparison"] = compared.to_dict()
    if has_layers(scene.monolayer):
        result["substrate_layers"] = {
            "n_layers": sum(layer.thickness > 0 for layer in scene.monolayer.layers),
            "in_fit": not fitted.layers_dropped,
        }
    result["timing_s"] = {**timing, "total": time.perf_counter() - clock}
    return FitRecord.from_json(result)


def run_fit(peaks: str | Path | Peaks, scene: str | Path | Scene, out_dir: str | Path,
            options: FitOptions | None = None, **overrides) -> FitOutcome:
    """:func:`fit` with its chain in ``out_dir/chain.h5`` (resumed if it is of the same
    fit), then ``out_dir/result.json`` written; `options` and `overrides` as for
    :func:`fit`."""
    options = fit_options(options, **overrides)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    outcome = fit(peaks, scene, options, chain_file=out_dir / CHAIN_FILE)
    write_result(out_dir / RESULT_FILE, outcome.result)
    return outcome


def _method(requested: str, ndim: int) -> tuple[str, str]:
    """The posterior method and why (``diagnostics.method_reason``)."""
    if requested == "emcee":
        return "emcee", "forced: posterior = 'emcee'"
    if requested == "importance":
        return "importance", "forced: posterior = 'importance'"
    if requested == "grid":
        if ndim > GRID_MAX_DIM:
            raise InputError(f"posterior = 'grid' takes at most {GRID_MAX_DIM} free "
                             f"parameters; the fit has {ndim}")
        return "grid", "forced: posterior = 'grid'"
    if ndim <= GRID_MAX_DIM:
        return "grid", (f"{ndim} free parameter{'s' if ndim > 1 else ''} (at most "
                        f"{GRID_MAX_DIM}): deterministic quadrature on an adaptive grid")
    return "importance", (f"{ndim} free parameters (more than {GRID_MAX_DIM}): importance "
                          "sampling from the Laplace proposal")


def _emcee_settings(scene: Scene, settings: SamplerSettings,
                    given: SamplerSettings | None, ndim: int) -> tuple[SamplerSettings, str]:
    """The sampler settings the fit uses and the rule in words (module docstring of
    :func:`fit`: given ones, else the scene's n_walkers, else chosen from the dimension)."""
    if given is not None:
        return settings, "given (SamplerSettings passed to fit)"
    config = scene.fit or FitConfig()
    if config.n_walkers is not None:
        return settings, f"the scene's fit.n_walkers = {config.n_walkers}"
    chosen, rule = settings_for_dimension(ndim, max_steps=settings.max_steps,
                                          progress=settings.progress)
    return chosen, rule


def _grid_sd(candidate, lsq) -> np.ndarray:
    """Widths of the grid's first box: the least-squares standard errors, or the wider
    Laplace ones where both are known."""
    sd = np.asarray(lsq.stderr_u, dtype=float)
    evidence = candidate.evidence
    if evidence is not None and evidence.sd_u is not None:
        sd = np.fmax(sd, evidence.sd_u)
    return sd


def _method_diagnostics(posterior: PosteriorResult, reason: str, settings: SamplerSettings,
                        rule: str, grid=None, importance=None) -> dict:
    """The keys of ``diagnostics`` that say how the posterior was computed; for the grid
    and the importance draws, the emcee-only ones set to the values of independent draws or
    null; for emcee after a grid that did not converge or importance draws that were not
    accepted, those (``grid.converged``, ``importance.accepted`` false)."""
    out = {"method": posterior.method, "method_reason": reason,
           "importance": None if importance is None else importance.to_dict()}
    if posterior.method == "importance":
        out.update({
            "grid": None,
            "emcee_settings": None,
            # resampled independent draws: tau = 1, R-hat = 1, ESS the weights'
            "n_walkers": 1,
            "acceptance_fraction": None,
            "tau_factor": None,
            "tau_rtol": None,
            "check_every": None,
            "max_steps": None,
            "moves": "none: importance draws from the Laplace proposal, resampled to equal "
                     "weights (stored as one walker's steps)",
            "n_likelihood_evaluations": int(importance.n_evaluations),
        })
    elif posterior.method == "grid":
        grid = posterior.grid
        out.update({
            "grid": grid.to_dict(),
            "emcee_settings": None,
            # independent draws: tau = 1, ESS = n, R-hat = 1 (posterior.grid_posterior_result);
            # no proposals, no sampler settings
            "n_walkers": 1,
            "acceptance_fraction": None,
            "tau_factor": None,
            "tau_rtol": None,
            "check_every": None,
            "max_steps": None,
            "moves": "none: independent draws from the quadrature grid (stored as one "
                     "walker's steps)",
            "n_likelihood_evaluations": int(grid.n_evaluations),
        })
    else:
        out.update({
            "grid": None if grid is None else grid.to_dict(),
            "emcee_settings": {
                "n_walkers": settings.n_walkers, "check_every": settings.check_every,
                "tau_factor": settings.tau_factor, "tau_rtol": settings.tau_rtol,
                "max_steps": settings.max_steps, "ball_scale": settings.ball_scale,
                "burn_in": "2 max tau", "thin": "min tau / 2", "rule": rule,
            },
            "n_likelihood_evaluations": int(posterior.n_calls * settings.n_walkers // 2),
        })
    return out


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
    walkers = {} if config.n_walkers is None else {"n_walkers": config.n_walkers}
    settings = settings or SamplerSettings(max_steps=config.max_steps, progress=progress,
                                           **walkers)
    if max_steps is not None:
        settings = replace(settings, max_steps=max_steps)
    return settings


# --------------------------------------------------------------------------- helpers


#: Timed calls of each kind behind ``timing_s.forward_call`` and ``likelihood_batch_call``.
#: The two times are reported, and no choice of the fit reads them; the median of 3 is
#: robust to one call slowed by the machine, at 6 likelihood calls a fit instead of 14.
_TIMED_CALLS = 3


def _call_times(likelihood: PeakLikelihood, u: np.ndarray, batch: int) -> tuple[float, float]:
    """Median wall time (s) of :data:`_TIMED_CALLS` single-set and as many `batch`-set
    likelihood calls at `u` (every call solved cold, as outside a search: none warms the
    next)."""
    points = np.tile(u, (batch, 1))
    single = call_times(lambda: likelihood(u[None, :]), _TIMED_CALLS, warm_up=False)
    many = call_times(lambda: likelihood(points), _TIMED_CALLS, warm_up=False)
    return float(np.median(single)), float(np.median(many))


def _fingerprint(problem: FitProblem, peaks: Peaks, settings: SamplerSettings, seed: int,
                 lsq: LeastSquaresResult) -> str:
    """Hash of everything that defines the chain (a chain file of another fit is not resumed)."""
    digest = hashlib.sha256()
    for array in (peaks.k_rad_per_m, peaks.f_Hz, peaks.branch,
                  peaks.sigma_Hz if peaks.sigma_Hz is not None else np.zeros(0)):
        digest.update(np.ascontiguousarray(array).tobytes())
    record = peaks.record_model
    if record is not None:  # (peaks without one keep their fingerprints)
        digest.update(np.ascontiguousarray(record.dof).tobytes())
        for name in record.reference:
            digest.update(name.encode() + float(record.reference[name]).hex().encode())
            for field in (record.f_Hz_per_unit, record.fwhm_Hz_per_unit):
                digest.update(np.ascontiguousarray(field[name]).tobytes())
    description = {
        "parameterisation": problem.parameterisation,
        "model": problem.model,
        "monolayer": repr(problem.monolayer),
        "free": [(p.name, p.prior.describe(), p.log) for p in problem.free],
        "fixed": dict(problem.fixed),
        "n_walkers": settings.n_walkers,
        "ball_scale": settings.ball_scale,
        "moves": describe_moves(),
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
    exact = _grid_quantiles(problem, posterior)
    truth = dict(peaks.truth)
    parameters = {}
    for i, parameter in enumerate(problem.free):
        name = parameter.name
        entry = _entry(name, lsq, samples[name], truth, exact.get(name))
        low_u, high_u = parameter.prior_quantiles_u([0.16, 0.84])
        if posterior.grid is not None:
            post_low, post_high = posterior.grid.quantiles_u[i][[1, 3]]
        elif posterior.importance is not None:
            post_low, post_high = posterior.importance.quantiles_u[i][[1, 3]]
        else:
            post_low, post_high = np.quantile(posterior.samples_u[:, i], [0.16, 0.84])
        prior_width = float(high_u - low_u)
        ratio = float(post_high - post_low) / prior_width if prior_width > 0 else math.nan
        entry["prior"] = parameter.prior.describe()
        entry["prior_width_ratio"] = ratio
        entry["constrained"] = bool(ratio < CONSTRAINED_RATIO)
        parameters[name] = entry
    for name in problem.derived_names:
        entry = _entry(name, lsq, samples[name], truth, exact.get(name))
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
    goodness = goodness_of_fit(likelihood, lsq.u, outlier, problem.ndim,
                               noise_fitted="jitter_Hz" in problem.names)
    verdict = fit_verdict(parameters, problem.names, len(peaks), len(flagged), goodness)
    identified = identifiability(likelihood, lsq.u, outlier, parameters)
    verdict = with_identifiability(verdict, identified)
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
            "moves": f"emcee {describe_moves()}, vectorised",
            "n_likelihood_calls": posterior.n_calls,
            "n_solver_failures": int(n_failures),
            "message": posterior.message,
        },
        "timing_s": {},
        "versions": versions(),
        "seed": int(seed),
        "parameterisation": problem.parameterisation,
        "fixed": dict(problem.fixed),
        "verdict": verdict.to_json(),
        "identifiability": None if identified is None else identified.to_json(),
        "held_fixed": held_fixed_values(scene.monolayer),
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


def _grid_quantiles(problem: FitProblem, posterior: PosteriorResult) -> dict:
    """name -> ``interval_summary``-like dict from the grid's marginal quantiles (free
    parameters) and their images (derived ones: increasing in one free parameter each),
    or the importance draws' weighted quantiles of every free and derived parameter; empty
    for emcee."""
    keys = ("q02.5", "q16", "median", "q84", "q97.5")   # grid.QUANTILES, in order
    importance = posterior.importance
    if importance is not None:
        weights = importance.weights
        values = _physical_samples(problem, importance.draws_u)
        return {name: {key: float(v) for key, v in zip(
                    keys, weighted_quantiles(values[name], weights, _IMPORTANCE_QUANTILES))}
                for name in (*problem.names, *problem.derived_names)}
    grid = posterior.grid
    if grid is None:
        return {}
    values = _physical_samples(problem, grid.quantiles_u.T)   # row r: every quantile r
    return {name: {key: float(v) for key, v in zip(keys, values[name])}
            for name in (*problem.names, *problem.derived_names)}


def _entry(name, lsq, samples, truth, exact=None) -> dict:
    entry = {"lsq": lsq.values[name], "lsq_stderr": lsq.stderr.get(name)}
    entry.update(interval_summary(samples) if exact is None else exact)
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
