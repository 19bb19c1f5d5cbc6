"""The Python face: `monofit.fit` in memory, the result object, the exported names."""
from __future__ import annotations

import json
import subprocess
import sys

import emcee
import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure
from numpy.testing import assert_allclose, assert_array_equal

import monofit
from fitcases import vertical_case
from monofit.formats.result import CONTRACT_KEYS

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
        for column in ("median", "q02.5", "q97.5", "truth"):
            assert table.loc[name, column] == entry[column]
        assert table.loc[name, "unit"] == "N/m"


def test_plot_corner_returns_a_figure(fitted):
    result, _, _ = fitted
    figure = result.plot_corner()
    assert isinstance(figure, Figure)
    assert len(figure.axes) == 4  # two parameters: 2 x 2 panels


def test_save_writes_todays_files_and_the_chain(fitted, tmp_path):
    result, _, _ = fitted
    paths = result.save(tmp_path / "out")
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "chain.h5", "corner.png", "result.json"]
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
    first = monofit.fit(peaks, scene, chain_file=tmp_path / "chain.h5", max_steps=100,
                        progress=False, posterior="emcee")
    again = monofit.fit(peaks, scene, chain_file=tmp_path / "chain.h5", max_steps=200,
                        progress=False, posterior="emcee")
    assert again.outcome.posterior.resumed_from == 100
    assert_allclose(again.outcome.posterior.chain_u[:100], first.outcome.posterior.chain_u,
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
