"""The automatic model choice with peaks above the shear line: compared on the leaky
branches there, and it says so."""
import math

import numpy as np
from numpy.testing import assert_allclose

from helpers.fitcases import leaky_case, longwave_case
from monofit.inference.model_choice import choose_model, parameter_cloud, peak_discrepancy
from monofit.models import solve_batch


def test_leaky_peaks_are_compared_on_leaky_branches(tmp_path, rng):
    scene, peaks = leaky_case(tmp_path, rng, wavelengths=(5e-6, 40e-6, 100e-6))
    mono = scene.monolayer
    above = peaks.f_Hz > mono.substrate.c_T * peaks.k_rad_per_m / (2 * math.pi)
    assert 0 < above.sum() < len(peaks)
    choice = choose_model(mono, peaks.k_rad_per_m, peaks.f_Hz, peaks.sigma_Hz)
    assert choice.n_leaky_peaks == int(above.sum())
    assert f"{int(above.sum())} peaks lie above the shear line" in choice.reason
    assert "leaky branches" in choice.summary()
    # Independently: the vertical model's discrepancy from elastic-longwave, each wavenumber
    # solved by itself, leaky where it has a peak above the line.
    k_unique, k_index = np.unique(peaks.k_rad_per_m, return_inverse=True)
    cloud = {n: v for n, v in parameter_cloud(mono).items() if n in ("K_N", "K_S")}

    def branches(model):
        rows = []
        for j, k in enumerate(k_unique):
            leaky = bool(np.any(above[k_index == j]))
            rows.append(np.real(solve_batch(mono, [k], model, cloud, leaky=leaky))[:, 0, :])
        n_max = max(r.shape[-1] for r in rows)
        out = np.full((rows[0].shape[0], len(k_unique), n_max), np.nan)
        for j, r in enumerate(rows):
            out[:, j, :r.shape[-1]] = r
        return out / (2 * math.pi)

    expected = peak_discrepancy(branches("elastic-longwave"), branches("vertical"), k_index,
                                peaks.f_Hz, peaks.sigma_Hz)
    assert_allclose(choice.discrepancy_sigma["vertical"], expected, rtol=1e-9)
    # The bound-only comparison would answer otherwise (the leaky peaks meet other branches).
    bound = peak_discrepancy(
        np.real(solve_batch(mono, k_unique, "elastic-longwave", cloud)) / (2 * math.pi),
        np.real(solve_batch(mono, k_unique, "vertical", cloud)) / (2 * math.pi),
        k_index, peaks.f_Hz, peaks.sigma_Hz)
    assert not math.isclose(bound, expected, rel_tol=1e-3)


def test_no_leaky_peaks_no_note(tmp_path, rng):
    scene, peaks = longwave_case(tmp_path, rng)
    choice = choose_model(scene.monolayer, peaks.k_rad_per_m, peaks.f_Hz, peaks.sigma_Hz)
    assert choice.n_leaky_peaks == 0 and "shear line" not in choice.reason
