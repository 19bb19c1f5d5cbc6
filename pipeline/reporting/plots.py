"""Figures. Each plot function takes data plus an optional ``ax`` and returns the figure;
none computes a model, calls ``savefig`` or ``show``. Only the commands write files.

Figures are built on :class:`matplotlib.figure.Figure` directly, not through ``pyplot``: no
global state, no window, any backend (files are written with Agg).
"""
from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.layout_engine import ConstrainedLayoutEngine

from ..formats.peaks import Peaks
from ..formats.scene import DEFAULT_VISIBILITY
from ..inference.visibility import visibility_weight
from ..models import Dispersion

__all__ = ["axis_frequency_unit", "axis_length_unit", "axis_time_unit", "legend_outside",
           "plain_text",
           "plot_peaks", "plot_trace_spectrum", "top_frequency"]

_FREQUENCY_UNITS = ((1e9, "GHz"), (1e6, "MHz"), (1e3, "kHz"), (1.0, "Hz"))
#: (metres per unit, unit) for wavelengths; wavenumbers are shown in rad per that unit.
_LENGTH_UNITS = ((1e-6, "\u00b5m"), (1e-3, "mm"), (1.0, "m"))
_TIME_UNITS = ((1.0, "s"), (1e-3, "ms"), (1e-6, "\u00b5s"), (1e-9, "ns"), (1e-12, "ps"))
_NICE_MANTISSAS = (1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 7.0)
_RESONANCES = (("f_N_Hz", "f_N"), ("f_RH_Hz", "f_RH"), ("f_HR_Hz", "f_HR"))
_CMAP = "viridis"
#: Least distance of two wavelength ticks: a fraction of the k axis, and inches.
_TICK_GAP, _TICK_GAP_INCHES = 0.06, 0.4


