"""Least squares: starts agree, truth recovered within its standard errors, outliers and
invisible parameters handled."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import monofit.inference.likelihood as likelihood_module
import monofit.models
from helpers.fitcases import longwave_case, vertical_case
from monofit.errors import FitError
from monofit.inference.least_squares import least_squares
from monofit.inference.likelihood import PeakLikelihood
from monofit.inference.params import build_problem


def fit(scene, peaks, seed=0, **kw):
    problem = build_problem(scene, peaks, scene.model)
    return problem, least_squares(PeakLikelihood(problem, peaks), np.random.default_rng(seed),
                                  **kw)


#: The search of the tests of what the likelihood does with outliers, unlabelled peaks, an
#: invisible parameter and the jitter: one Nelder-Mead start after the default population
#: search (the same optima as the four default starts, at under half the CPU). The starts
#: themselves are tested with the default search: test_two_starts_agree,
#: test_recovers_truth_within_three_stderr.
ONE_START = {"n_starts": 1}


def test_two_starts_agree(tmp_path, rng):
    scene, peaks = longwave_case(tmp_path, rng)
    problem = build_problem(scene, peaks, scene.model)
    like = PeakLikelihood(problem, peaks)
    truth = np.log([peaks.truth[name] for name in problem.names])
    ends = []
    for factor in (1.6, 1 / 1.6):
        start = truth + math.log(factor) * np.array([1.0, -1.0])
        result = least_squares(like, np.random.default_rng(0), start_u=start, n_candidates=0,
                               n_starts=1)
        ends.append(result)
    assert_allclose(ends[0].u, ends[1].u, rtol=0, atol=1e-3 * ends[0].stderr_u.min())
    assert_allclose(ends[0].log_likelihood, ends[1].log_likelihood, rtol=1e-10)


@pytest.mark.parametrize("seed", [0, 1])
def test_recovers_truth_within_three_stderr(tmp_path, seed):
    rng = np.random.default_rng(100 + seed)
    scene, peaks = longwave_case(tmp_path, rng, guess_factor=2.0)  # the guess is 2x off
    problem, result = fit(scene, peaks, seed=seed)
    assert result.success
    for name in problem.names:
        error = result.stderr[name]
        assert error is not None and error > 0
        assert abs(result.values[name] - peaks.truth[name]) < 3 * error, name
    assert_allclose(result.correlation, result.correlation.T, atol=1e-12)
    assert np.all(np.abs(result.correlation) <= 1 + 1e-12)
    assert "[[Variables]]" in result.fit_report and "K_N_N_per_m" in result.fit_report
    assert result.n_agreeing >= 1 and len(result.starts) >= 1


@pytest.mark.long
def test_outlier_is_assigned_to_no_branch(tmp_path, rng):
    scene, peaks = longwave_case(tmp_path, rng, outliers=[(4, 4.0e8)])
    problem, result = fit(scene, peaks, **ONE_START)
    assert result.assignment[4] == -1
    assert result.outlier_probability[4] > 0.5
    assert np.all(np.delete(result.assignment, 4) >= 0)
    for name in problem.names:
        assert abs(result.values[name] - peaks.truth[name]) < 3 * result.stderr[name]


@pytest.mark.long
def test_unlabelled_peaks_find_their_branches(tmp_path, rng):
    scene, peaks = longwave_case(tmp_path, rng, labels=True)
    unlabelled = type(peaks)(peaks.k_rad_per_m, peaks.f_Hz, peaks.sigma_Hz, None,
                             truth=peaks.truth)
    _, result = fit(scene, unlabelled, **ONE_START)
    assert np.array_equal(result.assignment, peaks.branch)


def test_invisible_parameter_has_no_stderr(tmp_path, rng):
    """Under the vertical model K_S changes no branch: no standard error, K_N's intact."""
    scene, peaks = vertical_case(tmp_path, rng)
    problem, result = fit(scene, peaks, **ONE_START)
    assert result.stderr["K_S_N_per_m"] is None
    assert result.stderr["K_N_N_per_m"] is not None
    assert abs(result.values["K_N_N_per_m"] - peaks.truth["K_N_N_per_m"]) < \
        3 * result.stderr["K_N_N_per_m"]


@pytest.mark.long
def test_jitter_estimated_without_sigma(tmp_path):
    rng = np.random.default_rng(7)
    scene, peaks = longwave_case(tmp_path, rng, with_sigma=False, sigma=1e6, n_k=12)
    problem, result = fit(scene, peaks, **ONE_START)
    jitter = result.values["jitter_Hz"]
    assert result.stderr["jitter_Hz"] is not None
    assert 0.6e6 < jitter < 1.5e6


def test_solver_failing_everywhere_is_a_fit_error(tmp_path, rng, monkeypatch):
    scene, peaks = vertical_case(tmp_path, rng)
    problem = build_problem(scene, peaks, scene.model)
    like = PeakLikelihood(problem, peaks)

    def broken(*args, **kwargs):
        raise monofit.models.DispersionError("test: no roots")

    monkeypatch.setattr(likelihood_module, "solve_batch", broken)
    with pytest.raises(FitError, match="ln L = -inf"):
        least_squares(like, np.random.default_rng(0), n_candidates=8, n_starts=1)
