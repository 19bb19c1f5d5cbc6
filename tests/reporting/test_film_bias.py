"""The bias of a fit that ignores the substrate's films: the shift of each
posterior median from the truth in posterior spreads, with and without the films."""
import math

import pytest

from monofit.reporting.report import film_bias


def entry(median, q16, q84, truth, q025=None, q975=None):
    return {"median": median, "q16": q16, "q84": q84, "truth": truth,
            "q02.5": q16 if q025 is None else q025, "q97.5": q84 if q975 is None else q975}


def test_shift_is_median_minus_truth_over_half_the_68_percent_width():
    with_film = {"parameters": {
        "K_N_N_per_m": entry(101.0, 99.0, 103.0, 100.0, 97.0, 105.0),
        "jitter_Hz": {"median": 1.0, "q16": 0.5, "q84": 1.5},          # no truth: left out
    }}
    without = {"parameters": {
        "K_N_N_per_m": entry(80.0, 79.0, 81.0, 100.0, 78.0, 82.0),
        "jitter_Hz": {"median": 2.0, "q16": 1.5, "q84": 2.5},
    }}
    rows = film_bias(with_film, without)
    assert [row["name"] for row in rows] == ["K_N_N_per_m"]
    row = rows[0]
    assert row["truth"] == 100.0
    assert row["with"]["spread"] == pytest.approx(2.0, rel=1e-15)
    assert row["with"]["shift_sd"] == pytest.approx(0.5, rel=1e-15)      # (101 - 100) / 2
    assert row["with"]["covered95"] == "yes"
    assert row["without"]["spread"] == pytest.approx(1.0, rel=1e-15)
    assert row["without"]["shift_sd"] == pytest.approx(-20.0, rel=1e-15)  # (80 - 100) / 1
    assert row["without"]["covered95"] == "no"


def test_an_empty_interval_gives_no_shift_rather_than_inf():
    same = {"parameters": {"K_S_N_per_m": entry(5.0, 5.0, 5.0, 4.0)}}
    row = film_bias(same, same)[0]
    assert row["with"]["spread"] is None and row["with"]["shift_sd"] is None
    assert not any(isinstance(v, float) and math.isnan(v) for v in row["with"].values())
