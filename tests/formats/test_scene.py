"""Scene files: loading, strict validation, stiffness overrides, measurement wavenumbers."""
import copy
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from helpers.paths import ROOT
from monofit import InputError, Scene, load_scene
from monofit.formats.parameters import MODEL_NAMES
from monofit.formats.scene import Probe
from monofit.models import Material, Monolayer, resonances
from monofit.models.contact import effective_modulus, effective_shear_modulus

SCENES = ROOT / "data_synthetic" / "scenes"

BASE = {
    "name": "test-scene",
    "sphere": {
        "diameter_m": 1.08e-6,
        "density_kg_m3": 2200.0,
        "youngs_modulus_Pa": 73e9,
        "poisson_ratio": 0.17,
    },
    "substrate": {"density_kg_m3": 2200.0, "youngs_modulus_Pa": 73e9, "poisson_ratio": 0.17},
    "monolayer": {"packing": "square", "interacting": True},
    "contact": {"work_of_adhesion_J_m2": 0.063},
    "model": {"name": "auto"},
    "measurement": {"wavelengths_m": [4e-6, 5e-6, 6e-6], "sigma_Hz": 0.5e6, "seed": 1},
}
SILICA = Material(2200.0, 73e9, 0.17)


def toml_value(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (int, float)):
        return repr(value)  # inf, -inf and nan are TOML literals too
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(item) for item in value) + "]"
    raise TypeError(value)


def toml_text(scene):
    """A TOML document for a nested dict of at most one level of tables."""
    lines = [f"{key} = {toml_value(value)}" for key, value in scene.items()
             if not isinstance(value, dict)]
    for table, content in scene.items():
        if isinstance(content, dict):
            lines.append(f"[{table}]")
            lines += [f"{key} = {toml_value(value)}" for key, value in content.items()]
    return "\n".join(lines) + "\n"


def write_scene(tmp_path, scene, filename="scene.toml"):
    path = tmp_path / filename
    path.write_text(toml_text(scene), encoding="utf-8")
    return path


def edited(*edits):
    """BASE with edits applied: ("a.b", value) sets a key, ("a.b", DELETE) removes it."""
    scene = copy.deepcopy(BASE)
    for dotted, value in edits:
        *tables, key = dotted.split(".")
        target = scene
        for table in tables:
            target = target.setdefault(table, {})
        if value is DELETE:
            del target[key]
        else:
            target[key] = value
    return scene


DELETE = object()
MISSING = object()  # the expected message says "missing" instead of quoting a value


def test_valid_scene_loads(tmp_path):
    scene = load_scene(write_scene(tmp_path, BASE))
    assert isinstance(scene, Scene)
    assert scene.name == "test-scene"
    assert scene.path == tmp_path / "scene.toml"
    assert scene.model == "auto"
    expected = Monolayer.from_adhesion(SILICA, SILICA, 1.08e-6, 0.063, interacting=True)
    assert scene.monolayer == expected
    assert scene.contact == {"work_of_adhesion_J_m2": 0.063,
                             "sphere_work_of_adhesion_J_m2": 0.063}
    assert scene.measurement.sigma_Hz == 0.5e6
    assert scene.measurement.seed == 1


def test_optional_tables_and_integer_numbers(tmp_path):
    scene_dict = edited(("model", DELETE), ("measurement", DELETE),
                        ("sphere.density_kg_m3", 2200), ("substrate.poisson_ratio", 0))
    scene = load_scene(write_scene(tmp_path, scene_dict))
    assert scene.model == "auto"
    assert scene.measurement is None
    assert scene.monolayer.sphere.density == 2200.0
    assert isinstance(scene.monolayer.sphere.density, float)
    assert scene.monolayer.substrate.poisson_ratio == 0.0


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_every_model_name_is_accepted(tmp_path, name):
    assert load_scene(write_scene(tmp_path, edited(("model.name", name)))).model == name


@pytest.mark.parametrize("filename", ["silica-isolated.toml", "silica-interacting.toml"])
def test_benchmark_scenes_load(filename):
    scene = load_scene(SCENES / filename)
    assert scene.name == filename.removesuffix(".toml")
    assert scene.monolayer.is_isolated == (filename == "silica-isolated.toml")
    assert 10 <= len(scene.measurement.k_rad_per_m) <= 14
    assert_allclose(scene.monolayer.K_N, 992.7, atol=0.1)


