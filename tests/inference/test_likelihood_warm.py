"""The likelihood's warm-started forward calls (inside `PeakLikelihood.search`) against
cold, checked ones.

In a search each call refines its roots from those of the nearest parameter set of the
previous call (`PeakLikelihood.warm_start`) and skips the count check; the branches are the
same to the refinement's tolerance (4 ulps on (omega / c_T k)^2), so along a walk of the
kind a fit makes (single sets, and batches of other sizes) every model frequency agrees
with a cold likelihood's to 1e-13 relative and ln L to 1e-9 absolute (ln L of these scenes
is of order 1e2: a few hundred ulps of it). Outside a search the calls are cold and checked.
"""
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from monofit.formats.peaks import read_peaks
from monofit.formats.scene import load_scene
from monofit.inference.likelihood import PeakLikelihood
from monofit.inference.params import build_problem

DATA = Path(__file__).resolve().parents[2] / "data_synthetic"


def _pair(name):
    scene = load_scene(DATA / "scenes" / f"{name}.toml")
    peaks = read_peaks(DATA / "peaks" / f"{name}.csv")
    problem = build_problem(scene, peaks, "elastic-full")
    warm = PeakLikelihood(problem, peaks, visibility=scene.visibility)
    cold = PeakLikelihood(problem, peaks, visibility=scene.visibility)
    cold.warm_start = False
    return problem, warm, cold


@pytest.mark.parametrize("name", ["silica-isolated", "silica-interacting",
                                  "polystyrene-on-aluminium-glass"])
def test_walk_warm_equals_cold(name):
    problem, warm, cold = _pair(name)
    rng = np.random.default_rng(11)
    start = problem.start_u
    steps = [start + 0.02 * rng.standard_normal((1, start.size)) * (i + 1) for i in range(6)]
    steps += [start + 0.05 * rng.standard_normal((n, start.size)) for n in (5, 3, 1, 8)]
    steps += [steps[-1] + 1e-7 * rng.standard_normal(steps[-1].shape)]   # a Jacobian step
    for u in steps:
        u = u[problem.in_bounds(u)]
        if u.shape[0] == 0:
            continue
        a, b = warm.search(warm.terms, u), cold.terms(u)
        assert_array_equal(a.ok, b.ok)
        assert_array_equal(np.isnan(a.f_model_Hz), np.isnan(b.f_model_Hz))
        assert_allclose(a.f_model_Hz, b.f_model_Hz, rtol=1e-13, atol=0, equal_nan=True)
        assert_allclose(a.log_likelihood, b.log_likelihood, rtol=0, atol=1e-9)
    assert warm.search(warm._warm_guess, u) is not None
    assert warm._warm_guess(u) is None and cold.search(cold._warm_guess, u) is None


def test_nearest_previous_set_is_the_guess():
    """The guess of each new set is the previous call's branches at its nearest set."""
    problem, warm, _ = _pair("silica-isolated")
    u_prev = problem.start_u + np.array([[0.0], [0.1], [-0.1]])[:, :problem.start_u.size]
    omega_prev = warm._solve(u_prev)[0]
    u_new = u_prev[[2, 0, 1, 1]] + 1e-3
    assert_array_equal(warm.search(warm._warm_guess, u_new), omega_prev[[2, 0, 1, 1]])


def test_search_skips_the_count_check_and_restores_it(monkeypatch):
    """`search` runs a function with the forward calls warm-started and the count check off,
    and puts both back afterwards, also when the function raises; outside it the calls are
    cold and checked."""
    import monofit.inference.likelihood as likelihood_module

    problem, warm, _ = _pair("silica-isolated")
    seen = []
    real = likelihood_module.solve_batch

    def spy(*args, verify=True, warm_start=None, **kwargs):
        seen.append((verify, warm_start is not None))
        return real(*args, verify=verify, warm_start=warm_start, **kwargs)

    monkeypatch.setattr(likelihood_module, "solve_batch", spy)
    u = problem.start_u[None, :]
    inside = warm.search(warm.terms, u)
    outside = warm.terms(u)
    assert seen == [(False, True), (True, False)]
    assert_allclose(inside.log_likelihood, outside.log_likelihood, rtol=0, atol=1e-9)

    def fails():
        assert not warm.verify and warm._searching
        raise RuntimeError("inside")

    with pytest.raises(RuntimeError, match="inside"):
        warm.search(fails)
    assert warm.verify is True and not warm._searching
