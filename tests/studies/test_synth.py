"""The synthetic-peaks generator: visibility, noise, outliers, drops, determinism, datasets."""
import math
import shutil
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from helpers.paths import ROOT
from monofit import InputError, load_scene, read_peaks, synthesize
from monofit.cli import main
from monofit.formats.peaks import UNKNOWN_BRANCH, format_peaks
from monofit.formats.scene import VISIBILITY_RULES
from monofit.inference.visibility import visibility_weight
from monofit.models import solve
from monofit.studies.synth import (
    synthesis_model,
    synthesize_detail,
    true_branches,
    true_parameters,
)

SCENES = ROOT / "data_synthetic" / "scenes"
PEAKS = ROOT / "data_synthetic" / "peaks"
FIGURES = ROOT / "reports" / "peaks"
SCENE_FILES = sorted(SCENES.glob("*.toml"))
INTERACTING = SCENES / "silica-interacting.toml"


def measured(scene, **changes):
    """`scene` with some [measurement] keys replaced: the probe's (visibility,
    detection_threshold) in `Scene.probe`, the others in `Scene.measurement`."""
    probe = {key: changes.pop(key) for key in ("visibility", "detection_threshold")
             if key in changes}
    return replace(scene, measurement=replace(scene.measurement, **changes),
                   probe=scene.probe._replace(**probe))


@pytest.fixture(scope="module")
def interacting():
    return load_scene(INTERACTING)


# --------------------------------------------------------------------------- visibility


def test_visibility_weight_rules():
    modes = np.array([[[0.1, 0.2, 0.3, 0.4, math.sqrt(1 - 0.3)], [np.nan] * 5]])
    assert_allclose(visibility_weight(modes, "vertical")[0, 0], math.hypot(0.2, 0.4), rtol=1e-15)
    assert_allclose(visibility_weight(modes, "substrate")[0, 0], 0.2, rtol=1e-15)
    assert visibility_weight(modes, "all")[0, 0] == 1.0
    for rule in VISIBILITY_RULES:
        assert np.isnan(visibility_weight(modes, rule)[0, 1])
    with pytest.raises(ValueError, match="`rule`"):
        visibility_weight(modes, "horizontal")


def test_pure_horizontal_lattice_mode_gives_no_peaks(interacting):
    """With K_S = 0 the spheres' horizontal lattice mode leaves substrate and spheres
    vertically still (w0 = Z = 0 exactly): a vertical probe never sees it."""
    scene = replace(interacting, monolayer=interacting.monolayer.with_stiffness(K_S=0.0))
    scene = measured(scene, sigma_Hz=1e3, write_branch_labels=True, model="elastic-full")
    k = scene.measurement.k_rad_per_m
    dispersion = solve(scene.monolayer, k, synthesis_model(scene))
    pure_q = np.abs(np.nan_to_num(dispersion.modes[..., 2])) == 1.0
    assert pure_q.sum(axis=1).tolist() == [1] * len(k)  # one such root at every k
    assert np.all(dispersion.modes[pure_q][:, [0, 1, 3, 4]] == 0.0)
    # Its frequency is the longitudinal lattice wave's: linear in k.
    f_q = dispersion.f_Hz[pure_q]
    assert_allclose(f_q / k, f_q[0] / k[0], rtol=1e-9)

    synthesis = synthesize_detail(scene)
    rows = np.searchsorted(-k, -synthesis.peaks.k_rad_per_m)  # k descends in the scene
    assert_array_equal(k[rows], synthesis.peaks.k_rad_per_m)
    assert not pure_q[rows, synthesis.branch].any()
    for row, f in zip(rows, synthesis.peaks.f_Hz):
        assert abs(f - f_q[row]) > 50 * scene.measurement.sigma_Hz
    # The test has teeth: with threshold 0 every root is "seen", the pure-Q mode too.
    everything = synthesize_detail(measured(scene, detection_threshold=0.0))
    rows = np.searchsorted(-k, -everything.peaks.k_rad_per_m)
    assert pure_q[rows, everything.branch].sum() == len(k)


