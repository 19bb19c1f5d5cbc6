"""The posterior benchmark's yardsticks (monofit._bench.bench_posterior): the quantile error
against a reference, and the Monte Carlo error of a quantile, against direct simulation."""
import math

import numpy as np
import pandas as pd
import pytest

from monofit._bench.bench_posterior import (
    QUANTILE_KEYS,
    QUANTILE_LEVELS,
    posterior_markdown,
    quantile_error,
    quantile_mc_error,
)


@pytest.mark.parametrize("level", QUANTILE_LEVELS)
def test_quantile_mc_error_against_repeated_samples(level):
    """The sd of the `level` quantile of 1000 standard normal draws, over 3000 seeded
    repetitions, is the formula's within 5 % (the sd of an sd estimated from 3000 is 1.3 %;
    the asymptotic formula's own O(1/n) error is below 1 % at n = 1000)."""
    rng = np.random.default_rng(7)
    quantiles = np.quantile(rng.standard_normal((3000, 1000)), level, axis=1)
    assert np.std(quantiles, ddof=1) == pytest.approx(quantile_mc_error(1000, level), rel=0.05)


def test_quantile_mc_error_scales_and_vanishes_for_quadrature():
    assert quantile_mc_error(4000, 0.5) == pytest.approx(
        0.5 * quantile_mc_error(1000, 0.5), rel=1e-12)
    assert quantile_mc_error(3000, 0.5) == pytest.approx(math.sqrt(0.25 / 3000)
                                                         * math.sqrt(2 * math.pi), rel=1e-12)
    assert quantile_mc_error(None, 0.025) == 0.0


def _entry(median, sd):
    # in units of (q84 - q16) / 2, the reference's sd
    z = {"q02.5": -1.96, "q16": -1.0, "median": 0.0, "q84": 1.0, "q97.5": 1.96}
    return {key: median + sd * z[key] for key in QUANTILE_KEYS}


def test_quantile_error_is_the_largest_shift_in_reference_sd():
    """A median shifted by 0.3 sd in one parameter, a width 10 % larger in the other: the
    error is the larger of 0.3 and 0.1 x 1.96 (the outer quantiles of the wider one); 20 %
    wider, 0.2 x 1.96."""
    reference = {"a": _entry(1.0, 2.0), "b": _entry(5.0, 0.5)}
    result = {"a": _entry(1.6, 2.0), "b": _entry(5.0, 0.55)}
    assert quantile_error(result, reference, ["a", "b"]) == pytest.approx(0.3, rel=1e-6)
    result["b"] = _entry(5.0, 0.6)
    assert quantile_error(result, reference, ["a", "b"]) == pytest.approx(
        0.2 * 1.96, rel=1e-6)


def test_markdown_leaves_unknown_cells_empty():
    table = pd.DataFrame([
        {"scene": "s", "parameterisation": "adhesion", "method": "grid", "ran": "grid",
         "ndim": 1, "posterior_s": 0.5, "n_evaluations": 49, "ess": None, "error_sd": 0.01,
         "noise_sd": 0.05, "pareto_k": None, "log_evidence": -12.5},
        {"scene": "s", "parameterisation": "adhesion", "method": "emcee reference",
         "ran": "emcee", "ndim": 1, "posterior_s": 30.0, "n_evaluations": 90000,
         "ess": 3000.0, "error_sd": 0.0, "noise_sd": math.nan, "pareto_k": None,
         "log_evidence": None}])
    lines = posterior_markdown(table).splitlines()
    assert lines[2] == ("| s | adhesion | grid | grid | 1 | 0.50 | 49 |  | 0.010 | 0.050 |  | "
                        "-12.50 |")
    assert lines[3] == ("| s | adhesion | emcee reference | emcee | 1 | 30.00 | 90000 | 3000 | "
                        "0.000 |  |  |  |")
