"""Derivatives of the branch frequencies in the half-space's c_T, c_L and density, and in the
springs on film-coated substrates: the stiffness's partial derivatives against complex steps
(bound region) and central differences (sheets), the branches' against central differences of
the solver, and the homogeneity relation of the dynamic stiffness (an exact identity that
ties the substrate's derivatives to the springs')."""
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers.cases import SILICA, k_crossing, silica
from monofit.models import HalfSpace, Layer, LayeredHalfSpace, Material, branch_derivatives, solve
from monofit.models.derivatives import PARAMETERS, SPRINGS, film_parameters
from monofit.models.halfspace import sheet_kappa_slope, sheet_stiffness, surface_stiffness
from monofit.models.substrate import FILM_PARAMETERS, SUBSTRATE_PARAMETERS

ALUMINIUM = Material(2700.0, 70e9, 0.35)
POLYSTYRENE = Material(1050.0, 3.4e9, 0.34)
#: Relative step of the central differences and their tolerance relative to the derivative's
#: scale omega / theta (truncation ~ 1e-10, rounding ~ 1e-11).
FD_STEP = 1e-5
FD_TOL = 1e-7


def from_speeds(density, c_T, c_L):
    """The isotropic material of density, c_T and c_L (an independent inversion of
    `Material.c_T`, `Material.c_L`: mu = rho c_T^2, nu from (c_L / c_T)^2)."""
    r2 = (c_L / c_T) ** 2
    nu = (r2 - 2.0) / (2.0 * (r2 - 1.0))
    return Material(density, 2.0 * density * c_T**2 * (1.0 + nu), nu)


def perturbed(mono, name, h):
    values = {"c_T": mono.substrate.c_T, "c_L": mono.substrate.c_L,
              "density": mono.substrate.density}
    values[name] += h
    return replace(mono, substrate=from_speeds(values["density"], values["c_T"], values["c_L"]))


def value(mono, name):
    return {"c_T": mono.substrate.c_T, "c_L": mono.substrate.c_L,
            "density": mono.substrate.density}[name]


def test_material_from_speeds_inverts_the_speeds():
    m = from_speeds(SILICA.density, SILICA.c_T, SILICA.c_L)
    assert_allclose([m.youngs_modulus, m.poisson_ratio], [SILICA.youngs_modulus,
                                                          SILICA.poisson_ratio], rtol=1e-13)


def complex_step_stiffness(k, omega, density, c_T, c_L):
    """S = rho c_T^2 k s(x, kappa) written out in NumPy with principal roots: analytic in
    each of the three properties, so a complex step in one of them is its derivative."""
    x = (omega / (c_T * k)) ** 2
    su, suw, sw = surface_stiffness(x, (c_T / c_L) ** 2)
    S = np.stack([np.stack([su, suw], -1), np.stack([suw, sw], -1)], -2)
    return density * c_T**2 * k[:, None, None] * S


def test_stiffness_parameter_derivatives_in_the_bound_region_are_the_complex_steps():
    hs = HalfSpace(SILICA)
    k = np.full(5, 3e6)
    omega = np.sqrt([1e-6, 0.2, 0.5, 0.9, 0.99]) * SILICA.c_T * k
    got = hs.parameter_derivatives(k, omega)
    assert got.shape == (5, 3, 2, 2) and got.dtype == float
    base = {"c_T": SILICA.c_T, "c_L": SILICA.c_L, "density": SILICA.density}
    for j, name in enumerate(SUBSTRATE_PARAMETERS):
        h = 1e-30 * base[name]
        args = dict(base)
        args[name] = base[name] + 1j * h
        step = np.imag(complex_step_stiffness(k, omega, **args)) / h
        assert_allclose(got[:, j], step, rtol=1e-12, atol=1e-12 * np.abs(step).max())


@pytest.mark.parametrize("sheet, x", [("proper", [0.3 - 0.05j, 0.8 - 0.1j]),
                                      ("shear-leaky", [1.2 - 0.01j, 1.8 - 0.3j]),
                                      ("leaky", [4.0 - 0.1j, 9.0 - 2.0j])])
def test_stiffness_parameter_derivatives_on_a_sheet_are_central_differences(sheet, x):
    hs = HalfSpace(SILICA)
    k = np.full(2, 3e6)
    omega = np.sqrt(np.array(x)) * SILICA.c_T * k
    got = hs.parameter_derivatives(k, omega, sheet)
    for j, name in enumerate(SUBSTRATE_PARAMETERS):
        h = FD_STEP * getattr(SILICA, name)
        up = HalfSpace(perturbed(silica(False), name, h).substrate)
        down = HalfSpace(perturbed(silica(False), name, -h).substrate)
        diff = (up.sheet_stiffness(k, omega, sheet)
                - down.sheet_stiffness(k, omega, sheet)) / (2 * h)
        assert_allclose(got[:, j], diff, rtol=1e-8, atol=1e-8 * np.abs(diff).max())


