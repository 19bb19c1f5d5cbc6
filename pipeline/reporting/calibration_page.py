"""The page of a calibration study (``monofit calibrate``): ``summary.json``, the coverage,
P-P, rank and recovery figures (each PNG with its SVG beside it, linked under the figure),
``index.html`` and ``README.md`` (:mod:`monofit.studies.calibration` runs the study)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..formats.files import write_json, write_text
from ..formats.paths import slug
from .document import Code, Figure, Heading, Paragraph, Table, to_html, to_markdown
from .figure_files import write_figure
from .page_cells import PROBABILITY_DIGITS, TIME_DIGITS, number
from .scene_page import PAGE_HTML, PAGE_MARKDOWN, PAGE_VECTOR_FORMAT, with_vector_links

__all__ = ["calibration_folder", "write_calibration_report"]

#: Rounding of the coverage table's columns: the fractions by their binomial standard error.
_BY_STDERR = ("fraction", "ci95_low", "ci95_high")
_CALIBRATION_ROUNDING = {"stderr": {"digits": 2}, "nominal_sd": {"digits": 2},
                         "p_value": {"digits": PROBABILITY_DIGITS}}


def _data_words(study: dict) -> tuple:
    """How the page says the fits' data were made: through lab traces and the extraction
    for a whole-chain study (``study.json``'s ``kind = "chain"``), else as peaks."""
    if study.get("kind") == "chain":
        return ("the scene's lab traces are simulated from them at its grating periods and "
                "the data went through the extraction: the peaks, widths and sigmas the fit "
                "sees are those the default extraction finds in the traces from each "
                "trace's settling time on, as ", Code("monofit synth-all"),
                " makes a trace-made dataset (the whole chain), ", *_correction_words(study))
    return ("peaks are simulated from them as ", Code("monofit synth"),
            " does for the scene (its wavenumbers, noise, detection threshold, drops and "
            "outliers), ")


def _correction_words(study: dict) -> tuple:
    """What the page says of a record correction (``settings.record_draws``), if any."""
    draws = study["settings"].get("record_draws")
    if not draws:
        return ()
    iterations = study["settings"].get("record_iterations", 1)
    again = (f", corrected again at each new optimum with the same seeds, at most "
             f"{iterations} times in all" if iterations > 1 else "")
    slopes = ("; the extraction's response to each parameter measured on as many datasets "
              "more per parameter and the lines moved with it"
              if study["settings"].get("record_slopes") else "")
    return (f"the peaks are fitted once and record-corrected with {draws} datasets simulated "
            "the same way at that fit's least-squares optimum (each line moved by the "
            "simulated lines' mean offset from the likelihood's line, its sigmas scaled to "
            "their scatter, its centre and width compared by a Student-t law with the "
            f"copies' degrees of freedom{slopes}: ", Code("monofit.studies.record_correction"),
            f"){again}, ")


def _posterior_words(study: dict) -> str:
    """The posterior of the fits: both studies' fits take the method the fit chooses
    (``run_fit``'s default), whose emcee settings the study gives."""
    return ("the posterior method the scene's fit chooses: a grid for one or two free "
            "parameters, else importance sampling or emcee with ")


def calibration_folder(name: str, chain: bool, record_draws: int = 0,
                       record_slopes: bool = False) -> str:
    """The default folder name of a calibration study of the scene named `name`
    (``monofit calibrate`` without ``--out``): its slug, with ``-chain`` for a study
    through the whole chain (``-chain-corrected`` with the record correction,
    ``-chain-sloped`` with its slopes too)."""
    if not chain:
        return slug(name)
    if record_draws:
        return f"{slug(name)}-chain-sloped" if record_slopes else f"{slug(name)}-chain-corrected"
    return f"{slug(name)}-chain"


def _command_blocks(summary, study: dict, out_dir: Path | None = None) -> list:
    """The command that makes (and resumes) a whole-chain study's page, for its README; the
    peaks-level page is left as it was. A study in a folder other than the default one
    (`out_dir`) is named with ``--out`` (as ``reports/calibration/NAME`` when it lies in a
    folder ``calibration``), which resuming it needs."""
    if study.get("kind") != "chain":
        return []
    n = summary.n_fits + summary.n_failed
    settings = study["settings"]
    command = (f"monofit calibrate {study['scene_file']} --chain --n {n} --seed "
               f"{study['study_seed']} --walkers {settings['n_walkers']} --max-steps "
               f"{settings['max_steps']}")
    if settings.get("record_draws"):
        command += f" --record-draws {settings['record_draws']}"
    if settings.get("record_slopes"):
        command += " --record-slopes"
    out = None if out_dir is None else Path(out_dir)
    if out is not None and out.name != calibration_folder(
            study["scene"], True, settings.get("record_draws", 0),
            settings.get("record_slopes", False)):
        command += (f" --out reports/calibration/{out.name}" if out.parent.name == "calibration"
                    else f" --out {out}")
    return [Paragraph(("Made by ", Code(command), " from the repository's root (rerun it to "
                       "resume; a larger --n extends the study)."))]


def _ran(batch) -> bool:
    """Whether the batch run fitted anything (or lost a fit): a run with every fit already
    in the table only rewrites the page from ``results.csv``."""
    return batch is not None and (batch.n_done > 0 or batch.n_lost > 0)


def last_run_record(batch, summary_file: Path) -> dict | None:
    """``summary.json``'s ``last_run``: the counts and wall time of the last run that fitted
    (this one, or, when this one only rewrote the page, the one the previous
    ``summary.json`` records); None when no such run is known."""
    if _ran(batch):
        return {"n_done": int(batch.n_done), "n_skipped": int(batch.n_skipped),
                "n_lost": int(batch.n_lost), "wall_s": float(batch.wall_s)}
    if not summary_file.is_file():
        return None
    try:
        previous = json.loads(summary_file.read_text(encoding="utf-8")).get("last_run")
    except (OSError, ValueError, AttributeError):
        return None
    keys = ("n_done", "n_skipped", "n_lost", "wall_s")
    if not isinstance(previous, dict) or any(
            not isinstance(previous.get(key), (int, float)) for key in keys):
        return None
    return {key: previous[key] for key in keys}


def last_run_words(batch, last_run: dict | None, table_file: str, task: str = "fit") -> str:
    """The page's line on the run behind it (of a calibration's fits, or of a repeat
    study's draws: `task`). A run that fitted says its counts and wall time; a run with
    nothing to do says that the page was rewritten from the table, with the last fitting
    run when ``summary.json`` recorded one (:func:`last_run_record`; never "0 fits in
    0 s")."""
    if _ran(batch):
        return (f"Last run: {batch.n_done} {task}s done, {batch.n_skipped} already in the "
                f"table, {batch.n_lost} lost, in {batch.wall_s:.0f} s.")
    rewritten = (f"Page rewritten from {table_file} (every one of the "
                 f"{batch.n_skipped} {task}s already in the table, none fitted by this run)")
    if last_run is None:
        return (f"{rewritten}; the run that fitted them is not recorded here: their "
                f"{task} wall time, total, is in the table above.")
    return (f"{rewritten}. Last run that fitted: {last_run['n_done']:.0f} {task}s done, "
            f"{last_run['n_skipped']:.0f} already in the table, {last_run['n_lost']:.0f} "
            f"lost, in {last_run['wall_s']:.0f} s.")


def write_calibration_report(summary, study: dict, out_dir: str | Path, batch=None) -> None:
    """Write a calibration study's page: ``summary.json``, figures, ``index.html``,
    ``README.md`` (:mod:`monofit.studies.calibration`)."""
    from ..studies.calibration import (
        LEVELS,
        TABLE_FILE,
        rank_bin_edges,
        rank_bin_probability,
    )
    from .calibration_plots import (
        plot_coverage,
        plot_pp,
        plot_rank_histogram,
        plot_recovery,
    )

    out_dir = Path(out_dir)
    document = summary.as_dict()
    last_run = last_run_record(batch, out_dir / "summary.json")
    if last_run is not None:
        document["last_run"] = last_run
    write_json(out_dir / "summary.json", document)
    names = summary.names
    levels = [level for level, _, _, _ in LEVELS]
    by = {(c.name, c.level): c for c in summary.coverage}
    fraction = np.array([[by[n, lv].fraction for lv in levels] for n in names])
    stderr = np.array([[by[n, lv].stderr for lv in levels] for n in names])
    nominal_sd = np.array([[by[n, lv].nominal_sd for lv in levels] for n in names])
    title = f"{summary.scene}: {summary.n_fits} fits"
    figures = {
        "coverage.png": plot_coverage(names, levels, fraction, stderr, nominal_sd,
                                      title=f"{title}: interval coverage"),
        "pp.png": plot_pp(summary.cdf, title=f"{title}: P-P plot"),
        "ranks.png": plot_rank_histogram(
            summary.ranks, rank_bin_edges(summary.n_draws, summary.n_bins),
            rank_bin_probability(summary.n_draws, summary.n_bins),
            title=f"{title}: rank of the truth among {summary.n_draws} posterior draws"),
        "recovery.png": plot_recovery(summary.truth, summary.median, summary.q16, summary.q84,
                                      title=f"{title}: posterior against truth"),
    }
    for name, figure in figures.items():
        write_figure(figure, out_dir / name, formats=("png", PAGE_VECTOR_FORMAT))

    source = "summary.json"
    settings = study["settings"]
    blocks = [
        Paragraph((
            f"Simulation-based calibration of the posterior for scene {study['scene']} (",
            Code(study["scene_file"]), (
                "). For each fit i the true parameters are drawn from the fit's own prior "
                f"({study['parameterisation']} parameterisation), "), *_data_words(study), (
            ("and the moved peaks are fitted " if settings.get("record_draws") else
             "and the peaks are fitted ")
            + f"(least squares, then {_posterior_words(study)}{settings['n_walkers']} walkers, "
            f"at most {settings['max_steps']} steps). The truth is covered by a calibrated "
            "posterior's 68% (95%) central interval in 68% (95%) of the fits, and its rank "
            f"among {settings['n_draws']} posterior draws is uniform. Fit i's seed is "
            f"SeedSequence([{study['study_seed']}, i]); the table "), Code(TABLE_FILE),
            " has one row per fit, written as it finished (the study resumes from it).")),
        *_command_blocks(summary, study, out_dir),
        Heading("Verdict"),
        Paragraph(summary.verdict() + (
            " Criterion: |coverage - nominal| <= 2 sqrt(nominal (1 - nominal) / n); the "
            f"exact binomial p-values below test the same, with {len(summary.coverage)} "
            "tests at once (one of them below 0.05 by chance is not unusual).")),
        Heading("Coverage"),
        Table(["parameter", "interval", "fits", "covering", "coverage", "std. error",
               "nominal", "nominal sd", "95% CI low", "95% CI high", "binomial p",
               "within binomial error"],
              [[c.name, f"{c.level:.0%}"] + [
                  number(document, "coverage", c.name, f"{c.level:.2f}", key, source=source,
                          **_CALIBRATION_ROUNDING.get(key, {}) or (
                              {"uncertainty": c.stderr} if key in _BY_STDERR else {}))
                  for key in ("n", "k", "fraction", "stderr", "nominal", "nominal_sd",
                              "ci95_low", "ci95_high", "p_value", "within_binomial_error")]
               for c in summary.coverage], name="coverage",
              caption="std. error: sqrt(c (1 - c) / n) of the observed coverage c; nominal "
                      "sd: sqrt(p (1 - p) / n) for a calibrated posterior; 95% CI: "
                      "Clopper-Pearson; binomial p: exact two-sided test of coverage = "
                      "nominal."),
        Figure("coverage.png", "Observed coverage (binomial standard errors) against nominal "
                               "(grey: +- 2 binomial sd of a calibrated posterior)."),
        Heading("Uniformity of the ranks"),
        Table(["parameter", "rank histogram chi-square p", "P-P Kolmogorov-Smirnov p"],
              [[name, number(document, "rank_chi2_p_value", name, source=source,
                              digits=PROBABILITY_DIGITS),
                number(document, "pp_ks_p_value", name, source=source,
                        digits=PROBABILITY_DIGITS)] for name in names],
              name="uniformity",
              caption=f"Rank histogram: {summary.n_bins} bins over the ranks 0 ... "
                      f"{summary.n_draws}, chi-square against uniform; P-P: the posterior "
                      "CDF at the truth against uniform."),
        Figure("pp.png", "P-P plot: fraction of fits whose posterior CDF at the truth is "
                         "below x, against x (grey: the 95% simultaneous DKW band)."),
        Figure("ranks.png", "Rank of the truth among the posterior draws (grey: the 95% "
                            "binomial range of each bin for uniform ranks)."),
        Figure("recovery.png", "Posterior median and 68% interval against the truth."),
        Heading("The study"),
        Table(["", "value"], [
            ["fits summarised", number(document, "n_fits", source=source)],
            ["failed fits", number(document, "n_failed", source=source)],
            ["not converged (kept)", number(document, "n_unconverged", source=source)],
            ["fit wall time, total (s)", number(document, "fit_wall_s_total",
                                                 source=source, digits=TIME_DIGITS)],
        ], name="study"),
        Table(["parameter", "prior (truth drawn from it)"],
              [[name, prior] for name, prior in study["parameters"].items()], name="priors"),
    ]
    if batch is not None:
        blocks.append(Paragraph(last_run_words(batch, last_run, TABLE_FILE)))
    if summary.failures:
        blocks.append(Table(["fit", "why it failed"],
                            [[number(document, "failures", j, "index", source=source),
                              message] for j, (_, message) in enumerate(summary.failures)],
                            name="failures"))
    blocks = with_vector_links(blocks, figures, PAGE_VECTOR_FORMAT)
    page = f"monofit calibration: {summary.scene}"
    write_text(out_dir / PAGE_HTML, to_html(page, blocks))
    write_text(out_dir / PAGE_MARKDOWN, to_markdown(page, blocks))
