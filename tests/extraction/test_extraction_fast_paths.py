"""The extraction's fast paths against the direct evaluations they replace: the model on the
sample grid by block powers (:func:`monofit.extraction._model.grid_model_jacobian`) against
:func:`~monofit.extraction._model.model_jacobian`, the decay basis by slices against the one by
masks, and the least squares on P + 1 rows (``_Reduced``) against the same least squares on
the samples themselves: each element by element, with the tolerance its rounding allows."""
import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import least_squares

from monofit.extraction import _model
from monofit.extraction._lines import _Plain, _Reduced

BACKGROUNDS = {"none": [], "constant": [0.3], "exponential": [0.1, 0.8, 0.004],
               "decay": [0.1, 0.8, 0.004], "thermal": [0.1, 0.5, 0.3, 0.05]}


def _theta(k, kind, gauss):
    lines = [value for j in range(k)
             for value in (0.013 + 0.071 * j, 0.002 + 0.003 * j, 0.9 - 0.2 * j, 0.1 + 0.15 * j)]
    spreads = [0.004 + 0.001 * i for i in range(len(gauss))]
    return np.array(lines + BACKGROUNDS[kind] + spreads)


@pytest.mark.parametrize("size", [16, 401, 4000])
@pytest.mark.parametrize("kind", list(BACKGROUNDS))
@pytest.mark.parametrize("k, gauss", [(0, ()), (1, ()), (3, ()), (3, (0, 2))])
def test_grid_model_is_the_direct_model(size, kind, k, gauss):
    theta = _theta(k, kind, gauss)
    n = np.arange(size, dtype=float)
    value, jac = _model.model_jacobian(n, theta, k, kind, gauss=gauss, pump=7.5)
    grid_value, grid_jac = _model.grid_model_jacobian(size, theta, k, kind, gauss=gauss,
                                                      pump=7.5)
    # Phases of up to 2 pi f n ~ 2e3 rad, each evaluation rounded on its own: 1e-12 of the
    # largest element of each column.
    assert_allclose(grid_value, value, rtol=0, atol=1e-12 * np.max(np.abs(value)))
    scale = np.maximum(np.max(np.abs(jac), axis=0), 1e-300)
    assert_allclose(grid_jac / scale, jac / scale, rtol=0, atol=1e-12)
    assert grid_jac.shape == (size, len(theta))
    only_value, none = _model.grid_model_jacobian(size, theta, k, kind, jacobian=False,
                                                  gauss=gauss, pump=7.5)
    assert none is None
    assert_allclose(only_value, grid_value, rtol=0, atol=0)


def test_line_powers_against_the_exponential_itself():
    size = 10_007  # not a square: the last block is partial
    f, g = np.array([0.0, 0.123456, 0.49]), np.array([0.0, 1e-4, 0.03])
    powers = _model.line_powers(size, f, g)
    n = np.arange(size)
    direct = np.exp(np.outer(-g, n)) * np.exp(2j * np.pi * np.outer(f, n))
    assert powers.shape == (3, size)
    assert_allclose(powers, direct, rtol=0, atol=1e-12)
    assert_allclose(powers[0], 1.0, rtol=0, atol=0)  # z = 1: every power exactly 1


@pytest.mark.parametrize("rate", [0.0, 1e-9, 1e-7, np.nextafter(1e-2 / 400, 0), 1e-4, 3e-3,
                                  0.5, -1e-6, -2e-3])
def test_grid_decay_basis_is_the_masked_one(rate):
    n = np.arange(2000, dtype=float)
    h, dh = _model.decay_basis(n, rate, derivative=True)
    grid_h, grid_dh = _model._grid_decay_basis(n, rate, derivative=True)
    assert_allclose(grid_h, h, rtol=1e-14, atol=0)
    assert_allclose(grid_dh, dh, rtol=0, atol=1e-14 * np.max(np.abs(dh)))


