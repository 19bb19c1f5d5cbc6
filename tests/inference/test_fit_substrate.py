"""The substrate half-space's wave speeds as nuisance parameters: peaks made with monofit.models
on a substrate 0.5 % faster than the scene says."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers.fitcases import scene_file, substrate_case
from monofit import load_scene
from monofit.inference.least_squares import least_squares
from monofit.inference.likelihood import PeakLikelihood
from monofit.inference.params import build_problem, material_from_speeds
from monofit.models import Material

FREE_SPEEDS = ('[fit]\nparameterisation = "stiffness"\n'
               "[fit.substrate_c_L_m_per_s]\n[fit.substrate_c_T_m_per_s]\n")


def test_material_from_speeds_inverts_the_speeds():
    for nu in (-0.5, 0.0, 0.17, 0.34, 0.49):
        material = Material(2200.0, 73e9, nu)
        again = material_from_speeds(material.density, material.c_L, material.c_T)
        assert_allclose([again.youngs_modulus, again.poisson_ratio], [73e9, nu],
                        rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="must"):
        material_from_speeds(2200.0, 1.1 * 3000.0, 3000.0)   # c_L / c_T below sqrt(4/3)


def test_the_speeds_are_off_by_default_and_normal_about_the_scene_when_asked(tmp_path):
    scene, peaks = substrate_case(tmp_path, np.random.default_rng(4),
                                  wavelengths=(2e-6, 10e-6))
    assert not build_problem(scene, peaks, "elastic-longwave").substrate_names
    scene, peaks = substrate_case(tmp_path, np.random.default_rng(4), fit=FREE_SPEEDS,
                                  wavelengths=(2e-6, 10e-6))
    problem = build_problem(scene, peaks, "elastic-longwave")
    sub = scene.monolayer.substrate
    for name, centre in (("substrate_c_L_m_per_s", sub.c_L), ("substrate_c_T_m_per_s", sub.c_T)):
        prior = problem.free[problem.names.index(name)].prior
        assert (prior.kind, prior.loc) == ("normal", centre)
        assert_allclose(prior.scale, 0.003 * centre, rtol=1e-12)
    values = problem.values(problem.start_u[None, :] + 0.01)   # speeds 1 % up (u = ln c)
    moved = problem.monolayer_at(values, 0).substrate
    assert_allclose([moved.c_L, moved.c_T, moved.density],
                    [1.01005017 * sub.c_L, 1.01005017 * sub.c_T, sub.density], rtol=1e-8)


def _coat_with_aluminium(path):
    """Put a 100 nm aluminium film under the spheres of the scene file at `path`."""
    path.write_text(path.read_text().replace(
        "[monolayer]", "[[substrate.layers]]\nthickness_m = 1e-7\ndensity_kg_m3 = 2700.0\n"
        "youngs_modulus_Pa = 70e9\npoisson_ratio = 0.35\n\n[monolayer]", 1))


def test_the_speeds_of_a_coated_substrate_are_the_half_space_s(tmp_path):
    path = scene_file(tmp_path, model="elastic-longwave", fit=FREE_SPEEDS)
    _coat_with_aluminium(path)
    scene = load_scene(path)
    _, peaks = substrate_case(tmp_path, np.random.default_rng(4), wavelengths=(2e-6,))
    problem = build_problem(scene, peaks, "elastic-longwave")
    values = problem.values(problem.start_u[None, :] + 0.01)   # speeds 1 % up (u = ln c)
    moved = problem.monolayer_at(values, 0)
    sub = scene.monolayer.substrate
    assert moved.layers == scene.monolayer.layers                # the film stays the scene's
    assert_allclose([moved.substrate.c_L, moved.substrate.c_T],
                    [1.01005017 * sub.c_L, 1.01005017 * sub.c_T], rtol=1e-8)


@pytest.mark.slow
def test_the_nuisance_speeds_recover_springs_and_substrate(tmp_path):
    """True speeds 0.5 % above the scene's (1.7 prior sd of 0.3 %), sigma 0.2 MHz. With the
    nuisance: K_N, K_S, c_L and c_T inside their 95 % intervals (2 sd), no peak flagged.
    Without it the Rayleigh-like branch sits 40 sigma off at 2 um: the springs stay within
    0.1 % (the sphere lines carry them), but a third or more of the peaks are flagged as
    outliers, and the model is wrong on every one of them."""
    rng = np.random.default_rng(4)
    scene, peaks = substrate_case(tmp_path, rng, fit=FREE_SPEEDS)
    problem = build_problem(scene, peaks, "elastic-longwave")
    like = PeakLikelihood(problem, peaks)
    result = least_squares(like, np.random.default_rng(0), n_candidates=32, n_starts=2)
    assert result.success
    for name in problem.names:
        assert abs(result.values[name] - peaks.truth[name]) < 2 * result.stderr[name], name
    q = like.terms(result.u[None, :]).outlier_probability[0]
    assert np.all(q < 0.5)

    scene0, _ = substrate_case(tmp_path, np.random.default_rng(4))
    plain = PeakLikelihood(build_problem(scene0, peaks, "elastic-longwave"), peaks)
    nominal = least_squares(plain, np.random.default_rng(0), n_candidates=32, n_starts=2)
    q0 = plain.terms(nominal.u[None, :]).outlier_probability[0]
    assert np.mean(q0 > 0.5) >= 1 / 3


def test_the_parameterisation_comparison_keeps_the_substrate_and_spread_tables(tmp_path):
    from monofit.inference.param_choice import Candidate, candidate_scene

    fit = "[fit.substrate_c_T_m_per_s]\n[fit.stiffness_spread]\nfixed = true\nvalue = 0.1\n"
    scene = load_scene(scene_file(tmp_path, model="elastic-longwave", fit="[fit]\n" + fit))
    isolated = candidate_scene(scene, Candidate("adhesion", False)).fit.parameters
    assert {"substrate_c_T_m_per_s", "stiffness_spread"} <= set(isolated)
    # Interacting candidates cannot take a spread (isolated spheres only): not passed on.
    interacting = candidate_scene(scene, Candidate("stiffness", True)).fit.parameters
    assert "substrate_c_T_m_per_s" in interacting and "stiffness_spread" not in interacting


FREE_SPEEDS_ADHESION = ('[fit]\nparameterisation = "adhesion"\n'
                        "[fit.substrate_c_L_m_per_s]\n[fit.substrate_c_T_m_per_s]\n")


def test_the_adhesion_springs_are_those_of_each_set_s_substrate(tmp_path):
    # DMT/Mindlin against E*, G* of the sphere and the set's half-space (its free speeds),
    # computed here directly with monofit.models.contact_stiffness.
    from monofit.models import contact_stiffness

    scene, peaks = substrate_case(tmp_path, np.random.default_rng(4), fit=FREE_SPEEDS_ADHESION,
                                  wavelengths=(2e-6, 10e-6))
    problem = build_problem(scene, peaks, "elastic-longwave")
    assert problem.is_adhesion and problem.contact_from_parameters
    mono = scene.monolayer
    u = problem.start_u[None, :] + np.array([[0.0] * problem.ndim, [0.0] * problem.ndim])
    u[1, [problem.names.index("substrate_c_L_m_per_s"),
          problem.names.index("substrate_c_T_m_per_s")]] += np.log(1.005)
    values = problem.values(u)
    derived = problem.derived(values)
    for i in range(2):
        substrate = material_from_speeds(mono.substrate.density,
                                         values["substrate_c_L_m_per_s"][i],
                                         values["substrate_c_T_m_per_s"][i])
        direct = contact_stiffness(mono.sphere, substrate, mono.diameter,
                                   float(values["work_of_adhesion_J_m2"][i]), 1.0,
                                   interacting=False)
        assert_allclose([derived["K_N_N_per_m"][i], derived["K_S_N_per_m"][i]],
                        [direct.K_N, direct.K_S], rtol=1e-12)
    # both speeds 0.5 % up: E 1 % up at the same nu, K_N 0.33 % stiffer at the same w
    assert_allclose(derived["K_N_N_per_m"][1] / derived["K_N_N_per_m"][0], 1.00332, rtol=2e-4)
    springs = problem.springs(values)
    assert_allclose(springs["K_N"], derived["K_N_N_per_m"], rtol=0)


def test_the_adhesion_springs_of_a_coated_substrate_stay_the_film_s(tmp_path):
    path = scene_file(tmp_path, model="elastic-longwave", fit=FREE_SPEEDS_ADHESION)
    _coat_with_aluminium(path)
    scene = load_scene(path)
    _, peaks = substrate_case(tmp_path, np.random.default_rng(4), wavelengths=(2e-6,))
    problem = build_problem(scene, peaks, "elastic-longwave")
    assert not problem.contact_from_parameters       # the spheres touch the film
    u = problem.start_u[None, :] + 0.01
    values = problem.values(u)
    cube = np.cbrt(values["work_of_adhesion_J_m2"])
    assert_allclose(problem.derived(values)["K_N_N_per_m"],
                    problem.unit_springs["K_N"] * cube, rtol=0)


def test_the_leaky_split_follows_each_set_s_shear_speed(tmp_path):
    # A peak 0.2 % above the nominal shear line c_T k / 2 pi: solved leaky at the nominal
    # c_T (its line has a half width), bound where the set's c_T is 1 % higher (it lies
    # below that set's line, where no leaky branch is sought).
    from monofit.formats.peaks import Peaks

    scene, base = substrate_case(tmp_path, np.random.default_rng(4), fit=FREE_SPEEDS,
                                 wavelengths=(2e-6, 10e-6))
    k_line = 2 * np.pi / 24e-6    # the line at 157 MHz: the rotational branch (235 MHz) leaky
    f_above = 1.002 * scene.monolayer.substrate.c_T * k_line / (2 * np.pi)
    peaks = Peaks(k_rad_per_m=np.append(base.k_rad_per_m, k_line),
                  f_Hz=np.append(base.f_Hz, f_above),
                  sigma_Hz=np.append(base.sigma_Hz, 0.2e6))
    problem = build_problem(scene, peaks, "elastic-longwave")
    likelihood = PeakLikelihood(problem, peaks)
    column = list(likelihood.k_unique).index(k_line)
    assert likelihood.leaky_k[column] and likelihood.leaky_k.sum() == 1
    nominal = problem.start_u.copy()
    faster = nominal.copy()
    faster[problem.names.index("substrate_c_T_m_per_s")] += np.log(1.01)
    terms = likelihood.terms(np.stack([nominal, faster]))
    half = np.nan_to_num(terms.halfwidth_model_Hz[:, -1, :], nan=0.0)
    assert half[0].max() > 0.0         # a leaky pole at the nominal c_T
    assert half[1].max() == 0.0        # bound branches only on the faster substrate
    # the bound branches themselves are the same either way
    bound = PeakLikelihood(problem, peaks, leaky=False).terms(faster[None, :])
    assert_allclose(np.sort(terms.f_model_Hz[1, -1][np.isfinite(terms.f_model_Hz[1, -1])]),
                    np.sort(bound.f_model_Hz[0, -1][np.isfinite(bound.f_model_Hz[0, -1])]),
                    rtol=1e-12)
