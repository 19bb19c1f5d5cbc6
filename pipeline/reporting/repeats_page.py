"""The page of a repeated-simulation study (``monofit calibrate --repeat``): ``summary.json``,
the figure of every draw's intervals against the truth (PNG with its SVG beside it),
``index.html`` and ``README.md`` (:mod:`monofit.studies.repeats` runs the study)."""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure as MplFigure

from ..formats.files import write_json, write_text
from ..formats.parameters import label
from .calibration_page import last_run_record, last_run_words
from .document import Code, Figure, Heading, Paragraph, Table, to_html, to_markdown
from .figure_files import write_figure
from .page_cells import TIME_DIGITS, number
from .scene_page import PAGE_HTML, PAGE_MARKDOWN, PAGE_VECTOR_FORMAT, with_vector_links

__all__ = ["INTERVALS_FIGURE", "plot_repeat_intervals", "write_repeat_report"]

#: The figure of a repeat study's page.
INTERVALS_FIGURE = "intervals.png"


def plot_repeat_intervals(truth: Mapping[str, float], median: Mapping[str, np.ndarray],
                          bounds: Mapping[str, tuple], *, title: str | None = None,
                          fig: MplFigure | None = None) -> MplFigure:
    """Every draw's median with its 68 % (thick) and 95 % (thin) central interval, sorted by
    the median, against the truth (vertical line), one panel a parameter.

    Parameters
    ----------
    truth : mapping of str to float
        Each parameter's true value (its unit).
    median : mapping of str to ndarray, shape (n,)
    bounds : mapping of str to tuple of 4 ndarray, each shape (n,)
        (q02.5, q16, q84, q97.5) of each draw.
    """
    names = list(truth)
    if fig is None:
        fig = MplFigure(figsize=(4.0 * max(1, len(names)), 0.8 + 0.16 * max(
            [len(np.atleast_1d(median[n])) for n in names] + [10])), layout="constrained")
    axes = fig.subplots(1, max(1, len(names)), squeeze=False)[0]
    for ax, name in zip(axes, names):
        m = np.asarray(median[name], dtype=float)
        if not m.size:
            continue
        order = np.argsort(m)
        q025, q16, q84, q975 = (np.asarray(b, dtype=float)[order] for b in bounds[name])
        y = np.arange(m.size)
        inside = (q025 <= truth[name]) & (truth[name] <= q975)
        colours = np.where(inside, "C0", "C3")
        ax.hlines(y, q025, q975, colors=colours, linewidth=0.8)
        ax.hlines(y, q16, q84, colors=colours, linewidth=2.6)
        ax.plot(m[order], y, "o", color="k", markersize=2.5)
        ax.axvline(truth[name], color="0.3", linewidth=1.0, linestyle="--")
        ax.set_xlabel(label(name))
        ax.set_ylabel("draw (sorted by median)")
        ax.set_yticks([])
    if title:
        fig.suptitle(title, fontsize="medium")
    return fig


