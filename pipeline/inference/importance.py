"""The posterior by importance sampling from a Laplace proposal, checked by Pareto-smoothed
importance sampling (PSIS): the method for three or more free parameters.

Why. The grid (:mod:`monofit.inference.grid`) costs n^k evaluations and stops at two free
parameters; emcee costs tens of thousands of forward calls whatever the dimension. Near
the least-squares optimum the posterior of the log springs is close to Gaussian (that is
why the sampling space is logarithmic), so independent draws from a slightly wider,
heavier-tailed copy of its Laplace approximation, weighted by p / q, give the posterior at
a few thousand batched evaluations; the weights say themselves when that copy is poor.

Proposal. At the least-squares optimum u0 the log density f = ln L + ln pi (sampling space)
is expanded to second order by central differences, one batched call of 1 + 2 k^2
parameter sets (steps a tenth of the least-squares standard errors, 1e-3 of the prior's
width where there is none): gradient g and Hessian -A. Where A is not positive definite (a
direction the data do not constrain) there is no proposal. Otherwise the proposal q is a
multivariate Student t with nu = :data:`PROPOSAL_DF` (5) degrees of freedom about the Newton
mode m = u0 + A^-1 g (u0 if m leaves the bounds), scale matrix A^-1 (its covariance
nu / (nu - 2) A^-1: 1.67 times the Laplace one, tails falling as a power, exponent -(k + 5)):
wider than the target wherever the target is close to Gaussian, which keeps the weights bounded.

Weights. For draws u_1 ... u_n of q, ln w_i = f(u_i) - ln q(u_i); a draw outside the prior
bounds has w_i = 0 (the prior is zero there). The evidence Z = E_q[w] is estimated by
ln Z = ln(sum w_i / n), its relative standard error by the standard deviation of the w_i
over sqrt(n) times their mean (reported, and a delta-method error of ln Z). PSIS
(Vehtari, Simpson, Gelman, Yao & Gabry 2024, JMLR 25:72; ``arviz.psislw``) fits a
generalised Pareto distribution to the largest weights and replaces them by its quantiles:
its shape k-hat says how many moments the weights have (k-hat < 1/2: finite variance).
Above 0.7 the estimates are unreliable at any practicable n (for n = 4000 the
sample-size-dependent threshold min(1 - 1 / log10 n, 0.7) is 0.7). The effective sample
size is ESS = 1 / sum w~_i^2 of the normalised smoothed weights w~.

Acceptance. The draws are accepted when k-hat < :data:`KHAT_MAX` (0.7) and ESS >=
``min_ess``; when k-hat passes but the ESS is short, a second batch of three times the
first is drawn and the weights of both pooled, once. Otherwise the proposal is poor (a
second mode, a banana-shaped valley, an avoided crossing that makes ln L lumpy, a Hessian
whose finite differences see the noise of the broadened lines' window search or a
curvature that changes across the posterior) and is adapted once, below; where the adapted
draws are rejected too the caller falls back to emcee started from the Laplace proposal
(:func:`monofit.inference.workflow.fit`).

Adaptation. A Laplace proposal that is merely misplaced or mis-scaled (its draws rejected
with k-hat a little above 0.7, ESS near the 1000 needed) has still told where the posterior
lies: the weighted mean and covariance of its draws (smoothed weights) estimate the
posterior's own. The draws are then made afresh, as above, from the Student t about that
mean with that covariance as its scale (one step of adaptive importance sampling, Cappe,
Guillin, Marin & Robert 2004; Cornuet et al. 2012), and judged by the same PSIS test; the
first draws are not pooled (their proposal differs), so the weights stay p / q of one
proposal. The adaptation needs an ESS of at least 20 per free parameter from the first
draws (a covariance estimated from fewer is noise) and a positive definite covariance;
it costs one more batch, a tenth of what emcee costs. Draws accepted from the Laplace
proposal are never adapted: there nothing changes.

Results. The posterior quantiles of each parameter are the weighted quantiles of the draws
(the smoothed weights; the weighted empirical CDF, each draw's step centred on it); the
mean and sd are weighted moments. For corner plots and per-peak averages,
:data:`RESAMPLED_DRAWS` equally weighted draws are taken by systematic resampling (a draw
appears as often as its weight says, so they hold repeats: their ESS is the weights').
"""
from __future__ import annotations

