"""Which springs the peaks identify, and which ones a parameterisation's ties set.

The parameterisations other than ``stiffness`` tie springs together: ``adhesion`` holds
K_S/K_N and G_S/G_N at Mindlin's no-slip ratio 4 G*/E* (0.907 for silica on silica) and
gives the sphere-sphere springs their own work of adhesion through DMT; ``single-adhesion``
also ties G to K (one work of adhesion, G/K = 2^(-2/3) for like spheres). A tie turns a
spring the peaks never see into a narrow interval: on a vertical probe that records only
the vertical branch, K_S follows K_N through the tie and the fit states it to the precision
of K_N, whatever the sample's ratio is. The posterior of the chosen parameterisation cannot
tell this case apart from a spring the data measure; the check below asks the data alone.

The untied space. At the least-squares optimum theta* of the chosen fit, its springs
(free or derived: K_N, K_S and, for interacting spheres, G_N, G_S) are made free
parameters each, u_s = ln s, together with every other free parameter of the fit that moves
the branches (the stiffness spread, the substrate's and films' speeds and thicknesses; the
jitter and the mixture fractions move no branch and are held at their optimum). Each
explained peak i (posterior outlier probability <= 1/2, as in the goodness of fit of
:mod:`monofit.inference.verdict`) keeps the branch b_i most probable at theta*, and
contributes the whitened residuals

    r_i = (f_i - Re f_{b_i}(u)) / s_i     [and (Gamma_i - 2 Im f_{b_i}(u)) / t_i with widths],

s_i and t_i the likelihood's widths at theta*. The Fisher information of the peaks about u
is then F = J^T J with J = d r / d u (the Gauss-Newton information; exact for Gaussian
errors about a branch that is locally linear in u), here by central differences of step
:data:`STEP` prior standard deviations, one batched forward solve of 2 m + 1 parameter sets
for m untied parameters. Its prior information is P = diag(1 / sd_j^2), sd_j half the
central 68 % width of each parameter's prior in the sampling space: the fit's own prior for
a parameter it frees, and for a spring the ``stiffness`` parameterisation's default, log-
uniform from 1/30 to 30 times the spring at theta* (sd 2.32 in ln s). In the Gaussian
approximation the posterior of u is N(u*, (F + P)^-1), and

    rho_j = sqrt([(F + P)^-1]_jj) / sd_j

is the untied posterior's sd over the prior's: 1 where the peaks carry no information on u_j
(F's row and column zero), 1 / sqrt(1 + F_jj sd_j^2) where u_j is measured alone, and near 1
along any direction of F's null space (a spring the data see only in a combination with
another is not identified alone: the marginal, not the conditional, sd decides). It is the
same ratio the fit's ``prior_width_ratio`` is for its free parameters (posterior over prior
68 % width) and the same limit :data:`~monofit.formats.result.CONSTRAINED_RATIO` = 0.5
applies: a spring with rho >= 0.5 is not identified by these peaks.

Identified, and tested. rho says whether the data see a spring at all; a tie needs more: the
data must be able to tell whether the tie holds for this sample. Mindlin's no-slip ratio is
an upper bound (partial slip lowers K_S/K_N towards 0; 0.6 is measured where 0.91 is the
no-slip value, ln(0.91/0.6) = 0.42), and the sphere-sphere springs of real monolayers lie a
factor of several below DMT's ratio to the sphere-substrate ones. A departure of
delta = 0.3 in ln s (the middle of those ranges) shows in the data at delta / sigma_s standard
deviations, sigma_s = sqrt([(F + P)^-1]_ss) the untied posterior sd of ln s; it is seen at 3
sd or more when sigma_s <= :data:`TESTED_SD` = 0.1. A spring with sigma_s above that is not
constrained by these peaks well enough to test the tie (rho >= 0.5, not identified at all,
is the extreme of it).

The warning. A spring with sigma_s > :data:`TESTED_SD` whose interval the chosen fit states
narrower than the data allow (its posterior sd of ln s, half its 16-84 % width, below
sigma_s / :data:`NARROWER_BY`, and its ``constrained`` true) has an interval that comes from
the parameterisation's tie (or, for a free parameter, from its correlation with a tied
one), not from the data. Such springs are named in the verdict's warnings (the verdict is
then ``doubtful``) and in ``result.json``'s ``identifiability`` (:meth:`Identifiability.
to_json`). A fit whose stated interval is as wide as the data allow is honest and not
warned about; a spring the fit itself reports unconstrained is already said so by the
verdict.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace

import numpy as np

from ..formats.parameters import (
    ADHESION_PARAMETERS,
    NUISANCE_PARAMETERS,
    PARAMETER_TABLE,
    STIFFNESS_PARAMETERS,
)
from ..formats.record import Verdict
from .likelihood import PeakLikelihood
from .params import STIFFNESS_RANGE_FACTOR, FitParameter, FitProblem, Prior

__all__ = ["NARROWER_BY", "STEP", "TESTED_SD", "Identifiability", "identifiability",
           "untied_information", "untied_ratios", "with_identifiability"]

logger = logging.getLogger(__name__)

#: Central-difference step of the untied Jacobian, in prior standard deviations of each
#: sampling-space parameter (2.3e-3 in ln s for a default spring prior).
STEP = 1e-3

#: Untied posterior sd of ln s above which the data cannot test a tie (module docstring).
TESTED_SD = 0.1
#: A stated interval narrower than the untied one by this factor comes from the tie.
NARROWER_BY = 2.0

#: What each tie of a parameterisation is, in words (the warning's second half).
_TIES = {
    "adhesion": ("the ties of the chosen parameterisation (K_S/K_N and G_S/G_N held at "
                 "Mindlin's no-slip ratio 4 G*/E*, K and G each from a DMT work of "
                 "adhesion)"),
    "adhesion, isolated": ("the tie of the chosen parameterisation (K_S/K_N held at "
                           "Mindlin's no-slip ratio 4 G*/E*, K from a DMT work of adhesion)"),
    "single-adhesion": ("the ties of the chosen parameterisation (all four springs from one "
                        "DMT work of adhesion: Mindlin's ratio 4 G*/E* for K_S/K_N and "
                        "G_S/G_N, DMT's ratio for G/K)"),
    "stiffness": "the fit's other parameters",
}

#: The spring each stiffness name stands for in the warning.
_SYMBOL = dict(zip(STIFFNESS_PARAMETERS, ("K_N", "K_S", "G_N", "G_S")))


@dataclass(frozen=True)
class Identifiability:
    """What the peaks identify in the untied spring space (module docstring).

    Attributes
    ----------
    names : tuple of str
        The untied parameters, in order: the springs, then the fit's other free parameters
        that move the branches.
    prior_sd_u : tuple of float
        sd_j, the reference prior's sd in the sampling space.
    posterior_sd_u : tuple of float
        sqrt([(F + P)^-1]_jj).
    ratio : tuple of float
        rho_j = posterior_sd_u / prior_sd_u.
    n_rows : int
        Whitened residuals (explained peaks, and their widths) behind F.
    not_identified : tuple of str
        Springs the data cannot test (untied sd of ln s above :data:`TESTED_SD`) that the
        fit states narrower than that (by :data:`NARROWER_BY`): their values come from the
        parameterisation.
    parameterisation : str
        The chosen fit's.
    warning : str or None
        The verdict's warning naming `not_identified`; None when there is none.
    """

    names: tuple[str, ...]
    prior_sd_u: tuple[float, ...]
    posterior_sd_u: tuple[float, ...]
    ratio: tuple[float, ...]
    n_rows: int
    not_identified: tuple[str, ...]
    parameterisation: str
    warning: str | None = None

    def to_json(self) -> dict:
        """``result.json``'s ``identifiability``."""
        return {
            "method": ("Gauss-Newton Fisher information of the explained peaks at the "
                       "least-squares optimum in the untied spring space (each spring free, "
                       "ln s), with the fit's other branch-moving parameters; ratio = "
                       "posterior sd / prior sd there; a spring is not identified where its "
                       f"posterior sd of ln s exceeds {TESTED_SD:g} while the fit states it "
                       f"narrower by {NARROWER_BY:g} or more"),
            "parameterisation": self.parameterisation,
            "n_rows": self.n_rows,
            "parameters": {name: {"prior_sd_u": p, "posterior_sd_u": q, "ratio": r}
                           for name, p, q, r in zip(self.names, self.prior_sd_u,
                                                    self.posterior_sd_u, self.ratio)},
            "not_identified": list(self.not_identified),
            "warning": self.warning,
        }

    @classmethod
    def from_json(cls, entry: dict | None) -> Identifiability | None:
        """The record of :meth:`to_json`; None for a ``result.json`` without one."""
        if entry is None:
            return None
        parameters = entry["parameters"]
        names = tuple(parameters)
        return cls(names=names,
                   prior_sd_u=tuple(float(parameters[n]["prior_sd_u"]) for n in names),
                   posterior_sd_u=tuple(float(parameters[n]["posterior_sd_u"]) for n in names),
                   ratio=tuple(float(parameters[n]["ratio"]) for n in names),
                   n_rows=int(entry["n_rows"]),
                   not_identified=tuple(entry["not_identified"]),
                   parameterisation=str(entry["parameterisation"]),
                   warning=entry.get("warning"))