def write_repeat_report(summary, study: dict, out_dir: str | Path, batch=None) -> None:
    """Write a repeat study's page: ``summary.json``, the figure, ``index.html``,
    ``README.md`` (:class:`monofit.studies.repeats.RepeatSummary`)."""
    from ..studies.calibration import TABLE_FILE

    out_dir = Path(out_dir)
    document = summary.as_dict()
    last_run = last_run_record(batch, out_dir / "summary.json")
    if last_run is not None:
        document["last_run"] = last_run
    write_json(out_dir / "summary.json", document)
    source = "summary.json"
    names = summary.names
    figures = {}
    if summary.n_draws:
        truth = {name: float(summary.truth[name][0]) for name in names}
        figures[INTERVALS_FIGURE] = plot_repeat_intervals(
            truth, summary.median,
            {name: (summary.q02_5[name], summary.q16[name], summary.q84[name],
                    summary.q97_5[name]) for name in names},
            title=f"{summary.scene}: {summary.n_draws} repeated simulations")
    for name, figure in figures.items():
        write_figure(figure, out_dir / name, formats=("png", PAGE_VECTOR_FORMAT))
    settings = study["settings"]
    n = summary.n_draws + summary.n_failed
    command = (f"monofit calibrate {study['scene_file']} --repeat --n {n} --seed "
               f"{study['study_seed']} --walkers {settings['n_walkers']} --max-steps "
               f"{settings['max_steps']}")
    blocks = [
        Paragraph((
            f"Repeated simulations of scene {study['scene']} (", Code(study["scene_file"]),
            "): every draw has the scene's own truth; its lab traces are simulated with a new "
            "trace seed and extracted with the default extraction, as ",
            Code("monofit synth-all"), " makes the scene's dataset, and fitted as ",
            Code("monofit fit"), f" does ({study['parameterisation']} parameterisation, "
            "pinned: the rule below; the model and the posterior method chosen as usual). "
            "Draw i's seed is SeedSequence([", str(study["study_seed"]), ", i]); the table ",
            Code("results.csv"), " has one row per draw (the study resumes from it). The "
            "question: is each stated sd (half the central 68 % interval of one draw) as "
            "large as the scatter of the medians from one noise realisation to the next?")),
        Paragraph(("Made by ", Code(command), " from the repository's root (rerun it to "
                   "resume; a larger --n extends the study).")),
        Heading("Verdict"),
        Paragraph(summary.verdict() + (
            " Criterion: the stated sd is no smaller than the scatter when the 95 % "
            "chi-square interval of scatter / mean stated sd reaches 1 or below "
            "((n - 1) s^2 / sigma^2 is chi-square with n - 1 degrees of freedom).")),
    ]
    if summary.parameters:
        rows = []
        for p in summary.parameters:
            key = ("parameters", p.name)
            sd = p.mean_stated
            rows.append([
                p.name,
                number(document, *key, "n", source=source),
                number(document, *key, "truth", source=source),
                number(document, *key, "mean_median", source=source, uncertainty=sd),
                number(document, *key, "bias_in_se", source=source, decimals=1),
                number(document, *key, "scatter", source=source, digits=3),
                number(document, *key, "mean_stated_sd", source=source, digits=3),
                number(document, *key, "median_stated_sd", source=source, digits=3),
                number(document, *key, "ratio", source=source, digits=3),
                number(document, *key, "ratio_ci95", 0, source=source, digits=3),
                number(document, *key, "ratio_ci95", 1, source=source, digits=3),
                number(document, *key, "coverage", "0.68", "k", source=source),
                number(document, *key, "coverage", "0.95", "k", source=source),
                number(document, *key, "stated_no_smaller_than_scatter", source=source),
            ])
        blocks += [
            Heading("Scatter against the stated sd"),
            Table(["parameter", "draws", "truth", "mean median", "bias / s.e.",
                   "scatter (sd of medians)", "mean stated sd", "median stated sd",
                   "scatter / stated", "95% low", "95% high", "in 68%", "in 95%",
                   "stated >= scatter"], rows, name="scatter",
                  caption="bias / s.e.: (mean median - truth) / (scatter / sqrt(n)); "
                          "scatter: the sample sd (ddof 1) of the draws' medians; stated "
                          "sd: (q84 - q16) / 2 of each draw; 95% low/high: the chi-square "
                          "interval of the scatter over the mean stated sd; in 68% (95%): "
                          "draws whose central interval covers the truth."),
        ]
    if figures:
        blocks.append(Figure(INTERVALS_FIGURE, "Each draw's median (dot), 68 % (thick) and "
                                               "95 % (thin) central interval, sorted by the "
                                               "median; red: the 95 % interval misses the "
                                               "truth (dashed)."))
    if summary.lines:
        blocks += [
            Heading("The extraction's lines over the draws"),
            Paragraph("Each line the extraction finds at one wavenumber in at least three "
                      "draws (lines of the draws within 3 % in frequency grouped): the "
                      "scatter of its frequency and FWHM over the draws against the mean of "
                      "the extraction's stated sigmas of them. A ratio above 1 is a sigma "
                      "the extraction states too small; the fit can only be as right as "
                      "these."),
            Table(["k (rad/m)", "f (Hz)", "draws", "f scatter (Hz)", "mean sigma (Hz)",
                   "scatter / sigma", "FWHM scatter (Hz)", "mean FWHM sigma (Hz)",
                   "FWHM scatter / sigma"],
                  [[number(document, "lines", j, key, source=source, digits=digits)
                    for key, digits in (("k_rad_per_m", 4), ("f_Hz", 5), ("n", None),
                                        ("scatter_Hz", 3), ("mean_sigma_Hz", 3),
                                        ("ratio", 3), ("fwhm_scatter_Hz", 3),
                                        ("mean_fwhm_sigma_Hz", 3), ("fwhm_ratio", 3))]
                   for j in range(len(summary.lines))], name="lines"),
        ]
        pooled = document["lines_pooled"]
        if pooled:
            blocks.append(Table(
                ["pooled over the lines", "scatter / sigma", "95% low", "95% high",
                 "degrees of freedom"],
                [[what, *(number(document, "lines_pooled", key, *part, source=source,
                                 digits=3) for part in (("ratio",), ("ratio_ci95", 0),
                                                         ("ratio_ci95", 1))),
                  number(document, "lines_pooled", key, "dof", source=source)]
                 for key, what in (("f", "frequency"), ("fwhm", "FWHM")) if key in pooled],
                name="lines_pooled",
                caption="sqrt(sum (n_i - 1) s_i^2 / sigma_i^2 / sum (n_i - 1)) over the lines "
                        "above, with its chi-square interval on sum (n_i - 1) degrees of "
                        "freedom: 1 for sigmas that are right on every line."))
    blocks += [
        Heading("The study"),
        Table(["", "value"], [
            ["draws summarised", number(document, "n_draws", source=source)],
            ["failed draws", number(document, "n_failed", source=source)],
            ["not converged (kept)", number(document, "n_unconverged", source=source)],
            ["draw wall time, total (s)", number(document, "draw_wall_s_total",
                                                 source=source, digits=TIME_DIGITS)],
            ["traces and extraction, total (s)", number(document, "traces_s_total",
                                                        source=source, digits=TIME_DIGITS)],
            ["fits, total (s)", number(document, "fit_s_total", source=source,
                                       digits=TIME_DIGITS)],
        ], name="study"),
        Paragraph(f"Parameterisation: {study['parameterisation_rule']}."),
    ]
    if batch is not None:
        blocks.append(Paragraph(last_run_words(batch, last_run, TABLE_FILE, "draw")))
    if summary.failures:
        blocks.append(Table(["draw", "why it failed"],
                            [[number(document, "failures", j, "index", source=source),
                              message] for j, (_, message) in enumerate(summary.failures)],
                            name="failures"))
    blocks = with_vector_links(blocks, figures, PAGE_VECTOR_FORMAT)
    page = f"monofit repeated simulations: {summary.scene}"
    write_text(out_dir / PAGE_HTML, to_html(page, blocks))
    write_text(out_dir / PAGE_MARKDOWN, to_markdown(page, blocks))