import logging
import math
import time
import warnings
from dataclasses import dataclass

import numpy as np
from scipy import special, stats

__all__ = ["KHAT_MAX", "PROPOSAL_DF", "QUANTILES", "RESAMPLED_DRAWS", "ImportancePosterior",
           "ImportanceSettings", "LaplaceProposal", "importance_posterior", "laplace_proposal",
           "weighted_quantiles"]

logger = logging.getLogger(__name__)

#: Largest accepted Pareto shape of the importance weights (module docstring).
KHAT_MAX = 0.7
#: Degrees of freedom of the Student-t proposal.
PROPOSAL_DF = 5.0
#: Quantiles reported for every parameter (as the grid's).
QUANTILES = (0.025, 0.16, 0.5, 0.84, 0.975)
#: Equally weighted draws resampled from the weighted ones.
RESAMPLED_DRAWS = 4096
#: Finite-difference steps of the Hessian, as a fraction of the least-squares standard error.
_STEP_FRACTION = 0.1
#: Evaluations per likelihood call (a batch costs little more than one solve; this bounds memory).
_BATCH = 512


@dataclass(frozen=True)
class ImportanceSettings:
    """How the importance sampling is made (module docstring).

    Attributes
    ----------
    n_draws : int
        Draws of the first batch (a second of three times as many when the ESS is short).
    min_ess : float
        Effective sample size needed for acceptance.
    khat_max : float
        Largest accepted Pareto k-hat.
    df : float
        Degrees of freedom of the Student-t proposal (> 2).
    adapt : bool
        Where the Laplace proposal's draws are rejected, draw once more from the proposal
        adapted to them (module docstring, "Adaptation"); False: reject at once.
    """

    n_draws: int = 4000
    min_ess: float = 1000.0
    khat_max: float = KHAT_MAX
    df: float = PROPOSAL_DF
    adapt: bool = True

    def __post_init__(self) -> None:
        if self.n_draws < 100:
            raise ValueError(f"`n_draws` must be at least 100, got {self.n_draws!r}")
        if not self.min_ess > 0:
            raise ValueError(f"`min_ess` must be positive, got {self.min_ess!r}")
        if not 0 < self.khat_max <= 1:
            raise ValueError(f"`khat_max` must lie in (0, 1], got {self.khat_max!r}")
        if not self.df > 2:
            raise ValueError(f"`df` must exceed 2 (a finite covariance), got {self.df!r}")


@dataclass(frozen=True, eq=False)
class LaplaceProposal:
    """The second-order expansion of the log density at the optimum.

    Attributes
    ----------
    mode_u : ndarray, shape (k,)
        Newton mode m = u0 + A^-1 g (sampling space), or u0 where m leaves the bounds.
    covariance_u : ndarray, shape (k, k) or None
        A^-1 (None: A is not positive definite).
    log_evidence : float or None
        Laplace's ln Z = f(u0) + g^T A^-1 g / 2 + (k / 2) ln 2 pi - ln det A / 2.
    n_evaluations : int
        Parameter sets evaluated (1 + 2 k^2).
    note : str
        Why there is no proposal, or ``""``.
    """

    mode_u: np.ndarray
    covariance_u: np.ndarray | None
    log_evidence: float | None
    n_evaluations: int
    note: str = ""

    @property
    def ok(self) -> bool:
        return self.covariance_u is not None

    @property
    def sd_u(self) -> np.ndarray:
        """Laplace standard deviations (NaN without a proposal)."""
        if self.covariance_u is None:
            return np.full(self.mode_u.size, np.nan)
        return np.sqrt(np.diag(self.covariance_u))


