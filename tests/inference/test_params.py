"""Fit parameters: the table, priors, parameterisations and the scene's [fit] table."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import integrate

import monofit.models
from helpers.fitcases import scene_file, vertical_case
from monofit import InputError, load_scene
from monofit.formats.parameters import PARAMETER_TABLE, label
from monofit.inference.params import (
    DEFAULT_OUTLIER_FRACTION,
    FitParameter,
    Prior,
    build_problem,
)


def test_table_has_label_and_unit_for_every_parameter():
    for name, info in PARAMETER_TABLE.items():
        assert info.name == name
        assert info.latex.startswith("$") and info.latex.endswith("$")
        if name in ("outlier_fraction", "bulk_line_fraction", "stiffness_spread"):
            # pure numbers: the label is the symbol alone
            assert info.unit == "" and label(name) == info.latex
        else:
            assert name.endswith(info.unit.replace("/", "_per_").replace("^2", "2")
                                 .replace("J_per_m2", "J_m2"))
            assert label(name) == f"{info.latex} (${info.unit_latex}$)"


PRIORS = [
    Prior("uniform", 2.0, 5.0),
    Prior("log-uniform", 10.0, 1e4),
    Prior("normal", 0.5, 3.0, loc=1.0, scale=0.7),
    Prior("log-normal", 100.0, 2000.0, loc=500.0, scale=0.4),
]


@pytest.mark.parametrize("prior", PRIORS, ids=lambda p: p.kind)
def test_prior_is_normalised_and_ppf_inverts_it(prior):
    density = lambda x: math.exp(prior.logpdf(x))
    total, _ = integrate.quad(density, prior.lower, prior.upper, limit=200)
    assert_allclose(total, 1.0, rtol=1e-8)
    for q in (0.1, 0.5, 0.9):
        mass, _ = integrate.quad(density, prior.lower, float(prior.ppf(q)), limit=200)
        assert_allclose(mass, q, rtol=1e-7)
    assert prior.logpdf(prior.lower * 0.99 if prior.lower > 0 else -1.0) == -np.inf
    assert prior.logpdf(prior.upper * 1.01) == -np.inf


@pytest.mark.parametrize("prior", PRIORS[1:], ids=lambda p: p.kind)
def test_log_space_density_carries_the_jacobian(prior):
    parameter = FitParameter("K_N_N_per_m", prior, start=float(prior.ppf(0.5)), log=True)
    low, high = parameter.u_bounds
    total, _ = integrate.quad(lambda u: math.exp(parameter.log_prior_u(u)), low, high,
                              limit=200)
    assert_allclose(total, 1.0, rtol=1e-8)


def test_default_problem_interacting(tmp_path):
    scene = load_scene(scene_file(tmp_path, interacting=True, model="elastic-full"))
    _, peaks = vertical_case(tmp_path, np.random.default_rng(1))
    problem = build_problem(scene, peaks, "elastic-full")
    assert problem.names == ("K_N_N_per_m", "K_S_N_per_m", "G_N_N_per_m", "G_S_N_per_m")
    assert dict(problem.fixed) == {"outlier_fraction": DEFAULT_OUTLIER_FRACTION}
    monolayer = scene.monolayer
    assert_allclose(problem.start_u, np.log([monolayer.K_N, monolayer.K_S, monolayer.G_N,
                                             monolayer.G_S]), rtol=1e-15)
    for parameter in problem.free:
        assert parameter.prior.kind == "log-uniform"
        assert_allclose(parameter.prior.upper / parameter.prior.lower, 900.0, rtol=1e-12)


def test_default_problem_isolated_without_sigma_has_jitter(tmp_path, rng):
    scene, peaks = vertical_case(tmp_path, rng, with_sigma=False)
    problem = build_problem(scene, peaks, scene.model)
    assert problem.names == ("K_N_N_per_m", "K_S_N_per_m", "jitter_Hz")


@pytest.mark.parametrize("interacting", [False, True])
def test_adhesion_springs_follow_dmt_mindlin(tmp_path, rng, interacting):
    scene = load_scene(scene_file(tmp_path, interacting=interacting, model="elastic-full",
                                  fit='[fit]\nparameterisation = "adhesion"\n'))
    _, peaks = vertical_case(tmp_path, rng)
    problem = build_problem(scene, peaks, "elastic-full")
    expected_names = ("work_of_adhesion_J_m2", "sphere_work_of_adhesion_J_m2")
    assert problem.names == (expected_names if interacting else expected_names[:1])
    works = np.array([0.01, 0.063, 0.4])
    u = np.log(np.column_stack([works, works[::-1]])[:, : problem.ndim])
    springs = problem.springs(problem.values(u))
    for i, w in enumerate(works):
        w_ss = works[::-1][i]
        direct = monofit.models.contact_stiffness(scene.monolayer.sphere, scene.monolayer.substrate,
                                          scene.monolayer.diameter, w, w_ss,
                                          interacting=interacting)
        assert_allclose(springs["K_N"][i], direct.K_N, rtol=1e-12)
        assert_allclose(springs["K_S"][i], direct.K_S, rtol=1e-12)
        if interacting:
            assert_allclose(springs["G_N"][i], direct.G_N, rtol=1e-12)
            assert_allclose(springs["G_S"][i], direct.G_S, rtol=1e-12)
    assert problem.derived_names == (("K_N_N_per_m", "K_S_N_per_m", "G_N_N_per_m",
                                      "G_S_N_per_m") if interacting else
                                     ("K_N_N_per_m", "K_S_N_per_m"))


FIT_TABLE = """
[fit]
parameterisation = "stiffness"
jitter = "auto"
n_walkers = 16
max_steps = 3000
seed = 5
n_starts = 2

