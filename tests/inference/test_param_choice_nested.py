"""The nested start of the fast comparison: a candidate whose directly nested one could not
be fitted starts from the one nested in that (nesting is transitive), and its BIC rules
compare against that one."""
import math
from types import SimpleNamespace

import pytest

from monofit.inference.param_choice import (
    Candidate,
    CandidateFit,
    _nested_bic,
    _nested_start,
    information_criteria,
)

SINGLE = Candidate("single-adhesion", True)
ADHESION = Candidate("adhesion", True)
STIFFNESS = Candidate("stiffness", True)
N_PEAKS = 40


def _fitted(candidate, log_likelihood, ndim, values):
    fit = SimpleNamespace(lsq=SimpleNamespace(values=values, log_likelihood=log_likelihood),
                          problem=SimpleNamespace(ndim=ndim))
    return CandidateFit(candidate, None, fit, N_PEAKS)


def _failed(candidate):
    return CandidateFit(candidate, None, None, N_PEAKS, error="FitError: did not converge",
                        search="local")


def test_start_from_the_parent_when_it_was_fitted():
    single = _fitted(SINGLE, -100.0, 1, {"work_of_adhesion_J_m2": 0.02})
    adhesion = _fitted(ADHESION, -90.0, 2, {"work_of_adhesion_J_m2": 0.03,
                                             "sphere_work_of_adhesion_J_m2": 0.01})
    fits = [single, adhesion]
    assert _nested_start(STIFFNESS, fits) == {"work_of_adhesion_J_m2": 0.03,
                                              "sphere_work_of_adhesion_J_m2": 0.01}
    assert _nested_bic(STIFFNESS, fits) == pytest.approx(
        information_criteria(-90.0, 2, N_PEAKS)[1], rel=1e-12)


def test_start_from_the_grandparent_when_the_parent_failed():
    """single-adhesion's w gives both works of adhesion of the four-spring candidate."""
    fits = [_fitted(SINGLE, -100.0, 1, {"work_of_adhesion_J_m2": 0.02}), _failed(ADHESION)]
    assert _nested_start(STIFFNESS, fits) == {"work_of_adhesion_J_m2": 0.02,
                                              "sphere_work_of_adhesion_J_m2": 0.02}
    assert _nested_bic(STIFFNESS, fits) == pytest.approx(
        information_criteria(-100.0, 1, N_PEAKS)[1], rel=1e-12)


def test_no_start_without_a_fitted_nested_candidate():
    fits = [_failed(SINGLE), _failed(ADHESION)]
    assert _nested_start(STIFFNESS, fits) is None
    assert _nested_bic(STIFFNESS, fits) == math.inf
    assert _nested_start(SINGLE, fits) is None   # nothing is nested in a single work