def test_detection_threshold_selects_branches(interacting):
    scene = measured(interacting, detection_threshold=0.5, write_branch_labels=True)
    k = scene.measurement.k_rad_per_m
    dispersion = solve(scene.monolayer, k, synthesis_model(scene))
    weight = visibility_weight(dispersion.modes)
    expected = {(i, j) for i, j in zip(*np.nonzero(np.nan_to_num(weight) >= 0.5))}
    synthesis = synthesize_detail(scene)
    rows = np.searchsorted(-k, -synthesis.peaks.k_rad_per_m)
    assert set(zip(rows.tolist(), synthesis.branch.tolist())) == expected
    assert_array_equal(synthesis.peaks.branch, synthesis.branch)


def test_no_visible_branch_is_an_input_error(interacting):
    with pytest.raises(InputError, match="no branch has 'vertical' visibility weight >= "
                                         "measurement.detection_threshold = 1.0"):
        synthesize(measured(interacting, detection_threshold=1.0))


def test_visibility_all_sees_every_root(interacting):
    scene = measured(interacting, visibility="all", detection_threshold=1.0)
    dispersion = solve(scene.monolayer, scene.measurement.k_rad_per_m, synthesis_model(scene))
    assert len(synthesize(scene)) == np.count_nonzero(~np.isnan(dispersion.omega))


# --------------------------------------------------------------------------- noise


def test_noise_statistics(interacting):
    """Residuals against independently solved branches: N(0, sigma), std within 10 %."""
    sigma = 0.5e6
    k = np.linspace(2e5, 2.5e6, 120)
    scene = measured(interacting, k_rad_per_m=k, wavelengths_m=None, sigma_Hz=sigma,
                     write_branch_labels=True, seed=2015)
    peaks = synthesize(scene)
    assert len(peaks) > 300
    dispersion = solve(scene.monolayer, k, synthesis_model(scene))
    rows = np.searchsorted(k, peaks.k_rad_per_m)
    residual = peaks.f_Hz - dispersion.f_Hz[rows, peaks.branch]
    assert abs(residual.std() / sigma - 1.0) < 0.10
    assert abs(residual.mean()) < 3 * sigma / math.sqrt(len(residual))
    assert np.all(np.abs(residual) < 6 * sigma)
    assert_array_equal(peaks.sigma_Hz, np.full(len(peaks), sigma))
    # Frequencies on the stated resolution: 100 Hz for sigma = 0.5 MHz.
    assert_array_equal(peaks.f_Hz % 100.0, 0.0)


def test_outliers_and_drops_are_counted_as_configured(interacting):
    sigma = 1e3
    scene = measured(interacting, sigma_Hz=sigma, drop_fraction=0.25, outlier_fraction=0.2,
                     outlier_scale_Hz=5e7, write_branch_labels=True, seed=11)
    k = scene.measurement.k_rad_per_m
    dispersion = solve(scene.monolayer, k, synthesis_model(scene))
    n = int(np.count_nonzero(np.nan_to_num(visibility_weight(dispersion.modes)) >= 0.1))
    n_dropped = math.floor(0.25 * n + 0.5)
    n_kept = n - n_dropped
    n_outliers = math.floor(0.2 * n_kept + 0.5)
    assert n_outliers >= 5

    synthesis = synthesize_detail(scene)
    peaks = synthesis.peaks
    assert (synthesis.n_detected, synthesis.n_dropped) == (n, n_dropped)
    assert len(peaks) == n_kept
    assert synthesis.outlier.sum() == n_outliers
    assert_array_equal(peaks.branch == UNKNOWN_BRANCH, synthesis.outlier)
    rows = np.searchsorted(-k, -peaks.k_rad_per_m)
    residual = peaks.f_Hz - dispersion.f_Hz[rows, synthesis.branch]
    assert np.all(np.abs(residual[~synthesis.outlier]) < 6 * sigma)
    assert np.all(np.abs(residual[synthesis.outlier]) > 100 * sigma)
    assert "dropped: %d of %d; outliers: %d of %d" % (n_dropped, n, n_outliers, n_kept) in (
        " ".join(peaks.notes))


