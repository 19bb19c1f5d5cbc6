"""The whole-chain calibration: the prior it draws from (spread and nuisance parameters
included), the truth scene the traces are made of (against the scene loader's own springs),
each fit's own noise stream, failures as rows, the CLI option and the page; one real chain
fit in the slow run."""
import csv
import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

import monofit.studies.chain_calibration as chain
from helpers.pages import check_page
from helpers.paths import ROOT
from monofit import load_scene
from monofit.cli import main
from monofit.errors import FitError, InputError
from monofit.reporting.calibration_page import write_calibration_report
from monofit.studies.calibration import (
    CalibrationSettings,
    fit_seed,
    prepare_scene,
    study_columns,
    study_description,
    summarise,
)

SCENE_FILE = ROOT / "data_synthetic" / "calibration" / "silica-spread-five-periods.toml"
INTERACTING_FILE = ROOT / "data_synthetic" / "calibration" / "silica-interacting-five-periods.toml"
TEXT = SCENE_FILE.read_text(encoding="utf-8")
SETTINGS = CalibrationSettings()


def _scene(tmp_path, old=None, new=None, name="chain.toml"):
    text = TEXT
    if old is not None:
        assert old in text, old
        text = text.replace(old, new, 1)
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_the_prior_holds_the_spread_and_freed_nuisance_parameters(tmp_path):
    problem = chain.chain_problem(prepare_scene(load_scene(SCENE_FILE)))
    assert problem.names == ("work_of_adhesion_J_m2", "stiffness_spread")
    assert problem.parameterisation == "adhesion"
    bounds = {p.name: (p.prior.ppf(0.0), p.prior.ppf(1.0)) for p in problem.free}
    assert_allclose(bounds["work_of_adhesion_J_m2"], (0.03, 0.13), rtol=1e-12)
    assert_allclose(bounds["stiffness_spread"], (0.03, 0.15), rtol=1e-12)
    # the simulated peaks' nuisance terms are held (nothing in the simulation draws them)
    assert dict(problem.fixed) == {"outlier_fraction": 0.01, "bulk_line_fraction": 0.1}
    freed = _scene(tmp_path, "[fit.stiffness_spread]",
                   "[fit.substrate_c_T_m_per_s]\nvalue = 3765.67\n"
                   "prior = {distribution = \"normal\", mean = 3765.67, sd = 11.30}\n\n"
                   "[fit.stiffness_spread]")
    problem = chain.chain_problem(prepare_scene(load_scene(freed)))
    assert "substrate_c_T_m_per_s" in problem.names and "stiffness_spread" in problem.names


def test_a_free_jitter_or_outlier_fraction_is_refused(tmp_path):
    jitter = _scene(tmp_path, 'parameterisation = "adhesion"',
                    'parameterisation = "adhesion"\njitter = true')
    with pytest.raises(InputError, match="jitter_Hz is free"):
        chain.chain_problem(prepare_scene(load_scene(jitter)))
    outliers = _scene(tmp_path, "[fit.stiffness_spread]",
                      "[fit.outlier_fraction]\nfixed = false\nvalue = 0.05\nmin = 0.0\n"
                      "max = 0.5\n\n"
                      "[fit.stiffness_spread]", name="outliers.toml")
    with pytest.raises(InputError, match="outlier_fraction is free"):
        chain.chain_problem(prepare_scene(load_scene(outliers)))


