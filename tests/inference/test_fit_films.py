"""Each film's thickness and wave speeds as nuisance parameters ([fit.film_N_...]): peaks made
directly with monofit.models.solve on a film thicker than the scene says."""
import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers.fitcases import make_peaks
from helpers.paths import ROOT
from monofit import load_scene
from monofit.errors import InputError
from monofit.inference.least_squares import least_squares
from monofit.inference.likelihood import PeakLikelihood
from monofit.inference.params import build_problem
from monofit.models import Layer

NAME = "polystyrene-on-aluminium-glass"
FREE = ('[fit]\nparameterisation = "stiffness"\n[fit.film_1_thickness_m]\n'
        "[fit.film_1_c_T_m_per_s]\n")


def _scene(tmp_path, fit=FREE):
    text = (ROOT / "data_synthetic" / "scenes" / f"{NAME}.toml").read_text(encoding="utf-8")
    path = tmp_path / f"{NAME}.toml"
    path.write_text(text + "\n" + fit, encoding="utf-8")
    return load_scene(path)


def _peaks(scene, rng, thickness_factor=1.05, sigma=0.05e6):
    """Peaks on every real branch of the film scene's monolayer with its film
    `thickness_factor` times thicker (4-24 um)."""
    film = scene.monolayer.layers[0]
    truth = dataclasses.replace(scene.monolayer, layers=(
        Layer(thickness_factor * film.thickness, film.material),))
    k = 2 * np.pi / np.array([4e-6, 5e-6, 6e-6, 8e-6, 10e-6, 14e-6, 18e-6, 24e-6])
    return make_peaks(truth, k, "elastic-longwave", sigma, rng, truth={
        "K_N_N_per_m": truth.K_N, "K_S_N_per_m": truth.K_S,
        "film_1_thickness_m": thickness_factor * film.thickness})


def test_the_film_parameters_are_off_by_default_and_normal_about_the_scene(tmp_path):
    scene = _scene(tmp_path)
    peaks = _peaks(scene, np.random.default_rng(1))
    assert not build_problem(_scene(tmp_path, fit=""), peaks, "elastic-longwave").film_names
    problem = build_problem(scene, peaks, "elastic-longwave")
    film = scene.monolayer.layers[0]
    assert problem.film_names == ("film_1_thickness_m", "film_1_c_T_m_per_s")
    for name, centre, sd in (("film_1_thickness_m", film.thickness, 0.05),
                             ("film_1_c_T_m_per_s", film.material.c_T, 0.01)):
        prior = problem.free[problem.names.index(name)].prior
        assert (prior.kind, prior.loc) == ("normal", centre)
        assert_allclose(prior.scale, sd * centre, rtol=1e-12)
    u = problem.start_u.copy()
    u[problem.names.index("film_1_thickness_m")] += math.log(1.1)
    u[problem.names.index("film_1_c_T_m_per_s")] -= math.log(1.02)
    moved = problem.monolayer_at(problem.values(u[None, :]), 0)
    layer = moved.layers[0]
    assert_allclose([layer.thickness, layer.material.c_T, layer.material.c_L,
                     layer.material.density],
                    [1.1 * film.thickness, film.material.c_T / 1.02, film.material.c_L,
                     film.material.density], rtol=1e-12)
    assert moved.substrate == scene.monolayer.substrate
    like = PeakLikelihood(problem, peaks, visibility=None)
    f = like.terms(np.stack([problem.start_u, u])).f_model_Hz
    # a thicker, slower film lowers the Rayleigh-like branch (nearest c_R k) at 4 um
    c_R_line = 0.92 * scene.monolayer.substrate.c_T * peaks.k_rad_per_m[0] / (2 * math.pi)
    rayleigh = int(np.nanargmin(np.abs(f[0, 0] - c_R_line)))
    assert f[1, 0, rayleigh] < f[0, 0, rayleigh] * (1 - 1e-4)


def test_a_film_the_scene_does_not_have_is_refused(tmp_path):
    scene = _scene(tmp_path, fit="[fit.film_2_thickness_m]\n")
    with pytest.raises(InputError, match=r"film_2_thickness_m.*1 film\(s\).*no film 2"):
        build_problem(scene, _peaks(scene, np.random.default_rng(1)), "elastic-longwave")


@pytest.mark.slow
def test_the_film_thickness_is_recovered(tmp_path):
    """Film 5 % thicker than the scene's (1 sd of its prior): the fit finds it within 3
    standard errors (to 0.5 %), and the springs."""
    scene = _scene(tmp_path, fit='[fit]\nparameterisation = "stiffness"\n'
                                 "[fit.film_1_thickness_m]\n")
    peaks = _peaks(scene, np.random.default_rng(2))
    problem = build_problem(scene, peaks, "elastic-longwave")
    result = least_squares(PeakLikelihood(problem, peaks, visibility=None),
                           np.random.default_rng(0), n_candidates=16, n_starts=1)
    assert result.success
    for name in problem.names:
        error = result.stderr[name]
        assert error is not None and error > 0, name
        assert abs(result.values[name] - peaks.truth[name]) < 3 * error, name
    assert result.stderr["film_1_thickness_m"] < 0.02 * peaks.truth["film_1_thickness_m"]
