"""The comparison's cheap local look (least_squares(local="levenberg-marquardt")): from a
start in the optimum's valley it reaches the optimum Nelder-Mead reaches, with a fraction
of the likelihood calls, and never ends below its start."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers.fitcases import longwave_case
from monofit.errors import FitError
from monofit.inference.least_squares import _REASSIGN_ROUNDS, least_squares
from monofit.inference.likelihood import PeakLikelihood
from monofit.inference.param_choice import LOOK_BUDGET
from monofit.inference.params import build_problem


@pytest.fixture(scope="module")
def longwave(tmp_path_factory):
    scene, peaks = longwave_case(tmp_path_factory.mktemp("lw"), np.random.default_rng(3))
    problem = build_problem(scene, peaks, scene.model)
    likelihood = PeakLikelihood(problem, peaks)
    truth_u = np.log([peaks.truth[name] for name in problem.names])
    return likelihood, truth_u


def test_levenberg_marquardt_look_reaches_the_nelder_mead_optimum(longwave):
    """Start 3 standard errors off the truth in both springs (inside the valley of the
    right branch assignment, as a nested candidate's optimum is): the optimum Nelder-Mead
    reaches from there to 0.01 standard errors, ln L to 1e-3, the same standard errors to
    0.1 %, in fewer calls."""
    likelihood, truth_u = longwave
    stderr_u = least_squares(likelihood, np.random.default_rng(0), n_starts=1, n_candidates=0,
                             schedule=(0.0, 0.0), start_u=truth_u,
                             local="levenberg-marquardt").stderr_u
    start = truth_u + 3.0 * stderr_u * np.array([1.0, -1.0])
    looks = {local: least_squares(likelihood, np.random.default_rng(0), n_starts=1,
                                  n_candidates=0, schedule=(0.0, 0.0), start_u=start,
                                  local=local)
             for local in ("nelder-mead", "levenberg-marquardt")}
    reference, cheap = looks["nelder-mead"], looks["levenberg-marquardt"]
    assert_allclose(cheap.u, reference.u, rtol=0, atol=0.01 * reference.stderr_u.min())
    assert cheap.log_likelihood == pytest.approx(reference.log_likelihood, abs=1e-3)
    assert_allclose(cheap.stderr_u, reference.stderr_u, rtol=1e-3)
    assert cheap.log_likelihood >= likelihood(start[None, :])[0]
    assert cheap.n_calls < reference.n_calls
    assert 0 < cheap.starts[0]["nfev"] < reference.starts[0]["nfev"]


def test_unknown_local_method(longwave):
    likelihood, truth_u = longwave
    with pytest.raises(ValueError, match="`local` must be one of"):
        least_squares(likelihood, np.random.default_rng(0), n_candidates=0,
                      start_u=truth_u, local="powell")


def test_look_within_its_budget_and_failing_beyond_it(longwave):
    """The same look from 3 standard errors off: with the comparison's budget
    (LOOK_BUDGET (k + 1) evaluations a refinement) it converges to the uncapped look's
    optimum (ln L to 1e-6) within rounds x budget evaluations; with a budget of one
    iteration (k + 1 evaluations: one forward-difference Jacobian) it cannot converge
    and says so, a FitError rather than an optimum."""
    likelihood, truth_u = longwave
    k = truth_u.size
    stderr_u = least_squares(likelihood, np.random.default_rng(0), n_starts=1, n_candidates=0,
                             schedule=(0.0, 0.0), start_u=truth_u,
                             local="levenberg-marquardt").stderr_u
    start = truth_u + 3.0 * stderr_u * np.array([1.0, -1.0])

    def look(budget):
        return least_squares(likelihood, np.random.default_rng(0), n_starts=1, n_candidates=0,
                             schedule=(0.0, 0.0), start_u=start, local="levenberg-marquardt",
                             refine_budget=budget)

    free, capped = look(200), look(LOOK_BUDGET)
    assert capped.log_likelihood == pytest.approx(free.log_likelihood, abs=1e-6)
    assert_allclose(capped.u, free.u, rtol=0, atol=1e-3 * free.stderr_u.min())
    assert capped.starts[0]["nfev"] <= _REASSIGN_ROUNDS * LOOK_BUDGET * (k + 1) + 2
    with pytest.raises(FitError, match="did not converge|does not converge|cannot start"):
        look(1)
    with pytest.raises(ValueError, match="`refine_budget` must be positive"):
        look(0)
