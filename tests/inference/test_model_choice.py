"""The automatic model choice: the cheapest model the peaks cannot tell from the most
complete one."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cases import k_crossing, silica
from monofit import load_scene, read_peaks
from monofit.inference.model_choice import (
    choose_model,
    most_complete_model,
    parameter_cloud,
)
from monofit.models import solve
from monofit.models.stitched import crossover
from paths import ROOT

DATA = ROOT / "data_synthetic"

EXPECTED = {
    "silica-isolated": "elastic-longwave",
    "silica-leaky": "elastic-longwave",      # isolated; its leaky peaks need leaky branches
    "silica-vertical": "elastic-longwave",
    "steel-beads-mm": "elastic-longwave",
    "weak-coupling": "elastic-longwave",
    "silica-interacting": "stitched",      # periods past the crossover: the lattice matters
    "silica-hexagonal": "stitched",
    "polystyrene-on-aluminium": "stitched",
    "sparse-noisy": "stitched",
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


def test_long_wave_model_not_good_enough_gives_elastic_full():
    """Interacting spheres measured only below the crossover, around the omega_RH crossing,
    where the long-wave model shifts the crossing (paper, Fig. DR_RE_Compare)."""
    mono = silica(True)
    k_c, _ = crossover(mono)
    k = np.linspace(0.6, 0.95, 8) * min(k_c, k_crossing(mono))
    truth = solve(mono, k, "elastic-full")
    kk, jj = np.nonzero(np.isfinite(truth.omega))
    f = truth.f_Hz[kk, jj]
    choice = choose_model(mono, k[kk], f, 0.5e6)
    assert choice.model == "elastic-full"
    assert choice.discrepancy_sigma["elastic-longwave"] > 0.1
    assert choice.discrepancy_sigma["elastic-full"] <= 0.1


def test_most_complete_model():
    assert most_complete_model(silica(False)) == "elastic-full"
    assert most_complete_model(silica(True)) == "stitched"
