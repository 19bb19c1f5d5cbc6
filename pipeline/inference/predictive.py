"""The posterior predictive of a stored fit: the forward model re-solved at the posterior's
draws, for the pages that show a fit.

A fit folder holds the record (``result.json``, :class:`monofit.formats.record.FitRecord`)
and the chain (``chain.h5``). From them:

* :func:`fit_problem` rebuilds the fit's problem (its model, parameterisation, the
  interaction a comparison chose, the films where the model choice kept them) and checks
  that its free parameters are the chain's;
* :func:`posterior_samples` reads the chain through :func:`monofit.inference.posterior.
  stored_samples`, with the burn-in and thinning the record states (never recomputed);
* :func:`predictive_band` solves the branches at posterior draws and adds the peaks' noise:
  the central interval of each branch slot;
* :func:`peak_residuals` gives each peak's residual from its most probable branch at the
  posterior median, and the predictive range of that residual.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..formats.parameters import FitConfig
from ..formats.peaks import Peaks
from ..formats.record import CHAIN_FILE, RESULT_FILE, FitRecord
from ..formats.scene import Scene
from ..models import DispersionError, solve_batch
from ..models.bulk_lines import BULK_LINES
from .model_choice import without_layers
from .params import FitProblem, build_problem
from .posterior import stored_samples

__all__ = ["BAND_LEVEL", "Band", "Residuals", "fit_problem", "fitted_scene", "median_springs",
           "peak_residuals", "posterior_samples", "predictive_band"]

logger = logging.getLogger(__name__)

#: Central probability of the predictive band.
BAND_LEVEL = 0.95


@dataclass(frozen=True)
class Band:
    """A posterior-predictive band of the branches.

    Attributes
    ----------
    k : ndarray, shape (n_k,)
        Wavenumbers (rad/m).
    low_Hz, high_Hz : ndarray, shape (n_k, n_max)
        Lower and upper edges per branch slot (Hz), NaN where the slot is empty.
    level : float
        Central probability of the band (0.95).
    """

    k: np.ndarray
    low_Hz: np.ndarray
    high_Hz: np.ndarray
    level: float = BAND_LEVEL


def fitted_scene(scene: Scene, record: FitRecord) -> Scene:
    """`scene` as its fit saw it: the record's parameterisation and, where a comparison of
    parameterisations chose the interaction, its springs."""
    if record.interacting is not None:
        from .param_choice import Candidate, candidate_scene

        return candidate_scene(scene, Candidate(record.parameterisation, record.interacting))
    config = scene.fit or FitConfig()
    parameterisation = record.parameterisation or config.parameterisation
    return replace(scene, fit=replace(config, parameterisation=parameterisation))


def fit_problem(scene: Scene, peaks: Peaks, record: FitRecord) -> FitProblem:
    """The fit problem of a record: its model and parameterisation (:func:`fitted_scene`),
    without the films where the model choice dropped them.

    Raises
    ------
    InputError
        The scene's free parameters are not those of the record (the scene changed since
        the fit).
    """
    problem = build_problem(fitted_scene(scene, record), peaks, record.model)
    if not record.films_in_fit:
        problem = replace(problem, monolayer=without_layers(problem.monolayer),
                          contact_from_parameters=False)
    expected = record.chain.names
    if problem.names != expected:
        raise InputError(f"{scene.path}: the scene's free parameters {problem.names} are not "
                         f"those of the fit's result {expected}: refit (--refit)")
    return problem


def posterior_samples(fit_dir: str | Path, record: FitRecord, ndim: int) -> np.ndarray:
    """The posterior samples (sampling space, shape (n_samples, `ndim`)) of the chain in
    ``fit_dir/chain.h5``, burned in and thinned as `record` states.

    Raises
    ------
    InputError
        The chain is not the one the record summarises (other steps, parameters or samples).
    """
    chain_path = Path(fit_dir) / CHAIN_FILE
    summary = record.chain
    samples, n_steps = stored_samples(chain_path, summary.n_burn, summary.thin)
    if n_steps != summary.n_steps or samples.shape[1] != ndim:
        raise InputError(f"{chain_path}: the chain ({n_steps} steps) is not the one of "
                         f"{RESULT_FILE} ({summary.n_steps} steps): refit (--refit)")
    if samples.shape[0] != summary.n_samples:
        raise InputError(f"{Path(fit_dir)}: the chain's samples do not match {RESULT_FILE}: "
                         "refit (--refit)")
    return samples


def median_springs(problem: FitProblem, u: np.ndarray, n: int) -> dict:
    """The contact springs at the sampling-space point `u`, each repeated `n` times (one
    per wavenumber of a solve)."""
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
                    rng: np.random.Generator, level: float = BAND_LEVEL) -> Band:
    """The posterior-predictive band of the branches on `k`.

    For each posterior draw the branches are solved and a noise N(0, s) is added (s: the
    peaks' median sigma with the jitter); at each k, over the draws with the most common
    number of roots there (a branch entering at the c_T line moves the numbering), the
    central `level` interval of each branch slot. A k where fewer than 8 draws share the
    modal count, or that count is zero, is NaN (no band drawn there).
    """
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
class Residuals:
    """Each peak's residual from its most probable branch at the posterior median.

    Attributes
    ----------
    z : ndarray, shape (n_peaks,)
        (f - f_branch) / width, the width the likelihood's (sigma and jitter).
    low, high : ndarray, shape (n_peaks,)
        The 95 % posterior-predictive range of each residual.
    branch : ndarray of int, shape (n_peaks,)
        The most probable branch of each peak.
    halfwidth_Hz : ndarray, shape (n_peaks,)
        Im f (Hz) of that branch at the median (0: a bound branch).
    bulk_line : ndarray of bool, shape (n_peaks,), or None
        The most probable "branch" is a bulk-wave line (c_T k or c_L k,
        :mod:`monofit.inference.likelihood`); None without the bulk-line term.
    """

    z: np.ndarray
    low: np.ndarray
    high: np.ndarray
    branch: np.ndarray
    halfwidth_Hz: np.ndarray
    bulk_line: np.ndarray | None = None


def peak_residuals(problem: FitProblem, peaks: Peaks, scene: Scene, median_u: np.ndarray,
                   draws_u: np.ndarray, rng: np.random.Generator) -> Residuals:
    """Each peak's residual from its most probable branch at the posterior median, in units
    of its width, and the 95 % predictive interval of that residual over the draws."""
    from .likelihood import PeakLikelihood

    likelihood = PeakLikelihood.of_scene(problem, peaks, scene)
    centre = likelihood.terms(median_u[None, :])
    branch = np.argmax(centre.branch_probability[0], axis=1)
    rows = np.arange(len(peaks))
    # the data as the likelihood compares them (moved by record slopes, if any)
    f_data = likelihood.data_lines(problem.values(median_u[None, :]), 1)[0][0]
    f_centre = centre.f_model_Hz[0, rows, branch]
    width = centre.assigned_width_Hz(branch)
    z = (f_data - f_centre) / width
    spread = likelihood.terms(draws_u)
    bulk_line = None
    drawn = branch
    if centre.bulk_line_probability is not None:
        bulk_line = branch >= centre.f_model_Hz.shape[-1] - len(BULK_LINES)
        # the bulk lines are the last columns, also where the draws have more branches
        drawn = np.where(bulk_line, branch + spread.f_model_Hz.shape[-1]
                         - centre.f_model_Hz.shape[-1], branch)
    # each draw's line where the median's data sit: moved as the data are at the draw
    f_draws = spread.f_model_Hz[:, rows, drawn] + (
        f_data[None, :] - likelihood.data_lines(problem.values(draws_u), len(draws_u))[0])
    noise = np.stack([spread.assigned_width_Hz(drawn, i) for i in range(f_draws.shape[0])])
    draws = rng.standard_normal(f_draws.shape)
    if likelihood.t_dof is not None:  # a record model's Student-t lines
        nu = np.broadcast_to(likelihood.t_dof[None, :], f_draws.shape)
        finite = np.isfinite(nu)
        draws = np.where(finite, rng.standard_t(np.where(finite, nu, 3.0)), draws)
    predicted = (f_draws - f_centre) / width + draws * noise / width
    with np.errstate(invalid="ignore"):
        low, high = np.nanquantile(predicted, [0.025, 0.975], axis=0)
    return Residuals(z=z, low=low, high=high, branch=branch,
                     halfwidth_Hz=centre.halfwidth_model_Hz[0, rows, branch],
                     bulk_line=bulk_line)
