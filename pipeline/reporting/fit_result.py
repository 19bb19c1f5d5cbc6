"""The result of :func:`monofit.fit`: a fit held in memory that can summarise, plot and save
itself."""
from __future__ import annotations

import copy
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ..formats.files import save_figure
from ..formats.result import write_result
from ..inference.posterior import write_draws
from ..inference.workflow import CHAIN_FILE, RESULT_FILE, FitOutcome
from .posterior_plots import plot_corner

__all__ = ["CORNER_FILE", "FitResult"]

CORNER_FILE = "corner.png"
#: Columns of :meth:`FitResult.summary`, in order (``truth`` only where the peaks carry it).
#: The estimate and its intervals first: a narrow terminal shows them before it elides.
_SUMMARY_COLUMNS = ("median", "q16", "q84", "q02.5", "q97.5", "truth", "unit", "lsq",
                    "lsq_stderr", "constrained", "derived")


class FitResult:
    """A whole fit (least squares and posterior) of one scene's peaks, in memory.

    Made by :func:`monofit.fit`. Nothing is written until :meth:`save`.

    Attributes
    ----------
    outcome : monofit.inference.workflow.FitOutcome
        Everything the fit computed: the problem, the least squares, the posterior chain.
    """

    def __init__(self, outcome: FitOutcome) -> None:
        self.outcome = outcome

    def __repr__(self) -> str:
        result = self.outcome.result
        return (f"<FitResult {result['scene']!r}: model {result['model']!r}, "
                f"{result['parameterisation']} parameterisation, "
                f"{self.outcome.posterior.message}>")

    @property
    def converged(self) -> bool:
        """Whether the posterior chain met its convergence test."""
        return bool(self.outcome.posterior.converged)

    def to_dict(self) -> dict:
        """The content of ``result.json`` (a deep copy: changing it changes nothing here)."""
        return copy.deepcopy(self.outcome.result)

    def summary(self) -> pd.DataFrame:
        """The parameters as a table: one row a parameter (free ones first, then derived),
        the columns of ``result.json``'s ``parameters`` entries (values in the unit of the
        ``unit`` column)."""
        rows = {name: {key: entry.get(key) for key in _SUMMARY_COLUMNS}
                for name, entry in self.outcome.result["parameters"].items()}
        frame = pd.DataFrame.from_dict(rows, orient="index", columns=list(_SUMMARY_COLUMNS))
        frame["derived"] = frame["derived"].fillna(False).astype(bool)
        if frame["truth"].isna().all():
            frame = frame.drop(columns="truth")
        frame.index.name = "parameter"
        return frame

    def samples(self) -> pd.DataFrame:
        """Posterior samples (burned in, thinned) of every free and derived parameter, in
        their units."""
        return pd.DataFrame(self.outcome.samples())

    def plot_corner(self, fig: Figure | None = None) -> Figure:
        """Corner plot of the posterior in physical units, with the least-squares optimum
        and (synthetic data) the truth; returns the figure, saves nothing."""
        outcome = self.outcome
        samples = outcome.samples()
        names = outcome.problem.names
        return plot_corner(
            np.column_stack([samples[name] for name in names]), names,
            truths=dict(outcome.peaks.truth), lsq=dict(outcome.least_squares.values),
            title=f"{outcome.result['scene']}: {outcome.result['model']}, "
                  f"{outcome.problem.parameterisation} parameterisation",
            fig=fig,
        )

    def save(self, directory: str | Path) -> dict[str, Path]:
        """Write ``result.json``, ``corner.png`` and ``chain.h5`` into `directory`.

        The chain is the fit's chain file where it had one (copied unless it is already
        there), else the in-memory chain in emcee's HDF5 layout (readable with
        ``emcee.backends.HDFBackend(path, read_only=True)``; not resumable: the sampler's
        random state is not kept).

        Returns
        -------
        dict of str to Path
            File name -> path written.
        """
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        paths = {name: directory / name for name in (RESULT_FILE, CORNER_FILE, CHAIN_FILE)}
        write_result(paths[RESULT_FILE], self.outcome.result)
        save_figure(self.plot_corner(), paths[CORNER_FILE])
        source = self.outcome.chain_file
        if source is None:
            write_draws(paths[CHAIN_FILE], self.outcome.posterior)
        elif source.resolve() != paths[CHAIN_FILE].resolve():
            shutil.copyfile(source, paths[CHAIN_FILE])
        return paths
