"""The posterior with emcee: a resumable, self-stopping ensemble run.

Sampling space. The sampler works in the fitting space of :mod:`monofit.inference.params` (ln x for
positive parameters), where the posterior of a stiffness is close to Gaussian; the prior's
Jacobian is part of the log density (:class:`monofit.inference.likelihood.LogPosterior`).

Moves. A mixture of differential-evolution moves, 80 % ``DEMove`` and 20 %
``DESnookerMove`` (emcee's recommendation for near-Gaussian targets): on the benchmark
scenes their integrated autocorrelation time is about a third of the default stretch
move's, for the same cost per step.

Parallelism. The log density is vectorised (``vectorize=True``): emcee hands each half of
the ensemble to one call, and :func:`monofit.models.solve_batch` solves all of its parameter sets
in one go, which costs little more than solving one. That beats a process pool on a small
machine (no pickling, no idle cores waiting for the slowest walker), so it is the default.
A ``pool`` (any object with ``map``) may be passed instead; then each walker is one call,
mapped over the pool.

Start. Walkers start in a small ball about the least-squares optimum: normal with standard
deviation ``ball_scale`` times the least-squares standard error of each parameter, redrawn
until inside the bounds and of finite log density. A parameter without a standard error (the
data do not determine it, e.g. K_S under the ``vertical`` model) is drawn from its prior,
which is then its posterior too.

Convergence. The chain runs in chunks of ``check_every`` steps. After each chunk the
integrated autocorrelation time tau of every parameter is estimated from the whole chain
(emcee's ``integrated_time``); the run stops when, for every parameter, the chain is at
least ``tau_factor`` (50) tau long and tau changed by less than ``tau_rtol`` (2 %) since the
previous check (the estimate itself scatters by 1-3 % between checks 100 steps apart, so a
1 % rule mostly waits for a lucky check). At ``max_steps`` it stops anyway and reports
``converged = False``.
Then the first 2 max(tau) steps are discarded as burn-in and the rest thinned by
min(tau) / 2 for the samples; arviz gives the bulk effective sample size and the
rank-normalised split R-hat, treating each walker as a chain (approximate for an ensemble,
whose walkers are not independent).

Storage and resumption. The chain lives in emcee's HDF5 backend (``chain.h5``, group
``mcmc``), with the sampler's random state of every step; it is written after every chunk
and on an interruption (:class:`BufferedHDFBackend`: one file write per step would cost more
than a cheap forward model). The file
also records a fingerprint of everything that defines the chain (peaks, problem, walkers,
seed, moves); a rerun with the same fingerprint resumes from the last stored step, and,
because the random state and the check schedule are restored too, continues exactly as an
uninterrupted run would. A different fingerprint starts the chain anew.
"""
from __future__ import annotations

import logging
import math
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import emcee
import h5py
import numpy as np

from ..formats.files import atomic_path
from ..formats.record import CHAIN_GROUP
from .grid import GridPosterior
from .importance import RESAMPLED_DRAWS, ImportancePosterior
from .likelihood import LogPosterior

__all__ = ["CHAIN_GROUP", "GRID_DRAWS", "importance_posterior_result", "MOVES", "describe_moves",
           "BufferedHDFBackend", "PosteriorResult", "SamplerSettings", "grid_posterior_result",
           "sample_posterior", "settings_for_dimension", "stored_samples", "stored_steps",
           "write_draws", "PROGRESS_INTERVAL_S"]

logger = logging.getLogger(__name__)

_FINGERPRINT_ATTR = "monofit_fingerprint"
#: Seconds between two progress lines of the sampler without a progress bar.
PROGRESS_INTERVAL_S = 10.0


