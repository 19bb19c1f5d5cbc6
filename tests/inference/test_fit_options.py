"""The fit's options object: checked when made, replaced by keyword, and the same fit whether
the options come as an object or as keyword arguments (``fit(peaks, scene, seed=1)``)."""
import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose

import monofit
from helpers.fitcases import vertical_case
from monofit.errors import InputError
from monofit.inference import workflow
from monofit.inference.workflow import FitOptions, fit_options

FAST = '[fit]\nn_walkers = 8\nn_starts = 2\nseed = 11\nparameterisation = "stiffness"\n'


@pytest.mark.parametrize("field, value, says", [
    ("posterior", "mcmc", "posterior 'mcmc' is not one of auto, grid, importance, emcee"),
    ("comparison", "quick", "comparison 'quick' is not one of fast, full"),
    ("max_steps", 0, "--max-steps must be positive, got 0"),
])
def test_options_are_checked_when_made(field, value, says):
    with pytest.raises(InputError) as error:
        FitOptions(**{field: value})
    assert str(error.value) == says
    with pytest.raises(InputError):   # the keyword path checks the same
        fit_options(**{field: value})


def test_keywords_replace_the_given_options():
    given = FitOptions(seed=1, posterior="emcee", max_steps=50)
    assert fit_options(given) is given
    changed = fit_options(given, seed=2, verify=False)
    assert changed == dataclasses.replace(given, seed=2, verify=False)
    assert (changed.seed, changed.posterior, changed.max_steps, changed.verify) == (
        2, "emcee", 50, False)
    assert given.seed == 1   # frozen: the given object is untouched
    assert fit_options(seed=4) == FitOptions(seed=4)
    assert monofit.FitOptions is FitOptions


def test_unknown_keyword_and_wrong_type_refused():
    with pytest.raises(TypeError, match=r"unexpected keyword argument 'sead' \(the options "
                                        r"are comparison, drop_layers, max_steps,"):
        fit_options(sead=1)
    with pytest.raises(TypeError, match="`options` must be a FitOptions, got dict"):
        fit_options({"seed": 1})
    with pytest.raises(TypeError, match="'sead'"):
        workflow.fit("peaks.csv", "scene.toml", sead=1)   # before any file is read


def test_fit_and_run_fit_hand_the_options_on(tmp_path, monkeypatch):
    """Keywords, an object, or both: the fit's steps receive the one merged object."""
    seen = []
    monkeypatch.setattr(workflow, "_fit", lambda peaks, scene, options, chain_file: seen.append(
        (options, chain_file)))
    workflow.fit("p.csv", "s.toml", seed=3, posterior="emcee")
    workflow.fit("p.csv", "s.toml", FitOptions(seed=3, posterior="emcee"))
    workflow.fit("p.csv", "s.toml", FitOptions(seed=9, posterior="emcee"), seed=3,
                 chain_file="c.h5")
    assert [options for options, _ in seen] == [FitOptions(seed=3, posterior="emcee")] * 3
    assert [chain for _, chain in seen] == [None, None, "c.h5"]
    monkeypatch.setattr(workflow, "write_result", lambda path, result: None)
    monkeypatch.setattr(workflow, "fit", lambda peaks, scene, options, chain_file: seen.append(
        (options, chain_file)) or type("Outcome", (), {"result": {}})())
    workflow.run_fit("p.csv", "s.toml", tmp_path / "out", FitOptions(max_steps=7), seed=1)
    assert seen[-1] == (FitOptions(max_steps=7, seed=1), tmp_path / "out" / "chain.h5")


@pytest.mark.long
def test_object_and_keywords_give_the_same_fit(tmp_path):
    """Bit for bit: the least squares, the grid posterior's draws, every number of the
    parameter table."""
    scene, peaks = vertical_case(tmp_path, np.random.default_rng(2), fit=FAST)
    options = FitOptions(seed=3, progress=False, n_candidates=32, verify=False)
    by_object = workflow.fit(peaks, scene, options)
    by_keyword = workflow.fit(peaks, scene, seed=3, progress=False, n_candidates=32,
                              verify=False)
    assert by_object.posterior.method == by_keyword.posterior.method == "grid"
    assert_allclose(by_object.least_squares.u, by_keyword.least_squares.u, rtol=0, atol=0)
    assert_allclose(by_object.posterior.samples_u, by_keyword.posterior.samples_u,
                    rtol=0, atol=0)
    for a, b in zip(by_object.record.parameters, by_keyword.record.parameters, strict=True):
        assert a == b
    assert by_object.result["seed"] == by_keyword.result["seed"] == 3
