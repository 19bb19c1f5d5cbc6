"""The mismatch study's pieces (`monofit.studies.mismatch`): the mixture's populations keep
the fit's mean springs, its sd of ln K in closed form, the summary's counts of constructed
rows, and the refusals."""
import math

import pytest
from numpy.testing import assert_allclose

from monofit.errors import InputError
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
