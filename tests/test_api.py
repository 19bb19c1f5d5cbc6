"""The Python face: `monofit.fit` in memory, the result object, the exported names."""
from __future__ import annotations

import json
import logging
import re
import subprocess
import sys

import emcee
import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure
from numpy.testing import assert_allclose, assert_array_equal

import monofit
from helpers.fitcases import vertical_case
from monofit.formats.result import CONTRACT_KEYS
from monofit.reporting.answer import decimals_for

FAST = '[fit]\nn_walkers = 8\nn_starts = 2\nseed = 3\nparameterisation = "stiffness"\n'


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    tmp_path = tmp_path_factory.mktemp("api")
    scene, peaks = vertical_case(tmp_path, np.random.default_rng(4), fit=FAST)
    before = sorted(tmp_path.rglob("*"))
    result = monofit.fit(peaks, scene, progress=False)
    return result, tmp_path, before


def test_fit_writes_nothing(fitted):
    _, tmp_path, before = fitted
    assert sorted(tmp_path.rglob("*")) == before


def test_to_dict_has_the_result_json_layout(fitted):
    result, _, _ = fitted
    document = result.to_dict()
    assert set(CONTRACT_KEYS) <= set(document)
    assert set(document["parameters"]) == {"K_N_N_per_m", "K_S_N_per_m"}
    document["parameters"].clear()  # a copy: the result is unchanged
    assert result.to_dict()["parameters"]


def test_summary_is_the_parameter_table(fitted):
    result, _, _ = fitted
    table = result.summary()
    assert isinstance(table, pd.DataFrame)
    parameters = result.to_dict()["parameters"]
    assert list(table.index) == list(parameters)
    for name, entry in parameters.items():
        sd = 0.5 * (entry["q84"] - entry["q16"])
        assert table.loc[name, "sd"] == pytest.approx(sd, rel=0.05)
        for column in ("median", "q02.5", "q97.5", "truth"):
            if entry["constrained"]:   # rounded to two significant digits of the sd
                assert table.loc[name, column] == round(entry[column], decimals_for(sd))
            else:                      # to two significant digits of its own
                assert table.loc[name, column] == pytest.approx(entry[column], rel=0.05)
        assert table.loc[name, "unit"] == "N/m"
    assert "..." not in repr(table)


def test_plot_corner_returns_a_figure(fitted):
    result, _, _ = fitted
    figure = result.plot_corner()
    assert isinstance(figure, Figure)
    assert len(figure.axes) == 4  # two parameters: 2 x 2 panels


def test_save_writes_todays_files_and_the_chain(fitted, tmp_path):
    result, _, _ = fitted
    paths = result.save(tmp_path / "out")
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "chain.h5", "corner.png", "corner.svg", "result.json"]
    saved = json.loads(paths["result.json"].read_text(encoding="utf-8"))
    assert saved["parameters"]["K_N_N_per_m"]["median"] == pytest.approx(
        result.to_dict()["parameters"]["K_N_N_per_m"]["median"], rel=1e-15)
    backend = emcee.backends.HDFBackend(str(paths["chain.h5"]), name="mcmc", read_only=True)
    posterior = result.outcome.posterior
    assert_array_equal(backend.get_chain(), posterior.chain_u)
    assert_array_equal(backend.get_log_prob(), posterior.log_prob)
    assert backend.iteration == posterior.n_steps


@pytest.mark.long
def test_fit_with_a_chain_file_resumes_it(tmp_path):
    scene, peaks = vertical_case(tmp_path, np.random.default_rng(4), fit=FAST)
    first = monofit.fit(peaks, scene, chain_file=tmp_path / "chain.h5", max_steps=50,
                        progress=False, posterior="emcee")
    again = monofit.fit(peaks, scene, chain_file=tmp_path / "chain.h5", max_steps=100,
                        progress=False, posterior="emcee")
    assert again.outcome.posterior.resumed_from == 50
    assert again.outcome.posterior.n_steps == 100
    assert_allclose(again.outcome.posterior.chain_u[:50], first.outcome.posterior.chain_u,
                    rtol=0, atol=0)


def test_exported_names():
    for name in monofit.__all__:
        assert getattr(monofit, name) is not None
    for name in ("load_scene", "read_peaks", "synthesize", "branches", "resonances", "fit",
                 "report"):
        assert name in monofit.__all__
    assert monofit.branches is monofit.models.branches


