"""Extreme and hostile input to the forward models: a valid answer or a clear error, never
another exception, an overflow warning or a NaN in a reported root.

Property-based (hypothesis, derandomised): materials, adhesions, springs and wavenumbers
drawn log-uniformly across and far beyond the physical range, mixed with physical values
so that valid monolayers are drawn too.
"""
import math
import warnings

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from helpers.cases import SILICA, silica
from monofit.models import (
    MODELS,
    DispersionError,
    Material,
    Monolayer,
    contact_stiffness,
    resonances,
    solve,
    solve_batch,
)
from monofit.models.spheres import free_motions, sphere_block
from monofit.models.system import PACKINGS

EDGES = (0.0, 5e-324, 1e-308, 1e-300, 1e300, 1e308, 1.7976931348623157e308)


def log_uniform(lo_exp, hi_exp):
    return st.floats(lo_exp, hi_exp).map(lambda e: 10.0**e)


#: Far beyond any physical range: log-uniform over 1e-300..1e300 or a floating-point edge.
wild = st.one_of(log_uniform(-300, 300), st.sampled_from(EDGES))
#: Physical ranges (SI) of each input.
PHYSICAL = {
    "sphere_density": log_uniform(2, 5), "sphere_modulus": log_uniform(6, 12),
    "substrate_density": log_uniform(2, 5), "substrate_modulus": log_uniform(6, 12),
    "diameter": log_uniform(-8, -2), "adhesion": log_uniform(-3, 0),
}
poisson = st.floats(-0.999, 0.499)
bad_poisson = st.sampled_from((-1.0, 0.5, 0.7, math.nan, math.inf))


@st.composite
def materials_and_adhesion(draw):
    """Physical values with none, some or all of them replaced by wild ones."""
    values = {name: draw(strategy) for name, strategy in PHYSICAL.items()}
    n_wild = draw(st.sampled_from((0, 0, 1, 1, 2, len(PHYSICAL))))
    for name in draw(st.permutations(sorted(PHYSICAL)))[:n_wild]:
        values[name] = draw(wild)
    nu = [draw(bad_poisson) if draw(st.integers(0, 9)) == 0 else draw(poisson) for _ in range(2)]
    return values, nu


@st.composite
def wavenumbers(draw):
    """1-3 wavenumbers (rad/m): physical (1e3..1e7), wild, or both."""
    return draw(st.lists(st.one_of(log_uniform(3, 7), wild), min_size=1, max_size=3))


@st.composite
def spring_sets(draw):
    """K_N, K_S, G_N, G_S (N/m): silica's scaled by 1e-3..1e3, some replaced by wild ones."""
    base = silica(True).stiffness
    values = {name: getattr(base, name) * draw(log_uniform(-3, 3))
              for name in ("K_N", "K_S", "G_N", "G_S")}
    n_wild = draw(st.sampled_from((0, 0, 1, 2, 4)))
    for name in draw(st.permutations(sorted(values)))[:n_wild]:
        values[name] = draw(wild)
    return values


def n_free(mono, k):
    """Sphere motions no spring resists (rolling; pure Q or R theta), per k, from their
    Rayleigh quotients on the discrete lattice at the rigid solver's zero tolerance."""
    block = sphere_block(mono, np.asarray(k, float), "discrete")
    inv = 1 / np.sqrt(block.mass)
    lam = np.linalg.eigvalsh(inv[:, None] * block.stiffness * inv[None, :])
    return free_motions(block, 1e-13 * np.max(np.abs(lam), axis=1))


def check_answer(d, n_dofs, mono=None):
    """Finite roots first, ascending, NaN padding only after them; finite mode shapes;
    rigid-discrete: three branches less the free motions."""
    omega = d.omega
    n = np.sum(~np.isnan(omega), axis=1)
    assert np.all(np.isnan(omega) == (np.arange(omega.shape[1])[None, :] >= n[:, None]))
    roots = omega[~np.isnan(omega)]
    assert np.all(np.isfinite(roots)) and np.all(roots > 0)
    assert np.all(np.diff(omega, axis=1)[~np.isnan(omega[:, 1:])] >= 0)
    assert np.all(np.isfinite(d.modes[~np.isnan(omega)]))
    if d.model.startswith("rigid"):
        assert np.all(n <= n_dofs)
    if d.model == "rigid-discrete" and mono is not None:
        assert np.all(n == n_dofs - n_free(mono, d.k))


