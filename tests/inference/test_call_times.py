"""The single-call times of a fit (``timing_s.forward_call``, ``likelihood_batch_call``):
few likelihood calls, each at the optimum, single and batched."""
import numpy as np

from monofit.inference import workflow


class _CountingLikelihood:
    """Records the shape of every call; ln L = 0."""

    def __init__(self):
        self.shapes = []

    def __call__(self, u):
        self.shapes.append(np.shape(u))
        return np.zeros(len(u))


def test_the_call_times_take_three_calls_of_each_kind():
    likelihood = _CountingLikelihood()
    u = np.array([1.0, 2.0, 3.0])
    single, batch = workflow._call_times(likelihood, u, 16)
    assert likelihood.shapes == [(1, 3)] * 3 + [(16, 3)] * 3
    assert np.isfinite(single) and single >= 0
    assert np.isfinite(batch) and batch >= 0
