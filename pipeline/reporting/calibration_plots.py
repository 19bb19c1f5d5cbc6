"""Figures of a calibration study. Each takes data plus an optional ``ax`` / ``fig`` and
returns the figure; none saves it (:mod:`monofit.reporting.calibration_page` writes the files).
Labels come from the parameter table (:data:`monofit.inference.params.PARAMETER_TABLE`).
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from scipy import stats

from ..formats.parameters import PARAMETER_TABLE, label
from .plots import legend_outside

__all__ = ["plot_coverage", "plot_pp", "plot_rank_histogram", "plot_recovery"]


def plot_pp(cdf: Mapping[str, np.ndarray], *, level: float = 0.95, title: str | None = None,
            ax: Axes | None = None) -> Figure:
    """P-P plot: the empirical CDF of the posterior CDF at the truth, one line a parameter.

    A calibrated posterior puts the truth at a uniform posterior quantile: the lines follow
    the diagonal within the Dvoretzky-Kiefer-Wolfowitz band of `level` (simultaneous,
    eps = sqrt(ln(2 / (1 - level)) / 2n)), shown in grey.

    Parameters
    ----------
    cdf : Mapping of name -> ndarray, shape (n,)
        Fraction of each fit's posterior samples below the truth.
    """
    if ax is None:
        figure = Figure(figsize=(4.8, 4.6), layout="constrained")
        ax = figure.add_subplot()
    else:
        figure = ax.figure
    grid = np.linspace(0.0, 1.0, 201)
    n = max((len(v) for v in cdf.values()), default=0)
    if n:
        eps = math.sqrt(math.log(2.0 / (1.0 - level)) / (2.0 * n))
        ax.fill_between(grid, np.clip(grid - eps, 0, 1), np.clip(grid + eps, 0, 1),
                        color="0.85", label=f"{level:.0%} band (DKW, n = {n})")
    ax.plot([0, 1], [0, 1], color="0.4", linewidth=0.8)
    for name, values in cdf.items():
        values = np.sort(np.asarray(values, dtype=float))
        if not values.size:
            continue
        ecdf = np.searchsorted(values, grid, side="right") / values.size
        ax.step(grid, ecdf, where="post", linewidth=1.4,
                label=PARAMETER_TABLE[name].latex)
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.set_xlabel("posterior quantile of the truth")
    ax.set_ylabel("fraction of fits below")
    legend_outside(ax)
    if title:
        ax.set_title(title, fontsize="medium")
    return figure


def plot_rank_histogram(ranks: Mapping[str, np.ndarray], edges: np.ndarray,
                        probability: np.ndarray, *, title: str | None = None,
                        fig: Figure | None = None) -> Figure:
    """Rank histograms of the truth among posterior draws, one panel a parameter.

    Parameters
    ----------
    ranks : Mapping of name -> ndarray of int, shape (n,)
    edges : ndarray of int
        Bin edges over the ranks (bin j holds ranks edges[j] ... edges[j + 1] - 1).
    probability : ndarray
        Each bin's probability under calibration; the expected count and its pointwise
        95 % binomial range are drawn.
    """
    names = list(ranks)
    if fig is None:
        fig = Figure(figsize=(4.2 * max(1, len(names)), 3.4), layout="constrained")
    axes = fig.subplots(1, max(1, len(names)), squeeze=False)[0]
    for ax, name in zip(axes, names):
        values = np.asarray(ranks[name])
        n = values.size
        counts = np.histogram(values, bins=np.asarray(edges) - 0.5)[0]
        left = np.asarray(edges[:-1], dtype=float) - 0.5
        widths = np.diff(edges).astype(float)
        expected = n * np.asarray(probability)
        low = stats.binom.ppf(0.025, n, probability)
        high = stats.binom.ppf(0.975, n, probability)
        ax.bar(left, high - low, bottom=low, width=widths, align="edge", color="0.88",
               label="95% range if calibrated")
        ax.stairs(counts, np.asarray(edges, dtype=float) - 0.5, color="tab:blue",
                  linewidth=1.6, label=f"ranks (n = {n})")
        ax.stairs(expected, np.asarray(edges, dtype=float) - 0.5, color="0.3",
                  linestyle="--", linewidth=1.0, label="expected")
        ax.set_xlim(edges[0] - 0.5, edges[-1] - 0.5)
        ax.set_xlabel(f"rank of the truth among {int(edges[-1]) - 1} draws: "
                      f"{PARAMETER_TABLE[name].latex}")
        ax.set_ylabel("fits")
    legend_outside(axes[0])
    if title:
        fig.suptitle(title, fontsize="medium")
    return fig


def plot_coverage(names: Sequence[str], levels: Sequence[float], fraction: np.ndarray,
                  stderr: np.ndarray, nominal_sd: np.ndarray, *, title: str | None = None,
                  ax: Axes | None = None) -> Figure:
    """Observed coverage of each central interval against its nominal level.

    Parameters
    ----------
    names : sequence of str, length p
    levels : sequence of float, length m
        Nominal levels.
    fraction, stderr, nominal_sd : ndarray, shape (p, m)
        Observed coverage, its binomial standard error, and the binomial standard
        deviation of a calibrated posterior (the grey +-2 sd bands).
    """
    if ax is None:
        figure = Figure(figsize=(5.6, 3.6), layout="constrained")
        ax = figure.add_subplot()
    else:
        figure = ax.figure
    levels = np.asarray(levels, dtype=float)
    for m, level in enumerate(levels):
        sd = float(np.max(nominal_sd[:, m]))
        ax.fill_between([m - 0.4, m + 0.4], level - 2 * sd, level + 2 * sd, color="0.88",
                        label="nominal \u00b1 2 binomial sd" if m == 0 else None)
        ax.hlines(level, m - 0.4, m + 0.4, color="0.3", linestyle="--", linewidth=1.0,
                  label="nominal" if m == 0 else None)
    offsets = np.linspace(-0.2, 0.2, len(names)) if len(names) > 1 else np.zeros(1)
    for p, name in enumerate(names):
        ax.errorbar(np.arange(len(levels)) + offsets[p], fraction[p], yerr=stderr[p],
                    fmt="o", capsize=3, label=PARAMETER_TABLE[name].latex)
    ax.set_xticks(np.arange(len(levels)), [f"{level:.0%} interval" for level in levels])
    ax.set_ylabel("fraction of fits covering the truth")
    ax.set_xlim(-0.6, len(levels) - 0.4)
    legend_outside(ax)
    if title:
        ax.set_title(title, fontsize="medium")
    return figure


def plot_recovery(truth: Mapping[str, np.ndarray], median: Mapping[str, np.ndarray],
                  low: Mapping[str, np.ndarray], high: Mapping[str, np.ndarray], *,
                  title: str | None = None, fig: Figure | None = None) -> Figure:
    """Posterior median and 68 % interval against the truth, one panel a parameter
    (log axes: the prior is log-uniform over decades)."""
    names = list(truth)
    if fig is None:
        fig = Figure(figsize=(4.2 * max(1, len(names)), 3.9), layout="constrained")
    axes = fig.subplots(1, max(1, len(names)), squeeze=False)[0]
    for ax, name in zip(axes, names):
        t, m = np.asarray(truth[name]), np.asarray(median[name])
        if not t.size:
            continue
        yerr = np.vstack([m - np.asarray(low[name]), np.asarray(high[name]) - m])
        ax.errorbar(t, m, yerr=np.clip(yerr, 0, None), fmt="o", markersize=3, capsize=0,
                    elinewidth=0.8)
        span = [min(t.min(), m.min()), max(t.max(), m.max())]
        ax.plot(span, span, color="0.4", linewidth=0.8)
        if PARAMETER_TABLE[name].positive:
            ax.set_xscale("log")
            ax.set_yscale("log")
        ax.set_xlabel(f"truth {label(name)}")
        ax.set_ylabel("posterior median, 68% interval")
    if title:
        fig.suptitle(title, fontsize="medium")
    return fig
