"""The typed fit record: every committed result.json loads, round-trips, and gets the verdict
its keys imply; the verdict's rules on closed cases."""
from __future__ import annotations

import json
import math
import shutil

import pytest
from scipy import stats

from helpers.paths import ROOT
from monofit.errors import InputError
from monofit.formats.record import (
    BARE_FIT_FILE,
    COMPARISON_CRITERIA,
    FLAGGED_FAILURE_FRACTION,
    TIMING_STAGES,
    FitRecord,
    GoodnessOfFit,
    Verdict,
    load_record,
    log_text,
)

COMMITTED = sorted((ROOT / "reports").glob("*/fit/result.json"))
COMMITTED_BARE = sorted((ROOT / "reports").glob(f"*/fit/{BARE_FIT_FILE}"))


@pytest.mark.parametrize("path", COMMITTED, ids=lambda p: p.parent.parent.name)
def test_every_committed_result_loads_and_round_trips(path):
    document = json.loads(path.read_text(encoding="utf-8"))
    record = load_record(path.parent)
    assert [p.name for p in record.parameters] == list(document["parameters"])
    for estimate in record.parameters:
        entry = document["parameters"][estimate.name]
        assert (estimate.median, estimate.q02_5, estimate.q16, estimate.q84,
                estimate.q97_5) == (entry["median"], entry["q02.5"], entry["q16"],
                                    entry["q84"], entry["q97.5"])
        assert estimate.sd == pytest.approx(0.5 * (entry["q84"] - entry["q16"]), rel=1e-15)
        assert estimate.derived == bool(entry.get("derived", False))
    written = record.to_json()
    for key, value in document.items():      # extended, never broken
        assert written[key] == value
    assert FitRecord.from_json(written).verdict == record.verdict
    flagged = len(document["peaks"]["flagged"])
    assert record.verdict.n_flagged == flagged
    assert record.verdict.n_explained == document["peaks"]["n_peaks"] - flagged


def test_an_old_record_takes_the_held_values_from_its_scene(tmp_path):
    """A result.json written before the verdict and the held-fixed quantities (the committed
    one with those keys taken out): the held values come from the scene its inputs.json
    names, the verdict from the flagged peaks and the constrained flags."""
    committed = ROOT / "reports" / "silica-isolated" / "fit"
    document = json.loads((committed / "result.json").read_text(encoding="utf-8"))
    for key in ("verdict", "held_fixed"):
        document.pop(key, None)
    (tmp_path / "result.json").write_text(json.dumps(document), encoding="utf-8")
    shutil.copyfile(committed / "inputs.json", tmp_path / "inputs.json")
    record = load_record(tmp_path)
    assert record.held_fixed["sphere"]["diameter_m"] == pytest.approx(1.08e-6, rel=1e-15)
    assert record.held_fixed["films"] == []
    assert record.verdict.goodness is None       # not recorded before the verdict


def test_a_folder_without_a_result_is_refused_naming_it(tmp_path):
    with pytest.raises(InputError, match="no fit result here"):
        load_record(tmp_path)
    (tmp_path / "result.json").write_text('{"scene": "x"}', encoding="utf-8")
    with pytest.raises(InputError, match="result.json: not a fit result"):
        load_record(tmp_path)


def _goodness(chi2, dof):
    return GoodnessOfFit(chi2=chi2, n_terms=dof + 1, dof=dof,
                         p_value=float(stats.chi2.sf(chi2, dof)))


