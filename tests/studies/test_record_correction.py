"""The record correction of trace-made peaks (monofit.studies.record_correction): each line
moved by the simulated datasets' mean offset from the likelihood's line and its sigmas scaled
to their scatter, checked by hand against simulated datasets whose lines are known (the
trace simulation replaced by a recorder); the likelihood's shape misfit off for moved peaks;
the study option and the CLI's refusals. A real correction runs in the slow tier
(test_one_record_corrected_chain_fit)."""
import math
from dataclasses import replace
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pytest
from numpy.testing import assert_allclose

import monofit.studies.record_correction as rc
from helpers.paths import ROOT
from monofit import load_scene, read_peaks
from monofit.cli import main
from monofit.errors import InputError
from monofit.inference.likelihood import PeakLikelihood
from monofit.inference.params import build_problem, record_corrected
from monofit.studies.calibration import CalibrationSettings, fit_seed, prepare_scene
from monofit.studies.chain_calibration import CHAIN_STUDY, chain_fit, chain_truth_scene

REALISTIC = ROOT / "data_synthetic" / "realistic"
SPREAD_SCENE = REALISTIC / "scenes" / "silica-isolated-spread.toml"
SPREAD_PEAKS = REALISTIC / "peaks" / "silica-isolated-spread.csv"
CHAIN_SCENE = ROOT / "data_synthetic" / "calibration" / "silica-spread-five-periods.toml"


@pytest.fixture(scope="module")
def spread():
    """The committed trace-made spread dataset, its scene pinned (the stiffness
    parameterisation), the problem, the truth (its free parameters) and the likelihood's
    lines and FWHMs there."""
    scene = prepare_scene(load_scene(SPREAD_SCENE))
    peaks = read_peaks(SPREAD_PEAKS)
    problem = build_problem(scene, peaks, "elastic-longwave")
    truth = {name: peaks.truth[name] for name in problem.names}
    u = np.array([p.to_u(truth[p.name]) for p in problem.free])
    f_model, fwhm_model = rc._model_lines(problem, peaks, scene, u)
    # each peak's branch: the nearest line (as the least squares assigns it)
    branch = np.nanargmin(np.abs(f_model - np.asarray(peaks.f_Hz)[:, None]), axis=1)
    rows = np.arange(len(branch))
    return scene, peaks, problem, truth, f_model[rows, branch], fwhm_model[rows, branch], branch


def _fake_simulations(monkeypatch, datasets):
    """Replace the trace simulation by `datasets` in turn; record the scenes and seeds."""
    seen = []

    def simulate(scene, seed=None):
        seen.append((scene, seed))
        return datasets[len(seen) - 1], None

    monkeypatch.setattr(rc, "peaks_through_traces", simulate)
    return seen


def test_each_line_moves_by_the_mean_offset_and_its_sigmas_by_the_pooled_scatter(
        monkeypatch, spread):
    """Four simulated datasets whose every line sits at the likelihood's line plus a known
    offset plus known deviations: the moved data are the data minus the mean offset, the
    sigmas times the pooled ratio of scatter to stated sigma times sqrt(1 + 1/4), both
    computed here by hand."""
    scene, peaks, problem, truth, f_line, fwhm_line, branch = spread
    n = len(peaks.f_Hz)
    assert np.isfinite(f_line).all() and len(set(branch)) >= 2
    rng = np.random.default_rng(3)
    shift = rng.uniform(-2e5, 6e5, n)         # the offsets the "extraction" makes
    wshift = rng.uniform(-1e6, 1e6, n)
    deviations = rng.normal(size=(4, n, 2))
    sigma_sim = np.asarray(peaks.sigma_Hz) * 1.3
    fsig_sim = np.asarray(peaks.fwhm_sigma_Hz) * 0.7
    datasets = []
    for m in range(4):
        datasets.append(replace(
            peaks, f_Hz=f_line + shift + 0.3 * sigma_sim * deviations[m, :, 0],
            fwhm_Hz=fwhm_line + wshift + 0.5 * fsig_sim * deviations[m, :, 1],
            sigma_Hz=sigma_sim, fwhm_sigma_Hz=fsig_sim))
    # the data lie within reach of those lines (half a FWHM or five sigmas)
    data = replace(peaks, f_Hz=f_line + shift + 0.1 * peaks.sigma_Hz)
    seen = _fake_simulations(monkeypatch, datasets)
    out = rc.record_corrected_peaks(data, scene, problem, truth, branch, chain_truth_scene,
                                    draws=4, seed=11)
    assert len(seen) == 4 and len({s for _, s in seen}) == 4
    made = seen[0][0]
    assert made.monolayer.stiffness_spread == pytest.approx(0.07, rel=1e-12)
    f_sims = np.array([d.f_Hz for d in datasets])
    w_sims = np.array([d.fwhm_Hz for d in datasets])
    offset = f_sims.mean(axis=0) - f_line
    woffset = w_sims.mean(axis=0) - fwhm_line
    assert_allclose(out.offset_Hz, offset, rtol=1e-12, atol=1e-6)
    assert_allclose(out.fwhm_offset_Hz, woffset, rtol=1e-12, atol=1e-6)
    assert_allclose(out.peaks.f_Hz, data.f_Hz - offset, rtol=1e-14)
    assert_allclose(out.peaks.fwhm_Hz, data.fwhm_Hz - woffset, rtol=1e-14)
    # each line's ratio of scatter to stated sigma (3 degrees of freedom), moderated
    # towards the pooled one with 4 prior degrees of freedom
    def moderated(sims, sigma):
        squares = np.sum((sims - sims.mean(axis=0)) ** 2, axis=0)
        pooled = squares.sum() / (3 * np.sum(sigma**2))
        own = squares / (3 * sigma**2)
        return np.sqrt((4 * pooled + 3 * own) / 7), math.sqrt(pooled)

    ratio, overall = moderated(f_sims, sigma_sim)
    wratio, woverall = moderated(w_sims, fsig_sim)
    assert 0.15 < overall < 0.5 and 0.25 < woverall < 0.8  # (about 0.3 and 0.5 by design)
    assert_allclose(out.peaks.sigma_Hz, peaks.sigma_Hz * ratio * math.sqrt(1.25), rtol=1e-12)
    assert_allclose(out.peaks.fwhm_sigma_Hz, peaks.fwhm_sigma_Hz * wratio * math.sqrt(1.25),
                    rtol=1e-12)
    assert (out.matched == 4).all()
    # Student-t lines with the copies' 3 degrees of freedom, no slopes
    assert_allclose(out.peaks.record_model.dof, 3.0) and not out.model.has_slopes
    assert out.response is None
    assert record_corrected(out.peaks) and not record_corrected(data)
    assert out.peaks.notes[:-1] == data.notes
    with pytest.raises(InputError, match="already record-corrected"):
        rc.record_corrected_peaks(out.peaks, scene, problem, truth, branch, chain_truth_scene)


