"""The command line on traces as they come: raw exports, scope tables, the trace options,
the default start, and the refusals of hostile trace input (exit 2, one line naming the
file, the key or column and the value, never a phantom file)."""
import math
import shutil

import numpy as np
import pytest

from helpers.paths import ROOT
from monofit.api import is_trace_source, peaks_from_traces, trace_starts
from monofit.cli import main
from monofit.formats.peaks import read_peaks
from monofit.formats.traces import Trace, read_trace, write_trace

PYTGS = ROOT / "tests" / "data" / "pytgs"
SCENE = ROOT / "data_synthetic" / "scenes" / "silica-isolated.toml"
DT = 2.5e-10
F_LINE = 2e8


def line_trace(n=400, seed=1, t0=0.0, dt=DT):
    """A damped 200 MHz line on an exponential background, white noise (seeded)."""
    rng = np.random.default_rng(seed)
    time = t0 + np.arange(n) * dt
    after = time - t0
    signal = (np.exp(-after / 4e-8) * np.cos(2 * np.pi * F_LINE * after)
              + 0.5 * np.exp(-after / 1e-7) + 0.01 * rng.standard_normal(n))
    return time, signal


@pytest.fixture
def trace_file(tmp_path):
    time, signal = line_trace()
    path = tmp_path / "line.csv"
    write_trace(path, Trace.from_wavelength(time, signal, 5e-6))
    return path


def error_line(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert err and "Traceback" not in "\n".join(err)
    return err[-1]


def test_extract_default_start_is_recorded(trace_file, tmp_path, capsys):
    out = tmp_path / "peaks.csv"
    assert main(["-q", "extract", str(trace_file), "--out", str(out)]) == 0
    peaks = read_peaks(out)
    assert np.abs(peaks.f_Hz - F_LINE).min() < 1e6
    time, signal = line_trace()
    from monofit.extraction import settling_start

    start = settling_start(time, signal)
    assert start == pytest.approx(4 / F_LINE, rel=0.03)  # no pre-trigger: pump at t = 0
    assert any(f"(from t = {start!r} s)" in note for note in peaks.notes)


def test_extract_start_negative_and_first_and_per_trace(trace_file, tmp_path):
    out = tmp_path / "peaks.csv"
    assert main(["-q", "extract", str(trace_file), "--out", str(out), "--start", "-1e-9"]) == 0
    assert any("(from t = -1e-09 s)" in note for note in read_peaks(out).notes)
    assert main(["-q", "extract", str(trace_file), "--out", str(out), "--start", "first"]) == 0
    assert not any("from t =" in note for note in read_peaks(out).notes)
    assert main(["-q", "extract", str(trace_file), "--out", str(out),
                 "--start", "auto,3e-9"]) == 2  # two starts for one trace


def test_trace_starts_accepts_numpy_integers(trace_file):
    trace = read_trace(trace_file)
    assert trace_starts([trace], np.int64(0)) == [0.0]
    assert trace_starts([trace, trace], [None, np.float32(1e-9)]) == [None, float(np.float32(1e-9))]
    with pytest.raises(Exception, match="'auto', None or a number"):
        trace_starts([trace], True)
    peaks, _ = peaks_from_traces([trace_file], start_s=np.int64(0))
    assert len(peaks) >= 1


def test_extract_lines_accepts_numpy_integer_start():
    from monofit.extraction import extract_lines

    time, signal = line_trace()
    fit = extract_lines(time, signal, start_s=np.int64(0))
    assert fit.lines and abs(fit.lines[0].f_Hz - F_LINE) < 1e6


def test_byte_order_mark_trace_is_a_trace_for_fit(trace_file, tmp_path):
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + trace_file.read_bytes())
    assert is_trace_source(bom)
    peaks, _ = peaks_from_traces([bom])
    assert np.abs(peaks.f_Hz - F_LINE).min() < 1e6


def test_times_in_ns_name_the_trace_not_a_phantom(tmp_path, capsys):
    time, signal = line_trace()
    path = tmp_path / "ns.csv"
    write_trace(path, Trace.from_wavelength(time * 1e9, signal, 5e-6))
    assert main(["-q", "extract", str(path), "--out", str(tmp_path / "p.csv")]) == 2
    line = error_line(capsys)
    assert "<peaks to write>" not in line
    assert f"{path}: the peaks extracted from these traces fail the peaks-file checks" in line
    assert "column f_Hz" in line and "--time-unit" in line


def test_times_in_ns_read_with_time_unit(tmp_path):
    time, signal = line_trace()
    path = tmp_path / "ns.csv"
    write_trace(path, Trace.from_wavelength(time * 1e9, signal, 5e-6))
    out = tmp_path / "p.csv"
    assert main(["-q", "extract", str(path), "--time-unit", "ns", "--out", str(out)]) == 0
    assert np.abs(read_peaks(out).f_Hz - F_LINE).min() < 1e6


def test_two_identical_trace_files_are_named(trace_file, tmp_path, capsys):
    copy = tmp_path / "copy.csv"
    shutil.copyfile(trace_file, copy)
    assert main(["-q", "extract", str(trace_file), str(copy), "--out",
                 str(tmp_path / "p.csv")]) == 2
    line = error_line(capsys)
    assert "<peaks to write>" not in line
    assert f"{trace_file} and {copy}: the same line" in line


