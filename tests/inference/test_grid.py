"""The grid posterior (monofit.inference.grid) against closed forms and against emcee on the
same densities; the emcee settings chosen from the dimension."""
import math

import emcee
import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import stats
from scipy.optimize import brentq

from monofit.inference.grid import MAX_POINTS, QUANTILES, grid_posterior
from monofit.inference.posterior import settings_for_dimension

P = np.array(QUANTILES)
LN2 = math.log(2.0)


def _gaussian_1d(mu=0.3, sd=0.05, log_scale=LN2):
    return lambda u: stats.norm.logpdf(u[:, 0], mu, sd) + log_scale


def test_closed_form_gaussian_1d():
    """Quantiles element-wise against the normal's to 1e-4 sd, ln Z to 1e-8 (the density
    integrates to 2), from a box centred off the mode with a wrong sd."""
    grid = grid_posterior(_gaussian_1d(), ["a"], [0.31], [0.04], [-1.0], [1.0])
    assert grid.converged
    assert_allclose(grid.quantiles_u[0], stats.norm.ppf(P, 0.3, 0.05), rtol=0, atol=1e-4 * 0.05)
    assert grid.log_evidence == pytest.approx(math.log(2.0), abs=1e-8)
    assert grid.sd_u[0] == pytest.approx(0.05, rel=1e-6)
    assert grid.error_log_evidence < 1e-3 and grid.error_quantiles_sd < 0.03


def test_the_box_grows_when_the_sd_is_too_small():
    """A start sd 10 times too small: the box grows until its faces are 16 below the top."""
    grid = grid_posterior(_gaussian_1d(), ["a"], [0.3], [0.005], [-1.0], [1.0])
    assert grid.n_growths > 0
    assert_allclose(grid.quantiles_u[0], stats.norm.ppf(P, 0.3, 0.05), rtol=0, atol=1e-4 * 0.05)


def test_closed_form_truncated_exponential_unknown_sd():
    """An unconstrained direction (sd unknown: the whole prior range) with a density that
    is largest at a prior bound: p(u) ~ exp(-u / 0.3) on [0, 2]."""
    scale, top = 0.3, 2.0
    grid = grid_posterior(lambda u: -u[:, 0] / scale, ["a"], [0.1], [np.nan], [0.0], [top])
    mass = 1 - math.exp(-top / scale)
    exact = -scale * np.log(1 - P * mass)
    assert_allclose(grid.quantiles_u[0], exact, rtol=0, atol=2e-4)
    assert grid.log_evidence == pytest.approx(math.log(scale * mass), abs=1e-3)


C = np.array([[0.04**2, 0.8 * 0.04 * 0.1], [0.8 * 0.04 * 0.1, 0.1**2]])
M = np.array([1.0, -0.5])


#: Frozen once: a frozen distribution is made with its eigendecomposition and docstrings,
#: costlier than the density it evaluates (the same numbers as one made per call).
_GAUSSIAN_2D = stats.multivariate_normal(M, C)


def _gaussian_2d(u):
    return _GAUSSIAN_2D.logpdf(u)


@pytest.fixture(scope="module")
def grid_2d():
    return grid_posterior(_gaussian_2d, ["a", "b"], [1.01, -0.45], [0.04, 0.1], [-5, -5],
                          [5, 5])


def test_closed_form_gaussian_2d(grid_2d):
    """Correlated (rho = 0.8) bivariate normal: each marginal's quantiles element-wise to
    5e-3 sd, ln Z = 0 to 1e-6."""
    assert grid_2d.converged
    for j in range(2):
        sd = math.sqrt(C[j, j])
        assert_allclose(grid_2d.quantiles_u[j], stats.norm.ppf(P, M[j], sd), rtol=0,
                        atol=5e-3 * sd)
    assert grid_2d.log_evidence == pytest.approx(0.0, abs=1e-6)


def test_draws_are_the_posterior(grid_2d):
    """20000 draws: mean within 4 standard errors, covariance within 5 %, and the
    empirical quantiles within 4 standard errors of the exact ones."""
    n = 20000
    draws = grid_2d.draws(n, np.random.default_rng(7))
    sd = np.sqrt(np.diag(C))
    assert np.all(np.abs(draws.mean(axis=0) - M) < 4 * sd / math.sqrt(n))
    assert_allclose(np.cov(draws.T), C, rtol=0.05, atol=0.05 * C[0, 1])
    for j in range(2):
        se = np.sqrt(P * (1 - P) / n) / stats.norm.pdf(stats.norm.ppf(P)) * sd[j]
        assert np.all(np.abs(np.quantile(draws[:, j], P) - stats.norm.ppf(P, M[j], sd[j]))
                      < 4 * se)


