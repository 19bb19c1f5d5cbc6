"""Speed of the fit: `python -m monofit._bench.bench_fit`.

Fits the committed synthetic peaks of the interacting silica scene (or any scene and peaks
file given) with least squares and the emcee posterior, in a temporary directory, and
prints:

* the time of one likelihood call (one parameter set, and one vectorised call of half the
  walkers, which is what emcee makes);
* least-squares wall time and its likelihood calls;
* posterior wall time, likelihood calls, steps, and whether it converged;
* effective samples per second per parameter (arviz bulk ESS / posterior wall time);
* the overhead ratio posterior_wall / (n_calls * t_call), with t_call the time of one
  vectorised call (target <= 2: no cost beyond the forward model).

With ``--before-after`` it instead times the whole automatic fit (comparison, least squares,
posterior) on the full path and with the defaults, in the same process, for the isolated polystyrene
on aluminium and the interacting silica scenes (their committed peaks); ``monofit demo`` (the
interacting silica fit and its report page, which studies/ may not import) is timed the
same way by ``python tests/bench_fit_demo.py``:

* *before*: ``fit(comparison="full", posterior="emcee")`` with the scene's sampler settings
  (32 walkers): every candidate searched in full, the emcee posterior;
* *after*: ``fit()``'s defaults: the fast comparison, the grid posterior for one or two
  free parameters (emcee, with settings from the dimension, beyond).

It prints each fit's times, the chosen parameterisation and model, the posterior method
and the quantiles of both runs side by side (they agree within the chain's Monte Carlo
error), and the ratios against the targets (10 s a fit, 15 s the demo).

Numbers only: nothing here asserts a timing.
"""
from __future__ import annotations

import argparse
import logging
import math
import sys
import tempfile
import time

import numpy as np

__all__ = ["BEFORE", "TARGET_DEMO_S", "TARGET_FIT_S", "before_after", "main", "warm_up"]

#: The benchmark scene timed by default.
_DEFAULT_SCENE = "silica-interacting"

#: The options of :func:`monofit.inference.workflow.fit` that give the full path (every
#: candidate fitted, emcee; with the scene's sampler settings passed explicitly).
BEFORE = {"comparison": "full", "posterior": "emcee"}
#: Targets of the whole automatic fit and of the demo (s, two idle cores).
TARGET_FIT_S = 10.0
TARGET_DEMO_S = 15.0
#: The scenes of the comparison: (label, benchmark name).
_CASES = (("(a) isolated polystyrene on aluminium", "polystyrene-on-aluminium"),
          ("(b) interacting silica", "silica-interacting"))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m monofit._bench.bench_fit", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scene", default=None,
                        help=f"scene file (default: the shipped {_DEFAULT_SCENE} scene)")
    parser.add_argument("--peaks", default=None,
                        help="peaks file (default: the shipped peaks of a benchmark scene of "
                             "that name, or the scene's synthetic peaks when there are none)")
    parser.add_argument("--model", default=None, help="fit with this model (default: the scene's)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--max-steps", type=int, default=None)
    parser.add_argument("--n-walkers", type=int, default=None)
    parser.add_argument("-v", "--verbose", action="store_true", help="log the steps")
    parser.add_argument("--before-after", action="store_true",
                        help="time the whole automatic fit, the full path against the "
                             "defaults (module docstring)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(name)s: %(message)s")
    if args.before_after:
        return before_after(seed=args.seed)

    from ..formats.benchmarks import benchmark_files, benchmark_names
    from ..formats.peaks import read_peaks
    from ..formats.scene import load_scene
    from ..inference.posterior import SamplerSettings
    from ..inference.workflow import run_fit
    from ..studies.synth import synthesize

    scene = load_scene(args.scene or benchmark_files(_DEFAULT_SCENE)[0])
    if args.peaks:
        peaks = read_peaks(args.peaks)
    elif scene.name in benchmark_names():
        peaks = read_peaks(benchmark_files(scene.name)[1])
    else:
        peaks = synthesize(scene)
    config = scene.fit
    settings = SamplerSettings(
        n_walkers=args.n_walkers or (config.n_walkers if config and config.n_walkers else 32),
        max_steps=args.max_steps or (config.max_steps if config else 20000),
        progress=sys.stderr.isatty(),
    )
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        outcome = run_fit(peaks, scene, out, seed=args.seed, settings=settings,
                          model=args.model)
        total = time.perf_counter() - start
    result = outcome.result
    lsq, posterior = outcome.least_squares, outcome.posterior
    timing = result["timing_s"]
    t_batch = timing["likelihood_batch_call"]
    names = outcome.problem.names

    print(f"scene {scene.name}: {len(peaks)} peaks at {len(np.unique(peaks.k_rad_per_m))} "
          f"wavenumbers; model {result['model']}; {len(names)} free parameters "
          f"({', '.join(names)}); {settings.n_walkers} walkers")
    print(f"  likelihood call, 1 set           {1e3 * timing['forward_call']:9.3f} ms")
    print(f"  likelihood call, {settings.n_walkers // 2:2d} sets (batch)  "
          f"{1e3 * t_batch:9.3f} ms")
    print(f"  least squares                    {timing['lsq']:9.2f} s   "
          f"({lsq.n_calls} calls, {lsq.n_agreeing}/{len(lsq.starts)} starts agree)")
    print(f"  posterior                        {timing['posterior']:9.2f} s   "
          f"({posterior.n_calls} calls, {posterior.n_steps} steps, "
          f"converged: {posterior.converged})")
    print(f"  total                            {total:9.2f} s")
    ratio = (timing["posterior"] / (posterior.n_calls * t_batch) if posterior.n_calls
             else float("nan"))
    print(f"  overhead ratio posterior_wall / (n_calls * t_call) = {ratio:.2f} (target <= 2)")
    print("  parameter            tau     ESS    ESS/s   R-hat  median        truth")
    for i, name in enumerate(names):
        entry = result["parameters"][name]
        truth = entry.get("truth")
        print(f"  {name:18s} {posterior.tau[i]:6.1f} {posterior.ess[i]:7.0f} "
              f"{posterior.ess[i] / max(timing['posterior'], 1e-12):8.1f} "
              f"{posterior.r_hat[i]:7.4f}  {entry['median']:.6g}  "
              f"{'' if truth is None else f'{truth:.6g}'}")
    return 0


