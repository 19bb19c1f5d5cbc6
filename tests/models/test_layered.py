"""Film-coated substrates: the layered surface stiffness, its poles and count,
the solver with films against disba (a peer code for layered media), the thin-film limit
against first-order perturbation theory, and the zero-thickness limit.
"""
import dataclasses
import math
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from helpers.cases import ADHESION, DIAMETER, SILICA
from monofit.models import Layer, Material, Monolayer, solve
from monofit.models.elastic import dynamic_stiffness, mode_count
from monofit.models.halfspace import surface_stiffness
from monofit.models.layered import (
    assembled_stack,
    layer_data,
    layered_surface_stiffness,
    stack_poles,
    stack_stiffness,
    thin_film_coefficient,
)
from monofit.models.rayleigh import rayleigh_speed
from monofit.models.spheres import sphere_block

ALUMINIUM = Material(2700.0, 70e9, 0.35)          # slower than silica (c_T 3.10 vs 3.77 km/s)
NITRIDE = Material(3100.0, 250e9, 0.23)           # faster (c_T 5.78 km/s)
POLYSTYRENE = Material(1050.0, 3.4e9, 0.34)
KAPPA = (SILICA.c_T / SILICA.c_L) ** 2


def bare(x, material=SILICA, k=1.0):
    su, suw, sw = surface_stiffness(np.asarray(x, float), (material.c_T / material.c_L) ** 2)
    S = np.stack([np.stack([su, suw], -1), np.stack([suw, sw], -1)], -2)
    return S * material.shear_modulus * k


def sparse(layers, substrate=SILICA):
    """Spheres so sparse and so loosely held that only the substrate's own waves remain
    (besides flat sphere branches near zero frequency): their springs change omega^2 by
    about K / (mu k A) < 1e-15 relative."""
    d = 100e-9
    return Monolayer(POLYSTYRENE, substrate, d, 1e6 * d * d, K_N=1e-12, K_S=1e-12,
                     layers=layers)


def substrate_branches(d):
    """Speeds (m/s) of the branches dominated by substrate motion, NaN-padded, ascending."""
    share = np.sum(d.modes[..., :2] ** 2, axis=-1)
    c = np.where(share > 0.5, d.omega / d.k[:, None], np.nan)
    return np.sort(c, axis=1)


# --- the surface stiffness of a stack ------------------------------------------------------

@pytest.mark.parametrize("kh", [0.01, 0.5, 3.0, 20.0, 60.0])
def test_a_layer_of_the_substrate_itself_changes_nothing(kh):
    """Continuity of displacement and traction: a film of the half-space's own material
    reproduces the half-space's stiffness, for thin and thick films (sublayers) alike."""
    k = 2e6
    x = np.array([0.0, 1e-20, 0.3, 0.8, 0.95, 1.0])
    S = layered_surface_stiffness(SILICA, [Layer(kh / k, SILICA)], np.full(x.size, k),
                                  np.sqrt(x) * SILICA.c_T * k)
    assert_allclose(S, bare(x, k=k), rtol=2e-13, atol=2e-13 * SILICA.shear_modulus * k)


@pytest.mark.parametrize("film", [NITRIDE, ALUMINIUM])
def test_a_thick_film_is_a_half_space_of_its_own(film):
    """k h = 80: the wave never reaches the substrate (evanescent in the film where x
    (c_T / c_T,film)^2 < 1, for both films). No overflow: the growth factors cancel
    sublayer by sublayer."""
    k = 1e6
    r2 = (SILICA.c_T / film.c_T) ** 2
    x = np.array([0.0, 0.2, 0.5]) / max(1.0, r2)
    S = layered_surface_stiffness(SILICA, [Layer(80 / k, film)], np.full(x.size, k),
                                  np.sqrt(x) * SILICA.c_T * k)
    expected = bare(x * r2, film, k)
    assert_allclose(S, expected, rtol=1e-12, atol=1e-12 * film.shear_modulus * k)


