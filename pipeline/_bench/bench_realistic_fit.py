"""A realistic fit with four to five free parameters, profiled by step, before against after
the batched substrates (with ``--follow`` also the followed poles):
``python -m monofit._bench.bench_realistic_fit [--case auto|stiffness] [--after-only]
[--follow] [--max-steps N]``.

The case. `silica-substrate-off-nominal` (16 lab-trace peaks with measured widths; lossy
contacts, loss factor 0.03, stiffness spread 0.07; a substrate 0.5 % faster than the
nominal speeds of its priors): both substrate speeds, the stiffness spread and the springs
free. ``auto`` is the whole automatic fit (the parameterisation comparison of adhesion,
4 free parameters: w, s_K, c_L, c_T, against stiffness, 5: K_N, K_S, s_K, c_L, c_T, each
with its least squares and its importance evidence, then the chosen one's posterior);
``stiffness`` forces the 5-parameter candidate (its least squares and importance posterior).

What changed (the *after*). With lossy contacts and measured widths every wavenumber is
solved leaky and every branch is a pole of the leaky solve (`monofit.models.leaky`).

* Batched substrates: with the substrate's speeds free each parameter set has its own
  half-space, and every batch (the least squares' population search, the Laplace Hessian,
  the importance draws) was solved one set at a time, paying the leaky solve's Python
  passes per set. Now one `monofit.models.solve_batch_substrates` call solves the batch,
  each row on its own half-space (the same arrays bit for bit).
* Followed poles (``--follow``; off by default, `PeakLikelihood.follow_poles`): the
  walk-off width needs each branch's group velocity, a forward difference over
  k (1 + 1e-5), which is a second leaky solve (contours, count, modes). With it each pole
  is followed from its root at k by the secant iteration alone
  (`monofit.models.follow_batch`), the second solve made only where a continuation is in
  doubt (ln L equal to 1e-10 relative, not bit for bit: the whole fit moves with it).

*Before* is the same process with both switched off (`before`); the compiled kernels take
each row's (c_T / c_L)^2 in both. ``--max-steps N`` caps emcee where the fit falls back to
it (the 5-parameter posterior does): the cost per step, not a converged chain.

Two tables, each before and after in one process (CPU time of this process: on a shared
machine what other work disturbs least; wall time beside it):

* the profile: the CPU seconds spent inside each step (inclusive; nested steps are inside
  their parents): the comparison, the least squares, the importance posterior, the
  likelihood, and within it the leaky poles (contour walks = the count, Newton, modes), the
  followed poles, the group velocity and the broadened lines;
* the results: every free and derived parameter's median and 95 % interval before and
  after, their difference in posterior standard deviations, and the least-squares optimum's
  relative difference.

Numbers only: nothing here asserts a timing.
"""
from __future__ import annotations

import argparse
import contextlib
import functools
import math
import tempfile
import time

import pandas as pd

from ..formats.benchmarks import benchmark_files
from ..inference import likelihood as likelihood_module
from ..inference import param_choice, scene_fit, workflow
from ..models import dispersion, leaky

__all__ = ["CASES", "SCENE", "STEPS", "before", "fit_profile", "following", "main", "profiled"]

#: The benchmark scene of the case.
SCENE = "silica-substrate-off-nominal"
#: Case -> the fit's parameterisation (None: the scene's, ``auto``).
CASES = {"auto": None, "stiffness": "stiffness"}
#: The 60 s target of a 5-6 parameter realistic fit (two idle cores).
TARGET_S = 60.0

#: Step -> (object, attribute) whose calls are timed.
STEPS = {
    "parameterisation comparison": (workflow, "compare_parameterisations"),
    "least squares (each candidate)": (scene_fit, "least_squares"),
    "importance posterior (evidence and posterior)": (param_choice, "importance_posterior"),
    "importance posterior (after the comparison)": (workflow, "importance_posterior"),
    "emcee": (workflow, "sample_posterior"),
    "grid": (param_choice, "grid_posterior"),
    "likelihood calls (all)": (likelihood_module.PeakLikelihood, "terms"),
    "leaky poles (count, roots, modes)": (leaky, "leaky_poles"),
    "count: contour walks (argument principle)": (leaky, "_region_moments"),
    "followed poles (no contour)": (dispersion, "followed_poles"),
    "group velocity (walk-off widths)": (likelihood_module.PeakLikelihood, "_group_velocity"),
    "broadened lines (stiffness spread)": (likelihood_module.PeakLikelihood, "_broadened"),
}


@contextlib.contextmanager
def before():
    """Inside: every parameter set solved alone, and the group velocity's second solve a
    solve (the code before the batched substrates and the followed poles)."""
    cls = likelihood_module.PeakLikelihood
    solve_substrates, followed = cls._solve_substrates, cls._followed
    cls._solve_substrates = lambda self, u, shift=0.0: None
    cls._followed = lambda self, u, omega, h: None
    try:
        yield
    finally:
        cls._solve_substrates, cls._followed = solve_substrates, followed


@contextlib.contextmanager
def following():
    """Inside: the walk-off's second solve followed from the first's poles
    (`PeakLikelihood.follow_poles`, off by default)."""
    cls = likelihood_module.PeakLikelihood
    follow = cls.follow_poles
    cls.follow_poles = True
    try:
        yield
    finally:
        cls.follow_poles = follow


