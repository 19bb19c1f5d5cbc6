"""Monolayer on a rigid base: closed forms at k -> 0, zone edge, mode shapes."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers.cases import DIAMETER, silica
from monofit.models import resonances, solve
from monofit.models.contact_resonances import horizontal_rotational_resonances


def closed_form_omegas(mono):
    r = resonances(mono)
    return 2 * math.pi * np.sort([r["f_HR_Hz"], r["f_N_Hz"], r["f_RH_Hz"]])


@pytest.mark.parametrize("model", ["rigid-discrete", "rigid-effective"])
@pytest.mark.parametrize("packing", ["square", "hexagonal"])
def test_long_wavelength_limit_gives_contact_resonances(model, packing):
    mono = silica(True, packing=packing)
    d = solve(mono, [1e-6 / DIAMETER], model)
    assert_allclose(d.omega[0], closed_form_omegas(mono), rtol=1e-10)


def test_isolated_rigid_base_has_two_resonances_and_a_rolling_mode(isolated):
    d = solve(isolated, [1e3, 1e6], "rigid-discrete")
    r = resonances(isolated)
    expected = 2 * math.pi * np.sort([r["f_N_Hz"], r["f_RH_iso_Hz"]])
    assert d.omega.shape[1] == 3
    assert_allclose(d.omega[:, :2], np.tile(expected, (2, 1)), rtol=1e-12)
    assert np.all(np.isnan(d.omega[:, 2]))      # rolling: omega = 0, not a branch
    assert np.all(np.isnan(d.modes[:, 2]))


def test_mode_shapes_at_k0_follow_closed_form(interacting):
    d = solve(interacting, [1e-6 / DIAMETER], "rigid-discrete")
    m, K_S = interacting.mass, interacting.K_S
    u0, w0, Q, Z, Rt = d.modes[0].T
    assert_allclose(u0, 0, atol=0) and assert_allclose(w0, 0, atol=0)
    i_n = np.argmin(abs(d.omega[0] - math.sqrt(interacting.K_N / m)))
    assert_allclose(abs(Z[i_n]), 1, rtol=1e-12)
    for i in set(range(3)) - {i_n}:
        # (K_S - m w^2) Q + K_S R theta = 0
        assert_allclose(Rt[i] / Q[i], (m * d.omega[0, i] ** 2 - K_S) / K_S, rtol=1e-6)
        assert abs(Z[i]) < 1e-5
    assert_allclose(np.sum(d.modes[0] ** 2, axis=1), 1, rtol=1e-14)


def test_zone_edge_has_zero_group_velocity(interacting):
    edge = math.pi / DIAMETER
    dk = edge * np.array([1e-4, 1e-3, 1e-2])
    below = solve(interacting, edge - dk, "rigid-discrete").omega
    above = solve(interacting, edge + dk, "rigid-discrete").omega
    assert_allclose(below, above, rtol=1e-12)         # omega(k) even about pi / D
    at = solve(interacting, [edge], "rigid-discrete").omega
    slope = (below[0] - at[0]) / dk[0]
    scale = at[0] / edge
    assert np.all(np.abs(slope) < 1e-3 * scale)


def test_effective_medium_matches_discrete_at_long_wavelength(interacting):
    k = np.array([1e-3, 1e-2, 3e-2]) / DIAMETER
    disc = solve(interacting, k, "rigid-discrete").omega
    eff = solve(interacting, k, "rigid-effective").omega
    kd = k * DIAMETER
    assert np.all(np.abs(eff / disc - 1) < 0.5 * kd[:, None] ** 2)


def test_horizontal_mode_decouples_when_K_S_vanishes(interacting):
    mono = interacting.with_stiffness(K_S=0.0)
    k = np.array([0.3, 1.0, 2.5]) / DIAMETER
    d = solve(mono, k, "rigid-discrete")
    omega_q = np.sqrt(2 * mono.G_N * (1 - np.cos(k * DIAMETER)) / mono.mass)
    for i in range(k.size):
        j = np.nanargmin(abs(d.omega[i] - omega_q[i]))
        assert_allclose(d.omega[i, j], omega_q[i], rtol=1e-12)
        assert_allclose(abs(d.modes[i, j, 2]), 1, rtol=1e-12)   # pure Q


@pytest.mark.parametrize("gamma", [1e-6, 1e-2, 1.0, 100.0])
def test_gamma_range_long_wave(interacting, gamma):
    mono = interacting.with_stiffness(G_S=gamma * interacting.K_S)
    d = solve(mono, [1e-7 / DIAMETER], "rigid-effective")
    hr, rh = horizontal_rotational_resonances(mono.K_S, 4 * mono.G_S, mono.mass, 0.4 * mono.mass)
    expected = np.sort([hr, math.sqrt(mono.K_N / mono.mass), rh])
    assert_allclose(d.omega[0], expected, rtol=1e-9)