def test_a_line_no_simulation_has_or_on_no_branch_stays_as_it_is(monkeypatch, spread):
    """A line the simulated datasets do not have (beyond reach), one matched only once, and
    one the least squares put on no branch keep their frequency, width and sigmas; the
    others still move."""
    scene, peaks, problem, truth, f_line, fwhm_line, branch = spread
    n = len(peaks.f_Hz)
    branch = branch.copy()
    branch[2] = -1
    datasets = []
    for m in range(3):
        f = f_line + 1e5 * (m + 1)
        f[0] += 1e9        # line 0: in no simulated dataset
        if m > 0:
            f[1] += 1e9    # line 1: in one only
        datasets.append(replace(peaks, f_Hz=f, fwhm_Hz=fwhm_line))
    data = replace(peaks, f_Hz=f_line)
    _fake_simulations(monkeypatch, datasets)
    out = rc.record_corrected_peaks(data, scene, problem, truth, branch, chain_truth_scene,
                                    draws=3, seed=2)
    assert list(out.matched[:3]) == [0, 1, 3]
    assert list(out.model.dof[:3]) == [np.inf] * 3 and (out.model.dof[3:] == 2).all()
    for i in (0, 1, 2):
        assert out.peaks.f_Hz[i] == data.f_Hz[i]
        assert out.peaks.sigma_Hz[i] == data.sigma_Hz[i]
        assert out.peaks.fwhm_sigma_Hz[i] == data.fwhm_sigma_Hz[i]
    assert_allclose(out.peaks.f_Hz[3:], data.f_Hz[3:] - 2e5, rtol=0, atol=1e-3)
    assert "of 16 lines moved" in out.peaks.notes[-1]
    assert out.peaks.notes[-1].startswith(f"record-corrected: {n - 3} of {n} lines")


def test_one_simulated_line_serves_only_the_nearest_data_line():
    """Two data lines within reach of one simulated line: only the nearer takes it."""
    from monofit.formats.peaks import Peaks

    k = np.full(2, 2 * np.pi / 4e-6)
    data = Peaks(k_rad_per_m=k, f_Hz=np.array([100e6, 101e6]), sigma_Hz=np.full(2, 1e6),
                 fwhm_Hz=np.full(2, 10e6), fwhm_sigma_Hz=np.full(2, 1e6))
    other = Peaks(k_rad_per_m=k[:1], f_Hz=np.array([100.8e6]), sigma_Hz=np.array([2e5]),
                  fwhm_Hz=np.array([9e6]), fwhm_sigma_Hz=np.array([3e5]))
    far = Peaks(k_rad_per_m=np.array([2 * np.pi / 8e-6]), f_Hz=np.array([100e6]),
                sigma_Hz=np.array([1e5]), fwhm_Hz=np.array([9e6]),
                fwhm_sigma_Hz=np.array([1e5]))
    copies = rc._copies(data, [other, far])
    assert np.isnan(copies[0, 0]).all()
    assert_allclose(copies[1, 0], [100.8e6, 9e6, 2e5, 3e5])
    assert np.isnan(copies[:, 1]).all()  # another grating period: no copy


