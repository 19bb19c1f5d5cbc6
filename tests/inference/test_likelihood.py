"""The peak likelihood against brute-force sums, outlier flags, jitter, NaN handling."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import monofit.inference.likelihood as likelihood_module
import monofit.models
from helpers.fitcases import longwave_case, vertical_case
from monofit.formats.peaks import Peaks
from monofit.inference.likelihood import LogPosterior, PeakLikelihood
from monofit.inference.params import build_problem


def brute_force(problem, peaks, u, *, window, threshold=0.1):
    """ln L of one parameter set by explicit loops over peaks and branches (an unlabelled
    peak weighs each branch by its detectability w = (1 + t^2) v^2 / (v^2 + t^2),
    v = sqrt(w0^2 + Z^2), normalised over the branches at its k)."""
    values = {name: float(v[0]) for name, v in problem.values(np.atleast_2d(u)).items()}
    springs = {name: values[key] for key, name in (
        ("K_N_N_per_m", "K_N"), ("K_S_N_per_m", "K_S"),
        ("G_N_N_per_m", "G_N"), ("G_S_N_per_m", "G_S")) if key in values}
    monolayer = problem.monolayer.with_stiffness(**springs)
    eps = values["outlier_fraction"]
    jitter = values.get("jitter_Hz", 0.0)
    total = 0.0
    for i in range(len(peaks)):
        solved = monofit.models.solve(monolayer, [peaks.k_rad_per_m[i]], problem.model)
        f_model, modes = solved.f_Hz[0], solved.modes[0]
        sigma = 0.0 if peaks.sigma_Hz is None else peaks.sigma_Hz[i]
        width = math.sqrt(sigma**2 + jitter**2)
        density = 0.0
        label = peaks.branch[i]
        weights = [(1 + threshold**2) * (m[1] ** 2 + m[3] ** 2)
                   / (m[1] ** 2 + m[3] ** 2 + threshold**2)
                   for f_b, m in zip(f_model, modes) if not math.isnan(f_b)]
        total_weight = sum(weights)
        for b, f_b in enumerate(f_model):
            if math.isnan(f_b):
                continue
            normal = math.exp(-0.5 * ((peaks.f_Hz[i] - f_b) / width) ** 2) / (
                math.sqrt(2 * math.pi) * width)
            if label < 0:
                density += normal * weights[b] / total_weight
            elif b == label:
                density += normal
        total += math.log((1 - eps) * density + eps / (window[1] - window[0]))
    return total


@pytest.mark.parametrize("labels", ["none", "all", "some"])
def test_mixture_equals_brute_force(tmp_path, rng, labels):
    scene, peaks = longwave_case(tmp_path, rng, labels=labels != "none")
    if labels == "some":  # every other peak unlabelled
        branch = np.where(np.arange(len(peaks)) % 2, peaks.branch, -1)
        peaks = Peaks(peaks.k_rad_per_m, peaks.f_Hz, peaks.sigma_Hz, branch, truth=peaks.truth)
        assert 0 < np.count_nonzero(peaks.branch >= 0) < len(peaks)
    problem = build_problem(scene, peaks, scene.model)
    like = PeakLikelihood(problem, peaks)
    u = problem.start_u[None, :] + np.array([[0.0, 0.0], [0.01, -0.02], [-0.03, 0.015]])
    got = like(u)
    for row, value in zip(u, got):
        expected = brute_force(problem, peaks, row, window=like.window_Hz)
        assert_allclose(value, expected, rtol=1e-10)


def test_nan_padding_takes_no_part(tmp_path, rng):
    """At the lowest k the longwave model has one branch; the others are NaN padding."""
    scene, peaks = longwave_case(tmp_path, rng, n_k=6)
    f = monofit.models.solve(scene.monolayer, np.unique(peaks.k_rad_per_m), scene.model).f_Hz
    assert np.isnan(f).any()  # the case has padding
    problem = build_problem(scene, peaks, scene.model)
    like = PeakLikelihood(problem, peaks)
    terms = like.terms(problem.start_u[None, :])
    assert np.all(np.isfinite(terms.log_density))
    assert not np.isnan(terms.branch_probability).any()
    assert_allclose(terms.branch_probability.sum(-1) + terms.outlier_probability, 1.0,
                    rtol=1e-12)
    assert np.all(terms.branch_probability[np.isnan(terms.f_model_Hz)] == 0.0)


def test_far_peak_is_flagged_and_others_not(tmp_path, rng):
    scene, peaks = longwave_case(tmp_path, rng, outliers=[(3, 5.0e8)])
    problem = build_problem(scene, peaks, scene.model)
    like = PeakLikelihood(problem, peaks)
    q = like.terms(problem.start_u[None, :]).outlier_probability[0]
    assert q[3] > 0.999
    # The others sit on branches (partly visible ones weigh a little less): far from the
    # 0.5 at which a peak is flagged.
    assert np.all(np.delete(q, 3) < 1e-2)
    brute = brute_force(problem, peaks, problem.start_u, window=like.window_Hz)
    assert_allclose(like(problem.start_u[None, :])[0], brute, rtol=1e-10)


def test_jitter_replaces_missing_sigma(tmp_path, rng):
    scene, peaks = vertical_case(tmp_path, rng, with_sigma=False)
    problem = build_problem(scene, peaks, scene.model)
    assert "jitter_Hz" in problem.names
    like = PeakLikelihood(problem, peaks)
    u = problem.start_u.copy()
    j = problem.names.index("jitter_Hz")
    for jitter in (2e5, 5e5, 2e6):
        u[j] = math.log(jitter)
        terms = like.terms(u[None, :])
        assert_allclose(terms.width_Hz, jitter, rtol=1e-14)
        assert_allclose(terms.log_likelihood[0],
                        brute_force(problem, peaks, u, window=like.window_Hz), rtol=1e-10)


def test_jitter_adds_in_quadrature(tmp_path, rng):
    scene, peaks = vertical_case(tmp_path, rng, fit="[fit]\njitter = true\n")
    problem = build_problem(scene, peaks, scene.model)
    like = PeakLikelihood(problem, peaks)
    u = problem.start_u.copy()
    u[problem.names.index("jitter_Hz")] = math.log(1.2e6)
    width = like.terms(u[None, :]).width_Hz[0]
    assert_allclose(width, math.hypot(0.5e6, 1.2e6), rtol=1e-14)
    assert_allclose(like(u[None, :])[0],
                    brute_force(problem, peaks, u, window=like.window_Hz), rtol=1e-10)


def test_continuous_across_parameters(tmp_path, rng):
    """Halving the grid step halves the largest jump of ln L: no discontinuity, even where
    branches swap their peaks."""
    scene, peaks = longwave_case(tmp_path, rng)
    problem = build_problem(scene, peaks, scene.model)
    like = PeakLikelihood(problem, peaks)
    jumps = []
    for n in (401, 801):
        u = np.tile(problem.start_u, (n, 1))
        u[:, 1] += np.linspace(-0.6, 0.6, n)  # K_S through a factor 3.3
        value = like(u)
        assert np.all(np.isfinite(value))
        jumps.append(np.max(np.abs(np.diff(value))))
    assert jumps[1] < 0.6 * jumps[0]


def test_failed_solve_is_minus_inf_for_that_set_only(tmp_path, rng, monkeypatch):
    scene, peaks = vertical_case(tmp_path, rng)
    problem = build_problem(scene, peaks, scene.model)
    like = PeakLikelihood(problem, peaks)
    real = likelihood_module.solve_batch

    def flaky(monolayer, k, model, springs, **options):
        if np.any(springs["K_N"] > 2000.0):
            raise monofit.models.DispersionError("test: refused")
        return real(monolayer, k, model, springs, **options)

    monkeypatch.setattr(likelihood_module, "solve_batch", flaky)
    u = np.tile(problem.start_u, (3, 1))
    u[1, 0] = math.log(3000.0)
    value = like(u)
    assert value[1] == -np.inf
    assert np.all(np.isfinite(value[[0, 2]]))
    assert like.n_failures == 1
    assert "refused" in like.first_failure
    posterior = LogPosterior(like)
    assert posterior(u)[1] == -np.inf and posterior.n_nan == 0


def test_posterior_outside_bounds_costs_no_solve(tmp_path, rng):
    scene, peaks = vertical_case(tmp_path, rng)
    problem = build_problem(scene, peaks, scene.model)
    like = PeakLikelihood(problem, peaks)
    posterior = LogPosterior(like)
    outside = problem.u_upper[None, :] + 1.0
    before = like.n_sets
    assert posterior(outside)[0] == -np.inf
    assert like.n_sets == before
