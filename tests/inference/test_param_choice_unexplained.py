"""The fast comparison's early stop when a richer candidate's local fit cannot start: it stands
where the best candidate so far explains the peaks, and gives way to a global search where
that candidate leaves most of them unexplained (touching spheres with weak sphere-sphere
springs seen as isolated spheres: the four springs explain every peak, the isolated ones a
quarter of them)."""
from types import SimpleNamespace

import numpy as np
import pytest

from monofit.errors import FitError
from monofit.inference import param_choice
from monofit.inference.param_choice import Candidate, CandidateFit, _best_unexplained

N_PEAKS = 40
ISOLATED = Candidate("stiffness", False)
ADHESION = Candidate("adhesion", True)
FOUR = Candidate("stiffness", True)


def _fit(log_likelihood, ndim, n_unexplained):
    """A least-squares fit whose likelihood leaves `n_unexplained` peaks to the outliers."""
    q = np.zeros((1, N_PEAKS))
    q[0, :n_unexplained] = 0.9
    likelihood = SimpleNamespace(terms=lambda u: SimpleNamespace(outlier_probability=q))
    return SimpleNamespace(lsq=SimpleNamespace(log_likelihood=log_likelihood, u=np.zeros(ndim),
                                               stderr_u=None, values={}),
                           problem=SimpleNamespace(ndim=ndim), likelihood=likelihood)


def test_best_unexplained_reads_the_best_candidate_only():
    few = CandidateFit(ISOLATED, None, _fit(-100.0, 2, 30), N_PEAKS)
    worse = CandidateFit(ADHESION, None, _fit(-200.0, 2, 0), N_PEAKS)
    assert _best_unexplained([few, worse]) == 30
    # exactly half unexplained is not "most" (FLAGGED_FAILURE_FRACTION = 0.5)
    half = CandidateFit(ISOLATED, None, _fit(-100.0, 2, 20), N_PEAKS)
    assert _best_unexplained([half, worse]) is None
    # the best explains the peaks, a worse one does not: nothing to gain
    good = CandidateFit(ISOLATED, None, _fit(-100.0, 2, 1), N_PEAKS)
    bad = CandidateFit(ADHESION, None, _fit(-300.0, 2, 35), N_PEAKS)
    assert _best_unexplained([good, bad]) is None
    assert _best_unexplained([CandidateFit(FOUR, None, None, N_PEAKS, error="x")]) is None


@pytest.mark.parametrize("n_unexplained, searched", [(30, True), (2, False)])
def test_a_failed_local_look_is_searched_globally_only_when_the_best_explains_few(
        monkeypatch, n_unexplained, searched):
    """stiffness, isolated (the best, leaving `n_unexplained` of 40 peaks) and adhesion,
    interacting (9 BIC worse: beyond DECISIVE_BIC) are fitted; the four springs' local fit
    from the adhesion optimum cannot start."""
    fitted = {ISOLATED: _fit(-100.0, 2, n_unexplained), ADHESION: _fit(-104.5, 2, 0),
              FOUR: _fit(-50.0, 4, 0)}
    global_calls = []

    def fit_least_squares(scene, peaks, **options):
        global_calls.append((scene.candidate, options.get("start")))
        return fitted[scene.candidate]

    def local_look(scene, peaks, candidate, fits, local_look, **options):
        raise FitError("least squares: the local look cannot start")

    monkeypatch.setattr(param_choice, "candidates", lambda scene: (ISOLATED, ADHESION, FOUR))
    monkeypatch.setattr(param_choice, "candidate_scene",
                        lambda scene, candidate: SimpleNamespace(candidate=candidate, fit=None))
    monkeypatch.setattr(param_choice, "fit_least_squares", fit_least_squares)
    monkeypatch.setattr(param_choice, "_local_look", local_look)
    monkeypatch.setattr(param_choice, "_nested_start",
                        lambda candidate, fits: {"w": 1.0} if candidate == FOUR else None)
    monkeypatch.setattr(param_choice, "laplace_log_evidence",
                        lambda *args: SimpleNamespace(log_evidence=None))
    monkeypatch.setattr(param_choice, "_grid_where_it_matters", lambda fits, adaptive: fits)
    monkeypatch.setattr(param_choice, "_choose", lambda fits, declared: (0, "bic", "test"))
    scene = SimpleNamespace(fit=None, monolayer=SimpleNamespace(is_isolated=True), name="s",
                            path="s.toml")
    comparison = param_choice.compare_parameterisations(scene, list(range(N_PEAKS)),
                                                        parameterisation="auto", fast=True)
    four = next(f for f in comparison.fits if f.candidate == FOUR)
    assert [c for c, _ in global_calls] == [ISOLATED, ADHESION] + ([FOUR] if searched else [])
    assert four.ok is searched
    if searched:
        assert global_calls[-1][1] == {"w": 1.0}      # the nested optimum is one of its starts
        assert four.search == "global"
    else:
        assert "cannot start" in four.error and four.search == "local"
