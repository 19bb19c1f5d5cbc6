"""Warm starts of the forward call, cold against warm: ``python -m monofit._bench.bench_warm``.

Forward call: for each scene (its committed peaks' wavenumbers) a batch of
:data:`monofit._bench.bench_floor.N_SETS` parameter sets (the scene's springs times
log-normal factors of 5 %, seeded) is solved by :func:`monofit.models.solve_batch` after a
parameter step of each set (its springs times log-normal factors of ``step``: 1e-6, a
finite-difference Jacobian's step; 1e-2, a search step), cold and warm-started from the
branches before the step, with and without the count check. The best CPU time of each
(process time, at least 7 calls, interleaved so that each sees the same load: on a shared
machine CPU time is what other work disturbs least) over the batch's n_k x n_sets rows is
its cost per (k, set); the floor is :mod:`monofit._bench.bench_floor`'s (roots x
brentq's determinant evaluations per root x the cost of one). The largest relative
difference of the warm branches from the cold ones is printed beside (the refinement's
tolerance, 4 ulps on (omega / c_T k)^2, bounds it).

Whole least squares: :func:`monofit.inference.least_squares.least_squares` (its defaults,
the same seed) on a scene's committed peaks, in the same process, alternately: *before*
(every forward call cold and checked), *unchecked* (the search's trial points without the
count check, still cold) and *after* (the defaults, `PeakLikelihood.search`: the search's
trial points warm-started and unchecked); the best CPU time of each, the ratios, the
likelihood calls each made, and the largest difference of the optima (sampling space) and
of their ln L from *before*'s (the search is deterministic, but differences at the solver's
tolerance may steer Nelder-Mead into a few other calls, so the optima agree to the least
squares' own tolerance).

Numbers only: nothing here asserts a timing.
"""
from __future__ import annotations

import argparse
import math
import time

import numpy as np
import pandas as pd

from ..formats.benchmarks import benchmark_files
from ..formats.peaks import read_peaks
from ..formats.scene import load_scene
from ..inference.least_squares import least_squares
from ..inference.likelihood import PeakLikelihood
from ..inference.params import build_problem
from ..models import solve_batch
from .bench_floor import N_SETS, TARGET_US, floor_table

__all__ = ["LEAST_SQUARES_SETTINGS", "SCENES", "STEPS", "forward_warm_table",
           "least_squares_warm_table", "main"]

#: The benchmark scenes timed: isolated, interacting, and one on a film.
SCENES = ("silica-isolated", "silica-interacting", "polystyrene-on-aluminium-glass")
#: Relative parameter steps between the warm start and the solved sets.
STEPS = (1e-6, 1e-2)
_MIN_REPEATS = 7


def _interleaved_best(functions, repeats: int) -> list[float]:
    """Shortest CPU time (s) of each of `functions`, called in turn `repeats` times after one
    warm-up each."""
    for function in functions:
        function()
    best = [math.inf] * len(functions)
    for _ in range(repeats):
        for i, function in enumerate(functions):
            clock = time.process_time()
            function()
            best[i] = min(best[i], time.process_time() - clock)
    return best


def _springs(monolayer, rng, n_sets):
    """The monolayer's non-zero springs times log-normal factors of 5 % (as the floor's)."""
    names = [name for name in ("K_N", "K_S", "G_N", "G_S") if getattr(monolayer, name) > 0]
    return {name: getattr(monolayer, name) * np.exp(0.05 * rng.standard_normal(n_sets))
            for name in names}


def _scene(name):
    scene_file, peaks_file = benchmark_files(name)
    return scene_file, peaks_file, load_scene(scene_file), read_peaks(peaks_file)


