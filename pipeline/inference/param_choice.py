"""Parameters only where the data speak: compare the nested parameterisations of a scene by
an information criterion from the least squares, and by the evidence where that is needed.

Candidates (cheapest first). For spheres that can touch (the area per sphere is the
packing's, no sparser) both hypotheses about the sphere-sphere contacts are tried, whatever
the scene's ``interacting`` says; for sparse spheres only the isolated ones:

==================================  ==========================================  ===
candidate                           free contact parameters                      k
==================================  ==========================================  ===
``adhesion, isolated``              w (K_N, K_S by DMT/Mindlin; G_N = G_S = 0)   1
``single-adhesion, interacting``    w (all four springs; w_ss = w)               1
``stiffness, isolated``             K_N, K_S (G_N = G_S = 0)                     2
``adhesion, interacting``           w, w_ss: K_N and G_N free, K_S/K_N and       2
                                    G_S/G_N tied at their Mindlin values
``stiffness, interacting``          K_N, K_S, G_N, G_S                           4
==================================  ==========================================  ===

plus the nuisance parameters of the scene's ``[fit]`` (``jitter_Hz`` when free). Each is
fitted by :func:`monofit.inference.scene_fit.fit_least_squares` (the automatic model choice made for
the candidate's own springs, the same seed), which gives the maximum log-likelihood ln L of
the peaks. A candidate with a simpler one nested in it (adhesion in stiffness, one work of
adhesion in two) also searches locally from the simpler one's optimum, so that its ln L
cannot end below it. An interacting candidate's sphere-sphere springs range over their
prior (default 1/30 to 30 times the DMT/Mindlin value of equal works of adhesion);
G = 0 is the isolated candidate. With k free parameters and n peaks,

    AIC = 2 k - 2 ln L,        BIC = k ln n - 2 ln L.

The evidence Z = integral L(u) pi(u) du over the sampling space u (log springs, log works
of adhesion) is approximated for every candidate by Laplace's method at the least-squares
optimum, exactly for the quadratic expansion of f = ln L + ln pi:

    ln Z = f(u0) + g^T A^-1 g / 2 + (k / 2) ln 2 pi - ln det A / 2,

g and -A the gradient and Hessian of f at u0 by central differences (one batched forward
solve of 1 + 2 k^2 parameter sets), steps a tenth of the least-squares standard errors. It
is reported as unreliable where A is not positive definite (a direction the data do not
constrain), where the Gaussian is not well inside the prior (its standard deviation above
10 % of the prior's width, or the mode within 3 of them of a bound), or where it is not
Gaussian (ln p at the 1-sd points of its principal axes more than 0.25 off the quadratic:
narrow avoided crossings make the likelihood lumpy). Where it matters, that is for the
candidates the BIC cannot tell apart, the evidence of those with at most
:data:`GRID_MAX_PARAMETERS` (2) free parameters is integrated directly on a grid
(:func:`grid_log_evidence`: +-8 sd, the whole prior range along an unconstrained
parameter), and that value is used. In the fast comparison, the evidence of those with
more free parameters comes from the posterior method beyond the grid, importance sampling
from the Laplace proposal (:mod:`monofit.inference.importance`), where its draws are
accepted (Pareto k-hat < 0.7, ESS >= 1000); the chosen candidate's posterior reuses them.

What the candidates share (the fast comparison, ``share``). Where a candidate nested in a
fitted one is searched globally after its local look, the look is the global search's local
route from the nested optimum: its optimum replaces the global one where it ends higher
(the Nelder-Mead search from the nested optimum is not made), and the global search's
Nelder-Mead starts stop at the first that ends at the look's optimum
(:func:`monofit.inference.least_squares.least_squares`'s ``known_optimum``: the two routes
agree). The model choice before the fit depends only on the monolayer, the model asked for
and the shear speeds allowed, the same for all isolated and for all interacting candidates:
it is made once for each, and every model's forward call is timed once
(:func:`monofit.inference.scene_fit.fit_least_squares`'s ``choices``). For spheres that can
touch, the first two candidates are nested in nothing and neither search depends on the
other: the second is searched in a forked second process meanwhile (``parallel``), the
same computation (to the rounding of another memory layout: BLAS kernels can round an ulp
otherwise, which a search carries on).

The choice: the smallest BIC. Where other candidates lie within :data:`BIC_MARGIN` (2,
"not worth more than a bare mention") of it, the BIC cannot decide between them, and the
evidence does when it is known for all of them (grid, else reliable Laplace): the largest
ln Z, unless others lie within :data:`EVIDENCE_MARGIN` (1) of it. What remains tied goes to
the fewest free parameters, then to the scene's own ``interacting``, then to the smaller
BIC.

``[fit] parameterisation`` names one parameterisation to skip the comparison (the scene's
``interacting`` then stands); ``"auto"`` (the default) compares. The ``[fit.NAME]``
tables apply to the candidates that have NAME; the other hypothesis's sphere-sphere
parameters take the defaults of :mod:`monofit.inference.params`.
"""
from __future__ import annotations

import copyreg
import hashlib
import io
import logging
import math
import multiprocessing
import pickle
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import Any

import numpy as np
import pandas as pd

from ..errors import FitError, InputError
from ..formats.parameters import (
    FILM_PARAMETERS,
    NUISANCE_PARAMETERS,
    PARAMETERISATION_CHOICES,
    SPREAD_PARAMETERS,
    STIFFNESS_PARAMETERS,
    SUBSTRATE_PARAMETERS,
    FitConfig,
    contact_parameters,
)
from ..formats.record import FLAGGED_FAILURE_FRACTION, log_text
from ..models import DispersionError, packing_area
from .grid import grid_posterior
from .importance import importance_posterior
from .likelihood import LogPosterior
from .params import adhesion_unit_springs
from .scene_fit import LeastSquaresFit, fit_least_squares

__all__ = [
    "BIC_MARGIN",
    "DECISIVE_BIC",
    "FAST_SEARCH",
    "EVIDENCE_MARGIN",
    "LOOK_BUDGET",
    "GRID_MAX_PARAMETERS",
    "Candidate",
    "CandidateFit",
    "LaplaceEvidence",
    "ParameterisationComparison",
    "candidate_scene",
    "candidates",
    "compare_parameterisations",
    "comparison_markdown",
    "comparison_table",
    "grid_log_evidence",
    "information_criteria",
    "laplace_log_evidence",
]

logger = logging.getLogger(__name__)

