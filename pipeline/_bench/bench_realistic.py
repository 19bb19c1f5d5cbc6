"""Fits of the realistic scenes, before against after the compiled, batched broadened
lines: ``python -m monofit._bench.bench_realistic [SCENE ...] [--lines-only]``.

What changed. A free stiffness spread makes every likelihood call find each branch's line
on the ensemble-averaged response (`monofit.models.broadening`): windows of 41 frequencies,
about five per line, each an average over 24 nodes. *Before*: the average by NumPy
(`models.ensemble.isolated_average`, complex divisions, five amplitudes of which three are
used) and one `broadened_lines` call per parameter set. *After*: the average by a compiled
kernel (one real division per node and frequency, `models._ensemble_kernels`) and every
set of a batch in one `broadened_lines_of_sets` call, so that a batch of the importance
sampler or a Jacobian pays the Python passes once. The same windows, the same lines to
rounding.

Two tables, each before and after in one process (CPU time: on a shared machine what other
work disturbs least; the likelihood calls interleaved so that both see the same load):

* lines: the likelihood of a scene's committed peaks at a batch of :data:`N_SETS`
  parameter sets about its least-squares start (single sets too: a Nelder-Mead step), the
  best of :data:`REPEATS` calls each; the largest difference of ln L between the two.
* fit: the whole automatic fit (:func:`monofit.inference.workflow.run_fit`, seed 1), once
  each, its stage times and every free parameter's median and 95 % interval, before and
  after, and the difference of the medians in units of the posterior's Monte Carlo error
  of a median, sqrt(pi / 2) sd / sqrt(ESS).

Numbers only: nothing here asserts a timing.
"""
from __future__ import annotations

import argparse
import contextlib
import dataclasses
import math
import tempfile
import time

import numpy as np
import pandas as pd

from ..formats.benchmarks import benchmark_files
from ..formats.peaks import read_peaks
from ..formats.scene import load_scene
from ..inference.likelihood import PeakLikelihood
from ..inference.params import build_problem
from ..models import broadening
from ..models.broadening import broadened_lines

__all__ = ["N_SETS", "REPEATS", "SCENES", "before", "fit_table", "lines_table", "main"]

#: The realistic scenes with a free stiffness spread.
SCENES = ("silica-isolated-spread", "silica-substrate-off-nominal")
#: Parameter sets of a batch (the importance sampler's batches are 512).
N_SETS = 64
REPEATS = 5


def _broadened_one_set_at_a_time(self, values, omega):
    """`PeakLikelihood._broadened` as it was: one `broadened_lines` call per set."""
    springs = self.problem.springs(values)
    spread = np.broadcast_to(np.asarray(values["stiffness_spread"], float), omega.shape[:1])
    out = omega.astype(complex)
    k = np.broadcast_to(self.k_unique[:, None], omega.shape[1:])
    for i in range(omega.shape[0]):
        f_pole = out[i] / (2.0 * math.pi)
        have = np.isfinite(f_pole) & (f_pole.real > 0)
        if spread[i] == 0 or not have.any():
            continue
        mono = dataclasses.replace(
            self.problem.monolayer_at(values, i), stiffness_spread=float(spread[i]),
            **{name: float(value[i]) for name, value in springs.items()})
        lines = broadened_lines(mono, k[have], f_pole.real[have], self.problem.model,
                                width_Hz=f_pole.imag[have])
        found = np.isfinite(lines)
        rows = tuple(index[found] for index in np.nonzero(have))
        out[i][rows] = 2.0 * math.pi * lines[found]
    return out


@contextlib.contextmanager
def before():
    """Inside: the broadened lines as before (NumPy average, one call per set)."""
    compiled, method = broadening.COMPILED_AVERAGE, PeakLikelihood._broadened
    broadening.COMPILED_AVERAGE = False
    PeakLikelihood._broadened = _broadened_one_set_at_a_time
    try:
        yield
    finally:
        broadening.COMPILED_AVERAGE = compiled
        PeakLikelihood._broadened = method


def _likelihood(name):
    scene_file, peaks_file = benchmark_files(name)
    scene, peaks = load_scene(scene_file), read_peaks(peaks_file)
    # The model the automatic fits of these scenes choose.
    problem = build_problem(scene, peaks, "elastic-longwave")
    return PeakLikelihood(problem, peaks)


