"""The repeated-simulation study: its statistics against closed forms and Monte Carlo draws
from known normals (the chi-square interval of an sd, the scatter/stated ratio, coverage),
the extraction's lines followed over draws, the truth and the noise of each draw, the
study's resumption from its table, the command's bad input and the page."""
import math
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import stats

from helpers.paths import ROOT
from monofit import load_scene
from monofit.cli import main
from monofit.errors import FitError, InputError
from monofit.studies import repeats
from monofit.studies.calibration import CalibrationSettings, fit_seed

SPREAD_FILE = ROOT / "data_synthetic" / "realistic" / "scenes" / "silica-isolated-spread.toml"
OFF_NOMINAL_FILE = (ROOT / "data_synthetic" / "realistic" / "scenes"
                    / "silica-substrate-off-nominal.toml")
STIFFNESS_FILE = (ROOT / "data_synthetic" / "realistic" / "scenes"
                  / "polystyrene-on-aluminium-glass-240MHz.toml")
SETTINGS = CalibrationSettings()


# --------------------------------------------------------------------------- statistics


def test_sd_interval_is_the_chi_square_interval_and_tends_to_the_normal_one():
    # n = 2: (n - 1) s^2 / sigma^2 ~ chi2(1), whose quantiles are squares of normal ones
    low, high = repeats.sd_interval(1.0, 2)
    z_hi, z_lo = stats.norm.ppf(0.9875), stats.norm.ppf(0.5125)
    assert_allclose([low, high], [1 / z_hi, 1 / z_lo], rtol=1e-10)
    # large n: s is asymptotically normal with sd sigma / sqrt(2 (n - 1))
    n = 20001
    low, high = repeats.sd_interval(1.0, n)
    half = stats.norm.ppf(0.975) / math.sqrt(2 * (n - 1))
    assert_allclose([low, high], [1 - half, 1 + half], atol=2e-4)
    assert_allclose(repeats.sd_interval(3.0, 10), 3.0 * np.array(repeats.sd_interval(1.0, 10)),
                    rtol=1e-12)


def test_sd_interval_covers_a_known_sd_at_its_confidence():
    """2000 samples of 8 draws from N(0, 2): the interval holds sigma = 2 in 95 % of them
    (binomial sd 0.49 %; tolerance 3 of them)."""
    rng = np.random.default_rng(11)
    samples = rng.normal(0.0, 2.0, size=(2000, 8))
    sds = samples.std(axis=1, ddof=1)
    covered = [lo <= 2.0 <= hi for lo, hi in (repeats.sd_interval(s, 8) for s in sds)]
    assert abs(np.mean(covered) - 0.95) < 3 * math.sqrt(0.95 * 0.05 / 2000)


def test_sd_interval_refuses_one_draw():
    with pytest.raises(ValueError, match="at least 2 draws"):
        repeats.sd_interval(1.0, 1)
    with pytest.raises(ValueError, match="confidence"):
        repeats.sd_interval(1.0, 5, confidence=1.0)


def _normal_draws(rng, n, truth, sigma, stated):
    """Medians drawn from N(truth, sigma), each stated with the sd `stated` (normal
    intervals about the median)."""
    m = rng.normal(truth, sigma, n)
    z68, z95 = stats.norm.ppf(0.84), stats.norm.ppf(0.975)
    q16, q84 = m - z68 * stated, m + z68 * stated
    q025, q975 = m - z95 * stated, m + z95 * stated
    return m, q025, q16, q84, q975


