"""Least squares with lmfit: a robust multi-start search, then a Levenberg-Marquardt
refinement that gives standard errors and correlations.

The likelihood (:mod:`monofit.inference.likelihood`) of sharp peaks is a landscape of narrow
valleys, one for each way of assigning peaks to branches, on a flat floor of "every peak
is an outlier". A local optimiser started away from the right valley cannot find it. So:

1. **Annealed population search (batched).** The starting guess (the scene's
   ``[contact]`` values) and ``n_candidates`` Latin-hypercube points spanning the prior's
   central 99.8 % in the sampling space (log stiffness) are scored at the widest smoothing
   stage: every noise width s_i is widened to sqrt(s_i^2 + (c f_i)^2), c = 10 %, which
   merges the valleys of neighbouring branch assignments. The best 32 local maxima among
   the candidates (one per valley, the guess always kept) then climb through the stages
   c = 10 %, 3 %, 1 % by a (1+1) evolution strategy, the whole population in one batched
   likelihood call per round (a batch costs little more than one solve). Nuisance
   parameters (jitter, outlier fraction) are held meanwhile: under a width floor they sit
   in a flat valley.
2. **Nelder-Mead from the best starts.** From the guess's descendant and the best other
   distinct members (``n_starts`` in all), ``lmfit.Minimizer(..., method="nelder")``
   minimises -ln L - ln pi (pi: the normal and log-normal priors; uniform priors act as
   bounds only) at c = 0.3 %, then, after a grid search of each free nuisance parameter,
   at c = 0 (the likelihood itself) with every parameter free. The best end point wins,
   and the starts that reach it (within 1 in ln L) are counted.
3. **Refinement.** At that optimum each peak is assigned to its most probable branch, or
   to none when its outlier probability exceeds 0.5. With that assignment held fixed,
   ``lmfit.Minimizer(..., method="leastsq")`` fits the weighted residuals
   (f_i - f_b(i)) / s_i (Re f_b for a leaky branch; with measured widths also
   (Gamma_i - 2 Im f_b(i)) / t_i, `monofit.inference.likelihood`) (plus (x - mean) / sd
   for each normal prior) over the contact
   parameters, with the nuisance parameters (jitter, outlier fraction) held at the
   Nelder-Mead optimum. The widths s_i are the noise model itself (``scale_covar=False``).
   Its covariance gives the standard errors and correlations (in the sampling space;
   physical standard errors by the delta method, x * stderr(ln x)); a free nuisance
   parameter's standard error comes from the curvature of ln L along it. Where the held
   assignment misdescribes the likelihood (a peak between two branches at a narrow
   avoided crossing, as in the weak-coupling scene) the refinement can end at a lower
   ln L; if it drops by more than 0.01, the Nelder-Mead optimum is kept and the
   covariance is taken from the residuals' Jacobian there (``message`` says so). So is it
   where a parameter ends at a prior bound (within 1e-4 in the sampling space), by the
   one-sided difference into the bounds along it: lmfit's covariance passes through the
   slope of its bound transform, which vanishes at a bound (:func:`_at_bound`).

The refinement's Jacobian is lmfit's forward differences by default; with
``jacobian="analytic"`` it is d r_i / d u_j = -(d f_b(i) / d spring) (d spring / d u_j) / s_i,
the first factor by implicit differentiation at each root (`monofit.models.branch_derivatives`,
exact to about 1e-12), the second by central differences of the cheap map from the sampling
space to the springs (`FitProblem.springs`: exp and cube roots, no solve). It needs the
branches of one secular equation, a rung of the ladder (not ``stitched``), and free
parameters that act through the springs only (the contact springs or works of adhesion and
the nuisance parameters; not the substrate's speeds nor a stiffness spread), otherwise
ValueError; at the wavenumbers solved leaky the poles' complex derivatives give the
frequency (Re) and, with measured widths, the width (Im) residuals' rows. On a film-coated
substrate the same holds: the springs enter D only through the sphere block, so D_theta is
the bare substrate's, and the branch derivatives are taken at the layered half-space's
bound roots and at its leaky poles (the outgoing sheet through the layers) alike.
``python tests/helpers/bench_jacobian.py`` compares the two in one process.

A cheap local look. With ``local="levenberg-marquardt"`` stage 2 is the refinement itself
instead of Nelder-Mead: from each start (with no Latin-hypercube candidates: the given
start), with the branch assignment recomputed at its end point and the refinement repeated
until the assignment holds (at most 5 rounds; a round that lowers the exact ln L ends it;
where a refinement fails, too few peaks on a branch at its start or no convergence within
its budget of ``refine_budget (ndim + 1)`` evaluations, a ``FitError`` says so: the
comparison then decides whether a Nelder-Mead look is worth it). It is the parameterisation
comparison's look at a candidate nested in a fitted one, from that one's optimum
(:mod:`monofit.inference.param_choice`): there the branch assignment is already the right
one, the refinement's Levenberg-Marquardt steps reach the optimum of that valley in a few
Jacobians where Nelder-Mead needs hundreds of likelihood calls, and, since the refinement
never ends more than 0.01 below its start in ln L, the richer candidate cannot end below the
simpler one. The nuisance parameters stay at the start's values (the refinement holds them).

A parameter the data cannot see leaves the covariance singular: its standard error is
None, and the posterior (:mod:`monofit.inference.posterior`) reports it unconstrained.

The forward calls of stages 1 and 2 (trial points of the search, `PeakLikelihood.search`)
are warm-started from the previous call's branches and skip the Wittrick-Williams count
check: the roots are complete by the signs at the ends of the intervals between poles
alone. The end points of the starts, the refinement and the optimum are solved cold and
checked (when the likelihood's ``verify`` is on), as every call outside a search.
"""
from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import lmfit
import numpy as np
from scipy.stats import qmc