@pytest.mark.long
def test_grid_agrees_with_emcee_on_the_same_density(grid_2d):
    """emcee on the same density (seeded, 32 walkers, 3000 steps after 500 of burn-in):
    every quantile within 3 Monte Carlo standard errors (from emcee's own ESS)."""
    rng = np.random.default_rng(11)
    sampler = emcee.EnsembleSampler(32, 2, _gaussian_2d, vectorize=True)
    sampler.random_state = np.random.RandomState(11).get_state()
    start = M + 0.01 * rng.standard_normal((32, 2))
    sampler.run_mcmc(start, 3500, progress=False)
    chain = sampler.get_chain(discard=500)
    tau = emcee.autocorr.integrated_time(chain, tol=0)
    samples = chain.reshape(-1, 2)
    for j in range(2):
        ess = samples.shape[0] / tau[j]
        sd = math.sqrt(C[j, j])
        se = np.sqrt(P * (1 - P) / ess) / stats.norm.pdf(stats.norm.ppf(P)) * sd
        difference = np.abs(np.quantile(samples[:, j], P) - grid_2d.quantiles_u[j])
        assert np.all(difference < 3 * se), (j, difference / se)


def test_bad_arguments():
    with pytest.raises(ValueError, match="1 or 2"):
        grid_posterior(lambda u: np.zeros(len(u)), "abc", [0, 0, 0], [1, 1, 1], [-1] * 3,
                       [1] * 3)
    with pytest.raises(ValueError, match="lower < upper"):
        grid_posterior(_gaussian_1d(), ["a"], [0.3], [0.05], [1.0], [-1.0])
    with pytest.raises(ValueError, match="-inf at every node"):
        grid_posterior(lambda u: np.full(len(u), -np.inf), ["a"], [0.3], [0.05], [-1.0],
                       [1.0])


def test_emcee_settings_from_the_dimension():
    walkers = [settings_for_dimension(k)[0].n_walkers for k in (1, 2, 3, 4, 5, 8)]
    assert walkers == [8, 8, 12, 16, 20, 32]
    checks = [settings_for_dimension(k)[0].check_every for k in (1, 4, 5)]
    assert checks == [50, 50, 100]
    settings, rule = settings_for_dimension(4, max_steps=123)
    assert settings.max_steps == 123 and "16" in rule
    with pytest.raises(ValueError, match="ndim"):
        settings_for_dimension(0)


# --------------------------------------------------------------------------- hard shapes
# Each of these fell back to emcee (or, against a bound, converged to a wrong answer)
# before the grid refined axis by axis where the mass is, put the prior bounds on its
# lattice and rescaled itself about its mode; references are closed forms or independent
# dense 1-D quadratures of the exact marginal.


def _dense_quantiles(pdf, lo, hi, n=200001):
    """Quantiles at P of the density `pdf` on [lo, hi] by a dense trapezoid CDF."""
    y = np.linspace(lo, hi, n)
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (pdf(y[1:]) + pdf(y[:-1])) * np.diff(y))])
    return np.interp(P, cdf / cdf[-1], y)


def test_posterior_against_a_prior_bound():
    """Bivariate normal (rho = 0.3) truncated at x > -0.5, half a sd from its mode: x is a
    truncated normal, y has density phi(y) Phi((rho y + 0.5) / sqrt(1 - rho^2)) up to a
    constant; ln Z = ln Phi(0.5). Quantiles element-wise to 5e-3 sd, ln Z to 1e-3 (it
    was ln 0.5 before the bound was on the lattice: the mass in [-0.5, 0] was lost)."""
    rho, bound = 0.3, -0.5
    density = stats.multivariate_normal([0, 0], [[1, rho], [rho, 1]]).logpdf
    grid = grid_posterior(density, ["x", "y"], [0.1, 0.1], [1.2, 0.9], [bound, -20],
                          [20, 20])
    assert grid.converged
    assert grid.axes[0][0] == pytest.approx(bound, abs=1e-9)
    assert_allclose(grid.quantiles_u[0], stats.truncnorm.ppf(P, bound, np.inf), rtol=0,
                    atol=5e-3)
    y_quantiles = _dense_quantiles(lambda y: stats.norm.pdf(y) * stats.norm.sf(
        (bound - rho * y) / math.sqrt(1 - rho**2)), -12, 12)
    assert_allclose(grid.quantiles_u[1], y_quantiles, rtol=0, atol=5e-3)
    assert grid.log_evidence == pytest.approx(math.log(stats.norm.sf(bound)), abs=1e-3)


