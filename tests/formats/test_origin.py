"""The data-origin line: ``# origin: measured | simulated`` in peaks and trace files, what
writes it (synth, synth-traces, the extraction of traces that all say one origin) and what
reads it (``[fit] data = "auto"``, with the ``# truth:`` rule for files without it)."""
import numpy as np
import pytest

from monofit import InputError
from monofit.api import peaks_from_traces
from monofit.formats.parameters import FitConfig
from monofit.formats.peaks import ORIGINS, Peaks, format_peaks, read_peaks, write_peaks
from monofit.formats.traces import Trace, format_trace, read_trace, write_trace
from monofit.inference.params import is_measured

HEADER = "k_rad_per_m,f_Hz,sigma_Hz\n1e6,5e8,1e6\n2e6,9e8,1e6\n"
DT, F_LINE = 2.5e-10, 2e8


def _peaks(origin=None, truth=None):
    return Peaks(k_rad_per_m=[1e6, 2e6], f_Hz=[5e8, 9e8], sigma_Hz=[1e6, 1e6],
                 truth=truth or {}, origin=origin)


@pytest.mark.parametrize("origin", ORIGINS)
def test_peaks_origin_round_trips_as_one_comment_line(tmp_path, origin):
    peaks = _peaks(origin, {"K_N_N_per_m": 1e3})
    text = format_peaks(peaks)
    assert text.splitlines().count(f"# origin: {origin}") == 1
    path = tmp_path / "p.csv"
    write_peaks(path, peaks)
    back = read_peaks(path)
    assert back.origin == origin and back == peaks
    assert back != _peaks(None, {"K_N_N_per_m": 1e3})  # the origin is part of equality


def test_peaks_without_the_line_have_no_origin_and_write_none(tmp_path):
    path = tmp_path / "p.csv"
    path.write_text(HEADER, encoding="utf-8")
    assert read_peaks(path).origin is None
    assert "origin" not in format_peaks(_peaks())


@pytest.mark.parametrize(("comments", "says"), [
    ("# origin: synthetic\n", "line 1: '# origin:' comment 'synthetic': must be one of "
                              "measured, simulated"),
    ("# origin: simulated\n# origin: measured\n", "line 2: '# origin:' comment 'measured': "
                                                 "given twice"),
    ("# origin:\n", "line 1: '# origin:' comment: empty"),
])
def test_bad_origin_line_names_file_line_and_value(tmp_path, comments, says):
    path = tmp_path / "p.csv"
    path.write_text(comments + HEADER, encoding="utf-8")
    with pytest.raises(InputError) as info:
        read_peaks(path)
    assert str(info.value) == f"{path}: {says}"


def test_peaks_and_trace_refuse_an_unknown_origin_value():
    with pytest.raises(ValueError, match="`origin` must be one of measured, simulated"):
        _peaks("lab")
    with pytest.raises(ValueError, match="`origin` must be one of measured, simulated"):
        Trace(np.arange(64) * DT, np.zeros(64), 1e6, origin="lab")


# --------------------------------------------------------------------------- [fit] data


@pytest.mark.parametrize(("origin", "truth", "measured"), [
    ("measured", {"K_N_N_per_m": 1e3}, True),   # the line wins over the truth rule
    ("simulated", None, False),
    (None, {"K_N_N_per_m": 1e3}, False),        # old files: truth lines mean simulated
    (None, None, True),
])
def test_auto_reads_the_origin_line_then_the_truth_rule(origin, truth, measured):
    assert is_measured(FitConfig(), _peaks(origin, truth)) is measured


@pytest.mark.parametrize("data", ["measured", "simulated"])
def test_an_explicit_data_setting_overrides_the_origin_line(data):
    for origin in (*ORIGINS, None):
        assert is_measured(FitConfig(data=data), _peaks(origin)) is (data == "measured")


# --------------------------------------------------------------------------- traces


def _line_trace(origin, seed=1):
    rng = np.random.default_rng(seed)
    time = np.arange(400) * DT
    signal = (np.exp(-time / 4e-8) * np.cos(2 * np.pi * F_LINE * time)
              + 0.5 * np.exp(-time / 1e-7) + 0.01 * rng.standard_normal(time.size))
    return Trace.from_wavelength(time, signal, 5e-6, origin=origin)


def test_trace_origin_round_trips(tmp_path):
    trace = _line_trace("simulated")
    assert "# origin: simulated\n" in format_trace(trace)
    path = tmp_path / "t.csv"
    write_trace(path, trace)
    back = read_trace(path)
    assert back.origin == "simulated" and back == trace
    assert back != _line_trace(None)


def test_bad_trace_origin_names_file_line_and_value(tmp_path):
    path = tmp_path / "t.csv"
    write_trace(path, _line_trace(None))
    path.write_text("# origin: simulation\n" + path.read_text("utf-8"), encoding="utf-8")
    with pytest.raises(InputError) as info:
        read_trace(path)
    assert str(info.value) == (f"{path}: line 1: '# origin:' comment 'simulation': must be "
                               "one of measured, simulated")


@pytest.mark.parametrize(("origins", "expected"), [
    (("simulated", "simulated"), "simulated"),
    (("simulated", None), None),          # not every trace says it: not stated
    (("measured", "simulated"), None),
    ((None, None), None),
])
def test_extracted_peaks_carry_the_origin_every_trace_states(tmp_path, origins, expected):
    paths = []
    for index, origin in enumerate(origins):
        trace = _line_trace(origin, seed=index + 1)
        trace = Trace.from_wavelength(trace.time_s, trace.signal, 5e-6 * (1 + index),
                                      origin=origin)
        paths.append(tmp_path / f"t{index}.csv")
        write_trace(paths[-1], trace)
    peaks, _ = peaks_from_traces(paths)
    assert peaks.origin == expected
    assert np.abs(peaks.f_Hz - F_LINE).min() < 1e6  # the line was found