def solve_or_refuse(build, k, model):
    """Build the monolayer and solve; ValueError and DispersionError are clean refusals."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")          # an overflow warning fails the test
        try:
            mono = build()
            r = resonances(mono)
            frequencies = [v for name, v in r.items() if name.startswith("f_")]
            assert all(math.isfinite(v) and v >= 0 for v in frequencies)
            d = solve(mono, k, model)
        except (ValueError, DispersionError) as error:
            assert str(error)
            event(f"refused: {type(error).__name__}")
            return None
    check_answer(d, 3, mono)
    event(f"answered: {model}")
    return d


SETTINGS = {"max_examples": 100, "deadline": None, "derandomize": True, "database": None,
            "suppress_health_check": [HealthCheck.too_slow]}


@settings(**SETTINGS)
@given(inputs=materials_and_adhesion(), interacting=st.booleans(),
       packing=st.sampled_from(sorted(PACKINGS)), k=wavenumbers(), model=st.sampled_from(MODELS))
def test_materials_and_adhesion_answer_or_refuse(inputs, interacting, packing, k, model):
    values, nu = inputs

    def build():
        sphere = Material(values["sphere_density"], values["sphere_modulus"], nu[0])
        substrate = Material(values["substrate_density"], values["substrate_modulus"], nu[1])
        return Monolayer.from_adhesion(sphere, substrate, values["diameter"], values["adhesion"],
                                       interacting=interacting, packing=packing)

    solve_or_refuse(build, k, model)


@settings(**SETTINGS)
@given(values=spring_sets(), k=wavenumbers(), model=st.sampled_from(MODELS))
def test_springs_answer_or_refuse(values, k, model):
    base = silica(True)
    solve_or_refuse(lambda: base.with_stiffness(**values), k, model)


@pytest.mark.parametrize("k", [1e300, 1e-300, 1e200, 1e-200])
@pytest.mark.parametrize("model", MODELS)
def test_unrepresentable_wavenumbers_raise_dispersion_error(model, k, interacting):
    if model.startswith("rigid") and (k < 1 or model == "rigid-discrete"):
        d = solve(interacting, [k], model)      # the lattice alone: exact at any k
        check_answer(d, 3)
        return
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(DispersionError, match="rad/m"):
            solve(interacting, [k], model)


@pytest.mark.parametrize("make, match", [
    (lambda: Material(2200.0, 1e-308, 0.17), "shear modulus mu = .* youngs_modulus = 1e-308"),
    (lambda: Material(1e-300, 73e9, 0.17), "shear wave speed c_T = inf .* density = 1e-300"),
    (lambda: Material(1e300, 1e-300, 0.17), "c_T"),
    (lambda: contact_stiffness(SILICA, SILICA, 1.08e-6, 1e-308), "F_DMT .* 1e-308"),
    (lambda: contact_stiffness(SILICA, SILICA, 1.08e-6, 1e308), "F_DMT .* 1e\\+308"),
    (lambda: contact_stiffness(SILICA, SILICA, 1.08e-6, 1e200), "contact radius a .* not smaller"),
    (lambda: contact_stiffness(Material(2200.0, 1e308, 0.17), SILICA, 1.08e-6, 0.063),
     "contact radius a"),
    (lambda: Monolayer.from_adhesion(SILICA, SILICA, 1e-300, 0.063), "contact radius a = 0.0"),
    (lambda: Monolayer(SILICA, SILICA, 1e-110, 1e-220, 1.0, 1.0), "sphere mass m .* 1e-110"),
    (lambda: silica(True).with_stiffness(K_N=1e300), "squared frequency K_N / m .* 1e\\+300"),
    (lambda: silica(True).with_stiffness(G_S=1e300), "squared frequency G_S / m"),
])
def test_extreme_physical_input_names_the_quantity(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_heavy_spheres_have_finite_resonances():
    """Dense spheres: m J overflows in the textbook quadratic; the scaled one does not."""
    heavy = Material(1e200, 73e9, 0.17)
    mono = Monolayer.from_adhesion(heavy, SILICA, 1e-2, 0.063)
    r = resonances(mono)
    light = resonances(Monolayer.from_adhesion(Material(2200.0, 73e9, 0.17), SILICA, 1e-2, 0.063))
    # omega^2 scales as 1/density at fixed springs.
    for name in ("f_N_Hz", "f_S_Hz", "f_RH_Hz", "f_HR_Hz"):
        assert math.isfinite(r[name])
        assert r[name] == pytest.approx(light[name] * math.sqrt(2200.0 / 1e200), rel=1e-12)


@settings(**SETTINGS)
@given(values=spring_sets(), zero=st.sets(st.sampled_from(("K_S", "G_N", "G_S"))),
       k=wavenumbers(), model=st.sampled_from(("rigid-discrete", "rigid-effective")))
def test_rigid_base_counts_every_branch_or_refuses(values, zero, k, model):
    """No branch dropped as a 'zero mode' unless the spheres can truly move freely."""
    values = {name: 0.0 if name in zero else v for name, v in values.items()}
    solve_or_refuse(lambda: silica(True).with_stiffness(**values), k, model)


@settings(**{**SETTINGS, "max_examples": 60})
@given(values=spring_sets(), k=wavenumbers(), model=st.sampled_from(MODELS))
def test_batch_springs_answer_or_refuse(values, k, model):
    """Springs given per parameter set bypass `Monolayer`'s checks: the solver's own
    checks must still answer cleanly."""
    base = silica(True)
    springs = {name: np.array([v, getattr(base, name)]) for name, v in values.items()}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            omega = solve_batch(base, k, model, springs)
        except (ValueError, DispersionError) as error:
            assert str(error)
            return
    roots = omega[~np.isnan(omega)]
    assert np.all(np.isfinite(roots)) and np.all(roots > 0)
    n = np.sum(~np.isnan(omega), axis=2)
    assert np.all(np.isnan(omega) == (np.arange(omega.shape[2]) >= n[..., None]))