from ..errors import FitError
from ..formats.parameters import ADHESION_PARAMETERS, NUISANCE_PARAMETERS, STIFFNESS_PARAMETERS
from ..models import branch_derivatives
from ..models.derivatives import SPRINGS
from ..models.names import LADDER
from .likelihood import PeakLikelihood
from .params import FitProblem

__all__ = ["JACOBIANS", "LOCAL_METHODS", "LeastSquaresResult", "SMOOTHING_SCHEDULE",
           "least_squares"]

logger = logging.getLogger(__name__)

#: Relative noise-width floors c of the annealed search, widest first; 0 is exact.
SMOOTHING_SCHEDULE = (0.1, 0.03, 0.01, 0.003, 0.0)
#: A peak whose outlier probability exceeds this is assigned to no branch.
OUTLIER_THRESHOLD = 0.5
_BIG = 1e150  # the objective outside the bounds (or where ln L = -inf)
_MISSING_BRANCH_RESIDUAL = 1e3  # refinement: the assigned branch vanished at this point
#: The refinement's end point replaces the Nelder-Mead optimum unless ln L drops more.
_REFINE_LOSS = 0.01
#: How the refinement's Jacobian is taken (module docstring).
JACOBIANS = ("numeric", "analytic")
#: The local search after the population search (module docstring).
LOCAL_METHODS = ("nelder-mead", "levenberg-marquardt")
#: Step in the sampling space of the central differences of the map u -> springs.
_SPRING_STEP = 1e-6


@dataclass(frozen=True, eq=False)
class LeastSquaresResult:
    """The least-squares optimum.

    Attributes
    ----------
    u : ndarray, shape (ndim,)
        Optimum in the sampling space (ln x for positive parameters).
    values : Mapping of str to float
        Every parameter at the optimum, free, fixed and derived (their units).
    stderr : Mapping of str to float or None
        Standard error of each free and derived parameter (its unit); None where the data
        do not determine it.
    stderr_u : ndarray, shape (ndim,)
        Standard errors in the sampling space (NaN where undetermined).
    correlation : ndarray, shape (ndim, ndim)
        Correlation matrix of the free parameters (NaN where undetermined).
    log_likelihood : float
        ln L at the optimum.
    assignment : ndarray of int, shape (n_peaks,)
        Branch of each peak used by the refinement; -1 for a peak assigned to no branch.
    outlier_probability : ndarray, shape (n_peaks,)
        Posterior outlier probability of each peak at the optimum.
    fit_report : str
        lmfit's report of the refinement.
    starts : tuple of dict
        Per start: ``start`` and ``end`` (sampling space), ``log_likelihood``, ``nfev``.
    n_agreeing : int
        Starts whose end point reaches the best ln L within 1.
    success : bool
    message : str
    n_calls : int
        Likelihood calls (batched calls count once).
    wall_s : float
    """

    u: np.ndarray
    values: Mapping[str, float]
    stderr: Mapping[str, float | None]
    stderr_u: np.ndarray
    correlation: np.ndarray
    log_likelihood: float
    assignment: np.ndarray
    outlier_probability: np.ndarray
    fit_report: str
    starts: tuple = ()
    n_agreeing: int = 0
    success: bool = True
    message: str = ""
    n_calls: int = 0
    wall_s: float = 0.0
    names: tuple = field(default=())


