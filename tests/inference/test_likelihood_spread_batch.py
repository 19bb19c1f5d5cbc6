"""A free stiffness spread: the broadened lines of a batch of parameter sets are found in
one call (`monofit.models.broadening.broadened_lines_of_sets`); each set's ln L and lines
are those of the set evaluated alone, and those of the per-set route
(`broadened_lines` on the set's own monolayer)."""
import dataclasses
import math

import numpy as np
from numpy.testing import assert_allclose

from helpers.fitcases import spread_case
from monofit.inference.likelihood import PeakLikelihood
from monofit.inference.params import build_problem
from monofit.models.broadening import broadened_lines


def test_a_batch_is_each_set_alone(tmp_path):
    scene, peaks = spread_case(tmp_path, np.random.default_rng(1))
    problem = build_problem(scene, peaks, "elastic-full")
    like = PeakLikelihood(problem, peaks)
    rng = np.random.default_rng(7)
    span = problem.u_upper - problem.u_lower
    u = problem.start_u + 0.01 * span * rng.standard_normal((5, problem.ndim))
    u = np.clip(u, problem.u_lower, problem.u_upper)
    batch = like(u)
    alone = np.array([like(u[i:i + 1])[0] for i in range(len(u))])
    assert np.all(np.isfinite(batch))
    assert_allclose(batch, alone, rtol=1e-10, atol=1e-8)

    # The lines of set 2 against broadened_lines on its own monolayer.
    values = problem.values(u)
    omega, _ = like._solve(u[2:3])
    lines = like._broadened({name: v[2:3] for name, v in values.items()}, omega)[0]
    springs = problem.springs({name: v[2:3] for name, v in values.items()})
    mono = dataclasses.replace(problem.monolayer_at(values, 2),
                               stiffness_spread=float(values["stiffness_spread"][2]),
                               **{name: float(v[0]) for name, v in springs.items()})
    f_pole = omega[0] / (2 * math.pi)
    have = np.isfinite(f_pole) & (f_pole.real > 0)
    k = np.broadcast_to(like.k_unique[:, None], f_pole.shape)[have]
    own = broadened_lines(mono, k, f_pole.real[have], problem.model, width_Hz=f_pole.imag[have])
    expected = np.where(np.isfinite(own), 2 * math.pi * own, omega[0][have])
    assert np.isfinite(own).sum() >= 3
    assert_allclose(lines[have], expected, rtol=1e-12)