def test_default_outlier_scale_is_ten_sigma(interacting):
    scene = measured(interacting, outlier_fraction=1.0, seed=3)
    synthesis = synthesize_detail(scene)
    assert synthesis.outlier.all()
    spread = (synthesis.peaks.f_Hz - synthesis.f_true_Hz).std()
    assert 5 * scene.measurement.sigma_Hz < spread < 15 * scene.measurement.sigma_Hz


def test_drop_keeps_at_least_one_peak(interacting):
    scene = measured(interacting, drop_fraction=0.999)
    assert len(synthesize(scene)) == 1


# --------------------------------------------------------------------------- determinism


def test_same_seed_same_peaks(interacting):
    assert format_peaks(synthesize(interacting)) == format_peaks(synthesize(interacting))
    assert synthesize(interacting, seed=5) == synthesize(measured(interacting, seed=5))


def test_different_seed_different_peaks(interacting):
    a, b = synthesize(interacting, seed=1), synthesize(interacting, seed=2)
    assert_array_equal(a.k_rad_per_m, b.k_rad_per_m)
    assert not np.array_equal(a.f_Hz, b.f_Hz)
    assert (a.seed, b.seed) == (1, 2)


def test_generator_argument(interacting):
    by_seed = synthesize(interacting)  # the scene's seed is 1
    by_rng = synthesize(interacting, np.random.default_rng(1))
    assert_array_equal(by_rng.f_Hz, by_seed.f_Hz)
    assert by_rng.seed is None
    with pytest.raises(ValueError, match="not both"):
        synthesize(interacting, np.random.default_rng(1), seed=1)


def test_generator_state_is_not_global(interacting):
    np.random.seed(0)
    before = np.random.random()
    np.random.seed(0)
    synthesize(interacting)
    assert np.random.random() == before


# --------------------------------------------------------------------------- contents


def test_peaks_carry_scene_truth_and_wavelengths(interacting):
    peaks = synthesize(interacting)
    mono = interacting.monolayer
    assert peaks.truth == {
        "K_N_N_per_m": mono.K_N, "K_S_N_per_m": mono.K_S, "G_N_N_per_m": mono.G_N,
        "G_S_N_per_m": mono.G_S, "work_of_adhesion_J_m2": 0.063,
        "sphere_work_of_adhesion_J_m2": 0.063,
    }
    assert (peaks.scene, peaks.model, peaks.seed) == ("silica-interacting", "elastic-discrete", 1)
    assert peaks.origin == "simulated"
    assert "\n# origin: simulated\n" in format_peaks(peaks)
    assert set(peaks.wavelength_m) == set(interacting.measurement.wavelengths_m)
    assert_array_equal(peaks.k_rad_per_m, 2 * np.pi / peaks.wavelength_m)
    assert not peaks.has_branch_labels  # not asked for
    assert "\nwavelength_m,f_Hz,sigma_Hz\n" in format_peaks(peaks)  # no branch column
    # Rows by period (scene order), then by frequency.
    order = [list(interacting.measurement.wavelengths_m).index(w) for w in peaks.wavelength_m]
    assert order == sorted(order)
    for w in set(peaks.wavelength_m):
        f = peaks.f_Hz[peaks.wavelength_m == w]
        assert np.all(np.diff(f) > 0)


def test_truth_without_adhesion():
    scene = load_scene(SCENES / "steel-beads-mm.toml")
    assert true_parameters(scene) == {"K_N_N_per_m": 72038.2755870167,
                                      "K_S_N_per_m": 62169.83768797002,
                                      "G_N_N_per_m": 0.0, "G_S_N_per_m": 0.0}


def test_synthesis_model(interacting):
    assert synthesis_model(interacting) == "elastic-discrete"   # auto: the most complete model
    isolated = load_scene(SCENES / "silica-isolated.toml")
    assert synthesis_model(isolated) == "elastic-full"
    assert synthesis_model(measured(interacting, model="vertical")) == "vertical"
    assert synthesize(measured(interacting, model="vertical")).model == "vertical"
    assert synthesis_model(replace(interacting, model="rigid-effective")) == "rigid-effective"
    stitched = synthesize(measured(interacting, model="stitched"))
    assert stitched.model == "stitched" and stitched.f_Hz.size > 0


