"""The shipped benchmark scenes in their groups (``ideal``: data_synthetic/scenes,
``realistic``: data_synthetic/realistic/scenes), each with its dataset, and the physics each
realistic scene states, checked against closed forms written out here."""
import math

import pytest
from numpy.testing import assert_allclose

from helpers.paths import ROOT
from monofit import InputError, load_scene, read_peaks
from monofit.formats.benchmarks import (
    BENCHMARK_GROUPS,
    PEAKS_DIR,
    SCENES_DIR,
    benchmark_files,
    benchmark_group,
    benchmark_names,
    group_dirs,
)
from monofit.studies.lab_traces import lab_settings, walkoff_width

REALISTIC = ROOT / "data_synthetic" / "realistic"
REALISTIC_SCENES = sorted((REALISTIC / "scenes").glob("*.toml"))
EXPECTED_REALISTIC = {"silica-isolated-spread", "silica-substrate-off-nominal",
                      "silica-weak-sphere-springs", "polystyrene-on-aluminium-glass-240MHz"}


def _speeds(material):
    """(c_L, c_T) in m/s of an isotropic solid from E, nu, rho (closed form)."""
    E, nu, rho = material.youngs_modulus, material.poisson_ratio, material.density
    return (math.sqrt(E * (1 - nu) / (rho * (1 + nu) * (1 - 2 * nu))),
            math.sqrt(E / (2 * rho * (1 + nu))))


def test_groups_are_their_folders_and_the_names_are_unique():
    assert tuple(BENCHMARK_GROUPS) == ("ideal", "realistic")
    assert group_dirs("ideal") == (SCENES_DIR, PEAKS_DIR)
    assert group_dirs("realistic") == (REALISTIC.relative_to(ROOT) / "scenes",
                                       REALISTIC.relative_to(ROOT) / "peaks")
    ideal, realistic = benchmark_names("ideal"), benchmark_names("realistic")
    assert benchmark_names() == ideal            # the default: the ideal group, as before
    assert ideal == tuple(sorted(p.stem for p in (ROOT / SCENES_DIR).glob("*.toml")))
    assert set(realistic) == EXPECTED_REALISTIC
    assert not set(ideal) & set(realistic)
    assert benchmark_names(None) == tuple(sorted(ideal + realistic))
    with pytest.raises(ValueError, match="`group` must be one of"):
        benchmark_names("real")
    with pytest.raises(ValueError, match="`group` must be one of"):
        group_dirs("lab")


@pytest.mark.parametrize("name", sorted(EXPECTED_REALISTIC) + ["silica-isolated"])
def test_a_scene_of_either_group_is_found_by_name_with_its_dataset(name):
    scene_file, peaks_file = benchmark_files(name)
    group = "ideal" if name == "silica-isolated" else "realistic"
    assert benchmark_group(name) == group
    folder = ROOT / "data_synthetic" / BENCHMARK_GROUPS[group]
    assert (scene_file, peaks_file) == (folder / "scenes" / f"{name}.toml",
                                        folder / "peaks" / f"{name}.csv")
    assert peaks_file.is_file(), f"{name}: no dataset (monofit synth-all --scenes ...)"
    peaks = read_peaks(peaks_file)
    assert peaks.scene == load_scene(scene_file).name == name
    assert len(peaks) >= 8


def test_an_unknown_name_is_an_input_error_naming_both_groups():
    with pytest.raises(InputError, match="no benchmark scene named 'silica' .*"
                                         "silica-isolated-spread.*silica-vertical"):
        benchmark_files("silica")


def test_every_realistic_scene_has_its_dataset_and_nothing_else_is_there():
    assert {p.stem for p in REALISTIC_SCENES} == EXPECTED_REALISTIC
    assert {p.stem for p in (REALISTIC / "peaks").glob("*.csv")} == EXPECTED_REALISTIC


@pytest.mark.parametrize("path", REALISTIC_SCENES, ids=[p.stem for p in REALISTIC_SCENES])
def test_a_realistic_scene_is_measured_as_a_lab_measures_and_its_dataset_through_traces(path):
    from monofit.studies.synth_traces import made_through_traces

    scene = load_scene(path)
    first = path.read_text(encoding="utf-8").splitlines()[0]
    assert first.startswith("# description: ") and len(first) > 40
    assert scene.measurement.realism == "lab" and scene.measurement.dataset == "traces"
    lab = lab_settings(scene)
    assert lab is not None
    # every grating period inside the walk-off bound of the lab spots (q w >= 24)
    w = walkoff_width(lab.pump_radius_m, lab.probe_radius_m)
    assert min(scene.measurement.k_rad_per_m) * w >= 24
    # the loss or the spread that gives the lines their widths
    assert scene.monolayer.loss_factor > 0
    peaks = read_peaks(path.parent.parent / "peaks" / f"{scene.name}.csv")
    assert made_through_traces(peaks) and peaks.fwhm_Hz is not None
    assert peaks.seed == scene.measurement.seed


