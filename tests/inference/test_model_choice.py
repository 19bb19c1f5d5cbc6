"""The automatic model choice: the cheapest model the peaks cannot tell from the most
complete one."""

import dataclasses
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers.cases import k_crossing, silica
from helpers.paths import ROOT
from monofit import load_scene, read_peaks, synthesize
from monofit.inference.model_choice import (
    choose_model,
    most_complete_model,
    parameter_cloud,
)
from monofit.inference.scene_fit import fit_choice, fit_least_squares
from monofit.models import Layer, Material, solve
from monofit.models.stitched import crossover

DATA = ROOT / "data_synthetic"

EXPECTED = {
    "silica-isolated": "elastic-longwave",
    "silica-leaky": "elastic-longwave",      # isolated; its leaky peaks need leaky branches
    "silica-vertical": "elastic-longwave",
    "steel-beads-mm": "elastic-longwave",
    "weak-coupling": "elastic-longwave",
    # interacting: the discrete lattice on the elastic half-space, the reference itself (the
    # peaks extracted from traces tell the effective medium from it by tens of sigma and more)
    "silica-interacting": "elastic-discrete",
    "silica-hexagonal": "elastic-discrete",
    "polystyrene-on-aluminium": "elastic-discrete",
    "sparse-noisy": "elastic-discrete",
    "polystyrene-on-aluminium-glass": "elastic-longwave",   # isolated; the film kept
}


def choice_for(name):
    scene = load_scene(DATA / "scenes" / f"{name}.toml")
    peaks = read_peaks(DATA / "peaks" / f"{name}.csv")
    sigma = peaks.sigma_Hz if peaks.sigma_Hz is not None else scene.measurement.sigma_Hz
    return scene, peaks, sigma, choose_model(scene.monolayer, peaks.k_rad_per_m, peaks.f_Hz, sigma)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_benchmark_scene_choice(name):
    scene, _, _, choice = choice_for(name)
    assert choice.model == EXPECTED[name]
    if scene.monolayer.is_isolated:          # proven, not measured
        assert "elastic-full" not in choice.discrepancy_sigma
        assert "exact" in choice.reason
    assert choice.model in choice.summary()
    if scene.monolayer.layers:               # 200 nm of Al: ~20 sigma at the peaks
        assert not choice.layers_dropped and choice.film_shift_sigma > 10


def independent_discrepancy(mono, k, f, sigma, model, reference, cloud):
    """Max over parameter sets and peaks of |f_model - f_ref| / sigma, one solve at a time."""
    worst = 0.0
    for j in range(cloud["K_N"].size):
        m = mono.with_stiffness(**{n: float(v[j]) for n, v in cloud.items()})
        for ki, fi, si in zip(k, f, sigma):
            ref = solve(m, [ki], reference).f_Hz[0]
            ref = ref[np.isfinite(ref)]
            target = ref[np.argmin(np.abs(ref - fi))]
            own = solve(m, [ki], model).f_Hz[0]
            own = own[np.isfinite(own)]
            worst = max(worst, np.min(np.abs(own - target)) / si if own.size else np.inf)
    return worst


def test_reported_discrepancy_is_real():
    scene, peaks, sigma, choice = choice_for("silica-vertical")
    cloud = parameter_cloud(scene.monolayer)
    cloud = {n: cloud[n] for n in ("K_N", "K_S")}
    sig = np.broadcast_to(sigma, peaks.f_Hz.shape)
    expected = independent_discrepancy(scene.monolayer, peaks.k_rad_per_m, peaks.f_Hz, sig,
                                       "vertical", choice.reference, cloud)
    assert_allclose(choice.discrepancy_sigma["vertical"], expected, rtol=1e-9)


def _choice_below_crossover(lo, hi):
    mono = silica(True)
    k_c, _ = crossover(mono)
    k = np.linspace(lo, hi, 8) * min(k_c, k_crossing(mono))
    truth = solve(mono, k, "elastic-full")
    kk, jj = np.nonzero(np.isfinite(truth.omega))
    return choose_model(mono, k[kk], truth.f_Hz[kk, jj], 0.5e6)


def test_long_wave_model_not_good_enough_gives_elastic_full():
    """Interacting spheres measured at long periods only (30-90 um, below the crossover),
    where the long-wave model shifts the omega_RH crossing (paper, Fig. DR_RE_Compare) by
    ~5 MHz and the effective medium stays within 0.07 sigma of the discrete lattice."""
    choice = _choice_below_crossover(0.1, 0.3)
    assert choice.model == "elastic-full" and choice.reference == "elastic-discrete"
    assert choice.discrepancy_sigma["elastic-longwave"] > 1
    assert choice.discrepancy_sigma["elastic-full"] <= 0.1


def test_effective_medium_not_good_enough_near_the_crossover():
    """Closer to the crossing (periods 9.5-15 um, still below the stitch's k_c) the effective
    medium, the lattice's expansion to (k D)^2 with k D up to 0.7, misses the discrete
    lattice by megahertz (3 MHz): the reference itself is chosen."""
    choice = _choice_below_crossover(0.6, 0.95)
    assert choice.model == "elastic-discrete"
    assert 0.5e6 * choice.discrepancy_sigma["elastic-full"] > 1e6