def test_the_moderated_ratio_lies_between_the_lines_own_and_the_pooled_one():
    squares = np.array([4.0, 1.0, 9.0])
    variance = np.array([1.0, 1.0, 1.0])
    dof = np.array([3.0, 3.0, 3.0])
    out = rc._moderated_ratio(squares, variance, dof)
    pooled = 14.0 / 9.0
    assert_allclose(out**2, (4 * pooled + squares) / 7, rtol=1e-15)
    own = squares / 3
    assert np.all((out**2 - own) * (out**2 - pooled) <= 0)


def test_only_datasets_with_the_datas_line_count_serve_a_line():
    """At a wavenumber where the data kept one line, a dataset that kept two there serves
    no copy while two datasets of one line do; where fewer than two share the count, all
    serve."""
    from monofit.formats.peaks import Peaks

    def peaks(k_um, f_MHz):
        n = len(f_MHz)
        return Peaks(k_rad_per_m=2 * np.pi / (np.asarray(k_um) * 1e-6),
                     f_Hz=np.asarray(f_MHz) * 1e6, sigma_Hz=np.full(n, 1e5),
                     fwhm_Hz=np.full(n, 8e6), fwhm_sigma_Hz=np.full(n, 2e5))

    data = peaks([4, 8], [120.0, 125.0])
    one = peaks([4, 8, 8], [120.1, 125.1, 140.0])      # two lines at 8 um
    two = peaks([4, 8], [120.2, 125.2])
    three = peaks([4, 8], [120.3, 125.3])
    copies = rc._copies(data, [one, two, three])
    assert_allclose(copies[0, :, 0], [120.1e6, 120.2e6, 120.3e6])
    assert np.isnan(copies[1, 0, 0])
    assert_allclose(copies[1, 1:, 0], [125.2e6, 125.3e6])
    copies = rc._copies(data, [one, two])               # one dataset of one line at 8 um
    assert_allclose(copies[1, :, 0], [125.1e6, 125.2e6])


def test_moved_peaks_carry_no_shape_misfit(spread):
    """The likelihood widens a spread line of trace-made peaks by the shape misfit; the
    same peaks record-corrected are compared with their sigmas alone."""
    scene, peaks, problem, truth, *_ = spread
    u = np.array([p.to_u(truth[p.name]) for p in problem.free])
    moved = replace(peaks, notes=(*peaks.notes, "record-corrected: (a test)"))
    plain = PeakLikelihood(problem, peaks, visibility=scene.visibility).terms(u[None, :])
    corrected = PeakLikelihood(problem, moved, visibility=scene.visibility).terms(u[None, :])
    assert_allclose(corrected.width_Hz[0], peaks.sigma_Hz, rtol=1e-14)
    assert np.all(plain.width_Hz[0] >= peaks.sigma_Hz)
    assert np.any(plain.width_Hz[0] > 1.5 * peaks.sigma_Hz)  # the sphere lines' misfit


def test_peaks_made_on_the_branches_and_too_few_draws_are_refused(spread):
    scene, peaks, problem, truth, *_ = spread
    branch = np.zeros(len(peaks.f_Hz), dtype=int)
    with pytest.raises(InputError, match="at least 2 simulated datasets"):
        rc.record_corrected_peaks(peaks, scene, problem, truth, branch, chain_truth_scene,
                                  draws=1)
    direct = replace(peaks, notes=("peaks of scene file x.toml on the branches",),
                     origin="simulated")
    with pytest.raises(InputError, match="not to peaks made on the branches"):
        rc.record_corrected_peaks(direct, scene, problem, truth, branch, chain_truth_scene)
    with pytest.raises(InputError, match="fwhm_sigma_Hz"):
        rc.record_corrected_peaks(replace(peaks, fwhm_sigma_Hz=None), scene, problem, truth,
                                  branch, chain_truth_scene)


def test_study_settings_and_cli_refuse_a_correction_they_cannot_make(tmp_path, capsys):
    with pytest.raises(InputError, match="at least 2"):
        CalibrationSettings(record_draws=1)
    assert CHAIN_STUDY.scene_at is chain_truth_scene
    assert main(["calibrate", str(CHAIN_SCENE), "--n", "2", "--record-draws", "4",
                 "--out", str(tmp_path / "o")]) == 2
    assert "give --chain too" in capsys.readouterr().err.splitlines()[-1]
    with pytest.raises(SystemExit) as stop:
        main(["calibrate", str(CHAIN_SCENE), "--chain", "--n", "2", "--record-draws", "1"])
    assert stop.value.code == 2
    assert "at least 2, got 1" in capsys.readouterr().err


