"""The result of :func:`monofit.fit`: a fit held in memory that can summarise, plot and save
itself; or one read back from a fit folder (:meth:`FitResult.load`).

Where it lives. The result itself is typed below the reporting layer: the record of
``result.json`` in :mod:`monofit.formats.record` (read by attribute by the pages, the studies
and this class) and what the fit computed in memory in
:class:`monofit.inference.workflow.FitOutcome`. :class:`FitResult` is the face over both
that formats the answer, plots the corner and writes the fit folder, so it needs this
layer's tables and figures; a lower layer would have to import upward. It is
``monofit.FitResult``; this module's path stays importable."""
from __future__ import annotations

import copy
import math
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ..errors import InputError
from ..formats.record import (
    CHAIN_FILE,
    CORNER_FILE,
    CORNER_VECTOR_FILE,
    RESULT_FILE,
    FitRecord,
    load_record,
)
from ..formats.result import write_result
from ..inference.posterior import write_draws
from ..inference.workflow import FitOutcome
from .answer import (
    decimals_for,
    format_answer,
    round_to,
    set_by_tie,
    significant,
    unconstrained_decimals,
)
from .figure_files import write_figure
from .posterior_plots import plot_corner

__all__ = ["CORNER_DPI", "CORNER_FILE", "FitResult", "SummaryFrame", "load_result", "save_fit"]

#: Resolution of the saved corner plot's PNG (dots per inch).
CORNER_DPI = 120

#: Columns of :meth:`FitResult.summary`, in order (``truth`` only where the peaks carry it).
#: The estimate, its sd and interval first: a narrow terminal shows them before it wraps.
_SUMMARY_COLUMNS = ("median", "sd", "q02.5", "q97.5", "unit", "truth", "q16", "q84", "lsq",
                    "lsq_stderr", "constrained", "derived")
#: Columns rounded to the row's sd (:mod:`monofit.reporting.answer`).
#: The columns whose digits decide an unconstrained row's rounding
#: (:func:`~monofit.reporting.answer.unconstrained_decimals`).
_INTERVAL_COLUMNS = ("median", "q02.5", "q97.5")
_ROUNDED_COLUMNS = ("median", "sd", "q02.5", "q97.5", "truth", "q16", "q84", "lsq",
                    "lsq_stderr")


class SummaryFrame(pd.DataFrame):
    """The parameter table of :meth:`FitResult.summary`: a DataFrame whose numbers are
    rounded to two significant digits of each row's sd, and that prints whole (every row
    and column, no pandas elision) with each number at its row's decimal place.
    Operations on it give plain DataFrames."""

    @property
    def _constructor(self):
        return pd.DataFrame

    def _texts(self) -> pd.DataFrame:
        texts = pd.DataFrame(index=self.index, columns=self.columns, dtype=object)
        for name in self.index:
            sd = self.at[name, "sd"]
            decimals = decimals_for(float(sd)) if sd is not None else None
            constrained = bool(self.at[name, "constrained"]) if "constrained" in self else True
            if not constrained and decimals is not None:
                decimals = unconstrained_decimals(float(sd), [
                    float(self.at[name, column]) for column in _INTERVAL_COLUMNS
                    if column in self and isinstance(self.at[name, column], (float, int))])
            for column in self.columns:
                value = self.at[name, column]
                number = column in _ROUNDED_COLUMNS and isinstance(value, (float, int)) \
                    and not isinstance(value, bool)
                if number and not math.isfinite(value):
                    text = "not known"
                elif number and not constrained and decimals is None:
                    text = significant(float(value))
                elif number and decimals is not None and decimals <= 12:
                    text = round_to(float(value), decimals)
                elif number:
                    text = f"{float(value):.6g}"
                else:
                    text = str(value)
                texts.at[name, column] = text
        texts.index.name = self.index.name
        return texts

    def __repr__(self) -> str:
        return self._texts().to_string()

    def to_string(self, *args, **kwargs) -> str:
        if args or kwargs:
            return pd.DataFrame(self).to_string(*args, **kwargs)
        return repr(self)

    def _repr_html_(self) -> str:
        return self._texts().to_html()


