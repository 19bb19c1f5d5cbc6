"""Importance sampling from the Laplace proposal (monofit.inference.importance) against closed
forms, its Pareto-k rejection of a poor proposal, and against the grid quadrature on the
same fit."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import stats

from helpers.fitcases import longwave_case, vertical_case
from monofit.errors import FitError
from monofit.inference.importance import (
    QUANTILES,
    ImportanceSettings,
    importance_posterior,
    laplace_proposal,
    weighted_quantiles,
)
from monofit.inference.workflow import fit

P = np.array(QUANTILES)
C = np.array([[1.0, 0.6, 0.2], [0.6, 2.0, 0.3], [0.2, 0.3, 0.5]]) * 0.01
M = np.array([0.1, -0.2, 0.3])
SD = np.sqrt(np.diag(C))
BOX = (-5 * np.ones(3), 5 * np.ones(3))


#: Frozen once: a frozen distribution is made with its eigendecomposition and docstrings,
#: costlier than the density it evaluates (the same numbers as one made per call).
_GAUSSIAN = stats.multivariate_normal(M, C)


def _gaussian(u):
    return _GAUSSIAN.logpdf(u) + math.log(3.0)


def test_laplace_is_exact_for_a_gaussian():
    """Mode, covariance and ln Z of a correlated Gaussian (integral 3) from an off-mode
    centre: to 1e-6 (the central differences are exact for a quadratic)."""
    proposal = laplace_proposal(_gaussian, M + 0.3 * SD, *BOX, SD)
    assert proposal.ok
    assert_allclose(proposal.mode_u, M, rtol=0, atol=1e-6 * SD.min())
    assert_allclose(proposal.covariance_u, C, rtol=1e-6, atol=1e-12)
    assert proposal.log_evidence == pytest.approx(math.log(3.0), abs=1e-6)


def test_closed_form_gaussian_3d():
    """Weighted quantiles element-wise within 0.15 sd (about 3 Monte Carlo standard errors
    of the 2.5 % quantile at ESS ~ 3500), mean within 0.1 sd, sd within 5 %, ln Z within 4
    of its own standard errors of ln 3; k-hat well below 0.7."""
    result = importance_posterior(_gaussian, "abc", M + 0.3 * SD, *BOX,
                                  np.random.default_rng(1), stderr_u=SD)
    assert result.accepted and result.khat < 0.5 and result.ess > 2000
    exact = M[:, None] + SD[:, None] * stats.norm.ppf(P)[None, :]
    assert_allclose(result.quantiles_u, exact, rtol=0, atol=0.15 * SD.min())
    assert_allclose(result.mean_u, M, rtol=0, atol=0.1 * SD.min())
    assert_allclose(result.sd_u, SD, rtol=0.05)
    assert abs(result.log_evidence - math.log(3.0)) < 4 * result.log_evidence_se
    draws = result.resample(4096, np.random.default_rng(2))
    assert_allclose(np.quantile(draws, 0.5, axis=0), M, rtol=0, atol=0.15 * SD.min())


def test_truncated_by_a_prior_bound():
    """A bound 1.5 sd above the mode of the first parameter: draws beyond it weigh
    nothing, and the quantiles are the truncated normal's (within 0.15 sd), ln Z =
    ln(3 Phi(1.5)) within 4 standard errors."""
    upper = BOX[1].copy()
    upper[0] = M[0] + 1.5 * SD[0]
    result = importance_posterior(_gaussian, "abc", M, BOX[0], upper,
                                  np.random.default_rng(3), stderr_u=SD)
    assert result.accepted and result.n_outside > 0
    exact = stats.truncnorm.ppf(P, -np.inf, 1.5, loc=M[0], scale=SD[0])
    assert_allclose(result.quantiles_u[0], exact, rtol=0, atol=0.15 * SD[0])
    expected = math.log(3.0 * stats.norm.cdf(1.5))
    assert abs(result.log_evidence - expected) < 4 * result.log_evidence_se


def _banana(u, bend=8.0):
    x, y, z = u[:, 0], u[:, 1], u[:, 2]
    return -0.5 * (x**2 / 0.3**2 + (y - bend * x**2) ** 2 / 0.05**2 + z**2)


def test_a_banana_is_rejected():
    """A curved valley: the Laplace proposal at the mode sees a narrow y and misses the
    arms; the Pareto shape says so (k-hat above 0.7) and the draws are not accepted."""
    result = importance_posterior(_banana, "xyz", np.zeros(3), *BOX, np.random.default_rng(4),
                                  stderr_u=np.array([0.3, 0.05, 1.0]))
    assert not result.accepted
    assert result.khat > 0.7
    assert "rejected" in result.message


def test_no_proposal_where_a_direction_is_flat():
    """ln p flat along one parameter: the Hessian is singular, no proposal."""
    def flat(u):
        return -0.5 * (u[:, 0] ** 2 + u[:, 1] ** 2) / 0.01

    assert importance_posterior(flat, "abc", np.zeros(3), *BOX, np.random.default_rng(5)) \
        is None
    assert "not negative definite" in laplace_proposal(flat, np.zeros(3), *BOX).note


def test_weighted_quantiles_of_equal_weights_are_the_midpoint_rule():
    values = np.array([3.0, 1.0, 2.0, 4.0])
    assert_allclose(weighted_quantiles(values, np.full(4, 0.25), [0.125, 0.5, 0.875]),
                    [1.0, 2.5, 4.0], rtol=0, atol=1e-12)
    # a zero weight removes its value
    assert_allclose(weighted_quantiles(values, np.array([0.5, 0.0, 0.5, 0.0]), [0.25, 0.75]),
                    [2.0, 3.0], rtol=0, atol=1e-12)


def test_bad_settings():
    with pytest.raises(ValueError, match="n_draws"):
        ImportanceSettings(n_draws=10)
    with pytest.raises(ValueError, match="df"):
        ImportanceSettings(df=2.0)


@pytest.mark.long
def test_fit_importance_agrees_with_the_grid(tmp_path):
    """The same 2-parameter fit (K_N, K_S under elastic-longwave), posterior by grid
    quadrature and by importance sampling: every reported quantile within 0.15 posterior
    sd of the grid's; diagnostics.importance says how."""
    scene, peaks = longwave_case(tmp_path, np.random.default_rng(3))
    runs = {method: fit(peaks, scene, seed=2, posterior=method, parameterisation="stiffness",
                        progress=False) for method in ("grid", "importance")}
    diagnostics = runs["importance"].result["diagnostics"]
    assert diagnostics["method"] == "importance"
    assert diagnostics["importance"]["accepted"] and diagnostics["importance"]["pareto_k"] < 0.7
    assert diagnostics["grid"] is None and runs["grid"].result["diagnostics"]["importance"] is None
    for name in ("K_N_N_per_m", "K_S_N_per_m"):
        grid = runs["grid"].result["parameters"][name]
        other = runs["importance"].result["parameters"][name]
        sd = 0.5 * (grid["q84"] - grid["q16"])
        for key in ("q02.5", "q16", "median", "q84", "q97.5"):
            assert abs(other[key] - grid[key]) < 0.15 * sd, (name, key)
    # the grid's ln Z and the importance one agree within 0.05
    assert diagnostics["importance"]["log_evidence"] == pytest.approx(
        runs["grid"].result["diagnostics"]["grid"]["log_evidence"], abs=0.05)


