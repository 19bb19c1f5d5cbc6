"""The parameterisation comparison and the whole automatic fit, before and after the
comparison shares its work between candidates, timed in one process (``python -m
monofit._bench.comparison_bench [--repeats N] [--seed N] [--no-fit] [SCENE ...]``).
Numbers only.

Three variants of :func:`monofit.inference.param_choice.compare_parameterisations`, run
alternately, `repeats` times each: *before* (``share=False``: a global search after a
candidate's local look also runs Nelder-Mead from the nested optimum again, all its starts,
and every candidate makes its own model choice and times every model's forward call),
*shared* (``share=True, parallel=False``) and *after* (the defaults: shared, and the second
candidate searched in a second process), on the committed peaks of each scene with the
least-squares stream of a fit of ``--seed`` (default 1, as ``monofit bench``), after one
untimed warm-up of the forward model's kernels. Printed per scene: whether the variants
choose the same candidate and model with the same BIC on every row (to 1e-6); the median
CPU seconds of this process and of the second one, the critical path (this process's CPU
plus what the second process spends beyond this one's first search: the wall time on idle
cores), the wall seconds, and each one's ratio to *before*; the load average, so that a
loaded machine is seen. Then the whole automatic fit (:func:`monofit.inference.workflow.fit`,
its posterior included) the same three ways.
"""
from __future__ import annotations

import argparse
import functools
import os
import time

import numpy as np

__all__ = ["DEFAULT_SCENES", "compare_once", "fit_once", "main"]

#: The 1-2 parameter benchmark scenes the 10 s target is measured on by default.
DEFAULT_SCENES = ("polystyrene-on-aluminium", "silica-isolated", "silica-interacting")


def _inputs(name):
    from ..formats.benchmarks import benchmark_files
    from ..formats.peaks import read_peaks
    from ..formats.scene import load_scene

    scene_path, peaks_path = benchmark_files(name)
    return load_scene(scene_path), read_peaks(peaks_path)


class _Clock:
    """CPU seconds of this process and of its finished children, wall seconds, and the CPU
    seconds this process spent in the search of the first candidate (the one a second
    process overlaps), over a ``with`` block."""

    def __enter__(self):
        from ..inference import param_choice

        self._module, self._original = param_choice, param_choice._global_fit
        self.first_s = None

        def timed(*args, **kwargs):
            start = time.process_time()
            try:
                return self._original(*args, **kwargs)
            finally:
                if self.first_s is None:
                    self.first_s = time.process_time() - start

        param_choice._global_fit = timed
        self._times, self._wall = os.times(), time.perf_counter()
        return self

    def __exit__(self, *exc):
        self._module._global_fit = self._original
        end = os.times()
        self.wall_s = time.perf_counter() - self._wall
        self.own_s = (end.user - self._times.user) + (end.system - self._times.system)
        self.child_s = ((end.children_user - self._times.children_user)
                        + (end.children_system - self._times.children_system))
        return False

    @property
    def critical_s(self) -> float:
        """The CPU seconds on the longest path, the wall time on idle cores: this process's,
        plus what the second process spends beyond this one's first search (it waits for
        it there)."""
        return self.own_s + max(0.0, self.child_s - (self.first_s or 0.0))


def compare_once(scene, peaks, share: bool, seed: int = 1, parallel: bool = True):
    """One comparison (`share` and `parallel` as in ``compare_parameterisations``) with the
    least-squares stream of a fit of `seed`: (comparison, its :class:`_Clock`)."""
    from ..inference.param_choice import compare_parameterisations

    lsq_seed = np.random.SeedSequence(seed).spawn(2)[0]
    with _Clock() as clock:
        compared = compare_parameterisations(scene, peaks, seed=lsq_seed, fast=True,
                                             share=share, parallel=parallel)
    return compared, clock


def fit_once(scene, peaks, share: bool, seed: int = 1, parallel: bool = True):
    """One whole automatic fit of `seed` with the comparison `share`d or not: (outcome,
    its :class:`_Clock`)."""
    from ..inference import param_choice, workflow

    original = workflow.compare_parameterisations
    workflow.compare_parameterisations = functools.partial(
        param_choice.compare_parameterisations, share=share, parallel=parallel)
    try:
        with _Clock() as clock:
            outcome = workflow.fit(peaks, scene, seed=seed, progress=False)
        return outcome, clock
    finally:
        workflow.compare_parameterisations = original


def _same(old, new) -> str:
    """"same" when the two comparisons choose the same candidate and model and every row's
    BIC agrees to 1e-6 (relative), else what differs."""
    if old.chosen_candidate != new.chosen_candidate or old.chosen_fit.model != new.chosen_fit.model:
        return f"DIFFERENT choice: {old.summary()} / {new.summary()}"
    for a, b in zip(old.fits, new.fits):
        if a.ok != b.ok or (a.ok and not np.isclose(a.bic, b.bic, rtol=1e-6, atol=0.0)):
            return f"DIFFERENT BIC of {a.candidate.name}: {a.bic} / {b.bic}"
    return "same"


#: The variants timed: label, share, parallel.
VARIANTS = (("before", False, False), ("shared", True, False), ("after", True, True))


def _line(label, clocks) -> str:
    """One line of medians: CPU of this process, of the second process, the critical path
    (the wall time on idle cores), wall; each variant's ratio to *before*."""
    def median(variant, what):
        return float(np.median([getattr(c, what) for c in clocks[variant]]))

    base_cpu = median("before", "critical_s")
    base_wall = median("before", "wall_s")
    parts = []
    for variant, _, _ in VARIANTS:
        cpu, child, path = (median(variant, w) for w in ("own_s", "child_s", "critical_s"))
        wall = median(variant, "wall_s")
        parts.append(f"{variant}: CPU {cpu:.2f} s + second process {child:.2f} s, path "
                     f"{path:.2f} s ({path / base_cpu:.3f}), wall {wall:.2f} s "
                     f"({wall / base_wall:.3f})")
    return f"  {label}: " + "; ".join(parts)


def main(argv=None) -> None:
    from .bench_posterior import warm_up

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenes", nargs="*", default=list(DEFAULT_SCENES))
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--no-fit", action="store_true", help="time the comparison only")
    args = parser.parse_args(argv)
    warm_up(args.scenes)
    print(f"load average before: {os.getloadavg()[0]:.2f}, {os.cpu_count()} CPUs")
    for name in args.scenes:
        scene, peaks = _inputs(name)
        clocks = {variant: [] for variant, _, _ in VARIANTS}
        verdicts, results = set(), {}
        for _ in range(args.repeats):
            for variant, share, parallel in VARIANTS:
                results[variant], clock = compare_once(scene, peaks, share, args.seed,
                                                       parallel)
                clocks[variant].append(clock)
            verdicts.update(_same(results["before"], results[v]) for v in ("shared", "after"))
        print(f"{name}: {', '.join(sorted(verdicts))}; {results['after'].summary()}")
        print(_line("comparison", clocks))
        if args.no_fit:
            continue
        fits = {variant: [] for variant, _, _ in VARIANTS}
        for _ in range(args.repeats):
            for variant, share, parallel in VARIANTS:
                fits[variant].append(fit_once(scene, peaks, share, args.seed, parallel)[1])
        print(_line("whole fit", fits))
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