BAD = [
    # physics
    ("sphere.diameter_m", 0.0),
    ("sphere.diameter_m", -1.08e-6),
    ("sphere.diameter_m", math.nan),
    ("sphere.diameter_m", math.inf),
    ("sphere.density_kg_m3", 0.0),
    ("sphere.density_kg_m3", -2200.0),
    ("sphere.youngs_modulus_Pa", 0.0),
    ("sphere.youngs_modulus_Pa", -73e9),
    ("sphere.poisson_ratio", 0.5),
    ("sphere.poisson_ratio", -1.0),
    ("sphere.poisson_ratio", 0.7),
    ("sphere.poisson_ratio", math.nan),
    ("substrate.density_kg_m3", 0.0),
    ("substrate.youngs_modulus_Pa", -math.inf),
    ("substrate.poisson_ratio", 0.5),
    ("substrate.poisson_ratio", -1.5),
    ("monolayer.area_per_sphere_m2", 0.0),
    ("monolayer.area_per_sphere_m2", -1e-12),
    ("contact.work_of_adhesion_J_m2", -0.063),
    ("contact.work_of_adhesion_J_m2", 0.0),
    ("contact.work_of_adhesion_J_m2", math.inf),
    ("contact.sphere_work_of_adhesion_J_m2", -0.01),
    ("contact.K_N_N_per_m", -1.0),
    ("contact.K_N_N_per_m", 0.0),
    ("contact.K_S_N_per_m", -1.0),
    ("contact.G_N_N_per_m", -1.0),
    ("contact.G_S_N_per_m", -1.0),
    ("contact.G_S_N_per_m", math.nan),
    ("measurement.sigma_Hz", 0.0),
    ("measurement.sigma_Hz", -0.5e6),
    ("measurement.seed", -1),
    # wrong type
    ("name", 5),
    ("name", ""),
    ("sphere.diameter_m", "1.08e-6"),
    ("sphere.density_kg_m3", True),
    ("substrate.youngs_modulus_Pa", [73e9]),
    ("monolayer.interacting", 1),
    ("monolayer.interacting", "yes"),
    ("monolayer.packing", 4),
    ("model.name", 1),
    ("measurement.seed", 1.5),
    ("measurement.seed", True),
    ("measurement.wavelengths_m", 4e-6),
    ("measurement.wavelengths_m", "4e-6"),
    ("sphere", 1.0),
    ("measurement", "none"),
    # unknown names
    ("monolayer.packing", "triangle"),
    ("model.name", "elastic"),
    ("model.name", "Auto"),
    ("colour", "red"),
    ("sphere.poison_ratio", 0.17),
    ("sphere.colour", "red"),
    ("substrate.diameter_m", 1e-3),
    ("monolayer.lattice", "square"),
    ("contact.K_X_N_per_m", 1.0),
    ("model.choice", "auto"),
    ("measurement.wavelength_m", [4e-6]),
    # measurement arrays
    ("measurement.wavelengths_m", []),
    ("measurement.wavelengths_m[1]", -5e-6),
    ("measurement.wavelengths_m[0]", 0.0),
    ("measurement.wavelengths_m[2]", math.inf),
    ("measurement.wavelengths_m[1]", "5e-6"),
]


def _bad_scene(key, value):
    """BASE with `key` set to `value`; `name[i]` sets element i of an array."""
    if key.endswith("]"):
        dotted, index = key[:-1].split("[")
        scene = copy.deepcopy(BASE)
        table, name = dotted.split(".")
        scene[table][name][int(index)] = value
        return scene
    return edited((key, value))


@pytest.mark.parametrize(("key", "value"), BAD, ids=[f"{k}={v!r}" for k, v in BAD])
def test_bad_value_names_file_key_and_value(tmp_path, key, value):
    path = write_scene(tmp_path, _bad_scene(key, value), filename="bad-scene.toml")
    with pytest.raises(InputError) as info:
        load_scene(path)
    message = str(info.value)
    assert "bad-scene.toml" in message
    assert key in message
    assert repr(value) in message
    assert "\n" not in message


def test_unknown_table_names_file_table_and_content(tmp_path):
    path = write_scene(tmp_path, edited(("extra.a", 1)), filename="bad-scene.toml")
    with pytest.raises(InputError, match=r"bad-scene\.toml: extra = \{'a': 1\}: unknown key"):
        load_scene(path)


MISSING_CASES = [
    ("name",),
    ("sphere",),
    ("sphere.diameter_m",),
    ("sphere.density_kg_m3",),
    ("sphere.youngs_modulus_Pa",),
    ("sphere.poisson_ratio",),
    ("substrate",),
    ("substrate.density_kg_m3",),
    ("substrate.poisson_ratio",),
    ("monolayer",),
    ("monolayer.packing",),
    ("monolayer.interacting",),
    ("contact",),
    ("measurement.sigma_Hz",),
]


@pytest.mark.parametrize(("key",), MISSING_CASES, ids=[k for (k,) in MISSING_CASES])
def test_missing_key_names_file_and_key(tmp_path, key):
    path = write_scene(tmp_path, edited((key, DELETE)), filename="short-scene.toml")
    with pytest.raises(InputError, match="missing") as info:
        load_scene(path)
    assert "short-scene.toml" in str(info.value)
    assert key in str(info.value)


def test_empty_contact_table_needs_adhesion_or_stiffness(tmp_path):
    path = write_scene(tmp_path, edited(("contact.work_of_adhesion_J_m2", DELETE)))
    with pytest.raises(InputError, match=r"contact\.K_N_N_per_m: missing"):
        load_scene(path)


@pytest.mark.parametrize("absent", ["K_N_N_per_m", "K_S_N_per_m", "G_N_N_per_m", "G_S_N_per_m"])
def test_without_adhesion_every_needed_stiffness_is_required(tmp_path, absent):
    springs = {"K_N_N_per_m": 993.0, "K_S_N_per_m": 901.0,
               "G_N_N_per_m": 625.0, "G_S_N_per_m": 567.0}
    del springs[absent]
    scene = edited(("contact", springs))
    with pytest.raises(InputError, match=rf"contact\.{absent}: missing") as info:
        load_scene(write_scene(tmp_path, scene))
    assert "scene.toml" in str(info.value)