def untied_ratios(information: np.ndarray, prior_sd: np.ndarray) -> tuple[np.ndarray,
                                                                           np.ndarray]:
    """Posterior sd and rho_j of the Gaussian posterior N(., (F + P)^-1) (module docstring).

    Parameters
    ----------
    information : ndarray, shape (m, m)
        F, symmetric positive semi-definite.
    prior_sd : ndarray, shape (m,)
        sd_j > 0.

    Returns
    -------
    posterior_sd, ratio : ndarray, shape (m,)
    """
    information = np.asarray(information, dtype=float)
    prior_sd = np.asarray(prior_sd, dtype=float)
    if not (np.all(np.isfinite(prior_sd)) and np.all(prior_sd > 0)):
        raise ValueError(f"`prior_sd` must be positive and finite, got {prior_sd!r}")
    if not np.all(np.isfinite(information)):
        raise ValueError("the Fisher information is not finite")
    # scaled by the prior: A = D F D + 1 with D = diag(sd); (F + P)^-1 = D A^-1 D
    scaled = prior_sd[:, None] * information * prior_sd[None, :]
    precision = 0.5 * (scaled + scaled.T) + np.eye(prior_sd.size)
    covariance = np.linalg.inv(precision)
    ratio = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    return ratio * prior_sd, ratio