def test_scatter_of_draws_from_a_known_normal_against_its_stated_sd():
    """400 medians from N(5, 0.2) stated with sd 0.2: ratio 1 within 3 of its sampling sds
    (1 / sqrt(2 (n - 1))), coverage nominal within 3 binomial sds, the bias within 3 s.e.;
    the stated sd (q84 - q16) / 2 is z(0.84) sd, so ratio = 1 / z(0.84) exactly here."""
    rng = np.random.default_rng(3)
    n, truth, sigma = 400, 5.0, 0.2
    m, q025, q16, q84, q975 = _normal_draws(rng, n, truth, sigma, sigma)
    p = repeats.parameter_scatter("x", truth, m, q16, q84, (q16 <= truth) & (truth <= q84),
                                  (q025 <= truth) & (truth <= q975))
    half = stats.norm.ppf(0.84)
    assert_allclose(p.mean_stated, half * sigma, rtol=1e-12)
    assert_allclose(p.median_stated, half * sigma, rtol=1e-12)
    assert_allclose(p.scatter, np.std(m, ddof=1), rtol=1e-12)
    assert abs(p.ratio * half - 1.0) < 3 / math.sqrt(2 * (n - 1))
    assert p.holds
    low, high = p.ratio_interval
    assert low < 1 / half < high
    for c, level in zip(p.coverage, (stats.norm.cdf(half) - stats.norm.cdf(-half), 0.95)):
        assert abs(c.fraction - level) < 3 * math.sqrt(level * (1 - level) / n)
    assert abs(p.bias_in_se) < 3
    assert_allclose(p.bias, np.mean(m) - truth, rtol=1e-12)


def test_stated_sds_half_the_scatter_are_caught():
    rng = np.random.default_rng(4)
    n, truth, sigma = 20, 1.0, 0.1
    m, q025, q16, q84, q975 = _normal_draws(rng, n, truth, sigma, sigma / 2)
    p = repeats.parameter_scatter("x", truth, m, q16, q84, np.zeros(n), np.zeros(n))
    assert not p.holds and p.ratio_interval[0] > 1
    assert p.verdict().startswith("stated sd smaller than the scatter")
    wide = repeats.parameter_scatter("x", truth, m, m - 1.0, m + 1.0, np.ones(n), np.ones(n))
    assert wide.holds and wide.ratio_interval[1] < 1
    assert wide.verdict().startswith("stated sd larger than the scatter")


def test_bias_in_its_standard_error_closed_form():
    m = np.array([1.0, 2.0, 3.0, 4.0])
    p = repeats.parameter_scatter("x", 2.0, m, m - 0.5, m + 0.5, np.ones(4), np.ones(4))
    s = math.sqrt(5 / 3)  # sd of 1, 2, 3, 4 with ddof 1
    assert_allclose([p.scatter, p.bias, p.bias_in_se, p.bias_in_stated],
                    [s, 0.5, 0.5 / (s / 2), 0.5 / 0.5], rtol=1e-12)
    assert_allclose(p.ratio_interval, np.array(repeats.sd_interval(s, 4)) / 0.5, rtol=1e-12)


def test_a_scatter_refuses_what_it_cannot_answer():
    one = np.array([1.0])
    with pytest.raises(ValueError, match="at least 2 draws"):
        repeats.parameter_scatter("x", 1.0, one, one - 1, one + 1, [True], [True])
    two = np.array([1.0, 2.0])
    with pytest.raises(ValueError, match="not positive"):
        repeats.parameter_scatter("x", 1.0, two, two, two, [True] * 2, [True] * 2)
    with pytest.raises(ValueError, match="not finite"):
        repeats.parameter_scatter("x", 1.0, np.array([1.0, np.nan]), two - 1, two + 1,
                                  [True] * 2, [True] * 2)
    with pytest.raises(ValueError, match="differ in length"):
        repeats.parameter_scatter("x", 1.0, two, two - 1, two + 1, [True], [True] * 2)