def test_without_adhesion_isolated_needs_only_substrate_springs(tmp_path):
    scene = edited(("monolayer.interacting", False),
                   ("contact", {"K_N_N_per_m": 993.0, "K_S_N_per_m": 901.0}))
    monolayer = load_scene(write_scene(tmp_path, scene)).monolayer
    assert (monolayer.K_N, monolayer.K_S, monolayer.G_N, monolayer.G_S) == (993.0, 901.0, 0, 0)


def test_stiffnesses_given_directly(tmp_path):
    springs = {"K_N_N_per_m": 993.0, "K_S_N_per_m": 901.0,
               "G_N_N_per_m": 625.0, "G_S_N_per_m": 567.0}
    scene = load_scene(write_scene(tmp_path, edited(("contact", springs))))
    monolayer = scene.monolayer
    assert (monolayer.K_N, monolayer.K_S, monolayer.G_N, monolayer.G_S) == (
        993.0, 901.0, 625.0, 567.0)
    assert scene.contact == {"work_of_adhesion_J_m2": None,
                             "sphere_work_of_adhesion_J_m2": None, **springs}


@pytest.mark.parametrize(("key", "attribute"), [
    ("K_N_N_per_m", "K_N"), ("K_S_N_per_m", "K_S"), ("G_N_N_per_m", "G_N"),
    ("G_S_N_per_m", "G_S"),
])
def test_override_replaces_only_its_spring(tmp_path, key, attribute):
    scene = load_scene(write_scene(tmp_path, edited((f"contact.{key}", 123.0))))
    derived = Monolayer.from_adhesion(SILICA, SILICA, 1.08e-6, 0.063, interacting=True)
    assert scene.monolayer == derived.with_stiffness(**{attribute: 123.0})
    assert scene.contact[key] == 123.0


def test_sphere_work_of_adhesion_sets_sphere_springs(tmp_path):
    scene = load_scene(write_scene(tmp_path, edited(
        ("contact.sphere_work_of_adhesion_J_m2", 0.02))))
    expected = Monolayer.from_adhesion(SILICA, SILICA, 1.08e-6, 0.063, 0.02)
    assert scene.monolayer == expected
    assert scene.contact["sphere_work_of_adhesion_J_m2"] == 0.02


def test_sphere_work_of_adhesion_alone_is_an_error(tmp_path):
    scene = edited(("contact", {"sphere_work_of_adhesion_J_m2": 0.063,
                                "K_N_N_per_m": 993.0, "K_S_N_per_m": 901.0}))
    with pytest.raises(InputError, match=r"contact\.sphere_work_of_adhesion_J_m2 = 0\.063"):
        load_scene(write_scene(tmp_path, scene))


def test_isolated_spheres_have_no_sphere_springs(tmp_path):
    scene = load_scene(write_scene(tmp_path, edited(("monolayer.interacting", False))))
    assert scene.monolayer.G_N == 0.0 and scene.monolayer.G_S == 0.0
    assert scene.monolayer.K_N == Monolayer.from_adhesion(SILICA, SILICA, 1.08e-6, 0.063).K_N
    assert scene.contact["sphere_work_of_adhesion_J_m2"] is None


@pytest.mark.parametrize("key", ["G_N_N_per_m", "G_S_N_per_m", "sphere_work_of_adhesion_J_m2"])
def test_sphere_contact_with_isolated_spheres_is_contradictory(tmp_path, key):
    scene = edited(("monolayer.interacting", False), (f"contact.{key}", 0.5))
    with pytest.raises(InputError, match=rf"contact\.{key} = 0\.5: contradicts") as info:
        load_scene(write_scene(tmp_path, scene))
    assert "scene.toml" in str(info.value)


def test_hexagonal_area(tmp_path):
    scene = load_scene(write_scene(tmp_path, edited(("monolayer.packing", "hexagonal"))))
    assert_allclose(scene.monolayer.area_per_sphere, math.sqrt(3) / 2 * 1.08e-6**2, rtol=1e-15)
    assert scene.monolayer.packing == "hexagonal"


def test_square_area(tmp_path):
    scene = load_scene(write_scene(tmp_path, BASE))
    assert_allclose(scene.monolayer.area_per_sphere, 1.08e-6**2, rtol=1e-15)


@pytest.mark.parametrize("interacting", [False, True])
def test_area_per_sphere_overrides_packing(tmp_path, interacting):
    scene = load_scene(write_scene(tmp_path, edited(
        ("monolayer.area_per_sphere_m2", 4.7e-12), ("monolayer.interacting", interacting))))
    assert scene.monolayer.area_per_sphere == 4.7e-12


def test_wavelengths_give_k(tmp_path):
    wavelengths = [2e-6, 3.3e-6, 7e-6, 20e-6]
    scene = load_scene(write_scene(tmp_path, edited(("measurement.wavelengths_m", wavelengths))))
    assert_allclose(scene.measurement.k_rad_per_m, 2 * np.pi / np.array(wavelengths), rtol=1e-15)
    assert not scene.measurement.k_rad_per_m.flags.writeable