@contextlib.contextmanager
def profiled(totals: dict):
    """Inside: the CPU seconds of every call of each of :data:`STEPS` added to `totals`
    (outermost calls only, so that a recursive step is not counted twice), and its calls."""
    saved = []
    for step, (owner, name) in STEPS.items():
        original = getattr(owner, name)
        saved.append((owner, name, original))
        totals.setdefault(step, [0.0, 0])
        setattr(owner, name, _timed(original, totals[step], isinstance(owner, type)))
    try:
        yield totals
    finally:
        for owner, name, original in reversed(saved):
            setattr(owner, name, original)


def _timed(function, total: list, method: bool):
    depth = [0]

    @functools.wraps(function)
    def timed(*args, **kwargs):
        depth[0] += 1
        clock = time.process_time()
        try:
            return function(*args, **kwargs)
        finally:
            depth[0] -= 1
            if depth[0] == 0:
                total[0] += time.process_time() - clock
                total[1] += 1

    return timed


def fit_profile(case: str = "auto", seed: int = 1,
                max_steps: int | None = None) -> tuple[dict, dict]:
    """The whole fit of :data:`SCENE` in `case` (:data:`CASES`), profiled: (result.json's
    content with ``cpu_s`` and ``wall_s`` added, step -> [CPU s, calls]). `max_steps` caps
    emcee where the fit falls back to it (the cost per step, not a converged chain)."""
    scene_file, peaks_file = benchmark_files(SCENE)
    totals: dict = {}
    options = {} if CASES[case] is None else {"parameterisation": CASES[case]}
    if max_steps is not None:
        options["max_steps"] = max_steps
    with profiled(totals), tempfile.TemporaryDirectory(prefix="monofit-bench-") as out:
        cpu, wall = time.process_time(), time.perf_counter()
        result = dict(workflow.run_fit(peaks_file, scene_file, out, seed=seed,
                                       **options).result)
        result["cpu_s"] = time.process_time() - cpu
        result["wall_s"] = time.perf_counter() - wall
    return result, totals


def _profile_table(runs: dict) -> pd.DataFrame:
    rows = []
    labels = list(runs)
    whole = {label: runs[label][0]["cpu_s"] for label in labels}
    rows.append({"step": "whole fit (CPU)", **{f"{label}_cpu_s": whole[label]
                                                for label in labels}})
    rows.append({"step": "whole fit (wall)", **{f"{label}_cpu_s": runs[label][0]["wall_s"]
                                                 for label in labels}})
    for step in STEPS:
        row = {"step": step}
        for label in labels:
            seconds, calls = runs[label][1][step]
            row[f"{label}_cpu_s"] = seconds
            row[f"{label}_calls"] = calls
            row[f"{label}_share"] = seconds / whole[label] if whole[label] else math.nan
        rows.append(row)
    table = pd.DataFrame(rows)
    if "before" in runs and "after" in runs:
        table["ratio"] = table["before_cpu_s"] / table["after_cpu_s"]
    return table


def _results_table(old: dict, new: dict) -> pd.DataFrame:
    rows = []
    for parameter, b in new["parameters"].items():
        a = old["parameters"].get(parameter, {})
        if "median" not in a or "median" not in b:
            continue
        sd = 0.5 * (b["q84"] - b["q16"])
        row = {"parameter": parameter, "lsq_rel_diff": (b["lsq"] - a["lsq"]) / a["lsq"]}
        for key in ("median", "q02.5", "q97.5"):
            row[f"{key}_before"], row[f"{key}_after"] = a[key], b[key]
            row[f"{key}_shift_sd"] = (b[key] - a[key]) / sd if sd else math.nan
        rows.append(row)
    return pd.DataFrame(rows)


def _summary(label: str, result: dict) -> str:
    free = [name for name, entry in result["parameters"].items() if not entry.get("derived")]
    chosen = result.get("parameterisation")
    method = result["diagnostics"].get("method")
    steps = result["diagnostics"].get("n_steps")
    evaluations = result["diagnostics"].get("n_likelihood_evaluations")
    return (f"{label}: {len(free)} free parameters ({', '.join(free)}), parameterisation "
            f"{chosen}, posterior {method} ({evaluations} evaluations, {steps} steps); CPU "
            f"{result['cpu_s']:.1f} s, wall {result['wall_s']:.1f} s (target {TARGET_S:g} s)")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", choices=sorted(CASES), default="auto")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--after-only", action="store_true",
                        help="only the fit of the committed code, no baseline")
    parser.add_argument("--before-only", action="store_true",
                        help="only the baseline (to run beside --after-only)")
    parser.add_argument("--follow", action="store_true",
                        help="after: also the followed poles (PeakLikelihood.follow_poles)")
    parser.add_argument("--max-steps", type=int, default=None,
                        help="cap emcee's steps where the fit falls back to it")
    args = parser.parse_args(argv)
    runs = {}
    if not args.after_only:
        with before():
            runs["before"] = fit_profile(args.case, args.seed, args.max_steps)
    if not args.before_only:
        with following() if args.follow else contextlib.nullcontext():
            runs["after"] = fit_profile(args.case, args.seed, args.max_steps)
    with pd.option_context("display.width", 200, "display.max_columns", 30,
                           "display.float_format", "{:.4g}".format):
        for label, (result, _) in runs.items():
            print(_summary(label, result))
        print(_profile_table(runs).to_string(index=False))
        if "before" in runs and "after" in runs:
            print(_results_table(runs["before"][0], runs["after"][0]).to_string(index=False))
        for label, (result, _) in runs.items():   # every digit, to compare runs
            for name, entry in result["parameters"].items():
                print(label, name, *(f"{key} {entry[key]!r}" for key in
                                     ("lsq", "median", "q02.5", "q16", "q84", "q97.5")))


if __name__ == "__main__":
    main()