def plot_peaks(
    dispersion: Dispersion,
    peaks: Peaks | None = None,
    *,
    resonances: Mapping[str, float] | None = None,
    visibility: str = DEFAULT_VISIBILITY,
    threshold: float = 0.1,
    title: str | None = None,
    ax: Axes | None = None,
    colorbar: bool = True,
    leaky: Dispersion | None = None,
) -> Figure:
    """Peaks over the true dispersion branches.

    Each branch of `dispersion` is a line coloured by its visibility weight (colour bar),
    solid where the weight is at least `threshold` (a measurement sees it) and dotted where
    not. Peaks are points with their 1-sigma error bars. With `resonances` the substrate's
    Rayleigh and transverse lines f = c k / 2 pi are drawn, and the contact resonances
    f_N, f_RH and f_HR (when non-zero) as dashed horizontal lines. Frequency in GHz, MHz,
    kHz or Hz and wavenumber in rad/µm, rad/mm or rad/m, whichever suits the data; the top
    axis shows the wavelength 2π/k in the matching length unit.

    Parameters
    ----------
    dispersion : monofit.models.Dispersion
        True branches on a dense grid of wavenumbers (rad/m), ascending.
    peaks : Peaks, optional
        Measured or synthetic peaks.
    resonances : Mapping, optional
        The dict of :func:`monofit.models.resonances` (``c_R_m_per_s``, ``c_T_m_per_s``,
        ``f_N_Hz``, ``f_RH_Hz``, ``f_HR_Hz``).
    visibility : str
        Visibility rule of the weight (:mod:`monofit.inference.visibility`).
    threshold : float
        Detection threshold of the weight, in [0, 1].
    title : str, optional
    ax : matplotlib.axes.Axes, optional
        Axes to draw in; a new figure when not given.
    colorbar : bool
        Add the colour bar of the visibility weight beside `ax`.
    leaky : monofit.models.Dispersion, optional
        The leaky solve (`monofit.models.solve(..., leaky=True)`, complex frequencies) on a
        grid of k: its branches with a width (Im f > 0) are drawn as a purple line at Re f
        in a band Re f +- Im f (the half width at half maximum), over the real branches of
        `dispersion`.

    Returns
    -------
    matplotlib.figure.Figure
        The figure of `ax` (or the new one).
    """
    own_figure = ax is None
    if ax is None:
        figure = Figure(figsize=(7.0, 5.0), layout="constrained")
        ax = figure.add_subplot()
    else:
        figure = ax.figure
    k = np.asarray(dispersion.k, dtype=float)
    f = np.asarray(dispersion.f_Hz, dtype=float)
    weight = visibility_weight(dispersion.modes, visibility)

    k_max = float(k.max())
    f_top = top_frequency(f, peaks, resonances)
    if peaks is not None and len(peaks):
        k_max = max(k_max, float(peaks.k_rad_per_m.max()))
    f_scale, f_unit = axis_frequency_unit(f_top)
    length_scale, length_unit = axis_length_unit(2.0 * math.pi / k_max)
    k_scale = 1.0 / length_scale  # rad/m per rad/unit

    norm = Normalize(0.0, 1.0)
    segments, segment_weight = _segments(k / k_scale, f / f_scale, weight)
    seen = segment_weight >= threshold
    for mask, style, width in ((seen, "solid", 2.0), (~seen, "dotted", 1.2)):
        lines = LineCollection(segments[mask], cmap=_CMAP, norm=norm, linestyles=style,
                               linewidths=width, zorder=2)
        lines.set_array(segment_weight[mask])
        ax.add_collection(lines)
    if colorbar:
        colourbar_source = LineCollection([], cmap=_CMAP, norm=norm)
        colourbar_source.set_array(np.array([]))
        figure.colorbar(
            colourbar_source, ax=ax,
            label=f"{visibility} visibility weight (solid \u2265 {threshold:g}, dotted below)",
        )

    if leaky is not None:
        _draw_leaky(ax, leaky, k_scale, f_scale)

    if resonances is not None:
        k_line = np.array([0.0, k_max * 1.05])
        for key, label, colour in (("c_R_m_per_s", "$c_R k$", "0.35"),
                                   ("c_T_m_per_s", "$c_T k$", "0.65")):
            speed = resonances[key]
            ax.plot(k_line / k_scale, speed * k_line / (2 * math.pi) / f_scale,
                    color=colour, linewidth=1.0, label=label, zorder=1)
        marked = sorted((resonances.get(key, 0.0), label) for key, label in _RESONANCES)
        previous = -math.inf
        for value, label in marked:
            if value <= 0:
                continue
            ax.axhline(value / f_scale, color="tab:red", linestyle="--", linewidth=0.9,
                       zorder=1)
            # Labels of resonances closer than 4 % of the axis are pushed apart.
            close = value - previous < 0.04 * f_top * 1.08
            ax.annotate(f"${label[0]}_{{{label[2:]}}}$", (1.0, value / f_scale),
                        xycoords=("axes fraction", "data"), xytext=(3, 6 if close else 0),
                        textcoords="offset points", va="center", color="tab:red",
                        annotation_clip=False)
            previous = value

    if peaks is not None and len(peaks):
        sigma = None if peaks.sigma_Hz is None else peaks.sigma_Hz / f_scale
        ax.errorbar(peaks.k_rad_per_m / k_scale, peaks.f_Hz / f_scale, yerr=sigma,
                    fmt="o", markersize=3.5, color="black", ecolor="black", elinewidth=0.8,
                    capsize=0, label=f"peaks ({len(peaks)})", zorder=3)

    ax.set_xlim(0.0, k_max * 1.05 / k_scale)
    ax.set_ylim(0.0, f_top * 1.08 / f_scale)
    ax.set_xlabel(f"wavenumber k (rad/{length_unit})")
    ax.set_ylabel(f"frequency ({f_unit})")
    # The top axis is the bottom one (k) with ticks at round wavelengths: a reciprocal
    # transform would put k = 0 at an infinite wavelength.
    top = ax.secondary_xaxis("top")
    # ticks at least 6 % of the axis and 0.4 inch apart (a narrow panel has fewer)
    width_inches = ax.get_position().width * figure.get_figwidth()
    wavelengths = _wavelength_ticks(k_max * 1.05 / k_scale,
                                    gap=max(_TICK_GAP, _TICK_GAP_INCHES / width_inches))
    top.set_xticks([2.0 * math.pi / value for value in wavelengths],
                   labels=[f"{value:g}" for value in wavelengths])
    top.set_xlabel(f"wavelength 2\u03c0/k ({length_unit})")
    if title is not None:
        ax.set_title(plain_text(title))
    if own_figure:
        legend_outside(ax)
    return figure


