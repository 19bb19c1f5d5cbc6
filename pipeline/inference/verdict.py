"""The verdict of a fit: peaks explained and flagged, parameters the data constrain, and the
goodness of fit against its expectation (:class:`monofit.formats.record.Verdict`).

Goodness of fit. At the least-squares optimum theta*, each explained peak i (posterior
outlier probability q_i <= 1/2) is assigned its most probable branch b_i and contributes

    z_i^2 = ((f_i - Re f_{b_i}) / s_i)^2  [+ ((Gamma_i - 2 Im f_{b_i}) / t_i)^2 with widths],

s_i and t_i the likelihood's noise widths (:mod:`monofit.inference.likelihood`). If the
model is right and the sigmas are the noise, each term is the square of a standard normal,
and their sum over n terms with p parameters fitted follows chi^2 with n - p degrees of
freedom (the linearised least-squares result; exact for a model linear in theta), mean
n - p and variance 2 (n - p). The p value is its upper tail. A fitted noise width
(``jitter_Hz`` free) makes chi^2 close to n by construction: the test is then marked not
informative and never makes a fit doubtful.

The point it is taken at. The least squares' search can end in a side valley (another
branch assignment, a lower mode) that the posterior then leaves: its grid re-centres on the
mode and its sampler walks there. chi^2 at the search's end would then judge a point the
posterior does not hold. So the point is the best one found (:func:`best_least_squares`):
where ln L at the posterior median beats the search's optimum by more than
:data:`BETTER_BY`, the local least squares (Nelder-Mead on the exact likelihood, then the
refinement) is run again from the median, and its optimum, with its standard errors, is the
fit's least-squares result (``least_squares.refined_from`` in ``result.json`` says so). The
margin is the one by which the starts are said to agree (``least_squares.n_agreeing``). In
the search's own valley the median cannot beat the optimum by that much: the optimum
maximises ln L + ln pi, so ln L there falls short of the valley's maximum only by the pull of
the informative priors (a fraction of a unit where the data dominate them), and the median,
a fraction of a standard error from the mode, is lower still in a near-Gaussian posterior.
A fit whose search found the mode is left as it was, bit for bit.
"""
from __future__ import annotations

import logging
from dataclasses import replace

import numpy as np
from scipy import stats

from ..formats.record import NUISANCE_PARAMETERS, GoodnessOfFit, Verdict
from .least_squares import LeastSquaresResult, least_squares
from .likelihood import PeakLikelihood

__all__ = ["BETTER_BY", "best_least_squares", "fit_verdict", "goodness_of_fit"]

logger = logging.getLogger(__name__)

#: ln L by which the posterior median must beat the search's optimum for the least squares
#: to be run again from the median (module docstring).
BETTER_BY = 1.0


def goodness_of_fit(likelihood: PeakLikelihood, u: np.ndarray, outlier: np.ndarray,
                    n_free: int, noise_fitted: bool) -> GoodnessOfFit:
    """chi^2 of the explained peaks at sampling-space point `u` (module docstring).

    Parameters
    ----------
    likelihood : PeakLikelihood
    u : ndarray, shape (ndim,)
        The least-squares optimum (sampling space).
    outlier : ndarray, shape (n_peaks,)
        Posterior outlier probability of each peak; those above 1/2 are left out.
    n_free : int
        Free parameters p.
    noise_fitted : bool
        Whether ``jitter_Hz`` is free.
    """
    terms = likelihood.terms(np.asarray(u, dtype=float)[None, :])
    explained = np.asarray(outlier) <= 0.5
    if not terms.ok[0]:
        return GoodnessOfFit(chi2=float("inf"), n_terms=0, dof=0, p_value=None,
                             informative=not noise_fitted)
    branch = np.argmax(terms.branch_probability[0], axis=-1)          # (n_peaks,)
    rows = np.arange(likelihood.n_peaks)
    f_model = terms.f_model_Hz[0, rows, branch]
    z = (likelihood.f - f_model) / terms.assigned_width_Hz(branch)
    squares = [z[explained] ** 2]
    if likelihood.fwhm is not None and terms.fwhm_width_Hz is not None:
        width_model = 2.0 * terms.halfwidth_model_Hz[0, rows, branch]
        zw = (likelihood.fwhm - width_model) / terms.fwhm_width_Hz[0]
        squares.append(zw[explained] ** 2)
    values = np.concatenate(squares)
    values = values[np.isfinite(values)]
    n_terms = int(values.size)
    dof = n_terms - int(n_free)
    chi2 = float(values.sum())
    p_value = float(stats.chi2.sf(chi2, dof)) if dof > 0 else None
    return GoodnessOfFit(chi2=chi2, n_terms=n_terms, dof=max(dof, 0), p_value=p_value,
                         informative=not noise_fitted)