def _timed_fit(peaks, scene, seed, before):
    from ..formats.parameters import FitConfig
    from ..inference.posterior import SamplerSettings
    from ..inference.workflow import fit

    options = {}
    if before:
        config = scene.fit or FitConfig()
        options = dict(BEFORE, settings=SamplerSettings(
            n_walkers=config.n_walkers or 32, max_steps=config.max_steps, progress=False))
    start = time.perf_counter()
    outcome = fit(peaks, scene, seed=seed, progress=False, **options)
    return outcome, time.perf_counter() - start


def warm_up() -> None:
    """Compile the forward model's kernels outside every timing: one likelihood call for
    every candidate of both scenes, with the model each would be fitted with."""
    from ..formats.benchmarks import benchmark_files
    from ..formats.peaks import read_peaks
    from ..formats.scene import load_scene
    from ..inference.likelihood import PeakLikelihood
    from ..inference.param_choice import candidate_scene, candidates
    from ..inference.params import build_problem
    from ..inference.scene_fit import fit_model

    for _, name in _CASES:
        scene_path, peaks_path = benchmark_files(name)
        scene, peaks = load_scene(scene_path), read_peaks(peaks_path)
        for candidate in candidates(scene):
            fitted = candidate_scene(scene, candidate)
            model, _ = fit_model(fitted, peaks)
            problem = build_problem(fitted, peaks, model)
            PeakLikelihood(problem, peaks)(problem.start_u[None, :])


def before_after(seed: int = 1) -> int:
    """Print the fit times on the full path and with the defaults (module docstring);
    returns 0."""
    from ..formats.benchmarks import benchmark_files
    from ..formats.peaks import read_peaks
    from ..formats.scene import load_scene

    warm_up()
    rows = []
    for label, name in _CASES:
        scene_path, peaks_path = benchmark_files(name)
        scene, peaks = load_scene(scene_path), read_peaks(peaks_path)
        runs = {when: _timed_fit(peaks, scene, seed, when == "before")
                for when in ("before", "after")}
        print(f"{label}: {name}, {len(peaks)} peaks, seed {seed}", flush=True)
        for when, (outcome, wall) in runs.items():
            result = outcome.result
            timing, diagnostics = result["timing_s"], result["diagnostics"]
            comparison = result["parameterisation_comparison"]
            print(f"  {when:6s} total {wall:7.2f} s = comparison "
                  f"{timing['parameterisation_comparison']:6.2f} s + posterior "
                  f"{timing['posterior']:6.2f} s ({diagnostics['method']}, "
                  f"{diagnostics['n_likelihood_evaluations']} parameter sets) + rest; "
                  f"chosen {comparison['chosen']!r} ({comparison['decided_by']}), model "
                  f"{result['model']!r}")
        (old, old_wall), (new, new_wall) = runs["before"], runs["after"]
        same = (old.result["parameterisation_comparison"]["chosen"]
                == new.result["parameterisation_comparison"]["chosen"])
        print(f"  speed-up {old_wall / new_wall:.2f}x; same parameterisation: {same}; "
              f"after / target {new_wall / TARGET_FIT_S:.2f} "
              f"({'met' if new_wall <= TARGET_FIT_S else 'missed'} by "
              f"{abs(TARGET_FIT_S - new_wall):.1f} s)")
        if same:
            ess = old.result["diagnostics"]["ess"]
            print("  parameter                      before: q02.5 / median / q97.5      "
                  "after: q02.5 / median / q97.5     |diff| / (MC s.e. of before)")
            for key in new.problem.names:
                a, b = old.result["parameters"][key], new.result["parameters"][key]
                sd = 0.5 * (a["q84"] - a["q16"])
                mc = 1.25 * sd / math.sqrt(ess[key])  # s.e. of the median, ~Gaussian
                print(f"  {key:28s} {a['q02.5']:.5g} / {a['median']:.5g} / "
                      f"{a['q97.5']:.5g}    {b['q02.5']:.5g} / {b['median']:.5g} / "
                      f"{b['q97.5']:.5g}    median {abs(a['median'] - b['median']) / mc:.2f}")
        rows.append((label, old_wall, new_wall))
    return 0


if __name__ == "__main__":
    sys.exit(main())