def test_scene_without_measurement_is_an_input_error(interacting):
    with pytest.raises(InputError, match="no \\[measurement\\] table"):
        synthesize(replace(interacting, measurement=None))


def test_true_branches_grid(interacting):
    dispersion = true_branches(interacting, 2e6, n=50)
    assert_allclose(dispersion.k, np.arange(1, 51) * 4e4, rtol=1e-15)
    assert dispersion.model == "elastic-discrete"


# --------------------------------------------------------------------------- datasets


_DATASET = {path: load_scene(path).measurement.dataset for path in SCENE_FILES}
DIRECT_FILES = [path for path in SCENE_FILES if _DATASET[path] == "direct"]
TRACE_FILES = [path for path in SCENE_FILES if _DATASET[path] == "traces"]


@pytest.mark.parametrize("scene_file", DIRECT_FILES, ids=[p.stem for p in DIRECT_FILES])
def test_committed_direct_dataset_is_reproduced_byte_for_byte(scene_file):
    scene = load_scene(scene_file)
    committed = PEAKS / f"{scene.name}.csv"
    assert committed.exists(), "run `monofit synth-all` from the repository root"
    made = synthesize(scene)
    assert made.origin == "simulated"
    text = format_peaks(made)
    assert text.encode("utf-8") == committed.read_bytes(), (
        f"{committed} is stale: run `monofit synth-all` from the repository root")
    assert read_peaks(committed) == made


def assert_same_lines(made, committed, where, rows=slice(None)):
    """`made` equals the `rows` of `committed` to well within their uncertainties: each
    line to 1 % of its own stated sigma (the least squares of the extraction converge to
    ~1e-10 in their scaled parameters, so a broad line's centre stops within a larger
    number of Hz than a narrow one's; other BLAS builds and a reordered but equivalent
    least-squares step change the last bits of a trace's fit, measured at up to 5e-5 of a
    broad line's sigma, which must not fail the test, while a changed extraction moves
    lines by a fair part of sigma)."""
    def column(name):
        return getattr(committed, name)[rows]

    def assert_within(name, sigma):
        off = np.abs(getattr(made, name) - column(name)) / column(sigma)
        assert np.all(off <= 1e-2), (where, name, np.flatnonzero(off > 1e-2), off.max())

    assert_array_equal(made.k_rad_per_m, column("k_rad_per_m"), err_msg=where)
    assert_within("f_Hz", "sigma_Hz")
    assert_allclose(made.sigma_Hz, column("sigma_Hz"), rtol=1e-4, err_msg=where)
    assert_within("fwhm_Hz", "fwhm_sigma_Hz")
    assert_allclose(made.fwhm_sigma_Hz, column("fwhm_sigma_Hz"), rtol=1e-4, err_msg=where)
    assert dict(made.truth) == dict(committed.truth) and made.seed == committed.seed, where


#: The weak-coupling scene's first trace is long (about 90 s to extract): with the whole
#: regenerations below, on demand (`-m slow`). The path, a dataset's first period made again
#: through a trace and its extraction, is that of the other scenes made through traces, each
#: a few seconds, in the default run.
TRACE_CASES = [pytest.param(p, id=p.stem, marks=[pytest.mark.slow] if p.stem == "weak-coupling"
                            else []) for p in TRACE_FILES]


@pytest.mark.parametrize("scene_file", TRACE_CASES)
def test_committed_trace_dataset_first_period_is_reproduced(scene_file):
    """The first grating period of each dataset made through traces, regenerated: its trace
    draws the first numbers of the seeded noise, so it is that of the whole dataset (the
    whole regeneration is the slow test below)."""
    from monofit.studies.synth_traces import peaks_through_traces

    scene = load_scene(scene_file)
    committed = read_peaks(PEAKS / f"{scene.name}.csv")
    m = scene.measurement
    first = measured(scene, k_rad_per_m=m.k_rad_per_m[:1],
                     wavelengths_m=None if m.wavelengths_m is None else m.wavelengths_m[:1])
    made = peaks_through_traces(first)[0]
    rows = np.flatnonzero(committed.k_rad_per_m == made.k_rad_per_m[0])
    assert rows.size, f"{scene.name}: no committed peak at its first period: stale file?"
    assert_same_lines(made, committed, f"{scene.name}: first period", rows)