@dataclass(frozen=True)
class SamplerSettings:
    """How the posterior is sampled (module docstring).

    Attributes
    ----------
    n_walkers : int
        Even, at least 2 ndim.
    max_steps : int
        Cap on the chain length (steps per walker).
    check_every : int
        Steps between convergence checks.
    tau_factor : float
        The chain must be this many autocorrelation times long.
    tau_rtol : float
        Largest relative change of tau between checks.
    ball_scale : float
        Initial ball, in least-squares standard errors.
    progress : bool or None
        Progress bar on stderr; None: when stderr is a terminal.
    """

    n_walkers: int = 32
    max_steps: int = 20000
    check_every: int = 100
    tau_factor: float = 50.0
    tau_rtol: float = 0.02
    ball_scale: float = 0.5
    progress: bool | None = None

    def __post_init__(self) -> None:
        if self.n_walkers < 4 or self.n_walkers % 2:
            raise ValueError(f"`n_walkers` must be even and >= 4, got {self.n_walkers!r}")
        if self.max_steps < 1:
            raise ValueError(f"`max_steps` must be positive, got {self.max_steps!r}")
        if self.check_every < 1:
            raise ValueError(f"`check_every` must be positive, got {self.check_every!r}")
        if not self.tau_factor > 0 or not self.tau_rtol > 0 or not self.ball_scale > 0:
            raise ValueError("`tau_factor`, `tau_rtol` and `ball_scale` must be positive")


@dataclass(frozen=True, eq=False)
class PosteriorResult:
    """A posterior chain and its diagnostics.

    Attributes
    ----------
    names : tuple of str
        Free parameters, in sampling order.
    samples_u : ndarray, shape (n_samples, ndim)
        Burned-in, thinned samples in the sampling space.
    chain_u : ndarray, shape (n_steps, n_walkers, ndim)
        The whole chain (sampling space).
    log_prob : ndarray, shape (n_steps, n_walkers)
        Log posterior density of every chain point.
    accepted : ndarray, shape (n_walkers,)
        Accepted proposals of every walker.
    tau : ndarray, shape (ndim,)
        Integrated autocorrelation time of each parameter (steps).
    converged : bool
    n_steps : int
        Steps per walker in the chain (resumed ones included).
    n_burn, thin : int
    acceptance_fraction : float
        Mean over walkers.
    ess : ndarray, shape (ndim,)
        Bulk effective sample size (arviz), of the chain after burn-in.
    r_hat : ndarray, shape (ndim,)
        Rank-normalised split R-hat (arviz).
    wall_s : float
        Sampling wall time of this run (resumed steps excluded).
    n_calls : int
        Log-density calls of this run (a vectorised call counts once).
    resumed_from : int
        Steps found in the backend when the run started (0: a fresh chain).
    tau_history : tuple of (int, tuple of float)
        (step, tau) at every check.
    message : str
    method : str
        ``"emcee"``, or ``"grid"`` (:func:`grid_posterior_result`: independent draws from
        a quadrature grid, stored as one walker's steps).
    grid : monofit.inference.grid.GridPosterior or None
        The grid, for the ``"grid"`` method.
    importance : monofit.inference.importance.ImportancePosterior or None
        The weighted draws, for the ``"importance"`` method
        (:func:`importance_posterior_result`).
    """

    names: tuple[str, ...]
    samples_u: np.ndarray
    chain_u: np.ndarray
    log_prob: np.ndarray
    accepted: np.ndarray
    tau: np.ndarray
    converged: bool
    n_steps: int
    n_burn: int
    thin: int
    acceptance_fraction: float
    ess: np.ndarray
    r_hat: np.ndarray
    wall_s: float
    n_calls: int
    resumed_from: int
    tau_history: tuple
    message: str
    method: str = "emcee"
    grid: object = None
    importance: object = None


class BufferedHDFBackend(emcee.backends.HDFBackend):
    """emcee's HDF5 backend, written once per `flush` instead of once per step.

    Opening the file for every step costs milliseconds, more than a cheap forward model;
    the steps are kept in memory and written together (same file layout, same per-step
    random state: a file written this way reads and resumes like any emcee HDF5 chain).
    :func:`sample_posterior` flushes after every chunk and when interrupted, so a stop
    loses at most the chunk in progress, and a ``KeyboardInterrupt`` nothing.
    """

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._buffer: list = []

    def save_step(self, state, accepted) -> None:
        """Keep one step in memory; :meth:`flush` writes it."""
        if state.blobs is not None:  # pragma: no cover - the fit has no blobs
            self.flush()
            super().save_step(state, accepted)
            return
        if not self._buffer:  # the full check opens the file: once per chunk
            self._check(state, accepted)
            self._file_iteration = int(super().iteration)
        self._buffer.append((np.array(state.coords), np.array(state.log_prob),
                             np.array(accepted), state.random_state))

    def flush(self) -> None:
        """Write the buffered steps."""
        if not self._buffer:
            return
        with self.open("a") as f:
            g = f[self.name]
            start = int(g.attrs["iteration"])
            stop = start + len(self._buffer)
            if g["chain"].shape[0] < stop:
                g["chain"].resize(stop, axis=0)
                g["log_prob"].resize(stop, axis=0)
            g["chain"][start:stop] = np.stack([step[0] for step in self._buffer])
            g["log_prob"][start:stop] = np.stack([step[1] for step in self._buffer])
            g["accepted"][:] += np.sum([step[2] for step in self._buffer], axis=0)
            for i, v in enumerate(self._buffer[-1][3]):
                g.attrs[f"random_state_{i}"] = v
            g.attrs["iteration"] = stop
        self._buffer = []

    @property
    def iteration(self) -> int:
        if self._buffer:
            return self._file_iteration + len(self._buffer)
        return int(super().iteration)