@dataclass(frozen=True, eq=False)
class ImportancePosterior:
    """Weighted draws from the posterior and their diagnostics (module docstring).

    Attributes
    ----------
    names : tuple of str
    draws_u : ndarray, shape (n, k)
        Proposal draws (sampling space).
    log_weights : ndarray, shape (n,)
        Normalised Pareto-smoothed log weights (-inf outside the bounds).
    log_density : ndarray, shape (n,)
        ln L + ln pi at the draws (-inf outside the bounds).
    proposal : LaplaceProposal
    khat : float
        Pareto shape of the weights.
    ess : float
        1 / sum of the squared normalised smoothed weights.
    log_evidence : float
        ln Z from the raw weights.
    log_evidence_se : float
        Its standard error (delta method).
    quantiles_u : ndarray, shape (k, 5)
        Weighted marginal quantiles at :data:`QUANTILES`.
    mean_u, sd_u : ndarray, shape (k,)
        Weighted means and standard deviations.
    accepted : bool
        k-hat < khat_max and ESS >= min_ess.
    settings : ImportanceSettings
    n_evaluations, n_calls : int
        Parameter sets evaluated (the Hessian's included) and vectorised calls.
    n_outside : int
        Draws outside the prior bounds (weight zero).
    wall_s : float
    message : str
    adapted : bool
        The draws are those of the adapted proposal (module docstring, "Adaptation"):
        centred on the weighted mean of the Laplace proposal's draws, scale their weighted
        covariance.
    """

    names: tuple
    draws_u: np.ndarray
    log_weights: np.ndarray
    log_density: np.ndarray
    proposal: LaplaceProposal
    khat: float
    ess: float
    log_evidence: float
    log_evidence_se: float
    quantiles_u: np.ndarray
    mean_u: np.ndarray
    sd_u: np.ndarray
    accepted: bool
    settings: ImportanceSettings
    n_evaluations: int
    n_calls: int
    n_outside: int
    wall_s: float
    message: str
    adapted: bool = False

    @property
    def ndim(self) -> int:
        return self.draws_u.shape[1]

    @property
    def weights(self) -> np.ndarray:
        """Normalised smoothed weights, shape (n,)."""
        return np.exp(self.log_weights)

    def resample_index(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Indices of `n` equally weighted draws by systematic resampling, shape (n,), in
        random order."""
        cumulative = np.cumsum(self.weights)
        cumulative /= cumulative[-1]
        positions = (rng.uniform() + np.arange(n)) / n
        index = np.minimum(np.searchsorted(cumulative, positions), len(cumulative) - 1)
        return rng.permutation(index)

    def resample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """`n` equally weighted draws by systematic resampling, shape (n, k)."""
        return self.draws_u[self.resample_index(n, rng)]

    def to_dict(self) -> dict:
        """``result.json``'s ``diagnostics.importance``."""
        return {
            "proposal": f"multivariate Student t, {self.settings.df:g} degrees of freedom, "
                        "about the Newton mode, scale the inverse of the finite-difference "
                        "Hessian of ln L + ln pi",
            "mode_u": dict(zip(self.names, map(float, self.proposal.mode_u))),
            "laplace_sd_u": dict(zip(self.names, map(_finite_or_none, self.proposal.sd_u))),
            "laplace_log_evidence": _finite_or_none(self.proposal.log_evidence),
            "n_draws": int(self.draws_u.shape[0]),
            "n_outside_bounds": int(self.n_outside),
            "pareto_k": _finite_or_none(self.khat),
            "pareto_k_max": float(self.settings.khat_max),
            "ess": _finite_or_none(self.ess),
            "min_ess": float(self.settings.min_ess),
            "log_evidence": _finite_or_none(self.log_evidence),
            "log_evidence_se": _finite_or_none(self.log_evidence_se),
            "n_evaluations": int(self.n_evaluations),
            "adapted": bool(self.adapted),
            "accepted": bool(self.accepted),
            "message": self.message,
        }


def _finite_or_none(value) -> float | None:
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _evaluate(log_density, points: np.ndarray) -> tuple[np.ndarray, int]:
    """log_density at `points` in batches of at most _BATCH; (values, calls)."""
    chunks = [points[i:i + _BATCH] for i in range(0, len(points), _BATCH)]
    return np.concatenate([np.asarray(log_density(c), dtype=float) for c in chunks]), len(chunks)


def laplace_proposal(log_density, center_u, lower, upper, stderr_u=None) -> LaplaceProposal:
    """The Laplace expansion of `log_density` at `center_u` (module docstring).

    Parameters
    ----------
    log_density : callable
        Vectorised ln L + ln pi: ndarray (n, k) -> ndarray (n,).
    center_u : ndarray, shape (k,)
        The optimum (sampling space).
    lower, upper : ndarray, shape (k,)
        Prior bounds (sampling space).
    stderr_u : ndarray, shape (k,), optional
        Least-squares standard errors (NaN where unknown): they set the steps.
    """
    u0 = np.asarray(center_u, dtype=float)
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    k = u0.size
    step = 1e-3 * (upper - lower)
    if stderr_u is not None:
        stderr_u = np.asarray(stderr_u, dtype=float)
        good = np.isfinite(stderr_u) & (stderr_u > 0)
        step = np.where(good, _STEP_FRACTION * np.where(good, stderr_u, 1.0), step)
    eye = np.eye(k)
    pairs = [(i, j) for i in range(k) for j in range(i + 1, k)]
    points = [u0]
    for i in range(k):
        points += [u0 + step[i] * eye[i], u0 - step[i] * eye[i]]
    for i, j in pairs:
        for si, sj in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
            points.append(u0 + si * step[i] * eye[i] + sj * step[j] * eye[j])
    points = np.array(points)
    n = len(points)
    if np.any(points < lower) or np.any(points > upper):
        return LaplaceProposal(u0, None, None, n, "the optimum lies at a prior bound")
    f, _ = _evaluate(log_density, points)
    if not np.all(np.isfinite(f)):
        return LaplaceProposal(u0, None, None, n, "ln p is not finite about the optimum")
    f0 = f[0]
    plus, minus = f[1:2 * k + 1:2], f[2:2 * k + 1:2]
    gradient = (plus - minus) / (2 * step)
    hessian = np.diag((plus - 2 * f0 + minus) / step**2)
    corners = f[2 * k + 1:].reshape(-1, 4)
    for (i, j), (pp, pm, mp, mm) in zip(pairs, corners):
        hessian[i, j] = hessian[j, i] = (pp - pm - mp + mm) / (4 * step[i] * step[j])
    try:
        cholesky = np.linalg.cholesky(-hessian)
    except np.linalg.LinAlgError:
        return LaplaceProposal(u0, None, None, n, "the Hessian of ln p is not negative "
                               "definite: a direction the data do not constrain")
    covariance = np.linalg.inv(-hessian)
    covariance = 0.5 * (covariance + covariance.T)
    shift = covariance @ gradient
    mode = u0 + shift
    if np.any(mode <= lower) or np.any(mode >= upper):
        mode = u0
    log_det = 2.0 * float(np.sum(np.log(np.diag(cholesky))))
    log_z = float(f0 + 0.5 * gradient @ shift + 0.5 * k * math.log(2 * math.pi) - 0.5 * log_det)
    return LaplaceProposal(mode, covariance, log_z, n)


def weighted_quantiles(values: np.ndarray, weights: np.ndarray, q) -> np.ndarray:
    """Quantiles `q` of `values` (shape (n,)) under normalised `weights` (shape (n,)): the
    weighted empirical CDF with each value's step centred on it, linearly interpolated."""
    order = np.argsort(values)
    x, w = np.asarray(values, dtype=float)[order], np.asarray(weights, dtype=float)[order]
    keep = w > 0
    x, w = x[keep], w[keep]
    centre = np.cumsum(w) - 0.5 * w
    centre /= np.sum(w)
    return np.interp(np.asarray(q, dtype=float), centre, x)


def _draw_t(rng, mode, cholesky, df, n) -> np.ndarray:
    k = mode.size
    z = rng.standard_normal((n, k)) @ cholesky.T
    return mode + z / np.sqrt(rng.chisquare(df, size=n) / df)[:, None]


def _psis(log_weights: np.ndarray) -> tuple[np.ndarray, float]:
    """arviz's Pareto smoothing: normalised smoothed log weights and k-hat."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import arviz

        smoothed, khat = arviz.psislw(np.asarray(log_weights, dtype=float).copy(), reff=1.0)
    return np.asarray(smoothed, dtype=float), float(khat)


def importance_posterior(log_density, names, center_u, lower, upper, rng: np.random.Generator,
                         settings: ImportanceSettings | None = None, stderr_u=None,
                         proposal: LaplaceProposal | None = None) -> ImportancePosterior | None:
    """Importance sampling from the Laplace proposal at `center_u` (module docstring).

    Parameters
    ----------
    log_density : callable
        Vectorised ln L + ln pi in the sampling space: ndarray (n, k) -> ndarray (n,);
        -inf where the forward model fails.
    names : sequence of str
    center_u, lower, upper : ndarray, shape (k,)
        The optimum and the prior bounds (sampling space).
    rng : numpy.random.Generator
    settings : ImportanceSettings, optional
    stderr_u : ndarray, shape (k,), optional
        Least-squares standard errors (the Hessian's steps).
    proposal : LaplaceProposal, optional
        A proposal made already (:func:`laplace_proposal`).

    Returns
    -------
    ImportancePosterior, or None when there is no proposal (``proposal.note`` says why;
    it is logged).
    """
    settings = settings or ImportanceSettings()
    clock = time.perf_counter()
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    if proposal is None:
        proposal = laplace_proposal(log_density, center_u, lower, upper, stderr_u)
    if not proposal.ok:
        logger.info("importance sampling: no proposal: %s", proposal.note)
        return None
    n_evaluations, n_calls = proposal.n_evaluations, 1
    run = _sample(log_density, rng, proposal.mode_u, proposal.covariance_u, lower, upper,
                  settings)
    adapted, first = False, None
    if not _passes(run, settings) and settings.adapt:
        moments = _weighted_moments(run)
        if moments is not None:
            first = run
            n_evaluations, n_calls = n_evaluations + run.n_evaluations, n_calls + run.n_calls
            logger.info("importance sampling: Pareto k-hat %.2f, ESS %.0f from the Laplace "
                        "proposal: once more from the proposal adapted to its draws",
                        run.khat, run.ess)
            run = _sample(log_density, rng, *moments, lower, upper, settings)
            adapted = True
    n_evaluations, n_calls = n_evaluations + run.n_evaluations, n_calls + run.n_calls
    draws, log_p, log_w, smoothed, khat, ess = (run.draws, run.log_p, run.log_w, run.smoothed,
                                                run.khat, run.ess)
    n = len(log_w)
    if not np.isfinite(log_w).any():
        return _failed(names, draws, log_p, proposal, settings, n_evaluations, n_calls, clock,
                       "ln p is -inf at every draw")
    top = float(np.max(log_w))
    log_z = float(special.logsumexp(log_w) - math.log(n))
    w = np.exp(log_w - top)
    relative_se = float(np.std(w) / (np.mean(w) * math.sqrt(n)))
    smoothed = smoothed - special.logsumexp(smoothed)
    weights = np.exp(smoothed)
    mean = weights @ draws
    sd = np.sqrt(np.clip(weights @ (draws - mean) ** 2, 0.0, None))
    quantiles = np.array([weighted_quantiles(draws[:, j], weights, QUANTILES)
                          for j in range(draws.shape[1])])
    accepted = _passes(run, settings)
    verdict = "accepted" if accepted else "rejected"
    message = (f"importance sampling {verdict}: Pareto k-hat {khat:.2f} (accepted below "
               f"{settings.khat_max:g}), ESS {ess:.0f} of {n} draws (needed {settings.min_ess:g})")
    if adapted:
        message += (f", from the proposal adapted to the Laplace proposal's draws (theirs: "
                    f"k-hat {first.khat:.2f}, ESS {first.ess:.0f})")
    logger.info("%s; ln Z = %.2f +- %.2f", message, log_z, relative_se)
    return ImportancePosterior(
        names=tuple(names), draws_u=draws, log_weights=smoothed, log_density=log_p,
        proposal=proposal,
        khat=khat, ess=ess, log_evidence=log_z, log_evidence_se=relative_se,
        quantiles_u=quantiles, mean_u=mean, sd_u=sd, accepted=accepted, settings=settings,
        n_evaluations=n_evaluations, n_calls=n_calls,
        n_outside=int(np.count_nonzero(~np.all((draws > lower) & (draws < upper), axis=1))),
        wall_s=time.perf_counter() - clock, message=message, adapted=adapted)


@dataclass(frozen=True, eq=False)
class _Run:
    """The draws of one proposal and their weights (`_sample`)."""

    draws: np.ndarray
    log_p: np.ndarray
    log_w: np.ndarray
    smoothed: np.ndarray
    khat: float
    ess: float
    n_evaluations: int
    n_calls: int


def _passes(run: _Run, settings: ImportanceSettings) -> bool:
    return bool(run.khat < settings.khat_max and run.ess >= settings.min_ess)


def _sample(log_density, rng, mode, covariance, lower, upper, settings) -> _Run:
    """Draws of the Student t about `mode` with scale `covariance`, weighted (module
    docstring, "Weights"; a second batch of three times the first where k-hat passes but
    the ESS is short)."""
    cholesky = np.linalg.cholesky(covariance)
    density = stats.multivariate_t(loc=mode, shape=covariance, df=settings.df)
    n_evaluations, n_calls = 0, 0
    draws = np.empty((0, mode.size))
    log_w, log_p = np.empty(0), np.empty(0)
    smoothed, khat, ess = np.full(0, -np.inf), math.inf, 0.0
    for batch in (settings.n_draws, 3 * settings.n_draws):
        new = _draw_t(rng, mode, cholesky, settings.df, batch)
        inside = np.all((new > lower) & (new < upper), axis=1)
        f = np.full(batch, -np.inf)
        if inside.any():
            f[inside], calls = _evaluate(log_density, new[inside])
            n_calls += calls
            n_evaluations += int(inside.sum())
        f = np.where(np.isfinite(f), f, -np.inf)
        draws = np.concatenate([draws, new])
        log_p = np.concatenate([log_p, f])
        log_w = np.concatenate([log_w, f - density.logpdf(new)])
        if not np.isfinite(log_w).any():
            break
        smoothed, khat = _psis(log_w)
        ess = float(1.0 / np.sum(np.exp(2.0 * smoothed)))
        if khat >= settings.khat_max or ess >= settings.min_ess:
            break
        logger.info("importance sampling: k-hat %.2f but ESS %.0f < %g: a second batch",
                    khat, ess, settings.min_ess)
    return _Run(draws, log_p, log_w, smoothed, khat, ess, n_evaluations, n_calls)


#: Adaptation needs at least this many effective draws per free parameter.
_ADAPT_ESS_PER_DIMENSION = 20


def _weighted_moments(run: _Run):
    """(mean, covariance) of the draws under their normalised smoothed weights, or None
    where they are too few (ESS below 20 per free parameter) or the covariance is not
    positive definite."""
    k = run.draws.shape[1]
    if not (np.isfinite(run.khat) and run.ess >= _ADAPT_ESS_PER_DIMENSION * k):
        return None
    weights = np.exp(run.smoothed - special.logsumexp(run.smoothed))
    mean = weights @ run.draws
    centred = run.draws - mean
    covariance = (weights[:, None] * centred).T @ centred
    covariance = 0.5 * (covariance + covariance.T)
    try:
        np.linalg.cholesky(covariance)
    except np.linalg.LinAlgError:
        return None
    return mean, covariance


def _failed(names, draws, log_p, proposal, settings, n_evaluations, n_calls, clock,
            why: str) -> ImportancePosterior:
    k = draws.shape[1]
    nan = np.full(k, np.nan)
    return ImportancePosterior(
        names=tuple(names), draws_u=draws, log_weights=np.full(len(draws), -np.inf),
        log_density=log_p,
        proposal=proposal, khat=math.inf, ess=0.0, log_evidence=-math.inf,
        log_evidence_se=math.nan, quantiles_u=np.full((k, len(QUANTILES)), np.nan),
        mean_u=nan, sd_u=nan, accepted=False, settings=settings, n_evaluations=n_evaluations,
        n_calls=n_calls, n_outside=len(draws), wall_s=time.perf_counter() - clock,
        message=f"importance sampling rejected: {why}")