@pytest.mark.slow
def test_one_record_corrected_chain_fit():
    """One real realisation with the correction (about 60 s of CPU): two fits and four
    simulated datasets; the row is consistent with its truth and its interval is narrower
    than the uncorrected fit's (the spread line's sigmas are 2-3 times its scatter)."""
    settings = CalibrationSettings(record_draws=4)
    text = CHAIN_SCENE.read_text(encoding="utf-8")
    row = chain_fit(text, CHAIN_SCENE.name, 0, fit_seed(1, 0), settings)
    plain = chain_fit(text, CHAIN_SCENE.name, 0, fit_seed(1, 0), CalibrationSettings())
    assert row["status"] == "ok", row["message"]
    for name in ("work_of_adhesion_J_m2", "stiffness_spread"):
        truth, low, high = (row[f"{name}.{s}"] for s in ("truth", "q02.5", "q97.5"))
        assert truth == plain[f"{name}.truth"]
        assert low < high
        assert (high - low) < 0.8 * (plain[f"{name}.q97.5"] - plain[f"{name}.q02.5"])
    assert row["work_of_adhesion_J_m2.in95"]


def _iterate(monkeypatch, tmp_path, optima, settings, stderr=1.0):
    """`_record_corrected_fit` with its fits and corrections faked: the fits' optima are
    `optima` in turn (one free parameter w; the first fit's standard error `stderr`, the
    others' 1). Returns the last optimum, the number of corrections and each correction's
    (optimum, draws, seed, steps)."""
    from types import SimpleNamespace

    from monofit.inference import workflow
    from monofit.studies import calibration

    def outcome(value, error=1.0):
        return SimpleNamespace(
            problem=SimpleNamespace(free=(SimpleNamespace(name="w"),)),
            least_squares=SimpleNamespace(values={"w": value}, stderr={"w": error},
                                          assignment=np.zeros(3, dtype=int)))

    calls = []

    def correct(peaks, scene, problem, optimum, assignment, scene_at, draws, seed,
                steps=None):
        calls.append((dict(optimum), draws, seed, steps))
        return SimpleNamespace(peaks=f"moved at {optimum['w']}")

    fits = iter(optima[1:])
    monkeypatch.setattr(rc, "record_corrected_peaks", correct)
    monkeypatch.setattr(workflow, "run_fit", lambda *a, **k: outcome(next(fits)))
    last, count = calibration._record_corrected_fit(
        CHAIN_STUDY, "peaks", "scene", outcome(optima[0], stderr), settings, None, 7, tmp_path)
    return last.least_squares.values["w"], count, calls


def test_the_correction_is_repeated_until_the_optimum_stays(monkeypatch, tmp_path):
    """`_record_corrected_fit` corrects at each new optimum with the same seed: it stops
    once no parameter moves by more than 0.2 of its standard error, and after
    `record_iterations` corrections whatever happens (the fits and corrections faked)."""

    def run(optima):
        return _iterate(monkeypatch, tmp_path, optima,
                        CalibrationSettings(record_draws=3, record_iterations=3))

    # moves 5, then 0.5, then 0.1 of its sd: three corrections, the last one kept
    value, count, calls = run([0.0, 5.0, 5.5, 5.6])
    assert (value, count) == (5.6, 3)
    assert [c[0]["w"] for c in calls] == [0.0, 5.0, 5.5]
    assert {(c[1], c[2]) for c in calls} == {(3, 7)}
    # moves 5, then 0.15 of its sd: stops after two
    value, count, calls = run([0.0, 5.0, 5.15, 99.0])
    assert (value, count) == (5.15, 2)
    # never settles: capped at three
    value, count, calls = run([0.0, 5.0, 10.0, 15.0, 20.0])
    assert (value, count) == (15.0, 3)


def test_no_line_found_in_the_simulations_is_an_error_not_a_silent_pass(monkeypatch, spread):
    """Moved peaks lose the shape misfit, so a correction that moved nothing must not
    return peaks marked as corrected."""
    from monofit.errors import FitError

    scene, peaks, problem, truth, f_line, fwhm_line, branch = spread
    far = replace(peaks, f_Hz=np.asarray(peaks.f_Hz) + 1e9)
    _fake_simulations(monkeypatch, [far, far])
    with pytest.raises(FitError, match="none of the 16 lines"):
        rc.record_corrected_peaks(peaks, scene, problem, truth, branch, chain_truth_scene,
                                  draws=2)


# --------------------------------------------------------------------------- the slopes


