"""The lab-trace extraction benchmark: its coverage arithmetic on estimates of known sigmas,
its matching of lines, its noise against the simulator's, and a run (tiny here, full in
the slow test)."""
import math

import numpy as np
import pandas as pd
import pytest

from monofit._bench.lab_extraction_bench import (
    FEATURES,
    case_scene,
    coverage,
    lab_extraction_bench,
    lab_noise,
    lab_noise_autocovariance,
    line_table,
    match_lines,
)
from monofit.formats.benchmarks import SCENES_DIR
from monofit.formats.scene import load_scene
from monofit.studies.synth_traces import default_settings, trace_at


def test_coverage_counts_the_pulls_below_z():
    errors = np.array([0.5, -1.5, 2.5, -0.2, 1.0])
    sigmas = np.array([1.0, 1.0, 1.0, 0.1, 0.5])  # pulls 0.5, 1.5, 2.5, 2.0, 2.0
    assert coverage(errors, sigmas, 1.0) == (0.2, 5)
    assert coverage(errors, sigmas, 1.959964) == (0.4, 5)
    assert coverage(errors, sigmas, 2.01) == (0.8, 5)


def test_coverage_of_gaussian_estimates_is_nominal_within_binomial_error():
    rng = np.random.default_rng(7)
    n = 20000
    sigmas = rng.uniform(0.1, 3.0, n)
    errors = sigmas * rng.standard_normal(n)
    for z, nominal in ((1.0, 0.682689), (1.959964, 0.95)):
        value, count = coverage(errors, sigmas, z)
        assert count == n
        assert abs(value - nominal) < 4 * math.sqrt(nominal * (1 - nominal) / n)
    # Sigmas stated half the truth cover far less: the test can fail.
    assert coverage(errors, 0.5 * sigmas, 1.0)[0] < 0.45


def test_coverage_refuses_a_zero_sigma():
    with pytest.raises(ValueError, match="positive and finite"):
        coverage([1.0, 2.0], [1.0, 0.0], 1.0)


def test_match_lines_takes_the_nearest_within_the_window_and_counts_the_rest():
    # 1 / T = 5 MHz; true lines 100 and 104 MHz (window 2 MHz each) and 300 MHz (5 MHz).
    owner, spurious = match_lines([100e6, 104e6, 300e6], [103.5e6, 100.4e6, 296e6, 250e6,
                                                          101e6], 200e-9)
    assert owner.tolist() == [1, 0, 2]
    assert spurious.tolist() == [3, 4]
    owner, spurious = match_lines([100e6], [], 200e-9)
    assert owner.tolist() == [-1] and spurious.size == 0


def test_line_table_on_draws_of_known_errors_and_sigmas():
    """Three draws of one true line with pulls 0.5, 1.5, 3.0 (sigma 0.1 MHz) and a
    spurious line in one draw, and a line never found."""
    truth = pd.DataFrame({"f_Hz": [100e6, 300e6], "fwhm_Hz": [1e6, 0.0],
                          "kind": ["bound", "bound"], "v_g_m_s": [3000.0, np.nan]})
    draws = [(200e-9, {"m": [(100.05e6, 0.1e6, 1.2e6)]}, np.array([500e6])),
             (200e-9, {"m": [(99.85e6, 0.1e6, 0.9e6), (498e6, 1e5, 1e6)]}, np.array([500e6])),
             (200e-9, {"m": [(100.3e6, 0.1e6, 1.0e6), (200e6, 1e5, 1e6)]}, np.array([500e6]))]
    rows = line_table(draws, truth, True, {"case": "x", "_width_m": None})
    first, second = rows
    assert first["detected"] == 1.0 and second["detected"] == 0.0
    np.testing.assert_allclose(first["bias_MHz"], (0.05 - 0.15 + 0.3) / 3, rtol=1e-9)
    rms = math.sqrt((0.05**2 + 0.15**2 + 0.3**2) / 3)
    np.testing.assert_allclose(first["rms_MHz"], rms, rtol=1e-9)
    np.testing.assert_allclose(first["rms_over_sigma"], rms / 0.1, rtol=1e-9)
    assert first["cover68"] == pytest.approx(1 / 3) and first["cover95"] == pytest.approx(2 / 3)
    np.testing.assert_allclose(first["cover68_se"], math.sqrt(0.682689 * 0.317311 / 3))
    np.testing.assert_allclose(first["fwhm_bias_MHz"], (0.2 - 0.1 + 0.0) / 3, atol=1e-12)
    assert first["spurious_per_trace"] == pytest.approx(2 / 3)
    assert first["spurious_bulk_per_trace"] == pytest.approx(1 / 3)
    assert "_width_m" not in first and math.isnan(second["bias_MHz"])