def test_lines_are_followed_over_the_draws():
    """Two lines at one k, one at another; a draw with two lines within 3 % leaves its group
    out (unresolved); the scatter and the mean sigma of each group by hand."""
    k1, k2 = 1.0e6, 2.0e6
    draws = []
    f_low = [100e6, 100.4e6, 99.8e6, 100.2e6]
    f_high = [300e6, 301e6, 299e6, 300.5e6]
    for i in range(4):
        draws.append(np.array([
            [k1, f_low[i], 0.2e6 + 0.01e6 * i, 10e6 + i * 1e5, 0.5e6],
            [k1, f_high[i], 0.5e6, 20e6, 1e6],
            [k2, 150e6 + 1e5 * i, 0.3e6, np.nan, np.nan],
        ]))
    draws[3] = np.vstack([draws[3], [k2, 151e6, 0.3e6, np.nan, np.nan]])
    lines = repeats.line_scatter(draws)
    assert [(line.k_rad_per_m, round(line.f_Hz / 1e6)) for line in lines] == \
        [(k1, 100), (k1, 300)]
    low, high = lines
    assert_allclose(low.scatter_Hz, np.std(f_low, ddof=1), rtol=1e-12)
    assert_allclose(low.mean_sigma_Hz, np.mean([0.2e6 + 0.01e6 * i for i in range(4)]),
                    rtol=1e-12)
    assert_allclose(low.ratio, np.std(f_low, ddof=1) / low.mean_sigma_Hz, rtol=1e-12)
    assert_allclose(low.fwhm_scatter_Hz, np.std([10e6 + i * 1e5 for i in range(4)], ddof=1),
                    rtol=1e-12)
    assert_allclose(high.scatter_Hz, np.std(f_high, ddof=1), rtol=1e-12)
    # with the fourth draw's extra line gone, the k2 line is followed too (no widths: NaN)
    draws[3] = draws[3][:3]
    k2_line = next(line for line in repeats.line_scatter(draws) if line.k_rad_per_m == k2)
    assert k2_line.n == 4 and math.isnan(k2_line.fwhm_ratio)


def test_the_pooled_line_ratio_is_the_chi_square_pool():
    """By hand: two lines with (n, s, sigma) = (5, 2, 1) and (3, 1, 1): (4 * 4 + 2 * 1) / 6
    = 3; and over 300 Monte Carlo lines of 6 draws with right sigmas the pooled ratio is 1
    within 3 of its sampling sds, 1 / sqrt(2 dof)."""
    def line(n, scatter, sigma):
        return repeats.LineScatter(1e6, 1e8, n, scatter, sigma, 2 * scatter, sigma)

    ratio, low, high, dof = repeats.pooled_line_ratio([line(5, 2.0, 1.0), line(3, 1.0, 1.0)])
    assert dof == 6
    assert_allclose(ratio, math.sqrt(3.0), rtol=1e-12)
    assert_allclose([low, high], repeats.sd_interval(math.sqrt(3.0), 7), rtol=1e-12)
    width = repeats.pooled_line_ratio([line(5, 2.0, 1.0)], width=True)[0]
    assert_allclose(width, 4.0, rtol=1e-12)
    rng = np.random.default_rng(12)
    sigmas = rng.uniform(0.1, 1.0, 300)
    lines = [line(6, float(np.std(rng.normal(0, s, 6), ddof=1)), float(s)) for s in sigmas]
    ratio, low, high, dof = repeats.pooled_line_ratio(lines)
    assert dof == 1500 and abs(ratio - 1) < 3 / math.sqrt(2 * dof) and low < 1 < high
    with pytest.raises(ValueError, match="no line"):
        repeats.pooled_line_ratio([])


def test_the_peaks_cell_round_trips():
    from monofit.formats.peaks import Peaks

    peaks = Peaks(k_rad_per_m=np.array([1e6, 2e6]), f_Hz=np.array([1e8, 2e8]),
                  sigma_Hz=np.array([1e5, 2e5]), fwhm_Hz=np.array([1e7, 2e7]),
                  fwhm_sigma_Hz=np.array([3e5, 4e5]))
    table = repeats.read_peaks_cell(repeats.peaks_cell(peaks))
    assert_allclose(table, [[1e6, 1e8, 1e5, 1e7, 3e5], [2e6, 2e8, 2e5, 2e7, 4e5]],
                    rtol=1e-15)
    bare = Peaks(k_rad_per_m=np.array([1e6]), f_Hz=np.array([1e8]), sigma_Hz=np.array([1e5]))
    assert np.isnan(repeats.read_peaks_cell(repeats.peaks_cell(bare))[0, 3:]).all()


