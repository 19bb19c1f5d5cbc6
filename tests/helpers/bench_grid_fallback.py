"""How often the grid posterior falls back to emcee on prior-drawn truths:
``python tests/helpers/bench_grid_fallback.py [--scene silica-isolated] [--n 20]``.

For fits 0 ... n-1 of a calibration study of the scene (study seed ``--seed``, the draws,
noise and fit seeds of :func:`monofit.studies.calibration.calibration_fit`), the truth is
drawn from the prior, the peaks simulated, and the study's fit made with the grid forced
(``fit(posterior="grid")``: the grid's result is kept converged or not, so the count below
is the rate at which ``auto`` would have fallen back to emcee). Prints one line per fit
(nodes, evaluations, the quadrature's error estimates, the message) and the fallback rate.
With ``--save DIR`` each fit's peaks, least-squares optimum and grid table are kept there
(``fit-<i>.npz``) for study. Numbers only: nothing here asserts.
"""
from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path
from types import MappingProxyType

import numpy as np

from monofit.formats.benchmarks import benchmark_files
from monofit.formats.scene import load_scene
from monofit.inference.workflow import fit
from monofit.studies.calibration import (
    draw_truth,
    fit_seed,
    prepare_scene,
    study_problem,
    truth_scene,
)
from monofit.studies.synth import synthesize


def one_fit(scene, problem, study_seed: int, index: int, n_candidates: int = 256):
    """Fit `index` of the study with the grid forced: (truth, outcome)."""
    seed = fit_seed(study_seed, index)
    draw_seed, noise_seed, fitting_seed = np.random.SeedSequence(int(seed)).spawn(3)
    truth = draw_truth(problem, np.random.default_rng(draw_seed))
    peaks = synthesize(truth_scene(scene, problem, truth), np.random.default_rng(noise_seed))
    peaks = replace(peaks, truth=MappingProxyType(dict(truth)))
    outcome = fit(peaks, scene, seed=int(fitting_seed.generate_state(1)[0]),
                  n_candidates=n_candidates, posterior="grid", progress=False)
    return truth, outcome


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="silica-isolated")
    parser.add_argument("--n", type=int, default=20)
    parser.add_argument("--start", type=int, default=0)
    parser.add_argument("--seed", type=int, default=1, help="the study's seed")
    parser.add_argument("--save", type=Path, default=None)
    args = parser.parse_args(argv)
    scene_path, _ = benchmark_files(args.scene)
    scene = prepare_scene(load_scene(scene_path))
    problem = study_problem(scene)
    not_converged, nodes, evaluations, walls = 0, [], [], []
    for index in range(args.start, args.start + args.n):
        clock = time.perf_counter()
        truth, outcome = one_fit(scene, problem, args.seed, index)
        grid = outcome.posterior.grid
        wall = time.perf_counter() - clock
        not_converged += not grid.converged
        nodes.append(grid.n_points)
        evaluations.append(grid.n_evaluations)
        walls.append(grid.wall_s)
        truth_text = ", ".join(f"{k} = {v:.4g}" for k, v in truth.items())
        print(f"fit {index}: {'converged' if grid.converged else 'NOT CONVERGED'}; shape "
              f"{grid.shape}, {grid.n_evaluations} evaluations, halvings {grid.n_halvings}, "
              f"growths {grid.n_growths}, grid {grid.wall_s:.1f} s of {wall:.1f} s; "
              f"truth {truth_text}; {grid.message}", flush=True)
        if args.save is not None:
            args.save.mkdir(parents=True, exist_ok=True)
            lsq = outcome.least_squares
            peaks = outcome.peaks
            np.savez(args.save / f"fit-{index}.npz", index=index, model=outcome.result["model"],
                     names=np.array(grid.names), lsq_u=lsq.u, lsq_stderr_u=lsq.stderr_u,
                     u_lower=outcome.problem.u_lower, u_upper=outcome.problem.u_upper,
                     axis_0=grid.axes[0], axis_1=grid.axes[-1],
                     log_density=grid.log_density, k=peaks.k_rad_per_m, f=peaks.f_Hz,
                     sigma=peaks.sigma_Hz, truth=np.array(list(truth.values())))
    n = args.n
    print(f"{args.scene}: grid not converged (auto would fall back to emcee) in "
          f"{not_converged} of {n} fits ({100 * not_converged / n:.0f} %); nodes median "
          f"{np.median(nodes):.0f} (max {max(nodes)}), evaluations median "
          f"{np.median(evaluations):.0f}, grid wall median {np.median(walls):.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
