"""The page of a mismatch study (:mod:`monofit.studies.mismatch`): ``summary.json`` (the
counts of :func:`monofit.studies.mismatch.mismatch_summary`), ``README.md`` and
``index.html`` with one row per fit, every number traced to its file."""
from __future__ import annotations

import csv
import json
from pathlib import Path

from ..formats.files import write_json, write_text
from .document import Code, Heading, Paragraph, Table, to_html, to_markdown
from .page_cells import number

__all__ = ["write_mismatch_report"]

#: The per-fit columns of the page, from ``results.csv``, with their headings.
_COLUMNS = (("index", "fit"), ("work_of_adhesion_J_m2.truth", "w truth (J/m^2)"),
            ("work_of_adhesion_J_m2.median", "w median"),
            ("work_of_adhesion_J_m2.q02.5", "q02.5"), ("work_of_adhesion_J_m2.q97.5", "q97.5"),
            ("work_of_adhesion_J_m2.in95", "in 95 %"), ("w_mean_ln_K.in95", "in 95 % (mean ln K)"),
            ("stiffness_spread.median", "spread median"), ("n_peaks", "peaks"),
            ("verdict", "verdict"), ("failure", "failure"),
            ("failure_beyond_ties", "failure beyond ties"))
_W = "work_of_adhesion_J_m2"


def _cell(row: dict, key: str):
    text = row.get(key, "")
    try:
        return number({key: float(text)}, key, source="results.csv", digits=4) \
            if key not in ("index", "n_peaks") else text
    except ValueError:
        return text


def write_mismatch_report(out_dir: str | Path) -> dict:
    """Write the page of the mismatch study in `out_dir` (its ``results.csv`` and
    ``study.json``); returns the summary."""
    from ..studies.mismatch import mismatch_summary

    out_dir = Path(out_dir)
    with open(out_dir / "results.csv", encoding="utf-8", newline="") as stream:
        rows = sorted(csv.DictReader(stream), key=lambda r: int(r["index"]))
    study = json.loads((out_dir / "study.json").read_text(encoding="utf-8"))
    summary = mismatch_summary(rows)
    write_json(out_dir / "summary.json", summary)
    source = "summary.json"
    counts = [[label, number(summary, key, source=source)] for key, label in (
        ("n_rows", "fits"), ("n_failed", "fits that failed (no result)"),
        ("w_in95", "w's truth (mean springs) inside its 95 % interval"),
        ("w_mean_ln_K_in95", "w's truth (mean ln K) inside its 95 % interval"),
        ("warned", "verdict not ok"),
        ("warned_beyond_ties", "verdict not ok beyond the identifiability warning"),
        ("failures", "failures: truth outside, no warning"),
        ("failures_beyond_ties", "failures, the identifiability warning not counted"))]
    counts += [[label, number(summary, key, source=source, digits=3)] for key, label in (
        ("median_relative_bias_w", "median relative bias of w"),
        ("median_relative_width95_w", "median relative width of w's 95 % interval"))]
    done = [r for r in rows if r.get("status") == "ok"]
    table = [[_cell(r, key) for key, _ in _COLUMNS] for r in done]
    failed = [[r["index"], r.get("message", "")] for r in rows if r.get("status") != "ok"]
    blocks = [
        Paragraph(("A sample the fit does not model: ", study["data"], ". Truth: ",
                   study["truth"], ". Scene ", Code(study["scene_file"]), ", study seed ",
                   str(study["study_seed"]), " (monofit.studies.mismatch).")),
        Heading("Summary"), Table(["", "value"], counts, name="summary"),
        Heading("Fits"), Table([label for _, label in _COLUMNS], table, name="fits"),
    ]
    if failed:
        blocks += [Heading("Fits without a result"),
                   Table(["fit", "why"], failed, name="failed")]
    title = f"Mismatch study: {study['scene']}"
    write_text(out_dir / "README.md", to_markdown(title, blocks))
    write_text(out_dir / "index.html", to_html(title, blocks))
    return summary
