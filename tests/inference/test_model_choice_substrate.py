"""The model choice where the substrate's speeds are nuisance parameters: the leaky split
covers the slowest shear speed the fit allows (a peak just below the scene's c_T k but above
that of an allowed substrate is compared on the leaky solve), the discrepancies move by a
few percent of themselves when the speeds move by three prior sd (so the choice on the
nominal substrate stands), and the speeds the fit allows come from its prior."""
import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import stats

from monofit.formats.benchmarks import benchmark_files
from monofit.formats.peaks import read_peaks
from monofit.formats.scene import load_scene
from monofit.inference.model_choice import choose_model
from monofit.inference.params import SUBSTRATE_RELATIVE_SD, build_problem, material_from_speeds
from monofit.inference.scene_fit import (
    SHEAR_PRIOR_TAIL,
    _choice_sigma,
    fit_choice,
    fit_shear_speeds,
)


@pytest.fixture(scope="module")
def leaky():
    """silica-leaky: bulk-wave lines within 0.3 % below and above its c_T k."""
    scene_path, peaks_path = benchmark_files("silica-leaky")
    return load_scene(scene_path), read_peaks(peaks_path)


def test_peaks_below_the_nominal_line_above_an_allowed_one_are_compared_leaky(leaky):
    scene, peaks = leaky
    k, f = peaks.k_rad_per_m, peaks.f_Hz
    sigma = _choice_sigma(scene, peaks)
    c_T = scene.monolayer.substrate.c_T
    slow = c_T * (1.0 - 3.09 * SUBSTRATE_RELATIVE_SD)
    nominal = choose_model(scene.monolayer, k, f, sigma)
    allowed = choose_model(scene.monolayer, k, f, sigma, shear_speeds=[slow, c_T, 1.01 * c_T])
    # counted independently: f > c k / 2 pi
    assert nominal.n_leaky_peaks == int(np.sum(f > c_T * k / (2 * math.pi)))
    assert allowed.n_leaky_peaks == int(np.sum(f > slow * k / (2 * math.pi)))
    assert allowed.n_leaky_peaks > nominal.n_leaky_peaks
    assert f"c_T = {slow:.6g} m/s" in allowed.reason
    assert allowed.model == nominal.model


def test_speeds_no_slower_than_the_scene_s_change_nothing(leaky):
    scene, peaks = leaky
    sigma = _choice_sigma(scene, peaks)
    c_T = scene.monolayer.substrate.c_T
    nominal = choose_model(scene.monolayer, peaks.k_rad_per_m, peaks.f_Hz, sigma)
    faster = choose_model(scene.monolayer, peaks.k_rad_per_m, peaks.f_Hz, sigma,
                          shear_speeds=[c_T, 1.01 * c_T])
    assert (faster.model, faster.reason, faster.n_leaky_peaks, faster.discrepancy_sigma) == (
        nominal.model, nominal.reason, nominal.n_leaky_peaks, nominal.discrepancy_sigma)
    with pytest.raises(ValueError, match="shear_speeds"):
        choose_model(scene.monolayer, peaks.k_rad_per_m, peaks.f_Hz, sigma,
                     shear_speeds=[-1.0])


@pytest.mark.parametrize("name", ["silica-substrate-off-nominal", "silica-weak-sphere-springs"])
def test_the_discrepancies_barely_move_with_the_substrate(name):
    """Speeds 0.9 % (three prior sd) off: every model's discrepancy from the reference
    within 10 % of its value on the scene's substrate, and the same model chosen."""
    scene_path, peaks_path = benchmark_files(name)
    scene, peaks = load_scene(scene_path), read_peaks(peaks_path)
    sigma = _choice_sigma(scene, peaks)
    sub = scene.monolayer.substrate
    nominal = choose_model(scene.monolayer, peaks.k_rad_per_m, peaks.f_Hz, sigma)
    assert max(nominal.discrepancy_sigma.values()) > 1.0   # something to compare
    for factor in (1.0 - 3 * SUBSTRATE_RELATIVE_SD, 1.0 + 3 * SUBSTRATE_RELATIVE_SD):
        moved = dataclasses.replace(scene.monolayer, substrate=material_from_speeds(
            sub.density, factor * sub.c_L, factor * sub.c_T))
        other = choose_model(moved, peaks.k_rad_per_m, peaks.f_Hz, sigma)
        assert other.model == nominal.model
        assert other.discrepancy_sigma.keys() == nominal.discrepancy_sigma.keys()
        for label, value in nominal.discrepancy_sigma.items():
            assert other.discrepancy_sigma[label] == pytest.approx(value, rel=0.1), label


def test_the_speeds_the_fit_allows_come_from_its_prior():
    scene_path, peaks_path = benchmark_files("silica-substrate-off-nominal")
    scene, peaks = load_scene(scene_path), read_peaks(peaks_path)
    problem = build_problem(scene, peaks, "elastic-longwave")
    spec = scene.fit.parameters["substrate_c_T_m_per_s"]
    c_T = scene.monolayer.substrate.c_T
    loc, scale = ((spec.prior.loc, spec.prior.scale) if spec.prior is not None
                  else (c_T, SUBSTRATE_RELATIVE_SD * c_T))
    speeds = fit_shear_speeds(problem)
    assert_allclose(speeds, stats.norm.ppf([SHEAR_PRIOR_TAIL, 1 - SHEAR_PRIOR_TAIL], loc, scale),
                    rtol=1e-9)
    # a fit without the nuisance parameter: none; one holding c_T: that value
    bare_scene = dataclasses.replace(scene, fit=dataclasses.replace(scene.fit, parameters={
        k: v for k, v in scene.fit.parameters.items() if not k.startswith("substrate_")}))
    assert fit_shear_speeds(build_problem(bare_scene, peaks, "elastic-longwave")) is None
    held = dataclasses.replace(spec, fixed=True, value=0.995 * c_T, prior=None)
    held_scene = dataclasses.replace(scene, fit=dataclasses.replace(scene.fit, parameters={
        **scene.fit.parameters, "substrate_c_T_m_per_s": held}))
    assert_allclose(fit_shear_speeds(build_problem(held_scene, peaks, "elastic-longwave")),
                    [0.995 * c_T], rtol=1e-12)
    # the scene's choice reads them (the reason names the slowest only where a peak needs it)
    choice = fit_choice(scene, peaks, "auto", shear_speeds=speeds)
    assert choice.model == fit_choice(scene, peaks, "auto").model