def least_squares(
    likelihood: PeakLikelihood,
    rng: np.random.Generator,
    *,
    n_starts: int = 4,
    n_candidates: int = 256,
    schedule: tuple[float, ...] = SMOOTHING_SCHEDULE,
    start_u: np.ndarray | None = None,
    population: int | None = None,
    rounds: int | None = None,
    jacobian: str = "numeric",
    local: str = "nelder-mead",
    refine_budget: int = 200,
    known_optimum: LeastSquaresResult | None = None,
) -> LeastSquaresResult:
    """Fit the peaks by least squares (module docstring).

    Parameters
    ----------
    likelihood : PeakLikelihood
    rng : numpy.random.Generator
        Draws the Latin-hypercube candidates.
    n_starts : int
        Nelder-Mead searches, from the guess and the best distinct population members.
    n_candidates : int
        Latin-hypercube candidates besides the starting guess (0: the guess only).
    schedule : tuple of float
        Relative width floors, widest first, ending with 0: all but the last two are the
        population stages, the last two the Nelder-Mead stages.
    start_u : ndarray, shape (ndim,), optional
        Starting guess in the sampling space; default the problem's.
    population : int, optional
        Members of the population search (default 32).
    rounds : int, optional
        Rounds of its evolution strategy per smoothing stage (default 25).
    jacobian : {"numeric", "analytic"}
        The refinement's Jacobian: lmfit's forward differences, or the branch derivatives
        (module docstring).
    local : {"nelder-mead", "levenberg-marquardt"}
        Stage 2: Nelder-Mead from each start, or none (the best start goes straight to the
        Levenberg-Marquardt refinement: the cheap local look, module docstring).
    refine_budget : int
        Each Levenberg-Marquardt refinement stops as not converged after
        ``refine_budget * (ndim + 1)`` residual evaluations (default 200; the comparison's
        local look passes a smaller budget, :data:`monofit.inference.param_choice.LOOK_BUDGET`).
    known_optimum : LeastSquaresResult, optional
        An optimum of the same likelihood reached by another route (the parameterisation
        comparison's local look from a nested candidate's optimum): the Nelder-Mead starts,
        in their order, stop at the first whose end point is that optimum
        (:func:`_same_optimum`) and the remaining starts are skipped: two independent
        routes, one from the prior-wide population, one from the nested optimum, agree.

    Returns
    -------
    LeastSquaresResult

    Raises
    ------
    FitError
        Every start ends with ln L = -inf, or the refinement does not converge.
    """
    if local not in LOCAL_METHODS:
        raise ValueError(f"`local` must be one of {', '.join(LOCAL_METHODS)}, got {local!r}")
    if n_starts < 1:
        raise ValueError(f"`n_starts` must be positive, got {n_starts!r}")
    if refine_budget < 1:
        raise ValueError(f"`refine_budget` must be positive, got {refine_budget!r}")
    if n_candidates < 0:
        raise ValueError(f"`n_candidates` must be non-negative, got {n_candidates!r}")
    population = _POPULATION if population is None else population
    rounds = _ROUNDS if rounds is None else rounds
    if population < 1 or rounds < 0:
        raise ValueError(f"`population` must be positive and `rounds` non-negative, got "
                         f"{population!r} and {rounds!r}")
    if len(schedule) < 2 or schedule[-1] != 0.0:
        raise ValueError(
            f"`schedule` must have at least 2 stages and end with 0, got {schedule!r}")
    problem = likelihood.problem
    _check_jacobian(likelihood, jacobian)
    clock = time.perf_counter()
    calls_before = likelihood.n_calls
    guess = problem.start_u if start_u is None else np.asarray(start_u, dtype=float)
    if not problem.in_bounds(guess)[0]:
        raise ValueError(f"`start_u` = {guess} lies outside the bounds")

    starts = likelihood.search(_population_search, likelihood, guess, rng, n_starts,
                               n_candidates, schedule[:-2], population, rounds)
    runs = []
    for start in starts:
        if local == "nelder-mead":
            end, nfev = likelihood.search(_annealed_nelder, likelihood, start,
                                          schedule[-2:])
            if known_optimum is not None and _same_optimum(problem, end, known_optimum):
                runs.append({"start": start, "end": end, "nfev": nfev})
                logger.info("least squares: start %d of %d ends at the known optimum: the "
                            "other starts skipped", len(runs), len(starts))
                break
        else:
            end, nfev = _reassigned_refinement(likelihood, start, jacobian, refine_budget)
            if end is None:
                raise FitError("least squares: the local look cannot start: the "
                               "refinement fails at the start (too few peaks on a branch "
                               "there, or no convergence)")
        runs.append({"start": start, "end": end, "nfev": nfev})
    ends = np.array([run["end"] for run in runs])
    log_like = likelihood(ends) + _informative_log_prior(problem, ends)
    for run, value in zip(runs, log_like):
        run["log_likelihood"] = float(value)
    best = int(np.argmax(log_like))
    if not np.isfinite(log_like[best]):
        raise FitError(
            "least squares failed: ln L = -inf at the end of every start (no parameter set "
            "within the bounds explains the peaks, or the solver fails there: "
            f"{likelihood.first_failure or 'no solver failure recorded'})"
        )
    n_agreeing = int(np.sum(log_like >= log_like[best] - 1.0))
    u_best = ends[best]
    logger.info("least squares: %d of %d starts reach the best ln L = %.2f",
                n_agreeing, len(runs), log_like[best])

    refined, report, covar_u, success, message = _refine(likelihood, u_best, jacobian,
                                                          refine_budget)
    terms = likelihood.terms(refined[None, :])
    log_likelihood = float(terms.log_likelihood[0])
    if not np.isfinite(log_likelihood):
        raise FitError("least squares failed: the refinement left ln L = -inf")
    stderr_u = np.sqrt(np.clip(np.diag(covar_u), 0.0, None)) if covar_u is not None else \
        np.full(problem.ndim, np.nan)
    stderr_u = np.where(np.isfinite(stderr_u), stderr_u, np.nan)
    stderr_u = _nuisance_stderr(likelihood, refined, stderr_u)
    if covar_u is not None:
        with np.errstate(invalid="ignore", divide="ignore"):
            correlation = covar_u / np.outer(stderr_u, stderr_u)
    else:
        correlation = np.full((problem.ndim, problem.ndim), np.nan)
    np.fill_diagonal(correlation, np.where(np.isfinite(stderr_u), 1.0, np.nan))

    values = {name: float(v[0]) for name, v in problem.values(refined[None, :]).items()}
    stderr: dict[str, float | None] = {}
    for i, parameter in enumerate(problem.free):
        s = stderr_u[i]
        stderr[parameter.name] = (
            None if not np.isfinite(s)
            else float(values[parameter.name] * s if parameter.log else s)
        )
    for name, value in problem.derived({k: np.array([v]) for k, v in values.items()}).items():
        values[name] = float(value[0])
        source = problem.derived_source(name)
        index = problem.names.index(source) if source in problem.names else None
        s = stderr_u[index] if index is not None else 0.0
        stderr[name] = None if not np.isfinite(s) else float(values[name] * s / 3.0)

    q = terms.outlier_probability[0]
    return LeastSquaresResult(
        u=refined,
        values=MappingProxyType(values),
        stderr=MappingProxyType(stderr),
        stderr_u=stderr_u,
        correlation=correlation,
        log_likelihood=log_likelihood,
        assignment=_assignment(terms),
        outlier_probability=q,
        fit_report=report,
        starts=tuple(runs),
        n_agreeing=n_agreeing,
        success=success,
        message=message,
        n_calls=likelihood.n_calls - calls_before,
        wall_s=time.perf_counter() - clock,
        names=problem.names,
    )


