"""The batched forward call against a floor: cost per (wavenumber, parameter set).

For a scene (its committed peaks' wavenumbers) and an elastic model of the ladder, a batch
of :data:`N_SETS` parameter sets (the scene's springs times log-normal factors of 5 %,
seeded) is solved in one :func:`monofit.models.solve_batch` call, with and without the
Wittrick-Williams count check; its best time (of at least 7, the three timed calls
interleaved so that each sees the same load) over the batch's n_k x n_sets rows is the
*cost per (k, set)*.

The floor is what any root finder on the paper's determinant must pay for those roots,
with perfect brackets and nothing else:

    floor = (roots per (k, set)) x (determinant evaluations per root) x (cost of one),

* roots per (k, set): the branches the call returns, averaged over the batch;
* determinant evaluations per root: ``scipy.optimize.brentq`` on det D(omega) (Eq. DRdet,
  :func:`monofit.models.elastic.dynamic_stiffness`) to the solver's own relative
  tolerance (4 ulps), bracketed by the midpoints between consecutive roots of the first
  set (each bracket holds one simple root), its function calls averaged over the roots, plus
  the two bracket ends;
* cost of one: a vectorised evaluation of det D at every k of the scene and 64 frequencies
  each, per (k, frequency).

The floor ignores the brackets (the poles and the secular data that give them), the mode
shapes and the count check: a compiled end-to-end kernel could approach it, not beat it.
Numbers only: nothing here asserts a timing.
"""
from __future__ import annotations

import math
import time
from itertools import pairwise
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.optimize import brentq

from ..formats.peaks import read_peaks
from ..formats.scene import load_scene
from ..models import solve_batch
from ..models.elastic import dynamic_stiffness
from ..models.names import LADDER
from ..models.spheres import sphere_block

__all__ = ["N_SETS", "TARGET_US", "floor_markdown", "floor_table", "run_floor_bench"]

#: Parameter sets of the batched call.
N_SETS = 16
#: The target cost per (k, set) with the count check (us).
TARGET_US = 5.0
#: Frequencies per k of the vectorised determinant whose cost is timed.
_N_OMEGA = 64
_RTOL = 4 * np.finfo(float).eps
#: Fewest timed calls of each (shortest of them kept).
_MIN_REPEATS = 7


def _interleaved_best(functions, repeats: int) -> list[float]:
    """Shortest wall time (s) of each of `functions`, called in turn `repeats` times after
    one warm-up each: on a loaded machine each sees the same spells of load."""
    for function in functions:
        function()
    best = [math.inf] * len(functions)
    for _ in range(repeats):
        for i, function in enumerate(functions):
            clock = time.perf_counter()
            function()
            best[i] = min(best[i], time.perf_counter() - clock)
    return best


def _springs(monolayer, rng, n_sets):
    names = [name for name in ("K_N", "K_S", "G_N", "G_S") if getattr(monolayer, name) > 0]
    return {name: getattr(monolayer, name) * np.exp(0.05 * rng.standard_normal(n_sets))
            for name in names}


def _evaluations_per_root(monolayer, k, lattice, omega_rows, c_T) -> float:
    """Mean determinant evaluations brentq needs per root (module docstring)."""
    calls, roots = 0, 0
    for i, row in enumerate(omega_rows):
        found = np.sort(row[np.isfinite(row)])
        if found.size == 0:
            continue
        block = sphere_block(monolayer, k[i:i + 1], lattice)

        def det(omega, i=i, block=block):
            return float(np.linalg.det(dynamic_stiffness(monolayer, k[i:i + 1],
                                                         np.array([omega]), block))[0])

        top = c_T * k[i] * (1 - 1e-9)
        edges = np.concatenate([[1e-6 * found[0]], 0.5 * (found[1:] + found[:-1]), [top]])
        for a, b in pairwise(edges):
            fa, fb = det(a), det(b)
            if not (np.isfinite(fa) and np.isfinite(fb)) or fa * fb > 0:
                continue          # a double root or a root on the line: not a simple bracket
            _, info = brentq(det, a, b, rtol=_RTOL, xtol=1e-300, full_output=True)
            calls += info.function_calls + 2
            roots += 1
    return calls / roots if roots else math.nan


