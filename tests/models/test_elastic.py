"""Monolayer on an elastic half-space: limits, hard cases, completeness and residuals.

Accuracy against the printed determinants (an independent formulation) is in
tests/test_elastic_reference.py.
"""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers.cases import DIAMETER, SILICA, k_crossing, silica
from monofit.models import DispersionError, Material, Monolayer, resonances, solve
from monofit.models.contact_resonances import horizontal_rotational_resonances
from monofit.models.elastic import dynamic_stiffness, mode_count
from monofit.models.rayleigh import rayleigh_speed
from monofit.models.spheres import sphere_block

LATTICE = {"elastic-full": "effective", "elastic-longwave": "longwave", "vertical": "vertical",
           "elastic-discrete": "discrete"}


def assembled(mono, k, omega, model):
    block = sphere_block(mono, k, LATTICE[model])
    return dynamic_stiffness(mono, k, omega, block)


def check_roots_are_roots(mono, d, rtol=1e-9, mask=None):
    """Each root makes D singular and its mode is the null vector (residual check)."""
    kk, jj = np.nonzero(np.isfinite(d.omega) & (True if mask is None else mask))
    D = assembled(mono, d.k[kk], d.omega[kk, jj], d.model)
    amp = d.modes[kk, jj]
    if d.model == "vertical":
        amp = amp[:, [0, 1, 3]]
    diag = np.abs(np.diagonal(D, axis1=1, axis2=2))
    scale = np.sqrt(np.maximum(diag, 1e-12 * diag.max(axis=1, keepdims=True)))
    Ds = D / scale[:, :, None] / scale[:, None, :]
    ys = amp * scale            # D amp = 0  <=>  Ds (scale * amp) = 0
    ys /= np.linalg.norm(ys, axis=1, keepdims=True)
    residual = np.linalg.norm(np.einsum("nij,nj->ni", Ds, ys), axis=1)
    assert np.all(residual < rtol * np.linalg.norm(Ds, axis=(1, 2)))


def check_count(mono, d, rng, n=40):
    """Wittrick-Williams: #neg eig D(omega) - #neg eig D(0+) = #roots below omega."""
    c_T = mono.substrate.c_T
    for i, k in enumerate(d.k):
        omegas = np.sort(rng.uniform(0, 1, n)) * c_T * k
        D = assembled(mono, np.full(n, k), omegas, d.model)
        below = np.sum(d.omega[i][None, :] < omegas[:, None], axis=1)
        counts = mode_count(D)
        base = counts - below
        assert np.all(base == base[0]), f"count disagrees with roots at k={k}"


@pytest.mark.parametrize("model", ["elastic-full", "elastic-longwave", "vertical",
                                   "elastic-discrete"])
@pytest.mark.parametrize("interacting_spheres", [True, False])
def test_roots_are_roots_and_complete(model, interacting_spheres, rng):
    mono = silica(interacting_spheres)
    k = np.linspace(0.05, 1.5, 25) * k_crossing(mono)
    d = solve(mono, k, model)
    check_roots_are_roots(mono, d)
    check_count(mono, d, rng)
    finite = np.isfinite(d.omega)
    steps = np.diff(d.omega, axis=1)
    assert np.all(steps[finite[:, 1:]] > 0)                                 # ascending, distinct
    assert np.all(finite[:, :-1] | ~finite[:, 1:])                          # NaN only as padding
    shear_line = mono.substrate.c_T * k[:, None] * np.ones_like(d.omega)
    assert np.all(d.omega[finite] < shear_line[finite])
    assert_allclose(np.sum(d.modes[finite] ** 2, axis=1), 1, rtol=1e-13)


def test_isolated_long_wave_model_is_exact(isolated):
    k = np.linspace(0.05, 2, 40) * k_crossing(isolated, "f_RH_iso_Hz")
    assert_allclose(solve(isolated, k, "elastic-full").omega,
                    solve(isolated, k, "elastic-longwave").omega, rtol=0, atol=0, equal_nan=True)


@pytest.mark.parametrize("nu", [0.0, 0.17, 0.49])
def test_massless_isolated_spheres_leave_only_the_rayleigh_wave(nu):
    mat = Material(2200.0, 73e9, nu)
    light = Material(2200e-12, 73e9, nu)
    mono = Monolayer.from_adhesion(light, mat, DIAMETER, 0.063, interacting=False)
    k = np.geomspace(1e3, 1e7, 9)
    d = solve(mono, k)
    assert d.omega.shape[1] == 1
    assert_allclose(d.omega[:, 0], rayleigh_speed(mat) * k, rtol=1e-8)
    check_roots_are_roots(mono, d)


