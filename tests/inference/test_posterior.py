"""The emcee posterior: resumable HDF5 chain, convergence rule, recovery, priors for
parameters the data cannot see."""
import emcee
import h5py
import numpy as np
import pytest
from numpy.testing import assert_array_equal

from helpers.fitcases import longwave_case, vertical_case
from monofit.inference.least_squares import least_squares
from monofit.inference.likelihood import LogPosterior, PeakLikelihood
from monofit.inference.params import build_problem
from monofit.inference.posterior import SamplerSettings, sample_posterior

NEVER = dict(tau_factor=1e9, check_every=50, progress=False)  # runs to max_steps


@pytest.fixture(scope="module")
def vertical(tmp_path_factory):
    """The vertical case's posterior and its least squares, made once for the module (every
    test samples its own chain file from them; a likelihood call outside a search keeps no
    state that a later call reads). The seed is that of the ``rng`` fixture."""
    scene, peaks = vertical_case(tmp_path_factory.mktemp("vertical"),
                                 np.random.default_rng(20151117))
    problem = build_problem(scene, peaks, scene.model)
    like = PeakLikelihood(problem, peaks)
    lsq = least_squares(like, np.random.default_rng(0), n_candidates=64, n_starts=2)
    return LogPosterior(like), lsq


def test_resume_continues_exactly(tmp_path, vertical):
    log_posterior, lsq = vertical
    # stopped at 70, inside a chunk of check_every = 50 steps, and resumed to 110: across
    # the check at 100
    full = sample_posterior(log_posterior, lsq.u, lsq.stderr_u, tmp_path / "full.h5",
                            SamplerSettings(n_walkers=8, max_steps=110, **NEVER), seed=3,
                            fingerprint="a")
    path = tmp_path / "part.h5"
    first = sample_posterior(log_posterior, lsq.u, lsq.stderr_u, path,
                             SamplerSettings(n_walkers=8, max_steps=70, **NEVER), seed=3,
                             fingerprint="a")
    assert first.n_steps == 70 and not first.converged
    reader = emcee.backends.HDFBackend(str(path), name="mcmc", read_only=True)
    assert reader.iteration == 70  # an ordinary emcee chain file
    second = sample_posterior(log_posterior, lsq.u, lsq.stderr_u, path,
                              SamplerSettings(n_walkers=8, max_steps=110, **NEVER), seed=3,
                              fingerprint="a")
    assert second.resumed_from == 70 and second.n_steps == 110
    assert_array_equal(second.chain_u, full.chain_u)


def test_interrupted_run_resumes_where_it_stopped(tmp_path, vertical):
    log_posterior, lsq = vertical
    settings = SamplerSettings(n_walkers=8, max_steps=100, **NEVER)
    full = sample_posterior(log_posterior, lsq.u, lsq.stderr_u, tmp_path / "full.h5",
                            settings, seed=4, fingerprint="b")

    class Interrupting:
        def __init__(self, inner, after):
            self.inner, self.problem, self.likelihood = inner, inner.problem, inner.likelihood
            self.calls, self.after = 0, after

        def __call__(self, u):
            self.calls += 1
            if self.calls > self.after:
                raise KeyboardInterrupt
            return self.inner(u)

    path = tmp_path / "stopped.h5"
    with pytest.raises(KeyboardInterrupt):
        sample_posterior(Interrupting(log_posterior, 150), lsq.u, lsq.stderr_u, path,
                         settings, seed=4, fingerprint="b")
    with h5py.File(path, "r") as stream:
        stopped_at = int(stream["mcmc"].attrs["iteration"])
    assert 0 < stopped_at < 100
    resumed = sample_posterior(log_posterior, lsq.u, lsq.stderr_u, path, settings, seed=4,
                               fingerprint="b")
    assert resumed.resumed_from == stopped_at
    assert_array_equal(resumed.chain_u, full.chain_u)


def test_other_fingerprint_starts_anew(tmp_path, vertical):
    log_posterior, lsq = vertical
    path = tmp_path / "chain.h5"
    settings = SamplerSettings(n_walkers=8, max_steps=60, **NEVER)
    sample_posterior(log_posterior, lsq.u, lsq.stderr_u, path, settings, seed=1,
                     fingerprint="one")
    again = sample_posterior(log_posterior, lsq.u, lsq.stderr_u, path, settings, seed=1,
                             fingerprint="two")
    assert again.resumed_from == 0 and again.n_steps == 60


def test_converges_and_covers_truth_and_prior_of_invisible_parameter(tmp_path, vertical):
    """K_N is measured: truth inside the 95 % interval. K_S is invisible to the vertical
    model: its posterior is its prior (log-uniform: uniform in ln K_S)."""
    log_posterior, lsq = vertical
    problem = log_posterior.problem
    result = sample_posterior(log_posterior, lsq.u, lsq.stderr_u, tmp_path / "chain.h5",
                              SamplerSettings(n_walkers=16, progress=False), seed=5)
    assert result.converged
    assert result.n_steps >= 50 * np.max(result.tau)
    assert np.all(result.r_hat < 1.05)
    assert 0.15 < result.acceptance_fraction < 0.8
    truth = log_posterior.likelihood.peaks.truth
    k_n = np.exp(result.samples_u[:, 0])
    low, high = np.quantile(k_n, [0.025, 0.975])
    assert low < truth["K_N_N_per_m"] < high
    u_s = result.samples_u[:, 1]
    lower, upper = problem.free[1].u_bounds
    fraction = (u_s - lower) / (upper - lower)  # uniform on [0, 1] under the prior
    assert abs(np.mean(fraction) - 0.5) < 0.05
    assert abs(np.std(fraction) - np.sqrt(1 / 12)) < 0.03


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(5))
def test_recovery_study_longwave(tmp_path, seed):
    """Repeated datasets: truth inside the 95 % interval for both stiffnesses."""
    rng = np.random.default_rng(1000 + seed)
    scene, peaks = longwave_case(tmp_path, rng, guess_factor=1.5)
    problem = build_problem(scene, peaks, scene.model)
    like = PeakLikelihood(problem, peaks)
    lsq = least_squares(like, np.random.default_rng(seed))
    result = sample_posterior(LogPosterior(like), lsq.u, lsq.stderr_u, tmp_path / "c.h5",
                              SamplerSettings(n_walkers=16, progress=False), seed=seed)
    assert result.converged
    for i, name in enumerate(problem.names):
        low, high = np.quantile(np.exp(result.samples_u[:, i]), [0.025, 0.975])
        assert low < peaks.truth[name] < high, name


def test_pool_evaluates_walkers_one_by_one(tmp_path, vertical):
    log_posterior, lsq = vertical

    class SerialPool:
        def __init__(self):
            self.calls = 0

        def map(self, function, iterable):
            points = list(iterable)
            self.calls += len(points)
            return list(map(function, points))

    pool = SerialPool()
    result = sample_posterior(log_posterior, lsq.u, lsq.stderr_u, tmp_path / "pool.h5",
                              SamplerSettings(n_walkers=8, max_steps=20, **NEVER), seed=2,
                              pool=pool)
    assert result.chain_u.shape == (20, 8, 2)
    assert pool.calls >= 20 * 8