def test_the_truth_scene_has_the_drawn_springs_spread_and_substrate(tmp_path):
    """The springs of a drawn work of adhesion against the scene loader's DMT springs of a
    scene written with that work (an independent route), the spread and the drawn speed."""
    w, spread = 0.0417, 0.113
    scene = prepare_scene(load_scene(SCENE_FILE))
    problem = chain.chain_problem(scene)
    truth = chain.chain_truth_scene(scene, problem,
                                    {"work_of_adhesion_J_m2": w, "stiffness_spread": spread})
    written = load_scene(_scene(tmp_path, "work_of_adhesion_J_m2 = 0.063 ",
                                f"work_of_adhesion_J_m2 = {w!r} "))
    assert_allclose([truth.monolayer.K_N, truth.monolayer.K_S],
                    [written.monolayer.K_N, written.monolayer.K_S], rtol=1e-12)
    # DMT: K ~ a ~ w^(1/3)
    assert_allclose(truth.monolayer.K_N / scene.monolayer.K_N, (w / 0.063) ** (1 / 3),
                    rtol=1e-12)
    assert truth.monolayer.stiffness_spread == spread
    assert truth.monolayer.loss_factor == scene.monolayer.loss_factor == 0.03
    assert truth.contact["work_of_adhesion_J_m2"] == w
    freed = _scene(tmp_path, "[fit.stiffness_spread]",
                   "[fit.substrate_c_T_m_per_s]\nvalue = 3765.67\n\n[fit.stiffness_spread]",
                   name="freed.toml")
    scene = prepare_scene(load_scene(freed))
    problem = chain.chain_problem(scene)
    truth = chain.chain_truth_scene(scene, problem, {
        "work_of_adhesion_J_m2": w, "stiffness_spread": spread,
        "substrate_c_T_m_per_s": 3790.0})
    assert_allclose(truth.monolayer.substrate.c_T, 3790.0, rtol=1e-12)
    assert_allclose(truth.monolayer.substrate.c_L, scene.monolayer.substrate.c_L, rtol=1e-12)



def test_the_interacting_truth_scene_has_both_contacts_drawn(tmp_path):
    """Touching spheres: the sphere-substrate springs of the drawn w and the sphere-sphere
    springs of the drawn w_ss, against the scene loader's DMT springs of the scene written
    with both works (an independent route); the loss factor stays the scene's."""
    w, w_ss = 0.0412, 0.1187
    scene = prepare_scene(load_scene(INTERACTING_FILE))
    problem = chain.chain_problem(scene)
    truth = chain.chain_truth_scene(scene, problem, {"work_of_adhesion_J_m2": w,
                                                     "sphere_work_of_adhesion_J_m2": w_ss})
    text = INTERACTING_FILE.read_text(encoding="utf-8")
    old = "work_of_adhesion_J_m2 = 0.063          # the start"
    assert old in text
    path = tmp_path / "interacting.toml"
    path.write_text(text.replace(old, f"work_of_adhesion_J_m2 = {w!r}\n"
                                      f"sphere_work_of_adhesion_J_m2 = {w_ss!r} # the start", 1),
                    encoding="utf-8")
    written = load_scene(path).monolayer
    springs = ("K_N", "K_S", "G_N", "G_S")
    assert_allclose([getattr(truth.monolayer, key) for key in springs],
                    [getattr(written, key) for key in springs], rtol=1e-12)
    # DMT: each contact's springs scale as its radius, w^(1/3), independently of the other's
    base = scene.monolayer
    assert_allclose(truth.monolayer.K_N / base.K_N, (w / 0.063) ** (1 / 3), rtol=1e-12)
    assert_allclose(truth.monolayer.G_N / base.G_N, (w_ss / 0.063) ** (1 / 3), rtol=1e-12)
    assert truth.monolayer.loss_factor == base.loss_factor == 0.03
    assert truth.monolayer.stiffness_spread == base.stiffness_spread
    assert (truth.contact["work_of_adhesion_J_m2"],
            truth.contact["sphere_work_of_adhesion_J_m2"]) == (w, w_ss)

class _Stop(Exception):
    pass