# --------------------------------------------------------------------------- the study


def test_the_truth_is_the_scenes_and_auto_is_pinned_to_its_parameterisation():
    scene = repeats.repeat_scene(load_scene(OFF_NOMINAL_FILE))
    problem = repeats.repeat_problem(scene)
    assert problem.parameterisation == "adhesion"
    truth = repeats.scene_truth(scene, problem)
    assert list(truth) == list(problem.names)
    # E x 1.005^2 at the same density and Poisson ratio: both speeds 0.5 % up
    assert_allclose(truth["substrate_c_T_m_per_s"], 3765.67 * 1.005, rtol=2e-6)
    assert_allclose(truth["substrate_c_L_m_per_s"], 5972.06 * 1.005, rtol=2e-6)
    assert truth["work_of_adhesion_J_m2"] == 0.063 and truth["stiffness_spread"] == 0.07
    springs = repeats.repeat_scene(load_scene(STIFFNESS_FILE))
    assert repeats.repeat_problem(springs).names == ("K_N_N_per_m", "K_S_N_per_m")
    assert repeats.scene_truth(springs, repeats.repeat_problem(springs)) == {
        "K_N_N_per_m": 4219.0, "K_S_N_per_m": 3353.5}


def test_each_draw_simulates_the_scene_itself_with_its_own_trace_seed(monkeypatch):
    seen = []

    def captured(scene, settings=None, seed=None, sample=None):
        seen.append((scene, seed))
        raise FitError("no line in trace 2")

    monkeypatch.setattr(repeats, "peaks_through_traces", captured)
    text = SPREAD_FILE.read_text(encoding="utf-8")
    rows = [repeats.repeat_fit(text, SPREAD_FILE.name, i, fit_seed(7, i), SETTINGS)
            for i in (0, 1)]
    original = load_scene(SPREAD_FILE)
    for i, row in enumerate(rows):
        _, noise, _ = np.random.SeedSequence(fit_seed(7, i)).spawn(3)
        assert row["status"] == "failed" and "no line in trace 2" in row["message"]
        assert row["work_of_adhesion_J_m2.truth"] == 0.063
        assert row["stiffness_spread.truth"] == 0.07
        scene, seed = seen[i]
        assert seed == int(noise.generate_state(1)[0])
        assert scene.monolayer.K_N == original.monolayer.K_N
        assert scene.monolayer.stiffness_spread == original.monolayer.stiffness_spread
        assert scene.fit.parameterisation == "adhesion"
    assert seen[0][1] != seen[1][1]


def _row(index, names, truth, median, sd, peaks="[]"):
    row = {"index": str(index), "seed": str(fit_seed(1, index)), "status": "ok",
           "message": "grid converged", "converged": "true", "wall_s": "2.0",
           "fit_s": "1.5", "traces_s": "0.5", "peaks": peaks}
    for name in names:
        m = median[name]
        row.update({f"{name}.truth": repr(truth[name]), f"{name}.median": repr(m),
                    f"{name}.q02.5": repr(m - 2 * sd), f"{name}.q16": repr(m - sd),
                    f"{name}.q84": repr(m + sd), f"{name}.q97.5": repr(m + 2 * sd),
                    f"{name}.in68": "true" if abs(m - truth[name]) <= sd else "false",
                    f"{name}.in95": "true" if abs(m - truth[name]) <= 2 * sd else "false",
                    f"{name}.rank": "50", f"{name}.cdf": "0.5"})
    return row


def _study(names):
    return {"scene": "s", "scene_file": "s.toml", "study_seed": 1, "parameterisation":
            "adhesion", "parameters": {name: "prior" for name in names},
            "settings": {"n_walkers": 16, "max_steps": 4000}, "parameterisation_rule": "r"}


