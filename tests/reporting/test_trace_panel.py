"""The trace panel of a report page (monofit.reporting.trace_panel): shown for a dataset made
through simulated traces, with the peaks file's lines marked and a trace that re-extracts
to them; a sentence instead for a direct dataset."""
from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers.fitcases import SILICA
from helpers.pages import check_page, html_page, markdown_images, named_tables
from monofit import load_scene, write_peaks
from monofit.extraction import extract_lines
from monofit.formats.peaks import Peaks, read_peaks
from monofit.reporting.report import generate_reports
from monofit.reporting.trace_panel import (
    DIRECT_NOTE,
    TRACE_FIGURE,
    TRACE_FILE,
    chosen_period,
    trace_panel,
)
from monofit.studies.synth import true_branches
from monofit.studies.synth_traces import (
    default_settings,
    made_through_traces,
    peaks_through_traces,
    settling_time,
    trace_at,
)

SCENE = """# description: a small isolated silica scene, its peaks through simulated traces
name = "tiny-traces"
""" + SILICA + """
[monolayer]
packing = "square"
interacting = false

[contact]
work_of_adhesion_J_m2 = 0.063

[model]
name = "elastic-full"

[measurement]
wavelengths_m = [3e-6, 5e-6]
sigma_Hz = 0.5e6
seed = 4
trace_record_s = 80e-9

[fit]
parameterisation = "stiffness"
n_walkers = 8
n_starts = 2
max_steps = 300
seed = 5
"""
_UNITS = {"GHz": 1e9, "MHz": 1e6, "kHz": 1e3, "Hz": 1.0}


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    """The scene file and its through-traces peaks file (written and read back)."""
    root = tmp_path_factory.mktemp("traces")
    (root / "scenes").mkdir()
    (root / "peaks").mkdir()
    scene_path = root / "scenes" / "tiny-traces.toml"
    scene_path.write_text(SCENE, encoding="utf-8")
    scene = load_scene(scene_path)
    peaks, _ = peaks_through_traces(scene)
    write_peaks(root / "peaks" / "tiny-traces.csv", peaks)
    return root, scene, read_peaks(root / "peaks" / "tiny-traces.csv")


@pytest.fixture(scope="module")
def panel(dataset):
    _, scene, peaks = dataset
    return trace_panel(scene, peaks)


def _rows_at(peaks, k):
    return np.flatnonzero(peaks.k_rad_per_m == k)


def test_chosen_period_has_the_most_lines_and_ties_take_the_middle():
    def peaks(counts):
        k = np.repeat(1e6 * np.arange(1, len(counts) + 1), counts)
        f = np.concatenate([1e8 * np.arange(1, c + 1) for c in counts])
        return Peaks(k_rad_per_m=k, f_Hz=f)

    assert chosen_period(peaks([2, 4, 3])) == 2e6
    assert chosen_period(peaks([3, 1, 3, 2, 3])) == 3e6  # three tied: the middle one
    assert chosen_period(peaks([3, 3, 1])) == 1e6  # two tied: the lower middle


def test_panel_marks_the_peaks_files_lines(dataset, panel):
    _, scene, peaks = dataset
    assert made_through_traces(peaks)
    assert panel.reason is None and panel.figure is not None
    k = chosen_period(peaks)
    rows = _rows_at(peaks, k)
    counts = [len(_rows_at(peaks, value)) for value in np.unique(peaks.k_rad_per_m)]
    assert len(rows) == max(counts)
    document = panel.document
    assert document["k_rad_per_m"] == k and document["n_lines"] == len(rows)
    assert [line["row"] for line in document["lines"]] == list(rows + 1)
    assert_allclose([line["f_Hz"] for line in document["lines"]], peaks.f_Hz[rows],
                    rtol=1e-12, atol=0)
    # The figure: the red lines of the spectrum are the peaks file's frequencies, the
    # dashed ones the true bound branches at that k.
    spectrum = panel.figure.axes[1]
    unit = re.search(r"\((\w+)\)", spectrum.get_xlabel()).group(1)
    marked = [line.get_xdata()[0] * _UNITS[unit] for line in spectrum.get_lines()
              if line.get_gid() == "extracted-line"]
    assert_allclose(marked, peaks.f_Hz[rows], rtol=1e-12, atol=0)
    true = true_branches(scene, 1.1 * k, n=11).f_Hz[-2]  # an independent grid through k
    true = np.sort(true[np.isfinite(true)])
    branches = [line.get_xdata()[0] * _UNITS[unit] for line in spectrum.get_lines()
                if line.get_gid() == "true-branch"]
    assert_allclose(branches, true, rtol=1e-9)
    assert_allclose(document["branches_Hz"], true, rtol=1e-9)
    # Each line's distance to its nearest branch, in its sigmas, from the file's columns.
    for line, row in zip(document["lines"], rows):
        nearest = true[np.argmin(np.abs(true - peaks.f_Hz[row]))]
        assert line["pull"] == pytest.approx((peaks.f_Hz[row] - nearest) / peaks.sigma_Hz[row],
                                             rel=1e-9)