def test_long_wavelength_limit_is_rayleigh_wave_moving_with_spheres(interacting):
    k0 = k_crossing(interacting, "f_HR_Hz")
    k = k0 * np.array([1e-6, 1e-5])
    d = solve(interacting, k)
    c_R = rayleigh_speed(SILICA)
    assert d.omega.shape[1] == 1
    shift = 1 - d.omega[:, 0] / (c_R * k)        # mass loading, proportional to k
    assert 0 < shift[0] < 1e-7
    assert_allclose(shift[1] / shift[0], 10, rtol=1e-3)
    u0, w0, Q, Z, Rt = d.modes[0, 0]
    # Rayleigh polarisation from the potentials: u0 / w0' = (1 - b^2) b / (2 a b - 1 - b^2)
    xi = (c_R / SILICA.c_T) ** 2
    b, a = math.sqrt(1 - xi), math.sqrt(1 - xi * (SILICA.c_T / SILICA.c_L) ** 2)
    assert_allclose(u0 / w0, (1 - b**2) * b / (2 * a * b - 1 - b**2), rtol=1e-7)
    # The monolayer moves with the surface, up to the effective medium's Z-theta coupling
    # (R theta ~ k R w0, here 4e-7).
    assert_allclose([Q, Z], [u0, w0], rtol=1e-6)
    assert abs(Rt) < 1e-6


@pytest.mark.parametrize("area_factor", [1e4, 1e5, 1e6])
def test_narrow_avoided_crossing_of_sparse_spheres(isolated, area_factor):
    mono = Monolayer(isolated.sphere, isolated.substrate, DIAMETER, area_factor * DIAMETER**2,
                     isolated.K_N, isolated.K_S)
    k_n = k_crossing(mono, "f_N_Hz")
    d = solve(mono, [k_n])
    omega_n = math.sqrt(mono.K_N / mono.mass)
    near = d.omega[0][np.abs(d.omega[0] / omega_n - 1) < 1e-2]
    assert near.size == 2
    gap = (near[1] - near[0]) / omega_n
    assert 0 < gap < 0.3 / math.sqrt(area_factor)     # gap ~ (m / rho A)^(1/2): < 1e-3 from 1e5 D^2
    assert near[0] < omega_n < near[1]
    check_roots_are_roots(mono, d)


def test_light_spheres_on_dense_substrate():
    heavy = Material(19300.0, 79e9, 0.42)          # gold-like substrate
    hollow = Material(100.0, 5e9, 0.3)            # hollow glass microspheres
    mono = Monolayer.from_adhesion(hollow, heavy, DIAMETER, 0.02, interacting=False,
                                   area_per_sphere=1e3 * DIAMETER**2)
    k_n = k_crossing(mono, "f_N_Hz")
    d = solve(mono, [k_n])
    omega_n = math.sqrt(mono.K_N / mono.mass)
    near = d.omega[0][np.abs(d.omega[0] / omega_n - 1) < 1e-2]
    assert near.size == 2 and 0 < (near[1] - near[0]) / omega_n < 1e-3


def test_branch_born_on_the_shear_line(isolated, rng):
    """The upper branch of the omega_N crossing enters through omega = c_T k."""
    c_T = isolated.substrate.c_T
    omega_n = math.sqrt(isolated.K_N / isolated.mass)
    k_t = omega_n / c_T
    k = k_t * (1 + np.geomspace(1e-8, 1e-1, 30))
    d = solve(isolated, k)
    n = np.sum(np.isfinite(d.omega), axis=1)
    assert np.all(np.diff(n) >= 0) and n[-1] - n[0] <= 1
    top = np.nanmax(d.omega, axis=1) / (c_T * k)
    assert np.all(top < 1)
    check_count(isolated, d, rng, n=20)