def test_k_given_directly(tmp_path):
    scene = load_scene(write_scene(tmp_path, edited(
        ("measurement.wavelengths_m", DELETE), ("measurement.k_rad_per_m", [1e6, 2e6]),
        ("measurement.seed", DELETE))))
    assert_allclose(scene.measurement.k_rad_per_m, [1e6, 2e6], rtol=0)
    assert scene.measurement.seed is None


def test_wavelengths_and_k_together_is_an_error(tmp_path):
    path = write_scene(tmp_path, edited(("measurement.k_rad_per_m", [1e6])))
    with pytest.raises(InputError) as info:
        load_scene(path)
    message = str(info.value)
    assert "scene.toml" in message
    assert "measurement.wavelengths_m = [4e-06, 5e-06, 6e-06]" in message
    assert "measurement.k_rad_per_m = [1000000.0]" in message


def test_measurement_needs_wavelengths_or_k(tmp_path):
    path = write_scene(tmp_path, edited(("measurement.wavelengths_m", DELETE)))
    with pytest.raises(InputError, match=r"measurement\.wavelengths_m: missing"):
        load_scene(path)


def test_toml_syntax_error_names_file(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text('name = "x"\n[sphere\ndiameter_m = 1e-6\n', encoding="utf-8")
    with pytest.raises(InputError, match="broken.toml: not valid TOML"):
        load_scene(path)


def test_duplicate_key_is_a_syntax_error(tmp_path):
    path = tmp_path / "twice.toml"
    path.write_text(toml_text(BASE) + 'name = "again"\n', encoding="utf-8")
    with pytest.raises(InputError, match="twice.toml"):
        load_scene(path)


def test_missing_file_is_an_os_error(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_scene(tmp_path / "absent.toml")


def test_input_error_is_a_value_error():
    assert issubclass(InputError, ValueError)


# --------------------------------------------------------------------------- [measurement] keys
# of the synthetic-peaks generator


def test_measurement_defaults(tmp_path):
    scene = load_scene(write_scene(tmp_path, BASE))
    measurement = scene.measurement
    assert scene.probe == Probe("vertical", 0.1) == ("vertical", 0.1)
    assert (scene.probe.detection_threshold, scene.probe.visibility) == (0.1, "vertical")
    assert scene.probe_only is False
    assert measurement.outlier_fraction == 0.0
    assert measurement.outlier_scale_Hz is None
    assert measurement.drop_fraction == 0.0
    assert measurement.write_branch_labels is False
    assert measurement.model is None
    assert measurement.dataset == "traces"
    assert_allclose(measurement.wavelengths_m, [4e-6, 5e-6, 6e-6], rtol=0)
    assert not measurement.wavelengths_m.flags.writeable


def test_measurement_generator_keys(tmp_path):
    scene = load_scene(write_scene(tmp_path, edited(
        ("measurement.detection_threshold", 0.25), ("measurement.visibility", "substrate"),
        ("measurement.outlier_fraction", 0.1), ("measurement.outlier_scale_Hz", 3e7),
        ("measurement.drop_fraction", 0.2), ("measurement.write_branch_labels", True),
        ("measurement.model", "vertical"), ("measurement.wavelengths_m", DELETE),
        ("measurement.k_rad_per_m", [1e6]), ("measurement.dataset", "direct"))))
    measurement = scene.measurement
    assert measurement.dataset == "direct"
    assert (scene.probe.detection_threshold, scene.probe.visibility) == (0.25, "substrate")
    assert scene.visibility == scene.probe
    # the generator's knobs and the probe's settings are apart; the old read says where
    with pytest.raises(AttributeError, match=r"read `Scene.probe.visibility`"):
        measurement.visibility  # noqa: B018
    assert (measurement.outlier_fraction, measurement.outlier_scale_Hz) == (0.1, 3e7)
    assert (measurement.drop_fraction, measurement.write_branch_labels) == (0.2, True)
    assert measurement.model == "vertical"
    assert measurement.wavelengths_m is None


@pytest.mark.parametrize("edge", [
    ("measurement.detection_threshold", 0), ("measurement.detection_threshold", 1),
    ("measurement.outlier_fraction", 1.0), ("measurement.drop_fraction", 0.0),
    ("measurement.visibility", "all"), ("measurement.model", "auto"),
])
def test_measurement_edge_values_are_accepted(tmp_path, edge):
    load_scene(write_scene(tmp_path, edited(edge)))


BAD_MEASUREMENT = [
    ("measurement.detection_threshold", -0.1),
    ("measurement.detection_threshold", 1.5),
    ("measurement.detection_threshold", math.nan),
    ("measurement.detection_threshold", "0.1"),
    ("measurement.visibility", "horizontal"),
    ("measurement.visibility", 1),
    ("measurement.outlier_fraction", -0.1),
    ("measurement.outlier_fraction", 1.1),
    ("measurement.outlier_fraction", True),
    ("measurement.drop_fraction", 1.0),
    ("measurement.drop_fraction", -0.5),
    ("measurement.drop_fraction", math.inf),
    ("measurement.write_branch_labels", "yes"),
    ("measurement.write_branch_labels", 1),
    ("measurement.model", "elastic"),
    ("measurement.model", 3),
    ("measurement.dataset", "peaks"),
    ("measurement.dataset", True),
    ("measurement.noise_Hz", 1e6),
]


@pytest.mark.parametrize(("key", "value"), BAD_MEASUREMENT,
                         ids=[f"{k}={v!r}" for k, v in BAD_MEASUREMENT])
def test_bad_measurement_value_names_file_key_and_value(tmp_path, key, value):
    path = write_scene(tmp_path, edited((key, value)), filename="bad-scene.toml")
    with pytest.raises(InputError) as info:
        load_scene(path)
    message = str(info.value)
    assert "bad-scene.toml" in message and key in message and repr(value) in message
    assert "\n" not in message


@pytest.mark.parametrize("scale", [0.0, -1e6, math.nan])
def test_bad_outlier_scale(tmp_path, scale):
    path = write_scene(tmp_path, edited(("measurement.outlier_fraction", 0.1),
                                        ("measurement.outlier_scale_Hz", scale)))
    with pytest.raises(InputError, match=rf"measurement\.outlier_scale_Hz = {scale!r}"):
        load_scene(path)


def test_outlier_scale_without_outliers_is_an_error(tmp_path):
    path = write_scene(tmp_path, edited(("measurement.outlier_scale_Hz", 1e7)))
    with pytest.raises(InputError, match=r"measurement\.outlier_scale_Hz = 10000000\.0: has no "
                                         r"effect unless measurement\.outlier_fraction > 0"):
        load_scene(path)


def test_integer_beyond_float_range_is_an_input_error(tmp_path):
    path = tmp_path / "big.toml"
    path.write_text(toml_text(BASE).replace("diameter_m = 1.08e-06", "diameter_m = 1" + "0" * 400),
                    encoding="utf-8")
    with pytest.raises(InputError, match=r"sphere\.diameter_m = 10+: must be finite"):
        load_scene(path)
    path.write_text(toml_text(BASE).replace("diameter_m = 1.08e-06", "diameter_m = 1" + "0" * 5000),
                    encoding="utf-8")
    with pytest.raises(InputError, match="big.toml: not valid TOML"):
        load_scene(path)


# --------------------------------------------------------------------------- benchmark scenes

BENCHMARKS = sorted(SCENES.glob("*.toml"))
EXPECTED_BENCHMARKS = {
    "silica-isolated", "silica-interacting", "silica-hexagonal", "silica-vertical",
    "polystyrene-on-aluminium", "weak-coupling", "sparse-noisy", "steel-beads-mm",
    "polystyrene-on-aluminium-glass", "silica-leaky",
}


def test_every_benchmark_scene_is_there():
    assert {path.stem for path in BENCHMARKS} == EXPECTED_BENCHMARKS


@pytest.mark.parametrize("path", BENCHMARKS, ids=[p.stem for p in BENCHMARKS])
def test_benchmark_scene_loads_and_describes_itself(path):
    scene = load_scene(path)
    assert scene.name == path.stem
    first = path.read_text(encoding="utf-8").splitlines()[0]
    assert first.startswith("# description: ") and len(first) > 40
    assert 8 <= len(scene.measurement.k_rad_per_m) <= 20  # grating periods
    assert scene.measurement.seed is not None


def test_vertical_scene_samples_only_the_vertical_crossing():
    scene = load_scene(SCENES / "silica-vertical.toml")
    r = resonances(scene.monolayer)
    k_n = 2 * math.pi * r["f_N_Hz"] / r["c_R_m_per_s"]
    k_rh = 2 * math.pi * r["f_RH_Hz"] / r["c_R_m_per_s"]
    k = scene.measurement.k_rad_per_m
    assert k.max() < 0.5 * (k_n + k_rh)
    assert k.min() < k_n < k.max()  # both sides of the omega_N crossing


def test_weak_coupling_scene_is_sparse():
    scene = load_scene(SCENES / "weak-coupling.toml")
    assert_allclose(scene.monolayer.area_per_sphere, 1000 * scene.monolayer.diameter**2,
                    rtol=1e-12)
    assert scene.monolayer.is_isolated


def test_polymer_on_metal_scene_has_unlike_materials():
    scene = load_scene(SCENES / "polystyrene-on-aluminium.toml")
    assert scene.monolayer.sphere != scene.monolayer.substrate
    assert scene.contact["sphere_work_of_adhesion_J_m2"] != scene.contact["work_of_adhesion_J_m2"]
    assert not scene.monolayer.is_isolated


def test_steel_beads_stiffness_is_hertz_under_gravity():
    """K_N = 2 E* a, K_S = 8 G* a with a = (3 R m g / (4 E*))^(1/3), the Hertz contact under
    the bead's weight, from the scene's own materials."""
    scene = load_scene(SCENES / "steel-beads-mm.toml")
    mono = scene.monolayer
    e_star = effective_modulus(mono.sphere, mono.substrate)
    g_star = effective_shear_modulus(mono.sphere, mono.substrate)
    a = (3 * mono.radius * mono.mass * 9.80665 / (4 * e_star)) ** (1 / 3)
    assert_allclose(mono.K_N, 2 * e_star * a, rtol=1e-14)
    assert_allclose(mono.K_S, 8 * g_star * a, rtol=1e-14)
    assert scene.contact["work_of_adhesion_J_m2"] is None
    assert 5e3 < resonances(mono)["f_N_Hz"] < 1e5  # kHz


# --------------------------------------------------------------------------- fuzzing

_FUZZ = settings(max_examples=200, deadline=None,
                 suppress_health_check=[HealthCheck.function_scoped_fixture])
_PATHS = [f"{table}.{key}" for table, content in BASE.items() if isinstance(content, dict)
          for key in content] + ["name", "sphere", "measurement", "extra.key",
                                 "contact.K_N_N_per_m", "contact.G_S_N_per_m",
                                 "monolayer.area_per_sphere_m2", "measurement.k_rad_per_m",
                                 "measurement.outlier_scale_Hz", "measurement.drop_fraction"]
_VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**30), 10**30),
    st.booleans(),
    st.text(max_size=8),
    st.sampled_from(["square", "hexagonal", "auto", "vertical", "all", 0.0, 0.5, 1.0, -1.0]),
    st.lists(st.floats(-1e-3, 1e-3) | st.integers(-3, 3), max_size=3),
)


