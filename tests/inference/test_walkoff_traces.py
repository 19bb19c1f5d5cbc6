"""The modelled walk-off width against data made another way: noiseless traces of the lab
simulator (its spot average through the surface response), fitted directly with the
exp(-gamma t - (v t / w)^2) envelope and extracted by the package's extraction."""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.optimize import least_squares

from monofit.extraction import extract_lines
from monofit.formats.benchmarks import benchmark_files
from monofit.formats.scene import load_scene
from monofit.inference.walkoff import record_walkoff_width_m, voigt_fwhm, walkoff_fwhm
from monofit.models import solve
from monofit.studies.synth_traces import settling_time, trace_at


def _spots_only(tmp_path, wavelength_m):
    """The aluminium-glass scene at one period, finite spots (the lab defaults) and nothing
    else of the lab measurement, noiseless: the Rayleigh-like line, walking off."""
    scene_path, _ = benchmark_files("polystyrene-on-aluminium-glass-240MHz")
    lines = []
    for line in scene_path.read_text().splitlines():
        if line.startswith(("realism", "thermal_diffusivity", "trace_snr", "wavelengths_m")):
            continue
        lines.append(line)
        if line.strip() == "[measurement]":
            lines += [f"wavelengths_m = [{wavelength_m!r}]", "pump_radius_m = 150e-6",
                      "probe_radius_m = 50e-6", "trace_snr = 1e9"]
    path = tmp_path / "spots.toml"
    path.write_text("\n".join(lines) + "\n")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)   # the contact wider than the film
        return load_scene(path)


def _fastest_branch(monolayer, k):
    """Re f (Hz), 2 Im f (Hz) and v_g (m/s, central difference) of the branch of largest
    group velocity (the Rayleigh-like one) of the leaky elastic-full solve."""
    h = 1e-4
    omega = [np.asarray(solve(monolayer, [k * (1 + s)], "elastic-full", leaky=True).omega)[0]
             for s in (-h, 0.0, h)]
    best = None
    for j, value in enumerate(omega[1]):
        if not np.isfinite(value):
            continue
        pair = [row[np.nanargmin(np.abs(row.real - value.real))].real for row in omega[::2]]
        velocity = (pair[1] - pair[0]) / (2 * h * k)
        if best is None or abs(velocity) > abs(best[2]):
            best = (value.real / (2 * math.pi), value.imag / math.pi, velocity)
    return best


@pytest.mark.slow   # about 50 s a period on the shared machine (the Voigt extraction)
@pytest.mark.parametrize("wavelength_m", [5e-6, 7e-6])
def test_lab_trace_line_has_the_modelled_width(tmp_path, wavelength_m):
    scene = _spots_only(tmp_path, wavelength_m)
    k = 2 * math.pi / wavelength_m
    w = record_walkoff_width_m(scene.measurement)
    f_line, f_lorentz, velocity = _fastest_branch(scene.monolayer, k)
    expected = float(voigt_fwhm(f_lorentz, walkoff_fwhm(velocity, w)))
    trace = trace_at(scene, 0, seed=1)
    start = settling_time(scene, k)
    keep = trace.time_s >= start
    t, y = trace.time_s[keep], trace.signal[keep]

    # direct fit, the envelope's Gaussian centred on the pump (t = 0)
    def residual(p):
        offset, step, rate, amplitude, f, phase, gamma, spread = p
        return (offset + step * np.exp(-abs(rate) * (t - t[0])) + amplitude
                * np.exp(-gamma * t - (spread * t) ** 2) * np.cos(2 * math.pi * f * t + phase)
                - y)
    fits = [least_squares(residual, [y.mean(), 0.0, 1e8, np.ptp(y) / 2, f_line, phase,
                                     math.pi * f_lorentz, abs(velocity) / w],
                          x_scale=[1, 1, 1e8, 1, 1e6, 1, 1e7, 1e7])
            for phase in np.linspace(0, 2 * math.pi, 6, endpoint=False)]
    fit = min(fits, key=lambda r: r.cost)
    gamma, spread = abs(fit.x[6]), abs(fit.x[7])
    direct = float(voigt_fwhm(gamma / math.pi, walkoff_fwhm(spread * w, w)))
    assert direct == pytest.approx(expected, rel=0.01)
    assert fit.x[4] == pytest.approx(f_line, rel=5e-4)

    # the extraction's Voigt line: its Gaussian time is w / v_g and, the Gaussian centred on
    # the pump (t = 0, the step's first sample), its FWHM the record's Voigt width; referred
    # to its own start t_0 the exponential part gained 2 v^2 t_0 / w^2 and the FWHM came out
    # 11-14 % above (docs: fit.md, "Widths of a finite-spot record")
    lines = extract_lines(trace.time_s, trace.signal, start_s=start, envelope="auto").lines
    line = min(lines, key=lambda item: abs(item.f_Hz - f_line))
    assert line.f_Hz == pytest.approx(f_line, rel=5e-4)
    assert w / line.gaussian_time_s == pytest.approx(abs(velocity), rel=0.03)
    assert line.fwhm_Hz == pytest.approx(expected, rel=0.02)