def test_each_fit_makes_traces_of_its_own_truth_with_its_own_noise(monkeypatch):
    """The task hands the chain the truth scene and the fit's noise seed (spawned from
    SeedSequence(seed), whatever the index); a failure there is a failed row."""
    seen = []

    def captured(scene, settings=None, seed=None):
        seen.append((scene, seed))
        raise FitError("no line in trace 3")

    monkeypatch.setattr(chain, "peaks_through_traces", captured)
    rows = [chain.chain_fit(TEXT, SCENE_FILE.name, i, fit_seed(1, i), SETTINGS)
            for i in (0, 1)]
    for i, row in enumerate(rows):
        seed = fit_seed(1, i)
        draw, noise, _ = np.random.SeedSequence(seed).spawn(3)
        rng = np.random.default_rng(draw)
        problem = chain.chain_problem(prepare_scene(load_scene(SCENE_FILE)))
        expected = {p.name: float(p.prior.ppf(rng.uniform())) for p in problem.free}
        assert row["status"] == "failed" and "no line in trace 3" in row["message"]
        assert {name: row[f"{name}.truth"] for name in expected} == expected
        scene, noise_seed = seen[i]
        assert noise_seed == int(noise.generate_state(1)[0])
        assert scene.monolayer.stiffness_spread == expected["stiffness_spread"]
        assert_allclose(scene.monolayer.K_N / load_scene(SCENE_FILE).monolayer.K_N,
                        (expected["work_of_adhesion_J_m2"] / 0.063) ** (1 / 3), rtol=1e-12)
    assert seen[0][1] != seen[1][1]
    assert set(rows[0]) <= set(chain.chain_columns(problem.names))


def test_the_table_holds_the_chain_columns_once():
    names = ("work_of_adhesion_J_m2", "stiffness_spread")
    columns = chain.chain_columns(names)
    assert len(set(columns)) == len(columns)
    assert set(columns) - set(study_columns(names)) == set(chain.CHAIN_COLUMNS)


def test_a_chain_study_refuses_the_folder_of_a_peaks_study(tmp_path):
    from monofit.formats.files import write_json

    scene = prepare_scene(load_scene(SCENE_FILE))
    problem = chain.chain_problem(scene)
    out = tmp_path / "study"
    out.mkdir()
    write_json(out / "study.json",
               study_description(SCENE_FILE, TEXT, scene, problem, 1, SETTINGS))
    with pytest.raises(InputError, match="holds a study with other kind"):
        chain.run_chain_calibration(SCENE_FILE, 2, out)


def test_the_interacting_chain_scene_draws_both_works_of_adhesion():
    problem = chain.chain_problem(prepare_scene(load_scene(INTERACTING_FILE)))
    assert problem.names == ("work_of_adhesion_J_m2", "sphere_work_of_adhesion_J_m2")
    assert problem.interacting