@pytest.mark.slow
@pytest.mark.parametrize("scene_file", TRACE_FILES, ids=[p.stem for p in TRACE_FILES])
def test_committed_trace_dataset_is_reproduced(scene_file):
    from monofit.studies.synth_traces import peaks_through_traces

    scene = load_scene(scene_file)
    committed = read_peaks(PEAKS / f"{scene.name}.csv")
    assert_same_lines(peaks_through_traces(scene)[0], committed, scene.name)


def test_every_dataset_and_figure_has_its_scene():
    names = sorted(load_scene(path).name for path in SCENE_FILES)
    assert names == sorted(path.stem for path in SCENE_FILES)  # "a-b" < "a.toml" as paths
    assert sorted(path.stem for path in PEAKS.glob("*.csv")) == names
    assert sorted(path.stem for path in FIGURES.glob("*.png")) == names


# --------------------------------------------------------------------------- command line


def test_synth_command_writes_the_peaks(tmp_path, interacting, capsys):
    out = tmp_path / "peaks.csv"
    assert main(["synth", str(INTERACTING), "--out", str(out)]) == 0
    assert out.read_text(encoding="utf-8") == format_peaks(synthesize(interacting))
    assert main(["synth", str(INTERACTING), "--out", str(out), "--seed", "9"]) == 0
    assert read_peaks(out) == synthesize(interacting, seed=9)
    assert capsys.readouterr().err == ""


def test_synth_command_bad_input_exits_2(tmp_path, capsys):
    text = INTERACTING.read_text(encoding="utf-8").replace(
        "seed = 1", "seed = 1\ndrop_fraction = 1.0")
    bad = tmp_path / "bad.toml"
    bad.write_text(text, encoding="utf-8")
    assert main(["synth", str(bad), "--out", str(tmp_path / "p.csv")]) == 2
    err = capsys.readouterr().err
    assert "bad.toml: measurement.drop_fraction = 1.0: must lie in [0, 1)" in err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "p.csv").exists()