def untied_information(likelihood: PeakLikelihood, u: np.ndarray, outlier: np.ndarray
                       ) -> tuple[FitProblem, np.ndarray, np.ndarray, np.ndarray, int] | None:
    """The Fisher information F of the explained peaks in the untied space (module
    docstring).

    Parameters
    ----------
    likelihood : PeakLikelihood
        The chosen fit's.
    u : ndarray, shape (ndim,)
        Its least-squares optimum (sampling space).
    outlier : ndarray, shape (n_peaks,)
        Posterior outlier probability of each peak; those above 1/2 are left out.

    Returns
    -------
    (untied, u0, prior_sd, information, n_rows) or None
        The untied problem, its point, each parameter's prior sd there (sampling space), F,
        shape (m, m), and the whitened residuals behind it; None where the forward model
        fails about the optimum or no explained peak has a branch.
    """
    untied, u0, prior_sd = _untied_problem(likelihood.problem, np.asarray(u, dtype=float))
    untied_likelihood = PeakLikelihood(untied, likelihood.peaks, verify=likelihood.verify,
                                       visibility=likelihood.visibility,
                                       walkoff_width_m=likelihood.walkoff_width_m)
    m = u0.size
    step = STEP * prior_sd
    points = np.vstack([u0[None, :], u0 + np.diag(step), u0 - np.diag(step)])
    terms = untied_likelihood.terms(points)
    if not terms.ok.all():
        logger.warning("identifiability: the forward model fails about the optimum; not "
                       "checked")
        return None
    explained = np.asarray(outlier) <= 0.5
    rows = np.arange(untied_likelihood.n_peaks)
    branch = np.argmax(terms.branch_probability[0], axis=-1)
    width = terms.assigned_width_Hz(branch)
    columns = [terms.f_model_Hz[:, rows, branch] / width[None, :]]        # (2m+1, n)
    keep = [explained]
    if terms.fwhm_width_Hz is not None and untied_likelihood.fwhm is not None:
        columns.append(2.0 * terms.halfwidth_model_Hz[:, rows, branch]
                       / terms.fwhm_width_Hz[0][None, :])
        keep.append(explained)
    values = np.concatenate(columns, axis=1)                              # (2m+1, rows)
    keep = np.concatenate(keep) & np.all(np.isfinite(values), axis=0)
    jacobian = ((values[1:m + 1] - values[m + 1:]) / (2.0 * step[:, None]))[:, keep]
    if jacobian.shape[1] == 0:
        return None
    return untied, u0, prior_sd, jacobian @ jacobian.T, int(jacobian.shape[1])


