"""Bounds of a film's thickness against the wavenumber (models.layered.film_indices).

A film with k h > MAX_FILM_KH (about 160 wavelengths) is refused with a ValueError naming
the layer: to the waves it is a half-space of its own material, and its sublayers and guided
modes (of order k h) would make the solve hang. A film with k h < MIN_FILM_KH is left out:
its effect, of order k h, is below double precision (the check: a film with k h = 1e-12,
kept, already agrees with no film within 1e-10; one of 1e-300 m equals one of 0 m exactly).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from helpers.cases import SILICA
from monofit.models import Layer, Material, Monolayer, solve
from monofit.models.layered import (
    MAX_FILM_KH,
    MIN_FILM_KH,
    film_indices,
    layer_data,
    layered_surface_stiffness,
)
from monofit.models.layered_outgoing import condense_layers

ALUMINIUM = Material(2700.0, 70e9, 0.35)
POLYSTYRENE = Material(1050.0, 3.4e9, 0.34)
K = 2e6


def _spheres(layers):
    d = 1e-6
    return Monolayer(POLYSTYRENE, SILICA, d, d * d, K_N=1e3, K_S=1e3, layers=layers)


def test_the_largest_film_is_inclusive_and_named():
    h = MAX_FILM_KH / K
    assert film_indices([Layer(h, ALUMINIUM)], SILICA, [K]) == [0]
    with pytest.raises(ValueError, match=r"layers\[0\] \(thickness .* m\): k h = 1\.01e\+03"):
        film_indices([Layer(1.01 * h, ALUMINIUM)], SILICA, [K])


@pytest.mark.parametrize("thickness", [1.0, 1e300])
def test_a_thick_film_is_refused_at_once_naming_the_deeper_layer(thickness):
    layers = [Layer(100e-9, ALUMINIUM), Layer(thickness, ALUMINIUM)]
    with pytest.raises(ValueError, match=r"layers\[1\] .*half-space of its own material"):
        layer_data(layers, SILICA, np.array([1e6, K]))
    # The surface response refuses it too (it condenses the stack on its own).
    x = np.full((1, 3), 0.5 + 0j)
    bare = tuple(np.ones((1, 3), complex) for _ in range(3))
    with pytest.raises(ValueError, match=r"layers\[1\]"):
        condense_layers(x, bare, SILICA, layers, np.array([K]))
    with pytest.raises(ValueError, match=r"layers\[1\]"):
        solve(_spheres(tuple(layers)), [K], model="elastic-full")


def test_a_film_below_double_precision_is_no_film():
    omega = 0.7 * SILICA.c_T * K
    none = layered_surface_stiffness(SILICA, [], K, omega)
    tiny = layered_surface_stiffness(SILICA, [Layer(1e-300, ALUMINIUM)], K, omega)
    assert_array_equal(tiny, none)
    # Continuity: the thinnest kept film already agrees with no film far below precision
    # of any measurement, so leaving out those below MIN_FILM_KH changes nothing seen.
    kept = layered_surface_stiffness(SILICA, [Layer(1e-12 / K, ALUMINIUM)], K, omega)
    assert_allclose(kept, none, rtol=1e-10)
    assert film_indices([Layer(0.5 * MIN_FILM_KH / K, ALUMINIUM)], SILICA, [K]) == []
    assert film_indices([Layer(2 * MIN_FILM_KH / K, ALUMINIUM)], SILICA, [K]) == [0]


@pytest.mark.filterwarnings("ignore:the top layer")
def test_a_vanishing_film_solves_as_a_film_of_no_thickness():
    # The springs see the top layer's constants in both (the same Monolayer but h): the
    # branches must agree bit for bit; the pole count at x = 1 divided by k h before.
    zero = solve(_spheres((Layer(0.0, ALUMINIUM),)), [K], model="elastic-full")
    tiny = solve(_spheres((Layer(1e-300, ALUMINIUM),)), [K], model="elastic-full")
    assert_array_equal(tiny.f_Hz, zero.f_Hz)
    assert np.isfinite(tiny.f_Hz).sum() >= 2


def test_a_film_negligible_at_some_wavenumbers_only_is_refused():
    h = 1e-25  # k h = 1e-31 at k = 1e-6 rad/m, 1e-19 at 1e6 rad/m
    with pytest.raises(ValueError, match=r"layers\[0\] .*below 1e-30 .*solve the two "
                                         r"ranges apart"):
        film_indices([Layer(h, ALUMINIUM)], SILICA, [1e-6, 1e6])


@pytest.mark.filterwarnings("ignore:the top layer")
def test_scene_refuses_a_film_thicker_than_its_shortest_period_allows(tmp_path):
    from monofit.errors import InputError
    from monofit.formats.benchmarks import SCENES_DIR
    from monofit.formats.scene import load_scene

    source = (SCENES_DIR / "polystyrene-on-aluminium-glass.toml").read_text()
    assert "thickness_m = 200e-9" in source
    scene = load_scene(SCENES_DIR / "polystyrene-on-aluminium-glass.toml")
    k_max = float(np.max(scene.measurement.k_rad_per_m))
    path = tmp_path / "film.toml"
    for thickness, fine in ((MAX_FILM_KH / k_max * 0.999, True),
                            (MAX_FILM_KH / k_max * 1.001, False), (1.0, False),
                            (1e300, False), (1e-300, False), (1e-10, True)):
        path.write_text(source.replace("thickness_m = 200e-9", f"thickness_m = {thickness!r}"))
        if fine:
            assert math.isclose(load_scene(path).monolayer.layers[0].thickness, thickness)
        else:
            with pytest.raises(InputError, match=r"substrate\.layers\[0\]\.thickness_m = "):
                load_scene(path)
