"""Posterior figures. Plot functions take data plus an optional ``fig`` and return the
figure; they never save or show it (:mod:`monofit.formats.result` writes the files).

Labels come from the parameter table (:data:`monofit.inference.params.PARAMETER_TABLE`).
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from ..formats.parameters import label

__all__ = ["plot_corner"]


def plot_corner(
    samples: np.ndarray,
    names: Sequence[str],
    *,
    truths: Mapping[str, float] | None = None,
    lsq: Mapping[str, float] | None = None,
    title: str | None = None,
    fig: Figure | None = None,
) -> Figure:
    """Corner plot of posterior samples, in physical units.

    Parameters
    ----------
    samples : ndarray, shape (n_samples, n_parameters)
        Posterior samples, each column in its parameter's unit.
    names : sequence of str
        Parameter names (keys of the parameter table), one per column.
    truths : Mapping, optional
        True values (synthetic data); drawn as lines where given.
    lsq : Mapping, optional
        Least-squares optimum, drawn as dashed lines in the 1-d histograms.
    title : str, optional
    fig : matplotlib.figure.Figure, optional
        Draw onto this (empty) figure.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import corner

    samples = np.asarray(samples, dtype=float)
    if samples.ndim != 2 or samples.shape[1] != len(names):
        raise ValueError(
            f"`samples` must have shape (n, {len(names)}), got {samples.shape}"
        )
    n = len(names)
    if fig is None:
        size = 2.0 * n + 1.0 if n > 1 else 4.0
        fig = Figure(figsize=(size, size))
    truth_values = None
    if truths:
        truth_values = [truths.get(name) for name in names]
        if all(value is None for value in truth_values):
            truth_values = None
    if n == 1:  # corner cannot draw truths on a single panel: draw it here
        ax = fig.subplots()
        ax.hist(samples[:, 0], bins=40, histtype="step", color="k")
        for q in np.quantile(samples[:, 0], [0.025, 0.5, 0.975]):
            ax.axvline(q, color="k", ls="--", lw=0.8)
        if truth_values is not None:
            ax.axvline(truth_values[0], color="#4682b4", lw=1.5)
        if lsq and names[0] in lsq:
            ax.axvline(lsq[names[0]], color="tab:orange", lw=1.0, ls="--")
        ax.set_xlabel(label(names[0]))
        ax.set_yticks([])
        if title:
            fig.suptitle(title)
        return fig
    corner.corner(
        samples,
        labels=[label(name) for name in names],
        truths=truth_values,
        quantiles=[0.025, 0.5, 0.975],
        show_titles=True,
        title_fmt=".4g",
        fig=fig,
    )
    if lsq:
        axes = np.array(fig.axes).reshape(n, n)
        for i, name in enumerate(names):
            if name in lsq:
                axes[i, i].axvline(lsq[name], color="tab:orange", lw=1.0, ls="--")
    if title:  # the upper-right triangle of a corner plot is empty
        fig.text(0.98, 0.98, title, ha="right", va="top")
    return fig