[fit.K_N_N_per_m]
min = 100.0
max = 5000.0
prior = "uniform"

[fit.K_S_N_per_m]
fixed = true
value = 850.0

[fit.outlier_fraction]
fixed = false
max = 0.3
prior = "uniform"
"""


def test_fit_table_is_read(tmp_path, rng):
    scene = load_scene(scene_file(tmp_path, fit=FIT_TABLE))
    fit = scene.fit
    assert (fit.parameterisation, fit.jitter, fit.n_walkers, fit.max_steps, fit.seed,
            fit.n_starts) == ("stiffness", None, 16, 3000, 5, 2)
    _, peaks = vertical_case(tmp_path, rng)
    problem = build_problem(scene, peaks, scene.model)
    assert problem.names == ("K_N_N_per_m", "outlier_fraction")
    assert dict(problem.fixed) == {"K_S_N_per_m": 850.0}
    k_n, eps = problem.free
    assert (k_n.prior.kind, k_n.prior.lower, k_n.prior.upper, k_n.log) == (
        "uniform", 100.0, 5000.0, True)
    assert (eps.prior.kind, eps.prior.lower, eps.prior.upper, eps.log) == (
        "uniform", 0.0, 0.3, False)


def test_normal_prior_table(tmp_path, rng):
    fit = ('[fit.K_N_N_per_m]\nprior = {distribution = "normal", mean = 990.0, sd = 40.0}\n'
           '[fit.K_S_N_per_m]\nprior = {distribution = "log-normal", median = 900.0, '
           'sd_ln = 0.2}\n')
    scene = load_scene(scene_file(tmp_path, fit="[fit]\n" + fit))
    _, peaks = vertical_case(tmp_path, rng)
    k_n, k_s = build_problem(scene, peaks, scene.model).free
    assert (k_n.prior.kind, k_n.prior.loc, k_n.prior.scale) == ("normal", 990.0, 40.0)
    assert_allclose((k_n.prior.lower, k_n.prior.upper), (990 - 320, 990 + 320))
    assert (k_s.prior.kind, k_s.prior.loc, k_s.prior.scale) == ("log-normal", 900.0, 0.2)


@pytest.mark.parametrize("fit, message", [
    ("[fit]\nsampler = 1\n", "fit.sampler = 1: unknown key"),
    ('[fit]\nparameterisation = "springs"\n', "fit.parameterisation = 'springs'"),
    ("[fit]\njitter = 1\n", "fit.jitter = 1: must be true, false"),
    ("[fit]\nn_walkers = 7\n", "fit.n_walkers = 7: must be an even integer"),
    ("[fit]\nmax_steps = 0\n", "fit.max_steps = 0"),
    ("[fit.G_N_N_per_m]\nmin = 1.0\n", "fit.G_N_N_per_m"),
    ('[fit]\nparameterisation = "stiffness"\n[fit.work_of_adhesion_J_m2]\nmin = 1.0\n',
     "not a parameter of fit.parameterisation"),
    ("[fit.K_N_N_per_m]\nfixed = true\nmin = 1.0\n", "fit.K_N_N_per_m.min = 1.0: has no effect"),
    ("[fit.K_N_N_per_m]\nmin = 10.0\nmax = 5.0\n", "fit.K_N_N_per_m.max = 5.0: must be above"),
    ("[fit.K_N_N_per_m]\nmin = -1.0\n", "fit.K_N_N_per_m.min = -1.0: must be positive"),
    ('[fit.K_N_N_per_m]\nprior = "cauchy"\n', "fit.K_N_N_per_m.prior = 'cauchy'"),
    ('[fit.K_N_N_per_m]\nprior = {distribution = "normal", mean = 1.0}\n',
     "fit.K_N_N_per_m.prior.sd: missing required key"),
    ('[fit.K_N_N_per_m]\nvalue = 50.0\nmin = 100.0\n', "start value outside"),
    ('[fit.K_N_N_per_m]\nbounds = [1, 2]\n', "fit.K_N_N_per_m.bounds"),
])
def test_bad_fit_table_names_file_and_key(tmp_path, fit, message):
    path = scene_file(tmp_path, fit=fit if fit.startswith("[fit]") else "[fit]\n" + fit)
    with pytest.raises(InputError) as info:
        load_scene(path)
    assert str(path) in str(info.value)
    assert message in str(info.value)


def test_jitter_off_without_sigma_is_an_input_error(tmp_path, rng):
    scene, peaks = vertical_case(tmp_path, rng, fit="[fit]\njitter = false\n",
                                 with_sigma=False)
    with pytest.raises(InputError, match="fit.jitter = false"):
        build_problem(scene, peaks, scene.model)


def test_start_outside_bounds_is_an_input_error(tmp_path, rng):
    scene, peaks = vertical_case(tmp_path, rng, fit="[fit.K_N_N_per_m]\nmax = 500.0\n")
    with pytest.raises(InputError, match="start value .* outside the bounds"):
        build_problem(scene, peaks, scene.model)


def test_adhesion_with_stiffness_override_is_an_input_error(tmp_path, rng):
    path = scene_file(tmp_path, contact="work_of_adhesion_J_m2 = 0.063\nK_N_N_per_m = 900.0",
                      fit='[fit]\nparameterisation = "adhesion"\n')
    scene = load_scene(path)
    _, peaks = vertical_case(tmp_path, rng)
    with pytest.raises(InputError, match="contact.K_N_N_per_m overrides"):
        build_problem(scene, peaks, scene.model)


def test_adhesion_guess_inverted_from_stiffnesses(tmp_path, rng):
    reference = load_scene(scene_file(tmp_path, name="ref")).monolayer
    contact = f"K_N_N_per_m = {reference.K_N!r}\nK_S_N_per_m = {reference.K_S!r}"
    scene = load_scene(scene_file(tmp_path, contact=contact,
                                  fit='[fit]\nparameterisation = "adhesion"\n'))
    _, peaks = vertical_case(tmp_path, rng)
    (work,) = build_problem(scene, peaks, scene.model).free
    assert_allclose(work.start, 0.063, rtol=1e-12)