#: Candidates whose BIC lies less than this above the smallest are not told apart by it.
BIC_MARGIN = 2.0
#: Candidates whose ln Z lies less than this below the largest are not told apart by it.
EVIDENCE_MARGIN = 1.0
#: Laplace steps, as a fraction of the least-squares standard error in the sampling space.
_STEP_FRACTION = 0.1
#: Laplace is reliable when the Gaussian's sd is below this fraction of the prior's width.
_WIDTH_FRACTION = 0.1
#: ... and when ln p at its 1-sd points is within this of the quadratic model's.
_GAUSSIAN_MISS = 0.25
#: The evidence of a candidate with at most this many free parameters is integrated on a
#: grid where it matters (:func:`grid_log_evidence`), Laplace's beyond.
GRID_MAX_PARAMETERS = 2
#: Fast comparison: a candidate nested in a fitted one whose local fit from the nested
#: optimum leaves its BIC more than this above the best so far is not searched globally
#: (6: "strong" on the scale of Kass & Raftery 1995, a Bayes factor of about 20).
DECISIVE_BIC = 6.0
#: Fast comparison: the global search by the number of free contact parameters (more: the
#: full search): Latin-hypercube candidates (at most the `n_candidates` asked for),
#: population members, evolution rounds per smoothing stage and Nelder-Mead starts (at most
#: the scene's), against 256, 32, 25 and 4 in full.
FAST_SEARCH = {1: {"n_candidates": 32, "population": 8, "rounds": 12, "n_starts": 2},
               2: {"n_candidates": 64, "population": 12, "rounds": 15, "n_starts": 2}}
#: Fast comparison: each Levenberg-Marquardt refinement of a local look from the nested
#: optimum stops as not converged after LOOK_BUDGET (k + 1) residual evaluations (k free
#: parameters; the refinement's own cap is 200 (k + 1)). One forward-difference iteration
#: costs k + 1, and the looks that converge on the benchmark scenes take 10-25 iterations;
#: a look that has not converged by 30 circles about a kink of the held branch assignment
#: (a peak whose branch leaves the spectrum) and fails as a look that cannot start does.
LOOK_BUDGET = 30

@dataclass(frozen=True)
class Candidate:
    """One parameterisation of the comparison.

    Attributes
    ----------
    parameterisation : str
        ``"stiffness"``, ``"adhesion"`` or ``"single-adhesion"``.
    interacting : bool
        Sphere-sphere springs G_N, G_S present (else zero).
    """

    parameterisation: str
    interacting: bool

    @property
    def name(self) -> str:
        """``"adhesion, isolated"``, ``"stiffness, interacting"`` ..."""
        return f"{self.parameterisation}, {'interacting' if self.interacting else 'isolated'}"


@dataclass(frozen=True)
class LaplaceEvidence:
    """Laplace approximation of the evidence (module docstring).

    Attributes
    ----------
    log_evidence : float or None
        ln Z (the peaks' density unit, 1/Hz^n); None when it cannot be formed.
    reliable : bool
    note : str
        Why it is not reliable, or ``""``.
    sd_u : ndarray, shape (k,), or None
        Standard deviations of the Gaussian in the sampling space (None without one).
    """

    log_evidence: float | None
    reliable: bool
    note: str = ""
    sd_u: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class CandidateFit:
    """A candidate's least-squares fit and its scores.

    Attributes
    ----------
    candidate : Candidate
    scene : Scene or None
        The scene as fitted (springs, ``[fit]`` and ``[contact]`` of the candidate).
    fit : monofit.inference.scene_fit.LeastSquaresFit or None
        None when the candidate could not be fitted (see `error`).
    n_peaks : int
    evidence : LaplaceEvidence or None
    grid_evidence : float or None
        ln Z integrated on a grid (:func:`grid_log_evidence`), where it was needed.
    error : str or None
        Why the candidate has no fit.
    wall_s : float
        Its least-squares (and evidence) wall time (s).
    grid : monofit.inference.grid.GridPosterior or None
        The adaptive grid `grid_evidence` came from (fast comparison): the posterior of
        the chosen candidate reuses it.
    importance : monofit.inference.importance.ImportancePosterior or None
        Importance draws made for the evidence of a candidate with more than
        :data:`GRID_MAX_PARAMETERS` free parameters (fast comparison, where it matters);
        the posterior of the chosen candidate reuses them.
    search : str
        How its optimum was found: ``"global"`` (Latin hypercube, population, Nelder-Mead,
        and the nested start where there is one) or ``"local"`` (from the nested optimum
        only: the BIC gap was decisive, :data:`DECISIVE_BIC`).
    n_candidates : int or None
        Latin-hypercube candidates of its global search (None: none made).
    """

    candidate: Candidate
    scene: Any
    fit: LeastSquaresFit | None
    n_peaks: int
    evidence: LaplaceEvidence | None = None
    grid_evidence: float | None = None
    error: str | None = None
    wall_s: float = 0.0
    grid: Any = None
    search: str = "global"
    n_candidates: int | None = None
    importance: Any = None

    @property
    def importance_evidence(self) -> float | None:
        """ln Z of the accepted importance draws (None without accepted ones)."""
        if self.importance is not None and self.importance.accepted:
            return float(self.importance.log_evidence)
        return None

    @property
    def ok(self) -> bool:
        return self.fit is not None

    @property
    def n_free(self) -> int:
        return self.fit.problem.ndim if self.ok else 0

    @property
    def log_likelihood(self) -> float:
        return self.fit.lsq.log_likelihood if self.ok else -math.inf

    @property
    def aic(self) -> float:
        return information_criteria(self.log_likelihood, self.n_free, self.n_peaks)[0]

    @property
    def bic(self) -> float:
        return information_criteria(self.log_likelihood, self.n_free, self.n_peaks)[1]

    @property
    def log_evidence(self) -> float | None:
        """The evidence the choice uses: the grid's, else the accepted importance draws',
        else Laplace's where reliable."""
        if self.grid_evidence is not None:
            return self.grid_evidence
        if self.importance_evidence is not None:
            return self.importance_evidence
        if self.evidence is not None and self.evidence.reliable:
            return self.evidence.log_evidence
        return None

    @property
    def evidence_method(self) -> str | None:
        """``"grid"``, ``"importance"``, ``"laplace"`` or None: where :attr:`log_evidence`
        comes from."""
        if self.grid_evidence is not None:
            return "grid"
        if self.importance_evidence is not None:
            return "importance"
        return "laplace" if self.log_evidence is not None else None

    def row(self) -> dict:
        """The candidate's row of the table (JSON-ready)."""
        row = {"candidate": self.candidate.name,
               "parameterisation": self.candidate.parameterisation,
               "interacting": self.candidate.interacting}
        if not self.ok:
            row.update(model=None, n_free=None, free=[], n_peaks=self.n_peaks,
                       log_likelihood=None, aic=None, bic=None, log_evidence_laplace=None,
                       evidence_reliable=False, evidence_note="", log_evidence_grid=None,
                       log_evidence=None, evidence_method=None, log_evidence_importance=None,
                       springs_N_per_m={}, search=self.search,
                       n_candidates=self.n_candidates,
                       wall_s=self.wall_s, error=self.error)
            return row
        values = self.fit.lsq.values
        springs = {name: float(values.get(name, 0.0)) for name in STIFFNESS_PARAMETERS}
        row.update(
            model=self.fit.model, n_free=self.n_free, free=list(self.fit.problem.names),
            n_peaks=self.n_peaks, log_likelihood=self.log_likelihood, aic=self.aic,
            bic=self.bic, log_evidence_laplace=self.evidence.log_evidence,
            evidence_reliable=self.evidence.reliable, evidence_note=self.evidence.note,
            log_evidence_grid=self.grid_evidence, log_evidence=self.log_evidence,
            evidence_method=self.evidence_method,
            log_evidence_importance=(None if self.importance is None
                                     else _finite_or_none(self.importance.log_evidence)),
            springs_N_per_m=springs, search=self.search, n_candidates=self.n_candidates,
            wall_s=self.wall_s, error=None)
        return row


