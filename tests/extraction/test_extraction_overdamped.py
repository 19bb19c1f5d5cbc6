"""An overdamped component (fwhm above twice its frequency) is no line: the line count's
rule drops it and refits the rest (step 4 of the extraction)."""
import math

import numpy as np

from monofit.extraction import _lines


def _setting(y):
    n = np.arange(len(y), dtype=float)
    return _lines._Setting(n, y, "none", (2.0 / len(y), 0.5 - 2.0 / len(y)), rate_max=1.0)


def test_overdamped_component_fails_and_the_line_stays():
    rng = np.random.default_rng(20261218)
    n = np.arange(1200, dtype=float)
    line = np.exp(-0.002 * n) * np.cos(2 * math.pi * 0.11 * n + 0.3)
    # Quality factor 1/4: fwhm = g / pi = 4 f, decaying within a quarter period.
    f_slow = 0.01
    slow = 5.0 * np.exp(-4.0 * math.pi * f_slow * n) * np.cos(2 * math.pi * f_slow * n)
    y = line + slow + 0.01 * rng.standard_normal(len(n))
    setting = _setting(y)
    fit = setting.refine([0.11, f_slow], [0.002, 4.0 * math.pi * f_slow], None)
    widths = fit.theta[1:8:4] / math.pi
    frequencies = fit.theta[0:8:4]
    # The slow component lasts 8 samples: its frequency is known to a few per cent only.
    np.testing.assert_allclose(frequencies, [0.11, f_slow], rtol=0.05)
    assert widths[1] > 2 * frequencies[1] and widths[0] < 2 * frequencies[0]
    # Both components are far above 4 sigma: only the width rule flags the slow one.
    assert _lines._failing(fit, setting, 4.0) == [1]
    chosen, _ = _lines._choose({1: fit}, [(1, 0.0)], setting, 4.0,
                               _lines.CRITERIA["bic"])
    assert chosen.n_lines == 1
    np.testing.assert_allclose(chosen.theta[0], 0.11, rtol=1e-3)


def test_underdamped_line_of_quality_one_is_kept():
    rng = np.random.default_rng(7)
    n = np.arange(1200, dtype=float)
    f = 0.05  # quality factor 1: fwhm = f, below the bound of 2 f
    y = (3.0 * np.exp(-math.pi * f * n) * np.cos(2 * math.pi * f * n)
         + 0.01 * rng.standard_normal(len(n)))
    setting = _setting(y)
    fit = setting.refine([f], [math.pi * f], None)
    np.testing.assert_allclose(fit.theta[0:2], [f, math.pi * f], rtol=0.05)
    assert _lines._failing(fit, setting, 4.0) == []