def test_lab_noise_is_the_simulators_noise():
    """The simulator's trace at SNR 100 less its noiseless trace is the benchmark's noise
    drawn from the same generator (the control: no pre-trigger, the lab detector)."""
    scene = case_scene(load_scene(SCENES_DIR / "silica-isolated.toml"), 10e-6, "control")
    settings = default_settings(scene)
    noisy = trace_at(scene, 0, settings, seed=3)
    clean = trace_at(scene, 0, default_settings(scene, snr=1e12), seed=0)
    dt = noisy.time_s[1] - noisy.time_s[0]
    noise = lab_noise(np.random.default_rng(3), len(noisy.signal), dt, settings.bandwidth_Hz,
                      settings.snr)
    assert np.std(noise) == pytest.approx(1 / settings.snr, rel=0.1)
    np.testing.assert_allclose(noisy.signal - clean.signal, noise, rtol=0, atol=1e-9)


def test_lab_noise_autocovariance_is_that_of_the_draws():
    """The circulant autocovariance of the benchmark's noise against 4000 seeded draws of
    64 samples (every sample and its lag-l neighbour, circularly): within 5 standard
    errors, and c_0 = 1 / snr^2 exactly."""
    count, dt, snr = 64, 0.2e-9, 50.0
    acov = lab_noise_autocovariance(count, dt, 1e9, snr)
    assert acov[0] == pytest.approx(1 / snr**2, rel=1e-12)
    assert acov[1] > 0.5 * acov[0]          # band-limited: strongly correlated neighbours
    rng = np.random.default_rng(12)
    draws = np.array([lab_noise(rng, count, dt, 1e9, snr) for _ in range(4000)])
    for lag in range(6):
        products = draws * np.roll(draws, -lag, axis=1)
        error = products.mean(axis=1).std() / math.sqrt(len(draws))
        assert abs(products.mean() - acov[lag]) < 5 * error, lag


def test_every_feature_is_a_lab_scene_with_its_keys():
    base = load_scene(SCENES_DIR / "silica-isolated.toml")
    for name in FEATURES:
        scene = case_scene(base, 3e-6, name)
        assert scene.measurement.lab_keys, name
        assert scene.measurement.wavelengths_m.tolist() == [3e-6]
    assert case_scene(base, 3e-6, "spread").monolayer.stiffness_spread == 0.1
    assert case_scene(base, 3e-6, "spots").measurement.pump_radius_m == 150e-6


def test_a_tiny_run(capsys):
    result = lab_extraction_bench(reps=1, scenes=("silica-isolated",), periods_m=(10e-6,),
                                  features=("control",), resolution_reps=0)
    table = result.lines
    assert set(table["method"]) == {"extraction", "baseline"}
    assert set(table["case"]) == {"control"}
    for column in ("detected", "bias_MHz", "rms_MHz", "rms_over_sigma", "cover68", "cover95",
                   "cover68_se", "cover95_se", "spurious_per_trace", "f_true_MHz"):
        assert column in table
    # The strongest bound line of the control is found by the extraction.
    assert table[table["method"] == "extraction"]["detected"].max() == 1.0
    assert "lab extraction benchmark" in capsys.readouterr().out


@pytest.mark.slow
def test_the_full_run():
    result = lab_extraction_bench(reps=50)
    table = result.lines
    assert set(table["case"]) == set(FEATURES)
    assert set(table[table["case"] == "spread"]["scene"]) == {"silica-isolated"}
    found = table[table["detected"] > 0]
    assert np.all((found["cover68"] >= 0) & (found["cover68"] <= found["cover95"])
                  & (found["cover95"] <= 1))
    assert set(result.resolution["trace"]) == {"ideal", "lab"}
    assert np.all((result.resolution["resolved"] >= 0) & (result.resolution["resolved"] <= 1))


def test_markdown_and_figure_of_a_known_table():
    from monofit._bench.lab_extraction_bench import LabBenchResult, markdown_tables, plot_lab_bench

    rows = []
    for method, rms in (("extraction", 0.05), ("baseline", 0.3)):
        rows.append({"scene": "s", "period_um": 3.0, "case": "control", "method": method,
                     "line": 0, "kind": "bound", "f_true_MHz": 130.93, "detected": 1.0,
                     "bias_MHz": 0.01, "rms_MHz": rms, "crb_kHz": 50.0,
                     "rms_over_crb": rms * 1e3 / 50.0, "rms_over_sigma": 1.1, "cover68": 0.66,
                     "cover95": 0.94, "cover68_se": 0.047, "cover95_se": 0.022,
                     "spurious_per_trace": 0.0})
    resolution = pd.DataFrame({"trace": ["lab"], "snr": [100.0], "method": ["extraction"],
                               "resolved": [0.9]})
    result = LabBenchResult(lines=pd.DataFrame(rows), resolution=resolution, seconds=1.0)
    text = markdown_tables(result)
    table = [line for line in text.splitlines() if line.startswith("| s |")]
    assert [line.split(" | ")[4] for line in table] == ["extraction", "baseline"]
    assert "| 1 | 0.01 | 0.05 | 50 | 1 | 1.1 | 0.66 ± 0.05 | 0.94 ± 0.02 | 0 |" in table[0]
    assert "| lab | 100 | extraction | 0.90 |" in text
    figure = plot_lab_bench(result)
    assert len(figure.axes) == 3
    np.testing.assert_allclose(figure.axes[0].lines[0].get_ydata(), [1.0])
    np.testing.assert_allclose(figure.axes[0].lines[1].get_ydata(), [6.0])
