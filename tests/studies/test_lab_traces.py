"""The simulated lab measurement (monofit.studies.lab_traces) against closed forms: the
finite-spot average, the thermal gratings of an impulsive surface source, the pump's
convolution, the detector's step response; the POS/NEG pair read back; the ideal trace of
a scene without lab keys untouched."""
from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import quad
from scipy.special import erfc

from monofit.errors import InputError
from monofit.formats.benchmarks import SCENES_DIR
from monofit.formats.scene import LAB_MEASUREMENT_KEYS, load_scene
from monofit.formats.traces import TraceReading, read_traces
from monofit.models import resonances
from monofit.studies import lab_traces
from monofit.studies.lab_traces import (
    LAB_DEFAULTS,
    detector_spectrum,
    invert_spectrum,
    lab_settings,
    pump_spectrum,
    spot_quadrature,
    thermal_displacement,
    thermal_reflectivity,
    thermal_spectra,
    walkoff_width,
    write_pairs,
)
from monofit.studies.synth_traces import (
    default_settings,
    synthesize_lab_records,
    synthesize_traces,
    trace_at,
)


def _grid(dt: float, record: float, pretrigger: float):
    n, pre = int(round(record / dt)), int(round(pretrigger / dt))
    n_grid = 1 << int(math.ceil(math.log2(4 * (n + pre))))
    s = 2j * math.pi * np.fft.rfftfreq(n_grid, dt) + 12.0 / (n_grid * dt)
    return s, n_grid, -pre, n + pre, dt * np.arange(-pre, n)


# --- finite spots -------------------------------------------------------------------------

@pytest.mark.parametrize("pump, probe", [(150e-6, 50e-6), (40e-6, 40e-6), (80e-6, 0.0)])
def test_spot_average_of_a_non_dispersive_wave_is_the_gaussian_walk_off(pump, probe):
    # cos(c k t) averaged over the spots: cos(c q t) exp(-(c t / w)^2), w^2 = (W_p^2 + W_r^2) / 2.
    c, q, record = 5960.0, 2 * math.pi / 3e-6, 200e-9
    w = walkoff_width(pump, probe)
    assert w == pytest.approx(math.sqrt((pump**2 + probe**2) / 2), rel=1e-15)
    k, weights = spot_quadrature(q, w, c, record)
    t = np.linspace(0.0, record, 2001)
    averaged = np.cos(c * np.outer(t, k)) @ weights
    assert_allclose(averaged, np.cos(c * q * t) * np.exp(-(c * t / w) ** 2), rtol=0,
                    atol=1e-12)  # rounding of cos at phases up to 2e3 rad, ~50 nodes


def test_spot_average_of_a_dispersive_branch_has_its_group_velocity_envelope():
    # omega = omega_q + v dk + beta dk^2 / 2 over the Gaussian of variance sigma^2 = 2 / w^2:
    # exp(i omega_q t) (1 - i beta sigma^2 t)^(-1/2)
    #     x exp(-v^2 sigma^2 t^2 / (2 (1 - i beta sigma^2 t))).
    q, w, v, beta, record = 2 * math.pi / 4e-6, 110e-6, 1200.0, 2.0e-4, 300e-9
    omega_q = 3400.0 * q
    k, weights = spot_quadrature(q, w, 6000.0, record)
    dk = k - q
    t = np.linspace(0.0, record, 1501)
    phase = omega_q + v * dk + 0.5 * beta * dk**2
    averaged = np.exp(1j * np.outer(t, phase)) @ weights
    sigma2 = 2.0 / w**2
    chirp = 1.0 - 1j * beta * sigma2 * t
    exact = np.exp(1j * omega_q * t) / np.sqrt(chirp) * np.exp(-(v * t) ** 2 * sigma2 / (2 * chirp))
    assert_allclose(averaged, exact, rtol=0, atol=1e-12)
    # Its envelope is exp(-(v t / w)^2) to first order in beta sigma^2 t (<= 0.01 here).
    assert_allclose(np.abs(averaged), np.exp(-(v * t / w) ** 2), rtol=0, atol=1e-4)


def test_spot_quadrature_is_exact_until_a_replica_reaches_the_probe():
    # Past last_time the grid's replica spot (2 pi / h away) arrives: the average is wrong
    # there, which is why the grid is made for the record.
    c, q, w, record = 5960.0, 2 * math.pi / 3e-6, 110e-6, 100e-9
    k, weights = spot_quadrature(q, w, c, record)
    replica = 2 * math.pi / (k[1] - k[0])
    t = np.array([replica / c])
    assert abs((np.cos(c * np.outer(t, k)) @ weights)[0]) > 0.4  # the replica, not ~0