# --------------------------------------------------------------------------- stage 1


def _population_search(likelihood, guess, rng, n_starts, n_candidates, schedule,
                       size=None, rounds=None):
    """Batched annealed search: the `n_starts` best distinct points after the smoothing
    stages `schedule` (widest first), the guess always among them.

    The guess and the Latin-hypercube candidates are scored at the widest stage; the best
    ``_POPULATION`` local maxima among them (each better than its nearest neighbours, one
    per valley) climb each stage by a (1+1) evolution strategy with the 1/5th success
    rule, all members in one batched call per round. The nuisance parameters are held.
    """
    problem = likelihood.problem
    vary = np.array([p.name not in NUISANCE_PARAMETERS for p in problem.free])
    points = [guess[None, :]]
    if n_candidates:
        low = np.array([p.prior_quantiles_u(0.001) for p in problem.free], dtype=float)
        high = np.array([p.prior_quantiles_u(0.999) for p in problem.free], dtype=float)
        sampler = qmc.LatinHypercube(d=int(vary.sum()), seed=rng)
        cloud = np.tile(guess, (n_candidates, 1))
        cloud[:, vary] = low[vary] + sampler.random(n_candidates) * (high - low)[vary]
        points.append(cloud)
    candidates = np.concatenate(points)
    if not schedule:
        return [guess]
    score = _score(likelihood, candidates, schedule[0])
    span = problem.u_upper - problem.u_lower
    size = _POPULATION if size is None else size
    population = candidates[_local_maxima(candidates[:, vary] / span[vary], score, size)]
    if not any(np.array_equal(row, guess) for row in population):
        population = np.vstack([guess, population[: size - 1]])
    is_guess = np.all(population == guess, axis=1)
    for width_floor in schedule:
        population, score = _climb(likelihood, population, vary, width_floor, rng,
                                   _ROUNDS if rounds is None else rounds)
    chosen = [population[int(np.argmax(np.where(is_guess, score, -np.inf)))]]
    for index in np.argsort(-score, kind="stable"):
        if len(chosen) == n_starts:
            break
        point = population[index]
        if all(np.max(np.abs(point - other)[vary] / span[vary]) > 1e-3 for other in chosen):
            chosen.append(point)
    return chosen


#: Members of the population search.
_POPULATION = 32
#: Rounds of the (1+1) evolution strategy per smoothing stage.
_ROUNDS = 25


