"""The mismatch study's page (`monofit.reporting.mismatch_page`): summary.json holds the
counts of its table, the README lists each fit and each fit without a result."""
import csv
import json

from monofit.reporting.mismatch_page import write_mismatch_report
from monofit.studies.mismatch import mismatch_columns

W = "work_of_adhesion_J_m2"


def _row(index, truth, median, low, high, warned, status="ok"):
    inside = low <= truth <= high
    return {"index": index, "seed": 7 + index, "status": status, "message": "m",
            f"{W}.truth": truth, f"{W}.median": median, f"{W}.q02.5": low,
            f"{W}.q97.5": high, f"{W}.in95": inside, "w_mean_ln_K.in95": False,
            "stiffness_spread.median": 0.07, "n_peaks": 10,
            "verdict": "doubtful" if warned else "ok", "warned": warned,
            "warned_beyond_ties": warned, "failure": not inside and not warned,
            "failure_beyond_ties": not inside and not warned}


def test_the_page_counts_its_rows(tmp_path):
    columns = mismatch_columns([W, "stiffness_spread"])
    rows = [_row(0, 0.05, 0.05, 0.049, 0.051, False), _row(1, 0.05, 0.07, 0.069, 0.071, True),
            _row(2, 0.05, 0.07, 0.069, 0.071, False),
            {"index": 3, "seed": 10, "status": "failed", "message": "FitError: no line"}]
    with open(tmp_path / "results.csv", "w", newline="", encoding="utf-8") as stream:
        writer = csv.DictWriter(stream, fieldnames=columns)
        writer.writeheader()
        for row in rows:
            writer.writerow(row)
    (tmp_path / "study.json").write_text(json.dumps({
        "scene": "s", "scene_file": "s.toml", "study_seed": 1, "data": "d", "truth": "t"}))
    summary = write_mismatch_report(tmp_path)
    assert json.loads((tmp_path / "summary.json").read_text()) == summary
    assert (summary["n_rows"], summary["n_ok"], summary["n_failed"]) == (4, 3, 1)
    assert (summary["w_in95"], summary["warned"], summary["failures"]) == (1, 1, 1)
    text = (tmp_path / "README.md").read_text()
    assert "| failures: truth outside, no warning | 1 |" in text
    assert "FitError: no line" in text
    assert text.count("| doubtful |") == 1 and text.count("| ok |") == 2
    assert (tmp_path / "index.html").exists()
