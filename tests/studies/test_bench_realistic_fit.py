"""The realistic-fit benchmark's instruments (monofit._bench.bench_realistic_fit): its step
timers see the calls they name and leave the functions as they were; its baseline takes the
solve set by set and solved twice, the same ln L."""
import numpy as np
from numpy.testing import assert_allclose

from monofit._bench.bench_realistic_fit import SCENE, STEPS, before, profiled
from monofit.formats.benchmarks import benchmark_files
from monofit.formats.peaks import read_peaks
from monofit.formats.scene import load_scene
from monofit.inference.likelihood import PeakLikelihood
from monofit.inference.params import build_problem


def _likelihood_and_points(n=3):
    scene_file, peaks_file = benchmark_files(SCENE)
    scene, peaks = load_scene(scene_file), read_peaks(peaks_file)
    problem = build_problem(scene, peaks, "elastic-longwave")
    like = PeakLikelihood(problem, peaks, walkoff_width_m=112e-6)
    rng = np.random.default_rng(2)
    span = problem.u_upper - problem.u_lower
    u = np.clip(problem.start_u + 1e-3 * span * rng.standard_normal((n, problem.ndim)),
                problem.u_lower, problem.u_upper)
    return like, u


def test_the_step_timers_count_the_calls_they_name_and_are_removed(monkeypatch):
    like, u = _likelihood_and_points()
    monkeypatch.setattr(PeakLikelihood, "follow_poles", True)     # the bench's --follow
    originals = {step: getattr(owner, name) for step, (owner, name) in STEPS.items()}
    totals = {}
    with profiled(totals):
        after = like(u)
        with before():
            baseline = like(u)
    # one likelihood call each; the followed poles only after, a second leaky solve before
    assert totals["likelihood calls (all)"][1] == 2
    assert totals["followed poles (no contour)"][1] == 1
    assert totals["group velocity (walk-off widths)"][1] == 2
    assert totals["broadened lines (stiffness spread)"][1] == 2
    # after: one batched solve; before: one solve per set and a second per set for v_g
    assert totals["leaky poles (count, roots, modes)"][1] == 1 + 2 * len(u)
    assert totals["count: contour walks (argument principle)"][1] >= 1 + 2 * len(u)
    assert all(seconds >= 0 for seconds, _ in totals.values())
    for step, (owner, name) in STEPS.items():
        assert getattr(owner, name) is originals[step], step
    assert_allclose(after, baseline, rtol=1e-10)
