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
"""
from __future__ import annotations

import numpy as np
from scipy import stats

from ..formats.record import NUISANCE_PARAMETERS, GoodnessOfFit, Verdict
from .likelihood import PeakLikelihood

__all__ = ["fit_verdict", "goodness_of_fit"]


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