def test_the_slopes_are_the_simulated_lines_response_beyond_the_likelihoods(
        monkeypatch, spread):
    """Datasets simulated at theta_0 and at theta_0 + delta_j (the same noise per seed, as
    common random numbers give) whose lines follow the likelihood's by G_f = 0.7 in the
    centres and G_w = 1.4 in the widths: each slope is (G - 1) times the likelihood's
    change over the step, each line's response G_f, both computed here by hand."""
    scene, peaks, problem, truth, f_line, fwhm_line, branch = spread
    n, draws = len(peaks.f_Hz), 3
    rows = np.arange(n)
    rng = np.random.default_rng(5)
    noise = rng.normal(size=(draws, n, 2))
    sigma = np.asarray(peaks.sigma_Hz)
    steps = {p.name: 0.05 * abs(truth[p.name]) for p in problem.free}
    shifted = {}
    for p in problem.free:
        at = dict(truth)
        at[p.name] = truth[p.name] + steps[p.name]
        assert p.u_bounds[0] <= p.to_u(at[p.name]) <= p.u_bounds[1]  # (a step upwards)
        u_at = np.array([q.to_u(at[q.name]) for q in problem.free])
        f_at, fwhm_at = rc._model_lines(problem, peaks, scene, u_at)
        shifted[p.name] = (f_at[rows, branch] - f_line, fwhm_at[rows, branch] - fwhm_line)

    def dataset(m, move_f=0.0, move_fwhm=0.0):
        return replace(peaks, f_Hz=f_line + 1e5 + move_f + 0.2 * sigma * noise[m, :, 0],
                       fwhm_Hz=fwhm_line + 2e5 + move_fwhm
                       + 0.2 * np.asarray(peaks.fwhm_sigma_Hz) * noise[m, :, 1])

    datasets = [dataset(m) for m in range(draws)]
    for p in problem.free:
        d_f, d_w = shifted[p.name]
        datasets += [dataset(m, 0.7 * d_f, 1.4 * d_w) for m in range(draws)]
    seen = _fake_simulations(monkeypatch, datasets)
    data = replace(peaks, f_Hz=f_line + 1e5)
    out = rc.record_corrected_peaks(data, scene, problem, truth, branch, chain_truth_scene,
                                    draws=draws, seed=4, steps=steps)
    assert len(seen) == draws * (1 + len(problem.free))
    # every stepped set uses the seeds of the set at theta_0, in the same order
    seeds = [s for _, s in seen]
    assert all(seeds[j * draws:(j + 1) * draws] == seeds[:draws]
               for j in range(1 + len(problem.free)))
    slopes = out.peaks.record_model
    assert slopes is out.model and dict(slopes.reference) == pytest.approx(truth, rel=1e-15)
    assert_allclose(slopes.dof, draws - 1)
    for p in problem.free:
        d_f, d_w = shifted[p.name]
        assert np.abs(d_f).max() > 0
        assert_allclose(slopes.f_Hz_per_unit[p.name], -0.3 * d_f / steps[p.name],
                        rtol=1e-6, atol=1e-9 * np.abs(d_f).max() / steps[p.name])
        assert_allclose(slopes.fwhm_Hz_per_unit[p.name], 0.4 * d_w / steps[p.name],
                        rtol=1e-6, atol=1e-9 * np.abs(d_w).max() / steps[p.name])
        felt = np.abs(d_f) >= 0.1 * out.peaks.sigma_Hz
        assert felt.any()
        assert_allclose(out.response[p.name][felt], 0.7, rtol=1e-6)
        assert np.isnan(out.response[p.name][~felt]).all()
    assert "response to" in out.peaks.notes[-1]


def test_a_step_that_leaves_the_prior_goes_the_other_way_and_bad_steps_are_refused(spread):
    scene, peaks, problem, truth, *_ = spread
    parameter = problem.free[0]
    top = float(parameter.prior.upper)
    value = truth[parameter.name]
    assert rc._stepped(parameter, value, 1e-3 * abs(value)) == value + 1e-3 * abs(value)
    near = top - 1e-6 * abs(top)
    assert rc._stepped(parameter, near, 1e-3 * abs(top)) == near - 1e-3 * abs(top)
    branch = np.zeros(len(peaks.f_Hz), dtype=int)
    with pytest.raises(InputError, match="not a free parameter"):
        rc.record_corrected_peaks(peaks, scene, problem, truth, branch, chain_truth_scene,
                                  draws=2, steps={"no_such_parameter": 1.0})
    with pytest.raises(InputError, match="positive and finite"):
        rc.record_corrected_peaks(peaks, scene, problem, truth, branch, chain_truth_scene,
                                  draws=2, steps={parameter.name: math.nan})


