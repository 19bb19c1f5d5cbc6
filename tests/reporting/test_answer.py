"""The answer table: rounding by the uncertainty on closed cases, and `monofit show` on a
committed fit folder, its numbers traced to result.json."""
from __future__ import annotations

import csv
import io
import json
import re

import pandas as pd
import pytest

from helpers.paths import ROOT
from monofit.cli import main
from monofit.formats.record import ParameterEstimate, load_record
from monofit.reporting.answer import (
    decimals_for,
    format_answer,
    rounded_row,
    unconstrained_decimals,
)
from monofit.reporting.fit_result import FitResult, load_result

FOLDER = ROOT / "reports" / "silica-isolated" / "fit"


def _estimate(median, sd, *, low=None, high=None):
    return ParameterEstimate(name="x", unit="N/m", median=median, q16=median - sd,
                             q84=median + sd, q02_5=low if low is not None else median - 2 * sd,
                             q97_5=high if high is not None else median + 2 * sd)


@pytest.mark.parametrize(("sd", "decimals"), [
    (8.6e-7, 8), (0.0045, 4), (2.9, 1), (0.1, 2), (0.099, 3), (4567.0, -2), (99.6, -1),
    (1.0, 1), (0.0, None), (float("nan"), None)])
def test_two_significant_digits_of_the_sd(sd, decimals):
    assert decimals_for(sd) == decimals


@pytest.mark.parametrize(("median", "sd", "value", "sd_text", "scale"), [
    (0.06300072300888208, 8.6e-7, "0.06300072", "0.00000086", ""),
    (992.7517566182482, 0.0045, "992.7518", "0.0045", ""),
    (1234.0, 4567.0, "1200", "4600", ""),
    (989.1597, 2.9, "989.2", "2.9", ""),
    (1.234567e-12, 3.3e-15, "1.2346", "0.0033", "e-12"),
    (7.654321e9, 1.23e6, "7.6543", "0.0012", "e9"),
])
def test_rounded_row(median, sd, value, sd_text, scale):
    row = rounded_row(_estimate(median, sd))
    assert (row["value"], row["sd"], row["scale"]) == (value, sd_text, scale)


def test_an_unconstrained_parameter_takes_two_significant_digits():
    estimate = ParameterEstimate(name="K_S_N_per_m", unit="N/m", median=900.5, q16=89.1,
                                 q84=9097.8, q02_5=35.58, q97_5=22790.9, constrained=False)
    row = rounded_row(estimate)
    assert (row["value"], row["sd"], row["low"], row["high"]) == ("900", "4500", "36",
                                                                  "23000")


@pytest.mark.parametrize("quantiles, texts", [
    ((3785.83, 3777.5, 3794.1, 3769.80, 3802.40), ("3785.8", "8.3", "3769.8", "3802.4")),
    ((5979.07, 5961.0, 5997.0, 5946.0, 6013.8), ("5979", "18", "5946", "6014")),
])
def test_an_unconstrained_narrow_prior_keeps_the_sd_s_decimal_place(quantiles, texts):
    """A nuisance speed whose posterior is its 0.3 % prior: the sd's place leaves every
    number four or more digits, so the row is written as a constrained one (two significant
    digits alone would write 3800 +- 8.3 [3800, 3800]); a sd of 18 rounds to whole m/s."""
    median, q16, q84, low, high = quantiles
    estimate = ParameterEstimate(name="substrate_c_T_m_per_s", unit="m/s", median=median,
                                 q16=q16, q84=q84, q02_5=low, q97_5=high, constrained=False)
    row = rounded_row(estimate)
    assert (row["value"], row["sd"], row["low"], row["high"]) == texts


@pytest.mark.parametrize("sd, numbers, expected", [
    (8.3, [3785.83, 3769.8, 3802.4], 1),
    (4504.35, [900.5, 35.58, 22790.9], None),   # 36 at the hundreds: one digit short
    (4.5, [15.0, 0.7, 24.0], None),              # 0.7 at one decimal: one digit
    (0.045, [1.5, 0.11, 2.4], 3),
    (0.0, [1.0, 1.0, 1.0], None),
    (1.0, [0.0, 1.0, 3.0], None),
])
def test_unconstrained_decimals(sd, numbers, expected):
    assert unconstrained_decimals(sd, numbers) == expected


def test_show_text_on_a_committed_fit(capsys):
    assert main(["show", str(FOLDER)]) == 0
    out = capsys.readouterr().out
    document = json.loads((FOLDER / "result.json").read_text(encoding="utf-8"))
    k_n = document["parameters"]["K_N_N_per_m"]
    # 992.7515..., sd (q84 - q16) / 2 = 0.0045: four decimals
    expected = (rf"K_N_N_per_m \(derived\)\s+{k_n['median']:.4f} \+- "
                rf"{0.5 * (k_n['q84'] - k_n['q16']):.4f}\s+"
                rf"\[{k_n['q02.5']:.4f}, {k_n['q97.5']:.4f}\]\s+N/m")
    assert re.search(expected, out), out
    assert "N/m" in out and "J/m^2" in out
    verdict = document["verdict"]
    assert (f"verdict: ok: {verdict['n_explained']} of {verdict['n_peaks']} peaks explained, "
            f"{verdict['n_flagged']} flagged") in out
    assert "diameter_m = 1.08e-06" in out and "films: none" in out
    assert "outlier_fraction = 0.01" in out


