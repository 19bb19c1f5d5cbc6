"""The parameterisation comparison and the whole automatic fit, before and after the
comparison shares its work between candidates, timed in one process (``python -m
monofit._bench.comparison_bench [--repeats N] [--seed N] [--no-fit] [SCENE ...]``).
Numbers only.

*Before* is :func:`monofit.inference.param_choice.compare_parameterisations` with
``share=False`` (a global search after a candidate's local look also runs Nelder-Mead from
the nested optimum again, all its starts, and every candidate makes its own model choice
and times every model's forward call); *after* the defaults (``share=True``). The two run
alternately, `repeats` times each, on the committed peaks of each scene with the
least-squares stream of a fit of ``--seed`` (default 1, as ``monofit bench``), after one
untimed warm-up of the forward model's kernels. Printed per scene: the median CPU seconds
(this process's, ``time.process_time``) and wall seconds of each, their ratio, whether the
two choose the same candidate and model with the same BIC of every row (to 1e-6), and the
load average, so that a loaded machine is seen; then the whole automatic fit
(:func:`monofit.inference.workflow.fit`, its posterior included) the same two ways.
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


def compare_once(scene, peaks, share: bool, seed: int = 1):
    """One comparison (`share` as in ``compare_parameterisations``) with the least-squares
    stream of a fit of `seed`: (comparison, CPU s, wall s)."""
    from ..inference.param_choice import compare_parameterisations

    lsq_seed = np.random.SeedSequence(seed).spawn(2)[0]
    cpu, wall = time.process_time(), time.perf_counter()
    compared = compare_parameterisations(scene, peaks, seed=lsq_seed, fast=True, share=share)
    return compared, time.process_time() - cpu, time.perf_counter() - wall


def fit_once(scene, peaks, share: bool, seed: int = 1):
    """One whole automatic fit of `seed` with the comparison `share`d or not: (outcome,
    CPU s, wall s)."""
    from ..inference import param_choice, workflow

    original = workflow.compare_parameterisations
    workflow.compare_parameterisations = functools.partial(
        param_choice.compare_parameterisations, share=share)
    try:
        cpu, wall = time.process_time(), time.perf_counter()
        outcome = workflow.fit(peaks, scene, seed=seed, progress=False)
        return outcome, time.process_time() - cpu, time.perf_counter() - wall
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


def _line(label, cpu_old, cpu_new, wall_old, wall_new) -> str:
    co, cn, wo, wn = (float(np.median(v)) for v in (cpu_old, cpu_new, wall_old, wall_new))
    return (f"  {label:11s} CPU before {co:6.2f} s, after {cn:6.2f} s, ratio {cn / co:.3f}; "
            f"wall before {wo:6.2f} s, after {wn:6.2f} s, ratio {wn / wo:.3f}")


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
        timings = {key: [] for key in ("cpu_old", "cpu_new", "wall_old", "wall_new")}
        verdicts = set()
        for _ in range(args.repeats):
            old, cpu, wall = compare_once(scene, peaks, False, args.seed)
            timings["cpu_old"].append(cpu)
            timings["wall_old"].append(wall)
            new, cpu, wall = compare_once(scene, peaks, True, args.seed)
            timings["cpu_new"].append(cpu)
            timings["wall_new"].append(wall)
            verdicts.add(_same(old, new))
        print(f"{name}: {', '.join(sorted(verdicts))}; {new.summary()}")
        print(_line("comparison", timings["cpu_old"], timings["cpu_new"], timings["wall_old"],
                    timings["wall_new"]))
        if args.no_fit:
            continue
        fits = {key: [] for key in timings}
        for _ in range(args.repeats):
            for share, tag in ((False, "old"), (True, "new")):
                _, cpu, wall = fit_once(scene, peaks, share, args.seed)
                fits[f"cpu_{tag}"].append(cpu)
                fits[f"wall_{tag}"].append(wall)
        print(_line("whole fit", fits["cpu_old"], fits["cpu_new"], fits["wall_old"],
                    fits["wall_new"]))
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
