"""The mismatch study's pieces (`monofit.studies.mismatch`): the mixture's populations keep
the fit's mean springs, its sd of ln K in closed form, the summary's counts of constructed
rows, the refusals, and the row of one fit (its truths and its verdict's cells)."""
import math
from pathlib import Path
from types import SimpleNamespace

import pytest
from numpy.testing import assert_allclose

from monofit.errors import FitError, InputError
from monofit.studies import mismatch
from monofit.studies.calibration import CalibrationSettings
from monofit.studies.mismatch import (
    MAJOR_FRACTION,
    MINOR_FACTOR,
    mismatch_summary,
    mixture_populations,
    mixture_spread,
)


def test_the_populations_keep_the_mean_springs(isolated):
    populations, fractions = mixture_populations(isolated)
    assert fractions == (MAJOR_FRACTION, 1 - MAJOR_FRACTION)
    for spring in ("K_N", "K_S"):
        values = [getattr(p, spring) for p in populations]
        assert_allclose(sum(c * v for c, v in zip(fractions, values)),
                        getattr(isolated, spring), rtol=1e-14)
        assert_allclose(values[1] / values[0], MINOR_FACTOR, rtol=1e-14)
    assert all(p.mass == isolated.mass and p.is_isolated for p in populations)


def test_the_mixture_spread_is_the_two_point_variance_added():
    """Var ln K = s^2 + c (1 - c) (ln 0.6)^2 for two populations at ln K_A, ln K_A + ln 0.6."""
    assert_allclose(mixture_spread(0.0), math.sqrt(0.21) * abs(math.log(0.6)), rtol=1e-14)
    assert_allclose(mixture_spread(0.07) ** 2, 0.07**2 + 0.21 * math.log(0.6) ** 2, rtol=1e-14)


def test_interacting_spheres_are_refused(interacting):
    with pytest.raises(InputError, match="isolated spheres"):
        mixture_populations(interacting)


def _row(in95, warned, beyond, failure, failure_beyond, status="ok"):
    return {"status": status, "work_of_adhesion_J_m2.in95": str(in95),
            "w_mean_ln_K.in95": "False", "warned": str(warned),
            "warned_beyond_ties": str(beyond), "failure": str(failure),
            "failure_beyond_ties": str(failure_beyond),
            "work_of_adhesion_J_m2.q02.5": "0.9", "work_of_adhesion_J_m2.q97.5": "1.1",
            "work_of_adhesion_J_m2.median": "1.2", "work_of_adhesion_J_m2.truth": "1.0"}


def test_the_summary_counts_each_kind_of_row():
    rows = [_row(True, False, False, False, False), _row(False, True, False, False, True),
            _row(False, True, True, False, False), {"status": "failed"}]
    summary = mismatch_summary(rows)
    assert summary["n_rows"] == 4 and summary["n_ok"] == 3 and summary["n_failed"] == 1
    assert (summary["w_in95"], summary["warned"], summary["failures"]) == (1, 2, 0)
    assert (summary["warned_beyond_ties"], summary["failures_beyond_ties"]) == (1, 1)
    assert_allclose(summary["median_relative_bias_w"], 0.2, rtol=1e-12)
    assert_allclose(summary["median_relative_width95_w"], 1.1 / 0.9 - 1, rtol=1e-12)


# --------------------------------------------------------------------------- one fit's row

SPREAD_STUDY = (Path(__file__).resolve().parents[2] / "data_synthetic" / "calibration"
                / "silica-spread-five-periods.toml")
W = "work_of_adhesion_J_m2"


def test_a_row_records_the_mixture_truth_and_the_data_the_drawn_one(monkeypatch):
    """The data are made from the drawn truth (the mixture's mean springs, the spread as
    drawn); the row records the mixture's sd of ln K as the spread's truth and the w of the
    mixture's mean ln K, here computed as the number-weighted mean of ln K of the two
    populations (w ~ K^3 in DMT); a failure after the draw is a failed row that keeps them."""
    seen = {}

    def stop(scene, problem, drawn):
        seen["drawn"] = dict(drawn)
        raise FitError("stopped after the draw")

    monkeypatch.setattr(mismatch, "chain_truth_scene", stop)
    settings = CalibrationSettings(n_walkers=8, max_steps=100)
    row = mismatch.mismatch_fit(SPREAD_STUDY.read_text(encoding="utf-8"), SPREAD_STUDY.name,
                                4, 1234, settings)
    drawn = seen["drawn"]
    assert set(drawn) == {W, "stiffness_spread"}
    assert row["status"] == "failed" and row["message"] == "FitError: stopped after the draw"
    assert (row["index"], row["seed"], row["n_draws"]) == (4, 1234, settings.n_draws)
    assert row[f"{W}.truth"] == drawn[W]
    assert_allclose(row["stiffness_spread.truth"] ** 2,
                    drawn["stiffness_spread"] ** 2
                    + MAJOR_FRACTION * (1 - MAJOR_FRACTION) * math.log(MINOR_FACTOR) ** 2,
                    rtol=1e-13)
    mean_ln_k = MAJOR_FRACTION * 0.0 + (1 - MAJOR_FRACTION) * math.log(MINOR_FACTOR)
    k_bar = MAJOR_FRACTION + (1 - MAJOR_FRACTION) * MINOR_FACTOR
    assert_allclose(row["w_mean_ln_K.truth"], drawn[W] * (math.exp(mean_ln_k) / k_bar) ** 3,
                    rtol=1e-13)
    assert_allclose(row["w_mean_ln_K.truth"] / drawn[W], 0.927, atol=5e-4)  # module docstring


def _outcome(status, warnings, tie=None, q=(0.05, 0.07)):
    quantiles = {"q02.5": q[0], "q97.5": q[1]}
    record = SimpleNamespace(
        parameter=lambda name: SimpleNamespace(value=quantiles.__getitem__),
        verdict=SimpleNamespace(status=status, warnings=tuple(warnings)),
        document={"identifiability": {"warning": tie}} if tie else {})
    return SimpleNamespace(record=record)


@pytest.mark.parametrize(("status", "warnings", "in95", "expected"), [
    # (warned, warned beyond the tie, failure, failure beyond the tie)
    ("ok", [], False, (False, False, True, True)),
    ("ok", [], True, (False, False, False, False)),
    ("warned", ["tie"], False, (True, False, False, True)),
    ("warned", ["tie", "other"], False, (True, True, False, False)),
    ("failed", ["tie"], False, (True, True, False, False)),
])
def test_the_verdict_cells_of_a_finished_fit(status, warnings, in95, expected):
    """The verdict's cells: warned (status not ok), warned beyond the identifiability tie
    (another warning, or failed), and the failures (w outside its 95 % interval, not
    warned)."""
    finish = mismatch.MISMATCH_STUDY.finish
    row = {f"{W}.in95": in95, "w_mean_ln_K.truth": 0.06}
    cells = finish(_outcome(status, warnings, tie="tie"), row)
    assert (cells["warned"], cells["warned_beyond_ties"], cells["failure"],
            cells["failure_beyond_ties"]) == expected
    assert cells["verdict"] == status and cells["warnings"] == " | ".join(warnings)
    assert cells["w_mean_ln_K.in95"] is True
    assert finish(_outcome(status, warnings, q=(0.061, 0.07)), row)["w_mean_ln_K.in95"] is False