def test_the_summary_of_a_table_is_the_statistics_of_its_first_n_draws():
    rng = np.random.default_rng(8)
    names = ("a", "b")
    truth = {"a": 1.0, "b": 10.0}
    medians = [{"a": rng.normal(1.0, 0.1), "b": rng.normal(10.0, 1.0)} for _ in range(12)]
    rows = [_row(i, names, truth, medians[i], 0.1) for i in range(12)]
    rows.append({**rows[0], "index": "12", "status": "failed", "message": "FitError: x"})
    summary = repeats.summarise_repeats(rows, _study(names), 10)
    assert summary.n_draws == 10 and summary.n_failed == 0
    direct = repeats.parameter_scatter(
        "a", 1.0, [m["a"] for m in medians[:10]], [m["a"] - 0.1 for m in medians[:10]],
        [m["a"] + 0.1 for m in medians[:10]], [abs(m["a"] - 1) <= 0.1 for m in medians[:10]],
        [abs(m["a"] - 1) <= 0.2 for m in medians[:10]])
    assert_allclose([summary.parameters[0].scatter, summary.parameters[0].ratio],
                    [direct.scatter, direct.ratio], rtol=1e-12)
    assert summary.parameters[0].coverage[0].k == direct.coverage[0].k
    # b scatters ten times its stated sd: named in the verdict
    assert not summary.parameters[1].holds
    assert "smaller than the scatter of the medians for b" in summary.verdict()
    every = repeats.summarise_repeats(rows, _study(names), 13)
    assert every.n_failed == 1 and every.failures == ((12, "FitError: x"),)
    assert_allclose(every.fit_s, 1.5 * 13)
    one = repeats.summarise_repeats(rows, _study(names), 1)
    assert one.parameters == () and "needs at least 2" in one.verdict()


def test_a_finished_table_is_resumed_without_refitting(tmp_path, monkeypatch):
    """The table of a study holds every draw: run_repeats refits none (no task runs) and
    summarises the table; a larger --n would run only the new draws; another seed is
    refused."""
    from monofit.studies.batch import ResultTable

    out = tmp_path / "study"

    def no_task(*args):
        raise AssertionError("a finished draw was refitted")

    monkeypatch.setattr(repeats, "study_fit", no_task)
    scene = repeats.repeat_scene(load_scene(SPREAD_FILE))
    names = repeats.repeat_problem(scene).names
    truth = {"work_of_adhesion_J_m2": 0.063, "stiffness_spread": 0.07}
    rng = np.random.default_rng(2)
    table = ResultTable(out / "results.csv", repeats.repeat_columns(names))
    for i in range(3):
        row = _row(i, names, truth, {n: truth[n] * (1 + 0.01 * rng.normal()) for n in names},
                   0.001)
        table.append({column: row.get(column, "") for column in table.columns})
    summary, batch, study = repeats.run_repeats(SPREAD_FILE, 3, out)
    assert (batch.n_done, batch.n_skipped) == (0, 3)
    assert summary.n_draws == 3 and study["kind"] == "repeat"
    assert study["truth_drawn_from"].startswith("none")
    with pytest.raises(InputError, match="holds a study with other study_seed"):
        repeats.run_repeats(SPREAD_FILE, 3, out, study_seed=2)


# --------------------------------------------------------------------------- the command


def _one_error_line(capsys, *words):
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if not line.startswith("monofit: calibrate: ")]
    assert len(lines) == 1, err
    for word in words:
        assert word in lines[0], (word, lines[0])


def test_cli_repeat_bad_options_exit_2_with_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["calibrate", str(SPREAD_FILE), "--repeat", "--chain", "--n", "2"]) == 2
    _one_error_line(capsys, "--repeat and --chain")
    with pytest.raises(SystemExit) as stop:  # argparse's own refusal
        main(["calibrate", str(SPREAD_FILE), "--repeat", "--n", "0"])
    assert stop.value.code == 2
    assert "--n: expected a positive integer, got '0'" in capsys.readouterr().err
    assert main(["calibrate", str(SPREAD_FILE), "--repeat", "--n", "2", "--walkers", "3"]) == 2
    _one_error_line(capsys, "--walkers")