# --- thermal gratings ----------------------------------------------------------------------

def test_thermal_gratings_are_the_impulsive_surface_source_exactly():
    # Independent route: T(z, t) = (2 / pi) int_0^inf cos(b z) exp(-alpha (b^2 + q^2) t) db
    # (insulated half-space, unit surface source); the surface temperature is its z = 0
    # value, the displacement int T exp(-q z) dz = (2 / pi) int q / (q^2 + b^2) exp(...) db.
    # With b = y / sqrt(alpha t) (tau = alpha q^2 t): D = (2 / pi) int sqrt(tau) / (tau + y^2)
    # exp(-y^2 - tau) dy and T_s / q = (2 / pi) int exp(-y^2 - tau) dy / sqrt(tau).
    alpha, q = 6.8e-5, 2 * math.pi / 4e-6
    times = np.geomspace(1e-11, 1e-7, 25)
    tau = alpha * q**2 * times
    displacement = [2 / math.pi * quad(lambda y, u=u: math.sqrt(u) / (u + y * y)
                                       * math.exp(-y * y - u), 0, np.inf, epsabs=0,
                                       epsrel=1e-12, limit=200)[0] for u in tau]
    temperature = [2 / math.pi * quad(lambda y, u=u: math.exp(-y * y - u) / math.sqrt(u), 0,
                                      np.inf, epsabs=0, epsrel=1e-12, limit=200)[0]
                   for u in tau]
    assert_allclose(thermal_displacement(tau), displacement, rtol=1e-9)
    # R(tau) = exp(-tau) / sqrt(pi tau) is the surface temperature over q.
    assert_allclose(thermal_reflectivity(tau), temperature, rtol=1e-9)
    assert_allclose(thermal_displacement(tau), erfc(np.sqrt(tau)), rtol=1e-14)


@pytest.mark.parametrize("s", [2e7, 3e8 + 2e9j, 1e7 - 5e8j])
def test_thermal_spectra_are_the_laplace_transforms_of_the_closed_forms(s):
    # int_0^inf f(a t) exp(-s t) dt = (1 / a) int_0^inf f(x) exp(-(s / a) x) dx, by quadrature;
    # R's 1/sqrt(x) singularity integrated with x = u^2.
    a = 1.7e8
    def transform(integrand):
        parts = [quad(lambda x, part=part: part(integrand(x) * np.exp(-s * x / a)), 0, np.inf,
                      limit=400, epsabs=0, epsrel=1e-11)[0] for part in (np.real, np.imag)]
        return (parts[0] + 1j * parts[1]) / a
    d_hat, r_hat = thermal_spectra(np.array([s]), a)
    assert_allclose(d_hat[0], transform(thermal_displacement), rtol=1e-8)
    parts = [quad(lambda u, part=part: part(2 * u * thermal_reflectivity(u * u)
                                            * np.exp(-s * u * u / a)), 0, np.inf, limit=400,
                  epsabs=0, epsrel=1e-11)[0] for part in (np.real, np.imag)]
    assert_allclose(r_hat[0], (parts[0] + 1j * parts[1]) / a, rtol=1e-8)


# --- pump, detector --------------------------------------------------------------------------

@pytest.mark.parametrize("fwhm", [300e-12, 1e-9])
def test_pump_convolution_of_a_damped_sinusoid_is_the_analytic_one(fwhm):
    # Gaussian g (sd sigma) * H(t) exp(lambda t): (1/2) exp(lambda t + lambda^2 sigma^2 / 2)
    # erfc(-(t + lambda sigma^2) / (sqrt 2 sigma)); lambda = -gamma + i omega0, imaginary part.
    gamma, omega0 = 2e7, 2 * math.pi * 5e8
    s, n_grid, first, count, t = _grid(1e-10, 100e-9, 20e-9)
    inverted = invert_spectrum(pump_spectrum(s, fwhm) * omega0 / ((s + gamma) ** 2 + omega0**2),
                               1e-10, n_grid, first, count)
    lam, sigma = -gamma + 1j * omega0, fwhm / math.sqrt(8 * math.log(2))
    exact = np.imag(0.5 * np.exp(lam * t + lam**2 * sigma**2 / 2)
                    * erfc(-(t + lam * sigma**2) / (math.sqrt(2) * sigma)))
    assert_allclose(inverted, exact, rtol=0, atol=2e-6)