def test_the_likelihood_compares_the_data_moved_by_the_slopes(spread):
    """Peaks with slopes D at theta_0: at theta_0 the likelihood is that of the peaks alone;
    at theta_0 + d it is that of peaks whose centres and widths were moved by D d by hand
    (lines with the lowest and highest frequency unmoved, so that the outlier window is the
    same), both parameter sets in one call; the bulk-wave lines compared with the moved
    data too."""
    from monofit.formats.peaks import RecordModel

    scene, peaks, problem, truth, *_ = spread
    # (no outlier term: its FWHM density scales with each peak's measured frequency)
    problem = replace(problem, fixed=MappingProxyType({**problem.fixed,
                                                       "outlier_fraction": 0.0}))
    n = len(peaks.f_Hz)
    corrected = replace(peaks, notes=(*peaks.notes, "record-corrected: (a test)"))
    rng = np.random.default_rng(8)
    f = np.asarray(peaks.f_Hz)
    keep = (f == f.min()) | (f == f.max())
    d_f = {p.name: np.where(keep, 0.0, rng.normal(size=n)) * 3e7 / abs(truth[p.name])
           for p in problem.free}
    d_w = {p.name: np.where(keep, 0.0, rng.normal(size=n)) * 1e7 / abs(truth[p.name])
           for p in problem.free}
    sloped = replace(corrected, record_model=RecordModel(np.full(n, np.inf), reference=truth,
                                                     f_Hz_per_unit=d_f, fwhm_Hz_per_unit=d_w))
    moved = {p.name: truth[p.name] * (1 + 0.01 * (j + 1)) for j, p in enumerate(problem.free)}
    u0 = np.array([p.to_u(truth[p.name]) for p in problem.free])
    u1 = np.array([p.to_u(moved[p.name]) for p in problem.free])
    terms = PeakLikelihood(problem, sloped, visibility=scene.visibility).terms(
        np.stack([u0, u1]))
    plain = PeakLikelihood(problem, corrected, visibility=scene.visibility).terms(u0[None, :])
    move_f = sum(d_f[name] * (moved[name] - truth[name]) for name in truth)
    move_w = sum(d_w[name] * (moved[name] - truth[name]) for name in truth)
    by_hand = replace(corrected, f_Hz=f - move_f, fwhm_Hz=np.asarray(peaks.fwhm_Hz) - move_w)
    hand = PeakLikelihood(problem, by_hand, visibility=scene.visibility).terms(u1[None, :])
    assert np.abs(move_f).max() > 3 * np.asarray(peaks.sigma_Hz).min()  # (a real move)
    assert_allclose(terms.log_density[0], plain.log_density[0], rtol=1e-13)
    # equal but for the bulk-line term's FWHM density 1 / (R f_i), which scales with the
    # measured f_i: at most |ln(f_i moved / f_i)| apart
    bound = np.abs(np.log((f - move_f) / f)) + 1e-10
    assert np.all(np.abs(terms.log_density[1] - hand.log_density[0]) <= bound)
    assert np.sum(np.abs(terms.log_density[1] - hand.log_density[0]) < 1e-9) >= n - 2
    assert not np.allclose(terms.log_density[1], PeakLikelihood(
        problem, corrected, visibility=scene.visibility).terms(u1[None, :]).log_density[0])


def test_a_record_model_is_checked_kept_in_memory_and_never_written(spread, tmp_path):
    import pickle

    from monofit.formats.peaks import RecordModel, format_peaks

    _, peaks, problem, truth, *_ = spread
    n = len(peaks.f_Hz)
    names = list(truth)
    ones = {name: np.ones(n) for name in names}
    dof = np.full(n, 5.0)
    model = RecordModel(dof, None, truth, ones, ones)
    f, fwhm = model.offsets({names[0]: np.array([truth[names[0]] + 2.0, truth[names[0]]])}, 2)
    assert_allclose(f, [[2.0] * n, [0.0] * n]) and fwhm.shape == (2, n)
    no_slopes = RecordModel(dof)
    assert not no_slopes.has_slopes and model.has_slopes
    assert_allclose(no_slopes.offsets({names[0]: np.ones(2)}, 2)[0], 0.0)
    with pytest.raises(ValueError, match="same parameters"):
        RecordModel(dof, None, truth, {names[0]: np.ones(n)}, ones)
    with pytest.raises(ValueError, match="finite vector"):
        RecordModel(dof, None, truth, {name: np.full(n, np.nan) for name in names}, ones)
    with pytest.raises(ValueError, match="different lengths"):
        RecordModel(dof, None, truth, ones, {name: np.ones(n + 1) for name in names})
    with pytest.raises(ValueError, match="degrees of freedom >= 1"):
        RecordModel(np.full(n, 0.5))
    with pytest.raises(ValueError, match="holds 3 lines"):
        replace(peaks, record_model=RecordModel(np.full(3, 4.0)))
    with pytest.raises(ValueError, match="inside"):
        RecordModel(dof, np.full(n, 1.0))
    with pytest.raises(ValueError, match="different lengths"):
        RecordModel(dof, np.zeros(n + 1))
    carried = replace(peaks, record_model=model)
    assert carried != peaks and carried == replace(peaks, record_model=RecordModel(
        dof, None, truth, ones, ones))
    assert carried != replace(peaks, record_model=RecordModel(dof + 1, None, truth, ones, ones))
    assert carried != replace(peaks, record_model=RecordModel(dof, np.zeros(n), truth, ones,
                                                              ones))
    assert pickle.loads(pickle.dumps(carried)) == carried
    with pytest.raises(ValueError, match="cannot hold it"):
        format_peaks(carried)