def test_stiffness_is_symmetric_and_the_condensation_matches_the_assembled_stack(rng):
    """Second route: Schur complement of the assembled interface stiffness (numpy) against
    the pole-form condensation of the kernel; inertia: neg(assembled) = J0 + neg(S_top)."""
    layers = (Layer(150e-9, ALUMINIUM), Layer(400e-9, NITRIDE), Layer(900e-9, ALUMINIUM))
    k = np.array([2e6, 8e6, 2e7])
    ld = layer_data(layers, SILICA, k)
    rows = np.repeat(np.arange(k.size), 30)
    x = rng.uniform(0, 1, rows.size)
    p, q, r, j0 = stack_stiffness(rows, x, KAPPA, ld)
    K = assembled_stack(rows, x, KAPPA, ld)
    assert_allclose(K, np.swapaxes(K, 1, 2), rtol=0, atol=1e-10 * np.abs(K).max())
    schur = K[:, :2, :2] - K[:, :2, 2:] @ np.linalg.solve(K[:, 2:, 2:], K[:, 2:, :2])
    S = np.stack([np.stack([p, q], -1), np.stack([q, r], -1)], -2)
    scale = np.abs(S).max(axis=(1, 2))[:, None, None]
    assert_allclose(S / scale, schur / scale, rtol=0, atol=1e-9)
    neg_total = np.sum(np.linalg.eigvalsh(K) < 0, axis=1)
    neg_top = np.sum(np.linalg.eigvalsh(S) < 0, axis=1)
    neg_inner = np.sum(np.linalg.eigvalsh(K[:, 2:, 2:]) < 0, axis=1)
    assert_array_equal(j0, neg_inner)                  # J0 = modes with the top clamped
    assert_array_equal(neg_total, j0 + neg_top)         # Haynsworth
    assert j0.max() >= 1                               # the case does have poles


def test_poles_are_the_clamped_top_modes():
    """A thick slow film: S blows up at the located poles, which are the zeros of the
    clamped-top stiffness det(K_inner)."""
    layers = (Layer(2e-6, ALUMINIUM),)
    k = np.array([5e6])
    ld = layer_data(layers, SILICA, k)
    poles = stack_poles(1, KAPPA, ld, 4)[0]
    poles = poles[np.isfinite(poles)]
    assert poles.size >= 1
    # No clamped-top mode below c_T,film k.
    assert np.all(poles > (ALUMINIUM.c_T / SILICA.c_T) ** 2)
    for xp in poles:
        for side in (-1, 1):
            xs = np.array([xp * (1 + side * 1e-9)])
            p, _, r, _ = stack_stiffness(np.zeros(1, np.int64), xs, KAPPA, ld)
            assert max(abs(p[0]), abs(r[0])) > 1e6          # S / (mu k) ~ 1 elsewhere
        xs = xp * (1 + np.array([-1e-7, 1e-7]))
        K = assembled_stack(np.zeros(2, np.int64), xs, KAPPA, ld)
        dets = np.linalg.det(K[:, 2:, 2:])
        assert dets[0] * dets[1] < 0


# --- the solver with films -----------------------------------------------------------------

def test_zero_thickness_layer_is_the_bare_solver():
    bare_mono = Monolayer.from_adhesion(SILICA, SILICA, DIAMETER, ADHESION)
    k = np.linspace(0.3, 8, 25) * 1e6
    coated = Monolayer.from_adhesion(SILICA, SILICA, DIAMETER, ADHESION,
                                     layers=[Layer(0.0, ALUMINIUM)])
    assert coated.stiffness == bare_mono.stiffness           # the contact sees silica
    # The general path too: an attometre of aluminium (k h < 1e-10, a shift of ~1e-13), with
    # the same springs; the Moebius condensation has no 1 / (k h) cancellation.
    with pytest.warns(UserWarning, match="thinner than"):
        attometre = dataclasses.replace(bare_mono, layers=(Layer(1e-18, ALUMINIUM),))
    for model in ("elastic-full", "elastic-longwave", "vertical"):
        a = solve(bare_mono, k, model)
        for mono in (coated, attometre):
            b = solve(mono, k, model)
            assert_allclose(b.omega, a.omega, rtol=1e-12, equal_nan=True)
            assert_allclose(b.modes, a.modes, rtol=0, atol=1e-10, equal_nan=True)


