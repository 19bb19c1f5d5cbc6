"""Which springs the peaks identify (`monofit.inference.identifiability`): the untied
posterior's sd against closed forms of constructed Fisher matrices, a spring the forward
model has no branch for (the vertical model has no K_S) against the same spring seen by the
full model, the Gauss-Newton information against the likelihood's own curvature, and the
warning and verdict that follow."""
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers.paths import ROOT as REPO
from monofit.formats.peaks import read_peaks
from monofit.formats.record import Verdict
from monofit.formats.scene import load_scene
from monofit.inference.identifiability import (
    NARROWER_BY,
    TESTED_SD,
    Identifiability,
    identifiability,
    untied_information,
    untied_ratios,
    with_identifiability,
)
from monofit.inference.likelihood import PeakLikelihood
from monofit.inference.param_choice import Candidate, candidate_scene
from monofit.inference.params import build_problem


def test_a_parameter_without_information_keeps_its_prior():
    """F = diag(a, 0): rho = (1 / sqrt(1 + a sd_1^2), 1) exactly."""
    prior_sd = np.array([0.5, 2.0])
    a = 40.0
    sd, ratio = untied_ratios(np.diag([a, 0.0]), prior_sd)
    assert_allclose(ratio, [1.0 / np.sqrt(1.0 + a * 0.25), 1.0], rtol=1e-12)
    assert_allclose(sd, ratio * prior_sd, rtol=1e-12)


def test_a_combination_measured_leaves_each_spring_unidentified():
    """F = c v v^T, v = (1, 1) / sqrt 2, unit priors: (F + 1)^-1 = 1 - c / (1 + c) v v^T,
    so each marginal keeps sqrt(1 - c / (2 (1 + c))) of its prior, -> 1/sqrt 2 however
    large c: the sum is measured, neither spring alone."""
    v = np.array([1.0, 1.0]) / np.sqrt(2.0)
    for c in (1.0, 1e3, 1e9):
        _, ratio = untied_ratios(c * np.outer(v, v), np.ones(2))
        assert_allclose(ratio, np.sqrt(1.0 - c / (2.0 * (1.0 + c))), rtol=1e-9)
    assert ratio.min() > 0.7


def test_bad_prior_widths_are_refused():
    with pytest.raises(ValueError, match="prior_sd"):
        untied_ratios(np.eye(2), np.array([1.0, 0.0]))


@pytest.fixture(scope="module")
def isolated():
    """Isolated silica, its committed peaks, the adhesion parameterisation at w = 0.063."""
    scene = load_scene(REPO / "data_synthetic/scenes/silica-isolated.toml")
    peaks = read_peaks(REPO / "data_synthetic/peaks/silica-isolated.csv")
    scene = candidate_scene(scene, Candidate("adhesion", False))
    return scene, peaks


def _stated(problem, u, relative_sd=1e-4):
    """``parameters`` of a fit that states every spring to `relative_sd`."""
    springs = problem.derived(problem.values(u[None, :]))
    return {name: {"constrained": True, "q16": float(v[0]) * (1 - relative_sd),
                   "q84": float(v[0]) * (1 + relative_sd)} for name, v in springs.items()}


def _case(isolated, model):
    scene, peaks = isolated
    problem = build_problem(scene, peaks, model)
    likelihood = PeakLikelihood(problem, peaks, visibility=scene.visibility)
    u = np.log([0.063])
    return likelihood, u, np.zeros(len(peaks))


def test_a_spring_without_a_branch_is_named(isolated):
    """The vertical model has no K_S: its row of F is zero, its untied posterior is its
    prior (rho = 1 to rounding), and a fit that states it (through Mindlin's tie) is
    warned about, by name; K_N is measured."""
    likelihood, u, outlier = _case(isolated, "vertical")
    check = identifiability(likelihood, u, outlier, _stated(likelihood.problem, u))
    ratio = dict(zip(check.names, check.ratio))
    assert check.names == ("K_N_N_per_m", "K_S_N_per_m")
    assert ratio["K_S_N_per_m"] == pytest.approx(1.0, abs=1e-12)
    assert ratio["K_N_N_per_m"] < 1e-3
    assert check.not_identified == ("K_S_N_per_m",)
    assert check.warning.startswith("K_S is not constrained by these peaks")
    assert "Mindlin" in check.warning and "K_N" not in check.warning.split(":")[0]
    verdict = with_identifiability(Verdict.judge(34, 0, ["work_of_adhesion_J_m2"], []), check)
    assert verdict.status == "doubtful"
    assert verdict.warnings[-1] == check.warning
    assert check.warning in verdict.message
    assert Identifiability.from_json(check.to_json()) == check