@pytest.mark.parametrize(("flagged", "constrained", "unconstrained", "status"), [
    (0, ["K_N"], [], "ok"),
    (2, ["K_N"], [], "ok"),                    # 2 of 18: at most a quarter, not remarked
    (5, ["K_N"], [], "doubtful"),              # more than a quarter
    (9, ["K_N"], [], "doubtful"),              # exactly half: not most
    (10, ["K_N"], [], "failed"),               # most of 18
    (16, [], ["K_N", "K_S"], "failed"),        # the mistaken fit: nothing constrained
    (0, [], ["K_N"], "failed"),
    (0, ["K_N"], ["K_S"], "doubtful"),
])
def test_verdict_rules(flagged, constrained, unconstrained, status):
    verdict = Verdict.judge(18, flagged, constrained, unconstrained, _goodness(15.0, 16))
    assert verdict.status == status
    assert verdict.ok == (status != "failed")
    assert verdict.n_explained == 18 - flagged
    assert FLAGGED_FAILURE_FRACTION == 0.5
    if status == "failed":
        assert verdict.problems and verdict.message.startswith("failed: ")
        assert all(problem in verdict.message for problem in verdict.problems)
    round_trip = Verdict.from_json(json.loads(json.dumps(verdict.to_json())))
    assert round_trip == verdict


def test_goodness_of_fit_far_from_its_expectation_makes_a_fit_doubtful():
    dof = 30
    high = stats.chi2.isf(1e-4, dof)          # beyond the 1e-3 tail
    low = stats.chi2.ppf(1e-4, dof)
    middle = stats.chi2.ppf(0.5, dof)
    assert Verdict.judge(32, 0, ["K_N"], [], _goodness(middle, dof)).status == "ok"
    assert "far above" in Verdict.judge(32, 0, ["K_N"], [], _goodness(high, dof)).message
    assert "far below" in Verdict.judge(32, 0, ["K_N"], [], _goodness(low, dof)).message
    fitted_noise = GoodnessOfFit(chi2=high, n_terms=dof + 1, dof=dof,
                                 p_value=float(stats.chi2.sf(high, dof)), informative=False)
    assert Verdict.judge(32, 0, ["K_N"], [], fitted_noise).status == "ok"
    text = _goodness(middle, dof).describe()
    assert f"expected 30 +- {math.sqrt(60):.1f}" in text


@pytest.mark.parametrize(("value", "text"), [
    (-2465.6010389963913, "-2465.60"), (None, "not computed"), (math.nan, "not computed"),
    (-math.inf, "-inf"), (0.004, "0.00")])
def test_log_text(value, text):
    assert log_text(value) == text


def test_the_films_are_held_fixed_with_their_thickness():
    record = load_record(ROOT / "reports" / "polystyrene-on-aluminium-glass" / "fit")
    (film,) = record.held_fixed["films"]
    assert film["thickness_m"] == pytest.approx(200e-9, rel=1e-15)
    assert (film["density_kg_m3"], film["youngs_modulus_Pa"], film["poisson_ratio"]) == (
        2700.0, 70e9, 0.35)
    assert record.held_fixed["substrate"]["youngs_modulus_Pa"] == 73e9


@pytest.mark.parametrize("path", COMMITTED + COMMITTED_BARE,
                         ids=lambda p: f"{p.parent.parent.name}/{p.name}")
def test_typed_tables_hold_the_committed_values(path):
    """The least-squares, timing, versions and comparison views give each value of the
    file, element for element, and drop none of its timing keys or versions."""
    document = json.loads(path.read_text(encoding="utf-8"))
    record = load_record(path)
    least = document["least_squares"]
    typed = record.least_squares
    for key in ("log_likelihood", "success", "n_starts", "n_agreeing", "n_calls",
                "message", "fit_report"):
        assert getattr(typed, key) == least[key], key
    assert typed.refined_from == least.get("refined_from")   # absent before it was written
    timing = record.timing
    assert dict(timing.stages) == {key: document["timing_s"][key] for key in TIMING_STAGES}
    assert timing.total == document["timing_s"]["total"]
    # stages, calls and the total partition the file's keys, in its order for the calls
    assert sorted([*dict(timing.stages), *timing.calls, "total"]) == sorted(document["timing_s"])
    assert list(timing.calls) == [key for key in document["timing_s"]
                                  if key not in TIMING_STAGES and key != "total"]
    assert [(p.name, p.version) for p in record.versions] == list(document["versions"].items())
    comparison, raw = record.comparison, document["parameterisation_comparison"]
    assert (comparison.chosen, comparison.decided_by, comparison.reason,
            comparison.criterion, comparison.interacting) == (
        raw["chosen"], raw["decided_by"], raw["reason"], raw["criterion"], raw["interacting"])
    assert len(comparison.rows) == len(raw["rows"]) > 0
    for row, entry in zip(comparison.rows, raw["rows"]):
        assert (row.candidate, row.model, row.chosen, row.error, row.evidence_note) == (
            entry["candidate"], entry["model"], entry["chosen"], entry["error"],
            entry.get("evidence_note"))
        for key in COMPARISON_CRITERIA:
            assert getattr(row, key) == entry[key], key
        assert row.recorded == COMPARISON_CRITERIA


