"""Least squares of one scene: choose the model the peaks need, build the problem of the
scene's parameterisation and fit it (:func:`fit_least_squares`); the step that the
parameterisation comparison (:mod:`monofit.inference.param_choice`) repeats per candidate.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from ..errors import InputError
from ..formats.parameters import FitConfig
from ..formats.peaks import Peaks
from ..formats.record import log_text
from ..formats.scene import Scene
from ..models import MODELS
from .least_squares import LeastSquaresResult, least_squares
from .likelihood import PeakLikelihood
from .model_choice import choose_model, model_label, most_complete_model, without_layers
from .params import FitProblem, build_problem

__all__ = ["SHEAR_PRIOR_TAIL", "FitModel", "LeastSquaresFit", "fit_choice", "fit_least_squares",
           "fit_model", "fit_shear_speeds"]

logger = logging.getLogger(__name__)


def _choice_sigma(scene: Scene, peaks: Peaks) -> np.ndarray:
    """The sigma the model choice compares discrepancies with: the peaks' own, else the
    scene's measurement sigma, else 1 % of the median peak frequency."""
    if peaks.sigma_Hz is not None:
        return np.asarray(peaks.sigma_Hz, float)
    if scene.measurement is not None:
        return np.full(len(peaks.f_Hz), scene.measurement.sigma_Hz)
    return np.full(len(peaks.f_Hz), 0.01 * float(np.median(peaks.f_Hz)))


class FitModel(NamedTuple):
    """The model a scene is fitted with (:func:`fit_choice`).

    Attributes
    ----------
    model : str
    reason : str
        The text of ``result.json``'s ``model_choice``.
    layers_dropped : bool
        The fit solves the bare half-space: ``auto`` found that the substrate's films move no
        branch by more than 0.1 sigma at the peaks.
    """

    model: str
    reason: str
    layers_dropped: bool = False


def fit_choice(scene: Scene, peaks: Peaks | None = None, requested: str | None = None,
               parameters: dict | None = None, shear_speeds=None,
               timings: dict | None = None) -> FitModel:
    """The model a scene is fitted with, whether it keeps the substrate's films, and why.

    Parameters
    ----------
    scene : Scene
    peaks : Peaks, optional
        The peaks to fit. With them ``auto`` is the cheapest model of the ladder whose
        branches stay within 0.1 sigma of the most complete model's at every peak
        (:func:`monofit.inference.model_choice.choose_model`), on the bare half-space when
        the films make no difference of 0.1 sigma; without them, the most complete model
        that applies, with the films.
    requested : str, optional
        A model name overriding the scene's ``[model] name`` (``monofit fit --model``). A
        named model keeps the films.
    parameters : dict, optional
        Parameter sets the data allow (springs, arrays), for the choice; default: a cloud
        around the scene's starting values.
    shear_speeds : array_like, optional
        The substrate shear speeds (m/s) the fit may take where they are nuisance
        parameters (:func:`fit_shear_speeds`); default the scene's.
    timings : dict, optional
        Forward-call times shared by the model choices of one comparison
        (:func:`monofit.inference.model_choice.choose_model`).

    Raises
    ------
    InputError
        The model is one :func:`monofit.models.solve` cannot run.
    """
    name = requested or scene.model
    where = "--model" if requested else "scene [model] name"
    if name == "auto":
        if peaks is None:
            model = most_complete_model(scene.monolayer)
            return FitModel(model, f"{where} = 'auto' without peaks: the most complete model, "
                                   f"{model!r}")
        choice = choose_model(scene.monolayer, peaks.k_rad_per_m, peaks.f_Hz,
                              _choice_sigma(scene, peaks), parameters=parameters,
                              shear_speeds=shear_speeds, timings=timings)
        return FitModel(choice.model, f"{where} = 'auto': {choice.summary()}",
                        choice.layers_dropped)
    if name not in MODELS:
        raise InputError(
            f"{scene.path if not requested else '--model'}: model {name!r} is not available "
            f"for fitting (available: {', '.join(MODELS)})"
        )
    return FitModel(name, f"{where} = {name!r}")


def fit_model(scene: Scene, peaks: Peaks | None = None, requested: str | None = None,
              parameters: dict | None = None) -> tuple[str, str]:
    """The model a scene is fitted with, and why (``model_choice``): :func:`fit_choice`
    without the decision about the substrate's films."""
    choice = fit_choice(scene, peaks, requested, parameters)
    return choice.model, choice.reason