def disba_speeds(layers, substrate, periods, mode):
    """disba's phase velocities (m/s) and wavelengths (m). disba's units are km, km/s and
    g/cm^3; elastic dispersion depends on k h only, so lengths in micrometres are passed as
    kilometres (velocities in km/s, periods in s then give wavelengths in km = um)."""
    disba = pytest.importorskip("disba")
    mats = [la.material for la in layers] + [substrate]
    pd = disba.PhaseDispersion(
        np.array([la.thickness * 1e6 for la in layers] + [1.0]),
        np.array([m.c_L / 1e3 for m in mats]), np.array([m.c_T / 1e3 for m in mats]),
        np.array([m.density / 1e3 for m in mats]))
    cd = pd(periods, mode=mode, wave="rayleigh")
    return cd.velocity * 1e3, cd.velocity * cd.period * 1e-6


#: disba refines each root until its bracket is 1e-6 wide (relative, `_surf96.getsol`).
DISBA_RTOL = 1e-6


@pytest.mark.parametrize("layers, mode", [
    ((Layer(100e-9, ALUMINIUM),), 0),      # slow film on a fast substrate (the case below)
    ((Layer(200e-9, ALUMINIUM),), 0),
    ((Layer(1e-6, ALUMINIUM),), 0),        # thick enough for Sezawa modes and stack poles
    ((Layer(1e-6, ALUMINIUM),), 1),        # the first Sezawa mode
    ((Layer(20e-9, NITRIDE),), 0),         # fast film on a slow substrate
    ((Layer(50e-9, ALUMINIUM), Layer(100e-9, NITRIDE)), 0),   # two films
], ids=["al100", "al200", "al1000", "al1000-sezawa", "sin20", "al50-sin100"])
def test_branches_agree_with_disba(layers, mode):
    """Wavelengths 1 to 100 um (where the branch is bound, c < c_T of the substrate)."""
    periods = np.geomspace(1.0, 100.0, 15) / (SILICA.c_T / 1e3)
    c_ref, wavelength = disba_speeds(layers, SILICA, periods, mode)
    assert c_ref.size >= 2
    d = solve(sparse(layers), 2 * math.pi / wavelength)
    c = substrate_branches(d)
    assert_allclose(c[:, mode], c_ref, rtol=DISBA_RTOL)


def test_the_film_slows_the_rayleigh_wave_as_disba_says():
    """100 nm of aluminium on fused silica at 2, 5, 10, 20 um. (The drops once quoted
    for it, 1.23 / 0.57 / 0.30 / 0.16 %, are about 15 % larger than disba
    gives with the constants quoted beside them; checked here against disba run in the
    test.)"""
    layers = (Layer(100e-9, ALUMINIUM),)
    wavelength = np.array([2.0, 5.0, 10.0, 20.0]) * 1e-6
    c = substrate_branches(solve(sparse(layers), 2 * math.pi / wavelength))[:, 0]
    c_ref, lam = disba_speeds(layers, SILICA, wavelength * 1e6 / (c / 1e3), 0)   # um / (km/s)
    assert_allclose(lam, wavelength, rtol=2e-6)
    assert_allclose(c, c_ref, rtol=DISBA_RTOL)
    drop = 1 - c / rayleigh_speed(SILICA)
    assert_allclose(drop, [0.01075, 0.00487, 0.00258, 0.00134], rtol=5e-3)