def plot_trace_spectrum(
    time_s,
    signal,
    *,
    start_s: float,
    fitted_time_s,
    fitted_signal,
    frequency_Hz,
    power,
    threshold: float,
    lines_Hz,
    branches_Hz=(),
    title: str | None = None,
    fig: Figure | None = None,
) -> Figure:
    """One transient-grating trace (top) and the spectrum its lines were detected in (bottom).

    Top: the signal against time (ns, us or ms, whichever suits the record), the fitted
    model (background plus damped sinusoids) over the fitted span, and the span before
    `start_s` shaded and labelled "not fitted". Bottom: the power spectrum (log scale) with
    the detection threshold dotted, each extracted line as a broad pale red line at its
    frequency (``gid="extracted-line"``), and the true branches at the trace's wavenumber
    as thin dashed blue lines over them (``gid="true-branch"``).

    Parameters
    ----------
    time_s, signal : array_like, shape (N,)
        The trace (s, signal units).
    start_s : float
        First time fitted (s).
    fitted_time_s, fitted_signal : array_like, shape (M,)
        The fitted model over the fitted span (s, signal units).
    frequency_Hz, power : array_like, shape (F,)
        The detection spectrum (Hz, signal units squared), such as
        :class:`monofit.extraction.DetectionSpectrum`'s.
    threshold : float
        Its detection threshold (signal units squared).
    lines_Hz : array_like, shape (K,)
        Frequencies of the extracted lines (Hz).
    branches_Hz : array_like, shape (B,)
        Frequencies of the true branches at the trace's wavenumber (Hz); may be empty.
    title : str, optional
    fig : matplotlib.figure.Figure, optional
        Figure to draw in (two axes are added); a new one when not given.

    Returns
    -------
    matplotlib.figure.Figure
    """
    figure = fig if fig is not None else Figure(figsize=(8.0, 6.4), layout="constrained")
    top, bottom = figure.subplots(2, 1)
    time = np.asarray(time_s, dtype=float)
    t_scale, t_unit = axis_time_unit(float(time[-1]))
    values = np.asarray(signal, dtype=float)
    top.plot(time / t_scale, values, color="0.2", linewidth=0.7, label="trace")
    top.plot(np.asarray(fitted_time_s, dtype=float) / t_scale, fitted_signal, color="tab:red",
             linewidth=0.8, linestyle=(0, (4, 2)),
             label="fitted: background + damped sinusoids")
    top.axvspan(time[0] / t_scale, start_s / t_scale, color="0.85", zorder=0)
    narrow = start_s - time[0] < 0.15 * (time[-1] - time[0])
    top.annotate("not fitted", (0.5 * (time[0] + start_s) / t_scale, 0.04),
                 xycoords=("data", "axes fraction"), ha="center", va="bottom",
                 fontsize="small", rotation=90 if narrow else 0)
    low, high = float(values.min()), float(values.max())
    span = (high - low) or 1.0
    top.set_ylim(low - 0.05 * span, high + 0.05 * span)
    top.set_xlim(time[0] / t_scale, time[-1] / t_scale)
    top.set_xlabel(f"time after the pump ({t_unit})")
    top.set_ylabel("signal")

    frequency = np.asarray(frequency_Hz, dtype=float)
    lines = np.asarray(lines_Hz, dtype=float)
    branches = np.asarray(branches_Hz, dtype=float)
    marked = np.concatenate([lines, branches])
    f_end = float(frequency[-1])
    if marked.size:
        f_end = min(f_end, 1.3 * float(marked.max()))
    f_scale, f_unit = axis_frequency_unit(f_end)
    shown = frequency <= f_end
    shown_power = np.asarray(power, dtype=float)[shown]
    bottom.semilogy(frequency[shown] / f_scale, shown_power, color="0.2", linewidth=0.7,
                    label="spectrum (Hann window, zero-padded, background removed)")
    bottom.axhline(threshold, color="0.4", linestyle=":", linewidth=1.0,
                   label="detection threshold")
    for i, value in enumerate(lines):
        bottom.axvline(value / f_scale, color="tab:red", linewidth=2.4, alpha=0.45,
                       gid="extracted-line", label="extracted lines" if i == 0 else None)
    for i, value in enumerate(branches):
        bottom.axvline(value / f_scale, color="tab:blue", linestyle="--", linewidth=0.8,
                       gid="true-branch", label="true branches at this k" if i == 0 else None)
    positive = shown_power[shown_power > 0]
    if positive.size:
        floor = max(float(positive.min()), 1e-3 * threshold)  # the noise shows
        bottom.set_ylim(floor, float(positive.max()) * (positive.max() / floor) ** 0.3)
    bottom.set_xlim(0.0, f_end / f_scale)
    bottom.set_xlabel(f"frequency ({f_unit})")
    bottom.set_ylabel("power (signal units$^2$)")
    handles, labels = top.get_legend_handles_labels()
    more = bottom.get_legend_handles_labels()
    legend_outside(bottom, handles=handles + more[0], labels=labels + more[1], ncols=2)
    if title is not None:
        figure.suptitle(plain_text(title))
    return figure


