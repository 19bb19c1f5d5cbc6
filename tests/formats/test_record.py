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
    FLAGGED_FAILURE_FRACTION,
    FitRecord,
    GoodnessOfFit,
    Verdict,
    load_record,
    log_text,
)

COMMITTED = sorted((ROOT / "reports").glob("*/fit/result.json"))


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