@_FUZZ
@given(edits=st.lists(st.tuples(st.sampled_from(_PATHS), _VALUES | st.just(DELETE)),
                      max_size=4))
def test_fuzz_scene_edits_load_or_raise_input_error(tmp_path, edits):
    scene = copy.deepcopy(BASE)
    for dotted, value in edits:
        parts = dotted.split(".")
        target = scene
        for table in parts[:-1]:
            if not isinstance(target.get(table, {}), dict):
                break
            target = target.setdefault(table, {})
        else:
            if value is DELETE:
                target.pop(parts[-1], None)
            else:
                target[parts[-1]] = value
    path = tmp_path / "fuzz.toml"
    path.write_text(toml_text(scene), encoding="utf-8")
    try:
        load_scene(path)
    except InputError:
        pass


@_FUZZ
@given(text=st.text(max_size=300) | st.builds(
    lambda head, tail: head + tail, st.just(toml_text(BASE)), st.text(max_size=40)))
def test_fuzz_scene_text_loads_or_raises_input_error(tmp_path, text):
    path = tmp_path / "fuzz.toml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    try:
        load_scene(path)
    except InputError:
        pass


LAYERED = """
name = "coated"
[sphere]
diameter_m = 1.0e-6
density_kg_m3 = 1050.0
youngs_modulus_Pa = 3.5e9
poisson_ratio = 0.34
[substrate]
density_kg_m3 = 2200.0
youngs_modulus_Pa = 73e9
poisson_ratio = 0.17
[[substrate.layers]]
thickness_m = 100e-9
density_kg_m3 = 2700.0
youngs_modulus_Pa = 70e9
poisson_ratio = 0.35
[monolayer]
packing = "square"
interacting = false
[contact]
work_of_adhesion_J_m2 = 0.05
loss_factor = 0.01
"""