def test_the_committed_fit_without_films_reads_its_film_bias():
    """Each row of ``film_bias`` as the file has it, and its shift equal to
    (median - truth) / spread recomputed from the row's own numbers."""
    assert COMMITTED_BARE, "no committed fit without films"
    for path in COMMITTED_BARE:
        document = json.loads(path.read_text(encoding="utf-8"))
        bias = load_record(path).film_bias
        assert len(bias) == len(document["film_bias"]) > 0
        for row, entry in zip(bias, document["film_bias"]):
            assert (row.name, row.truth) == (entry["name"], entry["truth"])
            for side, key in ((row.with_films, "with"), (row.without_films, "without")):
                assert (side.median, side.spread, side.shift_sd, side.covered95) == (
                    entry[key]["median"], entry[key]["spread"], entry[key]["shift_sd"],
                    entry[key]["covered95"])
                assert side.shift_sd == pytest.approx(
                    (side.median - row.truth) / side.spread, rel=1e-12)
    # a result.json carries no film bias
    assert load_record(COMMITTED[0]).film_bias == ()


def test_typed_tables_of_a_record_without_them():
    """An older record lacking the tables reads as empty views (None per value), and a
    comparison row tells a criterion it lacks from one it holds as null."""
    document = json.loads(COMMITTED[0].read_text(encoding="utf-8"))
    for key in ("least_squares", "timing_s", "versions", "parameterisation_comparison"):
        document.pop(key)
    record = FitRecord.from_json(document)
    assert record.least_squares.log_likelihood is None
    assert record.least_squares.message == ""
    assert record.timing.total is None and record.timing.stages == () and not record.timing.calls
    assert record.versions == ()
    assert record.comparison is None
    document["parameterisation_comparison"] = {
        "rows": [{"candidate": "stiffness", "n_free": 2, "log_likelihood": None}]}
    row, = FitRecord.from_json(document).comparison.rows
    assert (row.n_free, row.log_likelihood, row.aic) == (2, None, None)
    assert row.recorded == ("n_free", "log_likelihood")


#: result.json's keys of a parameter estimate that ParameterEstimate.value answers.
_ESTIMATE_KEYS = ("median", "q02.5", "q16", "q84", "q97.5", "lsq", "lsq_stderr", "truth",
                  "prior", "prior_width_ratio", "constrained", "derived", "unit")


@pytest.mark.parametrize("path", COMMITTED, ids=lambda p: p.parent.parent.name)
def test_estimates_answer_by_the_keys_of_the_file(path):
    """The views the pages and the studies read by attribute give the file's values."""
    document = json.loads(path.read_text(encoding="utf-8"))
    record = load_record(path.parent)
    for estimate in record.parameters:
        entry = document["parameters"][estimate.name]
        for key in _ESTIMATE_KEYS:
            expected = entry.get(key, {"constrained": True, "derived": False}.get(key))
            assert estimate.value(key) == expected, (estimate.name, key)
        assert estimate.value("sd") == estimate.sd
    assert record.peaks_file == document["peaks"]["file"]
    with pytest.raises(KeyError, match="'q50' is no entry of a parameter estimate"):
        record.parameters[0].value("q50")