def lines_table(scenes=SCENES, n_sets: int = N_SETS, repeats: int = REPEATS) -> pd.DataFrame:
    """CPU seconds per parameter set of the likelihood before and after, in batches of
    `n_sets` and of one (module docstring)."""
    rows = []
    for name in scenes:
        like = _likelihood(name)
        problem = like.problem
        rng = np.random.default_rng(5)
        span = problem.u_upper - problem.u_lower
        u = np.clip(problem.start_u + 1e-3 * span * rng.standard_normal((n_sets, problem.ndim)),
                    problem.u_lower, problem.u_upper)
        for batch in (n_sets, 1):
            points = u[:batch]
            best = {"before": math.inf, "after": math.inf}
            values = {}
            for _ in range(repeats):
                for label in ("before", "after"):
                    with before() if label == "before" else contextlib.nullcontext():
                        clock = time.process_time()
                        values[label] = like(points)
                        best[label] = min(best[label], time.process_time() - clock)
            diff = np.max(np.abs(values["after"] - values["before"]))
            rows.append({"scene": name, "sets_per_call": batch,
                         "before_ms_per_set": 1e3 * best["before"] / batch,
                         "after_ms_per_set": 1e3 * best["after"] / batch,
                         "ratio": best["before"] / best["after"],
                         "max_abs_diff_lnL": float(diff)})
    return pd.DataFrame(rows)


def _fit(name, seed):
    from ..inference.workflow import run_fit

    scene_file, peaks_file = benchmark_files(name)
    cpu = time.process_time()
    with tempfile.TemporaryDirectory(prefix="monofit-bench-") as out:
        result = dict(run_fit(peaks_file, scene_file, out, seed=seed).result)
    result["cpu_s"] = time.process_time() - cpu
    return result


def fit_table(scenes=SCENES, seed: int = 1) -> pd.DataFrame:
    """The whole automatic fit before and after (module docstring), one row per (scene,
    parameter)."""
    rows = []
    for name in scenes:
        with before():
            old = _fit(name, seed)
        new = _fit(name, seed)
        ess = min(_ess(old), _ess(new))
        for parameter, a in old["parameters"].items():
            b = new["parameters"].get(parameter, {})
            if "median" not in a or "median" not in b:
                continue
            sd = 0.5 * (a["q84"] - a["q16"])
            mc = math.sqrt(math.pi / 2) * sd / math.sqrt(ess) if ess else math.nan
            rows.append({
                "scene": name, "parameter": parameter,
                "median_before": a["median"], "median_after": b["median"],
                "q02.5_before": a["q02.5"], "q02.5_after": b["q02.5"],
                "q97.5_before": a["q97.5"], "q97.5_after": b["q97.5"],
                "shift_in_mc_errors": (b["median"] - a["median"]) / mc if mc else math.nan,
                "method_before": old["diagnostics"].get("method"),
                "method_after": new["diagnostics"].get("method"),
                "cpu_s_before": old["cpu_s"], "cpu_s_after": new["cpu_s"],
                "wall_s_before": old["timing_s"]["total"],
                "wall_s_after": new["timing_s"]["total"],
                "comparison_s_before": old["timing_s"].get("parameterisation_comparison"),
                "comparison_s_after": new["timing_s"].get("parameterisation_comparison"),
                "posterior_s_before": old["timing_s"].get("posterior"),
                "posterior_s_after": new["timing_s"].get("posterior"),
                "cpu_ratio": old["cpu_s"] / new["cpu_s"]})
    return pd.DataFrame(rows)


def _ess(result) -> float:
    diagnostics = result["diagnostics"]
    importance = diagnostics.get("importance") or {}
    if importance.get("ess"):
        return float(importance["ess"])
    ess = diagnostics.get("ess")
    if isinstance(ess, dict):
        return float(min(ess.values()))
    return float(ess) if ess else math.nan


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", default=list(SCENES))
    parser.add_argument("--lines-only", action="store_true",
                        help="only the likelihood calls, not the whole fits")
    args = parser.parse_args(argv)
    with pd.option_context("display.width", 200, "display.max_columns", 30):
        print(lines_table(args.scenes).to_string(index=False))
        if not args.lines_only:
            print(fit_table(args.scenes).T.to_string())


if __name__ == "__main__":
    main()
