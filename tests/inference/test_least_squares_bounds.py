"""Least squares at a prior bound: the stated standard error is the residuals' own curvature
in the sampling space, not the vanishing slope of lmfit's bound transform there."""
import math

import numpy as np
from numpy.testing import assert_allclose

import monofit.models
from helpers.fitcases import scene_file, vertical_case
from monofit import load_scene
from monofit.inference.least_squares import least_squares
from monofit.inference.likelihood import PeakLikelihood
from monofit.inference.params import build_problem


def _bounded_fit(tmp_path, upper_factor):
    """K_N alone free under `vertical`, its prior's upper bound `upper_factor` times the
    truth; the fit, the peaks and the problem."""
    scene, peaks = vertical_case(tmp_path, np.random.default_rng(1))
    truth = peaks.truth["K_N_N_per_m"]
    fit = (f'[fit]\nparameterisation = "stiffness"\n[fit.K_N_N_per_m]\n'
           f"min = {0.3 * truth!r}\nmax = {upper_factor * truth!r}\nvalue = {0.6 * truth!r}\n"
           "[fit.K_S_N_per_m]\nfixed = true\n")
    bounded = load_scene(scene_file(tmp_path, fit=fit, name="bounded"))
    problem = build_problem(bounded, peaks, bounded.model)
    result = least_squares(PeakLikelihood(problem, peaks), np.random.default_rng(0),
                           n_starts=1, n_candidates=0)
    return result, peaks, problem


def _gauss_newton_sd(problem, peaks, result):
    """sd of ln K_N from the branch derivatives (implicit differentiation, no finite
    difference) at the optimum: 1 / sqrt(sum_i (K_N d f_b(i) / d K_N / s_i)^2) over the
    peaks the refinement assigns."""
    monolayer = problem.monolayer.with_stiffness(K_N=result.values["K_N_N_per_m"])
    k, inverse = np.unique(peaks.k_rad_per_m, return_inverse=True)
    d_omega = monofit.models.branch_derivatives(monolayer, k, "vertical").d_omega
    used = result.assignment >= 0
    slope = d_omega[inverse[used], result.assignment[used], 0].real / (2.0 * math.pi)
    column = monolayer.K_N * slope / peaks.sigma_Hz[used]
    return 1.0 / math.sqrt(float(np.sum(column ** 2)))


def test_a_parameter_at_its_bound_states_the_residuals_curvature(tmp_path):
    # the truth lies 10 % above the upper bound: the optimum sits on the bound
    result, peaks, problem = _bounded_fit(tmp_path, 0.9)
    assert_allclose(result.u[0], problem.u_upper[0], rtol=0, atol=1e-4)
    expected = _gauss_newton_sd(problem, peaks, result)
    # one-sided difference of step 1e-4 in ln K against the exact derivative
    assert_allclose(result.stderr_u[0], expected, rtol=2e-3)
    assert_allclose(result.stderr["K_N_N_per_m"], result.values["K_N_N_per_m"] * expected,
                    rtol=2e-3)
    assert "at a prior bound" in result.message


def test_an_interior_optimum_keeps_lmfits_covariance(tmp_path):
    # the truth well inside the bounds: lmfit's covariance, the same curvature
    result, peaks, problem = _bounded_fit(tmp_path, 3.0)
    assert problem.u_upper[0] - result.u[0] > 0.5
    assert_allclose(result.stderr_u[0], _gauss_newton_sd(problem, peaks, result), rtol=2e-3)
    assert "prior bound" not in result.message
