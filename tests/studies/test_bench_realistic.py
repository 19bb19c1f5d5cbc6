"""The realistic-fit benchmark's *before* (monofit._bench.bench_realistic.before): inside it
the likelihood's lines are the old route's (NumPy average, one set at a time), the same to
rounding as after; outside, everything is restored, also after an error."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from monofit._bench import bench_realistic
from monofit.inference.likelihood import PeakLikelihood
from monofit.models import broadening


def test_before_is_the_old_route_and_is_restored():
    like = bench_realistic._likelihood("silica-isolated-spread")
    problem = like.problem
    rng = np.random.default_rng(3)
    u = np.clip(problem.start_u + 1e-3 * (problem.u_upper - problem.u_lower)
                * rng.standard_normal((3, problem.ndim)), problem.u_lower, problem.u_upper)
    method = PeakLikelihood._broadened
    after = like(u)
    with bench_realistic.before():
        assert broadening.COMPILED_AVERAGE is False
        assert PeakLikelihood._broadened is not method
        old = like(u)
    assert broadening.COMPILED_AVERAGE is True and PeakLikelihood._broadened is method
    assert np.all(np.isfinite(after))
    assert_allclose(after, old, rtol=1e-12, atol=1e-8)
    with pytest.raises(RuntimeError), bench_realistic.before():
        raise RuntimeError("inside")
    assert broadening.COMPILED_AVERAGE is True and PeakLikelihood._broadened is method