def _problem(seed=20261218):
    """Two damped lines and an exponential background in white noise, started off the
    optimum: (point, start, lower, upper)."""
    rng = np.random.default_rng(seed)
    size = 600
    truth = np.array([0.05, 0.004, 1.0, 0.3, 0.0712, 0.006, -0.4, 0.5, 0.2, 1.5, 0.01])
    y = _model.grid_model_jacobian(size, truth, 2, "decay", jacobian=False)[0]
    y = y + 0.05 * rng.standard_normal(size)
    start = truth * (1 + 0.02 * rng.standard_normal(truth.size))

    def point(theta):
        value, jac = _model.grid_model_jacobian(size, theta, 2, "decay")
        return value - y, jac

    lower = np.full(truth.size, -np.inf)
    upper = np.full(truth.size, np.inf)
    lower[[0, 4]], upper[[0, 4]] = 0.0, 0.5
    return point, start, lower, upper


def test_reduced_rows_carry_the_norm_gradient_and_geometry():
    point, start, _, _ = _problem()
    r, jac = point(start)
    reduced = _Reduced(point)
    c, triangle = reduced.residual(start), reduced.jacobian(start)
    assert c.shape == (len(start) + 1,) and triangle.shape == (len(start) + 1, len(start))
    assert_allclose(c @ c, r @ r, rtol=1e-13)
    assert_allclose(triangle.T @ c, jac.T @ r, rtol=1e-11, atol=1e-11 * np.abs(jac.T @ r).max())
    assert_allclose(triangle.T @ triangle, jac.T @ jac, rtol=1e-12,
                    atol=1e-12 * np.abs(jac.T @ jac).max())
    assert_allclose(np.linalg.norm(triangle, axis=0), np.linalg.norm(jac, axis=0), rtol=1e-13)
    bad = _Reduced(lambda theta: (np.full(5, np.inf), np.ones((5, 2))))
    assert np.all(np.isnan(bad.residual(np.zeros(2))))


@pytest.mark.parametrize("method", ["lm", "trf"])
def test_reduced_least_squares_takes_the_same_steps(method):
    point, start, lower, upper = _problem()
    results = []
    for problem in (_Plain(point), _Reduced(point)):
        kwargs = ({"bounds": (lower, upper), "tr_solver": "exact"} if method == "trf" else {})
        results.append(least_squares(problem.residual, start, jac=problem.jacobian,
                                     method=method, x_scale="jac", ftol=1e-10, xtol=1e-10,
                                     gtol=1e-10, max_nfev=400, **kwargs))
    plain, reduced = results
    assert plain.success and reduced.success
    assert reduced.nfev == plain.nfev  # the same path, not only the same end
    assert_allclose(reduced.x, plain.x, rtol=1e-9, atol=0)
    assert_allclose(2 * reduced.cost, 2 * plain.cost, rtol=1e-12)


def test_a_start_refined_twice_is_fitted_once(monkeypatch):
    from monofit.extraction import _lines

    rng = np.random.default_rng(7)
    size, dt = 400, 1e-9
    truth = np.array([0.05, 0.004, 1.0, 0.3, 0.2, 1.5, 0.01])
    signal = _model.grid_model_jacobian(size, truth, 1, "decay", jacobian=False)[0]
    signal = signal + 0.05 * rng.standard_normal(size)
    detection = _lines._detect(np.arange(size) * dt, signal, "exponential", None, None, None,
                               8, 0.01)
    setting = detection.setting
    calls = []
    counted = _lines.least_squares

    def counting(*args, **kwargs):
        calls.append(1)
        return counted(*args, **kwargs)

    monkeypatch.setattr(_lines, "least_squares", counting)
    first = setting.refine([0.0502], [0.0045], detection.rate0)
    made = len(calls)
    again = setting.refine([0.0502], [0.0045], detection.rate0)
    assert made >= 1 and len(calls) == made  # no least squares the second time
    assert_allclose(again.theta, first.theta, rtol=0, atol=0)
    assert again.rss == first.rss
    assert_allclose(again.jacobian, first.jacobian, rtol=0, atol=0)
    assert_allclose(again.residual, first.residual, rtol=0, atol=0)
    assert abs(first.theta[0] - truth[0]) < 1e-3  # the fit itself found the line
    other = setting.refine([0.0502], [0.0046], detection.rate0)  # another start: refitted
    assert len(calls) > made and other is not first