def fit_verdict(parameters: dict, free: tuple[str, ...], n_peaks: int, n_flagged: int,
                goodness: GoodnessOfFit | None) -> Verdict:
    """The verdict of a fit from its ``result.json`` parameters (``constrained`` of each
    free parameter other than the nuisance ones), its flagged-peak count and its goodness
    of fit."""
    physical = [name for name in free if name not in NUISANCE_PARAMETERS] or list(free)
    constrained = [name for name in physical if parameters[name]["constrained"]]
    unconstrained = [name for name in physical if not parameters[name]["constrained"]]
    return Verdict.judge(n_peaks, n_flagged, constrained, unconstrained, goodness)


def best_least_squares(likelihood: PeakLikelihood, lsq: LeastSquaresResult,
                       samples_u: np.ndarray, seed: int
                       ) -> tuple[LeastSquaresResult, dict | None]:
    """The least-squares optimum a fit reports and judges (module docstring): `lsq`, or the
    local least squares from the posterior median where that is better by more than
    :data:`BETTER_BY` in ln L.

    Parameters
    ----------
    likelihood : PeakLikelihood
        The chosen fit's.
    lsq : LeastSquaresResult
        The search's optimum.
    samples_u : ndarray, shape (n_samples, ndim)
        Posterior draws (sampling space).
    seed : int
        Seed of the local search's generator.

    Returns
    -------
    lsq : LeastSquaresResult
        `lsq` itself, or the optimum from the median (its ``message`` says so).
    refined_from : dict or None
        None for `lsq` itself; else ``result.json``'s ``least_squares.refined_from``:
        ``start`` ("posterior median"), ``start_log_likelihood`` (ln L there) and
        ``search_log_likelihood`` (ln L at the search's optimum).
    """
    median_u = np.median(np.asarray(samples_u, dtype=float), axis=0)
    median_log_likelihood = float(likelihood(median_u[None, :])[0])
    if not median_log_likelihood > lsq.log_likelihood + BETTER_BY:
        return lsq, None
    logger.warning("least squares: ln L at the posterior median (%.2f) is above the search's "
                   "optimum (%.2f): the local least squares again from the median",
                   median_log_likelihood, lsq.log_likelihood)
    local = least_squares(likelihood, np.random.default_rng(seed), n_starts=1,
                          n_candidates=0, schedule=(0.0, 0.0), start_u=median_u)
    if not local.log_likelihood > lsq.log_likelihood:
        logger.warning("least squares: the search from the posterior median ends at ln L = "
                       "%.2f, no higher: the search's optimum kept", local.log_likelihood)
        return lsq, None
    message = (f"{local.message}; refined from the posterior median (ln L = "
               f"{median_log_likelihood:.2f}): the search had ended at ln L = "
               f"{lsq.log_likelihood:.2f}, in a lower mode")
    refined_from = {"start": "posterior median", "start_log_likelihood": median_log_likelihood,
                    "search_log_likelihood": lsq.log_likelihood}
    return replace(local, message=message), refined_from
