"""Every root against the paper's printed determinants (Eqs. DRdet, DRdet_reduced,
DRdet_disc, DRdet_cont_RB), solved independently by a dense scan with bracketing
refinement (tests/helpers/reference.py): same count, each root within 1e-10 relative."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers import reference as ref
from helpers.cases import DIAMETER, SILICA, k_crossing, silica
from monofit.models import Material, Monolayer, solve

RTOL = 1e-10


def roots_of(scan):
    return np.asarray(getattr(scan, "roots", scan))


def compare(mono, ks, model):
    full = model == "elastic-full"
    d = solve(mono, ks, model)
    for i, k in enumerate(d.k):
        expected = roots_of(ref.reference_roots_elastic(mono, k, full=full))
        got = d.omega[i][np.isfinite(d.omega[i])]
        assert got.size == expected.size, f"k={k}: {got} vs reference {expected}"
        assert_allclose(got, expected, rtol=RTOL)


@pytest.mark.parametrize("model", ["elastic-full", "elastic-longwave"])
@pytest.mark.parametrize("interacting_spheres", [True, False])
def test_silica_across_the_crossings(model, interacting_spheres):
    mono = silica(interacting_spheres)
    compare(mono, np.array([0.05, 0.45, 0.95, 1.05, 1.5]) * k_crossing(mono), model)


def test_narrow_crossings_of_sparse_spheres(isolated):
    for area in (1e4, 1e6):
        mono = Monolayer(SILICA, SILICA, DIAMETER, area * DIAMETER**2, isolated.K_N, isolated.K_S)
        k_n = k_crossing(mono, "f_N_Hz")
        compare(mono, k_n * np.array([1.0, 1 + 1e-4]), "elastic-full")


def test_near_the_shear_line(isolated):
    k_t = math.sqrt(isolated.K_N / isolated.mass) / SILICA.c_T
    compare(isolated, k_t * (1 + np.array([1e-6, 1e-3])), "elastic-full")


@pytest.mark.parametrize("change", [
    {"K_S": 1e-6}, {"G_S": 1e-6}, {"G_S": 100.0},
])
def test_stiffness_limits(interacting, change):
    mono = interacting.with_stiffness(
        **{name: factor * (interacting.K_S if name == "G_S" else getattr(interacting, name))
           for name, factor in change.items()})
    compare(mono, np.array([0.3, 0.9, 1.4]) * k_crossing(interacting, "f_N_Hz"), "elastic-full")


@pytest.mark.parametrize("nu", [1e-6, 0.49])
def test_poisson_limits(nu):
    mat = Material(2200.0, 73e9, nu)
    mono = Monolayer.from_adhesion(mat, mat, DIAMETER, 0.063)
    compare(mono, np.array([0.3, 1.0, 1.4]) * k_crossing(mono), "elastic-full")


def test_nanoscale_spheres():
    mono = Monolayer.from_adhesion(SILICA, SILICA, 100e-9, 0.063)
    compare(mono, np.array([0.3, 1.0, 1.4]) * k_crossing(mono), "elastic-full")


@pytest.mark.parametrize("model,discrete", [("rigid-discrete", True), ("rigid-effective", False)])
def test_rigid_base(interacting, model, discrete):
    ks = np.array([0.01, 0.5, 1.0, 2.0, math.pi - 1e-6]) / DIAMETER
    d = solve(interacting, ks, model)
    for i, k in enumerate(ks):
        expected = roots_of(ref.reference_roots_rigid(interacting, k, discrete=discrete))
        got = d.omega[i][np.isfinite(d.omega[i])]
        assert_allclose(got, expected, rtol=RTOL)


def test_mode_shapes_match_paper_null_vectors(interacting):
    ks = np.array([0.3, 1.0]) * k_crossing(interacting)
    d = solve(interacting, ks, "elastic-full")
    for i, k in enumerate(ks):
        for j in np.flatnonzero(np.isfinite(d.omega[i])):
            shape = np.asarray(ref.mode_shape_elastic(interacting, k, d.omega[i, j]))
            mine = d.modes[i, j].astype(complex)
            mine[[1, 3]] *= 1j                     # reported w0, Z are physical / i
            # Same vector up to a phase.
            phase = np.vdot(mine, shape)
            assert abs(abs(phase) - 1) < 1e-7
            assert_allclose(shape, phase * mine, atol=1e-7)