class _MemoryBackend(emcee.backends.Backend):
    """emcee's in-memory backend, with the `flush` of :class:`BufferedHDFBackend`."""

    def flush(self) -> None:
        """Nothing to write."""


#: The sampler's moves: emcee move class names and their probabilities.
MOVES = (("DEMove", 0.8), ("DESnookerMove", 0.2))


def _moves():
    return [(getattr(emcee.moves, name)(), weight) for name, weight in MOVES]


def describe_moves() -> str:
    """The moves in words: ``"DEMove (0.8) + DESnookerMove (0.2)"``."""
    return " + ".join(f"{name} ({weight:g})" for name, weight in MOVES)


def sample_posterior(
    log_posterior: LogPosterior,
    u_start: np.ndarray,
    stderr_u: np.ndarray,
    path: str | Path | None,
    settings: SamplerSettings,
    seed: int,
    *,
    fingerprint: str = "",
    pool=None,
) -> PosteriorResult:
    """Sample the posterior until converged or capped (module docstring).

    Parameters
    ----------
    log_posterior : LogPosterior
        Vectorised log density in the sampling space.
    u_start : ndarray, shape (ndim,)
        Centre of the initial ball (the least-squares optimum).
    stderr_u : ndarray, shape (ndim,)
        Its standard errors (NaN where unknown).
    path : str or Path or None
        HDF5 file of the chain; resumed when it holds a chain of the same `fingerprint`.
        None: the chain is kept in memory only (emcee's in-memory backend).
    settings : SamplerSettings
    seed : int
        Seeds the initial ball and the sampler's random state.
    fingerprint : str
        Identity of the chain (see module docstring).
    pool : object with ``map``, optional
        Evaluate walkers one by one over it instead of vectorised.

    Returns
    -------
    PosteriorResult
    """
    problem = log_posterior.problem
    ndim = problem.ndim
    n_walkers = settings.n_walkers
    if n_walkers < 2 * ndim:
        raise ValueError(f"`n_walkers` = {n_walkers} must be at least 2 ndim = {2 * ndim}")
    backend, resumed_from = _open_backend(path, fingerprint, n_walkers, ndim)
    if pool is None:
        sampler = emcee.EnsembleSampler(n_walkers, ndim, log_posterior, vectorize=True,
                                        backend=backend, moves=_moves())
    else:
        sampler = emcee.EnsembleSampler(n_walkers, ndim, _Scalar(log_posterior), pool=pool,
                                        backend=backend, moves=_moves())
    seeds = np.random.SeedSequence(seed).spawn(2)
    if resumed_from:
        state = backend.get_last_sample()
        logger.info("resuming the chain in %s at step %d", path, resumed_from)
    else:
        sampler.random_state = np.random.RandomState(np.random.MT19937(seeds[1])).get_state()
        state = _initial_ball(log_posterior, u_start, stderr_u, settings,
                              np.random.default_rng(seeds[0]))

    likelihood = log_posterior.likelihood
    calls_before = likelihood.n_calls
    clock = time.perf_counter()
    converged, history = _run_until_converged(sampler, backend, state, settings, resumed_from)
    wall = time.perf_counter() - clock
    return _summarise_chain(backend, problem.names, settings, converged, history, wall=wall,
                            n_calls=likelihood.n_calls - calls_before,
                            resumed_from=resumed_from)