def test_synth_command_rejects_negative_seed(tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        main(["synth", str(INTERACTING), "--out", str(tmp_path / "p.csv"), "--seed", "-1"])
    assert info.value.code == 2


def test_synth_all(tmp_path, capsys):
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    for name in ("silica-isolated", "steel-beads-mm"):
        shutil.copy(SCENES / f"{name}.toml", scenes)
    peaks_dir, figures_dir = tmp_path / "peaks", tmp_path / "figures"
    assert main(["synth-all", "--scenes", str(scenes), "--peaks-dir", str(peaks_dir),
                 "--figures-dir", str(figures_dir), "--direct"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("silica-isolated: ")
    assert "peaks (direct from the branches) -> " in out
    for name in ("silica-isolated", "steel-beads-mm"):
        expected = format_peaks(synthesize(load_scene(SCENES / f"{name}.toml")))
        assert (peaks_dir / f"{name}.csv").read_text(encoding="utf-8") == expected
        assert (figures_dir / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_synth_all_refuses_two_scenes_of_one_name(tmp_path, capsys):
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    shutil.copy(INTERACTING, scenes / "a.toml")
    shutil.copy(INTERACTING, scenes / "b.toml")
    assert main(["synth-all", "--scenes", str(scenes), "--peaks-dir", str(tmp_path / "p"),
                 "--no-figures"]) == 2
    assert ("b.toml: name = 'silica-interacting' gives the file name 'silica-interacting' of"
            in capsys.readouterr().err)


def test_synth_all_without_scenes_exits_2(tmp_path, capsys):
    assert main(["synth-all", "--scenes", str(tmp_path / "none"), "--no-figures"]) == 2
    assert "no such directory" in capsys.readouterr().err


# --------------------------------------------------------------------------- truth lines

REALISTIC = ROOT / "data_synthetic" / "realistic" / "scenes"


def test_truth_records_the_spread_and_the_substrate_of_an_off_nominal_scene():
    """The off-nominal scene's truths: its [substrate] (E x 1.005^2 of the handbook's silica,
    so both speeds 0.5 % up) against the speeds written out from E, nu, rho, and the spread
    of [contact]."""
    scene = load_scene(REALISTIC / "silica-substrate-off-nominal.toml")
    truth = true_parameters(scene)
    E, nu, rho = 73.731825e9, 0.17, 2200.0
    c_T = math.sqrt(E / (2 * (1 + nu) * rho))
    c_L = math.sqrt(E * (1 - nu) / ((1 + nu) * (1 - 2 * nu) * rho))
    assert_allclose([truth["substrate_c_L_m_per_s"], truth["substrate_c_T_m_per_s"]],
                    [c_L, c_T], rtol=1e-12)
    assert_allclose([c_L, c_T], [1.005 * 5972.06, 1.005 * 3765.67], rtol=2e-6)  # the nominal
    assert truth["stiffness_spread"] == 0.07
    assert not any(key.startswith("film_") for key in truth)            # a bare half-space


def test_truth_of_a_diameter_spread_is_the_equivalent_stiffness_spread_and_films_are_listed(
        tmp_path):
    text = (REALISTIC / "silica-isolated-spread.toml").read_text()
    text = text.replace("stiffness_spread = 0.07", "stiffness_spread = 0.03")
    text = text.replace("poisson_ratio = 0.17\n\n[substrate]",
                        "poisson_ratio = 0.17\ndiameter_spread = 0.02\n\n[substrate]", 1)
    path = tmp_path / "spread.toml"
    path.write_text(text)
    truth = true_parameters(load_scene(path))
    assert_allclose(truth["stiffness_spread"], math.hypot(0.03, 7 / 3 * 0.02), rtol=1e-12)
    assert "substrate_c_T_m_per_s" not in truth                # no [fit] nuisance table

    # A film, and one film table: every substrate and film truth is written.
    film = ("[[substrate.layers]]\nthickness_m = 2e-7\ndensity_kg_m3 = 2700.0\n"
            "youngs_modulus_Pa = 70e9\npoisson_ratio = 0.35\n\n[monolayer]")
    text = (SCENES / "silica-isolated.toml").read_text().replace("[monolayer]", film, 1)
    path.write_text(text + "\n[fit.film_1_thickness_m]\n")
    truth = true_parameters(load_scene(path))
    mu = 70e9 / (2 * 1.35)
    assert_allclose([truth["film_1_thickness_m"], truth["film_1_c_T_m_per_s"]],
                    [2e-7, math.sqrt(mu / 2700.0)], rtol=1e-12)
    assert_allclose(truth["substrate_c_T_m_per_s"], math.sqrt(73e9 / (2 * 1.17 * 2200.0)),
                    rtol=1e-12)
    assert "stiffness_spread" not in truth


def test_new_truth_keys_round_trip_and_old_files_read(tmp_path):
    scene = load_scene(REALISTIC / "silica-substrate-off-nominal.toml")
    peaks = synthesize(measured(load_scene(SCENES / "silica-isolated.toml")))
    peaks = replace(peaks, truth=true_parameters(scene))
    text = format_peaks(peaks)
    assert "# truth: substrate_c_T_m_per_s = " in text
    assert "# truth: stiffness_spread = 0.07\n" in text
    path = tmp_path / "p.csv"
    path.write_text(text)
    assert dict(read_peaks(path).truth) == true_parameters(scene)
    # A file of the older truth lines (the springs only) reads as it did.
    old = "\n".join(line for line in text.splitlines()
                    if not line.startswith(("# truth: substrate", "# truth: stiffness_spread")))
    path.write_text(old + "\n")
    assert set(read_peaks(path).truth) == {"K_N_N_per_m", "K_S_N_per_m", "G_N_N_per_m",
                                           "G_S_N_per_m", "work_of_adhesion_J_m2"}