def test_cli_repeat_bad_scene_or_folder_exits_2_with_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    text = SPREAD_FILE.read_text(encoding="utf-8")
    bare = tmp_path / "bare.toml"
    bare.write_text(text[:text.index("[measurement]")], encoding="utf-8")
    assert main(["calibrate", str(bare), "--repeat", "--n", "2"]) == 2
    _one_error_line(capsys, "bare.toml", "measurement")
    jitter = tmp_path / "jitter.toml"
    jitter.write_text(text + "\n[fit]\njitter = true\n", encoding="utf-8")
    assert main(["calibrate", str(jitter), "--repeat", "--n", "2"]) == 2
    _one_error_line(capsys, "jitter.toml", "jitter_Hz is free")
    other = tmp_path / "other"
    other.mkdir()
    (other / "study.json").write_text('{"kind": "chain"}', encoding="utf-8")
    assert main(["calibrate", str(SPREAD_FILE), "--repeat", "--n", "2", "--out",
                 str(other)]) == 2
    _one_error_line(capsys, str(other), "holds a study")


def test_cli_repeat_default_folder_and_interruption(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    seen = {}

    def interrupted(scene, n, out_dir, **options):
        seen["out"], seen["n"] = out_dir, n
        raise KeyboardInterrupt

    monkeypatch.setattr(repeats, "run_repeats", interrupted)
    assert main(["calibrate", str(SPREAD_FILE), "--repeat", "--n", "3"]) == 130
    assert seen["out"] == Path("reports") / "repeats" / "silica-isolated-spread"
    assert seen["n"] == 3
    assert "rerun the same command to resume" in capsys.readouterr().err


# --------------------------------------------------------------------------- the page


def test_the_page_shows_the_summary_numbers(tmp_path):
    from helpers.pages import check_page
    from monofit.reporting.repeats_page import write_repeat_report

    rng = np.random.default_rng(9)
    names = ("work_of_adhesion_J_m2",)
    rows = []
    for i in range(6):
        cell = ('[[1000000.0,%r,200000.0,10000000.0,500000.0]]' % (1e8 + 1e5 * rng.normal()))
        rows.append(_row(i, names, {names[0]: 0.063}, {names[0]: rng.normal(0.063, 0.001)},
                         0.001, peaks=cell))
    summary = repeats.summarise_repeats(rows, _study(names), 6)
    assert len(summary.lines) == 1
    write_repeat_report(summary, _study(names), tmp_path)
    assert check_page(tmp_path / "index.html", "summary.json") > 15
    readme = (tmp_path / "README.md").read_text(encoding="utf-8")
    assert "`monofit calibrate s.toml --repeat --n 6 --seed 1" in readme
    assert (tmp_path / "intervals.png").is_file() and (tmp_path / "intervals.svg").is_file()
    with open(tmp_path / "summary.json", encoding="utf-8") as handle:
        assert '"ratio_ci95"' in handle.read()


@pytest.mark.slow
def test_one_repeat_draw_end_to_end():
    """One real draw of the five-period chain scene (about 20 s of CPU): the scene's truth in
    the row, its extracted peaks in the peaks cell (as many as the fit had), intervals
    consistent with the coverage flags."""
    scene_file = ROOT / "data_synthetic" / "calibration" / "silica-spread-five-periods.toml"
    row = repeats.repeat_fit(scene_file.read_text(encoding="utf-8"), scene_file.name, 0,
                             fit_seed(1, 0), SETTINGS)
    assert row["status"] == "ok", row["message"]
    table = repeats.read_peaks_cell(row["peaks"])
    assert table.shape == (row["n_peaks"], 5) and np.isfinite(table).all()
    assert row["work_of_adhesion_J_m2.truth"] == 0.063 and row["stiffness_spread.truth"] == 0.07
    for name in ("work_of_adhesion_J_m2", "stiffness_spread"):
        truth, low, high = (row[f"{name}.{s}"] for s in ("truth", "q16", "q84"))
        assert low < row[f"{name}.median"] < high
        assert row[f"{name}.in68"] == (low <= truth <= high)
