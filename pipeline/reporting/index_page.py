"""The index of ``monofit report``: ``reports/index.html`` and ``README.md``, every scene with
a fit (its headline numbers, read from the fit's typed record) and the calibration studies
under ``reports/calibration/``."""
from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

from ..formats.files import write_text
from ..formats.record import RESULT_FILE, ParameterEstimate, load_record
from ..studies.report_fits import FIT_DIR, REPORTS_DIR
from .document import Code, Heading, Link, Paragraph, Table, to_html, to_markdown
from .page_cells import R_HAT_DECIMALS, TIME_DIGITS, cell, number
from .scene_page import PAGE_HTML, PAGE_MARKDOWN, REPORT_COMMAND, estimate_spread

__all__ = ["CALIBRATION_DIR", "truth_coverage", "write_index"]

#: The calibration studies' folder inside the reports folder.
CALIBRATION_DIR = "calibration"

#: The interval keys of result.json and the attributes of a ParameterEstimate.
_QUANTILES = {"q16": "q16", "q84": "q84", "q02.5": "q02_5", "q97.5": "q97_5"}


def _get(entry, key: str):
    if isinstance(entry, ParameterEstimate):
        return {"truth": entry.truth, "derived": entry.derived}.get(key) if key in (
            "truth", "derived") else getattr(entry, _QUANTILES[key])
    return entry.get(key)


def _covers(entry, low: str, high: str) -> bool:
    return _get(entry, low) <= _get(entry, "truth") <= _get(entry, high)


def truth_coverage(parameters: Mapping[str, dict] | Sequence[ParameterEstimate], low: str,
                   high: str) -> tuple[int, int]:
    """(covered, counted): of the independent parameters with a truth, how many the central
    interval [`low`, `high`] (result.json's keys: ``q16``, ``q84``, ``q02.5``, ``q97.5``)
    covers; `parameters`: a record's estimates, or result.json's ``parameters``.

    Independent are the free parameters. Derived ones (the springs computed from one work
    of adhesion) are covered or not together with what they derive from and are not counted
    again, except where that is their only truth: a single free parameter without a truth
    of its own (a scene that gives the springs, not the work of adhesion) counts once,
    covered when the intervals of all its derived parameters cover theirs.
    """
    entries = list(parameters.values()) if isinstance(parameters, Mapping) else list(parameters)
    free = [entry for entry in entries if not _get(entry, "derived")]
    with_truth = [entry for entry in free if _get(entry, "truth") is not None]
    if with_truth:
        return sum(_covers(e, low, high) for e in with_truth), len(with_truth)
    derived = [entry for entry in entries
               if _get(entry, "derived") and _get(entry, "truth") is not None]
    if len(free) == 1 and derived:
        return int(all(_covers(e, low, high) for e in derived)), 1
    return 0, 0