@pytest.mark.parametrize("model", ["elastic-full", "elastic-longwave"])
def test_K_S_to_zero_decouples_horizontal_motion(interacting, model):
    k = np.linspace(0.2, 1.5, 7) * k_crossing(interacting, "f_N_Hz")
    for K_S in [0.0, 1e-8 * interacting.K_N]:
        mono = interacting.with_stiffness(K_S=K_S)
        d = solve(mono, k, model)
        pure_q = np.abs(d.modes[..., 2]) > 1 - 1e-9
        if model == "elastic-full":
            # The horizontal mode leaves the substrate alone: it is the rigid-base one.
            assert np.all(pure_q.sum(axis=1) == 1)
            rigid = solve(mono, k, "rigid-effective")
            q_mode = np.abs(rigid.modes[..., 2]) > 1 - 1e-9
            assert_allclose(d.omega[pure_q], rigid.omega[q_mode], rtol=1e-12)
            if K_S == 0:       # G_N alone holds Q: omega_Q^2 = G_N (kD)^2 / m
                assert_allclose(d.omega[pure_q], np.sqrt(mono.G_N / mono.mass) * k * DIAMETER,
                                rtol=1e-12)
        elif K_S == 0:         # no G_N term either: Q is a zero mode, not a branch
            assert not pure_q.any()
        else:                  # the horizontal-rotational resonance, barely coupled
            hr, _ = horizontal_rotational_resonances(K_S, 4 * mono.G_S, mono.mass, 0.4 * mono.mass)
            assert_allclose(d.omega[pure_q], hr, rtol=1e-6)
        check_roots_are_roots(mono, d, mask=~pure_q)


@pytest.mark.parametrize("gamma", [1e-6, 1e-2, 1.0, 100.0])
def test_gamma_range(interacting, gamma, rng):
    mono = interacting.with_stiffness(G_S=gamma * interacting.K_S)
    k = np.linspace(0.05, 1.5, 15) * k_crossing(mono)
    d = solve(mono, k)
    check_roots_are_roots(mono, d)
    check_count(mono, d, rng, n=15)


@pytest.mark.parametrize("nu", [1e-6, 0.49])
def test_poisson_extremes(nu, rng):
    mat = Material(2200.0, 73e9, nu)
    mono = Monolayer.from_adhesion(mat, mat, DIAMETER, 0.063)
    k = np.linspace(0.05, 1.5, 15) * k_crossing(mono)
    d = solve(mono, k)
    check_roots_are_roots(mono, d)
    check_count(mono, d, rng, n=15)


def test_nanoscale_and_macroscale(rng):
    nano = Monolayer.from_adhesion(SILICA, SILICA, 100e-9, 0.063)
    steel = Material(7800.0, 200e9, 0.29)
    g = 9.81
    # 2 mm steel beads on glass, contacts loaded by gravity (stiffness given directly).
    m = steel.density * math.pi * (2e-3) ** 3 / 6
    from monofit.models.contact import effective_modulus, effective_shear_modulus
    glass = Material(2500.0, 63e9, 0.22)
    a = (3 * 1e-3 * m * g / (4 * effective_modulus(steel, glass))) ** (1 / 3)
    macro = Monolayer(steel, glass, 2e-3, 4e-6, 2 * effective_modulus(steel, glass) * a,
                      8 * effective_shear_modulus(steel, glass) * a)
    for mono in (nano, macro):
        key = "f_RH_Hz" if not mono.is_isolated else "f_RH_iso_Hz"
        k = np.linspace(0.05, 1.5, 15) * k_crossing(mono, key)
        d = solve(mono, k)
        check_roots_are_roots(mono, d)
        check_count(mono, d, rng, n=15)
    assert 1e3 < resonances(macro)["f_N_Hz"] < 1e5     # kHz


def test_hexagonal_and_custom_area(rng):
    hexa = silica(True, packing="hexagonal")
    sparse = silica(False, area_per_sphere=30 * DIAMETER**2)
    for mono in (hexa, sparse):
        k = np.linspace(0.05, 1.5, 15) * k_crossing(mono, "f_N_Hz")
        d = solve(mono, k)
        check_roots_are_roots(mono, d)
        check_count(mono, d, rng, n=15)


def test_bad_wavenumbers_are_refused(interacting):
    for k in ([0.0], [-1.0], [np.nan], [[1.0, 2.0]]):
        with pytest.raises(ValueError, match="`k`"):
            solve(interacting, k)
    with pytest.raises(ValueError, match="`model`"):
        solve(interacting, [1e6], "elastic-fullish")