#: Prior tail left out of the shear speeds the fit may take (each side): the span the
#: least squares' search draws its candidates from (the prior's central 99.8 %).
SHEAR_PRIOR_TAIL = 0.001


def fit_shear_speeds(problem: FitProblem, lsq: LeastSquaresResult | None = None):
    """The substrate shear speeds c_T (m/s) a fit may take, for the model choice's leaky
    split (:func:`monofit.inference.model_choice.choose_model`): None where c_T is no
    parameter; the held value where it is fixed; where it is free, its prior's quantiles
    :data:`SHEAR_PRIOR_TAIL` and 1 - that, and with a least-squares optimum also the
    optimum's value +- 2 standard errors (a substrate the data pull beyond its prior)."""
    name = "substrate_c_T_m_per_s"
    if name in problem.fixed:
        return np.array([float(problem.fixed[name])])
    if name not in problem.names:
        return None
    prior = problem.free[problem.names.index(name)].prior
    speeds = [float(prior.ppf(SHEAR_PRIOR_TAIL)), float(prior.ppf(1.0 - SHEAR_PRIOR_TAIL))]
    if lsq is not None:
        value, stderr = lsq.values[name], lsq.stderr.get(name) or 0.0
        speeds += [value - 2.0 * stderr, value, value + 2.0 * stderr]
    return np.array(speeds)


