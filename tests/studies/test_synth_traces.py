"""Simulated traces (monofit.studies.synth_traces) -> extraction -> the bound branches.

The extraction never sees the root finder's numbers: the traces come from the surface
response by an inverse FFT; the branches from `monofit.models.solve` are only the reference.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from monofit.errors import InputError
from monofit.extraction import extract_peaks
from monofit.formats.benchmarks import SCENES_DIR
from monofit.formats.scene import load_scene
from monofit.formats.traces import read_traces
from monofit.models import solve
from monofit.studies.synth_traces import (
    TraceSettings,
    default_settings,
    settling_time,
    simulate_trace,
    synthesize_traces,
    write_traces,
)

#: Extracted and true frequencies must agree within this many stated sigmas.
N_SIGMA = 4.0


@pytest.fixture(scope="module")
def scene():
    return load_scene(SCENES_DIR / "silica-isolated.toml")


def _one_period(scene, wavelength_m):
    measurement = dataclasses.replace(scene.measurement, wavelengths_m=np.array([wavelength_m]),
                                      k_rad_per_m=np.array([2 * math.pi / wavelength_m]))
    return dataclasses.replace(scene, measurement=measurement)


def test_extracted_lines_are_the_vertical_bound_branches(scene, tmp_path):
    wavelength = 3e-6
    k = 2 * math.pi / wavelength
    one = _one_period(scene, wavelength)
    traces = synthesize_traces(one, seed=3)
    assert len(traces) == 1 and traces[0].wavelength_m == wavelength
    paths = write_traces(tmp_path, traces, one.name)
    (read,) = read_traces(paths)
    np.testing.assert_array_equal(read.signal, traces[0].signal)
    table = extract_peaks([read]).table
    true = solve(scene.monolayer, [k], model="elastic-full").f_Hz[0]
    true = true[~np.isnan(true)]
    assert true.size == 3
    # Branches 0 (the vertical contact resonance) and 2 (Rayleigh-like) move the surface
    # and the sphere tops vertically: both are found, within N_SIGMA stated sigmas.
    for f_true in true[[0, 2]]:
        nearest = table.iloc[int(np.argmin(np.abs(table.f_Hz - f_true)))]
        assert abs(nearest.f_Hz - f_true) < N_SIGMA * nearest.sigma_Hz, (f_true, nearest)
        assert nearest.sigma_Hz < 1e-3 * f_true
    # Branch 1 (horizontal-rotational, ~233 MHz) barely moves anything vertically: unseen.
    assert np.all(np.abs(table.f_Hz - true[1]) > 20e6)


def test_noise_level_follows_the_snr(scene):
    k = 2 * math.pi / 3e-6
    settings = default_settings(scene, snr=50.0, thermal_amplitude=0.0)
    trace = simulate_trace(scene, k, settings, np.random.default_rng(1))
    assert trace.time_s[1] - trace.time_s[0] == pytest.approx(settings.sampling_interval_s)
    assert settings.sampling_interval_s < 1e-9
    # The strongest line has amplitude 1: the residual of the extraction is the noise, 1/SNR.
    (fit,) = extract_peaks([trace]).fits
    assert max(line.amplitude for line in fit.lines) == pytest.approx(1.0, rel=0.05)


def test_same_seed_same_trace(scene):
    k = 2 * math.pi / 3e-6
    settings = default_settings(scene, record_s=20e-9)
    a = simulate_trace(scene, k, settings, np.random.default_rng(7))
    b = simulate_trace(scene, k, settings, np.random.default_rng(7))
    np.testing.assert_array_equal(a.signal, b.signal)


@pytest.mark.parametrize("options", [{"snr": 0.0}, {"sphere_weight": 1.5},
                                     {"record_s": 1e-12}, {"sampling_interval_s": -1.0}])
def test_bad_settings_name_the_option(scene, options):
    name = next(iter(options))
    with pytest.raises(InputError, match=name):
        default_settings(scene, **options)


def test_settings_need_positive_values():
    with pytest.raises(InputError, match="bandwidth_Hz"):
        TraceSettings(sampling_interval_s=1e-10, bandwidth_Hz=math.nan)


def test_measurement_trace_keys_set_the_defaults(scene, tmp_path):
    text = (SCENES_DIR / "silica-isolated.toml").read_text()
    path = tmp_path / "keys.toml"
    path.write_text(text + "trace_snr = 30.0\ntrace_record_s = 80e-9\n"
                    "trace_sphere_weight = 0.5\n")
    keyed = load_scene(path)
    settings = default_settings(keyed)
    assert (settings.snr, settings.record_s, settings.sphere_weight) == (30.0, 80e-9, 0.5)
    assert default_settings(keyed, snr=7.0).snr == 7.0  # an option beats the scene
    path.write_text(text + "trace_sphere_weight = 2.0\n")
    with pytest.raises(InputError, match="trace_sphere_weight"):
        load_scene(path)


@pytest.mark.parametrize("wavelength, seed", [(20e-6, 1), (24e-6, 2)])
def test_long_periods_extract_although_the_background_hardly_decays(scene, wavelength, seed):
    # At 20-30 um the thermal grating decays by ~1 % over the record (D k^2 T ~ 0.01): in
    # the form c0 + c1 exp(-b n) the least squares ran out of evaluations on these seeded
    # traces (c0 = -c1 growing, b -> 0); the fitted form d0 + d1 (1 - exp(-b n)) / (b N)
    # stays finite. Both bound branches (the vertical resonance and the Rayleigh-like
    # one) are found.
    k = 2 * math.pi / wavelength
    (trace,) = synthesize_traces(_one_period(scene, wavelength), seed=seed)
    (fit,) = extract_peaks([trace]).fits
    assert fit.success, fit.message
    assert fit.background == "exponential"
    true = solve(scene.monolayer, [k], model="elastic-full").f_Hz[0]
    true = true[~np.isnan(true)]
    assert true.size == 2
    for f_true in true:
        nearest = fit.lines[int(np.argmin(np.abs(fit.f_Hz - f_true)))]
        assert abs(nearest.f_Hz - f_true) < N_SIGMA * nearest.sigma_Hz, (f_true, nearest)


@pytest.fixture(scope="module")
def one_period(tmp_path_factory):
    """silica-isolated at its 3 um period alone, as the scene file one.toml (its text and
    where its wavelengths stand), and the peaks made from it through traces: made once for
    the two tests below (the notes name the scene file by its name: a copy of one.toml in
    another folder makes the same file)."""
    from monofit.studies.synth_traces import peaks_through_traces

    text = (SCENES_DIR / "silica-isolated.toml").read_text(encoding="utf-8")
    start = text.index("wavelengths_m = [")
    end = text.index("]", start) + 1
    path = tmp_path_factory.mktemp("one") / "one.toml"
    path.write_text(text[:start] + "wavelengths_m = [3e-6]" + text[end:], encoding="utf-8")
    one = load_scene(path)
    return (text, start, end), one, peaks_through_traces(one)


def test_peaks_through_traces_carry_the_truth_and_the_widths(scene, one_period, tmp_path):
    from monofit.formats.peaks import format_peaks, read_peaks, write_peaks
    from monofit.studies.synth import true_parameters
    from monofit.studies.synth_traces import peaks_through_traces

    _, one, (peaks, extracted) = one_period
    assert (peaks.scene, peaks.model, peaks.seed) == (scene.name, "elastic-full", 1)
    assert dict(peaks.truth) == true_parameters(scene)
    assert peaks.origin == "simulated"
    table = extracted.table
    np.testing.assert_array_equal(peaks.f_Hz, table.f_Hz)
    np.testing.assert_array_equal(peaks.fwhm_sigma_Hz, table.fwhm_sigma_Hz)
    np.testing.assert_array_equal(peaks.wavelength_m, np.full(len(table), 3e-6))
    assert any("through simulated traces" in note for note in peaks.notes)
    # Deterministic under the seed: the same scene gives the same file, bit for bit.
    again, _ = peaks_through_traces(one)
    assert format_peaks(again) == format_peaks(peaks)
    write_peaks(tmp_path / "p.csv", peaks)
    assert read_peaks(tmp_path / "p.csv") == peaks


@pytest.mark.slow
def test_stated_intervals_cover_on_a_simulated_trace(scene):
    # The interval calibration of the extraction: the Rayleigh-like line of silica-isolated at
    # 3 um (1141.6 MHz, beside the surface's settling after the step) over 200 noise draws
    # at SNR 100, fitted from settling_time on. From t = 0 its stated 68 / 95 % intervals
    # covered 0.575 / 0.920 (3.3 and 2.3 binomial standard errors short).
    from helpers.bench_trace_coverage import noise_draws

    reps = 200
    true, pulls, counts = noise_draws(scene, 3e-6, reps)
    rayleigh = true[-1]
    assert 1.13e9 < rayleigh < 1.15e9
    pulls = np.abs(pulls[:, -1])
    for p, bound in ((0.6827, 1.0), (0.9545, 1.959964)):
        inside = np.mean(pulls < bound)
        assert abs(inside - p) <= 3 * math.sqrt(p * (1 - p) / reps), (p, inside)
    assert len(set(counts)) == 1, np.bincount(counts)  # the line count no longer toggles


def test_synth_all_through_traces(one_period, tmp_path, capsys):
    from monofit.cli import main
    from monofit.formats.peaks import format_peaks
    from monofit.studies.synth import synthesize

    (text, start, end), _, (made, _) = one_period
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    (scenes / "one.toml").write_text(text[:start] + "wavelengths_m = [3e-6]" + text[end:],
                                     encoding="utf-8")
    scene = load_scene(scenes / "one.toml")
    assert scene.measurement.dataset == "traces"  # the default
    through, direct = format_peaks(made), format_peaks(synthesize(scene))
    assert "fwhm_sigma_Hz" in through and "fwhm_Hz" not in direct
    for flags, expected in ((["--through-traces"], through), ([], through),
                            (["--direct"], direct)):
        out = tmp_path / "-".join(["out", *flags])
        assert main(["synth-all", "--scenes", str(scenes), "--peaks-dir", str(out),
                     "--no-figures", *flags]) == 0
        assert (out / "silica-isolated.csv").read_text(encoding="utf-8") == expected, flags
    # a scene may ask for the direct path
    (scenes / "one.toml").write_text(text[:start] + "wavelengths_m = [3e-6]\ndataset = "
                                     "\"direct\"" + text[end:], encoding="utf-8")
    assert main(["synth-all", "--scenes", str(scenes), "--peaks-dir", str(tmp_path / "d"),
                 "--no-figures"]) == 0
    assert (tmp_path / "d" / "silica-isolated.csv").read_text(encoding="utf-8") == direct
    assert "(direct from the branches)" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["synth-all", "--through-traces", "--direct"])
    capsys.readouterr()


def test_record_follows_the_scene_frequencies():
    """60 Rayleigh periods, clipped to [50, 400] tau, tau = max(1 ns, the Rayleigh period at
    the scene's largest k): ns records for the micrometre scenes, ms ones for mm beads."""
    from monofit.models import resonances
    from monofit.studies.synth import record_length_s

    for name, tau in (("silica-isolated", 1e-9), ("steel-beads-mm", None)):
        scene = load_scene(SCENES_DIR / f"{name}.toml")
        c_R = resonances(scene.monolayer)["c_R_m_per_s"]
        k = scene.measurement.k_rad_per_m
        tau = tau or 2 * math.pi / (c_R * k.max())
        record = np.array([record_length_s(scene, value) for value in k])
        np.testing.assert_allclose(record, np.clip(60 * 2 * math.pi / (c_R * k), 50 * tau,
                                                   400 * tau), rtol=1e-15)
    assert 6.4e-6 < tau < 6.5e-6   # steel on glass at 2 cm: c_R ~ 3.1 km/s
    one = _one_period(scene, 0.1)   # at 10 cm the bound lines are tens of kHz
    trace = synthesize_traces(one)[0]
    assert len(trace) > 200 and 1e-3 < trace.duration_s < 3e-3   # 60 periods of ~30 us
    f = extract_peaks([trace], start_s=[settling_time(one, trace.k_rad_per_m)]).table.f_Hz
    true = solve(scene.monolayer, [trace.k_rad_per_m], model="elastic-full").f_Hz[0]
    true = true[~np.isnan(true)]
    # every extracted line below the shear line is a bound branch (to 0.5 %: stated sigmas
    # are tens of Hz; the tolerance only asks for the right branch)
    c_T = resonances(scene.monolayer)["c_T_m_per_s"]
    bound = f[f < c_T * trace.k_rad_per_m / (2 * math.pi)].to_numpy()
    assert bound.size >= 1
    assert np.all(np.min(np.abs(bound[:, None] / true[None, :] - 1), axis=1) < 5e-3), (bound,
                                                                                       true)


def test_interacting_traces_are_the_discrete_lattice_on_the_elastic_half_space():
    """Interacting scenes are simulated with elastic-discrete, also where they ask for
    stitched (which has no response of its own): at 4 um on silica-hexagonal the
    effective medium's lowest branch is gone (omega^2 < 0; its response, which the traces
    were once made of, showed a broad line at 30 MHz), the discrete lattice's sits at
    ~137 MHz; the extracted lines must be the discrete lattice's."""
    from monofit.studies.synth import synthesis_model
    from monofit.studies.synth_traces import trace_model

    scene = load_scene(SCENES_DIR / "silica-hexagonal.toml")
    assert (synthesis_model(scene), trace_model(scene)) == ("elastic-discrete",) * 2
    asks = dataclasses.replace(scene, measurement=dataclasses.replace(scene.measurement,
                                                                      model="stitched"))
    assert (synthesis_model(asks), trace_model(asks)) == ("stitched", "elastic-discrete")
    one = _one_period(scene, 4e-6)
    k = 2 * math.pi / 4e-6
    table = extract_peaks(synthesize_traces(one), start_s=[settling_time(one, k)]).table
    full = solve(scene.monolayer, [k], model="elastic-full").f_Hz[0]
    discrete = solve(scene.monolayer, [k], model="elastic-discrete").f_Hz[0]
    assert np.sum(~np.isnan(full)) < np.sum(~np.isnan(discrete))
    assert np.nanmin(discrete) > 120e6 and np.all(table.f_Hz > 100e6), table
    near = np.min(np.abs(table.f_Hz.to_numpy()[:, None] - discrete[None, ~np.isnan(discrete)])
                  / table.sigma_Hz.to_numpy()[:, None], axis=1)
    assert np.sum(near < N_SIGMA) >= 2, (table, discrete)