def test_kappa_slope_is_the_complex_step_in_kappa():
    x = np.array([1e-8, 0.3, 0.9])
    kappa = (SILICA.c_T / SILICA.c_L) ** 2
    h = 1e-30
    step = np.imag(np.array(surface_stiffness(x, kappa + 1j * h))) / h
    assert_allclose(np.array(sheet_kappa_slope(x, kappa, "proper")).real, step, rtol=1e-12)
    xc = np.array([1.5 - 0.2j, 5.0 - 1.0j])
    diff = (np.array(sheet_stiffness(xc, kappa + 1e-7, "leaky"))
            - np.array(sheet_stiffness(xc, kappa - 1e-7, "leaky"))) / 2e-7
    assert_allclose(np.array(sheet_kappa_slope(xc, kappa, "leaky")), diff, rtol=1e-7)


@pytest.mark.parametrize("model", ["elastic-full", "elastic-discrete", "vertical"])
@pytest.mark.parametrize("interacting", [False, True])
def test_bound_branches_match_central_differences_in_the_half_space(model, interacting):
    mono = silica(interacting)
    k = k_crossing(mono) * np.array([0.3, 1.0, 3.0])
    d = branch_derivatives(mono, k, model, parameters=SUBSTRATE_PARAMETERS + ("K_N",))
    found = np.isfinite(d.omega)
    assert d.parameters == SUBSTRATE_PARAMETERS + ("K_N",) and found[:, 0].all()
    for name in SUBSTRATE_PARAMETERS:
        theta = value(mono, name)
        h = FD_STEP * theta
        fd = (solve(perturbed(mono, name, h), k, model).omega
              - solve(perturbed(mono, name, -h), k, model).omega) / (2 * h)
        assert np.array_equal(np.isfinite(fd), found)
        scale = d.omega / theta
        assert np.all(np.abs(d.of(name) - fd)[found] <= FD_TOL * scale[found])
    # The springs' column is the default call's.
    assert_allclose(d.of("K_N"), branch_derivatives(mono, k, model).of("K_N"), rtol=1e-14)


@pytest.mark.parametrize("interacting, loss", [(False, 0.0), (True, 0.0), (False, 0.05)])
def test_leaky_poles_match_central_differences_in_the_half_space(interacting, loss):
    mono = replace(silica(interacting), loss_factor=loss)
    k = 2 * np.pi / np.array([20e-6, 40e-6, 100e-6])
    d = branch_derivatives(mono, k, "elastic-full", leaky=True, parameters=SUBSTRATE_PARAMETERS)
    found = np.isfinite(d.omega)
    assert np.any(found & (d.omega.real > SILICA.c_T * k[:, None]))   # a leaky pole
    for name in SUBSTRATE_PARAMETERS:
        theta = value(mono, name)
        h = 1e-6 * theta
        fd = (solve(perturbed(mono, name, h), k, "elastic-full", leaky=True).omega
              - solve(perturbed(mono, name, -h), k, "elastic-full", leaky=True).omega) / (2 * h)
        scale = np.abs(d.omega) / theta
        assert np.all(np.abs(d.of(name) - fd)[found] <= FD_TOL * scale[found])


@pytest.mark.parametrize("leaky", [False, True])
def test_homogeneity_ties_the_speeds_to_the_springs(leaky):
    """D(lambda omega; lambda c_T, lambda c_L, lambda^2 K) = lambda^2 D(omega; c_T, c_L, K):
    the roots scale as lambda, so c_T w_cT + c_L w_cL + 2 sum_K K w_K = omega exactly (and
    the density's derivative, which scales no mass, does not enter)."""
    mono = replace(silica(True), loss_factor=0.02 if leaky else 0.0)
    k = 2 * np.pi / np.array([3e-6, 20e-6, 70e-6]) if leaky else k_crossing(mono) * np.array(
        [0.3, 1.0, 3.0])
    d = branch_derivatives(mono, k, "elastic-full", leaky=leaky, parameters=PARAMETERS)
    found = np.isfinite(d.omega)
    euler = (mono.substrate.c_T * d.of("c_T") + mono.substrate.c_L * d.of("c_L")
             + 2 * sum(getattr(mono, name) * d.of(name) for name in SPRINGS))
    assert_allclose(euler[found], d.omega[found], rtol=1e-9)


def film_scene(interacting, thickness=200e-9):
    return silica(interacting, layers=[Layer(thickness, ALUMINIUM)])