@pytest.mark.parametrize("film, second_order", [(ALUMINIUM, 2.0), (NITRIDE, 10.0)])
def test_thin_film_limit_is_first_order_perturbation_theory(film, second_order):
    """(c - c_R) / c_R = coefficient k h + O((k h)^2), the coefficient from Tiersten's
    formula (`models.layered.thin_film_coefficient`, derivation there): the relative
    difference falls like k h (stated bound second_order k h, about twice the observed
    second-order term)."""
    coefficient = thin_film_coefficient(SILICA, film)
    kh = np.array([1e-4, 1e-3, 1e-2])
    h = 100e-9
    shift = np.array([substrate_branches(solve(sparse((Layer(h, film),)), [q / h]))[0, 0]
                      for q in kh]) / rayleigh_speed(SILICA) - 1
    assert np.all(np.abs(shift / (coefficient * kh) - 1) < second_order * kh)


def test_thin_film_coefficient_signs_and_a_film_of_the_substrate():
    """Inertia wins for aluminium on silica (slower), stiffness for nitride (faster). A film
    of the substrate's own material changes nothing: its coefficient vanishes (the
    half-space's S solves the Riccati equation Atv + Att S - S Avv - S Avt S = 0, so at the
    Rayleigh root e^T Atv e = 0), and so does the solver's speed at any thickness."""
    assert thin_film_coefficient(SILICA, ALUMINIUM) < 0 < thin_film_coefficient(SILICA, NITRIDE)
    assert abs(thin_film_coefficient(SILICA, SILICA)) < 1e-13
    d = solve(sparse((Layer(300e-9, SILICA),)), [2e6, 2e7])
    assert_allclose(substrate_branches(d)[:, 0], rayleigh_speed(SILICA), rtol=1e-13)


@pytest.mark.parametrize("model", ["elastic-full", "elastic-longwave", "vertical"])
def test_coated_monolayer_roots_are_roots_and_complete(model, rng):
    """The paper's silica spheres on 100 nm (no stack poles) and 1.5 um (stack poles) of
    aluminium: each root makes D singular, and the Wittrick-Williams count with the J0 term
    of the stack, #neg D(omega) + J0(omega), steps by one at each root."""
    lattice = {"elastic-full": "effective", "elastic-longwave": "longwave",
               "vertical": "vertical"}[model]
    for h in (100e-9, 1.5e-6):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            mono = Monolayer.from_adhesion(SILICA, SILICA, DIAMETER, ADHESION,
                                           layers=[Layer(h, ALUMINIUM)])
        k = np.linspace(0.05, 1.5, 12) * math.pi / DIAMETER
        d = solve(mono, k, model)
        kk, jj = np.nonzero(np.isfinite(d.omega))
        block = sphere_block(mono, d.k[kk], lattice)
        D = dynamic_stiffness(mono, d.k[kk], d.omega[kk, jj], block)
        amp = d.modes[kk, jj][:, [0, 1, 3]] if model == "vertical" else d.modes[kk, jj]
        scale = np.sqrt(np.abs(np.diagonal(D, axis1=1, axis2=2)))
        Ds = D / scale[:, :, None] / scale[:, None, :]
        ys = amp * scale
        ys /= np.linalg.norm(ys, axis=1, keepdims=True)
        residual = np.linalg.norm(np.einsum("nij,nj->ni", Ds, ys), axis=1)
        assert np.all(residual < 1e-8 * np.linalg.norm(Ds, axis=(1, 2)))
        ld = layer_data(mono.layers, SILICA, d.k)
        for i, kv in enumerate(d.k):
            omegas = np.sort(rng.uniform(0, 1, 30)) * SILICA.c_T * kv
            x = (omegas / (SILICA.c_T * kv)) ** 2
            blk = sphere_block(mono, np.full(30, kv), lattice)
            counts = mode_count(dynamic_stiffness(mono, np.full(30, kv), omegas, blk))
            j0 = stack_stiffness(np.full(30, i), x, KAPPA, ld)[3]
            below = np.sum(d.omega[i][None, :] < omegas[:, None], axis=1)
            base = counts + j0 - below
            assert np.all(base == base[0]), f"count disagrees with roots at k = {kv}"
        if h > 1e-6:                                   # the case does have stack poles
            assert np.isfinite(stack_poles(d.k.size, KAPPA, ld, 4)).any()


