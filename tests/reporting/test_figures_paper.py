"""Figures fit for a paper: units and Greek in the labels (µm, 2π/k), branch panels named by
their character from the mode amplitudes, legends outside the data (their boxes overlap no
axes and no data point), a marked symlog residual axis."""
import re

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from helpers.paths import ROOT
from monofit import load_scene, synthesize
from monofit.models import resonances, solve
from monofit.models.character import branch_name
from monofit.reporting.plots import plot_peaks, plot_trace_spectrum
from monofit.reporting.report_plots import (
    plot_branch_character,
    plot_fit_dispersion,
    plot_residuals,
)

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


def _data_points_px(ax):
    """Display coordinates of every drawn data marker and line vertex of `ax`."""
    points = []
    for line in ax.get_lines():
        xy = np.column_stack(line.get_data()).astype(float)
        if len(xy) and line.get_transform() == ax.transData:
            points.append(ax.transData.transform(xy[np.all(np.isfinite(xy), axis=1)]))
    return np.concatenate(points) if points else np.empty((0, 2))


def _assert_legends_outside(figure):
    canvas = FigureCanvasAgg(figure)
    canvas.draw()
    renderer = canvas.get_renderer()
    legends = list(figure.legends) + [ax.get_legend() for ax in figure.axes
                                      if ax.get_legend() is not None]
    assert legends, "the figure has no legend"
    for legend in legends:
        box = legend.get_window_extent(renderer)
        frame = figure.bbox
        assert frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0, legend
        for ax in figure.axes:
            if not ax.get_visible() or ax.get_label() == "<colorbar>":
                continue
            assert not box.overlaps(ax.get_window_extent(renderer)), (legend, ax)
            points = _data_points_px(ax)
            inside = ((points[:, 0] >= box.x0) & (points[:, 0] <= box.x1)
                      & (points[:, 1] >= box.y0) & (points[:, 1] <= box.y1))
            assert not inside.any()


def test_legends_lie_outside_every_axes_and_cover_no_data_point():
    scene, dispersion = _interacting()
    peaks = synthesize(scene)
    marks = resonances(scene.monolayer)
    _assert_legends_outside(plot_peaks(dispersion, peaks, resonances=marks))
    _assert_legends_outside(plot_fit_dispersion(dispersion, peaks, resonances=marks))
    _assert_legends_outside(plot_fit_dispersion(dispersion, peaks, resonances=marks,
                                                zoom=False))
    rng = np.random.default_rng(4)
    z = rng.standard_normal(len(peaks))
    z[[2, 7]] = (40.0, -25.0)
    figure = plot_residuals(peaks.k_rad_per_m, z, band_low=z - 2, band_high=z + 2,
                            flagged=[2, 7])
    _assert_legends_outside(figure)
    assert figure.axes[0].get_yscale() == "symlog"
    assert "linear within \u00b13, log beyond" in figure.axes[0].get_ylabel()
    time = np.arange(2000) * 1e-10
    signal = np.exp(-time / 5e-8) * np.cos(2 * np.pi * 1e8 * time)
    frequency = np.linspace(0, 5e8, 400)
    _assert_legends_outside(plot_trace_spectrum(
        time, signal, start_s=2e-8, fitted_time_s=time[200:], fitted_signal=signal[200:],
        frequency_Hz=frequency, power=1.0 / (1.0 + ((frequency - 1e8) / 5e6) ** 2),
        threshold=1e-2, lines_Hz=[1e8], branches_Hz=[1.01e8]))


def test_residual_axis_stays_linear_and_unmarked_without_far_residuals():
    z = np.linspace(-2.5, 2.5, 12)
    figure = plot_residuals(np.linspace(1e5, 1e6, 12), z)
    assert figure.axes[0].get_yscale() == "linear"
    assert figure.axes[0].get_ylabel() == "residual / width"


def test_leaky_pole_ends_mark_tracks_that_start_or_stop_inside_the_grid():
    from monofit.reporting.plots import leaky_pole_ends

    nan = np.nan
    # slot 0: bound all along; slot 1: a pole found at i = 2..5 only; slot 2: a pole over
    # the whole grid that turns bound (Im f -> 0) at i = 4 and goes on
    f = np.array([[10, nan, 300], [11, nan, 301], [12, 150, 302], [13, 151, 303],
                  [14, 152, 304], [15, 153, 305], [16, nan, 306]], dtype=float)
    half = np.array([[0, 0, 5], [0, 0, 4], [0, 2, 3], [0, 2, 2], [0, 2, 0], [0, 2, 0],
                     [0, 0, 0]], dtype=float)
    assert leaky_pole_ends(f, half) == [(2, 1), (5, 1)]


def test_leaky_figure_marks_where_the_solver_loses_a_pole():
    scene = load_scene(SCENES / "silica-leaky.toml")
    k = 3.45e5 * np.arange(1, 201) / 200
    leaky = solve(scene.monolayer, k, "elastic-longwave", leaky=True)
    bound = solve(scene.monolayer, k, "elastic-longwave")
    figure = plot_peaks(bound, synthesize(scene), leaky=leaky,
                        resonances=resonances(scene.monolayer))
    marks = [line for line in figure.axes[0].get_lines() if line.get_gid() == "leaky-pole-end"]
    assert len(marks) == 1 and len(marks[0].get_xdata()) >= 1
    # each mark sits on a broadened root of the solve (k in rad/µm, f in MHz)
    for x, y in zip(marks[0].get_xdata(), marks[0].get_ydata()):
        i = int(np.argmin(np.abs(k * 1e-6 - x)))
        row = leaky.f_Hz[i]
        j = int(np.nanargmin(np.abs(row.real / 1e6 - y)))
        assert abs(row[j].real / 1e6 - y) < 1e-9 and row[j].imag > 0