def test_detector_step_response_is_the_two_pole_one():
    # 1 / (1 + s / w_c)^2 after a unit step: 1 - (1 + w_c t) exp(-w_c t), 0 before it. The
    # tolerance: aliasing of the 1/f^3 spectrum at 100 samples per detector period, and the
    # wrap-around exp(-12) = 6e-6 of a step that never decays.
    fc, dt = 1e9, 1e-11
    s, n_grid, first, count, t = _grid(dt, 100e-9, 20e-9)
    inverted = invert_spectrum(detector_spectrum(s, fc) / s, dt, n_grid, first, count)
    wc = 2 * math.pi * fc
    exact = np.where(t >= 0, 1 - (1 + wc * t) * np.exp(-wc * np.clip(t, 0, None)), 0.0)
    assert_allclose(inverted, exact, rtol=0, atol=4e-5)


# --- scenes ------------------------------------------------------------------------------

def _scene(tmp_path, extra: str, wavelengths="[3e-6, 6e-6]"):
    text = (SCENES_DIR / "silica-isolated.toml").read_text()
    lines = []
    for line in text.splitlines():
        if line.startswith("wavelengths_m"):
            line = f"wavelengths_m = {wavelengths}"
        lines.append(line)
        if line.strip() == "[measurement]":
            lines.append(extra)
    path = tmp_path / "lab.toml"
    path.write_text("\n".join(lines) + "\n")
    return load_scene(path)


def test_no_shipped_scene_has_a_lab_key_so_their_traces_are_the_ideal_ones():
    for path in sorted(SCENES_DIR.glob("*.toml")):
        scene = load_scene(path)
        assert scene.measurement.lab_keys == (), path.name
        assert lab_settings(scene) is None


def test_every_lab_key_belongs_to_one_feature():
    keys = [key for keys in lab_traces._FEATURES.values() for key in keys]
    assert len(keys) == len(set(keys))
    assert {*keys, "realism", "thermal_diffusivity_m2_s"} == set(LAB_MEASUREMENT_KEYS)


def test_realism_lab_needs_the_thermal_diffusivity(tmp_path):
    with pytest.raises(InputError, match=r"measurement\.thermal_diffusivity_m2_s: missing "
                                         r"required key \(measurement\.realism = \"lab\""):
        _scene(tmp_path, 'realism = "lab"')


@pytest.mark.parametrize("extra, match", [
    ("heterodyne_phase_rad = 0.0\nthermal_diffusivity_m2_s = 8.5e-7",
     r"measurement\.heterodyne_phase_rad = 0\.0: its sine"),
    ("pump_radius_m = -1e-6", r"measurement\.pump_radius_m = -1e-06: must be positive"),
    ('realism = "real"', r"measurement\.realism = 'real': must be one of ideal, lab"),
    ("spike_amplitude = -1", r"measurement\.spike_amplitude = -1: must be >= 0"),
])
def test_bad_lab_values_name_the_key(tmp_path, extra, match):
    with pytest.raises(InputError, match=match):
        _scene(tmp_path, extra)


def test_spots_smaller_than_the_grating_are_refused_naming_the_keys(tmp_path):
    scene = _scene(tmp_path, "pump_radius_m = 5e-6\nprobe_radius_m = 1e-6")
    with pytest.raises(InputError, match=r"measurement\.pump_radius_m = 5e-06 m and .*"
                                         r"measurement\.probe_radius_m = 1e-06 m: walk-off"):
        synthesize_traces(scene, seed=3)


def test_realism_lab_takes_every_default_and_each_key_overrides_it(tmp_path):
    scene = _scene(tmp_path, 'realism = "lab"\nthermal_diffusivity_m2_s = 8.5e-7\n'
                             "spike_amplitude = 1.5")
    lab = lab_settings(scene)
    for key, value in LAB_DEFAULTS.items():
        assert getattr(lab, key) == (1.5 if key == "spike_amplitude" else value), key
    assert default_settings(scene).bandwidth_Hz == lab_traces.LAB_BANDWIDTH_HZ
    one = lab_settings(_scene(tmp_path, "pretrigger_s = 1e-8"))
    assert (one.pretrigger_s, one.pump_radius_m, one.thermal_displacement) == (1e-8, None, 0.0)


