"""The least squares with lmfit's differences and with the analytic Jacobian, in one process:
``python tests/helpers/bench_jacobian.py [--scenes NAME ...] [--seed N] [--repeat N]``.

For each benchmark scene (its model resolved as `monofit fit` does at the starting values,
its parameterisation, its visibility rule) it times the whole least squares
(`monofit.inference.least_squares.least_squares`, same seed) and, from the same optimum,
the refinement alone, once with ``jacobian="numeric"`` and once with ``"analytic"``, and
prints the wall times, their ratio, the likelihood calls and the difference of the optima
in standard errors (the leaky poles where the scene's peaks lie above c_T k, as in a fit;
on the film scene the layered half-space's bound roots and leaky poles). A scene the
analytic Jacobian cannot take (the stitched model, films the model choice drops) is listed
with the reason. Numbers only: nothing here asserts a timing.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from monofit import load_scene
from monofit.formats.peaks import read_peaks
from monofit.inference import least_squares as lsq_module
from monofit.inference.likelihood import PeakLikelihood
from monofit.inference.params import build_problem
from monofit.inference.scene_fit import fit_choice

if __package__ in (None, ""):  # run as a script (python tests/helpers/NAME.py)
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from helpers.paths import ROOT

SCENES = ("silica-isolated", "silica-interacting", "silica-vertical", "weak-coupling",
          "polystyrene-on-aluminium-glass")


def _likelihood(name):
    scene = load_scene(ROOT / "data_synthetic" / "scenes" / f"{name}.toml")
    peaks = read_peaks(ROOT / "data_synthetic" / "peaks" / f"{name}.csv")
    model, _, dropped = fit_choice(scene, peaks, None)
    if dropped:
        raise ValueError("the model choice drops the substrate's films")
    problem = build_problem(scene, peaks, model)
    return scene, PeakLikelihood(problem, peaks, visibility=scene.visibility)


def _timed(call, repeat):
    best, out = np.inf, None
    for _ in range(repeat):
        start = time.perf_counter()
        out = call()
        best = min(best, time.perf_counter() - start)
    return best, out


def bench_scene(name, seed, repeat):
    scene, like = _likelihood(name)
    n_starts = scene.fit.n_starts if scene.fit is not None else None
    options = {} if n_starts is None else {"n_starts": n_starts}
    rows = {}
    for jac in lsq_module.JACOBIANS:
        like.reset_counters()
        wall, result = _timed(lambda: lsq_module.least_squares(
            like, np.random.default_rng(seed), jacobian=jac, **options), 1)
        rows[jac] = {"wall": wall, "result": result, "calls": like.n_calls}
    best = max(rows["numeric"]["result"].starts, key=lambda run: run["log_likelihood"])
    u_best = best["end"]
    for jac in lsq_module.JACOBIANS:
        like.reset_counters()
        wall, refined = _timed(lambda: lsq_module._refine(like, u_best, jac), repeat)
        rows[jac].update(refine_wall=wall, refine_calls=like.n_calls // repeat,
                         refined=refined[0])
    numeric, analytic = rows["numeric"], rows["analytic"]
    stderr = numeric["result"].stderr_u
    with np.errstate(invalid="ignore", divide="ignore"):
        shift = np.abs(analytic["result"].u - numeric["result"].u) / stderr
        refine_shift = np.abs(analytic["refined"] - numeric["refined"]) / stderr
    names = ", ".join(like.problem.names)
    return (
        f"{name} ({like.problem.model}, {like.n_peaks} peaks; {names}):\n"
        f"  whole least squares: numeric {numeric['wall']:.2f} s ({numeric['calls']} calls), "
        f"analytic {analytic['wall']:.2f} s ({analytic['calls']} calls), ratio "
        f"{numeric['wall'] / analytic['wall']:.2f}; optima differ by "
        f"{np.nanmax(shift):.2g} stderr, ln L by "
        f"{abs(analytic['result'].log_likelihood - numeric['result'].log_likelihood):.2g}\n"
        f"  refinement alone (best of {repeat}): numeric {numeric['refine_wall'] * 1e3:.0f} ms "
        f"({numeric['refine_calls']} calls), analytic {analytic['refine_wall'] * 1e3:.0f} ms "
        f"({analytic['refine_calls']} calls), ratio "
        f"{numeric['refine_wall'] / analytic['refine_wall']:.2f}; end points differ by "
        f"{np.nanmax(refine_shift):.2g} stderr"
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", nargs="+", default=list(SCENES))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    for name in args.scenes:
        try:
            print(bench_scene(name, args.seed, args.repeat), flush=True)
        except ValueError as exc:
            print(f"{name}: skipped: {exc}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