def test_film_stiffness_slope_is_the_central_difference():
    for films in [(Layer(200e-9, ALUMINIUM),), (Layer(2e-6, ALUMINIUM),)]:
        hs = LayeredHalfSpace(SILICA, films)
        k = np.array([1e6, 4e6])
        omega = np.array([0.3, 0.6]) * SILICA.c_T * k
        h = 1e-5 * omega**2
        diff = (hs.surface_stiffness(k, np.sqrt(omega**2 + h))
                - hs.surface_stiffness(k, np.sqrt(omega**2 - h))) / (2 * h)[:, None, None]
        assert_allclose(hs.stiffness_slope(k, omega), diff, rtol=1e-7,
                        atol=1e-7 * np.abs(diff).max())
        for sheet, x in (("proper", 0.5 - 0.05j), ("shear-leaky", 1.5 - 0.1j),
                         ("leaky", 4.0 - 0.3j)):
            w = np.sqrt(x) * SILICA.c_T * k
            h = 1e-6 * w**2
            diff = (hs.sheet_stiffness(k, np.sqrt(w**2 + h), sheet)
                    - hs.sheet_stiffness(k, np.sqrt(w**2 - h), sheet)) / (2 * h)[:, None, None]
            assert_allclose(hs.stiffness_slope(k, w, sheet), diff, rtol=1e-7,
                            atol=1e-7 * np.abs(diff).max())


@pytest.mark.parametrize("leaky", [False, True])
def test_spring_derivatives_on_a_film_match_central_differences(leaky):
    mono = replace(film_scene(True), loss_factor=0.02 if leaky else 0.0)
    k = (2 * np.pi / np.array([3e-6, 20e-6, 70e-6]) if leaky
         else k_crossing(silica(True)) * np.array([0.3, 1.0, 3.0]))
    d = branch_derivatives(mono, k, "elastic-full", leaky=leaky)
    found = np.isfinite(d.omega)
    assert found[:, 0].all()
    for t, name in enumerate(SPRINGS):
        theta = getattr(mono, name)
        h = 1e-6 * theta
        fd = (solve(mono.with_stiffness(**{name: theta + h}), k, "elastic-full",
                    leaky=leaky).omega
              - solve(mono.with_stiffness(**{name: theta - h}), k, "elastic-full",
                      leaky=leaky).omega) / (2 * h)
        scale = np.abs(d.omega) / (2 * theta)
        assert np.all(np.abs(d.d_omega[..., t] - fd)[found] <= FD_TOL * scale[found])


def test_substrate_derivatives_on_films_are_bound_only():
    with pytest.raises(ValueError, match="film"):
        branch_derivatives(film_scene(False), [1e6], leaky=True, parameters=("c_L",))
    with pytest.raises(ValueError, match="sheet"):
        LayeredHalfSpace(SILICA, (Layer(1e-7, ALUMINIUM),)).parameter_derivatives(
            [1e6], [1e8 + 0j], "proper")


@pytest.mark.parametrize("films", [(Layer(200e-9, ALUMINIUM),), (Layer(1.5e-6, ALUMINIUM),)])
def test_half_space_derivatives_through_films_are_central_differences(films):
    """The complex steps in the half-space's properties through the complex condensation
    against central differences of the compiled real kernel; a film of the half-space's own
    material gives the bare analytic derivatives."""
    hs = LayeredHalfSpace(SILICA, films)
    k = np.array([1e6, 4e6])
    omega = np.array([0.3, 0.8]) * SILICA.c_T * k
    got = hs.parameter_derivatives(k, omega)
    mono = silica(False, layers=films)
    for j, name in enumerate(SUBSTRATE_PARAMETERS):
        h = 1e-6 * value(mono, name)
        diff = (perturbed(mono, name, h).half_space.surface_stiffness(k, omega)
                - perturbed(mono, name, -h).half_space.surface_stiffness(k, omega)) / (2 * h)
        assert_allclose(got[:, j], diff, rtol=0, atol=1e-7 * np.abs(diff).max())
    # A film of the half-space's own material: moving one property of the half-space and
    # of the film together is moving that of the bare half-space.
    own = LayeredHalfSpace(SILICA, (Layer(300e-9, SILICA),)).parameter_derivatives(k, omega)
    bare = HalfSpace(SILICA).parameter_derivatives(k, omega)
    film = LayeredHalfSpace(SILICA, (Layer(300e-9, SILICA),)).film_derivatives(k, omega)
    for j, name in enumerate(SUBSTRATE_PARAMETERS):
        assert_allclose(own[:, j] + film[:, 0, FILM_PARAMETERS.index(name)], bare[:, j],
                        rtol=1e-9, atol=1e-9 * np.abs(bare[:, j]).max())