def test_very_large_spots_give_the_plane_wave_signal(tmp_path):
    # w = 10 m: the walk-off envelope exp(-(c_L t / w)^2) differs from 1 by < 1e-9 over the
    # record; the spot average through the response must give the plane wave's signal.
    plane = trace_at(_scene(tmp_path, "pretrigger_s = 5e-9\ntrace_snr = 1e12"), 0, seed=2)
    spots = trace_at(_scene(tmp_path, "pretrigger_s = 5e-9\ntrace_snr = 1e12\n"
                                      "pump_radius_m = 10.0\nprobe_radius_m = 10.0"), 0, seed=2)
    assert "wavenumbers over the spots" in spots.notes[0]
    assert_allclose(spots.time_s, plane.time_s, rtol=0, atol=0)
    assert_allclose(spots.signal, plane.signal, rtol=0, atol=1e-8)


def test_spots_remove_the_walking_rayleigh_line_and_keep_the_flat_sphere_line(tmp_path):
    # 40 um spots at 3 um on silica-isolated: the Rayleigh-like line (v_g ~ c_R) decays as
    # exp(-(c_R t / w)^2), gone within ~15 ns; the sphere line near f_N (v_g ~ 0) stays.
    base = "trace_snr = 1e12\ntrace_record_s = 200e-9\n"
    plane = trace_at(_scene(tmp_path, base + "pretrigger_s = 0.0", "[3e-6]"), 0, seed=2)
    spots = trace_at(_scene(tmp_path, base + "pump_radius_m = 40e-6\nprobe_radius_m = 40e-6",
                            "[3e-6]"), 0, seed=2)
    values = resonances(load_scene(SCENES_DIR / "silica-isolated.toml").monolayer)
    f_rayleigh = values["c_R_m_per_s"] / 3e-6

    def band(trace, f0, half_width):
        late = trace.time_s > 20e-9
        x = trace.signal[late] - trace.signal[late].mean()
        spectrum = np.abs(np.fft.rfft(x * np.hanning(len(x))))
        f = np.fft.rfftfreq(len(x), trace.sampling_interval_s)
        return float(np.max(spectrum[np.abs(f - f0) < half_width * f0]))
    assert band(spots, f_rayleigh, 0.03) < 0.05 * band(plane, f_rayleigh, 0.03)
    assert band(spots, values["f_N_Hz"], 0.15) == pytest.approx(
        band(plane, values["f_N_Hz"], 0.15), rel=0.01)


def test_pos_minus_neg_read_back_is_the_simulated_signal(tmp_path):
    scene = _scene(tmp_path, 'realism = "lab"\nthermal_diffusivity_m2_s = 8.5e-7\ntrace_snr = 50')
    records = synthesize_lab_records(scene, seed=5)
    traces = synthesize_traces(scene, seed=5)
    # trace_at draws the noises of the traces before it, pre-trigger samples included.
    assert trace_at(scene, 1, seed=5) == traces[1]
    for record, trace in zip(records, traces):
        assert record.trace == trace
        assert record.trace.time_s[0] == pytest.approx(-LAB_DEFAULTS["pretrigger_s"],
                                                       abs=record.trace.sampling_interval_s)
    pairs = write_pairs(tmp_path / "out", records, scene.name)
    assert [p.name for p in pairs[0]] == ["silica-isolated_00-POS-1.txt",
                                          "silica-isolated_00-NEG-1.txt"]
    assert pairs[0][0].read_bytes().startswith(b"Study Name\tsilica-isolated\r\n")
    for explicit in (False, True):
        reading = TraceReading(pairs=tuple((str(p), str(n)) for p, n in pairs)) if explicit \
            else None
        read = read_traces([] if explicit else [tmp_path / "out"], reading)
        assert len(read) == len(records)
        for back, record in zip(read, records):
            written = max(np.max(np.abs(record.pos)), np.max(np.abs(record.neg)))
            # Each record printed to 7 significant digits (%.6E): 5e-7 of its largest value.
            assert_allclose(back.signal, record.trace.signal, rtol=0, atol=1.1e-6 * written)
            assert_allclose(back.time_s, record.trace.time_s, rtol=0,
                            atol=1e-6 * record.trace.sampling_interval_s)
            assert back.k_rad_per_m == pytest.approx(record.trace.k_rad_per_m, rel=1e-12)