def floor_table(scene_paths, peaks_dir, models=("elastic-full", "elastic-longwave",
                                                "vertical"), *, repeats: int = 5,
                seed: int = 1) -> pd.DataFrame:
    """One row per (scene, model): cost per (k, set) with and without the count check, the
    floor and its parts, the ratios (module docstring)."""
    rows = []
    for path in scene_paths:
        scene = load_scene(path)
        peaks = read_peaks(Path(peaks_dir) / f"{scene.slug}.csv")
        k = np.unique(peaks.k_rad_per_m)
        mono = scene.monolayer
        c_T = mono.substrate.c_T
        springs = _springs(mono, np.random.default_rng(seed), N_SETS)
        for model in models:
            lattice = LADDER[model][1]
            rows_per_call = k.size * N_SETS
            kk = np.repeat(k, _N_OMEGA)
            probe = (c_T * kk * np.tile(np.linspace(0.02, 0.98, _N_OMEGA), k.size))
            block = sphere_block(mono, kk, lattice)
            checked, unchecked, determinant = _interleaved_best((
                lambda: solve_batch(mono, k, model, springs),
                lambda: solve_batch(mono, k, model, springs, verify=False),
                lambda: np.linalg.det(dynamic_stiffness(mono, kk, probe, block)),
            ), max(repeats, _MIN_REPEATS))
            one = determinant / kk.size
            omega = solve_batch(mono, k, model, springs)
            roots = float(np.mean(np.sum(np.isfinite(omega), axis=-1)))
            per_root = _evaluations_per_root(mono, k, lattice, omega[0], c_T)
            floor = roots * per_root * one
            rows.append({
                "scene": scene.name, "model": model, "n_k": int(k.size), "n_sets": N_SETS,
                "us_per_k_set_checked": 1e6 * checked / rows_per_call,
                "us_per_k_set_unchecked": 1e6 * unchecked / rows_per_call,
                "roots_per_k_set": roots,
                "evaluations_per_root": per_root,
                "us_per_determinant": 1e6 * one,
                "floor_us": 1e6 * floor,
                "checked_over_floor": checked / rows_per_call / floor,
                "unchecked_over_floor": unchecked / rows_per_call / floor,
                "checked_over_target": 1e6 * checked / rows_per_call / TARGET_US,
            })
    return pd.DataFrame(rows)


def floor_markdown(table: pd.DataFrame) -> str:
    """The table as Markdown, times in us to 3 significant digits."""
    columns = ["scene", "model", "n_k", "us_per_k_set_checked", "us_per_k_set_unchecked",
               "roots_per_k_set", "evaluations_per_root", "us_per_determinant", "floor_us",
               "checked_over_floor", "unchecked_over_floor", "checked_over_target"]
    lines = ["| " + " | ".join(columns) + " |", "|" + " --- |" * len(columns)]
    for _, row in table[columns].iterrows():
        cells = [f"{value:.3g}" if isinstance(value, float) else str(value) for value in row]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def run_floor_bench(scene_paths, peaks_dir, out_dir, *, repeats: int = 5,
                    seed: int = 1) -> pd.DataFrame:
    """Write out_dir/forward_floor.csv and forward_floor.md; return the table."""
    from ..formats.files import write_text

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    table = floor_table(scene_paths, peaks_dir, repeats=repeats, seed=seed)
    write_text(out_dir / "forward_floor.csv", table.to_csv(index=False))
    write_text(out_dir / "forward_floor.md",
               "# Forward model: cost per (wavenumber, parameter set) against its floor\n\n"
               f"One batched call of {N_SETS} parameter sets at each scene's measured "
               "wavenumbers, with and without the count check; the floor is roots x "
               "determinant evaluations per root (brentq to 4 ulps) x the cost of one "
               f"vectorised determinant evaluation; the target is {TARGET_US:g} us "
               "with the check (monofit._bench.bench_floor).\n\n" + floor_markdown(table)
               + "\n")
    return table