def test_forced_importance_without_a_proposal_is_a_fit_error(tmp_path, rng):
    """K_S is invisible to the vertical model: no Laplace proposal, a FitError that says so."""
    scene, peaks = vertical_case(tmp_path, rng)
    with pytest.raises(FitError, match="no proposal"):
        fit(peaks, scene, seed=1, posterior="importance", parameterisation="stiffness",
            progress=False)


def test_auto_falls_back_to_emcee_started_from_the_proposal(tmp_path, monkeypatch):
    """``auto`` beyond the grid's dimensions (here lowered to 1) samples by importance; when
    the draws are not accepted (an ESS that cannot be met) it runs emcee instead, says why
    in method_reason and keeps the rejected draws' diagnostics; the walkers start about the
    proposal's mode."""
    import functools

    from monofit.inference import importance as importance_module
    from monofit.inference import workflow

    monkeypatch.setattr(workflow, "GRID_MAX_DIM", 1)
    strict = ImportanceSettings(n_draws=200, min_ess=1e9)
    monkeypatch.setattr(workflow, "importance_posterior", functools.partial(
        importance_module.importance_posterior, settings=strict))
    scene, peaks = longwave_case(tmp_path, np.random.default_rng(3))
    outcome = workflow.fit(peaks, scene, seed=2, parameterisation="stiffness", max_steps=40,
                           progress=False)
    diagnostics = outcome.result["diagnostics"]
    assert diagnostics["method"] == "emcee"
    assert "importance sampling rejected" in diagnostics["method_reason"]
    assert "emcee instead" in diagnostics["method_reason"]
    assert diagnostics["importance"]["accepted"] is False
    assert diagnostics["importance"]["n_draws"] == 800   # 200, then 600 more
    mode = np.array(list(diagnostics["importance"]["mode_u"].values()))
    first = outcome.posterior.chain_u[0]
    sd = np.array(list(diagnostics["importance"]["laplace_sd_u"].values()))
    assert np.all(np.abs(first - mode) < 5 * sd)


def test_a_misscaled_proposal_is_adapted_to_its_draws():
    """A proposal a third of the Gaussian target's width (sd), off its mode by half an sd:
    its draws are rejected (ESS about 600 of 16000 after the second batch); adapted to
    their weighted mean and covariance the fresh draws are accepted, with the closed
    form's quantiles within 0.15 sd and ln Z within 4 standard errors of ln 3. Without
    adaptation the same draws stay rejected."""
    from monofit.inference.importance import LaplaceProposal

    proposal = LaplaceProposal(M + 0.5 * SD, C / 9.0, None, 0)
    plain = importance_posterior(_gaussian, "abc", M, *BOX, np.random.default_rng(1),
                                 settings=ImportanceSettings(adapt=False), proposal=proposal)
    assert not plain.accepted and not plain.adapted and plain.ess < 1000
    result = importance_posterior(_gaussian, "abc", M, *BOX, np.random.default_rng(1),
                                  proposal=proposal)
    assert result.adapted and result.accepted and result.khat < 0.5
    assert "adapted" in result.message and result.to_dict()["adapted"] is True
    exact = M[:, None] + SD[:, None] * stats.norm.ppf(P)[None, :]
    assert_allclose(result.quantiles_u, exact, rtol=0, atol=0.15 * SD.min())
    assert abs(result.log_evidence - math.log(3.0)) < 4 * result.log_evidence_se
    # Both proposals' evaluations are counted.
    assert result.n_evaluations == plain.n_evaluations + 4000


def test_too_few_effective_draws_are_not_adapted():
    """A proposal a fifth of the target's width: ESS below 20 per parameter, no
    adaptation (a covariance of so few draws is noise), rejected."""
    from monofit.inference.importance import LaplaceProposal

    proposal = LaplaceProposal(M + 0.5 * SD, C / 25.0, None, 0)
    result = importance_posterior(_gaussian, "abc", M, *BOX, np.random.default_rng(1),
                                  proposal=proposal)
    assert not result.adapted and not result.accepted