def test_lab_noise_is_band_limited_with_the_stated_level(tmp_path):
    scene = _scene(tmp_path, "pretrigger_s = 400e-9\ntrace_snr = 20", "[3e-6]")
    trace = trace_at(scene, 0, seed=9)
    before = trace.signal[trace.time_s < -5e-9]      # nothing but the noise there
    assert np.std(before) == pytest.approx(1 / 20, rel=0.1)
    lag1 = np.corrcoef(before[:-1], before[1:])[0, 1]
    # White noise through the two-pole detector at dt = 1 / (2.5 f_top), f_c = f_top:
    # its autocorrelation at one sample, from the detector's |H|^2 over the FFT frequencies.
    dt = trace.sampling_interval_s
    f = np.fft.fftfreq(4096, dt)
    power = np.abs(detector_spectrum(2j * math.pi * f, default_settings(scene).bandwidth_Hz)) ** 2
    expected = float(np.real(np.fft.ifft(power))[1] / np.real(np.fft.ifft(power))[0])
    assert lag1 == pytest.approx(expected, abs=0.08)


def test_the_lab_simulator_does_not_import_the_extraction():
    # It is what the extraction is calibrated on: it must not share its signal model.
    import ast
    from pathlib import Path
    tree = ast.parse(Path(lab_traces.__file__).read_text(encoding="utf-8"))
    imported = [node.module or "" for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)]
    imported += [alias.name for node in ast.walk(tree) if isinstance(node, ast.Import)
                 for alias in node.names]
    assert imported and not [name for name in imported if "extraction" in name]


def test_the_docs_example_is_the_lab_measurement_at_its_defaults():
    scene = load_scene(SCENES_DIR.parents[1] / "docs" / "examples" / "lab-measurement.toml")
    lab = lab_settings(scene)
    assert {key: getattr(lab, key) for key in LAB_DEFAULTS} == LAB_DEFAULTS
    assert lab.thermal_diffusivity_m2_s == 8.5e-7


def test_the_spike_peaks_at_its_amplitude_and_the_thermal_grating_decays_as_derived(tmp_path):
    # Same seed, same noise: a key's trace minus the trace without it is that feature alone.
    # Sampled at 0.1 ns, where the 650 ps pump leaves exp(-19) of the gratings' spectra at
    # the Nyquist frequency (at a coarser sampling the samples alias what lies above it).
    base = ("trace_snr = 1e3\npump_duration_s = 650e-12\ntrace_record_s = 150e-9\n"
            "trace_sampling_interval_s = 1e-10\n")
    period = "[6e-6]"
    plain = trace_at(_scene(tmp_path, base, period), 0, seed=4)
    spike = trace_at(_scene(tmp_path, base + "spike_amplitude = 2.0", period), 0, seed=4)
    assert np.max(spike.signal - plain.signal) == pytest.approx(2.0, rel=1e-12)
    assert abs(spike.time_s[np.argmax(spike.signal - plain.signal)]) < 1e-9
    rho, phase, alpha, amplitude = -0.5, 1.0, 8.5e-7, 1.5
    thermal = trace_at(_scene(tmp_path, base + f"thermal_displacement = {amplitude}\n"
                              f"reflectivity_ratio = {rho}\nheterodyne_phase_rad = {phase}\n"
                              f"thermal_diffusivity_m2_s = {alpha}", period), 0, seed=4)
    late = thermal.time_s > 20e-9
    # Long after the pump the detector only delays the slow gratings, by its group delay
    # 2 / (2 pi f_c); its smoothing is second order: 0.2 %, or 3e-5 (4e-5 of the largest
    # value) near the sign change.
    delay = 2 / (2 * math.pi * default_settings(_scene(tmp_path, base, period)).bandwidth_Hz)
    tau = alpha * (2 * math.pi / 6e-6) ** 2 * (thermal.time_s[late] - delay)
    exact = amplitude * (thermal_displacement(tau) + rho / math.tan(phase)
                         * thermal_reflectivity(tau))
    assert_allclose((thermal.signal - plain.signal)[late], exact, rtol=2e-3, atol=3e-5)


def test_every_lab_key_is_documented():
    docs = SCENES_DIR.parents[1] / "docs"
    scene_file = (docs / "scene-file.md").read_text(encoding="utf-8")
    synthetic = (docs / "synthetic.md").read_text(encoding="utf-8")
    for key in LAB_MEASUREMENT_KEYS:
        assert f"`{key}`" in scene_file, key
        assert f"`{key}`" in synthetic or key == "realism" and "realism = \"lab\"" in synthetic