def test_moved_lines_are_student_t_with_their_degrees_of_freedom(spread):
    """Each peak's log density (labelled peaks, no outlier or bulk-line term) is the
    Student-t's of its centre and of its FWHM with its nu_i (scipy), and the normal's where
    nu_i is infinite."""
    from scipy import stats

    from monofit.formats.peaks import RecordModel

    scene, peaks, problem, truth, f_line, fwhm_line, branch = spread
    problem = replace(problem, fixed=MappingProxyType({**problem.fixed, "outlier_fraction": 0.0,
                                                       "bulk_line_fraction": 0.0}))
    n = len(peaks.f_Hz)
    dof = np.where(np.arange(n) % 3 == 0, np.inf, 1.0 + np.arange(n) % 5)
    moved = replace(peaks, branch=branch, notes=(*peaks.notes, "record-corrected: (a test)"),
                    record_model=RecordModel(dof))
    u = np.array([p.to_u(truth[p.name]) for p in problem.free])
    terms = PeakLikelihood(problem, moved, visibility=scene.visibility).terms(u[None, :])
    rows = np.arange(n)
    z = (np.asarray(peaks.f_Hz) - terms.f_model_Hz[0, rows, branch]) / terms.width_Hz[0]
    zw = ((np.asarray(peaks.fwhm_Hz) - 2 * terms.halfwidth_model_Hz[0, rows, branch])
          / terms.fwhm_width_Hz[0])
    law = [stats.norm.logpdf(x) if math.isinf(nu) else stats.t.logpdf(x, nu)
           for nu, x in ((nu, x) for nu, x in zip(dof, z))]
    law_w = [stats.norm.logpdf(x) if math.isinf(nu) else stats.t.logpdf(x, nu)
             for nu, x in zip(dof, zw)]
    expected = (np.array(law) - np.log(terms.width_Hz[0]) + np.array(law_w)
                - np.log(terms.fwhm_width_Hz[0]))
    assert np.abs(z).max() > 1.0  # (tails where the laws differ)
    assert_allclose(terms.log_density[0], expected, rtol=1e-12)


def test_with_slopes_the_correction_repeats_only_where_the_optimum_left_the_steps(
        monkeypatch, tmp_path):
    """With ``record_slopes`` each correction steps 2 standard errors; the fit is corrected
    again only when its optimum moved by more than the step (the fits faked)."""
    from monofit.errors import FitError
    from monofit.studies import calibration

    def run(optima, stderr=1.0):
        settings = CalibrationSettings(record_draws=3, record_iterations=3,
                                       record_slopes=True)
        value, count, calls = _iterate(monkeypatch, tmp_path, optima, settings, stderr)
        return value, count, [c[3] for c in calls]

    assert calibration.RECORD_STEP_SD == 2.0
    assert run([0.0, 1.5, 99.0]) == (1.5, 1, [{"w": 2.0}])      # within the step: once
    value, count, calls = run([0.0, 5.0, 6.0, 99.0])            # left it, then within
    assert (value, count) == (6.0, 2) and calls == [{"w": 2.0}, {"w": 2.0}]
    with pytest.raises(FitError, match="standard error of w"):
        run([0.0, 1.0], stderr=math.nan)


def test_record_slopes_need_the_record_correction(tmp_path, capsys):
    from monofit.cli import _calibration_folder

    with pytest.raises(InputError, match="needs --record-draws"):
        CalibrationSettings(record_slopes=True)
    assert main(["calibrate", str(CHAIN_SCENE), "--chain", "--n", "2", "--record-slopes",
                 "--out", str(tmp_path / "o")]) == 2
    assert "give --record-draws M too" in capsys.readouterr().err.splitlines()[-1]
    scene = load_scene(CHAIN_SCENE)
    assert _calibration_folder(scene, True, 6, True) == f"{scene.slug}-chain-sloped"
    assert _calibration_folder(scene, True, 6) == f"{scene.slug}-chain-corrected"