def test_a_spring_with_its_branch_is_not_named(isolated):
    """The same peaks and tie with the long-wave elastic model, whose horizontal-rotational
    branch the peaks near 15 um sample: K_S is measured, no warning, the verdict as it was."""
    likelihood, u, outlier = _case(isolated, "elastic-longwave")
    check = identifiability(likelihood, u, outlier, _stated(likelihood.problem, u))
    sd = dict(zip(check.names, check.posterior_sd_u))
    assert sd["K_S_N_per_m"] < TESTED_SD / 10
    assert check.not_identified == () and check.warning is None
    verdict = Verdict.judge(34, 0, ["work_of_adhesion_J_m2"], [])
    assert with_identifiability(verdict, check) is verdict


def test_an_honest_interval_is_not_warned_about(isolated):
    """A fit that states K_S as widely as the untied data allow (its own sd of ln K_S
    above sigma_s / NARROWER_BY) is not warned about, nor one that calls it unconstrained."""
    likelihood, u, outlier = _case(isolated, "vertical")
    stated = _stated(likelihood.problem, u)
    untied_sd = identifiability(likelihood, u, outlier, stated).posterior_sd_u[1]
    wide = 1.01 * untied_sd / NARROWER_BY
    stated["K_S_N_per_m"].update(q16=np.exp(-wide), q84=np.exp(wide))
    assert identifiability(likelihood, u, outlier, stated).warning is None
    stated["K_S_N_per_m"] = {"constrained": False, "q16": 1.0, "q84": 1.0001}
    assert identifiability(likelihood, u, outlier, stated).warning is None


def test_the_information_is_the_likelihood_s_curvature(isolated):
    """A second route: at the optimum of the untied problem the Gauss-Newton F equals
    minus the Hessian of ln L by central differences (every peak explained; the residual
    curvature terms sum r_i d2 r_i are small there), element by element to 5 %."""
    likelihood, u, outlier = _case(isolated, "elastic-longwave")
    untied, u0, prior_sd, information, n_rows = untied_information(likelihood, u, outlier)
    assert n_rows == 2 * len(outlier)      # each explained peak: its frequency and its FWHM
    full = PeakLikelihood(untied, likelihood.peaks, visibility=likelihood.visibility)
    scale = 1.0 / np.sqrt(np.diag(information))
    h = 0.05 * scale
    m = u0.size
    points = [u0]
    for i in range(m):
        for j in range(m):
            for si, sj in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
                points.append(u0 + si * h[i] * np.eye(m)[i] + sj * h[j] * np.eye(m)[j])
    values = full(np.array(points))
    corners = values[1:].reshape(m, m, 4)
    hessian = (corners[..., 0] - corners[..., 1] - corners[..., 2] + corners[..., 3]) / (
        4.0 * h[:, None] * h[None, :])
    assert_allclose(-hessian * scale[:, None] * scale[None, :],
                    information * scale[:, None] * scale[None, :], rtol=0, atol=0.05)


def test_a_record_without_the_check_reads():
    assert Identifiability.from_json(None) is None


def test_a_fit_already_failed_stays_failed(isolated):
    likelihood, u, outlier = _case(isolated, "vertical")
    check = identifiability(likelihood, u, outlier, _stated(likelihood.problem, u))
    failed = Verdict.judge(34, 0, [], ["work_of_adhesion_J_m2"])
    assert with_identifiability(failed, check).status == "failed"
    assert replace(check, warning=None).warning is None