def test_the_spread_scene_gives_sphere_lines_of_q_about_10():
    """A lognormal spread s_K of K gives a Gaussian line of sd s_K / 2 in ln f (f ~ K^1/2),
    FWHM 2 sqrt(2 ln 2) s_K / 2 of f; the loss factor eta a Lorentzian of FWHM eta f
    (omega^2 ~ K (1 + i eta)). Their Voigt FWHM (Olivero and Longbothum, 0.02 %)."""
    spread = [scene for scene in map(load_scene, REALISTIC_SCENES)
              if scene.monolayer.stiffness_spread > 0]
    assert "silica-isolated-spread" in [scene.name for scene in spread]
    for scene in spread:
        name = scene.name
        s_K, eta = scene.monolayer.stiffness_spread, scene.monolayer.loss_factor
        gauss = 2 * math.sqrt(2 * math.log(2)) * s_K / 2
        voigt = 0.5346 * eta + math.sqrt(0.2166 * eta**2 + gauss**2)
        assert 8 <= 1 / voigt <= 12, (name, 1 / voigt)


def test_the_off_nominal_scene_is_the_spread_scene_on_a_substrate_half_a_percent_fast():
    truth = load_scene(benchmark_files("silica-substrate-off-nominal")[0])
    reference = load_scene(benchmark_files("silica-isolated-spread")[0])
    nominal = _speeds(reference.monolayer.substrate)   # the handbook's fused silica
    true = _speeds(truth.monolayer.substrate)
    assert_allclose(true, [1.005 * c for c in nominal], rtol=1e-9)
    assert truth.monolayer.substrate.poisson_ratio == reference.monolayer.substrate.poisson_ratio
    for key, c in zip(("substrate_c_L_m_per_s", "substrate_c_T_m_per_s"), nominal):
        config = truth.fit.parameters[key]
        assert config.prior.kind == "normal" and not config.fixed
        assert_allclose([config.value, config.prior.loc], [c, c], rtol=2e-6, err_msg=key)
        assert_allclose(config.prior.scale, 0.003 * c, rtol=1e-3, err_msg=key)
    # the same sample otherwise: spheres, contacts (one work of adhesion: on the stiffer
    # substrate DMT's springs are 0.33 % stiffer) and measurement
    assert truth.contact == reference.contact
    assert_allclose(truth.monolayer.K_N / reference.monolayer.K_N, 1.0033, atol=1e-4)
    for field in ("sphere", "stiffness_spread", "loss_factor", "area_per_sphere"):
        assert getattr(truth.monolayer, field) == getattr(reference.monolayer, field), field
    assert_allclose(truth.measurement.k_rad_per_m, reference.measurement.k_rad_per_m, rtol=0)


def test_the_weak_sphere_springs_are_not_dmt():
    """G/K = 0.1 and K_S/K_N = G_S/G_N = 0.6, against Mindlin's no-slip ratio
    4 G*/E* = 2 (1 - nu) / (2 - nu) for two bodies of one material."""
    scene = load_scene(benchmark_files("silica-weak-sphere-springs")[0])
    m = scene.monolayer
    nu = m.sphere.poisson_ratio
    assert not m.is_isolated
    mindlin = 2 * (1 - nu) / (2 - nu)
    assert_allclose(mindlin, 0.9071038251366119, rtol=1e-12)   # silica, nu = 0.17
    assert_allclose([m.G_N / m.K_N, m.G_S / m.K_S], [0.1, 0.1], rtol=1e-3)
    assert_allclose([m.K_S / m.K_N, m.G_S / m.G_N], [0.6, 0.6], rtol=1e-3)
    assert m.stiffness_spread == 0 and m.loss_factor > 0   # touching spheres: loss only
    assert scene.fit is None                         # "auto": the comparison must find them


def test_the_aluminium_glass_variant_resonates_near_240_mhz():
    """f_N = sqrt(K_N / m) / 2 pi, m = rho pi D^3 / 6 (the sphere on a rigid base); K_S/K_N
    Mindlin's 4 G*/E* for polystyrene on aluminium, 1/E* = sum (1 - nu^2)/E,
    1/G* = sum (2 - nu)/G."""
    from monofit.models import resonances

    scene = load_scene(benchmark_files("polystyrene-on-aluminium-glass-240MHz")[0])
    m = scene.monolayer
    mass = m.sphere.density * math.pi * m.diameter**3 / 6
    f_N = math.sqrt(m.K_N / mass) / (2 * math.pi)
    assert abs(f_N - 240e6) < 0.5e6
    assert_allclose(resonances(m)["f_N_Hz"], f_N, rtol=1e-9)
    sphere, film = m.sphere, m.layers[0].material
    e_star = 1 / sum((1 - b.poisson_ratio**2) / b.youngs_modulus for b in (sphere, film))
    g_star = 1 / sum((2 - b.poisson_ratio) * 2 * (1 + b.poisson_ratio) / b.youngs_modulus
                     for b in (sphere, film))
    assert_allclose(m.K_S / m.K_N, 4 * g_star / e_star, rtol=1e-4)
    assert scene.contact["work_of_adhesion_J_m2"] is None   # the springs given directly
    assert scene.fit.parameterisation == "stiffness"
    assert scene.probe.visibility == "substrate"


def test_the_docs_table_lists_every_realistic_scene_with_its_peak_count():
    rows = {}
    page = (ROOT / "docs" / "benchmarks-realistic.md").read_text(encoding="utf-8")
    for line in page.splitlines():
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        if len(cells) == 3 and cells[0].startswith("`") and cells[1].isdigit():
            rows[cells[0].strip("`")] = int(cells[1])
    assert rows == {name: len(read_peaks(benchmark_files(name)[1]))
                    for name in EXPECTED_REALISTIC}