def test_correlated_centre_and_fwhm_are_bivariate_with_the_same_marginals(spread):
    """With correlations r_i each peak's log density is the bivariate Student-t's (nu_i
    finite) or normal's (nu_i infinite) of its two standardised errors, by scipy's
    multivariate_t and multivariate_normal."""
    from scipy import stats

    from monofit.formats.peaks import RecordModel

    scene, peaks, problem, truth, f_line, fwhm_line, branch = spread
    problem = replace(problem, fixed=MappingProxyType({**problem.fixed, "outlier_fraction": 0.0,
                                                       "bulk_line_fraction": 0.0}))
    n = len(peaks.f_Hz)
    dof = np.where(np.arange(n) % 3 == 0, np.inf, 1.0 + np.arange(n) % 5)
    r = np.linspace(-0.8, 0.85, n)
    u = np.array([p.to_u(truth[p.name]) for p in problem.free])

    def terms(correlation):
        moved = replace(peaks, branch=branch, record_model=RecordModel(dof, correlation),
                        notes=(*peaks.notes, "record-corrected: (a test)"))
        return PeakLikelihood(problem, moved, visibility=scene.visibility).terms(u[None, :])

    joint = terms(r)
    rows = np.arange(n)
    z = (np.asarray(peaks.f_Hz) - joint.f_model_Hz[0, rows, branch]) / joint.width_Hz[0]
    zw = ((np.asarray(peaks.fwhm_Hz) - 2 * joint.halfwidth_model_Hz[0, rows, branch])
          / joint.fwhm_width_Hz[0])
    expected = []
    for i in range(n):
        shape = [[1.0, r[i]], [r[i], 1.0]]
        law = (stats.multivariate_normal(mean=[0, 0], cov=shape) if math.isinf(dof[i])
               else stats.multivariate_t(loc=[0, 0], shape=shape, df=dof[i]))
        expected.append(law.logpdf([z[i], zw[i]]))
    expected = (np.array(expected) - np.log(joint.width_Hz[0])
                - np.log(joint.fwhm_width_Hz[0]))
    assert_allclose(joint.log_density[0], expected, rtol=1e-10)
    # r = 0: the normal lines' pair is independent; the Student-t lines' is not (one
    # scale shared by the centre and the FWHM), though each marginal is the same t
    zero, apart = terms(np.zeros(n)).log_density[0], terms(None).log_density[0]
    normal = np.isinf(dof)
    assert_allclose(zero[normal], apart[normal], rtol=1e-12)
    assert not np.allclose(zero[~normal], apart[~normal], rtol=1e-6)


def test_the_pooled_correlation_is_that_of_each_lines_standardised_deviations():
    """Copies of three lines whose centre and FWHM deviations are built with correlations
    0.9, 0.5 and -0.2 about their means: the pooled r is the (n_i - 1)-weighted mean of
    the three lines' sample correlations (numpy), a line with one copy counts for nothing
    and a NaN copy is skipped."""
    rng = np.random.default_rng(12)
    copies = np.full((4, 8, 4), np.nan)
    for i, (rho, m) in enumerate(((0.9, 8), (0.5, 6), (-0.2, 7))):
        a, b = rng.normal(size=(2, m))
        copies[i, :m, 0] = 1e8 + 1e5 * (i + 1) * a
        copies[i, :m, 1] = 2e6 + 3e4 * (rho * a + math.sqrt(1 - rho**2) * b)
    copies[3, 0, :2] = (1e8, 1e6)                       # one copy: no correlation
    with np.errstate(invalid="ignore"), pytest.warns(RuntimeWarning):
        mean = np.nanmean(copies, axis=1)
    got = rc._pooled_correlation(copies, mean)
    sample = [np.corrcoef(copies[i, :m, 0], copies[i, :m, 1])[0, 1]
              for i, m in enumerate((8, 6, 7))]
    assert got == pytest.approx(np.dot([7, 5, 6], sample) / 18, rel=1e-12)
    assert 0.1 < got < 0.8
    big = copies[:1, :, :2].copy()
    big[0, :, 1] = 2e6 + 1e-3 * (big[0, :, 0] - 1e8)     # a perfect correlation: clipped
    assert rc._pooled_correlation(big, big.mean(axis=1)) == rc.MAX_CORRELATION


def test_the_calibration_page_says_how_the_peaks_were_corrected():
    """The page's words and its command name the correction's law, and the slopes where
    the study measured them."""
    from types import SimpleNamespace

    from monofit.reporting import calibration_page as page

    settings = {"record_draws": 6, "record_iterations": 2, "n_walkers": 16, "max_steps": 4000}
    study = {"settings": settings, "kind": "chain", "scene_file": "s.toml", "study_seed": 1}
    words = "".join(w for w in page._correction_words(study) if isinstance(w, str))
    assert "6 datasets" in words and "Student-t law" in words and "response" not in words
    assert "at most 2 times" in words
    sloped = {**study, "settings": {**settings, "record_slopes": True}}
    assert "response to each parameter" in "".join(
        w for w in page._correction_words(sloped) if isinstance(w, str))
    summary = SimpleNamespace(n_fits=99, n_failed=1)
    plain, = page._command_blocks(summary, study)
    with_slopes, = page._command_blocks(summary, sloped)
    assert "--record-draws 6" in repr(plain) and "--record-slopes" not in repr(plain)
    assert "--record-draws 6 --record-slopes" in repr(with_slopes)
    # a study outside its default folder is named with --out (resuming it needs it)
    named = {**study, "scene": "s"}
    home = Path("/x/reports/calibration")
    at_home, = page._command_blocks(summary, named, home / "s-chain-corrected")
    elsewhere, = page._command_blocks(summary, named, home / "s-chain-corrected-12")
    assert "--out" not in repr(at_home) and "--out" not in repr(plain)
    assert repr(elsewhere).count("--out reports/calibration/s-chain-corrected-12") == 1
    sloped_home, = page._command_blocks(summary, {**sloped, "scene": "s"},
                                        home / "s-chain-sloped")
    assert "--out" not in repr(sloped_home)
    assert page._correction_words({"settings": {}}) == ()