def test_most_complete_model():
    assert most_complete_model(silica(False)) == "elastic-full"
    assert most_complete_model(silica(True)) == "elastic-discrete"


# --- films on the substrate: only what the peaks can see -----------------------------------

ALUMINIUM = Material(2700.0, 70e9, 0.35)


def coated(scene, thickness):
    """`scene` with an aluminium film of `thickness` (m) under its spheres (a film thinner
    than the contact radius warns: the springs stay those of the scene)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        mono = dataclasses.replace(scene.monolayer, layers=(Layer(thickness, ALUMINIUM),))
    return dataclasses.replace(scene, monolayer=mono)


def independent_film_shift(layered, k, f, sigma, model, cloud):
    """Max over parameter sets and peaks of |f_bare - f_layered| / sigma: each peak's nearest
    layered branch against the nearest bare one, one solve at a time."""
    bare = dataclasses.replace(layered, layers=())
    worst = 0.0
    for j in range(cloud["K_N"].size):
        springs = {n: float(v[j]) for n, v in cloud.items()}
        with_film, without = layered.with_stiffness(**springs), bare.with_stiffness(**springs)
        for ki, fi, si in zip(k, f, sigma):
            ref = solve(with_film, [ki], model).f_Hz[0]
            ref = ref[np.isfinite(ref)]
            target = ref[np.argmin(np.abs(ref - fi))]
            own = solve(without, [ki], model).f_Hz[0]
            own = own[np.isfinite(own)]
            worst = max(worst, np.min(np.abs(own - target)) / si)
    return worst


@pytest.mark.filterwarnings("ignore:the top layer:UserWarning")
@pytest.mark.parametrize("thickness, dropped", [(5e-9, True), (200e-9, False)])
def test_film_dropped_only_when_no_branch_moves_a_tenth_sigma(thickness, dropped):
    """5 nm of aluminium on silica under 0.5 MHz sigmas at periods of 19 to 50 um moves the
    branches by ~0.03 sigma (first order: 0.16 % of c_R per 100 nm at 20 um): dropped. 200 nm
    moves them by tens of sigma: kept. The shift reported is the one an independent
    peak-by-peak solve finds, and the reason names it."""
    base = load_scene(DATA / "scenes" / "silica-vertical.toml")
    peaks = read_peaks(DATA / "peaks" / "silica-vertical.csv")
    scene = coated(base, thickness)
    sigma = np.full(peaks.f_Hz.shape, 0.5e6)
    choice = choose_model(scene.monolayer, peaks.k_rad_per_m, peaks.f_Hz, sigma)
    assert choice.layers_dropped is dropped
    cloud = parameter_cloud(scene.monolayer)
    cloud = {n: cloud[n] for n in ("K_N", "K_S")}
    expected = independent_film_shift(scene.monolayer, peaks.k_rad_per_m, peaks.f_Hz, sigma,
                                      choice.reference, cloud)
    assert_allclose(choice.film_shift_sigma, expected, rtol=1e-6)
    if dropped:
        assert choice.film_shift_sigma <= 0.1
        assert choice.label == f"{choice.model} without layers"
        assert choice.label in choice.discrepancy_sigma
    else:
        assert choice.film_shift_sigma > 10
        assert not any("without layers" in key for key in choice.discrepancy_sigma)
    summary = choice.summary()
    word = "dropped" if dropped else "kept"
    assert f"substrate layers {word}" in summary
    assert f"{choice.film_shift_sigma:.3g} sigma" in summary


def test_no_film_says_nothing_about_layers():
    _, _, _, choice = choice_for("silica-vertical")
    assert choice.film_shift_sigma is None and not choice.layers_dropped
    assert "layers" not in choice.summary()


@pytest.mark.long
@pytest.mark.filterwarnings("ignore:the top layer:UserWarning")
@pytest.mark.parametrize("thickness, dropped", [(5e-9, True), (200e-9, False)])
def test_fit_choice_and_the_fitted_problem_follow_the_films(thickness, dropped):
    """`fit_choice` passes the decision on, and the least-squares problem then solves the
    bare half-space (same springs, same contact) or the coated one. The peaks are the
    direct path's, with the scene's 0.5 MHz sigma (the committed dataset, extracted from
    traces, has sigmas of kilohertz, under which 5 nm of aluminium is seen)."""
    base = load_scene(DATA / "scenes" / "silica-vertical.toml")
    peaks = synthesize(base)
    scene = coated(base, thickness)
    decision = fit_choice(scene, peaks)
    assert decision.layers_dropped is dropped
    assert ("substrate layers dropped" in decision.reason) is dropped
    named = fit_choice(scene, peaks, "elastic-full")
    assert not named.layers_dropped            # a named model keeps the films
    fitted = fit_least_squares(scene, peaks, seed=1, n_starts=1, n_candidates=16)
    assert fitted.layers_dropped is dropped
    assert bool(fitted.problem.monolayer.layers) is not dropped
    assert fitted.problem.monolayer.K_N == scene.monolayer.K_N
    if not dropped:                            # the fit that ignores the film, on request
        forced = fit_least_squares(scene, peaks, seed=1, n_starts=1, n_candidates=16,
                                   drop_layers=True)
        assert forced.layers_dropped and forced.problem.monolayer.layers == ()
        assert "substrate layers dropped: forced" in forced.model_choice