def test_fit_on_traces_runs_the_peaks_file_checks(tmp_path, capsys):
    """`fit TRACES` refuses the extracted peaks a peaks file could not hold, before fitting."""
    time, signal = line_trace()
    path = tmp_path / "ns.csv"
    write_trace(path, Trace.from_wavelength(time * 1e9, signal, 5e-6))
    assert main(["-q", "fit", str(path), "--scene", str(SCENE), "--out",
                 str(tmp_path / "fit")]) == 2
    line = error_line(capsys)
    assert "<peaks to write>" not in line and "fail the peaks-file checks" in line
    assert not (tmp_path / "fit" / "result.json").exists()


def test_wavelength_1e_320_names_the_key(tmp_path, capsys):
    path = tmp_path / "tiny.csv"
    path.write_text("# wavelength_m: 1e-320\ntime_s,signal\n" + "".join(
        f"{i * DT!r},{math.sin(i)!r}\n" for i in range(20)))
    assert main(["-q", "extract", str(path), "--out", str(tmp_path / "p.csv")]) == 2
    assert f"{path}: line 1: '# wavelength_m:' comment '1e-320'" in error_line(capsys)
    with pytest.raises(SystemExit) as info:  # argparse refuses it, naming the option
        main(["-q", "extract", str(path), "--wavelength", "1e-320", "--out",
              str(tmp_path / "p.csv")])
    assert info.value.code == 2
    assert "argument --wavelength: expected a finite positive number, got '1e-320'" in (
        error_line(capsys))


def test_trace_record_1e_300_names_the_key(tmp_path, capsys):
    text = SCENE.read_text().replace("[measurement]\n", "[measurement]\ntrace_record_s = 1e-300\n")
    scene = tmp_path / "scene.toml"
    scene.write_text(text)
    assert main(["-q", "synth-traces", str(scene), "--out", str(tmp_path / "t")]) == 2
    assert f"{scene}: measurement.trace_record_s = 1e-300" in error_line(capsys)


@pytest.mark.parametrize("kind", ["dangling", "loop"])
def test_bad_link_in_a_trace_folder_is_reported(trace_file, tmp_path, capsys, kind):
    link = tmp_path / f"{kind}.csv"
    link.symlink_to(tmp_path / "nowhere.csv" if kind == "dangling" else link)
    assert main(["-q", "extract", str(tmp_path), "--out", str(tmp_path / "p.out")]) == 2
    assert f"{link}: a link to nothing (dangling) or a loop of links" in error_line(capsys)


def test_scope_export_recipe(tmp_path):
    """An oscilloscope CSV: five-figure times in ns, no header comment, a two-column header,
    the grating period given with --wavelength."""
    time, signal = line_trace(n=600, t0=-2e-8, dt=0.2468e-9)  # not exact in five figures
    rows = "".join(f"{t / 1e-9:.4e},{s:.5f}\n" for t, s in zip(time, signal))
    path = tmp_path / "scope.csv"
    path.write_text("Time,Ch1\n" + rows)
    out = tmp_path / "p.csv"
    assert main(["-q", "extract", str(path), "--time-unit", "ns", "--wavelength", "5e-6",
                 "--out", str(out)]) == 0
    peaks = read_peaks(out)
    assert peaks.wavelength_m[0] == 5e-6
    assert np.abs(peaks.f_Hz - F_LINE).min() < 1e6
    assert any(note.startswith("trace scope.csv: times as written rounded")
               for note in peaks.notes)


def test_extract_lab_pair_given_explicitly_and_options_conflict(tmp_path, capsys):
    pos = PYTGS / "Tungsten_Calibration-2025-04-28-04.00um-spot01-POS-1.txt"
    neg = PYTGS / "Tungsten_Calibration-2025-04-28-04.00um-spot01-NEG-1.txt"
    with pytest.raises(SystemExit):  # argparse: --wavelength and --k exclude each other
        main(["extract", "--pair", str(pos), str(neg), "--wavelength", "4e-6", "--k", "1e6",
              "--out", str(tmp_path / "p.csv")])
    assert main(["-q", "extract", "--out", str(tmp_path / "p.csv")]) == 2
    assert "give the traces" in error_line(capsys)


def test_fit_takes_the_period_from_a_scene_of_one(tmp_path, capsys):
    """A trace without its period, fitted with a scene whose [measurement] has one: the
    scene's period is used (here the extraction then meets the peaks-file checks, since the
    times are in ns: the message is about them, not about a missing period)."""
    time, signal = line_trace()
    rows = "".join(f"{float(t) * 1e9!r},{float(s)!r}\n" for t, s in zip(time, signal))
    path = tmp_path / "noperiod.csv"
    path.write_text("time_s,signal\n" + rows)
    text = SCENE.read_text()
    start = text.index("wavelengths_m = [")
    end = text.index("]", start) + 1
    one = tmp_path / "one.toml"
    one.write_text(text[:start] + "wavelengths_m = [5e-6]" + text[end:])
    assert main(["-q", "fit", str(path), "--scene", str(SCENE), "--out",
                 str(tmp_path / "fit")]) == 2
    assert "needs its grating period" in error_line(capsys)
    assert main(["-q", "fit", str(path), "--scene", str(one), "--out",
                 str(tmp_path / "fit1")]) == 2
    line = error_line(capsys)
    assert "fail the peaks-file checks" in line and "wavelength_m" in line