def identifiability(likelihood: PeakLikelihood, u: np.ndarray, outlier: np.ndarray,
                    parameters: dict) -> Identifiability | None:
    """The identifiability of the springs at the chosen fit's optimum (module docstring).

    Parameters
    ----------
    likelihood : PeakLikelihood
        The chosen fit's.
    u : ndarray, shape (ndim,)
        Its least-squares optimum (sampling space).
    outlier : ndarray, shape (n_peaks,)
        Posterior outlier probability of each peak; those above 1/2 are left out.
    parameters : dict
        ``result.json``'s ``parameters`` of the fit (``constrained``, ``q16`` and ``q84``
        of each spring).

    Returns
    -------
    Identifiability or None
        None where :func:`untied_information` has no answer (the forward model fails at the
        optimum: the goodness of fit is then infinite and the verdict says so).
    """
    found = untied_information(likelihood, u, outlier)
    if found is None:
        return None
    untied, _, prior_sd, information, n_rows = found
    posterior_sd, ratio = untied_ratios(information, prior_sd)
    names = untied.names
    parameterisation = likelihood.problem.parameterisation
    tie = parameterisation if likelihood.problem.interacting else f"{parameterisation}, isolated"
    flagged = tuple(name for name, sd in zip(names, posterior_sd)
                    if name in STIFFNESS_PARAMETERS and _set_by_tie(parameters.get(name), sd))
    warning = _warning(flagged, dict(zip(names, posterior_sd)), tie)
    return Identifiability(names=names, prior_sd_u=tuple(map(float, prior_sd)),
                           posterior_sd_u=tuple(map(float, posterior_sd)),
                           ratio=tuple(map(float, ratio)), n_rows=n_rows,
                           not_identified=flagged, parameterisation=parameterisation,
                           warning=warning)


def with_identifiability(verdict: Verdict, check: Identifiability | None) -> Verdict:
    """`verdict` with the check's warning added (status ``doubtful`` unless ``failed``)."""
    if check is None or check.warning is None:
        return verdict
    status = "failed" if verdict.status == "failed" else "doubtful"
    return replace(verdict, status=status, warnings=(*verdict.warnings, check.warning))