def legend_outside(ax: Axes, *, handles=None, labels=None, ncols: int = 3):
    """The legend of `ax` (or of `handles` and `labels`) outside the data: below the axes of
    a constrained-layout figure (a figure legend, the figure's only one), else to the right
    of `ax`. Returns the legend (None without entries)."""
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    if ax.get_legend() is not None:
        ax.get_legend().remove()
    if not handles:
        return None
    figure = ax.figure
    if isinstance(figure.get_layout_engine(), ConstrainedLayoutEngine):
        for old in list(figure.legends):
            old.remove()
        return figure.legend(handles, labels, loc="outside lower center",
                             ncols=min(ncols, len(handles)), fontsize="small")
    return ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.02, 1.0),
                     borderaxespad=0.0, fontsize="small")


def plain_text(text: str) -> str:
    """`text` for a matplotlib title or label, shown as written: a ``$`` (in a scene name)
    does not start mathtext."""
    return text.replace("$", r"\$")


def _segment_pairs(f: np.ndarray) -> list[tuple[int, int, int]]:
    """(i, j, m): root j at k[i] and root m at k[i + 1] belong to one branch.

    Branch indices shift where a branch appears or leaves (the sorted roots are renumbered),
    so a root at k[i] is joined to the root at k[i + 1] that is its nearest in frequency,
    and only when that root has it as its own nearest (mutual nearest neighbours).
    """
    pairs = []
    for i in range(len(f) - 1):
        here, there = np.flatnonzero(np.isfinite(f[i])), np.flatnonzero(np.isfinite(f[i + 1]))
        if not here.size or not there.size:
            continue
        distance = np.abs(f[i, here][:, None] - f[i + 1, there][None, :])
        forward = distance.argmin(axis=1)
        backward = distance.argmin(axis=0)
        for a, b in enumerate(forward):
            if backward[b] == a:
                pairs.append((i, int(here[a]), int(there[b])))
    return pairs


def _segments(k: np.ndarray, f: np.ndarray, weight: np.ndarray):
    """Line segments, shape (n, 2, 2), joining the roots of neighbouring wavenumbers that
    belong to one branch (`_segment_pairs`), and their mean weight, shape (n,)."""
    segments, weights = [], []
    for i, j, m in _segment_pairs(f):
        segments.append(((k[i], f[i, j]), (k[i + 1], f[i + 1, m])))
        weights.append(0.5 * (weight[i, j] + weight[i + 1, m]))
    return np.array(segments, dtype=float).reshape(-1, 2, 2), np.array(weights, dtype=float)


def _draw_leaky(ax: Axes, leaky: Dispersion, k_scale: float, f_scale: float) -> None:
    """The branches of `leaky` with a width: line at Re f, band Re f +- Im f (purple)."""
    k = np.asarray(leaky.k, dtype=float) / k_scale
    f = np.asarray(leaky.f_Hz)
    centre = np.where(np.isnan(f.imag), np.nan, f.real) / f_scale
    half = np.nan_to_num(f.imag, nan=0.0) / f_scale
    quads, lines = [], []
    for i, j, m in _segment_pairs(centre):
        if half[i, j] <= 0 and half[i + 1, m] <= 0:
            continue  # bound there: drawn with the real branches
        a, b = centre[i, j], centre[i + 1, m]
        quads.append(((k[i], a - half[i, j]), (k[i + 1], b - half[i + 1, m]),
                      (k[i + 1], b + half[i + 1, m]), (k[i], a + half[i, j])))
        lines.append(((k[i], a), (k[i + 1], b)))
    if not quads:
        return
    ax.add_collection(PolyCollection(quads, facecolors="tab:purple", edgecolors="none",
                                     alpha=0.22, zorder=1.6,
                                     label="leaky branches: Re f ± Im f (HWHM)"))
    ax.add_collection(LineCollection(lines, colors="tab:purple", linewidths=1.3, zorder=2.1))
    lost = leaky_pole_ends(centre, half)
    if lost:
        ax.plot([k[i] for i, _ in lost], [centre[i, j] for i, j in lost], "o",
                markerfacecolor="white", markeredgecolor="tab:purple", markersize=5,
                linestyle="none", zorder=2.2, gid="leaky-pole-end",
                label="leaky pole not found beyond")