@dataclass(frozen=True, eq=False)
class ParameterisationComparison:
    """The comparison and its choice (module docstring).

    Attributes
    ----------
    fits : tuple of CandidateFit
        In the order tried (cheapest first).
    chosen : int
        Index of the chosen candidate in `fits`.
    decided_by : str
        ``"BIC"``, ``"evidence (Laplace)"``, ``"fewest parameters"``, ``"only candidate"``
        or ``"forced: ..."``.
    reason : str
        One sentence: why this one.
    wall_s : float
        Wall time of the whole comparison (s).
    fast : bool
        Made the fast way (:func:`compare_parameterisations`).
    shared : bool
        The fast comparison shared work between its candidates (``share``).
    """

    fits: tuple[CandidateFit, ...]
    chosen: int
    decided_by: str
    reason: str
    wall_s: float = 0.0
    fast: bool = False
    shared: bool = False

    @property
    def chosen_candidate(self) -> Candidate:
        return self.fits[self.chosen].candidate

    @property
    def chosen_fit(self) -> LeastSquaresFit:
        return self.fits[self.chosen].fit

    @property
    def chosen_scene(self):
        return self.fits[self.chosen].scene

    def rows(self) -> list[dict]:
        """One row per candidate, with ``delta_aic``, ``delta_bic`` (to the smallest),
        ``delta_log_evidence`` (``log_evidence``, the one the choice uses, to the largest)
        and ``chosen``."""
        rows = [fit.row() for fit in self.fits]
        finite = [r for r in rows if r["bic"] is not None]
        best_aic = min((r["aic"] for r in finite), default=None)
        best_bic = min((r["bic"] for r in finite), default=None)
        best_z = max((r["log_evidence"] for r in finite if r["log_evidence"] is not None),
                     default=None)
        for i, r in enumerate(rows):
            ok = r["bic"] is not None
            r["delta_aic"] = r["aic"] - best_aic if ok else None
            r["delta_bic"] = r["bic"] - best_bic if ok else None
            z = r["log_evidence"]
            r["delta_log_evidence"] = z - best_z if (z is not None and best_z is not None) \
                else None
            r["chosen"] = i == self.chosen
        return rows

    def to_dict(self) -> dict:
        """``result.json``'s ``parameterisation_comparison``."""
        candidate = self.chosen_candidate
        return {
            "chosen": candidate.name,
            "parameterisation": candidate.parameterisation,
            "interacting": candidate.interacting,
            "decided_by": self.decided_by,
            "reason": self.reason,
            "criterion": (f"smallest BIC = k ln n - 2 ln L; within {BIC_MARGIN:g} of it, the "
                          "largest evidence ln Z (on a grid for k <= "
                          f"{GRID_MAX_PARAMETERS}, else, in the fast comparison, that of "
                          "accepted importance draws, else Laplace's); within "
                          f"{EVIDENCE_MARGIN:g} of that, the fewest free parameters k "
                          "(AIC = 2 k - 2 ln L reported)"),
            "rows": self.rows(),
            "wall_s": self.wall_s,
            "mode": "fast" if self.fast else "full",
            "search": (f"fast: global searches of {FAST_SEARCH[1]} (1 contact parameter), "
                       f"{FAST_SEARCH[2]} (2), else in full; a candidate "
                       "nested in a fitted one first fitted locally from its optimum (the "
                       "Levenberg-Marquardt refinement, the branch assignment recomputed), "
                       "not searched globally when its BIC then lies more than "
                       f"{DECISIVE_BIC:g} above the best, or more than {BIC_MARGIN:g} above "
                       "that of the one it contains when that one is the best so far; "
                       "evidence grids adaptive (monofit.inference.grid), importance draws "
                       "beyond two free parameters" + (
                           "; a global search after a local look takes the look as its local "
                           "route and stops its Nelder-Mead starts at the first that ends at "
                           "the look's optimum; the model choice before the fit made once "
                           "for the isolated and once for the interacting candidates"
                           if self.shared else "")) if self.fast else
                      "full: every candidate searched globally with all Latin-hypercube "
                      "points; fixed evidence grids",
        }

    def summary(self) -> str:
        """One line: the choice and why."""
        return f"{self.chosen_candidate.name} ({self.decided_by}): {self.reason}"


# --------------------------------------------------------------------------- scores


def information_criteria(log_likelihood: float, n_free: int, n_peaks: int) -> tuple[float, float]:
    """(AIC, BIC) = (2 k - 2 ln L, k ln n - 2 ln L) for k free parameters and n peaks."""
    return (2.0 * n_free - 2.0 * log_likelihood,
            n_free * math.log(n_peaks) - 2.0 * log_likelihood)