def _open_backend(path, fingerprint: str, n_walkers: int, ndim: int):
    """The chain's store and the step it resumes from (0: a new chain): emcee's in-memory
    backend for ``path=None``, else the HDF5 file, resumed when its fingerprint agrees."""
    if path is None:
        backend = _MemoryBackend()
        backend.reset(n_walkers, ndim)
        return backend, 0
    path = Path(path)
    backend = BufferedHDFBackend(str(path), name=CHAIN_GROUP)
    resumed_from = _resumable(backend, path, fingerprint, n_walkers, ndim)
    if not resumed_from:
        backend.reset(n_walkers, ndim)
        with h5py.File(path, "a") as stream:
            stream.attrs[_FINGERPRINT_ATTR] = fingerprint
    return backend, resumed_from


def _run_until_converged(sampler, backend, state, settings: SamplerSettings,
                         resumed_from: int) -> tuple[bool, list]:
    """Advance the chain in blocks of ``check_every`` steps until the convergence test
    passes or ``max_steps`` is reached; the history of (step, tau) at each check."""
    progress = sys.stderr.isatty() if settings.progress is None else settings.progress
    bar = _progress_bar(progress, resumed_from, _first_target(resumed_from, settings))
    history: list = []

    def check(step: int) -> bool:
        """The convergence test, made only at multiples of check_every (so that a resumed
        run decides exactly as an uninterrupted one)."""
        chain = backend.get_chain()
        tau = emcee.autocorr.integrated_time(chain, tol=0)
        history.append((int(step), tuple(float(t) for t in tau)))
        if bar is not None:
            # The bar measures the chain against what convergence needs now: tau_factor
            # times the largest tau (and one more check), not against max_steps.
            need = max(step + settings.check_every, math.ceil(settings.tau_factor * np.max(tau)))
            bar.total = min(settings.max_steps, need)
            bar.set_postfix_str(f"tau_max={np.max(tau):.1f}")
        previous = _previous_tau(chain, step, settings.check_every)
        return bool(previous is not None and np.all(step >= settings.tau_factor * tau)
                    and np.all(np.abs(tau - previous) < settings.tau_rtol * tau))

    step = backend.iteration
    converged = bool(step) and step % settings.check_every == 0 and check(step)
    # without a bar (off a terminal: a log file, a batch job) a plain line at most every
    # PROGRESS_INTERVAL_S through the module logger
    last_line = time.perf_counter()
    try:
        while not converged and step < settings.max_steps:
            target = min(settings.max_steps,
                         (step // settings.check_every + 1) * settings.check_every)
            steps = sampler.sample(state, iterations=target - step, store=True)
            for i, state in enumerate(steps):  # noqa: PLR1704 (the next run starts from it)
                if bar is not None:
                    bar.update(1)
                elif time.perf_counter() - last_line >= PROGRESS_INTERVAL_S:
                    last_line = time.perf_counter()
                    tau_text = (f", tau_max = {max(history[-1][1]):.1f} at step "
                                f"{history[-1][0]}" if history else "")
                    logger.info("posterior: step %d (at most %d)%s", step + i + 1,
                                settings.max_steps, tau_text)
            backend.flush()
            step = backend.iteration
            if step % settings.check_every == 0:
                converged = check(step)
    finally:
        backend.flush()
        if bar is not None:
            bar.close()
    return converged, history


def _summarise_chain(backend, names, settings: SamplerSettings, converged: bool,
                     history: list, *, wall: float, n_calls: int,
                     resumed_from: int) -> PosteriorResult:
    """Burn-in (2 tau_max), thinning (tau_min / 2), ESS and R-hat of the stored chain."""
    chain = backend.get_chain()
    n_steps, _, ndim = chain.shape
    if n_steps < 2:
        raise ValueError(f"the chain has {n_steps} step(s): too short for any estimate")
    tau = emcee.autocorr.integrated_time(chain, tol=0)
    n_burn = int(min(math.ceil(2.0 * np.max(tau)), n_steps // 2))
    thin = int(max(1, math.floor(0.5 * np.min(tau))))
    samples = chain[n_burn::thin].reshape(-1, ndim)
    ess, r_hat = _arviz_diagnostics(chain[n_burn:])
    if converged:
        message = (f"converged: {n_steps} steps >= {settings.tau_factor:g} tau "
                   f"(tau_max = {np.max(tau):.1f}), tau stable within {settings.tau_rtol:g}")
    else:
        message = (f"not converged: stopped at max_steps = {settings.max_steps} "
                   f"({n_steps} steps, tau_max = {np.max(tau):.1f}; "
                   f"{settings.tau_factor:g} tau = {settings.tau_factor * np.max(tau):.0f} steps)")
    logger.info("posterior %s", message)
    return PosteriorResult(
        names=names,
        samples_u=samples,
        chain_u=chain,
        log_prob=backend.get_log_prob(),
        accepted=np.array(backend.accepted),
        tau=tau,
        converged=bool(converged),
        n_steps=int(n_steps),
        n_burn=n_burn,
        thin=thin,
        acceptance_fraction=float(np.mean(backend.accepted / n_steps)),
        ess=ess,
        r_hat=r_hat,
        wall_s=wall,
        n_calls=n_calls,
        resumed_from=int(resumed_from),
        tau_history=tuple(history),
        message=message,
    )


def _first_target(step: int, settings: SamplerSettings) -> int:
    """Steps the bar aims at before the first check: two checks (the convergence test
    compares tau at two of them)."""
    return min(settings.max_steps, max(step, 0) + 2 * settings.check_every)


def _resumable(backend, path: Path, fingerprint: str, n_walkers: int, ndim: int) -> int:
    """Steps of a chain in `path` that this run may continue (0: start anew)."""
    if not path.exists():
        return 0
    try:
        with h5py.File(path, "r") as stream:
            stored = stream.attrs.get(_FINGERPRINT_ATTR)
            has_group = CHAIN_GROUP in stream
        if not has_group or stored is None:
            return 0
        stored = stored.decode() if isinstance(stored, bytes) else str(stored)
        if stored != fingerprint:
            logger.warning("%s holds a chain of another fit: starting anew", path)
            return 0
        if backend.shape != (n_walkers, ndim):
            return 0
        return int(backend.iteration)
    except OSError:
        aside = _aside(path)
        path.rename(aside)
        logger.warning("%s is not a readable chain file: moved aside to %s, starting anew",
                       path, aside.name)
        return 0


def _aside(path: Path) -> Path:
    """A free name beside `path` to move an unreadable chain file to (never deleted)."""
    n = 1
    while (candidate := path.with_name(f"{path.name}.unreadable-{n}")).exists():
        n += 1
    return candidate


def _previous_tau(chain: np.ndarray, step: int, check_every: int):
    """tau at the previous check (from the chain as it was then), or None."""
    previous = step - check_every
    if previous < check_every:
        return None
    return emcee.autocorr.integrated_time(chain[:previous], tol=0)


def _initial_ball(log_posterior, u_start, stderr_u, settings, rng) -> np.ndarray:
    """Walkers about `u_start`: a ball of ``ball_scale`` standard errors (at most 0.1 of the
    prior's central 98 %), redrawn until inside the bounds and finite; a parameter with no
    standard error (the data do not determine it) is drawn from its prior instead."""
    problem = log_posterior.problem
    low, high = problem.u_lower, problem.u_upper
    central = np.array([float(np.subtract(*p.prior_quantiles_u([0.99, 0.01])))
                        for p in problem.free])
    stderr_u = np.asarray(stderr_u, dtype=float)
    known = np.isfinite(stderr_u) & (stderr_u > 0)
    scale = np.minimum(np.where(known, settings.ball_scale * stderr_u, 0.0), 0.1 * central)
    u_start = np.clip(u_start, low + 1e-9 * (high - low), high - 1e-9 * (high - low))

    def draw(n):
        points = u_start + scale * rng.standard_normal((n, problem.ndim))
        for j, parameter in enumerate(problem.free):
            if not known[j]:
                points[:, j] = parameter.prior_quantiles_u(rng.uniform(0.001, 0.999, n))
        return points

    points = draw(settings.n_walkers)
    log_prob = np.full(settings.n_walkers, -np.inf)
    for _ in range(100):
        bad = ~(problem.in_bounds(points) & np.isfinite(log_prob))
        if not bad.any():
            break
        points[bad] = draw(int(bad.sum()))
        inside = problem.in_bounds(points)
        redo = bad & inside
        if redo.any():
            log_prob[redo] = log_posterior(points[redo])
    else:
        raise RuntimeError("could not place the walkers where the posterior is finite")
    return points


class _Scalar:
    """One walker at a time (for a pool): the vectorised density on a single point."""

    def __init__(self, log_posterior: LogPosterior) -> None:
        self.log_posterior = log_posterior

    def __call__(self, u) -> float:
        return float(self.log_posterior(np.asarray(u)[None, :])[0])


def _progress_bar(progress: bool, initial: int, total: int):
    if not progress:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, desc="posterior", unit="step", file=sys.stderr)


def _arviz_diagnostics(chain: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bulk ESS and rank-normalised split R-hat per parameter, walkers as chains."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        import arviz

    ndim = chain.shape[-1]
    ess = np.empty(ndim)
    r_hat = np.empty(ndim)
    for j in range(ndim):
        draws = np.ascontiguousarray(chain[:, :, j].T)  # (chain = walker, draw)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ess[j] = float(arviz.ess(draws, method="bulk"))
            r_hat[j] = float(arviz.rhat(draws, method="rank"))
    return ess, r_hat


def stored_steps(path: str | Path) -> int:
    """Steps of the chain stored in `path` (0 when there is no readable chain): what a
    rerun resumes from, after an interruption for instance."""
    path = Path(path)
    if not path.is_file():
        return 0
    try:
        with h5py.File(path, "r") as stream:
            if CHAIN_GROUP not in stream:
                return 0
            return int(stream[CHAIN_GROUP].attrs.get("iteration", 0))
    except OSError:
        return 0


def stored_samples(path: str | Path, n_burn: int, thin: int) -> tuple[np.ndarray, int]:
    """The samples of the chain stored in `path` (group :data:`CHAIN_GROUP`, emcee's HDF5
    layout), burned in and thinned as the fit's summary was: ``chain[n_burn::thin]`` over
    every walker, shape (n_samples, ndim) in the sampling space; and the chain's steps.

    Raises
    ------
    OSError
        No readable chain in `path`.
    """
    backend = emcee.backends.HDFBackend(str(path), name=CHAIN_GROUP, read_only=True)
    chain = backend.get_chain()
    return chain[n_burn::thin].reshape(-1, chain.shape[2]), int(chain.shape[0])


# --------------------------------------------------------------------------- by dimension


def settings_for_dimension(ndim: int, *, max_steps: int = 20000,
                           progress: bool | None = None) -> tuple[SamplerSettings, str]:
    """emcee settings chosen from the number of free parameters, and the rule in words.

    Walkers: 4 ndim, at least 8 (even; emcee needs more than 2 ndim, and the differential
    evolution moves propose from pairs of other walkers). The cost of a step is one
    vectorised call per half ensemble, nearly proportional to the walkers, while the steps
    the convergence rule needs (``tau_factor`` tau) hardly depend on them: few walkers
    are cheapest. Convergence checked every 50 steps for ndim <= 4, else 100 (the
    check is a few ms; checking often stops soon after the rule is met). The rule
    itself (chain >= 50 tau, tau stable within 2 %), burn-in (2 max tau) and thinning
    (min tau / 2) are those of :func:`sample_posterior`.
    """
    if ndim < 1:
        raise ValueError(f"`ndim` must be positive, got {ndim!r}")
    n_walkers = max(8, 4 * ndim)
    n_walkers += n_walkers % 2
    check_every = 50 if ndim <= 4 else 100
    settings = SamplerSettings(n_walkers=n_walkers, max_steps=max_steps,
                               check_every=check_every, progress=progress)
    rule = (f"chosen from the dimension ({ndim} free): n_walkers = max(8, 4 ndim) = "
            f"{n_walkers}, check_every = {check_every} (50 for ndim <= 4, else 100); stop at "
            f">= {settings.tau_factor:g} tau with tau stable within {settings.tau_rtol:g}; "
            "burn-in 2 max tau, thin min tau / 2")
    return settings, rule


# --------------------------------------------------------------------------- grid


#: Independent draws taken from a grid posterior.
GRID_DRAWS = 4096


def grid_posterior_result(grid: GridPosterior, rng: np.random.Generator,
                          n_draws: int = GRID_DRAWS) -> PosteriorResult:
    """A :class:`PosteriorResult` of independent draws from a grid posterior.

    The draws are stored as the chain of one walker (shape (n_draws, 1, k)), no burn-in,
    no thinning, so that every reader of a chain reads them unchanged. The emcee-only
    diagnostics take the values of independent draws: tau = 1, ESS = n_draws,
    R-hat = 1; the acceptance fraction is NaN (no proposals).
    """
    if n_draws < 2:
        raise ValueError(f"`n_draws` must be at least 2, got {n_draws!r}")
    clock = time.perf_counter()
    draws = grid.draws(n_draws, rng)
    log_prob = _interpolated_log_density(grid, draws)
    k = grid.ndim
    return PosteriorResult(
        names=tuple(grid.names), samples_u=draws, chain_u=draws[:, None, :],
        log_prob=log_prob[:, None], accepted=np.zeros(1), tau=np.ones(k),
        converged=bool(grid.converged), n_steps=int(n_draws), n_burn=0, thin=1,
        acceptance_fraction=math.nan, ess=np.full(k, float(n_draws)), r_hat=np.ones(k),
        wall_s=grid.wall_s + time.perf_counter() - clock, n_calls=int(grid.n_calls),
        resumed_from=0, tau_history=(), message=grid.message, method="grid", grid=grid)


def importance_posterior_result(importance: ImportancePosterior, rng: np.random.Generator,
                                n_draws: int = RESAMPLED_DRAWS) -> PosteriorResult:
    """A :class:`PosteriorResult` of importance draws, resampled to equal weights.

    `n_draws` draws are taken by systematic resampling
    (:meth:`~monofit.inference.importance.ImportancePosterior.resample`) and stored as the
    chain of one walker (no burn-in, no thinning), as the grid's draws are; their log
    density is the target's at each draw. tau = 1 and R-hat = 1 (independent proposal
    draws), ESS the weights' (the same for every parameter); the acceptance fraction is
    NaN (no Markov chain). The quantiles the result reports are the weighted ones
    (``importance.quantiles_u``), not those of the resampled draws.
    """
    if n_draws < 2:
        raise ValueError(f"`n_draws` must be at least 2, got {n_draws!r}")
    clock = time.perf_counter()
    index = importance.resample_index(n_draws, rng)
    draws = importance.draws_u[index]
    k = importance.ndim
    return PosteriorResult(
        names=tuple(importance.names), samples_u=draws, chain_u=draws[:, None, :],
        log_prob=importance.log_density[index][:, None], accepted=np.zeros(1), tau=np.ones(k),
        converged=bool(importance.accepted), n_steps=int(n_draws), n_burn=0, thin=1,
        acceptance_fraction=math.nan, ess=np.full(k, float(importance.ess)), r_hat=np.ones(k),
        wall_s=importance.wall_s + time.perf_counter() - clock,
        n_calls=int(importance.n_calls), resumed_from=0, tau_history=(),
        message=importance.message, method="importance", importance=importance)


def _interpolated_log_density(grid: GridPosterior, u: np.ndarray) -> np.ndarray:
    from scipy.interpolate import RegularGridInterpolator

    table = np.where(np.isfinite(grid.log_density), grid.log_density,
                     np.min(grid.log_density[np.isfinite(grid.log_density)]) - 50.0)
    return RegularGridInterpolator(grid.axes, table, bounds_error=False, fill_value=None)(u)


def write_draws(path: str | Path, posterior: PosteriorResult, fingerprint: str = "") -> None:
    """Store a posterior's chain (a grid's draws: one walker) in emcee's HDF5 layout
    (group ``mcmc``), atomically, replacing what was there."""
    chain = posterior.chain_u
    n_steps, n_walkers, ndim = chain.shape
    with atomic_path(Path(path)) as temporary, h5py.File(temporary, "w") as stream:
        stream.attrs[_FINGERPRINT_ATTR] = fingerprint
        group = stream.create_group(CHAIN_GROUP)
        group.attrs["version"] = f"monofit ({posterior.method} draws)"
        group.attrs["nwalkers"] = n_walkers
        group.attrs["ndim"] = ndim
        group.attrs["has_blobs"] = False
        group.attrs["iteration"] = n_steps
        group.create_dataset("chain", data=chain)
        group.create_dataset("log_prob", data=posterior.log_prob)
        group.create_dataset("accepted", data=posterior.accepted)