def test_regenerated_trace_reextracts_to_the_peaks_files_lines(dataset, panel):
    _, scene, peaks = dataset
    index = panel.document["index"]
    trace = trace_at(scene, index, default_settings(scene), seed=peaks.seed)
    assert trace.wavelength_m == scene.measurement.wavelengths_m[index]
    fit = extract_lines(trace.time_s, trace.signal, start_s=settling_time(scene,
                                                                          trace.k_rad_per_m))
    rows = _rows_at(peaks, trace.k_rad_per_m)
    assert len(fit.lines) == len(rows) >= 1
    for column in ("f_Hz", "sigma_Hz", "fwhm_Hz", "fwhm_sigma_Hz"):
        assert_allclose([getattr(line, column) for line in fit.lines],
                        getattr(peaks, column)[rows], rtol=1e-12, atol=0)


def test_a_dataset_the_scene_does_not_reproduce_gets_no_figure(dataset):
    _, scene, peaks = dataset
    other = trace_panel(scene, dataclasses.replace(peaks, seed=peaks.seed + 1))
    assert other.figure is None and "does not reproduce" in other.reason


def test_direct_dataset_gets_a_sentence_not_a_figure(dataset):
    _, scene, _ = dataset
    from monofit import synthesize

    peaks = synthesize(scene)
    assert peaks.notes[0].startswith(DIRECT_NOTE)  # the note synthesize writes
    direct = trace_panel(scene, peaks)
    assert direct.figure is None
    assert direct.reason.startswith("No trace is shown: this dataset is the direct path's")
    measured = trace_panel(scene, dataclasses.replace(peaks, notes=()))
    assert measured.figure is None and "not made from simulated traces" in measured.reason


@pytest.mark.long
def test_page_shows_the_trace_and_its_numbers(dataset):
    root, scene, peaks = dataset
    failures = generate_reports([scene.path], reports_dir=root / "reports",
                                peaks_dir=root / "peaks", echo=lambda message: None)
    assert failures == []
    folder = root / "reports" / "tiny-traces"
    page = folder / "index.html"
    assert TRACE_FIGURE in html_page(page).images
    assert TRACE_FIGURE in markdown_images(folder / "README.md")
    assert (folder / TRACE_FILE).is_file()
    # every number of the page (the trace tables' from trace.json) checked at its precision
    assert check_page(page, "fit/result.json") > 20
    tables = named_tables(page)
    k = chosen_period(peaks)
    assert [int(row[0]) for row in tables["trace_lines"][1:]] == list(_rows_at(peaks, k) + 1)
    assert "Trace and spectrum" in (folder / "README.md").read_text(encoding="utf-8")


def test_figure_takes_the_units_of_a_slow_scene():
    # A millimetre-bead scene: kHz lines in a record of milliseconds.
    from monofit.reporting.plots import plot_trace_spectrum

    time = 2e-6 * np.arange(2000)  # 4 ms
    signal = np.cos(2 * np.pi * 12e3 * time)
    frequency = np.linspace(0.0, 250e3, 500)
    figure = plot_trace_spectrum(time, signal, start_s=0.2e-3, fitted_time_s=time[100:],
                                 fitted_signal=signal[100:], frequency_Hz=frequency,
                                 power=1.0 + np.exp(-((frequency - 12e3) / 1e3) ** 2),
                                 threshold=1.5, lines_Hz=[12e3], branches_Hz=[12.01e3])
    trace_axes, spectrum_axes = figure.axes
    assert trace_axes.get_xlabel() == "time after the pump (ms)"
    assert spectrum_axes.get_xlabel() == "frequency (kHz)"
    assert spectrum_axes.get_xlim() == pytest.approx((0.0, 1.3 * 12.01))
    marked = [line.get_xdata()[0] for line in spectrum_axes.get_lines()
              if line.get_gid() == "extracted-line"]
    assert marked == pytest.approx([12.0], rel=1e-12)
    assert any(text.get_text() == "not fitted" for text in trace_axes.texts)