def write_index(reports_dir: str | Path = REPORTS_DIR, *,
                command: str = REPORT_COMMAND) -> list[str]:
    """Write ``reports/index.html`` and ``README.md``: every scene report (a folder with
    ``fit/result.json``) and every calibration study (``calibration/*/summary.json``);
    `command`: the command the index says made it (``monofit report`` or ``monofit demo``).

    Returns the scene names listed.
    """
    reports_dir = Path(reports_dir)
    rows, names = [], []
    for path in sorted(reports_dir.glob(f"*/{FIT_DIR}/{RESULT_FILE}")):
        name = path.parent.parent.name
        record = load_record(path)
        source = f"{name}/{FIT_DIR}/{RESULT_FILE}"
        names.append(name)
        in68, counted = truth_coverage(record.parameters, "q16", "q84")
        in95, _ = truth_coverage(record.parameters, "q02.5", "q97.5")
        chain = record.chain
        worst_rhat = max(chain.r_hat, key=chain.r_hat.get)
        worst_ess = min(chain.ess, key=chain.ess.get)
        by_name = {estimate.name: estimate for estimate in record.parameters}
        headline = by_name.get("K_N_N_per_m", record.parameters[0])
        spread = estimate_spread(headline)
        rows.append([
            Link(str(record.scene or name), f"{name}/{PAGE_HTML}"), record.model,
            record.parameterisation,
            cell(record.n_peaks, "peaks", "n_peaks", source=source),
            cell(headline.median, "parameters", headline.name, "median", source=source,
                 uncertainty=spread),
            cell(headline.truth, "parameters", headline.name, "truth", source=source,
                 uncertainty=spread) if headline.truth is not None else "\u2014",
            f"{in68}/{counted}" if counted else "\u2014",
            f"{in95}/{counted}" if counted else "\u2014",
            cell(chain.converged, "diagnostics", "converged", source=source),
            cell(chain.r_hat[worst_rhat], "diagnostics", "r_hat", worst_rhat, source=source,
                 decimals=R_HAT_DECIMALS),
            cell(chain.ess[worst_ess], "diagnostics", "ess", worst_ess, source=source,
                 decimals=0),
            ", ".join(f"row {peak.row}" for peak in record.flagged) or "none",
            cell(record.timing.total, "timing_s", "total", source=source,
                 digits=TIME_DIGITS),
        ])
    blocks = [Paragraph((
        "Generated by ", Code(command), *((" (every benchmark scene; ",
        Code("monofit report SCENE.toml"), " for some)") if command == REPORT_COMMAND else ()),
        (". Each scene's page shows the dispersion with the fitted branches and "
            "a posterior-predictive band, the branch character, the corner plot, the "
            "parameter table, diagnostics and residuals; its fit ("), Code("result.json"),
        ", ", Code("chain.h5"), ") is in its ", Code("fit/"), " folder.")),
        Heading("Scenes"),
        Table(["scene", "model", "parameterisation", "peaks", "K_N median (N/m)",
               "K_N truth (N/m)", "truth in 68%", "truth in 95%", "converged", "max R-hat",
               "min ESS", "flagged peaks", "fit time (s)"], rows, name="scenes",
              caption="K_N: the sphere-substrate normal contact stiffness (the first "
                      "parameter where a scene has no K_N), rounded by half its posterior 68% "
                      "width. Truth in 68% / 95%: free parameters whose central posterior "
                      "interval covers the truth (derived ones, such as the springs of one "
                      "work of adhesion, are not counted again).")]
    studies = []
    for path in sorted(reports_dir.glob(f"{CALIBRATION_DIR}/*/summary.json")):
        summary = json.loads(path.read_text(encoding="utf-8"))
        source = f"{CALIBRATION_DIR}/{path.parent.name}/summary.json"
        studies.append([Link(path.parent.name, f"{CALIBRATION_DIR}/{path.parent.name}/"
                                               f"{PAGE_HTML}"),
                        number(summary, "n_fits", source=source),
                        number(summary, "n_failed", source=source),
                        number(summary, "calibrated", source=source), summary["verdict"]])
    if studies:
        blocks += [Heading("Calibration studies"),
                   Table(["scene", "fits", "failed", "calibrated", "verdict"], studies,
                         name="calibration")]
    others = [p.name for p in sorted(reports_dir.iterdir()) if p.is_dir()
              and p.name not in names and p.name != CALIBRATION_DIR] if reports_dir.is_dir() else []
    if others:
        parts: list = ["Other folders here: "]
        for i, other in enumerate(others):
            parts += [", " if i else "", Code(f"{other}/")]
        parts += [" (peaks: the benchmark datasets' figures; bench: ", Code("monofit bench"),
                  ")."]
        blocks.append(Paragraph(parts))
    title = "monofit reports"
    write_text(reports_dir / PAGE_HTML, to_html(title, blocks))
    write_text(reports_dir / PAGE_MARKDOWN, to_markdown(title, blocks))
    return names
