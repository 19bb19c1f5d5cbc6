"""The scene loader builds the models' objects: every shipped scene's monolayer, its masses,
speeds and contact resonances equal those that `monofit.models` forms from the file's raw
numbers along its own public route (`Monolayer.from_adhesion`, `with_stiffness`), exactly."""
import math
import warnings
from dataclasses import replace

import pytest
import tomllib

from helpers.paths import ROOT
from monofit import InputError, load_scene
from monofit.models import Layer, Material, Monolayer, Sphere, packing_area, resonances

SCENES = sorted((ROOT / "data_synthetic" / "scenes").glob("*.toml"))
STIFFNESS = {"K_N_N_per_m": "K_N", "K_S_N_per_m": "K_S", "G_N_N_per_m": "G_N",
             "G_S_N_per_m": "G_S"}


def _material(table):
    return Material(table["density_kg_m3"], table["youngs_modulus_Pa"], table["poisson_ratio"])


def _models_route(data):
    """The monolayer of a scene's raw TOML, formed by the models alone."""
    sphere, substrate = data["sphere"], data["substrate"]
    layers = tuple(Layer(item["thickness_m"], _material(item))
                   for item in substrate.get("layers", []))
    layer, contact = data["monolayer"], data["contact"]
    packing = layer.get("packing", "hexagonal")
    diameter = sphere["diameter_m"]
    area = layer.get("area_per_sphere_m2", None)
    area = packing_area(packing, diameter) if area is None else area
    if "work_of_adhesion_J_m2" in contact:
        monolayer = Monolayer.from_adhesion(
            _material(sphere), _material(substrate), diameter, contact["work_of_adhesion_J_m2"],
            contact.get("sphere_work_of_adhesion_J_m2"), interacting=layer["interacting"],
            packing=packing, area_per_sphere=area, layers=layers)
    else:
        monolayer = Monolayer(_material(sphere), _material(substrate), diameter, area,
                              contact["K_N_N_per_m"], contact["K_S_N_per_m"], packing=packing,
                              layers=layers)
    monolayer = monolayer.with_stiffness(**{STIFFNESS[key]: float(value)
                                            for key, value in contact.items() if key in STIFFNESS})
    return replace(monolayer, loss_factor=contact.get("loss_factor", 0.0),
                   stiffness_spread=contact.get("stiffness_spread", 0.0),
                   diameter_spread=sphere.get("diameter_spread", 0.0))


def test_every_shipped_scene_is_found():
    assert len(SCENES) >= 10


@pytest.mark.parametrize("path", SCENES, ids=lambda path: path.stem)
def test_shipped_scene_monolayer_is_the_models_own_bit_for_bit(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # a film thinner than the contact
        loaded = load_scene(path).monolayer
        expected = _models_route(tomllib.loads(path.read_text("utf-8")))
    assert loaded == expected  # every field, floats compared exactly
    for name in ("mass", "moment_of_inertia", "radius", "contact_radius"):
        assert getattr(loaded, name) == getattr(expected, name), name
    assert loaded.half_space == expected.half_space
    for material, other in ((loaded.sphere, expected.sphere),
                            (loaded.substrate, expected.substrate),
                            *((a.material, b.material) for a, b in zip(loaded.layers,
                                                                        expected.layers))):
        assert (material.c_T, material.c_L) == (other.c_T, other.c_L)
    assert resonances(loaded) == resonances(expected)


def test_sphere_mass_and_inertia_against_closed_forms():
    silica = Material(2200.0, 73e9, 0.17)
    sphere = Sphere(silica, 2e-6)
    mass = 2200.0 * 4.0 / 3.0 * math.pi * 1e-6**3  # rho (4/3) pi R^3
    assert sphere.mass == pytest.approx(mass, rel=1e-15)
    assert sphere.moment_of_inertia == pytest.approx(0.4 * mass * 1e-12, rel=1e-15)
    assert sphere.rotational_mass == pytest.approx(0.4 * mass, rel=1e-15)
    assert sphere.spring_frequency(1e3) == pytest.approx(math.sqrt(1e3 / mass) / (2 * math.pi),
                                                        rel=1e-15)
    assert math.isnan(sphere.spring_frequency(-1.0))


@pytest.mark.parametrize(("diameter", "says"), [
    (1e-120, "sphere mass m = rho pi D^3 / 6 = 0.0 kg"),
    (1e-75, "moment of inertia I = m D^2 / 10 = 0.0 kg m^2"),
    (1e110, "sphere mass m = rho pi D^3 / 6 = inf kg"),
])
def test_sphere_refuses_what_the_float_range_cannot_hold(diameter, says):
    with pytest.raises(ValueError, match=None) as info:
        Sphere(Material(2200.0, 73e9, 0.17), diameter)
    assert says in str(info.value) and repr(diameter) in str(info.value)


def test_models_error_becomes_a_one_line_dotted_key_message(tmp_path):
    """A Material the models refuse (a shear modulus below the normal floats) is one line
    naming the file, the [substrate] keys and their values."""
    text = (ROOT / "data_synthetic" / "scenes" / "silica-isolated.toml").read_text("utf-8")
    start = text.index("[substrate]")
    end = text.index("youngs_modulus_Pa", start)
    line_end = text.index("\n", end)
    text = text[:end] + "youngs_modulus_Pa = 1e-308" + text[line_end:]
    path = tmp_path / "scene.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(InputError) as info:
        load_scene(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ") and "\n" not in message
    assert "substrate.youngs_modulus_Pa = 1e-308" in message
    assert "shear modulus mu" in message and "underflows" in message