def laplace_log_evidence(likelihood, u0, stderr_u=None) -> LaplaceEvidence:
    """Laplace approximation of ln Z about `u0` (module docstring).

    Parameters
    ----------
    likelihood : monofit.inference.likelihood.PeakLikelihood
    u0 : ndarray, shape (k,)
        The optimum in the sampling space.
    stderr_u : ndarray, shape (k,), optional
        Standard errors there (NaN where unknown), which set the finite-difference steps;
        default 1e-3 of each prior's width.
    """
    problem = likelihood.problem
    u0 = np.asarray(u0, dtype=float)
    k = u0.size
    span = problem.u_upper - problem.u_lower
    step = np.full(k, 1e-3) * span
    if stderr_u is not None:
        stderr_u = np.asarray(stderr_u, dtype=float)
        good = np.isfinite(stderr_u) & (stderr_u > 0)
        step = np.where(good, _STEP_FRACTION * np.where(good, stderr_u, 1.0), step)
    points = [u0]
    for i in range(k):
        for sign in (1.0, -1.0):
            points.append(u0 + sign * step[i] * np.eye(k)[i])
    pairs = [(i, j) for i in range(k) for j in range(i + 1, k)]
    for i, j in pairs:
        for si, sj in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
            points.append(u0 + si * step[i] * np.eye(k)[i] + sj * step[j] * np.eye(k)[j])
    points = np.array(points)
    if not problem.in_bounds(points).all():
        return LaplaceEvidence(None, False, "the optimum lies at a prior bound")
    f = likelihood(points) + problem.log_prior(points)
    if not np.all(np.isfinite(f)):
        return LaplaceEvidence(None, False, "ln L is not finite about the optimum")
    f0 = f[0]
    plus, minus = f[1:2 * k + 1:2], f[2:2 * k + 1:2]
    gradient = (plus - minus) / (2 * step)
    hessian = np.diag((plus - 2 * f0 + minus) / step**2)
    corners = f[2 * k + 1:].reshape(-1, 4)
    for (i, j), (pp, pm, mp, mm) in zip(pairs, corners):
        hessian[i, j] = hessian[j, i] = (pp - pm - mp + mm) / (4 * step[i] * step[j])
    precision = -hessian
    try:
        cholesky = np.linalg.cholesky(precision)
    except np.linalg.LinAlgError:
        return LaplaceEvidence(None, False, "the Hessian is not negative definite: a "
                               "direction the data do not constrain")
    covariance = np.linalg.inv(precision)
    shift = covariance @ gradient
    log_det = 2.0 * float(np.sum(np.log(np.diag(cholesky))))
    log_z = float(f0 + 0.5 * gradient @ shift + 0.5 * k * math.log(2 * math.pi)
                  - 0.5 * log_det)
    sd = np.sqrt(np.diag(covariance))
    mode = u0 + shift
    notes = []
    wide = [p.name for p, s, w in zip(problem.free, sd, span) if s > _WIDTH_FRACTION * w]
    if wide:
        notes.append(f"posterior wider than {_WIDTH_FRACTION:g} of the prior in "
                     f"{', '.join(wide)}")
    near = [p.name for p, m, s, lo, hi in zip(problem.free, mode, sd, problem.u_lower,
                                               problem.u_upper)
            if m - 3 * s < lo or m + 3 * s > hi]
    if near:
        notes.append(f"mode within 3 sd of a prior bound in {', '.join(near)}")
    else:
        # Is it Gaussian? ln p at the 1-sd points of each principal axis, against the
        # quadratic model's f(mode) - 1/2.
        values, vectors = np.linalg.eigh(covariance)
        axes = (np.sqrt(np.clip(values, 0.0, None)) * vectors).T
        probes = np.concatenate([mode + axes, mode - axes])
        if problem.in_bounds(probes).all():
            f_probe = likelihood(probes) + problem.log_prior(probes)
            miss = float(np.max(np.abs(f_probe - (f0 + 0.5 * gradient @ shift - 0.5))))
            if not miss <= _GAUSSIAN_MISS:
                notes.append(f"not Gaussian: ln p at 1 sd off the quadratic by {miss:.2g}")
    return LaplaceEvidence(log_z, not notes, "; ".join(notes), sd)