def test_cli_chain_default_folder_and_bad_scene(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    seen = {}

    def interrupted_study(scene, n, out_dir, *, progress, **options):
        seen["out"] = Path(out_dir)
        raise KeyboardInterrupt

    monkeypatch.setattr(chain, "run_chain_calibration", interrupted_study)
    assert main(["calibrate", str(SCENE_FILE), "--chain", "--n", "3"]) == 130
    assert seen["out"] == Path("reports") / "calibration" / "silica-spread-five-periods-chain"
    capsys.readouterr()
    monkeypatch.undo()
    monkeypatch.chdir(tmp_path)
    jitter = _scene(tmp_path, 'parameterisation = "adhesion"',
                    'parameterisation = "adhesion"\njitter = true')
    assert main(["calibrate", str(jitter), "--chain", "--n", "3", "--out",
                 str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    last = err.splitlines()[-1]
    assert "chain.toml" in last and "jitter_Hz is free" in last


@pytest.mark.long
def test_the_page_says_the_data_went_through_traces_and_extraction(tmp_path):
    """(Long: the four figures of the page, each as PNG and SVG.)"""
    scene = prepare_scene(load_scene(SCENE_FILE))
    problem = chain.chain_problem(scene)
    study = study_description(SCENE_FILE, TEXT, scene, problem, 1, SETTINGS)
    study.update(kind="chain", **chain.CHAIN_STUDY.describe(scene))
    rng = np.random.default_rng(5)
    rows = []
    for i in range(40):
        row = {"index": str(i), "seed": str(i), "status": "ok", "message": "",
               "converged": "true", "wall_s": "1.0"}
        for name in problem.names:
            q = rng.uniform()
            row.update({f"{name}.truth": "0.05", f"{name}.median": "0.05",
                        f"{name}.q16": "0.04", f"{name}.q84": "0.06",
                        f"{name}.in68": "true" if 0.16 <= q <= 0.84 else "false",
                        f"{name}.in95": "true" if 0.025 <= q <= 0.975 else "false",
                        f"{name}.rank": str(int(q * 100)), f"{name}.cdf": repr(q)})
        rows.append(row)
    summary = summarise(rows, problem.names, scene.name, 40, SETTINGS.n_draws)
    write_calibration_report(summary, study, tmp_path)
    assert check_page(tmp_path / "index.html", "summary.json") > 20
    page = (tmp_path / "README.md").read_text(encoding="utf-8")
    assert "lab traces" in page and "went through the extraction" in page
    assert "as `monofit synth` does" not in page
    # (a page outside the study's default folder names the folder it resumes from)
    assert ("`monofit calibrate " + str(SCENE_FILE) + " --chain --n 40 --seed 1 --walkers 16 "
            f"--max-steps 4000 --out {tmp_path}`") in page
    periods = study["grating_periods_m"]
    assert_allclose(periods, [2e-6, 4e-6, 8e-6, 14e-6, 20e-6], rtol=1e-12)


@pytest.mark.slow
def test_one_chain_fit_end_to_end():
    """One real realisation: lab traces of the drawn truth, the extraction, the fit (about
    20 s of CPU); the row's intervals are consistent with its truth."""
    row = chain.chain_fit(TEXT, SCENE_FILE.name, 0, fit_seed(1, 0), SETTINGS)
    assert row["status"] == "ok", row["message"]
    assert row["n_peaks"] >= 4  # the sphere line at (nearly) every period
    assert 0.03 < row["median_fwhm_over_f"] < 0.3
    for name in ("work_of_adhesion_J_m2", "stiffness_spread"):
        truth, low, high = (row[f"{name}.{s}"] for s in ("truth", "q16", "q84"))
        assert all(math.isfinite(v) for v in (truth, low, high)) and low < high
        assert row[f"{name}.in68"] == (low <= truth <= high)
        assert 0 <= row[f"{name}.rank"] <= SETTINGS.n_draws
    json.dumps(row)


#: The committed whole-chain studies (reports/calibration/*-chain, *-chain-corrected).
_COMMITTED = sorted((ROOT / "reports" / "calibration").glob("*-chain*/study.json"))


@pytest.mark.skipif(not _COMMITTED, reason="no committed whole-chain study")
@pytest.mark.parametrize("study_file", _COMMITTED, ids=lambda p: p.parent.name)
def test_committed_chain_study_is_its_table_and_its_scene(study_file):
    """A committed study is the summary of its own table (coverage counts, failures, rank
    and P-P p-values recomputed from results.csv) and of the scene file shipped today (the
    same text, the same prior): a scene edited without its study rerun fails here."""
    folder = study_file.parent
    study = json.loads(study_file.read_text(encoding="utf-8"))
    stored = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    scene_path = ROOT / study["scene_file"]
    assert study["kind"] == "chain"
    assert hashlib.sha256(scene_path.read_text(encoding="utf-8").encode("utf-8")
                          ).hexdigest() == study["scene_sha256"]
    problem = chain.chain_problem(prepare_scene(load_scene(scene_path)))
    assert {p.name: p.prior.describe() for p in problem.free} == study["parameters"]
    with (folder / "results.csv").open(encoding="utf-8", newline="") as handle:
        rows = list(csv.DictReader(handle))
    n = stored["n_fits"] + stored["n_failed"]
    assert sorted(int(row["index"]) for row in rows)[:n] == list(range(n))
    summary = summarise(rows, problem.names, study["scene"], n, study["settings"]["n_draws"])
    assert (summary.n_fits, summary.n_failed) == (stored["n_fits"], stored["n_failed"])
    for c in summary.coverage:
        cell = stored["coverage"][c.name][f"{c.level:.2f}"]
        assert (c.n, c.k) == (cell["n"], cell["k"]), (c.name, c.level)
    for name in problem.names:
        assert_allclose(summary.rank_p_value[name], stored["rank_chi2_p_value"][name],
                        rtol=1e-9)
        assert_allclose(summary.ks_p_value[name], stored["pp_ks_p_value"][name], rtol=1e-9)
    assert summary.verdict() == stored["verdict"]
