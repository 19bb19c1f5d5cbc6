"""`monofit fit`: result.json in the contract's layout, reproducibility, resumption, the
adhesion parameterisation, exit statuses; the grid posterior (two free parameters, the
default) and emcee (forced)."""
import json
import math

import numpy as np
import pytest
from scipy import stats

from helpers.fitcases import vertical_case
from monofit.cli import main
from monofit.formats.peaks import write_peaks
from monofit.formats.result import (
    CONTRACT_KEYS,
    DIAGNOSTICS_KEYS,
    EXTRA_KEYS,
    PARAMETER_KEYS,
    TIMING_KEYS,
    VERSION_KEYS,
)
from monofit.inference import workflow
from monofit.inference.workflow import run_fit

FAST = '[fit]\nn_walkers = 8\nn_starts = 2\nseed = 11\nparameterisation = "stiffness"\n'
PARAMETER_EXTRAS = {"unit", "prior", "prior_width_ratio", "constrained"}


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    """One CLI fit of the vertical case with an outlier, shared by the tests below."""
    tmp_path = tmp_path_factory.mktemp("fit")
    rng = np.random.default_rng(2)
    scene, peaks = vertical_case(tmp_path, rng, fit=FAST, outliers=[(5, 3.0e8)])
    peaks_path = tmp_path / "peaks.csv"
    write_peaks(peaks_path, peaks)
    out = tmp_path / "out"
    status = main(["fit", str(peaks_path), "--scene", str(scene.path), "--out", str(out)])
    result = json.loads((out / "result.json").read_text(encoding="utf-8"))
    return status, result, out, scene, peaks_path


@pytest.fixture(scope="module")
def fitted_emcee(tmp_path_factory):
    """The same CLI fit with the posterior forced to emcee (``fit(posterior="emcee")``)."""
    tmp_path = tmp_path_factory.mktemp("fit-emcee")
    rng = np.random.default_rng(2)
    scene, peaks = vertical_case(tmp_path, rng, fit=FAST, outliers=[(5, 3.0e8)])
    peaks_path = tmp_path / "peaks.csv"
    write_peaks(peaks_path, peaks)
    out = tmp_path / "out"
    with pytest.MonkeyPatch.context() as patch:
        _force_emcee(patch)
        status = main(["fit", str(peaks_path), "--scene", str(scene.path), "--out", str(out)])
    result = json.loads((out / "result.json").read_text(encoding="utf-8"))
    return status, result, out, scene, peaks_path


def _force_emcee(patch):
    """Every fit with posterior = "emcee", whatever its caller asks (the CLI passes its
    --posterior option, default auto)."""
    fit = workflow.fit
    patch.setattr(workflow, "fit", lambda *args, **options: fit(
        *args, **{**options, "posterior": "emcee"}))


