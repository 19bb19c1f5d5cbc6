"""Figures: plot functions return figures and write nothing; the command writes the file."""
import os
from pathlib import Path

import numpy as np
import pytest
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from numpy.testing import assert_allclose

from monofit import load_scene, synthesize
from monofit.cli import main
from monofit.models import Dispersion, resonances
from monofit.reporting.plots import _segments, _wavelength_ticks, plot_peaks
from monofit.studies.synth import true_branches

SCENES = Path(__file__).resolve().parents[1] / "data_synthetic" / "scenes"
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def steel():
    scene = load_scene(SCENES / "steel-beads-mm.toml")
    return scene, synthesize(scene), true_branches(scene, 350.0, n=120)


def test_plot_returns_a_figure_and_writes_nothing(tmp_path, monkeypatch, steel):
    scene, peaks, dispersion = steel
    monkeypatch.chdir(tmp_path)
    figure = plot_peaks(dispersion, peaks, resonances=resonances(scene.monolayer),
                        title="steel")
    assert isinstance(figure, Figure)
    assert os.listdir(tmp_path) == []
    ax = figure.axes[0]
    assert ax.get_title() == "steel"
    assert ax.get_xlabel() == "wavenumber k (rad/mm)"  # cm wavelengths: rad/mm
    assert ax.get_ylabel() == "frequency (kHz)"
    labels = ax.get_legend_handles_labels()[1]
    assert labels == ["$c_R k$", "$c_T k$", f"peaks ({len(peaks)})"]
    collections = [c for c in ax.collections if isinstance(c, LineCollection)]
    solid, dotted = collections[:2]
    assert len(solid.get_segments()) > 0 and len(dotted.get_segments()) > 0  # f_RH is invisible
    texts = [child.get_text() for child in ax.texts]
    assert texts == ["$f_{N}$", "$f_{RH}$"]  # isolated: no f_HR


def test_plot_into_given_axes(steel):
    scene, peaks, dispersion = steel
    figure = Figure()
    ax = figure.add_subplot(1, 2, 2)
    assert plot_peaks(dispersion, peaks, ax=ax) is figure
    assert plot_peaks(dispersion, None, ax=figure.add_subplot(1, 2, 1)) is figure


def test_segments_follow_branches_across_a_vanishing_root():
    """Roots are renumbered when the lowest branch leaves; lines must not jump."""
    k = np.array([1.0, 2.0, 3.0])
    f = np.array([[10.0, 100.0, 200.0], [5.0, 101.0, 201.0], [102.0, 202.0, np.nan]])
    weight = np.ones_like(f)
    modes = np.ones(f.shape + (5,))
    segments, segment_weight = _segments(k, f, weight)
    pairs = sorted((s[0, 1], s[1, 1]) for s in segments)
    # 5 (k = 2) is not joined to 102 (k = 3): 102 continues 101.
    assert pairs == [(10.0, 5.0), (100.0, 101.0), (101.0, 102.0), (200.0, 201.0),
                     (201.0, 202.0)]
    assert_allclose(segment_weight, 1.0)
    dispersion = Dispersion(k=k, omega=2 * np.pi * f, modes=modes, model="test")
    assert isinstance(plot_peaks(dispersion), Figure)


def test_wavelength_ticks_are_round_and_apart():
    ticks = _wavelength_ticks(3.5)  # rad/um
    assert ticks[0] == 2.0
    assert all(2 * np.pi / t <= 3.5 for t in ticks)
    positions = 2 * np.pi / np.array(ticks)
    assert np.all(-np.diff(positions) >= 0.06 * 3.5)


def test_plot_peaks_command(tmp_path, capsys):
    scene = SCENES / "silica-isolated.toml"
    peaks = tmp_path / "peaks.csv"
    assert main(["synth", str(scene), "--out", str(peaks)]) == 0
    out = tmp_path / "figure.png"
    assert main(["plot-peaks", str(scene), str(peaks), "--out", str(out)]) == 0
    data = out.read_bytes()
    assert data.startswith(PNG)
    assert b"Software" not in data  # no version stamp: the committed figures stay put
    assert sorted(os.listdir(tmp_path)) == ["figure.png", "peaks.csv"]
    # Without a peaks file: the synthetic peaks of the scene.
    assert main(["plot-peaks", str(scene), "--out", str(tmp_path / "b.png")]) == 0
    assert (tmp_path / "b.png").read_bytes().startswith(PNG)
    assert capsys.readouterr().err == ""


def test_plot_peaks_command_bad_input_exits_2(tmp_path, capsys):
    scene = SCENES / "silica-isolated.toml"
    peaks = tmp_path / "bad.csv"
    peaks.write_text("k_rad_per_m,f_Hz\n1e6,-1\n", encoding="utf-8")
    assert main(["plot-peaks", str(scene), str(peaks), "--out", str(tmp_path / "f.png")]) == 2
    err = capsys.readouterr().err
    assert "bad.csv: row 1 (line 2), column f_Hz = '-1': must be positive" in err
    assert "Traceback" not in err
    assert main(["plot-peaks", str(scene), "--out", str(tmp_path / "f.xyz")]) == 2
    assert "format 'xyz' is not supported" in capsys.readouterr().err
    assert not (tmp_path / "f.png").exists() and not (tmp_path / "f.xyz").exists()
