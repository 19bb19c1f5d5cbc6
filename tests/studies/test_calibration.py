"""The calibration study: seeds, prior draws, coverage arithmetic and tests, and a small
study on a real two-worker LocalCluster, interrupted and resumed."""
import csv
import json
import pickle

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers.fitcases import SILICA
from helpers.pages import check_page
from monofit import load_scene
from monofit.errors import InputError
from monofit.reporting.calibration_page import write_calibration_report
from monofit.studies.calibration import (
    CalibrationSettings,
    Coverage,
    draw_truth,
    fit_seed,
    prepare_scene,
    rank_bin_edges,
    rank_bin_probability,
    run_calibration,
    study_columns,
    study_problem,
    summarise,
)

SCENE = """name = "tiny-study"
""" + SILICA + """
[monolayer]
packing = "square"
interacting = false

[contact]
work_of_adhesion_J_m2 = 0.063

[model]
name = "elastic-longwave"

[measurement]
wavelengths_m = [4e-6, 10e-6, 20e-6, 26e-6, 30e-6]
sigma_Hz = 0.5e6
seed = 2

[fit]
n_starts = 1
[fit.K_N_N_per_m]
min = 500.0
max = 2000.0
[fit.K_S_N_per_m]
min = 450.0
max = 1800.0
"""
TINY = CalibrationSettings(n_walkers=8, max_steps=100, n_draws=19, n_candidates=32)


@pytest.fixture
def scene_path(tmp_path):
    path = tmp_path / "tiny-study.toml"
    path.write_text(SCENE, encoding="utf-8")
    return path


def test_fit_seed_depends_on_index_and_study_only():
    seeds = [fit_seed(1, i) for i in range(50)]
    assert len(set(seeds)) == 50
    assert seeds[:10] == [fit_seed(1, i) for i in range(10)]
    assert fit_seed(2, 0) != fit_seed(1, 0)


def test_truth_is_drawn_from_the_fit_prior(scene_path):
    scene = prepare_scene(load_scene(scene_path))
    assert scene.fit.parameterisation == "stiffness"  # auto is pinned
    problem = study_problem(scene)
    rng = np.random.default_rng(7)
    draws = [draw_truth(problem, rng) for _ in range(4000)]
    k_n = np.array([d["K_N_N_per_m"] for d in draws])
    assert k_n.min() >= 500.0 and k_n.max() <= 2000.0
    # log-uniform: ln K_N uniform on [ln 500, ln 2000]; mean and sd within 3 standard errors
    u = (np.log(k_n) - np.log(500.0)) / np.log(4.0)
    assert abs(u.mean() - 0.5) < 3 * np.sqrt(1 / 12 / len(u))
    assert_allclose(u.std(), np.sqrt(1 / 12), rtol=0.05)


def test_scene_without_measurement_or_with_free_jitter_is_refused(scene_path, tmp_path):
    bare = tmp_path / "bare.toml"
    bare.write_text(SCENE.split("[measurement]")[0], encoding="utf-8")
    with pytest.raises(InputError, match="no \\[measurement\\]"):
        prepare_scene(load_scene(bare))
    jitter = tmp_path / "jitter.toml"
    jitter.write_text(SCENE.replace("n_starts = 1", "n_starts = 1\njitter = true"))
    with pytest.raises(InputError, match="jitter_Hz is free"):
        study_problem(prepare_scene(load_scene(jitter)))


def test_coverage_arithmetic():
    c = Coverage("K_N_N_per_m", 0.68, 100, 60)
    assert c.fraction == 0.6
    assert_allclose(c.stderr, np.sqrt(0.6 * 0.4 / 100), rtol=1e-12)
    assert_allclose(c.nominal_sd, np.sqrt(0.68 * 0.32 / 100), rtol=1e-12)
    assert c.nominal  # 0.08 < 2 x 0.0466
    assert not Coverage("K_N_N_per_m", 0.68, 100, 50).nominal
    low, high = c.interval
    assert low < 0.6 < high and 0.49 < low < 0.51 and 0.69 < high < 0.71
    assert 0.05 < c.p_value < 0.2


def _rows(n, names, rng, calibrated=True):
    rows = []
    for i in range(n):
        row = {"index": str(i), "seed": str(i), "status": "ok", "message": "",
               "converged": "true", "wall_s": "1.0"}
        for name in names:
            q = rng.uniform() if calibrated else rng.uniform(0.4, 0.6)
            row.update({f"{name}.truth": "1.0", f"{name}.median": "1.0",
                        f"{name}.q16": "0.9", f"{name}.q84": "1.1",
                        f"{name}.in68": "true" if 0.16 <= q <= 0.84 else "false",
                        f"{name}.in95": "true" if 0.025 <= q <= 0.975 else "false",
                        f"{name}.rank": str(int(q * 100)), f"{name}.cdf": repr(q)})
        rows.append(row)
    return rows


def test_summary_of_calibrated_and_overconfident_studies():
    names = ("K_N_N_per_m",)
    rng = np.random.default_rng(3)
    good = summarise(_rows(400, names, rng), names, "s", 400, n_draws=99)
    assert good.all_nominal and good.verdict().startswith("Calibrated")
    assert good.rank_p_value["K_N_N_per_m"] > 0.001 and good.ks_p_value["K_N_N_per_m"] > 0.001
    bad = summarise(_rows(400, names, rng, calibrated=False), names, "s", 400, n_draws=99)
    assert not bad.all_nominal and bad.verdict().startswith("Not calibrated")
    assert bad.ks_p_value["K_N_N_per_m"] < 1e-6
    part = summarise(_rows(400, names, rng), names, "s", 10, n_draws=99)
    assert part.n_fits == 10  # only fits 0 ... n - 1