def test_layers_and_loss_factor(tmp_path):
    from monofit.models import Layer

    path = tmp_path / "coated.toml"
    path.write_text(LAYERED, encoding="utf-8")
    scene = load_scene(path)
    aluminium = Material(2700.0, 70e9, 0.35)
    assert scene.monolayer.layers == (Layer(100e-9, aluminium),)
    assert scene.monolayer.loss_factor == 0.01
    # the springs are those of a contact with the top layer, not with the half-space
    expected = Monolayer.from_adhesion(Material(1050.0, 3.5e9, 0.34), Material(2200.0, 73e9, 0.17),
                                       1.0e-6, 0.05, interacting=False,
                                       layers=((100e-9, aluminium),))
    assert scene.monolayer.K_N == pytest.approx(expected.K_N, rel=1e-15)
    film = ("[[substrate.layers]]\nthickness_m = 100e-9\n"
            "density_kg_m3 = 2700.0\nyoungs_modulus_Pa = 70e9\npoisson_ratio = 0.35\n")
    bare = load_scene(_write(tmp_path, LAYERED.replace(film, "")))
    assert bare.monolayer.layers == ()
    assert bare.monolayer.K_N != pytest.approx(scene.monolayer.K_N, rel=1e-3)


def _write(tmp_path, text):
    path = tmp_path / "scene.toml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("change, message", [
    (("thickness_m = 100e-9", "thickness_m = -1e-9"), "substrate.layers[0].thickness_m = -1e-09"),
    (("thickness_m = 100e-9", "thickness = 1e-7"), "substrate.layers[0].thickness"),
    (("poisson_ratio = 0.35", "poisson_ratio = 0.6"), "substrate.layers[0].poisson_ratio = 0.6"),
    (("loss_factor = 0.01", "loss_factor = -0.1"), "contact.loss_factor = -0.1"),
])
def test_bad_layers_and_loss_factor_name_the_key(tmp_path, change, message):
    with pytest.raises(InputError) as error:
        load_scene(_write(tmp_path, LAYERED.replace(*change)))
    assert message in str(error.value)


# --------------------------------------------------------------------------- derived quantities
# (extreme values that pass the per-key checks must not crash what follows)


