"""The calibration page's line on the run behind it: a run that fitted says its counts and
wall time, a run with nothing to do says that the page was rewritten from the table and
keeps the last fitting run that ``summary.json`` recorded (never "0 fits ... in 0 s")."""
import csv
import json
import shutil

import pytest

from helpers.paths import ROOT
from monofit.reporting.calibration_page import write_calibration_report
from monofit.studies.batch import BatchSummary
from monofit.studies.calibration import summarise

COMMITTED = ROOT / "reports" / "calibration" / "silica-isolated"


@pytest.fixture(scope="module")
def study_inputs():
    """The committed silica-isolated study's summary (from its results.csv) and study.json."""
    study = json.loads((COMMITTED / "study.json").read_text(encoding="utf-8"))
    with open(COMMITTED / "results.csv", newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    summary = summarise(rows, list(study["parameters"]), study["scene"], len(rows),
                        study["settings"]["n_draws"])
    return summary, study


@pytest.fixture(autouse=True)
def no_figures(monkeypatch):
    """The figures are not the subject here (tests/studies/test_calibration.py draws them):
    not drawn, not written (a page write is then 0.1 s instead of several)."""
    import monofit.reporting.calibration_page as page
    import monofit.reporting.calibration_plots as plots

    for name in ("plot_coverage", "plot_pp", "plot_rank_histogram", "plot_recovery"):
        monkeypatch.setattr(plots, name, lambda *args, **kwargs: None)
    monkeypatch.setattr(page, "write_figure", lambda *args, **kwargs: None)


def _last_line(folder):
    readme = (folder / "README.md").read_text(encoding="utf-8")
    return [line for line in readme.splitlines() if "Last run" in line or "rewritten" in line]


def _nothing_to_do(n):
    return BatchSummary(n_tasks=n, n_skipped=n, n_done=0, n_failed=0, n_lost=0, wall_s=0.02)


def test_a_rewrite_from_the_table_keeps_the_last_fitting_run(study_inputs, tmp_path):
    summary, study = study_inputs
    n = summary.n_fits + summary.n_failed
    ran = BatchSummary(n_tasks=n, n_skipped=0, n_done=n, n_failed=0, n_lost=0, wall_s=613.4)
    write_calibration_report(summary, study, tmp_path, ran)
    assert _last_line(tmp_path) == [f"Last run: {n} fits done, 0 already in the table, "
                                    "0 lost, in 613 s."]
    recorded = json.loads((tmp_path / "summary.json").read_text())["last_run"]
    assert recorded == {"n_done": n, "n_skipped": 0, "n_lost": 0, "wall_s": 613.4}
    write_calibration_report(summary, study, tmp_path, _nothing_to_do(n))
    (line,) = _last_line(tmp_path)
    assert line.startswith(f"Page rewritten from results.csv (every one of the {n} fits")
    assert line.endswith(f"Last run that fitted: {n} fits done, 0 already in the table, "
                         "0 lost, in 613 s.")
    assert "in 0 s" not in line
    assert json.loads((tmp_path / "summary.json").read_text())["last_run"] == recorded


def test_a_rewrite_without_a_recorded_run_says_so(study_inputs, tmp_path):
    summary, study = study_inputs
    shutil.copy(COMMITTED / "summary.json", tmp_path / "summary.json")   # no last_run
    write_calibration_report(summary, study, tmp_path, _nothing_to_do(summary.n_fits))
    (line,) = _last_line(tmp_path)
    assert line.startswith("Page rewritten from results.csv")
    assert "not recorded here" in line and "0 fits done" not in line and "in 0 s" not in line
    assert "last_run" not in json.loads((tmp_path / "summary.json").read_text())


def test_the_repeat_page_says_the_same_of_its_draws(tmp_path, monkeypatch):
    """The repeat study's page (the committed silica-substrate-off-nominal study, its
    results.csv) has the same line, of draws: the counts of a run that drew, and a rewrite
    from the table that keeps the last drawing run in ``summary.json``."""
    import monofit.reporting.repeats_page as page
    from monofit.studies.repeats import batch_rows, summarise_repeats

    monkeypatch.setattr(page, "write_figure", lambda *args, **kwargs: None)
    committed = ROOT / "reports" / "repeats" / "silica-substrate-off-nominal"
    study = json.loads((committed / "study.json").read_text(encoding="utf-8"))
    rows = batch_rows(committed)
    summary = summarise_repeats(rows, study, len(rows))
    n = len(rows)
    ran = BatchSummary(n_tasks=n, n_skipped=0, n_done=n, n_failed=0, n_lost=0, wall_s=3470.2)
    page.write_repeat_report(summary, study, tmp_path, ran)
    assert _last_line(tmp_path) == [f"Last run: {n} draws done, 0 already in the table, "
                                    "0 lost, in 3470 s."]
    page.write_repeat_report(summary, study, tmp_path, _nothing_to_do(n))
    (line,) = _last_line(tmp_path)
    assert line.startswith(f"Page rewritten from results.csv (every one of the {n} draws")
    assert line.endswith(f"Last run that fitted: {n} draws done, 0 already in the table, "
                         "0 lost, in 3470 s.")
    assert "in 0 s" not in line
