"""The surface response of a film-coated substrate: the outgoing layered stiffness
at real and complex frequency (`models.layered_outgoing`) against the bare half-space, the
real power-series kernel of `models.layered`, scipy's expm and a film thick enough to be a
half-space of its own; the poles of the response against the layered branches of
`models.solve`; the causal sign of the radiated power; the thin-film Rayleigh shift."""
import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.linalg import expm
from scipy.optimize import brentq

from helpers.cases import SILICA
from monofit.models import DispersionError, Layer, Material, Monolayer, response, solve
from monofit.models.layered import layered_surface_stiffness, thin_film_coefficient
from monofit.models.layered_outgoing import condense_layers, layer_matrix, propagator
from monofit.models.rayleigh import rayleigh_speed
from monofit.models.surface_response import outgoing_surface_stiffness

ALUMINIUM = Material(2700.0, 70e9, 0.35)          # the film scene's (slower than silica)
NITRIDE = Material(3100.0, 250e9, 0.23)           # faster than silica
POLYSTYRENE = Material(1050.0, 3.4e9, 0.34)
KAPPA = (SILICA.c_T / SILICA.c_L) ** 2
#: x = (omega / c_T k)^2 below and above c_T k (x = 1) and c_L k (x = 1 / KAPPA = 2.56),
#: real and complex (Im omega < 0: Im x < 0 at Re omega > 0).
X_REAL = np.array([0.0, 0.2, 0.9, 1.0, 1.3, 2.0, 2.56, 3.0, 4.5, 9.0])
X_COMPLEX = X_REAL * (1 - 0.02j) ** 2 + np.array([-1e-3j] + [0] * (X_REAL.size - 1))


def film_scene(thickness=200e-9, film=ALUMINIUM, loss_factor=0.0):
    """The scene polystyrene-on-aluminium-glass: 1.5 um polystyrene spheres, isolated,
    2 D^2 per sphere, on fused silica under `thickness` of `film`."""
    mono = Monolayer.from_adhesion(POLYSTYRENE, SILICA, 1.5e-6, 0.07, interacting=False,
                                   area_per_sphere=4.5e-12, layers=[Layer(thickness, film)])
    return dataclasses.replace(mono, loss_factor=loss_factor)


def stiffness(x, layers, k):
    x = np.atleast_2d(x)
    return np.array(condense_layers(x, outgoing_surface_stiffness(x, KAPPA), SILICA, layers,
                                    np.atleast_1d(k)))


def bare_stiffness(x):
    return np.array(outgoing_surface_stiffness(np.atleast_2d(x), KAPPA), dtype=complex)


# --- the stiffness -------------------------------------------------------------------------