@pytest.mark.filterwarnings("ignore:the top layer")
@pytest.mark.parametrize("interacting", [False, True])
def test_homogeneity_on_films(interacting):
    """Every speed (half-space and films) times lambda and the springs times lambda^2, the
    thicknesses kept: D(lambda omega) = lambda^2 D(omega) (x, k h and the ratios of the
    stack unchanged), so sum_c c w_c + 2 sum_K K w_K = omega at every bound root."""
    mono = silica(interacting, layers=TWO_FILMS)
    k = k_crossing(silica(interacting)) * np.array([0.3, 1.0, 3.0])
    speeds = ("c_T", "c_L") + tuple(f"film{i}.{c}" for i in range(2) for c in ("c_T", "c_L"))
    d = branch_derivatives(mono, k, parameters=speeds + SPRINGS)
    found = np.isfinite(d.omega)
    total = sum((value(mono, n) if n in ("c_T", "c_L")
                 else film_value(mono.layers[int(n[4])], n.split(".")[1])) * d.of(n)
                for n in speeds)
    total = total + 2 * sum(getattr(mono, n) * d.of(n) for n in SPRINGS)
    assert_allclose(total[found], d.omega[found], rtol=1e-9)


def film_value(layer, name):
    return {"thickness": layer.thickness, "c_T": layer.material.c_T,
            "c_L": layer.material.c_L, "density": layer.material.density}[name]


def with_film(mono, index, name, h):
    """`mono` with one property of film `index` moved by h (the springs kept)."""
    layer = mono.layers[index]
    values = {p: film_value(layer, p) for p in FILM_PARAMETERS}
    values[name] += h
    layers = list(mono.layers)
    layers[index] = Layer(values["thickness"],
                          from_speeds(values["density"], values["c_T"], values["c_L"]))
    return replace(mono, layers=tuple(layers))


TWO_FILMS = (Layer(100e-9, ALUMINIUM), Layer(300e-9, from_speeds(3000.0, 5000.0, 9000.0)))


@pytest.mark.parametrize("films", [(Layer(200e-9, ALUMINIUM),), (Layer(1.5e-6, ALUMINIUM),),
                                   TWO_FILMS])
def test_film_stiffness_derivatives_are_central_differences_of_the_real_kernel(films):
    """The complex steps through the complex condensation against central differences of
    the compiled real kernel (`models.layered`, an independent route), films top first."""
    hs = LayeredHalfSpace(SILICA, films)
    k = np.array([1e6, 4e6])
    omega = np.array([0.3, 0.8]) * SILICA.c_T * k
    got = hs.film_derivatives(k, omega)
    assert got.shape == (2, len(films), 4, 2, 2)
    mono = silica(False, layers=films)
    for i in range(len(films)):
        for j, name in enumerate(FILM_PARAMETERS):
            h = 1e-6 * film_value(films[i], name)
            up = with_film(mono, i, name, h).half_space.surface_stiffness(k, omega)
            down = with_film(mono, i, name, -h).half_space.surface_stiffness(k, omega)
            diff = (up - down) / (2 * h)
            assert_allclose(got[:, i, j], diff, rtol=0, atol=1e-7 * np.abs(diff).max())


@pytest.mark.filterwarnings("ignore:the top layer")
@pytest.mark.parametrize("interacting", [False, True])
def test_bound_branches_match_central_differences_in_the_films(interacting):
    mono = silica(interacting, layers=TWO_FILMS)
    k = k_crossing(silica(interacting)) * np.array([0.3, 1.0, 3.0])
    names = film_parameters(mono)
    assert len(names) == 8 and names[0] == "film0.thickness"
    d = branch_derivatives(mono, k, "elastic-full",
                           parameters=names + ("K_N",) + SUBSTRATE_PARAMETERS)
    found = np.isfinite(d.omega)
    assert found[:, 0].all()
    for name in SUBSTRATE_PARAMETERS:
        theta = value(mono, name)
        h = FD_STEP * theta
        fd = (solve(perturbed(mono, name, h), k, "elastic-full").omega
              - solve(perturbed(mono, name, -h), k, "elastic-full").omega) / (2 * h)
        scale = d.omega / theta
        assert np.all(np.abs(d.of(name) - fd)[found] <= FD_TOL * scale[found])
    for name in names:
        index, prop = int(name[4]), name.split(".")[1]
        theta = film_value(mono.layers[index], prop)
        h = FD_STEP * theta
        fd = (solve(with_film(mono, index, prop, h), k, "elastic-full").omega
              - solve(with_film(mono, index, prop, -h), k, "elastic-full").omega) / (2 * h)
        scale = d.omega / theta
        assert np.all(np.abs(d.of(name) - fd)[found] <= FD_TOL * scale[found])
        assert np.any(np.abs(d.of(name)[found]) > 1e-4 * scale[found])     # it moves them
    with pytest.raises(ValueError, match="bound branches"):
        branch_derivatives(mono, k, leaky=True, parameters=("film0.c_T",))
    with pytest.raises(ValueError, match="parameters"):
        branch_derivatives(mono, k, parameters=("film2.c_T",))