def test_flagged_row_labels_stay_inside_the_figure():
    k = np.linspace(1e5, 2e6, 12)
    z = np.linspace(-1.0, 1.0, 12)
    z[[0, 11]] = (35.0, -20.0)  # flagged at both ends of the k axis
    figure = plot_residuals(k, z, flagged=[0, 11])
    canvas = FigureCanvasAgg(figure)
    canvas.draw()
    frame = figure.bbox
    labels = [text for text in figure.axes[0].texts if text.get_text().startswith("row ")]
    assert [text.get_text() for text in labels] == ["row 1", "row 12"]
    for text in labels:
        box = text.get_window_extent(canvas.get_renderer())
        assert frame.x0 <= box.x0 and box.x1 <= frame.x1, text.get_text()


def test_posterior_axes_carry_no_offset():
    from monofit.reporting.posterior_plots import plot_corner

    rng = np.random.default_rng(7)
    narrow = 0.0630000 + 6e-7 * rng.standard_normal((4000, 1))  # a w known to 1e-5
    for samples, names in ((narrow, ["work_of_adhesion_J_m2"]),
                           (np.column_stack([narrow[:, 0], 992.7 + 0.8 * rng.standard_normal(
                               4000)]), ["work_of_adhesion_J_m2", "K_N_N_per_m"])):
        figure = plot_corner(samples, names)
        FigureCanvasAgg(figure).draw()
        for ax in figure.axes:
            if not ax.get_visible():
                continue
            for axis in (ax.xaxis, ax.yaxis):
                assert axis.get_offset_text().get_text() == "", axis.get_offset_text()
        ticks = [float(re.sub(r"[^0-9.e-]", "", t.get_text().replace("\u2212", "-")
                              .replace("mathdefault", "")))
                 for t in figure.axes[len(names) * (len(names) - 1)].get_xticklabels()
                 if t.get_text()]  # the bottom-left panel: w along x
        assert ticks and all(abs(t - 0.063) < 1e-5 for t in ticks)  # the values themselves


def test_corner_caption_names_a_truth_only_where_there_is_one():
    from monofit.formats.record import FitRecord
    from monofit.reporting.document import Figure as PageFigure
    from monofit.reporting.scene_page import _parameter_blocks

    def caption(truth):
        entry = {"median": 1.0, "q16": 0.9, "q84": 1.1, "q02.5": 0.8, "q97.5": 1.2,
                 "lsq": 1.0, "lsq_stderr": 0.1, "unit": "N/m", "constrained": True}
        if truth is not None:
            entry["truth"] = truth
        result = {"scene": "s", "model": "m", "parameters": {"K_N_N_per_m": entry}}
        blocks = _parameter_blocks(FitRecord.from_json(result))
        return next(b for b in blocks if isinstance(b, PageFigure)).caption

    assert "truth in blue" in caption(1.0)
    assert "truth" not in caption(None)


def test_calibration_legends_lie_outside_the_data():
    from monofit.reporting.calibration_plots import plot_coverage, plot_pp

    rng = np.random.default_rng(2)
    _assert_legends_outside(plot_pp({"K_N_N_per_m": np.sort(rng.uniform(size=40))}))
    levels = [0.5, 0.68, 0.95]
    _assert_legends_outside(plot_coverage(
        ["K_N_N_per_m"], levels, np.array([[0.48, 0.7, 0.93]]), np.full((1, 3), 0.05),
        np.full((1, 3), 0.05)))


@pytest.mark.parametrize("n_parameters", [1, 2])
def test_corner_titles_and_dashed_lines_show_the_given_quantiles_not_the_samples(n_parameters):
    """One median for the figure and the table: given the fit's quantiles (a grid's
    quadrature ones, here 0.3 sd off the samples' median), the panel titles and the dashed
    lines show them, not the quantiles of the samples."""
    from monofit.reporting.posterior_plots import plot_corner

    rng = np.random.default_rng(11)
    names = ["K_N_N_per_m", "K_S_N_per_m"][:n_parameters]
    samples = np.column_stack([1000.0 + 10.0 * rng.standard_normal(4096)
                               for _ in names])
    given = {name: (982.0, 993.0, 1003.0, 1013.0, 1024.0) for name in names}
    figure = plot_corner(samples, names, quantiles=given)
    diagonal = ([figure.axes[0]] if n_parameters == 1 else
                [figure.axes[i * n_parameters + i] for i in range(n_parameters)])
    for ax in diagonal:
        title = ax.get_title()
        median = float(re.search(r"= \$([0-9.]+)\^", title).group(1))
        assert median == pytest.approx(1003.0, abs=0.5), title   # the given median, rounded
        plus = float(re.search(r"\^\{\+([0-9.]+)\}", title).group(1))
        minus = float(re.search(r"_\{-([0-9.]+)\}", title).group(1))
        assert (plus, minus) == pytest.approx((10.0, 10.0), abs=0.5), title
        dashed = sorted(line.get_xdata()[0] for line in ax.get_lines()
                        if line.get_linestyle() == "--" and line.get_color() == "k")
        assert dashed == pytest.approx([982.0, 1003.0, 1024.0], abs=1e-9)
    # without them, the samples' own median (near 1000, not 1003)
    title = plot_corner(samples, names).axes[0].get_title()
    assert float(re.search(r"= \$([0-9.]+)\^", title).group(1)) == pytest.approx(1000.0, abs=1.0)