def test_strongly_correlated_gaussian_within_the_cap():
    """rho = 0.99 (the ridge 0.14 sd wide across the axes): converged within the default
    cap, most of the box interpolated (below the maximum by SKIP_DROP), quantiles to
    1e-3 sd, ln Z = 0 to 1e-3."""
    rho, sd, mean = 0.99, np.array([0.04, 0.1]), np.array([1.0, -0.5])
    cov = np.array([[sd[0]**2, rho * sd[0] * sd[1]], [rho * sd[0] * sd[1], sd[1]**2]])
    grid = grid_posterior(stats.multivariate_normal(mean, cov).logpdf, ["a", "b"],
                          mean + 0.2 * sd, 1.1 * sd, [-5, -5], [5, 5])
    assert grid.converged and grid.n_evaluations <= MAX_POINTS[2]
    assert grid.n_interpolated > grid.n_evaluations
    assert grid.n_points == grid.n_evaluations + grid.n_interpolated
    for j in range(2):
        assert_allclose(grid.quantiles_u[j], stats.norm.ppf(P, mean[j], sd[j]), rtol=0,
                        atol=1e-3 * sd[j])
    assert grid.log_evidence == pytest.approx(0.0, abs=1e-3)


def test_banana():
    """p(x, y) ~ exp(-x^2 / 2 - (y - b (x^2 - 1))^2 / (2 w^2)): x is N(0, 1); the y
    marginal's quantiles solve F(y) = P, F(y) = int phi(x) Phi((y - b (x^2 - 1)) / w) dx
    (y given x is normal), by a dense quadrature over x; ln Z = ln(2 pi w). Quantiles to
    0.03 sd (the grid's tolerance), ln Z to 1e-3."""
    b, w = 0.5, 0.3

    def density(u):
        return -0.5 * u[:, 0]**2 - 0.5 * (u[:, 1] - b * (u[:, 0]**2 - 1))**2 / w**2

    grid = grid_posterior(density, ["x", "y"], [0.0, 0.0], [1.0, 0.6], [-20, -20], [20, 20])
    assert grid.converged
    x = np.linspace(-10, 10, 4001)

    def y_cdf(y):
        return np.trapezoid(stats.norm.pdf(x) * stats.norm.cdf((y - b * (x**2 - 1)) / w), x)

    y_quantiles = [brentq(lambda y, p=p: y_cdf(y) - p, -4, 40, xtol=1e-10) for p in P]
    sd_y = math.sqrt(w**2 + 2 * b**2)
    assert_allclose(grid.quantiles_u[0], stats.norm.ppf(P), rtol=0, atol=0.03)
    assert_allclose(grid.quantiles_u[1], y_quantiles, rtol=0, atol=0.03 * sd_y)
    assert grid.log_evidence == pytest.approx(math.log(2 * math.pi * w), abs=1e-3)


def test_a_posterior_far_narrower_than_the_least_squares_sd_rescales():
    """The second sd given 380 times too large (a least-squares optimum against a bound
    with a meaningless standard error): the grid finds the mode, is made again about it
    with its own width and converges; quantiles to 1e-3 sd, ln Z = 0 to 1e-3."""
    sd, mean = np.array([0.2, 0.01]), np.array([1.0, 2.0])
    grid = grid_posterior(stats.multivariate_normal(mean, np.diag(sd**2)).logpdf, ["a", "b"],
                          [1.0, 2.3], [0.2, 3.8], [-5, -5], [5, 6])
    assert grid.converged and grid.n_rescalings >= 1
    for j in range(2):
        assert_allclose(grid.quantiles_u[j], stats.norm.ppf(P, mean[j], sd[j]), rtol=0,
                        atol=1e-3 * sd[j])
    assert grid.log_evidence == pytest.approx(0.0, abs=1e-3)


def test_a_tiny_cap_is_reported_not_converged():
    """A cap below the first refinement: not converged, and the message says so."""
    grid = grid_posterior(_gaussian_2d, ["a", "b"], [1.01, -0.45], [0.04, 0.1], [-5, -5],
                          [5, 5], max_points=50)
    assert not grid.converged and "exceeds the cap of 50" in grid.message


def test_a_vanishing_sd_at_a_prior_bound_is_no_width():
    """A least-squares sd of 1e-13 on a parameter at its prior bound (the whole-chain
    calibration's stiffness spread at its lower bound) gave a lattice whose nodes were all
    the same floating-point number (CubicSpline: x not increasing). Taken as unknown, the
    grid starts on the whole prior range and gives the bounded posterior of
    test_posterior_against_a_prior_bound, quantiles element-wise to 5e-3 sd."""
    rho, bound = 0.3, -0.5
    density = stats.multivariate_normal([0, 0], [[1, rho], [rho, 1]]).logpdf
    grid = grid_posterior(density, ["x", "y"], [bound, 0.1], [1e-13, 0.9], [bound, -20],
                          [20, 20])
    assert grid.converged
    assert np.all(np.diff(grid.axes[0]) > 0)
    assert_allclose(grid.quantiles_u[0], stats.truncnorm.ppf(P, bound, np.inf), rtol=0,
                    atol=5e-3)
    assert grid.log_evidence == pytest.approx(math.log(stats.norm.sf(bound)), abs=1e-3)