def test_rank_bins_cover_every_rank_once():
    edges = rank_bin_edges(99, 10)
    assert edges[0] == 0 and edges[-1] == 100
    assert_allclose(rank_bin_probability(99, 10).sum(), 1.0)
    assert_allclose(rank_bin_probability(19, 10), np.full(10, 0.1))


@pytest.mark.long
@pytest.mark.parametrize("processes", [
    # worker processes, as `monofit calibrate` starts them: on demand (their start-up, each
    # importing the numerical stack, is 16 of this test's 28 s of CPU); what crossing a
    # process adds, pickling the task's arguments, is asserted with threads too (below)
    pytest.param(True, id="processes", marks=pytest.mark.slow),
    # worker threads of this process: the same scheduler, keys, cancellation and resume
    pytest.param(False, id="threads"),
])
def test_study_on_a_local_cluster_resumes_after_an_interruption(scene_path, tmp_path,
                                                               processes):
    """Two workers; the first run is stopped once 2 fits are in the table (the others
    cancelled); the second finds them and does only the remaining 2."""
    from monofit.studies.batch import dask_client

    out = tmp_path / "study"

    class Stop(Exception):
        pass

    def stop_after_two(done, total, row):
        if done == 2:
            raise Stop

    # a task's arguments (the scene's text, its file name, integers, the settings) and its
    # row cross to a worker process and back by pickle
    assert pickle.loads(pickle.dumps(TINY)) == TINY
    with dask_client(n_workers=2, threads_per_worker=1, processes=processes) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        with pytest.raises(Stop):
            run_calibration(scene_path, 4, out, settings=TINY, client=client,
                            progress=stop_after_two)
        lines = (out / "results.csv").read_text().splitlines()
        assert len(lines) == 3  # header and the 2 finished fits
        first = lines[1:]
        summary, batch, study = run_calibration(scene_path, 4, out, settings=TINY,
                                                client=client)
    assert (batch.n_skipped, batch.n_done, batch.n_lost) == (2, 2, 0)
    lines = (out / "results.csv").read_text().splitlines()
    assert lines[0].split(",") == list(study_columns(("K_N_N_per_m", "K_S_N_per_m")))
    assert lines[1:3] == first and len(lines) == 5
    rows = list(csv.DictReader(lines))
    assert sorted(int(row["index"]) for row in rows) == [0, 1, 2, 3]
    assert [int(row["seed"]) for row in sorted(rows, key=lambda r: int(r["index"]))] == \
        [fit_seed(1, i) for i in range(4)]
    assert summary.n_fits + summary.n_failed == 4
    assert all(row["worker"] for row in rows)
    assert pickle.loads(pickle.dumps(rows[0])) == rows[0]
    # the report of the study: every number from summary.json, figures present
    write_calibration_report(summary, study, out, batch)
    assert check_page(out / "index.html", "summary.json") > 20
    page = (out / "index.html").read_text(encoding="utf-8")
    for name in ("coverage", "pp", "ranks", "recovery"):   # each figure's SVG, linked
        assert (out / f"{name}.svg").is_file() and f'href="{name}.svg"' in page, name
    stored = json.loads((out / "summary.json").read_text())
    assert stored["n_fits"] == summary.n_fits
    # the page names the method its fits ran (the fit's own choice: the grid at two springs)
    assert all(row["message"].startswith("grid ") for row in rows if row["status"] == "ok")
    readme = (out / "README.md").read_text(encoding="utf-8")
    assert "the posterior method the scene's fit chooses: a grid for one or two" in readme
    # a different study into the same directory is refused
    with pytest.raises(InputError, match="holds a study"):
        run_calibration(scene_path, 4, out, settings=TINY, study_seed=2, client=None)


@pytest.mark.slow
def test_a_committed_peaks_study_fit_is_reproduced_cell_for_cell():
    """Fit 3 of the committed silica-isolated study, rerun from its seed through the
    shared study_fit: every cell of its row but the timing and the worker is the table's
    (the truth drawn, the least squares, the posterior's quantiles, coverage and rank)."""
    from helpers.paths import ROOT
    from monofit.studies.batch import format_cell
    from monofit.studies.calibration import calibration_fit

    folder = ROOT / "reports" / "calibration" / "silica-isolated"
    with open(folder / "results.csv", newline="", encoding="utf-8") as handle:
        stored = {row["index"]: row for row in csv.DictReader(handle)}["3"]
    path = ROOT / "data_synthetic" / "scenes" / "silica-isolated.toml"
    row = calibration_fit(path.read_text(encoding="utf-8"), path.name, 3, fit_seed(1, 3),
                          CalibrationSettings())
    cells = {key: format_cell(value) for key, value in row.items()
             if key not in ("wall_s", "worker")}
    assert cells == {key: stored[key] for key in cells}
    assert "K_N_N_per_m.median" in cells and "K_S_N_per_m.rank" in cells
