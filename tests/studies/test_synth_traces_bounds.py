"""Bounds of the simulated traces' settings (monofit.studies.synth_traces): sample counts,
the detector against the record and the lines, the Nyquist frequency against the lines.

Every refusal is an InputError naming the option (or scene key) and its value, raised before
any response is computed; the command line turns it into exit 2 and one line.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from monofit.cli import main
from monofit.errors import InputError
from monofit.formats.benchmarks import SCENES_DIR
from monofit.formats.scene import MAX_TRACE_SAMPLES, MIN_TRACE_SAMPLES, load_scene
from monofit.models import resonances
from monofit.studies import synth_traces
from monofit.studies.synth_traces import (
    MIN_DETECTOR_GAIN,
    TraceSettings,
    default_settings,
    synthesize_traces,
)

ISOLATED = SCENES_DIR / "silica-isolated.toml"


@pytest.fixture(scope="module")
def scene():
    return load_scene(ISOLATED)


def _scene_with(tmp_path: Path, extra: str) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(ISOLATED.read_text(encoding="utf-8") + extra + "\n", encoding="utf-8")
    return path


def _one_line(capsys, *pieces):
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for piece in pieces:
        assert piece in err, (piece, err)
    return err


@pytest.mark.parametrize(("options", "pieces"), [
    (["--record", "1"], ["--record = 1.0 s", "8211583915 samples", f"{MAX_TRACE_SAMPLES}"]),
    (["--sampling-interval", "1"], ["--sampling-interval = 1.0 s", "gives 0 samples",
                                    f"from {MIN_TRACE_SAMPLES}"]),
    (["--sampling-interval", "1e-16"], ["--sampling-interval = 1e-16 s"]),
    (["--bandwidth", "1e-300"], ["--bandwidth = 1e-300 Hz", "still rising"]),
    (["--bandwidth", "1"], ["--bandwidth = 1.0 Hz", "at least 1 / record = 2e+07 Hz"]),
    (["--record", "1e-300"], ["--record = 1e-300 s", "16 sampling intervals"]),
    (["--snr", "1e-320"], ["--snr = 1e-320", "overflows"]),
])
def test_synth_traces_options_out_of_bounds_exit_2(tmp_path, capsys, options, pieces):
    out = tmp_path / "traces"
    assert main(["synth-traces", str(ISOLATED), "--out", str(out), *options]) == 2
    _one_line(capsys, *pieces)
    assert not out.exists()  # refused before anything was written


@pytest.mark.parametrize(("extra", "pieces"), [
    ("trace_sampling_interval_s = 1e-16", ["measurement.trace_sampling_interval_s = 1e-16 s",
                                           "500000000 samples"]),
    ("trace_bandwidth_Hz = 1e-300", ["measurement.trace_bandwidth_Hz = 1e-300 Hz"]),
    ("trace_record_s = 1e-300", ["measurement.trace_record_s = 1e-300 s"]),
    ("trace_snr = 1e-320", ["measurement.trace_snr = 1e-320"]),
    # Found by the CLI fuzz: record / 5e-324 is inf, whose round() overflowed.
    ("trace_sampling_interval_s = 5e-324", ["measurement.trace_sampling_interval_s = 5e-324",
                                            "4611686018427387904 samples"]),
])
def test_synth_traces_scene_keys_out_of_bounds_exit_2(tmp_path, capsys, extra, pieces):
    path = _scene_with(tmp_path, extra)
    assert main(["synth-traces", str(path), "--out", str(tmp_path / "t")]) == 2
    _one_line(capsys, str(path), *pieces)


@pytest.mark.parametrize(("extra", "key"), [
    ("trace_record_s = 1e-6\ntrace_sampling_interval_s = 1e-13", "trace_record_s = 1e-06"),
    ("trace_record_s = 1e-9\ntrace_sampling_interval_s = 1e-10", "gives 10 samples"),
    ("trace_record_s = 1e-7\ntrace_bandwidth_Hz = 1e6", "trace_bandwidth_Hz = 1000000.0"),
])
def test_scene_refuses_trace_keys_that_bound_each_other(tmp_path, extra, key):
    with pytest.raises(InputError, match=key.replace(".", r"\.").replace("+", r"\+")):
        load_scene(_scene_with(tmp_path, extra))


def test_sample_count_bounds_are_inclusive(scene):
    # 2 um is the shortest period of the scene; its default record is 50 ns.
    k = float(np.max(scene.measurement.k_rad_per_m))
    record = synth_traces._record(scene, k, default_settings(scene))
    one = dataclasses.replace(scene, measurement=dataclasses.replace(
        scene.measurement, k_rad_per_m=np.array([k]), wavelengths_m=np.array([2 * math.pi / k])))
    for n, fine in ((MIN_TRACE_SAMPLES, True), (MIN_TRACE_SAMPLES - 1, False),
                    (MAX_TRACE_SAMPLES, True), (MAX_TRACE_SAMPLES + 1, False)):
        options = {"record_s": record, "sampling_interval_s": record / n}
        if fine:
            assert synth_traces._n_samples(one, k, default_settings(one, **options))[1] == n
        else:
            with pytest.raises(InputError, match=f"gives {n} samples"):
                default_settings(one, **options)


def test_explicit_settings_are_checked_too(scene):
    settings = TraceSettings(sampling_interval_s=1e-16, bandwidth_Hz=1e9)
    with pytest.raises(InputError, match="`sampling_interval_s` = 1e-16 s"):
        synthesize_traces(scene, settings)


@pytest.mark.parametrize(("ratio", "refused"), [(100.0, True), (10.0, False),
                                                (math.sqrt(1 / MIN_DETECTOR_GAIN - 1) * 1.01,
                                                 True),
                                                (math.sqrt(1 / MIN_DETECTOR_GAIN - 1) * 0.99,
                                                 False)])
def test_detector_far_below_the_strongest_line_is_refused(ratio, refused):
    # Gain of the two-pole detector at f: 1 / (1 + (f / f_c)^2); refused below 1e-3, that
    # is above f = sqrt(999) f_c = 31.6 f_c.
    settings = TraceSettings(sampling_interval_s=1e-10, bandwidth_Hz=1e7,
                             origins=(("bandwidth_Hz", "--bandwidth"),))
    if refused:
        with pytest.raises(InputError, match=r"--bandwidth = 10000000\.0 Hz: the detector "
                                             r"passes"):
            synth_traces._check_detector(settings, ratio * 1e7, 1e6)
    else:
        synth_traces._check_detector(settings, ratio * 1e7, 1e6)


def test_sampling_below_a_lines_nyquist_warns_with_the_option(scene):
    k = 2 * math.pi / 3e-6
    f_N = resonances(scene.monolayer)["f_N_Hz"]
    c_R = resonances(scene.monolayer)["c_R_m_per_s"]
    f_R = c_R * k / (2 * math.pi)  # 1.14 GHz, above f_N = 132 MHz
    options = {"option_names": {"sampling_interval_s": "--sampling-interval"}}
    between = default_settings(scene, sampling_interval_s=0.5 / (0.5 * (f_N + f_R)),
                               record_s=1e-6, **options)
    with pytest.warns(UserWarning, match="--sampling-interval = .*Rayleigh") as caught:
        synth_traces._warn_above_nyquist(scene, k, between)
    assert "vertical contact resonance" not in str(caught[0].message)
    coarse = default_settings(scene, sampling_interval_s=0.5 / (0.9 * f_N), record_s=1e-5,
                              **options)
    with pytest.warns(UserWarning, match="vertical contact resonance .* and the Rayleigh"):
        synth_traces._warn_above_nyquist(scene, k, coarse)
    fine = default_settings(scene, sampling_interval_s=0.5 / (1.01 * f_R), record_s=1e-6)
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        synth_traces._warn_above_nyquist(scene, k, fine)


def test_a_detector_that_cuts_a_line_warns_with_the_option(scene):
    k = 2 * math.pi / 3e-6
    f_R = resonances(scene.monolayer)["c_R_m_per_s"] * k / (2 * math.pi)
    options = {"option_names": {"bandwidth_Hz": "--bandwidth"}, "record_s": 1e-6}
    # Gain 1 / (1 + (f / f_c)^2) below 1e-3 for f > 31.6 f_c: the Rayleigh-like line
    # (1.14 GHz) is cut by a 30 MHz detector, the contact resonance (132 MHz) is not.
    slow = default_settings(scene, bandwidth_Hz=f_R / 40, **options)
    with pytest.warns(UserWarning, match=r"--bandwidth = .* Hz: the detector passes less "
                                         r"than 0\.001 of the Rayleigh wave") as caught:
        synth_traces._warn_above_nyquist(scene, k, slow)
    assert "contact resonance" not in str(caught[0].message)
    import warnings
    fast = default_settings(scene, bandwidth_Hz=f_R / 30, **options)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        synth_traces._warn_above_nyquist(scene, k, fast)