# --- the Monolayer's layers ----------------------------------------------------------------

def test_layers_are_validated_and_pairs_accepted():
    mono = sparse([(100e-9, ALUMINIUM)])
    assert mono.layers == (Layer(100e-9, ALUMINIUM),)
    hash(mono)
    with pytest.raises(ValueError, match="thickness"):
        Layer(-1e-9, ALUMINIUM)
    with pytest.raises(ValueError, match="thickness"):
        Layer(float("nan"), ALUMINIUM)
    with pytest.raises(TypeError, match="material"):
        Layer(1e-9, "aluminium")
    with pytest.raises(TypeError, match="layers"):
        sparse(Layer(1e-9, ALUMINIUM))
    with pytest.raises(TypeError, match=r"layers\[0\]"):
        sparse([1e-9])


def test_contact_uses_the_top_layer_and_warns_when_it_is_thinner_than_the_contact():
    coated = Monolayer.from_adhesion(SILICA, SILICA, DIAMETER, ADHESION,
                                     layers=[Layer(1e-6, ALUMINIUM), Layer(1e-6, NITRIDE)])
    on_al = Monolayer.from_adhesion(SILICA, ALUMINIUM, DIAMETER, ADHESION)
    assert coated.stiffness == on_al.stiffness
    assert coated.contact_material == ALUMINIUM
    a = coated.contact_radius
    assert 1e-9 < a < 1e-7                           # tens of nm for a micron sphere
    with pytest.warns(UserWarning, match="thinner than the sphere-substrate contact radius"):
        Monolayer.from_adhesion(SILICA, SILICA, DIAMETER, ADHESION,
                                layers=[Layer(0.5 * a, ALUMINIUM)])


def test_compiled_kernel_matches_numpy_secular_with_films(rng):
    """The numba inner loop (determinant expanded in 1 / delta) and the vectorised NumPy
    code (summed S) give the same mu_-, mu_+ away from the stack's poles; beside a pole mu_-
    runs to -inf on its left and mu_+ to +inf on its right, as the bracketing assumes."""
    from monofit.models._kernels import secular_eigenvalues
    from monofit.models.elastic import _Rows, secular_data

    for h in (100e-9, 1.5e-6):
        mono = Monolayer.from_adhesion(SILICA, SILICA, DIAMETER, ADHESION,
                                       layers=[Layer(h, ALUMINIUM)])
        k = np.linspace(0.05, 1.5, 8) * math.pi / DIAMETER
        sec = secular_data(mono, k, sphere_block(mono, k, "effective"))
        rows = _Rows(sec, np.arange(k.size))
        x = rng.uniform(0, 1, k.size)
        mu_m, mu_p, _ = rows.eigenvalues(x)
        got_m, got_p = secular_eigenvalues(np.arange(k.size), x, rows.kernel_data)
        assert_allclose(got_m, mu_m, rtol=1e-10)
        assert_allclose(got_p, mu_p, rtol=1e-10)
    kk, jj = np.nonzero(np.isfinite(sec.stack_poles))
    assert kk.size > 0
    xp = sec.stack_poles[kk, jj]
    left_m, _ = secular_eigenvalues(kk, xp * (1 - 1e-12), rows.kernel_data)
    _, right_p = secular_eigenvalues(kk, xp * (1 + 1e-12), rows.kernel_data)
    typical = np.abs(secular_eigenvalues(kk, xp * (1 - 1e-3), rows.kernel_data)[0])
    assert np.all(left_m < -1e6 * typical)
    assert np.all(right_p > 1e6 * typical)