def _score(likelihood, points, width_floor):
    problem = likelihood.problem
    values = np.concatenate([
        likelihood(batch, width_floor) + _informative_log_prior(problem, batch)
        for batch in np.array_split(points, max(1, len(points) // 64))
    ])
    return np.where(np.isfinite(values), values, -np.inf)


def _local_maxima(scaled, score, n):
    """Indices of up to `n` points better than their 2 d + 2 nearest neighbours, best first
    (topped up with the best others when there are fewer)."""
    k = min(len(score) - 1, 2 * scaled.shape[1] + 2)
    order = np.argsort(-score, kind="stable")
    if k < 1:
        return order[:n]
    distance = np.sqrt(((scaled[:, None, :] - scaled[None, :, :]) ** 2).sum(-1))
    neighbours = np.argsort(distance, axis=1)[:, 1: k + 1]
    is_max = np.all(score[:, None] >= score[neighbours], axis=1)
    maxima = [i for i in order if is_max[i]]
    rest = [i for i in order if not is_max[i]]
    return np.array((maxima + rest)[:n])


def _climb(likelihood, population, vary, width_floor, rng, rounds=None):
    """One smoothing stage of the (1+1) evolution strategy for every member at once."""
    problem = likelihood.problem
    score = _score(likelihood, population, width_floor)
    step = np.full(len(population), max(2.0 * width_floor, 1e-3))
    for _ in range(_ROUNDS if rounds is None else rounds):
        trial = population.copy()
        trial[:, vary] += step[:, None] * rng.standard_normal((len(population), int(vary.sum())))
        trial = np.clip(trial, problem.u_lower, problem.u_upper)
        value = likelihood(trial, width_floor) + _informative_log_prior(problem, trial)
        better = np.isfinite(value) & (value > score)
        population[better] = trial[better]
        score[better] = value[better]
        step = np.where(better, 1.5 * step, step * 1.5 ** -0.25)
    return population, score


# --------------------------------------------------------------------------- stage 2


def _parameters(problem: FitProblem, u: np.ndarray, vary=None, bounds=False) -> lmfit.Parameters:
    params = lmfit.Parameters()
    for i, parameter in enumerate(problem.free):
        low, high = parameter.u_bounds
        kwargs = {"min": low, "max": high} if bounds else {}
        params.add(parameter.u_name, value=float(u[i]),
                   vary=True if vary is None else bool(vary[i]), **kwargs)
    for parameter in problem.free:
        if parameter.log:
            params.add(parameter.name, expr=f"exp({parameter.u_name})")
    return params


def _u_of(problem: FitProblem, params: lmfit.Parameters) -> np.ndarray:
    return np.array([params[p.u_name].value for p in problem.free])


def _informative_log_prior(problem: FitProblem, u: np.ndarray) -> np.ndarray:
    u = np.atleast_2d(u)
    total = np.zeros(u.shape[0])
    for i, parameter in enumerate(problem.free):
        total = total + parameter.informative_log_prior(parameter.to_x(u[:, i]))
    return total


def _annealed_nelder(likelihood, start, schedule):
    """Nelder-Mead through the smoothing schedule; the end point and evaluations.

    While a width floor is on, the noise is set by it and the nuisance parameters (jitter,
    outlier fraction) would drift along a flat valley: they are held. Before the exact
    stage each free nuisance parameter is set to the best of a 64-point grid over its
    bounds (one batched call), then everything is free.
    """
    problem = likelihood.problem
    nuisance = np.array([p.name in NUISANCE_PARAMETERS for p in problem.free])

    def objective(params, width_floor):
        u = _u_of(problem, params)
        if not problem.in_bounds(u)[0]:
            return _BIG
        value = likelihood(u[None, :], width_floor)[0] + _informative_log_prior(problem, u)[0]
        return -value if np.isfinite(value) else _BIG

    u = np.array(start, dtype=float)
    nfev = 0
    for width_floor in schedule:
        if width_floor == 0.0 and nuisance.any():
            u, used = _profile_nuisance(likelihood, u, nuisance)
            nfev += used
        vary = ~nuisance if width_floor > 0.0 else np.ones(problem.ndim, dtype=bool)
        if not vary.any():
            continue
        step = max(4.0 * width_floor, 0.01)
        free = np.nonzero(vary)[0]
        simplex = np.tile(u[free], (len(free) + 1, 1))
        for row, j in enumerate(free, start=1):
            # step up, or down where up would leave the bounds
            up = u[j] + step
            simplex[row, row - 1] = up if up <= problem.u_upper[j] else u[j] - step
        simplex = np.clip(simplex, problem.u_lower[free], problem.u_upper[free])
        tolerance = 1e-5 if width_floor == 0.0 else max(0.1 * width_floor, 1e-4)
        minimizer = lmfit.Minimizer(objective, _parameters(problem, u, vary),
                                    fcn_args=(width_floor,), nan_policy="propagate",
                                    calc_covar=False)
        result = minimizer.minimize(
            method="nelder",
            options={"initial_simplex": simplex, "xatol": tolerance, "fatol": 1e-4,
                     "maxfev": 400 * len(free)},
        )
        u = _u_of(problem, result.params)
        nfev += result.nfev
    return u, nfev


#: Rounds of the local look's refinement with the branch assignment recomputed.
_REASSIGN_ROUNDS = 5


def _reassigned_refinement(likelihood, start, jacobian, refine_budget=200):
    """The local look (module docstring): the refinement from `start`, its branch
    assignment recomputed at the end point and the refinement repeated until the
    assignment holds (at most :data:`_REASSIGN_ROUNDS` rounds); a round that lowers the
    exact ln L ends the look at the point before it. The end point (None when the first
    refinement fails) and the likelihood calls.

    Raises
    ------
    FitError
        A later round's refinement fails (the final refinement from the point before it
        would repeat it exactly).
    """
    problem = likelihood.problem
    calls = likelihood.n_calls
    u = np.array(start, dtype=float)
    value = (likelihood(u[None, :]) + _informative_log_prior(problem, u[None, :]))[0]
    assignment = _assignment(likelihood.terms(u[None, :]))
    moved = False
    for _ in range(_REASSIGN_ROUNDS):
        try:
            refined = _refine(likelihood, u, jacobian, refine_budget)[0]
        except FitError as exc:   # too few peaks on a branch here, or no convergence
            logger.info("least squares: the local look stops: %s", exc)
            if moved:
                # the final refinement would start where this one did, with the same
                # assignment, and fail the same way: fail now, not twice
                raise FitError(f"least squares: the local look does not converge: {exc}") \
                    from exc
            return None, likelihood.n_calls - calls
        moved = True
        new_value = (likelihood(refined[None, :])
                     + _informative_log_prior(problem, refined[None, :]))[0]
        if not new_value > value:
            break
        u, value = refined, new_value
        new_assignment = _assignment(likelihood.terms(u[None, :]))
        if np.array_equal(new_assignment, assignment):
            break
        assignment = new_assignment
    return u, likelihood.n_calls - calls


#: Where two end points are one optimum: within this fraction of a standard error.
_SAME_OPTIMUM_SD = 0.1


def _same_optimum(problem: FitProblem, end: np.ndarray, known: LeastSquaresResult) -> bool:
    """Whether the Nelder-Mead end point `end` is the optimum `known` (sampling space):
    every free parameter within :data:`_SAME_OPTIMUM_SD` of its standard error there, or,
    where that is unknown, within 1e-3 of its bounds' span. The optimum of another branch
    assignment lies a branch spacing over the peaks' sigmas away, many standard errors;
    inside one valley Nelder-Mead stops within its tolerance (1e-5 in u) of the optimum."""
    known_u = np.asarray(known.u, dtype=float)
    if known_u.shape != np.shape(end):
        return False
    stderr = np.asarray(known.stderr_u, dtype=float)
    span = problem.u_upper - problem.u_lower
    limit = np.where(np.isfinite(stderr) & (stderr > 0), _SAME_OPTIMUM_SD * stderr,
                     1e-3 * span)
    return bool(np.all(np.abs(np.asarray(end, dtype=float) - known_u) <= limit))


def _profile_nuisance(likelihood, u, nuisance, n_grid=64):
    """Set each free nuisance parameter to the best point of a grid over its bounds."""
    problem = likelihood.problem
    u = u.copy()
    for j in np.nonzero(nuisance)[0]:
        low, high = problem.u_lower[j], problem.u_upper[j]
        points = np.tile(u, (n_grid, 1))
        points[:, j] = np.linspace(low, high, n_grid + 2)[1:-1]
        value = likelihood(points) + _informative_log_prior(problem, points)
        if np.isfinite(value).any():
            u[j] = points[int(np.argmax(value)), j]
    return u, int(nuisance.sum())


# --------------------------------------------------------------------------- stage 3


def _assignment(terms) -> np.ndarray:
    """Most probable branch of each peak, -1 where the outlier term is more probable."""
    q = terms.outlier_probability[0]
    best = np.argmax(terms.branch_probability[0], axis=-1)
    return np.where(q > OUTLIER_THRESHOLD, -1, best)


def _refine(likelihood, u_best, jacobian="numeric", refine_budget=200):
    """leastsq with the branch assignment held, at most ``refine_budget * (ndim + 1)``
    residual evaluations: (u, report, covariance, success, message)."""
    problem = likelihood.problem
    terms = likelihood.terms(u_best[None, :])
    assignment = _assignment(terms)
    used = assignment >= 0
    vary = np.array([p.name not in NUISANCE_PARAMETERS for p in problem.free])
    width = terms.assigned_width_Hz(assignment)[used]   # a bulk line's on a bulk line
    f = likelihood.f[used]
    rows = np.nonzero(used)[0]
    slots = assignment[used]
    normal_priors = [(i, p) for i, p in enumerate(problem.free)
                     if p.prior.kind in ("normal", "log-normal") and vary[i]]

    fwhm = None if likelihood.fwhm is None else likelihood.fwhm[used]
    fwhm_width = None if terms.fwhm_width_Hz is None else terms.fwhm_width_Hz[0][used]

    def pad(values):
        if values.shape[-1] <= slots.max():  # fewer branches here than at the start
            values = np.pad(values, ((0, 0), (0, slots.max() + 1 - values.shape[-1])),
                            constant_values=np.nan)
        return values[rows, slots]

    def residual(params):
        u = _u_of(problem, params)
        at = likelihood.terms(u[None, :])
        model = pad(at.f_model_Hz[0])
        r = (f - model) / width
        if fwhm is not None:  # the measured widths: (Gamma_i - 2 Im f_b(i)) / t_i
            r = np.concatenate([r, (fwhm - 2.0 * pad(at.halfwidth_model_Hz[0])) / fwhm_width])
        r = np.where(np.isfinite(r), r, _MISSING_BRANCH_RESIDUAL)
        extra = []
        for i, p in normal_priors:
            x = float(p.to_x(u[i]))
            if p.prior.kind == "normal":
                extra.append((x - p.prior.loc) / p.prior.scale)
            else:
                extra.append(math.log(x / p.prior.loc) / p.prior.scale)
        return np.concatenate([r, extra]) if extra else r

    if not vary.any():
        raise FitError("least squares: no contact parameter is free")
    if used.sum() < vary.sum():
        raise FitError(
            f"least squares failed: {int(used.sum())} peaks lie on a branch at the optimum, "
            f"fewer than the {int(vary.sum())} free contact parameters"
        )
    options = {}
    if jacobian == "analytic":
        n_rows = len(f) * (1 if fwhm is None else 2)

        def analytic(params):
            return _residual_jacobian(likelihood, _u_of(problem, params), rows, slots, width,
                                      vary, normal_priors, n_rows, fwhm_width)

        options["Dfun"] = analytic
    minimizer = lmfit.Minimizer(residual, _parameters(problem, u_best, vary, bounds=True),
                                scale_covar=False, nan_policy="raise")
    result = minimizer.minimize(method="leastsq", max_nfev=refine_budget * (problem.ndim + 1),
                                **options)
    if not result.success:
        raise FitError(f"least squares did not converge: {result.message}")
    u = _u_of(problem, result.params)
    covar_u = None
    if result.covar is not None and np.all(np.isfinite(result.covar)):
        covar_u = np.full((problem.ndim, problem.ndim), np.nan)
        position = {p.u_name: i for i, p in enumerate(problem.free)}  # -> sampling order
        for a, name_a in enumerate(result.var_names):
            for b, name_b in enumerate(result.var_names):
                covar_u[position[name_a], position[name_b]] = result.covar[a, b]
    message = str(result.message)
    at_bound = _at_bound(problem, u, vary)
    if at_bound:
        # lmfit's covariance is taken through its bound transform x = min + (sin t + 1)
        # (max - min) / 2, whose slope cos t vanishes at a bound: it states an sd of about
        # 1e-13 there. The sd from the residuals' own Jacobian in the sampling space instead.
        covar_u = _subset_covariance(residual, result.params, problem, vary)
        message += (f"; {', '.join(at_bound)} at a prior bound: standard errors from the "
                    "residuals' Jacobian in the sampling space (one-sided there), the "
                    "curvature without the bound")
        logger.info("least squares: %s at a prior bound: standard errors from the "
                    "residuals' Jacobian, one-sided at the bound", ", ".join(at_bound))
    if covar_u is None:
        covar_u = _subset_covariance(residual, result.params, problem, vary)
    report = lmfit.fit_report(result, show_correl=True, min_correl=0.1)
    both = np.vstack([u_best, u])
    exact = likelihood(both) + _informative_log_prior(problem, both)
    if not exact[1] >= exact[0] - _REFINE_LOSS:
        # The held assignment misdescribes the likelihood there (a peak between two
        # branches at a narrow avoided crossing): keep the optimum, errors from the
        # residuals' Jacobian at it.
        logger.info("least squares: the refinement lowered ln L by %.3g (from %.2f to "
                    "%.2f); the optimum kept", exact[0] - exact[1], exact[0], exact[1])
        u = np.array(u_best, dtype=float)
        covar_u = _subset_covariance(residual, _parameters(problem, u, vary, bounds=True),
                                     problem, vary)
        message += (f"; the refinement with the branch assignment held lowered ln L by "
                    f"{exact[0] - exact[1]:.3g}: the Nelder-Mead optimum is kept, standard "
                    "errors from the residuals' Jacobian there")
    return u, report, covar_u, bool(result.success), message


#: Step in the sampling space of the residuals' central differences (`_subset_covariance`);
#: a varying parameter closer than this to a prior bound is at the bound (`_at_bound`).
_COVARIANCE_STEP = 1e-4


def _at_bound(problem: FitProblem, u: np.ndarray, vary: np.ndarray) -> list[str]:
    """The varying parameters within :data:`_COVARIANCE_STEP` of a prior bound (sampling
    space) at `u`.

    lmfit's bounded parameter is x = min + (sin t + 1) (max - min) / 2 and its covariance
    is that of t times (dx/dt)^2 = (cos t (max - min) / 2)^2. At a bound cos t is 0 up to
    rounding, while the forward-difference column in t, of step 1e-5 t, sees a change of x
    of second order in the step: their product is no curvature at all (an sd of about
    1e-13 where the residuals' own curvature says 0.1). A distance d from the bound has
    cos t ~ 2 sqrt(d / (max - min)); beyond d = 1e-4 the forward difference's relative
    error, ~ 1e-5 t / cos t, is below 1e-3 for a span of a few units of u.
    """
    near = (u - problem.u_lower < _COVARIANCE_STEP) | (problem.u_upper - u < _COVARIANCE_STEP)
    return [p.name for p, flag in zip(problem.free, vary & near) if flag]


def _subset_covariance(residual, params, problem, vary, step=_COVARIANCE_STEP):
    """(J^T J)^-1 over the parameters the residuals depend on; NaN rows for the others.

    lmfit gives no covariance when the Jacobian has a zero column (a parameter the data
    cannot see, e.g. K_S under the vertical model), and no honest one at a prior bound
    (:func:`_at_bound`). The Jacobian is then taken in the sampling space, by central
    differences, or by the one-sided difference into the bounds along a parameter within
    `step` of a bound (lmfit's parameters clip a value beyond a bound to it: a central
    difference there would halve the slope), the columns whose norm is below 1e-6 of the
    largest dropped, and the rest inverted; if that too is singular every entry is NaN.
    """
    names = [p.u_name for p in problem.free]
    base = params.copy()
    columns = []
    for j, name in enumerate(names):
        if not vary[j]:
            columns.append(None)
            continue
        value = base[name].value
        up, down = base.copy(), base.copy()
        if value + step > problem.u_upper[j]:      # at the upper bound: the step down
            down[name].set(value=value - step)
            columns.append((residual(up) - residual(down)) / step)
        elif value - step < problem.u_lower[j]:    # at the lower bound: the step up
            up[name].set(value=value + step)
            columns.append((residual(up) - residual(down)) / step)
        else:
            up[name].set(value=value + step)
            down[name].set(value=value - step)
            columns.append((residual(up) - residual(down)) / (2.0 * step))
    covar = np.full((problem.ndim, problem.ndim), np.nan)
    norms = np.array([0.0 if c is None else float(np.linalg.norm(c)) for c in columns])
    if not norms.any():
        return covar
    keep = np.nonzero(norms > 1e-6 * norms.max())[0]
    jacobian = np.column_stack([columns[j] for j in keep])
    try:
        inverse = np.linalg.inv(jacobian.T @ jacobian)
    except np.linalg.LinAlgError:
        return covar
    if not np.all(np.isfinite(inverse)) or np.any(np.diag(inverse) <= 0):
        return covar
    covar[np.ix_(keep, keep)] = inverse
    return covar


def _nuisance_stderr(likelihood, u, stderr_u):
    """Fill the standard errors of free nuisance parameters from the ln L curvature."""
    problem = likelihood.problem
    stderr_u = stderr_u.copy()
    for i, parameter in enumerate(problem.free):
        if parameter.name not in NUISANCE_PARAMETERS:
            continue
        low, high = parameter.u_bounds
        h = 1e-3 * max(high - low, 1e-12)
        if not (low < u[i] - h and u[i] + h < high):
            stderr_u[i] = np.nan
            continue
        points = np.tile(u, (3, 1))
        points[1, i] += h
        points[2, i] -= h
        f0, fp, fm = likelihood(points)
        curvature = -(fp - 2.0 * f0 + fm) / (h * h)
        stderr_u[i] = 1.0 / math.sqrt(curvature) if curvature > 0 else np.nan
    return stderr_u


# --------------------------------------------------------------------------- analytic Jacobian


def _check_jacobian(likelihood, jacobian) -> None:
    """ValueError unless the refinement can take `jacobian` for this likelihood."""
    if jacobian not in JACOBIANS:
        raise ValueError(f"`jacobian` must be one of {JACOBIANS}, got {jacobian!r}")
    if jacobian == "numeric":
        return
    problem = likelihood.problem
    if problem.model not in LADDER:
        raise ValueError(f"`jacobian='analytic'` needs a rung of the ladder {tuple(LADDER)}; "
                         f"the model is {problem.model!r}")
    if problem.substrate_names:
        raise ValueError("`jacobian='analytic'` differentiates by the springs only; with the "
                         "substrate's speeds as parameters use jacobian='numeric'")
    if getattr(likelihood, "walkoff_width_m", None) is not None:
        raise ValueError("`jacobian='analytic'` differentiates the sample's widths 2 Im f, not "
                         "the Voigt widths of a finite-spot record (use jacobian='numeric')")
    if "stiffness_spread" in problem.names or "stiffness_spread" in problem.fixed:
        raise ValueError("`jacobian='analytic'` differentiates the mean sphere's branches; "
                         "with a stiffness spread the lines are the averaged response's "
                         "(use jacobian='numeric')")
    others = [name for name in problem.names
              if name not in (*STIFFNESS_PARAMETERS, *ADHESION_PARAMETERS, *NUISANCE_PARAMETERS)]
    if others:
        raise ValueError(f"`jacobian='analytic'` differentiates by the springs only; the free "
                         f"parameters {others} are none (use jacobian='numeric')")


def _spring_slopes(problem: FitProblem, u: np.ndarray, columns: np.ndarray) -> np.ndarray:
    """d spring / d u_j (N/m per unit of u_j), shape (4, len(columns)), springs in
    `SPRINGS` order, by central differences of the map u -> springs (no solve)."""
    points = np.tile(u, (2 * len(columns), 1))
    for c, j in enumerate(columns):
        points[2 * c, j] += _SPRING_STEP
        points[2 * c + 1, j] -= _SPRING_STEP
    springs = problem.springs(problem.values(points))
    slopes = np.zeros((len(SPRINGS), len(columns)))
    for s_index, name in enumerate(SPRINGS):
        if name in springs:
            value = np.broadcast_to(np.asarray(springs[name], float), (len(points),))
            slopes[s_index] = (value[0::2] - value[1::2]) / (2.0 * _SPRING_STEP)
    return slopes


def _branch_slopes(likelihood, monolayer):
    """d omega / d (K_N, K_S, G_N, G_S) of every branch the likelihood sees, laid out as
    its forward call lays them out (leaky solve at `leaky_k`, bound elsewhere, each row
    NaN-padded), shape (n_k_unique, n_max, 4), complex."""
    model, k, mask = likelihood.problem.model, likelihood.k_unique, likelihood.leaky_k
    parts = [(m, branch_derivatives(monolayer, k[m], model, leaky=flag))
             for m, flag in ((~mask, False), (mask, True)) if m.any()]
    n_max = max(part.d_omega.shape[1] for _, part in parts)
    out = np.full((k.size, n_max, len(SPRINGS)), np.nan + 0j)
    for m, part in parts:
        out[m, :part.d_omega.shape[1]] = part.d_omega
    return out


def _residual_jacobian(likelihood, u, rows, slots, width, vary, normal_priors, n_rows,
                       fwhm_width=None):
    """Jacobian of the refinement's residuals over the varying parameters, shape
    (n_residuals, n_vary), columns in lmfit's order (the free parameters that vary): the
    frequency residuals -Re(d f_b) / s_i, then (with measured widths) -2 Im(d f_b) / t_i."""
    problem = likelihood.problem
    columns = np.flatnonzero(vary)
    springs = {name: float(np.asarray(v, float).reshape(-1)[0])
               for name, v in problem.springs(problem.values(u[None, :])).items()}
    monolayer = problem.monolayer.with_stiffness(**springs)
    d_omega = _branch_slopes(likelihood, monolayer)             # (n_k, n_max, 4)
    if d_omega.shape[1] <= slots.max():                         # fewer branches here
        d_omega = np.pad(d_omega, ((0, 0), (0, slots.max() + 1 - d_omega.shape[1]), (0, 0)),
                         constant_values=np.nan)
    per_peak = d_omega[likelihood.k_index[rows], slots]         # (n_used, 4)
    # A vanished branch has the constant residual _MISSING_BRANCH_RESIDUAL: zero slope.
    per_peak = np.where(np.isnan(per_peak), 0.0, per_peak)
    slopes_u = per_peak @ _spring_slopes(problem, u, columns) / (2.0 * math.pi)   # d f_b
    jac = np.zeros((n_rows + len(normal_priors), len(columns)))
    jac[:len(rows)] = -slopes_u.real / width[:, None]
    if fwhm_width is not None:
        jac[len(rows):2 * len(rows)] = -2.0 * slopes_u.imag / fwhm_width[:, None]
    for row, (i, p) in enumerate(normal_priors, start=n_rows):
        c = int(np.flatnonzero(columns == i)[0])
        up, down = float(p.to_x(u[i] + _SPRING_STEP)), float(p.to_x(u[i] - _SPRING_STEP))
        if p.prior.kind == "normal":
            jac[row, c] = (up - down) / (2.0 * _SPRING_STEP * p.prior.scale)
        else:
            jac[row, c] = math.log(up / down) / (2.0 * _SPRING_STEP * p.prior.scale)
    return jac
