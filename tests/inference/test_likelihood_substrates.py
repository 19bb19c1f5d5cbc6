"""The likelihood of a fit with the substrate's speeds free: every batch of parameter sets
solved in one call though each set has its own half-space, and the group velocity's second
solve followed from the first; the same ln L as set by set and solved (`models` tests prove
the poles equal)."""
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from monofit import benchmark_files
from monofit.formats.peaks import read_peaks
from monofit.formats.scene import load_scene
from monofit.inference.likelihood import PeakLikelihood
from monofit.inference.params import build_problem

SCENE = "silica-substrate-off-nominal"


@pytest.fixture(scope="module")
def likelihood():
    scene_file, peaks_file = benchmark_files(SCENE)
    scene, peaks = load_scene(scene_file), read_peaks(peaks_file)
    problem = build_problem(scene, peaks, "elastic-longwave")
    assert {"substrate_c_L_m_per_s", "substrate_c_T_m_per_s"} <= set(problem.names)
    return PeakLikelihood(problem, peaks, walkoff_width_m=112e-6)


def _points(problem, n, seed=5):
    rng = np.random.default_rng(seed)
    span = problem.u_upper - problem.u_lower
    return np.clip(problem.start_u + 1e-3 * span * rng.standard_normal((n, problem.ndim)),
                   problem.u_lower, problem.u_upper)


def test_sets_on_their_own_substrates_solved_together_as_one_by_one(likelihood, monkeypatch):
    u = _points(likelihood.problem, 12)
    omega, detect = likelihood._solve(u)
    assert likelihood._solve_substrates(u) is not None       # the batched path is taken
    monkeypatch.setattr(PeakLikelihood, "_solve_substrates", lambda self, u, shift=0.0: None)
    each, each_detect = likelihood._solve(u)
    assert_array_equal(omega, each)
    assert_array_equal(detect, each_detect)


def test_the_group_velocities_are_solved_unless_asked_to_follow(likelihood):
    u = _points(likelihood.problem, 2, seed=8)
    assert not likelihood.follow_poles
    assert likelihood._followed(u, likelihood._solve(u)[0], 1e-5) is None


def test_followed_group_velocities_give_the_solved_widths(likelihood, monkeypatch):
    u = _points(likelihood.problem, 6, seed=8)
    monkeypatch.setattr(likelihood, "follow_poles", True)
    assert likelihood._followed(u, likelihood._solve(u)[0], 1e-5) is not None   # taken
    followed = likelihood.terms(u)
    monkeypatch.setattr(PeakLikelihood, "_followed", lambda self, u, omega, h: None)
    solved = likelihood.terms(u)
    assert_array_equal(followed.f_model_Hz, solved.f_model_Hz)
    # v_g is a difference over k h, h = 1e-5, of roots polished to 1e-14: 1e-9 of v_g
    assert_allclose(followed.halfwidth_model_Hz, solved.halfwidth_model_Hz, rtol=1e-8,
                    equal_nan=True)
    assert_allclose(followed.log_likelihood, solved.log_likelihood, rtol=1e-10)