def test_import_monofit_is_light():
    """`import monofit` loads none of the numerical stack (the command line's --help is
    fast)."""
    code = ("import sys, monofit; heavy = [m for m in ('numpy', 'numba', 'scipy', 'emcee', "
            "'matplotlib') if m in sys.modules]; print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == ""


def test_the_version_is_read_in_one_place():
    """``monofit.__version__``, ``monofit --version`` and result.json's ``versions`` agree with
    the installed distribution's metadata."""
    from importlib import metadata

    from monofit.formats.result import versions

    installed = metadata.version("monofit")
    assert monofit.__version__ == installed
    assert versions()["monofit"] == installed
    out = subprocess.run([sys.executable, "-m", "monofit", "--version"], capture_output=True,
                         text=True, check=True).stdout
    assert out.split() == ["monofit", installed]


def test_the_verdict_is_carried_and_its_chi2_is_lmfits(fitted):
    """chi^2 of the explained peaks at the optimum equals lmfit's chi-square of the same
    least squares (an independent sum of the same residuals: no peak is flagged here)."""
    result, _, _ = fitted
    verdict = result.verdict
    document = result.to_dict()
    assert document["verdict"] == verdict.to_json()
    assert verdict.n_flagged == len(document["peaks"]["flagged"]) == 0
    lmfit_chi2 = float(re.search(r"chi-square\s+=\s+([0-9.eE+-]+)",
                                 document["least_squares"]["fit_report"]).group(1))
    goodness = verdict.goodness
    assert goodness.chi2 == pytest.approx(lmfit_chi2, rel=1e-6)
    assert goodness.n_terms == document["peaks"]["n_peaks"]
    assert goodness.dof == goodness.n_terms - 2
    # the vertical model sees K_N only: K_S unconstrained, the fit doubtful but not failed
    assert verdict.constrained == ("K_N_N_per_m",)
    assert verdict.unconstrained == ("K_S_N_per_m",)
    assert verdict.status == "doubtful" and verdict.ok
    assert document["held_fixed"]["sphere"]["diameter_m"] == pytest.approx(1.08e-6)
    assert "K_N_N_per_m" in result.table() and "verdict: doubtful" in result.table()


def test_goodness_of_fit_against_an_independent_sum(fitted):
    """At the truth, chi^2 is sum ((f - f_model) / sigma)^2 with the branches of
    monofit.models.solve: the likelihood's terms against the forward model itself."""
    from monofit.inference.likelihood import PeakLikelihood
    from monofit.inference.verdict import goodness_of_fit

    result, _, _ = fitted
    outcome = result.outcome
    problem, peaks = outcome.problem, outcome.peaks
    truth = dict(peaks.truth)
    u = np.array([p.to_u(truth[p.name]) for p in problem.free])
    likelihood = PeakLikelihood(problem, peaks, visibility=outcome.scene.visibility)
    goodness = goodness_of_fit(likelihood, u, np.zeros(len(peaks)), problem.ndim, False)
    monolayer = outcome.scene.monolayer       # the peaks were made on it (fitcases)
    assert (monolayer.K_N, monolayer.K_S) == (truth["K_N_N_per_m"], truth["K_S_N_per_m"])
    branches = monofit.models.solve(monolayer, peaks.k_rad_per_m, "vertical").f_Hz
    nearest = np.nanmin(np.abs(branches - peaks.f_Hz[:, None]), axis=1)
    expected = float(np.sum((nearest / peaks.sigma_Hz) ** 2))
    assert goodness.chi2 == pytest.approx(expected, rel=1e-8)
    assert goodness.dof == len(peaks) - 2


def test_save_is_a_set_and_never_writes_through_a_link(fitted, tmp_path, monkeypatch):
    from monofit.reporting import fit_result

    result, _, _ = fitted
    out = tmp_path / "out"
    out.mkdir()
    outside = tmp_path / "outside.json"
    outside.write_text("keep me", encoding="utf-8")
    (out / "result.json").symlink_to(outside)
    (out / "chain.h5").write_bytes(b"old chain")

    def failing(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(fit_result, "write_figure", failing)
    with pytest.raises(OSError, match="cannot save the fit there: disk full"):
        result.save(out)
    # nothing replaced: the link and the old chain as they were, no temporary left
    assert (out / "result.json").is_symlink() and (out / "chain.h5").read_bytes() == b"old chain"
    assert sorted(p.name for p in out.iterdir()) == ["chain.h5", "result.json"]
    monkeypatch.undo()
    paths = result.save(out)
    assert outside.read_text(encoding="utf-8") == "keep me"
    assert not paths["result.json"].is_symlink()
    assert json.loads(paths["result.json"].read_text(encoding="utf-8"))["verdict"]
    assert sorted(p.name for p in out.iterdir()) == ["chain.h5", "corner.png", "corner.svg",
                                                     "result.json"]
    loaded = monofit.load_result(out)
    assert loaded.verdict == result.verdict
    assert loaded.record.parameters == result.record.parameters


def test_progress_true_shows_the_monofit_log(capsys):
    from monofit.inference.workflow import _progress_shown

    logger = logging.getLogger("monofit.inference.workflow")
    with _progress_shown(True):
        logger.info("a stage")
    logger.info("not shown")
    assert capsys.readouterr().err == "monofit: a stage\n"
    assert not logging.getLogger("monofit").handlers