def grid_log_evidence(likelihood, center_u, sd_u, half_width: float = 8.0) -> float | None:
    """ln Z by the trapezoid rule on a grid (one or two free parameters).

    The box is `center_u` +- `half_width` `sd_u` in the sampling space, clipped to the
    prior bounds (outside them the prior is zero), the whole prior range along a
    parameter whose sd is unknown (NaN: a direction the data do not constrain);
    201 points a side for one parameter, 61 for two. None for more than two parameters.
    """
    problem = likelihood.problem
    k = problem.ndim
    if k > 2:
        return None
    n = 201 if k == 1 else 61
    center_u = np.asarray(center_u, dtype=float)
    sd_u = np.asarray(sd_u, dtype=float)
    known = np.isfinite(sd_u) & (sd_u > 0)
    half = half_width * np.where(known, sd_u, 0.0)
    low = np.where(known, np.maximum(center_u - half, problem.u_lower), problem.u_lower)
    high = np.where(known, np.minimum(center_u + half, problem.u_upper), problem.u_upper)
    axes = [np.linspace(lo, hi, n) for lo, hi in zip(low, high)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, k)
    f = np.concatenate([likelihood(chunk) + problem.log_prior(chunk)
                        for chunk in np.array_split(grid, max(1, len(grid) // 512))])
    if not np.isfinite(f).any():
        return None
    top = float(np.max(f))
    values = np.exp(f - top).reshape((n,) * k)
    for axis in axes:
        values = np.trapezoid(values, axis, axis=0)
    return top + math.log(float(values)) if values > 0 else None


# --------------------------------------------------------------------------- candidates


def _touching(monolayer) -> bool:
    """The spheres can touch: the area per sphere is the packing's (no sparser)."""
    return monolayer.area_per_sphere <= packing_area(monolayer.packing,
                                                     monolayer.diameter) * (1 + 1e-9)


def candidates(scene) -> tuple[Candidate, ...]:
    """The candidates of a scene, cheapest first (module docstring)."""
    declared = not scene.monolayer.is_isolated
    interactions = (False, True) if _touching(scene.monolayer) else (declared,)
    order = (Candidate("adhesion", False), Candidate("single-adhesion", True),
             Candidate("stiffness", False), Candidate("adhesion", True),
             Candidate("stiffness", True))
    return tuple(c for c in order if c.interacting in interactions)


def candidate_scene(scene, candidate: Candidate):
    """`scene` as the candidate fits it: its ``[fit]`` parameterisation, only the
    ``[fit.NAME]`` tables of its parameters, and springs G_N, G_S switched on (guessed
    from K_N, K_S by the DMT/Mindlin ratios of equal works of adhesion) or off."""
    monolayer = scene.monolayer
    contact = dict(scene.contact)
    if candidate.interacting and monolayer.is_isolated:
        unit = adhesion_unit_springs(monolayer, interacting=True)
        monolayer = monolayer.with_stiffness(G_N=monolayer.K_N * unit["G_N"] / unit["K_N"],
                                             G_S=monolayer.K_S * unit["G_S"] / unit["K_S"])
    elif not candidate.interacting and not monolayer.is_isolated:
        monolayer = monolayer.with_stiffness(G_N=0.0, G_S=0.0)
        for key in ("G_N_N_per_m", "G_S_N_per_m"):
            contact.pop(key, None)
    config = scene.fit or FitConfig()
    keep = (*contact_parameters(candidate.parameterisation, candidate.interacting),
            *NUISANCE_PARAMETERS, *SUBSTRATE_PARAMETERS, *FILM_PARAMETERS,
            *(() if candidate.interacting else SPREAD_PARAMETERS))
    tables = {name: spec for name, spec in config.parameters.items() if name in keep}
    fit = replace(config, parameterisation=candidate.parameterisation,
                  parameters=MappingProxyType(tables))
    return replace(scene, monolayer=monolayer, contact=MappingProxyType(contact), fit=fit)


# --------------------------------------------------------------------------- comparison


def compare_parameterisations(
    scene,
    peaks,
    *,
    parameterisation: str | None = None,
    model: str | None = None,
    seed=0,
    n_starts: int | None = None,
    n_candidates: int = 256,
    verify: bool = True,
    fast: bool = False,
    drop_layers: bool = False,
    local_look: str = "levenberg-marquardt",
    early_stop: bool = True,
    share: bool = True,
    parallel: bool = True,
) -> ParameterisationComparison:
    """Fit each candidate by least squares and choose one (module docstring).

    Parameters
    ----------
    scene : Scene
    peaks : Peaks
    parameterisation : str, optional
        ``"auto"`` compares; a parameterisation name fits only it (with the scene's
        ``interacting``). Default: the scene's ``fit.parameterisation``.
    model, seed, n_starts, n_candidates, verify, drop_layers
        As :func:`monofit.inference.scene_fit.fit_least_squares` (every candidate the same seed).
    fast : bool
        Compare without refitting every candidate from scratch: a candidate with one or
        two free contact parameters is searched with the smaller global search of
        :data:`FAST_SEARCH` (Latin-hypercube points, population, rounds, starts); a candidate nested
        in a fitted one is first
        fitted locally from the nested optimum (the Levenberg-Marquardt refinement with the
        branch assignment recomputed: ``least_squares(local="levenberg-marquardt")``, each
        refinement capped at :data:`LOOK_BUDGET` (k + 1) evaluations; from the candidate
        nested in the nested one where that could not be fitted), and
        not searched globally when its BIC then lies more than :data:`DECISIVE_BIC` above
        the best so far, or more than :data:`BIC_MARGIN` above that of the candidate nested
        in it when that one is the best so far (the extra parameters do not pay for
        themselves at the best optimum: the early stop); where that local fit cannot start
        and the best candidate so far leaves most peaks unexplained, it is searched
        globally (:func:`_best_unexplained`); the evidence
        grids are the adaptive ones of :mod:`monofit.inference.grid`, kept for the
        posterior. False (default): every candidate searched in full, fixed grids.
    local_look : {"levenberg-marquardt", "nelder-mead"}
        Fast comparison: the local fit of a nested candidate from the nested optimum
        (:func:`monofit.inference.least_squares.least_squares`'s ``local``); Nelder-Mead
        is the slower look of before, kept for the benchmark's before/after.
    early_stop : bool
        Fast comparison: the early stop above (False: only the :data:`DECISIVE_BIC`
        rule, as before; for the benchmark).
    share : bool
        Fast comparison: share work between the candidates (module docstring, "What the
        candidates share"): a global search after a local look takes the look as its local
        route from the nested optimum and stops its Nelder-Mead starts at the first that
        ends at the look's optimum, and the model choices before the fit and the forward
        call times are made once. False: each candidate on its own, as before (for the
        benchmark, :mod:`monofit._bench.comparison_bench`).
    parallel : bool
        Fast comparison with `share`: where the first two candidates are nested in nothing
        (spheres that can touch: ``adhesion, isolated`` and ``single-adhesion,
        interacting``), search the second in a forked second process while this one
        searches the first (the same computation, to the rounding of another memory
        layout; where no process can be forked, or other threads run here, one after the
        other). False: one after the other.

    Returns
    -------
    ParameterisationComparison

    Raises
    ------
    InputError
        An unknown `parameterisation`, or bad input every candidate meets.
    monofit.errors.FitError, monofit.models.DispersionError
        No candidate could be fitted (the first candidate's error).
    """
    clock = time.perf_counter()
    config = scene.fit or FitConfig()
    requested = parameterisation or config.parameterisation
    if requested not in PARAMETERISATION_CHOICES:
        raise InputError(f"parameterisation {requested!r} is not one of "
                         f"{', '.join(PARAMETERISATION_CHOICES)}")
    if requested == "auto":
        tried = candidates(scene)
    else:
        tried = (Candidate(requested, not scene.monolayer.is_isolated),)
        unused = set(config.parameters) - set(candidate_scene(scene, tried[0]).fit.parameters)
        if unused:
            logger.warning("%s: parameterisation %r: the tables [fit.%s] are not used",
                           scene.path, requested, "], [fit.".join(sorted(unused)))
    fits, first_error = [], None
    # model choices and forward-call times shared by the candidates
    choices = {} if fast and share else None
    ahead = {}   # candidates searched in a second process meanwhile
    if fast and share and parallel and len(tried) > 1 and not any(
            _NESTED_IN.get(c) for c in tried[:2]):
        # The first two candidates are nested in nothing: each is searched globally, and
        # neither search depends on the other's. The second runs in a second process
        # while this one searches the first: the same computation (to the rounding of
        # another memory layout).
        second = tried[1]
        second_scene = candidate_scene(scene, second)
        options, _ = _search_options(second, second_scene, fast, n_starts, n_candidates)
        def search_second():
            begun = time.perf_counter()
            fitted = _global_fit(second_scene, peaks, second, None, None, model=model,
                                 seed=seed, verify=verify, drop_layers=drop_layers,
                                 choices=choices, **options)
            return fitted, choices, time.perf_counter() - begun

        handle = _in_child(search_second)
        if handle is not None:
            ahead[second] = handle
    for candidate in tried:
        start = time.perf_counter()
        fitted_scene = candidate_scene(scene, candidate)
        nested = _nested_start(candidate, fits)
        search, used = "global", n_candidates
        look = None   # the local look's fit, where one was made and not kept alone
        try:
            fitted = None
            if fast and nested is not None:
                search, used = "local", None   # what an error row reports
                try:
                    fitted = _local_look(fitted_scene, peaks, candidate, fits, local_look,
                                         model=model, seed=seed, n_starts=n_starts,
                                         verify=verify, start=nested, global_search=False,
                                         drop_layers=drop_layers, choices=choices)
                except FitError as exc:
                    unexplained = _best_unexplained(fits)
                    if unexplained is None:
                        raise
                    logger.info("candidate %s: the local fit from the nested optimum failed "
                                "(%s), and the best candidate so far explains only %d of the "
                                "%d peaks: global search", candidate.name, exc,
                                len(peaks) - unexplained, len(peaks))
                    search, used = "global", n_candidates
            if fitted is not None:
                bic = information_criteria(fitted.lsq.log_likelihood, fitted.problem.ndim,
                                           len(peaks))[1]
                best = min((f.bic for f in fits if f.ok), default=math.inf)
                gap = bic - best
                over_parent = bic - _nested_bic(candidate, fits)
                if gap > DECISIVE_BIC:
                    logger.info("candidate %s: BIC %.3g above the best after the local fit "
                                "from the nested optimum: no global search", candidate.name,
                                gap)
                elif (early_stop and over_parent > BIC_MARGIN
                      and _nested_bic(candidate, fits) <= best):
                    logger.info("candidate %s: BIC %.3g above the best candidate it contains "
                                "after the local fit from its optimum (its extra parameters "
                                "do not pay for themselves there): no global search",
                                candidate.name, over_parent)
                else:
                    look = fitted if share else None
                    fitted, search, used = None, "global", n_candidates
            if fitted is None:
                options, used = _search_options(candidate, fitted_scene, fast, n_starts,
                                                n_candidates)
                if candidate in ahead:
                    fitted, seconds = _merged(ahead.pop(candidate).result(), choices)
                    start = time.perf_counter() - seconds   # its row: its own search time
                if fitted is None:
                    fitted = _global_fit(fitted_scene, peaks, candidate, nested, look,
                                         model=model, seed=seed, verify=verify,
                                         drop_layers=drop_layers, choices=choices,
                                         **options)
        except (InputError, FitError, DispersionError) as exc:
            if len(tried) == 1:
                raise
            first_error = first_error or exc
            logger.info("candidate %s not fitted: %s", candidate.name, exc)
            fits.append(CandidateFit(candidate, fitted_scene, None, len(peaks),
                                     error=f"{type(exc).__name__}: {exc}",
                                     wall_s=time.perf_counter() - start, search=search,
                                     n_candidates=used))
            continue
        evidence = laplace_log_evidence(fitted.likelihood, fitted.lsq.u, fitted.lsq.stderr_u)
        fits.append(CandidateFit(candidate, fitted_scene, fitted, len(peaks), evidence,
                                 wall_s=time.perf_counter() - start, search=search,
                                 n_candidates=used))
        logger.info("candidate %s: ln L = %s, k = %d, BIC = %s, ln Z = %s",
                    candidate.name, log_text(fits[-1].log_likelihood), fits[-1].n_free,
                    log_text(fits[-1].bic), log_text(evidence.log_evidence))
    if not any(f.ok for f in fits):
        raise first_error
    if requested != "auto":
        where = ("fit.parameterisation" if parameterisation is None else "the parameterisation "
                 "option")
        return ParameterisationComparison(
            tuple(fits), 0, f"forced: {where} = {requested!r}",
            "no comparison asked for (parameterisation = \"auto\" compares)",
            time.perf_counter() - clock, fast)
    fits = _grid_where_it_matters(fits, adaptive=fast)
    chosen, decided_by, reason = _choose(fits, declared=not scene.monolayer.is_isolated)
    if fits[chosen].candidate.interacting != (not scene.monolayer.is_isolated):
        logger.warning("%s: the peaks are better explained by %s spheres than by the scene's "
                       "monolayer.interacting = %s", scene.name,
                       "interacting" if fits[chosen].candidate.interacting else "isolated",
                       str(not scene.monolayer.is_isolated).lower())
    return ParameterisationComparison(tuple(fits), chosen, decided_by, reason,
                                      time.perf_counter() - clock, fast,
                                      shared=fast and share)


#: The simpler candidate each one contains (same likelihood on a subset of its parameters).
_NESTED_IN = {
    Candidate("stiffness", False): Candidate("adhesion", False),
    Candidate("adhesion", True): Candidate("single-adhesion", True),
    Candidate("stiffness", True): Candidate("adhesion", True),
}


def _nested_fit(candidate: Candidate, fits):
    """The fitted simpler candidate nested in `candidate`: the one nested directly, or,
    when that one could not be fitted, the one nested in it (nesting is transitive: a
    single work of adhesion is two equal ones, which are four springs at their DMT/Mindlin
    ratios); None without one."""
    parent = _NESTED_IN.get(candidate)
    while parent is not None:
        done = [f for f in fits if f.candidate == parent and f.ok]
        if done:
            return done[0]
        parent = _NESTED_IN.get(parent)
    return None


def _nested_start(candidate: Candidate, fits) -> dict | None:
    """The optimum of the simpler candidate nested in `candidate` (:func:`_nested_fit`), as
    a second start, so that the richer fit cannot end below where the simpler one ended."""
    done = _nested_fit(candidate, fits)
    if done is None:
        return None
    values = dict(done.fit.lsq.values)
    values.setdefault("sphere_work_of_adhesion_J_m2", values.get("work_of_adhesion_J_m2"))
    return values


def _local_look(scene, peaks, candidate: Candidate, fits, local_look: str, **options):
    """The fast comparison's local fit of `candidate` from its nested optimum. Where the
    Levenberg-Marquardt look cannot start (too few peaks on a branch there), Nelder-Mead
    looks instead, unless the nested candidate lies more than DECISIVE_BIC above the best
    (then neither could make this one the choice: the FitError stands, the row says why)."""
    budget = {"refine_budget": LOOK_BUDGET} if local_look == "levenberg-marquardt" else {}
    try:
        return fit_least_squares(scene, peaks, local=local_look, **budget, **options)
    except FitError:
        best = min((f.bic for f in fits if f.ok), default=math.inf)
        if local_look == "nelder-mead" or _nested_bic(candidate, fits) - best > DECISIVE_BIC:
            raise
        logger.info("candidate %s: the Levenberg-Marquardt look cannot start: Nelder-Mead",
                    candidate.name)
        return fit_least_squares(scene, peaks, local="nelder-mead", **options)


def _search_options(candidate: Candidate, scene, fast: bool, n_starts, n_candidates):
    """The options of `candidate`'s global search (:func:`fit_least_squares`'s) and the
    number of its Latin-hypercube points: the smaller search of :data:`FAST_SEARCH` in the
    fast comparison, else the full one."""
    k = len(contact_parameters(candidate.parameterisation, candidate.interacting))
    if not (fast and k in FAST_SEARCH):
        return {"n_starts": n_starts, "n_candidates": n_candidates}, n_candidates
    options = dict(FAST_SEARCH[k])
    used = min(n_candidates, options.pop("n_candidates"))
    most = (scene.fit or FitConfig()).n_starts if n_starts is None else n_starts
    options.update(n_starts=min(most, options["n_starts"]), n_candidates=used)
    return options, used


def _mapping_proxy(items: dict) -> MappingProxyType:
    return MappingProxyType(items)


def _reduce_mapping_proxy(proxy):
    return _mapping_proxy, (dict(proxy),)


class _Child:
    """A function's result computed in a forked process (:func:`_in_child`)."""

    def __init__(self, process, connection) -> None:
        self._process, self._connection = process, connection

    def result(self):
        """The function's value; its InputError, FitError or DispersionError raised here;
        None where the process failed otherwise (logged: the caller computes it itself)."""
        try:
            kind, value = pickle.loads(self._connection.recv_bytes())
        except (EOFError, OSError, pickle.UnpicklingError) as exc:
            kind, value = "failed", f"no result from it ({type(exc).__name__}: {exc})"
        finally:
            self._connection.close()
            self._process.join()
        if kind == "value":
            return value
        if kind == "error":
            raise value
        logger.warning("comparison: the second process failed (%s): the candidate is "
                       "searched here instead", value)
        return None


def _in_child(function):
    """Start ``function()`` in a forked process; a :class:`_Child` for its result, or None
    where no process can be forked (no ``fork`` start method, a daemonic process) or should
    be: where other threads run here (a threaded worker), for a fork copies only this one,
    and a lock another thread held would never be released in the child."""
    if threading.active_count() > 1:
        logger.info("comparison: other threads run here: no second process")
        return None
    try:
        context = multiprocessing.get_context("fork")
    except ValueError:
        return None
    receive, send = context.Pipe(duplex=False)

    def run():
        receive.close()
        try:
            payload = ("value", function())
        except (InputError, FitError, DispersionError) as exc:
            payload = ("error", exc)
        except Exception as exc:  # noqa: BLE001 -- reported to the parent, which says so
            payload = ("failed", f"{type(exc).__name__}: {exc}")
        buffer = io.BytesIO()
        pickler = pickle.Pickler(buffer, protocol=pickle.HIGHEST_PROTOCOL)
        pickler.dispatch_table = copyreg.dispatch_table.copy()
        pickler.dispatch_table[MappingProxyType] = _reduce_mapping_proxy
        pickler.dump(payload)
        send.send_bytes(buffer.getvalue())
        send.close()

    process = context.Process(target=run, daemon=True)
    try:
        process.start()
    except (AssertionError, OSError) as exc:   # a daemonic process may not have children
        logger.info("comparison: no second process (%s): one candidate after the other", exc)
        receive.close()
        send.close()
        return None
    send.close()
    return _Child(process, receive)


def _merged(result, choices):
    """The fit of a candidate searched in the second process and the wall seconds of its
    search there ((None, 0) where that process failed), its model choices and forward-call
    times added to `choices` where this process has none yet."""
    if result is None:
        return None, 0.0
    fitted, theirs, seconds = result
    if choices is not None and theirs is not None:
        for key, value in theirs.items():
            if key == "timings":
                for label, call_s in value.items():
                    choices.setdefault("timings", {}).setdefault(label, call_s)
            else:
                choices.setdefault(key, value)
    return fitted, seconds


def _global_fit(scene, peaks, candidate: Candidate, nested, look, **options):
    """The global search of `candidate` (:func:`fit_least_squares`), with the local route
    from the nested optimum `nested` (None: none).

    Without a `look` that route is a Nelder-Mead search from `nested` after the global one,
    whose optimum it replaces where it ends higher. With the fast comparison's local look
    from `nested` already made (its fit), the look is that route: it replaces the global
    optimum where it ends higher, and the global search's Nelder-Mead starts stop at the
    first that ends at the look's optimum (the routes agree; ``known_optimum``). Where the
    global search settles on another model than the look's, the Nelder-Mead route from
    `nested` is taken as without a look.
    """
    if look is None:
        return fit_least_squares(scene, peaks, start=nested, **options)
    fitted = fit_least_squares(scene, peaks, known_optimum=look, **options)
    if (fitted.model, fitted.layers_dropped) != (look.model, look.layers_dropped):
        logger.info("candidate %s: the global search's model %s is not the local look's %s: "
                    "the Nelder-Mead route from the nested optimum instead", candidate.name,
                    fitted.model, look.model)
        return fit_least_squares(scene, peaks, start=nested, **options)
    if look.lsq.log_likelihood > fitted.lsq.log_likelihood:
        logger.info("candidate %s: the local look from the nested optimum ends higher than "
                    "the global search, by %.3g in ln L", candidate.name,
                    look.lsq.log_likelihood - fitted.lsq.log_likelihood)
        return look
    return fitted


def _best_unexplained(fits) -> int | None:
    """The number of peaks the best fitted candidate so far (smallest BIC) leaves to the
    outlier term at its optimum (posterior outlier probability above 1/2), when that is more
    than :data:`~monofit.formats.record.FLAGGED_FAILURE_FRACTION` of them (the fit would
    fail); None otherwise, or without a fitted candidate.

    The fast comparison skips a richer candidate whose local fit cannot start from its nested
    optimum when the nested one lies far above the best (:func:`_local_look`): the extra
    parameters are taken not to pay for themselves. That holds where the best candidate
    explains the peaks, for then a richer one can gain only within their noise. Where the
    best leaves most peaks unexplained (a branch bent by a spring it does not have: the
    touching spheres' G_N seen as isolated spheres), a richer candidate can gain without
    bound, and its nested optimum, of other ratios, is no guide: it is searched globally.
    """
    ok = [f for f in fits if f.ok]
    if not ok:
        return None
    best = min(ok, key=lambda f: f.bic)
    terms = best.fit.likelihood.terms(np.asarray(best.fit.lsq.u, float)[None, :])
    unexplained = int(np.sum(terms.outlier_probability[0] > 0.5))
    n_peaks = terms.outlier_probability.shape[1]
    return unexplained if unexplained > FLAGGED_FAILURE_FRACTION * n_peaks else None


def _nested_bic(candidate: Candidate, fits) -> float:
    """BIC of the fitted simpler candidate nested in `candidate` (:func:`_nested_fit`; inf
    without one)."""
    done = _nested_fit(candidate, fits)
    return math.inf if done is None else done.bic


def _near(fits) -> list[int]:
    """Indices of the fitted candidates within BIC_MARGIN of the smallest BIC."""
    ok = [i for i, f in enumerate(fits) if f.ok]
    best = min((fits[i].bic for i in ok), default=math.inf)
    return [i for i in ok if fits[i].bic - best < BIC_MARGIN]


def _grid_where_it_matters(fits, adaptive: bool = False) -> list:
    """Integrate the evidence on a grid for the candidates the BIC cannot tell apart (when
    there are several) that have at most GRID_MAX_PARAMETERS free parameters; `adaptive`:
    on the adaptive grid of :mod:`monofit.inference.grid` (kept in ``CandidateFit.grid``),
    else on the fixed one of :func:`grid_log_evidence`."""
    near = _near(fits)
    if len(near) < 2:
        return fits
    fits = list(fits)
    for i in near:
        fit = fits[i]
        if fit.n_free > GRID_MAX_PARAMETERS:
            if adaptive:
                fits[i] = _importance_evidence(fit)
            continue
        start = time.perf_counter()
        sd = fit.fit.lsq.stderr_u
        if fit.evidence.sd_u is not None:   # the wider of the two where both are known
            sd = np.fmax(sd, fit.evidence.sd_u)
        table = None
        if adaptive:
            problem = fit.fit.problem
            try:
                table = grid_posterior(LogPosterior(fit.fit.likelihood), problem.names,
                                       fit.fit.lsq.u, sd, problem.u_lower, problem.u_upper)
            except ValueError as exc:
                logger.info("candidate %s: no grid evidence: %s", fit.candidate.name, exc)
            grid = None if table is None else table.log_evidence
        else:
            grid = grid_log_evidence(fit.fit.likelihood, fit.fit.lsq.u, sd)
        fits[i] = replace(fit, grid_evidence=grid, grid=table,
                          wall_s=fit.wall_s + time.perf_counter() - start)
        logger.info("candidate %s: ln Z on a grid %s (Laplace %s)", fit.candidate.name,
                    log_text(grid), log_text(fit.evidence.log_evidence))
    return fits


def _importance_evidence(fit: CandidateFit) -> CandidateFit:
    """`fit` with importance draws about its optimum (their ln Z is its evidence where they
    are accepted; :mod:`monofit.inference.importance`), seeded from its optimum's digest so
    that a rerun draws the same."""
    start = time.perf_counter()
    problem, lsq = fit.fit.problem, fit.fit.lsq
    seed = int.from_bytes(hashlib.sha256(np.ascontiguousarray(lsq.u).tobytes()).digest()[:8],
                          "little")
    draws = importance_posterior(LogPosterior(fit.fit.likelihood), problem.names, lsq.u,
                                 problem.u_lower, problem.u_upper, np.random.default_rng(seed),
                                 stderr_u=lsq.stderr_u)
    if draws is None:
        logger.info("candidate %s: no importance evidence (no Laplace proposal)",
                    fit.candidate.name)
        return replace(fit, wall_s=fit.wall_s + time.perf_counter() - start)
    logger.info("candidate %s: %s; ln Z %s (Laplace %s)", fit.candidate.name, draws.message,
                log_text(draws.log_evidence), log_text(fit.evidence.log_evidence))
    return replace(fit, importance=draws, wall_s=fit.wall_s + time.perf_counter() - start)


def _finite_or_none(value) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def _choose(fits, declared: bool) -> tuple[int, str, str]:
    ok = [i for i, f in enumerate(fits) if f.ok]
    if len(ok) == 1:
        return ok[0], "only candidate", "every other candidate failed to fit"
    best = min(ok, key=lambda i: fits[i].bic)
    near = _near(fits)
    if len(near) == 1:
        runner = min((i for i in ok if i != best), key=lambda i: fits[i].bic)
        return best, "BIC", (f"the smallest BIC, {fits[runner].bic - fits[best].bic:.3g} "
                             f"below the next ({fits[runner].candidate.name})")

    def simplest(indices):
        return min(indices, key=lambda i: (fits[i].n_free,
                                           fits[i].candidate.interacting != declared,
                                           fits[i].bic))

    names = ", ".join(fits[i].candidate.name for i in near)
    if all(fits[i].log_evidence is not None for i in near):
        top = max(near, key=lambda i: fits[i].log_evidence)
        z = fits[top].log_evidence
        close = [i for i in near if z - fits[i].log_evidence < EVIDENCE_MARGIN]
        methods = " and ".join(sorted({fits[i].evidence_method for i in near}))
        if len(close) == 1:
            second = max(fits[i].log_evidence for i in near if i != top)
            return top, f"evidence ({methods})", (
                f"BIC within {BIC_MARGIN:g} for {names}; the largest evidence, "
                f"ln Z {z - second:.3g} above the next")
        chosen = simplest(close)
        return chosen, "fewest parameters", (
            f"BIC within {BIC_MARGIN:g} and ln Z within {EVIDENCE_MARGIN:g} for "
            f"{', '.join(fits[i].candidate.name for i in close)}: the data cannot tell them "
            "apart, the fewest free parameters kept")
    chosen = simplest(near)
    return chosen, "fewest parameters", (
        f"BIC within {BIC_MARGIN:g} for {names} and no reliable evidence for all of them: "
        "the fewest free parameters kept")


# --------------------------------------------------------------------------- reports


_COLUMNS = ("candidate", "model", "n_free", "log_likelihood", "aic", "bic", "delta_aic",
            "delta_bic", "log_evidence_laplace", "evidence_reliable", "log_evidence_grid",
            "log_evidence", "evidence_method", "delta_log_evidence", "chosen", "wall_s",
            "error")


def _rows(source) -> list[dict]:
    if isinstance(source, ParameterisationComparison):
        return source.rows()
    if isinstance(source, Mapping):
        if "parameterisation_comparison" in source:
            source = source["parameterisation_comparison"]
        return list(source["rows"])
    raise TypeError("`source` must be a ParameterisationComparison, a result.json document "
                    f"or its parameterisation_comparison, got {type(source).__name__}")


def comparison_table(source) -> pd.DataFrame:
    """The comparison as a table, one row per candidate.

    Parameters
    ----------
    source : ParameterisationComparison, or dict
        The comparison, a ``result.json`` document, or its ``parameterisation_comparison``.

    Returns
    -------
    pandas.DataFrame
        Columns ``candidate``, ``model``, ``n_free``, ``log_likelihood``, ``aic``, ``bic``,
        ``delta_aic``, ``delta_bic``, ``log_evidence_laplace``, ``evidence_reliable``,
        ``log_evidence_grid``, ``log_evidence`` (the one the choice uses),
        ``evidence_method``, ``delta_log_evidence``, ``chosen``, ``wall_s``, ``error``,
        and the least-squares
        springs ``K_N_N_per_m`` ... ``G_S_N_per_m`` (N/m; derived ones included).
    """
    records = []
    for row in _rows(source):
        record = {key: row.get(key) for key in _COLUMNS}
        record.update(row.get("springs_N_per_m") or {})
        records.append(record)
    return pd.DataFrame.from_records(records)


def comparison_markdown(source) -> str:
    """The comparison as a Markdown table (the chosen row in bold); `source` as for
    :func:`comparison_table`."""

    def number(value, digits=".2f"):
        return "" if value is None or (isinstance(value, float) and not math.isfinite(value)) \
            else format(value, digits)

    lines = [("| candidate | model | k | ln L | AIC | BIC | dBIC | ln Z (Laplace) | ln Z (grid) "
              "| dln Z |"),
             "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for row in _rows(source):
        if row.get("error"):
            lines.append(f"| {row['candidate']} | not fitted: {row['error']} "
                         "| | | | | | | | |")
            continue
        z = number(row["log_evidence_laplace"])
        if z and not row["evidence_reliable"]:
            z += " (unreliable)"
        name = f"**{row['candidate']}**" if row["chosen"] else row["candidate"]
        lines.append(f"| {name} | {row['model']} | {row['n_free']} | "
                     f"{number(row['log_likelihood'])} | {number(row['aic'])} | "
                     f"{number(row['bic'])} | {number(row['delta_bic'])} | {z} | "
                     f"{number(row.get('log_evidence_grid'))} | "
                     f"{number(row['delta_log_evidence'])} |")
    return "\n".join(lines) + "\n"