def _set_by_tie(entry: dict | None, untied_sd: float) -> bool:
    """Whether the stated interval of a spring (its ``result.json`` entry) is narrower than
    the untied posterior sd `untied_sd` of ln s allows, where that is too wide to test a
    tie (module docstring)."""
    if not entry or not entry.get("constrained", False) or not untied_sd > TESTED_SD:
        return False
    stated_sd = 0.5 * (math.log(entry["q84"]) - math.log(entry["q16"]))
    return bool(stated_sd < untied_sd / NARROWER_BY)


def _warning(flagged, untied_sd: dict, tie: str) -> str | None:
    if not flagged:
        return None
    symbols = [_SYMBOL[name] for name in flagged]
    listed = " and ".join(symbols) if len(symbols) <= 2 else \
        ", ".join(symbols[:-1]) + " and " + symbols[-1]
    widths = ", ".join(f"ln {_SYMBOL[name]} {untied_sd[name]:.2g}" for name in flagged)
    verb, their = ("is", "its value and interval come") if len(symbols) == 1 else \
        ("are", "their values and intervals come")
    return (f"{listed} {verb} not constrained by these peaks (with every spring free, the "
            f"data leave an sd of {widths}, too wide to test a tie): {their} from "
            f"{_TIES.get(tie, 'the chosen parameterisation')}, and hold only as "
            "far as it holds for this sample")


def _untied_problem(problem: FitProblem, u: np.ndarray
                    ) -> tuple[FitProblem, np.ndarray, np.ndarray]:
    """The untied problem at the optimum `u` of `problem`: its springs each free (log-uniform
    over :data:`~monofit.inference.params.STIFFNESS_RANGE_FACTOR` about their optimum, or
    the fit's own prior where it frees a spring), then its other branch-moving free
    parameters with their priors; the jitter and the mixture fractions held at the optimum.
    Returns the problem, its point u0 and each parameter's prior sd in the sampling space."""
    values = {name: float(v[0]) for name, v in problem.values(u[None, :]).items()}
    springs = {name: float(v[0]) for name, v in _springs(problem, u).items()}
    own = {p.name: p for p in problem.free}
    free, point, sd = [], [], []
    for name, value in springs.items():
        parameter = own.get(name)
        if parameter is None:
            parameter = FitParameter(name, Prior("log-uniform", value / STIFFNESS_RANGE_FACTOR,
                                                 value * STIFFNESS_RANGE_FACTOR),
                                     value, True)
        free.append(parameter)
        point.append(float(parameter.to_u(value)))
        sd.append(_prior_sd_u(parameter))
    for parameter in problem.free:
        name = parameter.name
        if name in springs or name in ADHESION_PARAMETERS or name in NUISANCE_PARAMETERS:
            continue
        free.append(parameter)
        point.append(float(parameter.to_u(values[name])))
        sd.append(_prior_sd_u(parameter))
    fixed = {name: value for name, value in values.items()
             if name not in ADHESION_PARAMETERS and name not in {p.name for p in free}
             and PARAMETER_TABLE.get(name) is not None}
    untied = replace(problem, parameterisation="stiffness", free=tuple(free), fixed=fixed,
                     contact_from_parameters=False)
    return untied, np.array(point), np.array(sd)


def _springs(problem: FitProblem, u: np.ndarray) -> dict[str, np.ndarray]:
    """The springs (stiffness names) of `problem` at `u`, free, fixed or derived."""
    values = problem.values(u[None, :])
    if problem.is_adhesion:
        return problem.derived(values)
    return {name: values[name] for name in STIFFNESS_PARAMETERS if name in values}


def _prior_sd_u(parameter: FitParameter) -> float:
    """Half the central 68 % width of the prior in the sampling space."""
    low, high = parameter.prior_quantiles_u([0.15865525393145707, 0.8413447460685429])
    sd = 0.5 * float(high - low)
    if not (math.isfinite(sd) and sd > 0):
        raise ValueError(f"{parameter.name}: its prior has no width ({parameter.prior!r})")
    return sd
