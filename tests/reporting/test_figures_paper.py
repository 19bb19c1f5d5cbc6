"""Figures fit for a paper: units and Greek in the labels (µm, 2π/k), branch panels named by
their character from the mode amplitudes."""
import numpy as np

from monofit import load_scene, synthesize
from monofit.models import resonances, solve
from monofit.models.character import branch_name
from monofit.reporting.plots import plot_peaks
from monofit.reporting.report_plots import plot_branch_character
from paths import ROOT

SCENES = ROOT / "data_synthetic" / "scenes"


def _interacting():
    scene = load_scene(SCENES / "silica-interacting.toml")
    k = np.linspace(1e4, 1.2e6, 200)
    return scene, solve(scene.monolayer, k, "elastic-longwave")


def test_axis_labels_carry_the_unit_in_unicode():
    scene, dispersion = _interacting()
    figure = plot_peaks(dispersion, synthesize(scene), resonances=resonances(scene.monolayer))
    ax = figure.axes[0]
    top = ax.child_axes[0]  # the secondary x axis: round wavelengths
    assert ax.get_xlabel() == "wavenumber k (rad/\u00b5m)"
    assert top.get_xlabel() == "wavelength 2\u03c0/k (\u00b5m)"
    assert ax.get_ylabel() == "frequency (MHz)"


def test_branch_panels_are_named_by_their_character():
    _, dispersion = _interacting()
    figure = plot_branch_character(dispersion)
    titles = [ax.get_title() for ax in figure.axes if ax.get_visible() and ax.get_title()]
    names = [branch_name(dispersion.modes[:, b]) for b in range(4)]
    assert names == ["Rayleigh-like \u2192 HR", "HR \u2192 N", "N \u2192 RH",
                     "RH \u2192 Rayleigh-like"]
    assert [t.split(" (branch")[0] for t in titles] == names
    assert [t.split("(branch ")[1].split(")")[0] for t in titles] == ["0", "1", "2", "3"]