def test_count_mismatch_raises(interacting, monkeypatch):
    """A solver that loses a root must not return quietly."""
    from monofit.models import elastic

    real = elastic._roots_of_intervals

    def lossy(*args):
        kk, x, sign = real(*args)
        return kk[1:], x[1:], sign[1:]

    monkeypatch.setattr(elastic, "_roots_of_intervals", lossy)
    with pytest.raises(DispersionError, match="mode count"):
        solve(interacting, [k_crossing(interacting)])


@pytest.mark.parametrize("model", ["elastic-full", "elastic-longwave", "vertical",
                                   "elastic-discrete", "rigid-discrete", "rigid-effective"])
def test_batch_equals_one_by_one(interacting, model, rng):
    from monofit.models import solve_batch

    k = np.linspace(0.1, 1.4, 6) * k_crossing(interacting)
    factors = rng.uniform(0.5, 2.0, (4, 4))
    springs = {name: factors[:, i] * getattr(interacting, name)
               for i, name in enumerate(["K_N", "K_S", "G_N", "G_S"])}
    batch = solve_batch(interacting, k, model, springs)
    for j in range(4):
        one = solve(interacting.with_stiffness(**{n: v[j] for n, v in springs.items()}), k, model)
        n = one.omega.shape[1]
        assert_allclose(batch[j, :, :n], one.omega, rtol=1e-13, equal_nan=True)
        assert np.all(np.isnan(batch[j, :, n:]))


def test_compiled_kernel_matches_numpy_secular(interacting, rng):
    """The numba inner loop evaluates the same mu_-, mu_+ as the vectorised NumPy code."""
    from monofit.models._kernels import secular_eigenvalues
    from monofit.models.elastic import _Rows, secular_data

    for model in ("elastic-full", "vertical"):
        k = np.linspace(0.05, 1.5, 8) * k_crossing(interacting)
        sec = secular_data(interacting, k, sphere_block(interacting, k, LATTICE[model]))
        rows = _Rows(sec, np.arange(k.size))
        x = rng.uniform(0, 1, k.size)
        mu_m, mu_p, _ = rows.eigenvalues(x)
        got_m, got_p = secular_eigenvalues(np.arange(k.size), x, rows.kernel_data)
        assert_allclose(got_m, mu_m, rtol=1e-12)
        assert_allclose(got_p, mu_p, rtol=1e-12)


def test_secular_sign_change_at_a_pole_is_not_a_root(isolated):
    """det C flips sign across a rigid-base resonance (a pole), D does not: no root there."""
    from monofit.models.elastic import _Rows, secular_data

    k = np.array([1.5 * k_crossing(isolated, "f_N_Hz")])
    block = sphere_block(isolated, k, "effective")
    sec = secular_data(isolated, k, block)
    omega_n = math.sqrt(isolated.K_N / isolated.mass)
    x_n = (omega_n / (SILICA.c_T * k[0])) ** 2
    assert x_n < 1 and sec.coupled[0].any()
    rows = _Rows(sec, np.zeros(2, int))
    x = x_n * np.array([1 - 1e-9, 1 + 1e-9])
    mu_m, mu_p, _ = rows.eigenvalues(x)
    assert np.sign(mu_m[0] * mu_p[0]) != np.sign(mu_m[1] * mu_p[1])      # det C flips
    omega = np.sqrt(x) * SILICA.c_T * k[0]
    counts = mode_count(dynamic_stiffness(isolated, np.repeat(k, 2), omega,
                                          sphere_block(isolated, np.repeat(k, 2), "effective")))
    assert counts[0] == counts[1]                                        # D does not
    d = solve(isolated, k)
    assert np.nanmin(np.abs(d.omega[0] / omega_n - 1)) > 1e-6


@pytest.mark.parametrize("ratio", [1.0, 3.0, 10.0])
def test_elastic_discrete_roots_of_strongly_bonded_spheres(ratio, rng):
    """Sphere-sphere springs up to ten times the sphere-substrate ones (where the stitched
    model answers with elastic-discrete): every root makes D singular, none is missing."""
    base = silica(True)
    mono = base.with_stiffness(G_N=ratio * base.K_N, G_S=ratio * base.K_S)
    k = np.geomspace(0.01, 1.0, 30) * mono.brillouin_zone_edge
    d = solve(mono, k, "elastic-discrete")
    check_roots_are_roots(mono, d)
    check_count(mono, d, rng)