def test_show_csv_json_latex(capsys):
    document = json.loads((FOLDER / "result.json").read_text(encoding="utf-8"))
    assert main(["show", str(FOLDER), "--format", "csv"]) == 0
    rows = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    assert [row["parameter"] for row in rows] == list(document["parameters"])
    for row in rows:
        entry = document["parameters"][row["parameter"]]
        sd = 0.5 * (entry["q84"] - entry["q16"])
        assert float(row["value"]) == pytest.approx(entry["median"], abs=0.51 * 10 ** -(
            decimals_for(sd)))
        assert row["unit"] == entry["unit"]
    assert main(["show", str(FOLDER), "--format", "json", "-q"]) == 0
    shown = json.loads(capsys.readouterr().out)
    for entry in shown["parameters"]:
        assert entry["median"] == document["parameters"][entry["name"]]["median"]
    assert shown["verdict"]["status"] == "ok"
    assert main(["show", str(FOLDER), "--format", "latex"]) == 0
    latex = capsys.readouterr().out
    k_n = document["parameters"]["K_N_N_per_m"]
    assert (rf"$K_N$ & ${k_n['median']:.4f} \pm {0.5 * (k_n['q84'] - k_n['q16']):.4f}"
            rf"\,\mathrm{{N/m}}$") in latex
    assert latex.count(r"\\") == 4     # header and three parameters


def test_show_takes_a_report_scene_folder_too(capsys):
    assert main(["show", str(FOLDER.parent), "--format", "csv"]) == 0
    from_scene_folder = capsys.readouterr().out
    assert main(["show", str(FOLDER / "result.json"), "--format", "csv"]) == 0
    assert capsys.readouterr().out == from_scene_folder


def test_show_a_missing_folder_exits_2(tmp_path, capsys):
    assert main(["show", str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err
    assert "nothing" in err and "no fit result" in err and "Traceback" not in err


def test_load_result_summary_prints_whole_and_rounded():
    result = load_result(FOLDER)
    assert isinstance(result, FitResult) and result.outcome is None
    assert result.verdict.ok
    table = result.summary()
    assert list(table.columns[:5]) == ["median", "sd", "q02.5", "q97.5", "unit"]
    document = json.loads((FOLDER / "result.json").read_text(encoding="utf-8"))
    entry = document["parameters"]["K_N_N_per_m"]
    assert table.loc["K_N_N_per_m", "sd"] == round(0.5 * (entry["q84"] - entry["q16"]), 4)
    assert table.loc["K_N_N_per_m", "median"] == round(entry["median"], 4)
    with pd.option_context("display.max_columns", 3, "display.width", 40):
        text = repr(table)
    assert "..." not in text and "rows x" not in text
    assert f"{entry['median']:.4f}" in text and f"{0.5 * (entry['q84'] - entry['q16']):.4f}" \
        in text and "truth" in text
    assert str(result) == format_answer(load_record(FOLDER))
    with pytest.raises(Exception, match="needs the fit in memory"):
        result.samples()


def test_springs_set_by_the_tie_are_marked_in_every_format(tmp_path, capsys):
    """A spring the identifiability check names (``identifiability.not_identified``) is
    marked in the text label, the csv and json columns and the LaTeX table; the others are
    not, and a result without the check marks none."""
    document = json.loads((FOLDER / "result.json").read_text(encoding="utf-8"))
    document["identifiability"] = {"not_identified": ["K_S_N_per_m"]}
    (tmp_path / "result.json").write_text(json.dumps(document), encoding="utf-8")
    assert main(["show", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    multiline = re.MULTILINE
    assert re.search(r"^K_S_N_per_m \(derived, set by the tie\)\s", text, multiline), text
    assert re.search(r"^K_N_N_per_m \(derived\)\s", text, multiline), text
    assert main(["show", str(tmp_path), "--format", "csv"]) == 0
    rows = {row["parameter"]: row for row in csv.DictReader(io.StringIO(
        capsys.readouterr().out))}
    assert rows["K_S_N_per_m"]["set_by_tie"] == "true"
    assert {row["set_by_tie"] for name, row in rows.items() if name != "K_S_N_per_m"} == {
        "false"}
    assert main(["show", str(tmp_path), "--format", "json"]) == 0
    parameters = {p["name"]: p for p in json.loads(capsys.readouterr().out)["parameters"]}
    assert parameters["K_S_N_per_m"]["set_by_tie"] is True
    assert parameters["K_N_N_per_m"]["set_by_tie"] is False
    assert main(["show", str(tmp_path), "--format", "latex"]) == 0
    latex = capsys.readouterr().out
    assert latex.count(r"\textsuperscript{\dag}") == 1 and r"% \dag: set by" in latex
    assert main(["show", str(FOLDER), "--format", "latex"]) == 0
    assert r"\dag" not in capsys.readouterr().out


def test_summary_marks_the_springs_set_by_the_tie(tmp_path):
    """``FitResult.summary()``'s ``set_by_tie`` column follows ``not_identified``."""
    document = json.loads((FOLDER / "result.json").read_text(encoding="utf-8"))
    document["identifiability"] = {"not_identified": ["K_S_N_per_m"]}
    (tmp_path / "result.json").write_text(json.dumps(document), encoding="utf-8")
    tied = load_result(tmp_path).summary()["set_by_tie"]
    assert tied.to_dict() == {name: name == "K_S_N_per_m" for name in tied.index}
    assert not load_result(FOLDER).summary()["set_by_tie"].any()