@pytest.mark.parametrize(("key", "value", "says"), [
    ("sphere.youngs_modulus_Pa", 1e308, "c_T = sqrt(E / (2 (1 + nu) rho)) = 1.39e+152 m/s"),
    ("sphere.youngs_modulus_Pa", 1e-308, "shear modulus mu = 4.27350427350427e-309 Pa, formed "
     "from youngs_modulus = 1e-308 Pa, poisson_ratio = 0.17, underflows below the smallest "
     "normal float"),
    ("substrate.youngs_modulus_Pa", 1e-308, "shear modulus mu = "),
    ("substrate.youngs_modulus_Pa", 1e-3, "lies outside the [1, 100000] m/s"),
    ("sphere.density_kg_m3", 1e-300, "shear wave speed c_T = inf m/s"),
    ("substrate.density_kg_m3", 1e300, "c_T = sqrt(E / (2 (1 + nu) rho)) = 1.77e-145 m/s"),
    ("sphere.poisson_ratio", 0.4999999999999, "c_L = c_T sqrt(2 (1 - nu) / (1 - 2 nu))"),
    ("contact.work_of_adhesion_J_m2", 1e308, "F_DMT = 2 pi w R_c = inf N"),
    ("contact.work_of_adhesion_J_m2", 1e-308, "underflows below the smallest normal float"),
    ("contact.K_N_N_per_m", 1e308, "the contact resonance sqrt(K_N / m) / 2 pi = inf Hz"),
    ("contact.G_N_N_per_m", 1e308, "sqrt(G_N / m) / 2 pi = inf Hz"),
    ("sphere.diameter_m", 1e-120, "mass m = rho pi D^3 / 6 = 0"),
    ("sphere.diameter_m", 1e-75, "moment of inertia I = m D^2 / 10 = 0"),
    ("sphere.diameter_m", 1e110, "mass m = rho pi D^3 / 6 = inf"),
    ("measurement.wavelengths_m", [1e308], "k D = 6.79e-314"),
    ("measurement.wavelengths_m", [1e-308], "k = inf rad/m"),
    ("measurement.wavelengths_m", [4e-6, 1e-10], "outside [6.28e-06, 6.28e+03]"),
    ("measurement.k_rad_per_m", [1e300], "k D = 1.08e+294"),
    ("measurement.seed", 10**25, "must be an integer from 0 to 999999999999999999"),
    ("fit.seed", 10**18, "must be an integer from 0 to 999999999999999999"),
])
def test_derived_quantity_out_of_range_names_key_and_value(tmp_path, key, value, says):
    scene = edited((key, value))
    if key == "contact.K_N_N_per_m" or key == "contact.G_N_N_per_m":
        scene["contact"] = {"K_N_N_per_m": 1e3, "K_S_N_per_m": 1e3, "G_N_N_per_m": 1e2,
                            "G_S_N_per_m": 1e2, key.split(".")[1]: value}
    if key == "measurement.k_rad_per_m":
        del scene["measurement"]["wavelengths_m"]
    path = write_scene(tmp_path, scene, filename="extreme.toml")
    with pytest.raises(InputError) as info:
        load_scene(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ")
    shown = repr(value[-1]) if isinstance(value, list) else repr(value)
    assert f"{key}" in message and shown in message, message
    assert says in message, message
    assert "\n" not in message


def test_values_near_the_limits_still_load(tmp_path):
    """The ranges refuse only what no solid or measurement gives: a soft gel substrate,
    tungsten spheres, a grating period of 1e5 diameters all load (on the gel, with an
    adhesion low enough for the contact radius to stay below the sphere's: DMT applies)."""
    scene = edited(("substrate.youngs_modulus_Pa", 1e5), ("substrate.density_kg_m3", 1000.0),
                   ("contact.work_of_adhesion_J_m2", 1e-4),
                   ("substrate.poisson_ratio", 0.49), ("sphere.density_kg_m3", 19300.0),
                   ("sphere.youngs_modulus_Pa", 411e9),
                   ("measurement.wavelengths_m", [1.08e-1, 1.08e-9 * 2]))
    loaded = load_scene(write_scene(tmp_path, scene))
    assert_allclose(loaded.monolayer.substrate.c_T, math.sqrt(1e5 / 2.98 / 1000.0), rtol=1e-12)


def test_byte_order_mark_is_read_as_the_csv_readers_do(tmp_path):
    text = toml_text(BASE)
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + text.encode("utf-8"))
    plain = write_scene(tmp_path, BASE)
    assert load_scene(path).monolayer == load_scene(plain).monolayer
    assert load_scene(path).name == "test-scene"


@pytest.mark.parametrize("name", ["two\nlines", "tab\there", "nul\x00", "sep\u2028"])
def test_name_must_be_one_line(tmp_path, name):
    with pytest.raises(InputError, match=r"name = .*: must be one line of text"):
        load_scene(write_scene(tmp_path, edited(("name", name))))


@pytest.mark.parametrize(("name", "slug"), [
    ("silica-isolated", "silica-isolated"),
    ("../../x", "x"),
    ("/etc/passwd", "etc-passwd"),
    ("run 3/a", "run-3-a"),
    (".hidden", "hidden"),
    ("Glas \u00e9tude", "Glas-\u00e9tude"),
])
def test_scene_slug_is_a_safe_file_name(tmp_path, name, slug):
    scene = load_scene(write_scene(tmp_path, edited(("name", name))))
    assert scene.name == name  # the label is kept as written
    assert scene.slug == slug


# --------------------------------------------------------------------------- packing