def test_fit_exits_0_and_writes_the_files(fitted):
    status, result, out, _, _ = fitted
    assert status == 0
    assert sorted(p.name for p in out.iterdir()) == ["chain.h5", "corner.png", "corner.svg",
                                                     "result.json"]
    assert (out / "corner.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "corner.svg").read_text(encoding="utf-8").lstrip().startswith("<?xml")


def test_result_layout_is_the_contract(fitted):
    _, result, _, scene, _ = fitted
    assert set(result) == set(CONTRACT_KEYS) | set(EXTRA_KEYS)
    assert result["scene"] == scene.name
    assert result["model"] == "vertical"
    assert isinstance(result["model_choice"], str) and result["model_choice"]
    assert set(result["parameters"]) == {"K_N_N_per_m", "K_S_N_per_m"}
    for entry in result["parameters"].values():
        assert set(entry) == set(PARAMETER_KEYS) | {"truth"} | PARAMETER_EXTRAS
        for key in ("lsq", "median", "q02.5", "q16", "q84", "q97.5", "truth"):
            assert isinstance(entry[key], float)
        assert entry["q02.5"] < entry["q16"] < entry["median"] < entry["q84"] < entry["q97.5"]
    diagnostics = result["diagnostics"]
    assert set(DIAGNOSTICS_KEYS) <= set(diagnostics)
    assert set(diagnostics["autocorr_time"]) == set(result["parameters"])
    # two free parameters: the grid; its draws stored as one walker's steps
    assert diagnostics["method"] == "grid" and diagnostics["emcee_settings"] is None
    assert diagnostics["n_walkers"] == 1 and diagnostics["acceptance_fraction"] is None
    assert isinstance(diagnostics["n_steps"], int)
    assert diagnostics["n_steps"] == diagnostics["n_samples"] == 4096
    assert isinstance(diagnostics["converged"], bool) and diagnostics["converged"]
    grid = diagnostics["grid"]
    assert grid["converged"] and grid["quadrature_error"]["log_evidence"] < 1e-3
    assert grid["quadrature_error"]["quantiles_sd"] < 0.03
    assert diagnostics["autocorr_time"] == {name: 1.0 for name in result["parameters"]}
    assert set(TIMING_KEYS) <= set(result["timing_s"])
    assert all(result["timing_s"][key] > 0 for key in TIMING_KEYS)
    assert set(VERSION_KEYS) <= set(result["versions"])
    assert result["seed"] == 11
    assert "[[Variables]]" in result["least_squares"]["fit_report"]
    # the search found the mode: its optimum is the fit's, not one from the posterior median
    assert result["least_squares"]["refined_from"] is None


def test_emcee_result_layout(fitted_emcee):
    status, result, out, _, _ = fitted_emcee
    assert status == 0
    diagnostics = result["diagnostics"]
    assert set(DIAGNOSTICS_KEYS) <= set(diagnostics)
    assert diagnostics["method"] == "emcee" and diagnostics["grid"] is None
    assert diagnostics["method_reason"] == "forced: posterior = 'emcee'"
    # the scene sets n_walkers = 8: kept (not the dimension's rule)
    assert isinstance(diagnostics["n_walkers"], int) and diagnostics["n_walkers"] == 8
    assert diagnostics["emcee_settings"]["n_walkers"] == 8
    assert "fit.n_walkers = 8" in diagnostics["emcee_settings"]["rule"]
    assert isinstance(diagnostics["converged"], bool) and diagnostics["converged"]
    assert 0 < diagnostics["acceptance_fraction"] < 1


def test_grid_and_emcee_agree(fitted, fitted_emcee):
    """Same problem, two methods: every quantile of K_N agrees within 3 Monte Carlo
    standard errors of the chain's, sqrt(p (1 - p) / ESS) / phi(z_p) sd for the p-quantile
    of a near-Gaussian posterior (K_S is its flat prior under the vertical model)."""
    grid, chain = (f[1]["parameters"]["K_N_N_per_m"] for f in (fitted, fitted_emcee))
    ess = fitted_emcee[1]["diagnostics"]["ess"]["K_N_N_per_m"]
    sd = 0.5 * (grid["q84"] - grid["q16"])
    for key, p in (("q02.5", 0.025), ("q16", 0.16), ("median", 0.5), ("q84", 0.84),
                   ("q97.5", 0.975)):
        mc = math.sqrt(p * (1 - p) / ess) / stats.norm.pdf(stats.norm.ppf(p))
        assert abs(grid[key] - chain[key]) < 3 * mc * sd, key


def test_truth_and_constraint_reported(fitted):
    _, result, _, _, _ = fitted
    k_n, k_s = result["parameters"]["K_N_N_per_m"], result["parameters"]["K_S_N_per_m"]
    assert k_n["constrained"] and k_n["q02.5"] < k_n["truth"] < k_n["q97.5"]
    assert abs(k_n["lsq"] - k_n["truth"]) < 3 * k_n["lsq_stderr"]
    assert not k_s["constrained"] and k_s["prior_width_ratio"] > 0.8
    assert k_s["lsq_stderr"] is None


def test_outlier_flagged(fitted):
    _, result, _, _, _ = fitted
    flagged = result["peaks"]["flagged"]
    assert [peak["row"] for peak in flagged] == [6]
    assert flagged[0]["f_Hz"] == 3.0e8 and flagged[0]["outlier_probability"] > 0.99
    assert len(result["peaks"]["outlier_probability"]) == result["peaks"]["n_peaks"]


def test_grid_rerun_reproduces(fitted, tmp_path):
    _, result, _, scene, peaks_path = fitted
    fresh = tmp_path / "fresh"
    assert main(["fit", str(peaks_path), "--scene", str(scene.path), "--out", str(fresh)]) == 0
    again = json.loads((fresh / "result.json").read_text(encoding="utf-8"))
    assert again["parameters"] == result["parameters"]
    assert again["diagnostics"]["grid"] == result["diagnostics"]["grid"]


@pytest.mark.slow
def test_rerun_resumes_and_reproduces(fitted_emcee, tmp_path, monkeypatch):
    """A rerun of a finished emcee fit resumes its chain at its last step, and a fresh fit
    reproduces it. Run on demand (a resume and a whole second emcee fit): the same paths
    run by default in test_cli_hardening.py::test_ctrl_c_in_a_fit_is_one_line_and_the_chain_resumes
    (a CLI rerun resumes the chain, resumed_from_step), test_api.py::
    test_fit_with_a_chain_file_resumes_it (the resumed chain keeps the stored steps) and
    tests/inference/test_posterior.py::test_resume_continues_exactly (a resumed chain is the
    uninterrupted one, step for step), and for a fresh fit's reproduction
    test_grid_rerun_reproduces above."""
    _force_emcee(monkeypatch)
    _, result, out, scene, peaks_path = fitted_emcee
    again = main(["fit", str(peaks_path), "--scene", str(scene.path), "--out", str(out)])
    second = json.loads((out / "result.json").read_text(encoding="utf-8"))
    assert again == 0
    assert second["diagnostics"]["resumed_from_step"] == result["diagnostics"]["n_steps"]
    fresh = tmp_path / "fresh"
    assert main(["fit", str(peaks_path), "--scene", str(scene.path), "--out", str(fresh)]) == 0
    third = json.loads((fresh / "result.json").read_text(encoding="utf-8"))
    for other in (second, third):
        assert other["parameters"] == result["parameters"]
        assert other["diagnostics"]["autocorr_time"] == result["diagnostics"]["autocorr_time"]


def test_seed_option_changes_the_chain(fitted, tmp_path):
    _, result, _, scene, peaks_path = fitted
    out = tmp_path / "seeded"
    assert main(["fit", str(peaks_path), "--scene", str(scene.path), "--out", str(out),
                 "--seed", "12"]) == 0
    other = json.loads((out / "result.json").read_text(encoding="utf-8"))
    assert other["seed"] == 12
    # the grid's draws follow the seed; its quantiles are quadrature, not sampling: the
    # same within the quadrature's error estimate (the lattice sits on the prior bounds,
    # so least-squares optima that differ in the last digits give the same grid)
    import h5py

    with h5py.File(out / "chain.h5", "r") as new, \
            h5py.File(fitted[2] / "chain.h5", "r") as old:
        assert not np.array_equal(new["mcmc/chain"][()], old["mcmc/chain"][()])
    tolerance = 0.03 * 0.5 * (result["parameters"]["K_N_N_per_m"]["q84"]
                              - result["parameters"]["K_N_N_per_m"]["q16"])
    assert other["parameters"]["K_N_N_per_m"]["median"] == pytest.approx(
        result["parameters"]["K_N_N_per_m"]["median"], abs=tolerance)


def test_unconverged_posterior_exits_1_and_still_writes(fitted_emcee, tmp_path, capsys,
                                                       monkeypatch):
    _force_emcee(monkeypatch)
    _, _, _, scene, peaks_path = fitted_emcee
    out = tmp_path / "short"
    status = main(["fit", str(peaks_path), "--scene", str(scene.path), "--out", str(out),
                   "--max-steps", "60"])
    assert status == 1
    err = capsys.readouterr().err
    assert "did not converge" in err and "Traceback" not in err
    result = json.loads((out / "result.json").read_text(encoding="utf-8"))
    assert result["diagnostics"]["converged"] is False
    assert result["diagnostics"]["n_steps"] == 60


def test_bad_inputs_exit_2(fitted, tmp_path, capsys):
    _, _, _, scene, peaks_path = fitted
    bad_scene = tmp_path / "bad.toml"
    bad_scene.write_text(scene.path.read_text().replace("n_walkers = 8", "n_walkers = 3"))
    assert main(["fit", str(peaks_path), "--scene", str(bad_scene), "--out",
                 str(tmp_path / "a")]) == 2
    assert "fit.n_walkers = 3" in capsys.readouterr().err
    assert main(["fit", str(tmp_path / "absent.csv"), "--scene", str(scene.path), "--out",
                 str(tmp_path / "b")]) == 2
    assert "absent.csv" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        main(["fit", str(peaks_path), "--scene", str(scene.path), "--out", str(tmp_path),
              "--max-steps", "0"])
    assert info.value.code == 2


def test_adhesion_parameterisation_reports_derived_stiffnesses(tmp_path):
    rng = np.random.default_rng(4)
    scene, peaks = vertical_case(
        tmp_path, rng, fit=FAST.replace('"stiffness"', '"adhesion"'),
        truth={"work_of_adhesion_J_m2": 0.063, "K_N_N_per_m": 992.7479589312313})
    outcome = run_fit(peaks, scene, tmp_path / "out", progress=False)
    parameters = outcome.result["parameters"]
    assert set(parameters) == {"work_of_adhesion_J_m2", "K_N_N_per_m", "K_S_N_per_m"}
    work = parameters["work_of_adhesion_J_m2"]
    assert work["q02.5"] < 0.063 < work["q97.5"] and work["truth"] == 0.063
    k_n = parameters["K_N_N_per_m"]
    assert k_n["derived"] is True and set(PARAMETER_KEYS) <= set(k_n)
    assert k_n["q02.5"] < k_n["truth"] < k_n["q97.5"]
    # K ~ w^(1/3): the derived quantiles are the work's, mapped
    scale = k_n["median"] / work["median"] ** (1 / 3)
    assert np.isclose(k_n["q16"], scale * work["q16"] ** (1 / 3), rtol=1e-9)
    assert np.isclose(k_n["lsq_stderr"], k_n["lsq"] * work["lsq_stderr"] / work["lsq"] / 3,
                      rtol=1e-9)


@pytest.mark.parametrize("walkers_line, walkers, rule", [
    # the key given, even at emcee's default 32: kept
    ("n_walkers = 32\n", 32, "the scene's fit.n_walkers = 32"),
    # the key left out: chosen from the dimension, max(8, 4 ndim) = 8 for two free
    ("", 8, "chosen from the dimension (2 free)"),
])
def test_scene_walkers_kept_when_given(tmp_path, walkers_line, walkers, rule):
    rng = np.random.default_rng(2)
    fit = FAST.replace("n_walkers = 8\n", walkers_line)
    scene, peaks = vertical_case(tmp_path, rng, fit=fit)
    assert scene.fit.n_walkers == (walkers if walkers_line else None)
    outcome = workflow.fit(peaks, scene, posterior="emcee", max_steps=20, progress=False)
    diagnostics = outcome.result["diagnostics"]
    assert diagnostics["n_walkers"] == walkers
    assert diagnostics["emcee_settings"]["n_walkers"] == walkers
    assert diagnostics["emcee_settings"]["rule"].startswith(rule)


def test_grid_falls_back_to_emcee_when_not_converged(tmp_path, monkeypatch):
    """A cap of 9 evaluations (the first grid cannot be refined within it): the grid cannot
    converge, ``auto`` runs emcee instead and says why; the failed grid is kept in
    ``diagnostics.grid``. ``posterior = "grid"`` keeps the unconverged grid instead."""
    from monofit.inference import grid as grid_module

    monkeypatch.setattr(grid_module, "MAX_POINTS", {1: 9, 2: 9})
    rng = np.random.default_rng(2)
    scene, peaks = vertical_case(tmp_path, rng, fit=FAST)
    outcome = workflow.fit(peaks, scene, max_steps=20, progress=False)
    diagnostics = outcome.result["diagnostics"]
    assert diagnostics["method"] == "emcee"
    assert "grid not converged" in diagnostics["method_reason"]
    assert "exceeds the cap of 9" in diagnostics["method_reason"]
    assert "emcee instead" in diagnostics["method_reason"]
    assert diagnostics["grid"]["converged"] is False
    assert diagnostics["grid"]["n_halvings"] == 0
    assert diagnostics["emcee_settings"]["n_walkers"] == 8
    assert outcome.posterior.method == "emcee"
    forced = workflow.fit(peaks, scene, posterior="grid", progress=False)
    assert forced.result["diagnostics"]["method"] == "grid"
    assert forced.result["diagnostics"]["grid"]["converged"] is False
