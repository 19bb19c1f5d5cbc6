"""The dispersion figure's leaky branches: a band Re f +- Im f around a line at Re f."""
import math

import numpy as np
from matplotlib.collections import LineCollection, PolyCollection

from helpers.paths import ROOT
from monofit import load_scene, synthesize
from monofit.models import resonances, solve
from monofit.reporting.plots import plot_peaks
from monofit.reporting.report_plots import plot_fit_dispersion

SCENE = ROOT / "data_synthetic" / "scenes" / "silica-leaky.toml"


def test_leaky_band_is_re_plus_minus_im():
    scene = load_scene(SCENE)
    k = 2 * math.pi / np.linspace(100e-6, 20e-6, 40)
    model = "elastic-longwave"
    bound = solve(scene.monolayer, k, model)
    leaky = solve(scene.monolayer, k, model, leaky=True)
    figure = plot_peaks(bound, synthesize(scene), leaky=leaky, colorbar=False)
    ax = figure.axes[0]
    bands = [c for c in ax.collections if isinstance(c, PolyCollection)
             and not isinstance(c, LineCollection)]
    assert len(bands) == 1
    assert "leaky" in bands[0].get_label()
    f = leaky.f_Hz / 1e6  # the axis is in MHz, k in rad/um
    # Every band vertex lies at Re f -+ Im f of a broadened root at its k.
    for quad in bands[0].get_paths():
        for x, y in quad.vertices[:4]:
            i = int(np.argmin(np.abs(k / 1e6 - x)))
            assert abs(k[i] / 1e6 - x) < 1e-9
            row = f[i][np.isfinite(f[i].real)]
            gap = np.min(np.minimum(np.abs(row.real - row.imag - y),
                                    np.abs(row.real + row.imag - y)))
            assert gap < 1e-9
    # One polygon per pair of neighbouring wavenumbers per broadened branch.
    n_broad = np.sum(np.isfinite(leaky.f_Hz.real) & (leaky.f_Hz.imag > 0), axis=1)
    assert len(bands[0].get_paths()) <= int(np.sum(np.minimum(n_broad[:-1], n_broad[1:])))
    assert len(bands[0].get_paths()) >= 2 * (len(k) - 1) - 2


def test_no_band_without_leaky_or_width():
    scene = load_scene(SCENE)
    k = 2 * math.pi / np.linspace(20e-6, 10e-6, 10)  # all bound, lossless
    bound = solve(scene.monolayer, k, "vertical")
    leaky = solve(scene.monolayer, k, "vertical", leaky=True,
                  max_frequency_Hz=0.99 * scene.monolayer.substrate.c_T * k / (2 * math.pi)
                  + 1.0)
    for figure in (plot_peaks(bound, colorbar=False),
                   plot_fit_dispersion(bound, synthesize(scene), leaky=leaky,
                                       resonances=resonances(scene.monolayer))):
        assert not any(isinstance(c, PolyCollection) and not isinstance(c, LineCollection)
                       and "leaky" in str(c.get_label()) for ax in figure.axes
                       for c in ax.collections)