def _prior_shear_speeds(scene: Scene, peaks: Peaks):
    """:func:`fit_shear_speeds` before any fit, where the scene's ``[fit]`` names the
    substrate's shear speed (its problem built with the most complete model: the priors
    are the model's own); None otherwise."""
    config = scene.fit or FitConfig()
    if "substrate_c_T_m_per_s" not in config.parameters:
        return None
    return fit_shear_speeds(build_problem(scene, peaks, most_complete_model(scene.monolayer)))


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
        Its monolayer is the bare half-space's where the films were dropped.
    likelihood : PeakLikelihood
    lsq : LeastSquaresResult
    layers_dropped : bool
        The substrate's films were left out of the fit (``auto``, :func:`fit_choice`).
    """

    model: str
    model_choice: str
    problem: FitProblem
    likelihood: PeakLikelihood
    lsq: LeastSquaresResult
    layers_dropped: bool = False


def fit_least_squares(scene: Scene, peaks: Peaks, *, model: str | None = None,
                      seed=0, n_starts: int | None = None, n_candidates: int = 256,
                      verify: bool = True, start=None,
                      global_search: bool = True, population: int | None = None,
                      rounds: int | None = None, drop_layers: bool = False,
                      local: str = "nelder-mead", refine_budget: int = 200,
                      known_optimum: LeastSquaresFit | None = None,
                      choices: dict | None = None) -> LeastSquaresFit:
    """Choose the model and fit `scene`'s parameterisation to `peaks` by least squares.

    With ``auto`` the model is chosen from the peaks at the starting values, then
    re-checked over the region the least squares allows; if a more complete model is
    needed there, the fit is made again with it.

    Parameters
    ----------
    scene : Scene
        Its ``[fit]`` table gives the parameterisation (``auto``: the free springs, see
        :func:`monofit.inference.params.build_problem`).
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
        The forward model's Wittrick-Williams root count (:func:`monofit.models.solve_batch`).
    start : Mapping of str to float, optional
        A second start (values in their units for the parameters they name, the scene's
        for the others, clipped to the bounds), e.g. the optimum of a nested simpler fit:
        a local search from it (Nelder-Mead on the exact likelihood) replaces the global
        one's optimum when it ends higher.
    global_search : bool
        False: only the local search from `start` (which is then required), no
        Latin-hypercube search: the cheap first look of the parameterisation comparison
        at a candidate nested in a fitted one.
    population, rounds : int, optional
        Size and rounds per stage of the population search
        (:func:`monofit.inference.least_squares.least_squares`; defaults there).
    drop_layers : bool
        Fit on the bare half-space whatever the model choice says about the substrate's
        films (the same springs and contact): the fit that ignores the films, whose bias a
        report shows.
    local : {"nelder-mead", "levenberg-marquardt"}
        The local search from `start`
        (:func:`monofit.inference.least_squares.least_squares`): Nelder-Mead on the exact
        likelihood, or only the Levenberg-Marquardt refinement (the comparison's cheap
        look at a nested candidate).
    refine_budget : int
        The local search's Levenberg-Marquardt evaluations are capped at
        ``refine_budget * (ndim + 1)`` per refinement
        (:func:`monofit.inference.least_squares.least_squares`; default 200).
    known_optimum : LeastSquaresFit, optional
        A fit of the same scene and peaks by another route (the comparison's local look
        from a nested optimum): where its model is the one fitted, the global search's
        Nelder-Mead starts stop at the first that ends at its optimum
        (:func:`monofit.inference.least_squares.least_squares`'s ``known_optimum``).
    choices : dict, optional
        A memo shared by the fits of one comparison (the same scene but for its springs and
        ``[fit]``, the same peaks): the model choice before the fit, which depends only on
        the monolayer, the model asked for and the shear speeds allowed, is made once for
        each of them, and every model's forward call is timed once
        (:func:`fit_choice`'s ``timings``). Default: none.

    Raises
    ------
    InputError, monofit.errors.FitError, monofit.models.DispersionError
    """
    if not global_search and not start:
        raise ValueError("`global_search` = False needs a `start`")
    config = scene.fit or FitConfig()
    n_starts = config.n_starts if n_starts is None else n_starts
    auto = (model or scene.model) == "auto"
    timings = None if choices is None else choices.setdefault("timings", {})
    speeds = None if not auto else _prior_shear_speeds(scene, peaks)
    key = ("before the fit", scene.monolayer, model,
           None if speeds is None else tuple(np.asarray(speeds, float).tolist()))
    if choices is not None and key in choices:
        model, model_choice, dropped = choices[key]
    else:
        model, model_choice, dropped = fit_choice(scene, peaks, model, shear_speeds=speeds,
                                                  timings=timings)
        if choices is not None:
            choices[key] = FitModel(model, model_choice, dropped)
    forced = drop_layers and any(layer.thickness > 0 for layer in scene.monolayer.layers)
    if forced and not dropped:
        dropped = True
        model_choice += "; substrate layers dropped: forced (drop_layers)"

    def run(name, drop):
        problem = build_problem(scene, peaks, name)
        if drop:   # the same parameters and contact (the top layer's), the bare substrate
            problem = replace(problem, monolayer=without_layers(problem.monolayer),
                              contact_from_parameters=False)
        likelihood = PeakLikelihood.of_scene(problem, peaks, scene, verify=verify)
        lsq = None
        if global_search:
            known = None
            if (known_optimum is not None and known_optimum.model == name
                    and known_optimum.layers_dropped == drop):
                known = known_optimum.lsq
            lsq = least_squares(likelihood, np.random.default_rng(seed), n_starts=n_starts,
                                n_candidates=n_candidates, population=population,
                                rounds=rounds, known_optimum=known)
        if start:
            start_u = problem.start_u
            for i, parameter in enumerate(problem.free):
                if parameter.name in start:
                    start_u[i] = np.clip(parameter.to_u(start[parameter.name]),
                                         *parameter.u_bounds)
            local_fit = least_squares(likelihood, np.random.default_rng(seed), n_starts=1,
                                      n_candidates=0, schedule=(0.0, 0.0), start_u=start_u,
                                      local=local, refine_budget=refine_budget)
            if lsq is None:
                lsq = local_fit
            elif local_fit.log_likelihood > lsq.log_likelihood:
                logger.info("least squares: the local search from the given start ends "
                            "higher, by %.3g in ln L (%s against %s)",
                            local_fit.log_likelihood - lsq.log_likelihood,
                            log_text(local_fit.log_likelihood), log_text(lsq.log_likelihood))
                lsq = local_fit
        return problem, likelihood, lsq

    problem, likelihood, lsq = run(model, dropped)
    if auto:
        # Re-check the choice over the region the least squares allows (the films too:
        # the decision that stands is the one at the optimum); if another model is needed
        # there, fit again with it.
        checked, why, checked_drop = fit_choice(scene, peaks, None,
                                                _springs_cloud(problem, lsq),
                                                fit_shear_speeds(problem, lsq), timings)
        checked_drop = checked_drop or forced
        if (checked, checked_drop) != (model, dropped):
            before = model_label(model, dropped)
            logger.info("model choice at the optimum: %s instead of %s",
                        model_label(checked, checked_drop), before)
            model, dropped = checked, checked_drop
            model_choice = why + (f" (re-chosen at the least-squares optimum; the starting "
                                  f"guess had given {before!r})")
            problem, likelihood, lsq = run(model, dropped)
    return LeastSquaresFit(model, model_choice, problem, likelihood, lsq, dropped)