class FitResult:
    """A whole fit (least squares and posterior) of one scene's peaks.

    Made by :func:`monofit.fit` (in memory: nothing is written until :meth:`save`) or read
    back from a fit folder by :meth:`load` (the record alone: the samples, the corner plot
    and :meth:`save` need the fit in memory).

    Attributes
    ----------
    record : monofit.formats.record.FitRecord
        The result typed: parameters, verdict, what was held fixed.
    outcome : monofit.inference.workflow.FitOutcome or None
        Everything the fit computed: the problem, the least squares, the posterior chain;
        None for a loaded result.
    """

    def __init__(self, outcome: FitOutcome | None = None, *,
                 record: FitRecord | None = None) -> None:
        if record is None:
            if outcome is None:
                raise ValueError("FitResult needs a fit outcome or a record")
            record = outcome.record or FitRecord.from_json(outcome.result)
        self.outcome = outcome
        self.record = record

    @classmethod
    def load(cls, directory: str | Path) -> FitResult:
        """Read a fit folder (``result.json``, written by ``monofit fit``, :meth:`save` or
        ``monofit report``; also from before the verdict was recorded).

        Raises
        ------
        monofit.InputError
            No fit result there, or one that cannot be read.
        """
        return cls(record=load_record(directory))

    def __repr__(self) -> str:
        record = self.record
        return (f"<FitResult {record.scene!r}: model {record.model!r}, "
                f"{record.parameterisation} parameterisation, {record.posterior_message}; "
                f"verdict {record.verdict.status}>")

    def __str__(self) -> str:
        return self.table()

    @property
    def converged(self) -> bool:
        """Whether the posterior met its convergence test."""
        if self.outcome is not None:
            return bool(self.outcome.posterior.converged)
        return self.record.converged

    @property
    def verdict(self):
        """:class:`monofit.formats.record.Verdict`: peaks explained and flagged,
        parameters constrained, goodness of fit; ``verdict.ok`` is False for a fit that
        says nothing."""
        return self.record.verdict

    def to_dict(self) -> dict:
        """The content of ``result.json`` (a deep copy: changing it changes nothing here)."""
        return copy.deepcopy(self.record.to_json())

    def table(self, fmt: str = "text") -> str:
        """The answer: value +- sd [95 % interval] with units, rounded by the uncertainty,
        the verdict and what was held fixed; `fmt` one of ``text``, ``csv``, ``latex``,
        ``json`` (:mod:`monofit.reporting.answer`)."""
        return format_answer(self.record, fmt)

    def summary(self) -> SummaryFrame:
        """The parameters as a table: one row a parameter (free ones first, then derived),
        the posterior ``median``, ``sd`` (half the central 68 % width), the 95 % interval
        and the other entries of ``result.json``'s ``parameters`` (values in the unit of the
        ``unit`` column), rounded to two significant digits of the row's sd, and
        ``set_by_tie`` (the interval comes from the parameterisation's tie, not from the
        peaks: :func:`~monofit.reporting.answer.set_by_tie`); it prints whole
        (:class:`SummaryFrame`)."""
        rows = {}
        tied = set_by_tie(self.record)
        for estimate in self.record.parameters:
            decimals = decimals_for(estimate.sd)
            row = {key: estimate.value(key) for key in _SUMMARY_COLUMNS}
            if not estimate.constrained:
                decimals = unconstrained_decimals(estimate.sd, [
                    float(row[key]) for key in _INTERVAL_COLUMNS if row.get(key) is not None])
            for key in _ROUNDED_COLUMNS:
                value = row[key]
                if value is None:
                    row[key] = math.nan
                elif not estimate.constrained and decimals is None:
                    row[key] = float(significant(float(value)))
                elif decimals is not None:
                    row[key] = float(round(float(value), decimals))
            row["set_by_tie"] = estimate.name in tied
            rows[estimate.name] = row
        frame = pd.DataFrame.from_dict(rows, orient="index",
                                       columns=[*_SUMMARY_COLUMNS, "set_by_tie"])
        if frame["truth"].isna().all():
            frame = frame.drop(columns="truth")
        frame.index.name = "parameter"
        return SummaryFrame(frame)

    def _in_memory(self, what: str) -> FitOutcome:
        if self.outcome is None:
            raise InputError(f"{what} needs the fit in memory: this result was loaded from "
                             "its result.json (the fit folder's chain.h5 holds the chain "
                             "in the sampling space, corner.png the plot)")
        return self.outcome

    def samples(self) -> pd.DataFrame:
        """Posterior samples (burned in, thinned) of every free and derived parameter, in
        their units."""
        return pd.DataFrame(self._in_memory("samples()").samples())

    def plot_corner(self, fig: Figure | None = None) -> Figure:
        """Corner plot of the posterior in physical units, with the least-squares optimum
        and (synthetic data) the truth; returns the figure, saves nothing."""
        outcome = self._in_memory("plot_corner()")
        samples = outcome.samples()
        names = outcome.problem.names
        # the titles and dashed lines show the record's quantiles: the parameter table's
        quantiles = {e.name: (e.q02_5, e.q16, e.median, e.q84, e.q97_5)
                     for e in self.record.parameters}
        return plot_corner(
            np.column_stack([samples[name] for name in names]), names, quantiles=quantiles,
            truths=dict(outcome.peaks.truth), lsq=dict(outcome.least_squares.values),
            title=f"{self.record.scene}: {self.record.model}, "
                  f"{outcome.problem.parameterisation} parameterisation",
            fig=fig,
        )

    def save(self, directory: str | Path) -> dict[str, Path]:
        """Write ``result.json``, ``corner.png`` (at :data:`CORNER_DPI`, with its SVG copy
        ``corner.svg``) and ``chain.h5`` into `directory`, as a set: all are written into a
        temporary folder beside `directory` first, then each renamed into place; a failure
        before the renames leaves `directory` as it was.

        The chain is the fit's chain file where it had one (copied unless it is already
        there), else the in-memory chain in emcee's HDF5 layout (readable with
        ``emcee.backends.HDFBackend(path, read_only=True)``; not resumable: the sampler's
        random state is not kept). No file is written through a symbolic link: a link in
        `directory` under one of these names is replaced by the file, never followed.

        Returns
        -------
        dict of str to Path
            File name -> path written.
        """
        outcome = self._in_memory("save()")
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        names = (RESULT_FILE, CORNER_FILE, CORNER_VECTOR_FILE, CHAIN_FILE)
        paths = {name: directory / name for name in names}
        for path in paths.values():
            if path.is_dir() and not path.is_symlink():
                raise InputError(f"{path}: is a folder; the fit's file of that name cannot "
                                 "be saved there")
        try:
            with tempfile.TemporaryDirectory(prefix=".monofit-save-", dir=directory) as staging:
                staged = {name: Path(staging) / name for name in names}
                write_result(staged[RESULT_FILE], self.record.to_json())
                write_figure(self.plot_corner(), staged[CORNER_FILE], dpi=CORNER_DPI,
                             formats=("png", Path(CORNER_VECTOR_FILE).suffix[1:]))
                if outcome.chain_file is None:
                    write_draws(staged[CHAIN_FILE], outcome.posterior)
                else:
                    shutil.copyfile(outcome.chain_file, staged[CHAIN_FILE])
                for name in names:   # a rename replaces a link, never writes through it
                    os.replace(staged[name], paths[name])
        except OSError as exc:
            raise OSError(f"{directory}: cannot save the fit there: "
                          f"{exc.strerror or exc}") from exc
        return paths


def load_result(directory: str | Path) -> FitResult:
    """Read a fit folder's ``result.json``: :meth:`FitResult.load`."""
    return FitResult.load(directory)


def save_fit(outcome: FitOutcome, directory: str | Path) -> dict[str, Path]:
    """Write a fit's ``result.json``, ``corner.png`` and ``chain.h5`` into `directory`
    (:meth:`FitResult.save`): the files a report's fit folder holds."""
    return FitResult(outcome).save(directory)
