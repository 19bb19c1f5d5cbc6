"""The fitted form of the exponential background: d0 + d1 h(n; b), h = (1 - exp(-b n)) / (b N)."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from monofit.extraction import _model

N_SAMPLES = 500
n = np.arange(N_SAMPLES, dtype=float)


@pytest.mark.parametrize("rate", [0.0, 1e-7, 1e-6, 2e-5, 1e-3, 0.05, -1e-3])
def test_decay_form_is_the_exponential_form(rate):
    d0, d1 = 0.2, 1.5
    theta = np.array([0.05, 0.002, 1.0, 0.3, d0, d1, rate])
    value = _model.model(n, theta, 1, "decay")
    if rate == 0:  # the straight-line limit
        expected = _model.model(n, theta[:4], 1, "none") + d0 + d1 * n / N_SAMPLES
    else:
        c0, c1, b = _model.decay_to_exponential(d0, d1, rate, N_SAMPLES)
        assert_allclose(c0 + c1, d0, rtol=1e-9)
        expected = _model.model(n, np.array([*theta[:4], c0, c1, b]), 1, "exponential")
    # c0, c1 ~ d1 / (b N): at b = 1e-7 they are ~3e4, so the reference loses ~1e-11.
    assert_allclose(value, expected, rtol=0, atol=1e-8)


@pytest.mark.parametrize("rate", [0.0, 1e-7, 3e-5, 1.9e-5, 1e-3, -1e-3, 0.05])
def test_decay_jacobian_against_central_differences(rate):
    theta = np.array([0.05, 0.002, 1.0, 0.3, 0.2, 1.5, rate])
    _, jac = _model.model_jacobian(n, theta, 1, "decay")
    for column in (4, 5, 6):
        step = 1e-6 if column == 6 else 1e-5
        up, down = theta.copy(), theta.copy()
        up[column] += step
        down[column] -= step
        numeric = (_model.model(n, up, 1, "decay") - _model.model(n, down, 1, "decay")) / (2 * step)
        assert_allclose(jac[:, column], numeric, rtol=0, atol=1e-7 * np.max(np.abs(numeric)))


def test_decay_basis_series_meets_closed_form():
    # Either side of the switch |b n| = 1e-2 the two evaluations agree to ~1e-12.
    rate = np.nextafter(1e-2 / 400, 0)
    h, dh = _model.decay_basis(n, rate, derivative=True)
    x = rate * n
    closed = -np.expm1(-x) / (rate * N_SAMPLES)
    closed_dh = (n * np.exp(-x) - closed * N_SAMPLES) / (rate * N_SAMPLES)
    assert_allclose(h[1:], closed[1:], rtol=1e-11)
    assert_allclose(dh[50:], closed_dh[50:], rtol=1e-6)
