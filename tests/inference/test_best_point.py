"""The least-squares point a fit reports and judges (`monofit.inference.verdict.
best_least_squares`): a search that ended in a side valley (a lower mode, another branch
assignment) is left for the local least squares from the posterior median, which reaches
the optimum a search from the truth reaches; a search that found the mode is kept as it is."""
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers.fitcases import longwave_case
from monofit.inference.least_squares import least_squares
from monofit.inference.likelihood import PeakLikelihood
from monofit.inference.params import build_problem
from monofit.inference.verdict import BETTER_BY, best_least_squares, goodness_of_fit


def _local(likelihood, start_u):
    return least_squares(likelihood, np.random.default_rng(0), n_starts=1, n_candidates=0,
                         schedule=(0.0, 0.0), start_u=start_u)


@pytest.fixture(scope="module")
def valleys(tmp_path_factory):
    """K_N and K_S of isolated silica (elastic-longwave, 8 wavenumbers): the optimum found
    from the truth, and the side valley a local search from K_S / 4 ends in."""
    scene, peaks = longwave_case(tmp_path_factory.mktemp("lw"), np.random.default_rng(3))
    likelihood = PeakLikelihood(build_problem(scene, peaks, scene.model), peaks)
    truth_u = np.log([peaks.truth[name] for name in likelihood.problem.names])
    mode = _local(likelihood, truth_u)
    side = _local(likelihood, truth_u + np.array([0.0, np.log(0.25)]))
    # draws standing in for the posterior: normal about the mode, its standard errors
    draws = mode.u + mode.stderr_u * np.random.default_rng(5).standard_normal((4000, 2))
    return likelihood, mode, side, draws


def test_a_side_valley_is_left_for_the_mode(valleys):
    likelihood, mode, side, draws = valleys
    assert side.log_likelihood < mode.log_likelihood - 10 * BETTER_BY   # a real side valley
    assert abs(side.u[1] - mode.u[1]) > 100 * mode.stderr_u[1]
    best, refined_from = best_least_squares(likelihood, side, draws, seed=0)
    assert_allclose(best.u, mode.u, rtol=0, atol=0.01 * mode.stderr_u.min())
    assert best.log_likelihood == pytest.approx(mode.log_likelihood, abs=1e-3)
    assert_allclose(best.stderr_u, mode.stderr_u, rtol=1e-2)
    median_u = np.median(draws, axis=0)
    assert refined_from == {
        "start": "posterior median",
        "start_log_likelihood": pytest.approx(float(likelihood(median_u[None, :])[0]),
                                              abs=1e-9),
        "search_log_likelihood": side.log_likelihood}
    assert "refined from the posterior median" in best.message
    assert f"{side.log_likelihood:.2f}" in best.message


def test_the_verdict_at_the_mode_is_no_longer_the_side_valley_s(valleys):
    """chi^2 at the side valley is far above its expectation; at the point
    `best_least_squares` returns it is that of the mode (to 1e-6), near its n - p."""
    likelihood, mode, side, draws = valleys
    best, _ = best_least_squares(likelihood, side, draws, seed=0)
    outlier = np.zeros(likelihood.n_peaks)
    at_side = goodness_of_fit(likelihood, side.u, outlier, 2, noise_fitted=False)
    at_best = goodness_of_fit(likelihood, best.u, outlier, 2, noise_fitted=False)
    at_mode = goodness_of_fit(likelihood, mode.u, outlier, 2, noise_fitted=False)
    assert at_best.chi2 == pytest.approx(at_mode.chi2, rel=1e-6)
    assert at_side.chi2 > 10 * at_best.chi2
    assert at_best.chi2 < at_best.dof + 5 * np.sqrt(2 * at_best.dof)


def test_a_search_that_found_the_mode_is_kept_as_it_is(valleys):
    likelihood, mode, _, draws = valleys
    best, refined_from = best_least_squares(likelihood, mode, draws, seed=0)
    assert best is mode and refined_from is None


def test_a_median_better_by_less_than_the_margin_keeps_the_search(valleys):
    """A search optimum within BETTER_BY of the median's ln L is kept, even a little
    below it (a point 0.3 standard errors off the mode)."""
    likelihood, mode, _, draws = valleys
    off = mode.u + 0.3 * mode.stderr_u
    log_like = float(likelihood(off[None, :])[0])
    assert mode.log_likelihood - BETTER_BY < log_like < mode.log_likelihood
    shifted = replace(mode, u=off, log_likelihood=log_like)
    best, refined_from = best_least_squares(likelihood, shifted, draws, seed=0)
    assert best is shifted and refined_from is None


@pytest.mark.slow
def test_the_240MHz_scene_is_judged_at_its_mode():
    """polystyrene-on-aluminium-glass-240MHz with its committed peaks, where the search
    ended in a lower mode (K_S = 424 N/m against a truth of 3354): the fit's least squares,
    and the verdict's chi^2, are those of the mode the posterior holds (within a standard
    error of the posterior median; both least-squares springs inside the
    posterior's 68 % intervals; chi^2 below 100 where the side valley's is 1160).

    A whole automatic fit of a benchmark scene (about a minute and a half): on demand
    (`-m slow`). The tests above check the same step, a search in a side valley left for
    the local least squares from the posterior median, on a two-parameter case in seconds."""
    import warnings

    from monofit.formats.benchmarks import benchmark_files
    from monofit.inference.workflow import fit

    scene_path, peaks_path = benchmark_files("polystyrene-on-aluminium-glass-240MHz")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)   # the thin top film's contact radius
        outcome = fit(peaks_path, scene_path, seed=1)
    result = outcome.result
    log_likelihood = result["least_squares"]["log_likelihood"]
    refined = result["least_squares"]["refined_from"]
    if refined is not None:   # the search's lower mode, left (a better search needs not)
        assert refined["start"] == "posterior median"
        assert refined["start_log_likelihood"] > refined["search_log_likelihood"] + 10
        assert log_likelihood >= refined["start_log_likelihood"] - 1e-6
    median_u = np.median(outcome.posterior.samples_u, axis=0)
    assert outcome.least_squares.log_likelihood == log_likelihood
    assert np.all(np.abs(outcome.least_squares.u - median_u) < outcome.least_squares.stderr_u)
    for name in ("K_N_N_per_m", "K_S_N_per_m"):
        entry = result["parameters"][name]
        assert entry["q16"] <= entry["lsq"] <= entry["q84"], name
    # chi^2 of 26 terms: 1160 at the side valley, near 56 at the mode
    assert result["verdict"]["goodness_of_fit"]["chi2"] < 100