def forward_warm_table(scenes=SCENES, model: str = "elastic-full", *, steps=STEPS,
                       repeats: int = _MIN_REPEATS, seed: int = 1) -> pd.DataFrame:
    """One row per (scene, step): cost per (k, set) cold and warm, checked and not, the
    floor, the ratios, and the warm answer's largest relative difference from the cold."""
    rows = []
    for name in scenes:
        scene_file, peaks_file, scene, peaks = _scene(name)
        mono = scene.monolayer
        k = np.unique(peaks.k_rad_per_m)
        floor = floor_table([scene_file], peaks_file.parent, models=(model,), repeats=3,
                            seed=seed)
        floor_us = float(floor["floor_us"].iloc[0])
        rng = np.random.default_rng(seed)
        before = _springs(mono, rng, N_SETS)
        guess = solve_batch(mono, k, model, before)
        n_rows = k.size * N_SETS
        for step in steps:
            after = {n: v * np.exp(step * rng.standard_normal(v.size)) for n, v in before.items()}
            cold = solve_batch(mono, k, model, after)
            warm = solve_batch(mono, k, model, after, warm_start=guess)
            same = bool(np.array_equal(np.isnan(cold), np.isnan(warm)))
            with np.errstate(invalid="ignore"):
                difference = float(np.nanmax(np.abs(warm - cold) / cold))
            times = _interleaved_best((
                lambda: solve_batch(mono, k, model, after),
                lambda: solve_batch(mono, k, model, after, warm_start=guess),
                lambda: solve_batch(mono, k, model, after, verify=False),
                lambda: solve_batch(mono, k, model, after, verify=False, warm_start=guess),
            ), max(repeats, _MIN_REPEATS))
            cold_c, warm_c, cold_u, warm_u = (1e6 * t / n_rows for t in times)
            rows.append({
                "scene": name, "model": model, "n_k": int(k.size), "n_sets": N_SETS,
                "step": step,
                "us_cold_checked": cold_c, "us_warm_checked": warm_c,
                "us_cold_unchecked": cold_u, "us_warm_unchecked": warm_u,
                "floor_us": floor_us,
                "cold_over_warm_checked": cold_c / warm_c,
                "cold_over_warm_unchecked": cold_u / warm_u,
                "warm_checked_over_floor": warm_c / floor_us,
                "warm_checked_over_target": warm_c / TARGET_US,
                "same_branches": same, "max_rel_difference": difference,
            })
    return pd.DataFrame(rows)


#: The least squares timed: (label, warm starts in the search, search mode on).
LEAST_SQUARES_SETTINGS = (("before", False, False), ("unchecked", False, True),
                          ("after", True, True))


def _plain(function, *args, **kwargs):
    """A search as before: every call cold and checked."""
    return function(*args, **kwargs)


def least_squares_warm_table(scenes=("silica-isolated", "silica-interacting"),
                             model: str = "elastic-full", *, repeats: int = 2,
                             seed: int = 0) -> pd.DataFrame:
    """One row per scene: one whole least-squares fit *before* (every forward call cold and
    checked), *unchecked* (the search's trial points without the count check, cold) and
    *after* (the defaults: the search's trial points warm-started and unchecked), best CPU
    time of `repeats` each, alternately; the ratios, the likelihood calls and how far the
    optima of the others are from *before*'s."""
    rows = []
    for name in scenes:
        _, _, scene, peaks = _scene(name)
        problem = build_problem(scene, peaks, model)
        best = {label: math.inf for label, _, _ in LEAST_SQUARES_SETTINGS}
        result, calls = {}, {}
        for _ in range(repeats):
            for label, warm, search in LEAST_SQUARES_SETTINGS:
                likelihood = PeakLikelihood(problem, peaks, visibility=scene.visibility)
                likelihood.warm_start = warm
                if not search:
                    likelihood.search = _plain
                clock = time.process_time()
                result[label] = least_squares(likelihood, np.random.default_rng(seed))
                best[label] = min(best[label], time.process_time() - clock)
                calls[label] = likelihood.n_calls
        row = {"scene": name, "model": model, "n_peaks": len(peaks),
               "n_free": int(problem.start_u.size)}
        for label, _, _ in LEAST_SQUARES_SETTINGS:
            row[f"{label}_s"] = best[label]
        for label in ("unchecked", "after"):
            row[f"before_over_{label}"] = best["before"] / best[label]
        for label, _, _ in LEAST_SQUARES_SETTINGS:
            row[f"calls_{label}"] = calls[label]
        for label in ("unchecked", "after"):
            row[f"max_u_difference_{label}"] = float(
                np.max(np.abs(result[label].u - result["before"].u)))
            row[f"log_likelihood_difference_{label}"] = float(
                result[label].log_likelihood - result["before"].log_likelihood)
        rows.append(row)
    return pd.DataFrame(rows)


def _markdown(table: pd.DataFrame) -> str:
    lines = ["| " + " | ".join(table.columns) + " |", "|" + " --- |" * len(table.columns)]
    for _, row in table.iterrows():
        lines.append("| " + " | ".join(f"{v:.3g}" if isinstance(v, float) else str(v)
                                       for v in row) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m monofit._bench.bench_warm",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--forward-only", action="store_true",
                        help="skip the whole least-squares fits")
    parser.add_argument("--repeats", type=int, default=_MIN_REPEATS)
    args = parser.parse_args(argv)
    print("# Forward call: cost per (k, parameter set), cold against warm (us)\n")
    print(_markdown(forward_warm_table(repeats=args.repeats)))
    if not args.forward_only:
        print("\n# One whole least-squares fit: before, warm, after (CPU s)\n")
        print(_markdown(least_squares_warm_table()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