def test_packing_is_optional_for_isolated_spheres_with_an_area(tmp_path):
    area = 4.0e-12
    scene = load_scene(write_scene(tmp_path, edited(
        ("monolayer.packing", DELETE), ("monolayer.interacting", False),
        ("monolayer.area_per_sphere_m2", area))))
    assert scene.monolayer.area_per_sphere == area
    assert scene.monolayer.is_isolated
    # the springs and resonances are those of the same spheres with either packing
    square = load_scene(write_scene(tmp_path, edited(
        ("monolayer.interacting", False), ("monolayer.area_per_sphere_m2", area)), "sq.toml"))
    assert resonances(scene.monolayer) == resonances(square.monolayer)


@pytest.mark.parametrize(("edits", "says"), [
    ((("monolayer.interacting", True), ("monolayer.area_per_sphere_m2", 4e-12)),
     "neighbour directions"),
    ((("monolayer.interacting", False),), "isolated spheres need only the area per sphere"),
])
def test_packing_is_required_otherwise(tmp_path, edits, says):
    path = write_scene(tmp_path, edited(("monolayer.packing", DELETE), *edits))
    with pytest.raises(InputError) as info:
        load_scene(path)
    assert f"{path}: monolayer.packing: missing required key" in str(info.value)
    assert says in str(info.value)


def test_a_film_thinner_than_the_contact_radius_warns_on_loading(tmp_path):
    """The springs use the top layer's constants, which fails when the film is thinner than
    the contact radius a = K_N / 2 E* (Eq. springConst, E* of the sphere against the film):
    the loader warns, naming both lengths; a film thicker than a loads silently."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        thick = load_scene(_write(tmp_path, LAYERED))
    sphere, film = Material(1050.0, 3.5e9, 0.34), Material(2700.0, 70e9, 0.35)
    e_star = 1.0 / ((1 - sphere.poisson_ratio ** 2) / sphere.youngs_modulus
                    + (1 - film.poisson_ratio ** 2) / film.youngs_modulus)
    a = thick.monolayer.K_N / (2.0 * e_star)
    assert 5e-9 < a < 100e-9                      # tens of nm: between the two films
    assert thick.monolayer.contact_radius == pytest.approx(a, rel=1e-12)
    with pytest.warns(UserWarning,
                      match="thinner than the sphere-substrate contact radius") as caught:
        thin = load_scene(_write(tmp_path, LAYERED.replace("thickness_m = 100e-9",
                                                           "thickness_m = 5e-9")))
    message = str(caught[0].message)
    assert "5e-09 m" in message and f"{a:.3g} m" in message
    assert thin.monolayer.K_N == pytest.approx(thick.monolayer.K_N, rel=1e-15)  # same contact


def test_contact_parameters_is_the_one_table_of_what_each_parameterisation_frees():
    from monofit.formats.parameters import contact_parameters

    k, w = ("K_N_N_per_m", "K_S_N_per_m", "G_N_N_per_m", "G_S_N_per_m"), (
        "work_of_adhesion_J_m2", "sphere_work_of_adhesion_J_m2")
    expected = {("stiffness", True): k, ("stiffness", False): k[:2],
                ("adhesion", True): w, ("adhesion", False): w[:1],
                ("single-adhesion", True): w[:1], ("single-adhesion", False): w[:1],
                ("auto", True): (*k, *w), ("auto", False): (*k[:2], w[0])}
    for (name, interacting), names in expected.items():
        assert contact_parameters(name, interacting) == names, (name, interacting)
    with pytest.raises(ValueError, match="unknown parameterisation 'springs'"):
        contact_parameters("springs", True)


def _probe_only(tmp_path, probe_lines):
    """silica-isolated with a [measurement] of the probe's settings only (a measured sample)."""
    text = (ROOT / "data_synthetic" / "scenes" / "silica-isolated.toml").read_text("utf-8")
    head = text[:text.index("[measurement]")]
    rest = text[text.index("[measurement]"):]
    after = rest.find("\n[", 1)
    tail = "" if after < 0 else rest[after:]
    return _write(tmp_path, head + "[measurement]\n" + probe_lines + tail)


def test_a_measurement_of_the_probe_settings_only_is_a_measured_sample(tmp_path):
    scene = load_scene(_probe_only(tmp_path, 'visibility = "substrate"\n'
                                             "detection_threshold = 0.05\n"))
    assert scene.measurement is None and scene.probe_only
    assert scene.visibility == ("substrate", 0.05) == scene.probe
    assert load_scene(_probe_only(tmp_path, "")).visibility == ("vertical", 0.1)
    from monofit.studies.synth import synthesize
    with pytest.raises(InputError, match=r"gives only the probe's settings \(visibility, "
                                         r"detection_threshold\).*nothing to synthesize"):
        synthesize(scene, seed=1)


@pytest.mark.parametrize("probe_lines, message", [
    ('visibility = "top"\n', "measurement.visibility"),
    ("detection_threshold = 2.0\n", "measurement.detection_threshold = 2.0"),
    ('visibility = "all"\nsigma_Hz = 1e6\n', "measurement.wavelengths_m: missing required key"),
])
def test_a_probe_only_measurement_is_checked_as_the_full_one(tmp_path, probe_lines, message):
    with pytest.raises(InputError, match=message):
        load_scene(_probe_only(tmp_path, probe_lines))