def leaky_pole_ends(f: np.ndarray, half: np.ndarray) -> list[tuple[int, int]]:
    """(i, j): roots of a broadened branch (``half[i, j] > 0``) where the pole's track
    starts or stops inside the k range: no root at the neighbouring wavenumber continues it
    (:func:`_segment_pairs`), so the solver does not find that pole beyond. A track that
    crosses into a bound branch (Im f reaching 0) continues and has no end here; neither do
    the ends of the k grid.

    Parameters
    ----------
    f : ndarray, shape (n_k, n_max)
        Re f of the roots, NaN-padded, on an ascending grid of k.
    half : ndarray, shape (n_k, n_max)
        Im f of the roots (0 for a bound one).
    """
    pairs = _segment_pairs(f)
    has_next = {(i, j) for i, j, _ in pairs}
    has_previous = {(i + 1, m) for i, _, m in pairs}
    ends = []
    for i in range(f.shape[0]):
        for j in np.flatnonzero(np.isfinite(f[i]) & (half[i] > 0)):
            root = (i, int(j))
            starts = i > 0 and root not in has_previous and root in has_next
            stops = i < f.shape[0] - 1 and root not in has_next and root in has_previous
            if starts or stops:
                ends.append(root)
    return ends


def top_frequency(f: np.ndarray, peaks: Peaks | None, resonances) -> float:
    """Top of the frequency axis (Hz): the peaks and resonances, or the branches."""
    candidates = []
    if peaks is not None and len(peaks):
        candidates.append(float(peaks.f_Hz.max()))
    if resonances is not None:
        candidates += [resonances.get(key, 0.0) for key, _ in _RESONANCES]
    if not candidates or max(candidates) <= 0:
        finite = f[np.isfinite(f)]
        candidates.append(float(finite.max()) if finite.size else 1.0)
    return max(candidates)


def axis_frequency_unit(f_top: float) -> tuple[float, str]:
    """(scale in Hz, name) of the frequency unit for an axis reaching `f_top` (Hz)."""
    for scale, unit in _FREQUENCY_UNITS:
        if f_top >= 3 * scale:
            return scale, unit
    return _FREQUENCY_UNITS[-1]


def axis_time_unit(t_end: float) -> tuple[float, str]:
    """(scale in s, name) of the time unit for an axis reaching `t_end` (s)."""
    for scale, unit in _TIME_UNITS:
        if t_end >= 3 * scale:
            return scale, unit
    return _TIME_UNITS[-1]


def axis_length_unit(shortest_wavelength: float) -> tuple[float, str]:
    """(scale in m, name) of the length unit for wavelengths down to `shortest_wavelength`."""
    for scale, unit in reversed(_LENGTH_UNITS):
        if shortest_wavelength >= scale:
            return scale, unit
    return _LENGTH_UNITS[0]


def _wavelength_ticks(k_end: float, gap: float = _TICK_GAP) -> list[float]:
    """Round wavelengths whose ticks sit at least `gap` (a fraction) of the k axis apart."""
    shortest = 2.0 * np.pi / k_end
    ticks: list[float] = []
    last_k = math.inf
    exponent = math.floor(math.log10(shortest))
    while len(ticks) < 12:
        for mantissa in _NICE_MANTISSAS:
            wavelength = mantissa * 10.0**exponent
            k = 2.0 * np.pi / wavelength
            if wavelength < shortest or k > k_end:
                continue
            if k < 0.04 * k_end:
                return ticks
            if last_k - k >= gap * k_end:
                ticks.append(wavelength)
                last_k = k
        exponent += 1
    return ticks