@pytest.mark.parametrize("x", [X_REAL, X_COMPLEX])
@pytest.mark.parametrize("kh", [1e-3, 0.5, 5.0, 50.0])
def test_a_film_of_the_substrate_itself_is_the_bare_outgoing_stiffness(x, kh):
    """The half-space's outgoing solution continues through a film of its own material: the
    condensation gives back outgoing_surface_stiffness at every x, below and above both
    lines (a wrong radiation branch, or a sign of (U, i W), (T, i Sigma), would not)."""
    k = 2e6
    assert_allclose(stiffness(x, [Layer(kh / k, SILICA)], k), bare_stiffness(x),
                    rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("x", [X_REAL, X_COMPLEX])
def test_zero_and_vanishing_thickness_is_the_bare_stiffness(x):
    k = 2e6
    assert_array_equal(stiffness(x, [Layer(0.0, ALUMINIUM)], k), bare_stiffness(x))
    assert_allclose(stiffness(x, [Layer(1e-14 / k, ALUMINIUM)], k), bare_stiffness(x),
                    rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("thickness, film", [(200e-9, ALUMINIUM), (3e-6, ALUMINIUM),
                                             (1e-6, NITRIDE), (0.4e-6, POLYSTYRENE)])
def test_real_x_below_the_line_is_the_power_series_kernel(thickness, film):
    """For x in [0, 1) the complex route equals `layered_surface_stiffness` (the real
    compiled kernel), element by element, rtol 1e-10; points within a factor 100 of a pole
    (|S| / (mu k) > 100, the clamped-top modes of slow films) are left out, where both lose
    about eps / distance."""
    k = 2 * math.pi / np.array([2e-6, 5e-6, 20e-6])
    x = np.linspace(0.0, 0.999, 40)
    layers = [Layer(thickness, film)]
    kk, xx = np.meshgrid(k, x, indexing="ij")
    S = layered_surface_stiffness(SILICA, layers, kk, np.sqrt(xx) * SILICA.c_T * kk)
    S = S / (SILICA.shear_modulus * kk)[..., None, None]
    expected = np.stack([S[..., 0, 0], S[..., 0, 1], S[..., 1, 1]])
    got = np.array(condense_layers(xx, outgoing_surface_stiffness(xx, KAPPA), SILICA, layers,
                                   k))
    assert np.max(np.abs(got.imag)) == 0
    far = np.all(np.abs(expected) < 100, axis=0)
    assert far.mean() > 0.9
    assert_allclose(got.real[:, far], expected[:, far], rtol=1e-10, atol=1e-12)


def test_propagator_is_the_matrix_exponential():
    """The Cayley-Hamilton series at complex x against scipy.linalg.expm of -A H (an
    independent route), to 1e-13 of its largest entry."""
    rng = np.random.default_rng(12)
    x = rng.uniform(0, 6, 30) - 1j * rng.uniform(0, 1, 30)
    for film in (ALUMINIUM, NITRIDE, POLYSTYRENE):
        m = film.shear_modulus / SILICA.shear_modulus
        d = film.density / SILICA.density
        kap = (film.c_T / film.c_L) ** 2
        for H in (1e-3, 0.3, 0.9):
            P = propagator(x, H, m, d, kap)
            E = expm(-H * layer_matrix(x, m, d, kap))
            assert_allclose(P, E, rtol=0, atol=1e-13 * np.max(np.abs(E)))
    # Beyond H max(1, |a|, |b|) = 4 the series would lose digits: refused, not summed.
    with pytest.raises(ValueError, match="thinner sublayers"):
        propagator(np.array([50.0 + 0j]), 5.0, 1.0, 1.0, 0.3)


def condensed_by_expm(x, layer, k, n_sub):
    """Reference: the film condensed onto the outgoing half-space through n_sub sublayers,
    each propagator scipy's expm of -A H_sub, each step S = X^-1 Y by numpy.linalg.solve."""
    film = layer.material
    m = film.shear_modulus / SILICA.shear_modulus
    d = film.density / SILICA.density
    kap = (film.c_T / film.c_L) ** 2
    su, suw, sw = outgoing_surface_stiffness(x, KAPPA)
    S = np.stack([np.stack([su, suw], -1), np.stack([suw, sw], -1)], -2)
    P = expm(-(k * layer.thickness / n_sub) * layer_matrix(x, m, d, kap))
    for _ in range(n_sub):
        S = np.linalg.solve(P[..., 2:, 2:] - S @ P[..., :2, 2:],
                            S @ P[..., :2, :2] - P[..., 2:, :2])
    return np.array([S[..., 0, 0], S[..., 0, 1], S[..., 1, 1]])


@pytest.mark.parametrize("kh", [6.0, 50.0])
@pytest.mark.parametrize("film", [ALUMINIUM, NITRIDE])
def test_thick_films_at_high_frequency_match_an_expm_condensation(film, kh):
    """Lossless, real omega far above every line (x up to 9, waves propagating in the film
    and radiated into the substrate): the stiffness equals the expm route with four times
    as many sublayers, rtol 1e-9. (A film of the substrate's own material cannot see the
    sublayer count: any function of A keeps its outgoing subspace. This test can: it failed,
    entries off by 1e-2, with sublayers 20 times thicker and the series summed that far.)"""
    k = 1e6
    x = np.array([0.5, 1.0, 1.7, 2.56, 4.0, 6.5, 9.0])
    layer = Layer(kh / k, film)
    got = stiffness(x, [layer], k)[:, 0]
    w = np.max(np.sqrt(np.maximum(1.0, np.abs(1 - x * (film.density / SILICA.density)
                                              / (film.shear_modulus / SILICA.shear_modulus)))))
    expected = condensed_by_expm(x + 0j, layer, k, 4 * math.ceil(kh * w / 2))
    assert_allclose(got, expected, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("film", [ALUMINIUM, NITRIDE])
def test_a_thick_lossy_film_is_a_half_space_of_its_own(film):
    """At Im omega < 0 the waves of a thick film (k h = 300) decay before they reach the
    substrate, even above the film's own lines: the stiffness is the film's outgoing one
    (its x rescaled by (c_T / c_T,film)^2, its traction by mu_film / mu), rtol 1e-9. It
    tests the sublayers (about 150 to 500 here) and the radiation branch above the lines."""
    k = 1e6
    r2 = (SILICA.c_T / film.c_T) ** 2
    x = np.array([0.3, 1.5, 4.0]) * (1 - 0.1j) ** 2 / r2
    got = stiffness(x, [Layer(300 / k, film)], k)
    m = film.shear_modulus / SILICA.shear_modulus
    expected = m * np.array(outgoing_surface_stiffness(np.atleast_2d(x * r2),
                                                       (film.c_T / film.c_L) ** 2))
    assert_allclose(got, expected, rtol=1e-9)


# --- the response --------------------------------------------------------------------------

def test_response_with_a_film_of_no_thickness_or_of_the_substrate_is_the_bare_one():
    """Real and complex omega, below and above c_T k and c_L k: rtol 1e-10 (atol 1e-10 of
    each column's largest value; Q and R theta of isolated spheres are tiny at low f)."""
    k = np.array([2 * math.pi / 6e-6, 2 * math.pi / 30e-6])
    f = np.array([0.2, 0.95, 1.4, 2.0, 3.0]) * SILICA.c_T * k[0] / (2 * math.pi)
    bare = dataclasses.replace(film_scene(), layers=())
    for decay in (0.0, 3e7):
        expected = response(bare, k, f, decay_per_s=decay)
        none = dataclasses.replace(bare, layers=(Layer(0.0, ALUMINIUM),))
        assert_array_equal(response(none, k, f, decay_per_s=decay), expected)
        own = dataclasses.replace(bare, layers=(Layer(700e-9, SILICA), Layer(2e-6, SILICA)))
        got = response(own, k, f, decay_per_s=decay)
        for column in range(5):
            scale = np.max(np.abs(expected[..., column]))
            assert_allclose(got[..., column], expected[..., column], rtol=1e-10,
                            atol=1e-10 * scale)


@pytest.mark.parametrize("thickness, wavelength", [(200e-9, 10e-6), (200e-9, 36e-6),
                                                   (10e-6, 5e-6), (2e-6, 2e-6)])
def test_poles_of_the_response_are_the_layered_branches(thickness, wavelength):
    """At decay epsilon = 2 pi 1e-7 f_b, |w0| and |Z| peak at each branch f_b of the
    layered solve below c_T k within 0.05 epsilon / 2 pi, with the contrast of a lone pole
    (|1 / (i eps)| over |1 / (5 eps - i eps)| = 5.1 at 5 eps/2pi off: > 4 asked). The film
    scene at 10 and 36 um (at its avoided crossing), and thicker films with one and two
    Sezawa branches. Without the film the Rayleigh-like pole is 2e4 epsilon away."""
    mono = film_scene(thickness)
    k = np.array([2 * math.pi / wavelength])
    branches = solve(mono, k, "elastic-full").f_Hz[0]
    branches = branches[np.isfinite(branches)]
    sezawa = {10e-6: 2, 2e-6: 1}.get(thickness, 0)
    assert branches.size == 3 + sezawa
    for f_b in branches:
        eps = 2 * math.pi * 1e-7 * f_b
        offset = np.linspace(-5, 5, 2001)
        f = f_b + eps / (2 * math.pi) * offset
        H = response(mono, k, f, "elastic-full", decay_per_s=eps)[0]
        for column in (1, 3):
            a = np.abs(H[:, column])
            i = int(np.argmax(a))
            assert abs(offset[i]) < 0.05, (f_b, column, offset[i])
            assert a[i] / max(a[0], a[-1]) > 4.0


@pytest.mark.parametrize("thickness, film", [(200e-9, ALUMINIUM), (2e-6, ALUMINIUM),
                                             (1e-6, NITRIDE)])
def test_the_radiated_power_has_the_causal_sign(thickness, film):
    """Lossless stack and springs at real omega: the mean power a unit vertical stress puts
    in, -omega Im(w0) / 2 per unit area, is zero below c_T k (no radiation: Im w0 = 0
    exactly) and positive above it (Im w0 < 0 at every frequency: the outgoing waves carry
    energy away)."""
    mono = film_scene(thickness, film)
    k = 2 * math.pi / np.array([5e-6, 20e-6])
    for i, kk in enumerate(k):
        f_T = SILICA.c_T * kk / (2 * math.pi)
        f = f_T * np.concatenate([np.linspace(0.01, 0.999, 200), np.linspace(1.001, 3, 300)])
        w0 = response(mono, [kk], f)[0, :, 1]
        above = f > f_T
        assert np.all(w0.imag[~above] == 0)
        assert np.all(w0.imag[above] < -1e-6 * np.abs(w0[above]))


def test_thin_film_shift_of_the_rayleigh_pole():
    """The Rayleigh pole of the response of spheres too sparse to matter (1 / w0 = 0 at real
    f below c_T k) moves by the first-order thin-film shift, (f_p / f_R - 1) = coefficient
    k h (1 + O(k h)): relative difference < 2 k h (as `models.layered`'s test states)."""
    sparse = Monolayer(POLYSTYRENE, SILICA, 100e-9, 1e-8, K_N=1e-12, K_S=1e-12)
    coefficient = thin_film_coefficient(SILICA, ALUMINIUM)
    h = 100e-9
    f_R = rayleigh_speed(SILICA) / (2 * math.pi)
    for kh in (1e-3, 1e-2):
        k = kh / h
        mono = dataclasses.replace(sparse, layers=(Layer(h, ALUMINIUM),))

        def inverse(f):
            return 1 / response(mono, [k], [f])[0, 0, 1].real

        guess = f_R * k * (1 + coefficient * kh)
        pole = brentq(inverse, guess * (1 - 3 * kh * abs(coefficient)),
                      guess * (1 + 3 * kh * abs(coefficient)), xtol=1e-14 * guess)
        shift = pole / (f_R * k) - 1
        assert abs(shift / (coefficient * kh) - 1) < 2 * kh


def test_a_real_pole_of_the_layered_stiffness_is_an_error_not_nan():
    """Exactly on a clamped-top mode of a slow film (real omega below c_T k) S is infinite:
    DispersionError, never NaN; beside it or at decay > 0 the response is finite."""
    from monofit.models.layered import layer_data, stack_poles

    mono = film_scene(10e-6)
    k = np.array([2 * math.pi / 5e-6])
    x_pole = stack_poles(1, KAPPA, layer_data(mono.layers, SILICA, k), 4)[0, 0]
    assert np.isfinite(x_pole)
    f_pole = math.sqrt(x_pole) * SILICA.c_T * k[0] / (2 * math.pi)
    try:
        at_pole = response(mono, k, [f_pole])
    except DispersionError as exc:
        assert "clamped" in str(exc)
    else:           # the rounded pole missed the exact one: a finite (large S) answer
        assert np.all(np.isfinite(at_pole))
    assert np.all(np.isfinite(response(mono, k, [f_pole], decay_per_s=1e5)))
    assert np.all(np.isfinite(response(mono, k, [f_pole * (1 + 1e-9)])))
