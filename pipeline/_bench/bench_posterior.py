"""Speed against error of the posterior methods: `python -m monofit._bench.bench_posterior`.

For each benchmark scene asked for (its committed peaks, seed 1, one process):

1. the whole automatic fit twice, *before* (``comparison="full", posterior="emcee"``, the
   scene's sampler settings) and *after* (``fit()``'s defaults), with their wall times and
   chosen parameterisations (as ``python -m monofit._bench.bench_fit --before-after``);
2. the chosen parameterisation (and, with ``--stiffness``, the scene's ``stiffness``
   parameterisation too: four free springs for interacting spheres, where the grid stops)
   refitted with each posterior method forced, ``grid`` (at most two free parameters),
   ``importance`` and ``emcee`` (settings from the dimension), against a long emcee
   reference run in the same process (walkers from the dimension, stopping rule 200 tau
   instead of 50, tau stable within 1 %, from an independent seed: with the same one
   emcee's chain is the first part of the reference's). For each: the posterior's wall
   time, the parameter sets it evaluated, and the error: the largest abs(q - q_ref) over
   the reported quantiles (2.5, 16, 50, 84, 97.5 %) and the free parameters, in units of
   the reference's posterior sd ((q84 - q16) / 2), beside the combined Monte Carlo error
   of the outer quantiles (:func:`quantile_mc_error`). The target: at most 0.1 sd; the
   reference's own error, about 0.05 sd at its outer quantiles at an ESS of 3000, is
   part of it, and the largest of 5 k such errors is about twice that;
3. the parameterisation comparison three ways in the same process: ``full``, ``fast`` as it
   was (Nelder-Mead local looks, no early stop) and ``fast`` now (the Levenberg-Marquardt
   look, the early stop, importance evidence): wall time, the chosen candidate, and the
   ratio of the comparison's wall time to the chosen candidate's own fit (the target:
   about 1, the comparison costing about one fit);
4. the poor-proposal case: importance sampling on a curved 3-D valley (a banana, whose
   Laplace proposal misses the arms) must be rejected (k-hat above 0.7): the fallback.

Numbers only, nothing asserted; ``--scenes`` picks scenes (default: all shipped ones, which
takes many minutes; the reference runs dominate).
"""
from __future__ import annotations

import argparse
import logging
import math
import sys
import time

import numpy as np

__all__ = ["COMPARISONS", "POSTERIOR_FILES", "QUANTILE_KEYS", "QUANTILE_LEVELS",
           "REFERENCE_SEED_OFFSET", "REFERENCE_TAU_FACTOR", "STIFFNESS_SCENES",
           "TARGET_ERROR_SD", "banana_case", "comparison_rows", "main", "posterior_markdown",
           "posterior_rows", "posterior_table", "quantile_error", "quantile_mc_error",
           "run_posterior_bench", "warm_up"]

#: The quantiles compared (result.json keys).
QUANTILE_KEYS = ("q02.5", "q16", "median", "q84", "q97.5")
#: Their levels.
QUANTILE_LEVELS = (0.025, 0.16, 0.5, 0.84, 0.975)
#: Largest acceptable quantile error against the reference, in reference posterior sd.
TARGET_ERROR_SD = 0.1
#: The reference chain's seed is the methods' plus this: an independent stream. With the
#: same seed emcee's own chain is the first part of the reference's (the same walkers'
#: start, the same moves), and its error against it is understated.
REFERENCE_SEED_OFFSET = 1_000_003
#: The reference's stopping rule (emcee's default is 50 tau).
REFERENCE_TAU_FACTOR = 200.0


def quantile_error(result: dict, reference: dict, names) -> float:
    """Largest abs(q - q_ref) / sd_ref over `names` and :data:`QUANTILE_KEYS` (result.json
    ``parameters`` entries; sd_ref = (q84 - q16) / 2 of the reference)."""
    worst = 0.0
    for name in names:
        a, b = result[name], reference[name]
        sd = 0.5 * (b["q84"] - b["q16"])
        if not sd > 0:
            return math.nan
        worst = max(worst, max(abs(a[key] - b[key]) / sd for key in QUANTILE_KEYS))
    return worst


def _reference_settings(ndim: int, tau_factor: float = 200.0):
    from dataclasses import replace

    from ..inference.posterior import settings_for_dimension

    settings, _ = settings_for_dimension(ndim, max_steps=100000, progress=False)
    return replace(settings, tau_factor=tau_factor, tau_rtol=0.01)


def posterior_rows(scene, peaks, parameterisation: str, seed: int = 1,
                   tau_factor: float = REFERENCE_TAU_FACTOR) -> list[dict]:
    """One row per posterior method on `scene` fitted with `parameterisation` (module
    docstring, item 2), the reference last: method, ndim, posterior_s, fit_s,
    n_evaluations, converged, pareto_k, ess (the method's own: None for the grid, whose
    quantiles are quadrature), error_sd (against the reference), noise_sd (the combined
    Monte Carlo error of the outer quantiles, :func:`quantile_mc_error`), log_evidence.
    The reference runs from seed + :data:`REFERENCE_SEED_OFFSET`, `tau_factor` tau."""
    from ..errors import FitError, InputError
    from ..inference.workflow import fit
    from ..models import DispersionError

    runs = []
    for method in ("grid", "importance", "emcee"):
        start = time.perf_counter()
        try:
            outcome = fit(peaks, scene, seed=seed, parameterisation=parameterisation,
                          posterior=method, progress=False)
        except (InputError, FitError, DispersionError) as exc:   # grid beyond 2, no proposal
            logging.getLogger(__name__).info("%s: %s: %s", scene.name, method, exc)
            continue
        runs.append((method, outcome, time.perf_counter() - start))
    ndim = len(runs[0][1].problem.names)
    start = time.perf_counter()
    reference = fit(peaks, scene, seed=seed + REFERENCE_SEED_OFFSET,
                    parameterisation=parameterisation, posterior="emcee",
                    settings=_reference_settings(ndim, tau_factor), progress=False)
    runs.append((f"emcee reference ({tau_factor:g} tau)", reference,
                 time.perf_counter() - start))
    reference_ess = _own_ess(reference.result["diagnostics"])
    rows = []
    for label, outcome, wall in runs:
        result = outcome.result
        diagnostics = result["diagnostics"]
        ess = _own_ess(diagnostics)
        noise = float(np.hypot(quantile_mc_error(ess, QUANTILE_LEVELS[0]),
                               quantile_mc_error(reference_ess, QUANTILE_LEVELS[0])))
        rows.append({
            "scene": scene.name, "parameterisation": parameterisation, "method": label,
            "ran": diagnostics["method"], "ndim": len(outcome.problem.names),
            "posterior_s": result["timing_s"]["posterior"], "fit_s": wall,
            "n_evaluations": diagnostics["n_likelihood_evaluations"],
            "converged": diagnostics["converged"],
            "pareto_k": (diagnostics.get("importance") or {}).get("pareto_k"),
            "ess": ess,
            "error_sd": quantile_error(result["parameters"], reference.result["parameters"],
                                       outcome.problem.names),
            "noise_sd": noise if outcome is not reference else math.nan,
            "log_evidence": _log_evidence(diagnostics),
        })
    return rows


def quantile_mc_error(ess, level: float) -> float:
    """Monte Carlo standard error of the `level` quantile of `ess` effective draws, in
    posterior sd, for a Gaussian posterior: sqrt(q (1 - q) / ESS) / phi(Phi^-1(q))
    (the quantile's asymptotic variance q (1 - q) / (ESS p(x_q)^2)); 0 for ``None`` (a
    quadrature, no draws). At ESS 3000 it is 0.023 sd at the median and 0.049 sd at the
    2.5 % and 97.5 % quantiles: the largest of 5 k such errors is about twice that."""
    from scipy import stats

    if ess is None:
        return 0.0
    z = stats.norm.ppf(level)
    return float(math.sqrt(level * (1.0 - level) / ess) / stats.norm.pdf(z))


def _own_ess(diagnostics: dict):
    """The effective draws behind a fit's quantiles: PSIS's for importance draws, the
    smallest emcee ESS for a chain, None for the grid (its quantiles are quadrature)."""
    if diagnostics["method"] == "grid":
        return None
    if diagnostics["method"] == "importance":
        return float(diagnostics["importance"]["ess"])
    return float(min(diagnostics["ess"].values()))


def _timed_fit(peaks, scene, seed: int, before: bool):
    """The whole automatic fit, *before* (:data:`monofit._bench.bench_fit.BEFORE`, the
    scene's sampler settings) or with the defaults; (outcome, wall s)."""
    from ..formats.parameters import FitConfig
    from ..inference.posterior import SamplerSettings
    from ..inference.workflow import fit
    from .bench_fit import BEFORE

    options = {}
    if before:
        config = scene.fit or FitConfig()
        options = dict(BEFORE, settings=SamplerSettings(
            n_walkers=config.n_walkers or 32, max_steps=config.max_steps, progress=False))
    start = time.perf_counter()
    outcome = fit(peaks, scene, seed=seed, progress=False, **options)
    return outcome, time.perf_counter() - start


#: The comparison variants (item 3): label -> options of compare_parameterisations.
COMPARISONS = (
    ("full", {"fast": False}),
    ("fast, as before (Nelder-Mead looks)", {"fast": True, "local_look": "nelder-mead",
                                             "early_stop": False, "share": False}),
    ("fast (defaults)", {"fast": True}),
)


def comparison_rows(scene, peaks, seed: int = 1) -> list[dict]:
    """The comparison three ways (module docstring, item 3), the fit's seed stream."""
    from ..inference.param_choice import compare_parameterisations

    rows = []
    for label, options in COMPARISONS:
        lsq_seed = np.random.SeedSequence(seed).spawn(2)[0]
        start = time.perf_counter()
        compared = compare_parameterisations(scene, peaks, seed=lsq_seed, **options)
        wall = time.perf_counter() - start
        chosen = compared.fits[compared.chosen]
        rows.append({"scene": scene.name, "comparison": label, "wall_s": wall,
                     "chosen": chosen.candidate.name, "decided_by": compared.decided_by,
                     "chosen_fit_s": chosen.wall_s,
                     "searches": ", ".join(f"{f.candidate.name}: {f.search} {f.wall_s:.1f} s"
                                           for f in compared.fits)})
    return rows


def warm_up(names) -> None:
    """Compile the forward model's kernels outside every timing: one likelihood call for
    every candidate of each scene, with the model each would be fitted with."""
    from ..formats.benchmarks import benchmark_files
    from ..formats.peaks import read_peaks
    from ..formats.scene import load_scene
    from ..inference.likelihood import PeakLikelihood
    from ..inference.param_choice import candidate_scene, candidates
    from ..inference.params import build_problem
    from ..inference.scene_fit import fit_model

    for name in names:
        scene_path, peaks_path = benchmark_files(name)
        scene, peaks = load_scene(scene_path), read_peaks(peaks_path)
        for candidate in candidates(scene):
            fitted = candidate_scene(scene, candidate)
            model, _ = fit_model(fitted, peaks)
            problem = build_problem(fitted, peaks, model)
            PeakLikelihood(problem, peaks)(problem.start_u[None, :])


def _log_evidence(diagnostics: dict):
    if diagnostics.get("importance") and diagnostics["method"] == "importance":
        return diagnostics["importance"]["log_evidence"]
    if diagnostics.get("grid") and diagnostics["method"] == "grid":
        return diagnostics["grid"]["log_evidence"]
    return None


def banana_case(seed: int = 4):
    """Importance sampling on a curved 3-D valley (module docstring, item 3): the result."""
    from ..inference.importance import importance_posterior

    def banana(u, bend=8.0):
        x, y, z = u[:, 0], u[:, 1], u[:, 2]
        return -0.5 * (x**2 / 0.3**2 + (y - bend * x**2) ** 2 / 0.05**2 + z**2)

    box = np.full(3, 5.0)
    return importance_posterior(banana, "xyz", np.zeros(3), -box, box,
                                np.random.default_rng(seed), stderr_u=np.array([0.3, 0.05, 1.0]))


#: Scenes whose ``stiffness`` parameterisation (four free springs) is benchmarked too in
#: ``monofit bench`` besides the chosen one: beyond the grid, the importance posterior's case.
STIFFNESS_SCENES = ("silica-interacting",)
#: The posterior table's file names in ``monofit bench``'s folder.
POSTERIOR_FILES = ("posterior.csv", "posterior.md")


def posterior_table(names, seed: int = 1, stiffness_scenes=STIFFNESS_SCENES,
                    tau_factor: float = REFERENCE_TAU_FACTOR, echo=None):
    """The rows of :func:`posterior_rows` for each benchmark scene of `names` (its committed
    peaks), fitted with the parameterisation the fast comparison chooses, and for the
    scenes of `stiffness_scenes` also with ``stiffness``; a DataFrame."""
    import pandas as pd

    from ..formats.benchmarks import benchmark_files
    from ..formats.peaks import read_peaks
    from ..formats.scene import load_scene
    from ..inference.param_choice import compare_parameterisations

    rows = []
    for name in names:
        scene_path, peaks_path = benchmark_files(name)
        scene, peaks = load_scene(scene_path), read_peaks(peaks_path)
        compared = compare_parameterisations(scene, peaks, seed=seed, fast=True)
        chosen = compared.chosen_candidate.parameterisation
        cases = [chosen] + (["stiffness"] if name in stiffness_scenes and chosen != "stiffness"
                            else [])
        for parameterisation in cases:
            if echo is not None:
                echo(f"bench: posterior methods against the emcee reference: {name}, "
                     f"{parameterisation}")
            rows += posterior_rows(compared.chosen_scene, peaks, parameterisation, seed,
                                   tau_factor)
    return pd.DataFrame(rows)


def posterior_markdown(table) -> str:
    """The posterior table as Markdown (one row per scene, parameterisation and method)."""
    def number(value, spec):
        return "" if value is None or (isinstance(value, float) and math.isnan(value)) \
            else format(value, spec)

    lines = ["| scene | parameterisation | method | ran | k | posterior (s) | evaluations | "
             "ESS | error (sd) | MC noise (sd) | k-hat | ln Z |",
             "| --- | --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for _, r in table.iterrows():
        lines.append(
            f"| {r['scene']} | {r['parameterisation']} | {r['method']} | {r['ran']} | "
            f"{r['ndim']} | {r['posterior_s']:.2f} | {r['n_evaluations']} | "
            f"{number(r['ess'], '.0f')} | {number(r['error_sd'], '.3f')} | "
            f"{number(r['noise_sd'], '.3f')} | {number(r['pareto_k'], '.2f')} | "
            f"{number(r['log_evidence'], '.2f')} |")
    return "\n".join(lines) + "\n"


def run_posterior_bench(names, out_dir, seed: int = 1, stiffness_scenes=STIFFNESS_SCENES,
                        tau_factor: float = REFERENCE_TAU_FACTOR, mode: str = "full",
                        echo=None):
    """Write out_dir/posterior.csv and posterior.md (:func:`posterior_table`, and the
    poor-proposal case); return the table and the Markdown."""
    from pathlib import Path

    from ..formats.files import write_text

    warm_up(names)
    table = posterior_table(names, seed, stiffness_scenes, tau_factor, echo)
    banana = banana_case()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_text(out_dir / POSTERIOR_FILES[0], table.to_csv(index=False))
    text = (
        "# The posterior methods against a long emcee reference\n\n"
        f"`monofit bench` ({mode} run, seed {seed}): each scene's committed peaks, fitted "
        "with the parameterisation the fast comparison chooses (and `stiffness`, four free "
        f"springs, for {', '.join(stiffness_scenes) or 'no scene'}), each posterior method "
        "forced, against an emcee run to "
        f"{tau_factor:g} tau (tau stable within 1 %) from an independent seed (the "
        f"methods' + {REFERENCE_SEED_OFFSET}). *error*: the largest |q - q_ref| over the "
        "2.5, 16, 50, 84 and 97.5 % quantiles and the free parameters, in the reference's "
        "posterior sd ((q84 - q16) / 2); target at most "
        f"{TARGET_ERROR_SD:g}. *MC noise*: the combined Monte Carlo standard error of the "
        "2.5 and 97.5 % quantiles of the method and of the reference, "
        "sqrt(q (1 - q) / ESS) / phi(Phi^-1(q)) each (Gaussian posterior; 0 for the grid's "
        "quadrature): the largest of 5 k errors of pure noise is about twice it, so an "
        "error below about 2.5 times the noise is the draws' own. The reference's own row "
        "compares it with itself.\n\n"
        + posterior_markdown(table)
        + f"\nPoor proposal (a curved 3-D valley whose Laplace proposal misses the arms): "
          f"{banana.message}; accepted: {banana.accepted} (when not, the fit falls back to "
          "emcee started from the proposal).\n")
    write_text(out_dir / POSTERIOR_FILES[1], text)
    return table, text


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m monofit._bench.bench_posterior",
                                     description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenes", nargs="*", default=None,
                        help="benchmark scene names (default: all shipped)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--stiffness", action="store_true",
                        help="also the stiffness parameterisation (4 springs if interacting)")
    parser.add_argument("--no-whole-fit", action="store_true",
                        help="skip the before/after whole automatic fit")
    parser.add_argument("--no-posterior", action="store_true",
                        help="skip the posterior methods against the reference")
    parser.add_argument("--no-comparison", action="store_true",
                        help="skip the comparison three ways")
    parser.add_argument("-v", "--verbose", action="store_true")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(name)s: %(message)s")
    from ..formats.benchmarks import benchmark_files, benchmark_names
    from ..formats.peaks import read_peaks
    from ..formats.scene import load_scene
    names = args.scenes or list(benchmark_names())
    warm_up(names)
    for name in names if not args.no_comparison else ():
        scene_path, peaks_path = benchmark_files(name)
        for row in comparison_rows(load_scene(scene_path), read_peaks(peaks_path), args.seed):
            print(f"{row['scene']}: comparison {row['comparison']:36s} {row['wall_s']:7.2f} s, "
                  f"chosen {row['chosen']!r} ({row['decided_by']}), its own fit "
                  f"{row['chosen_fit_s']:.2f} s, comparison / that fit "
                  f"{row['wall_s'] / row['chosen_fit_s']:.2f}; {row['searches']}", flush=True)
    if args.no_posterior:
        return 0
    print(f"{'scene':28s} {'parameterisation':30s} {'method':26s} {'ran':10s} k "
          f"{'post. s':>8s} {'fit s':>7s} {'evals':>7s} {'err/sd':>7s} {'noise':>6s} "
          f"{'k-hat':>6s} {'ln Z':>10s}", flush=True)
    for name in names:
        scene_path, peaks_path = benchmark_files(name)
        scene, peaks = load_scene(scene_path), read_peaks(peaks_path)
        chosen = None
        if not args.no_whole_fit:
            runs = {when: _timed_fit(peaks, scene, args.seed, when == "before")
                    for when in ("before", "after")}
            picks = {when: runs[when][0].result["parameterisation_comparison"]["chosen"]
                     for when in runs}
            error = quantile_error(runs["after"][0].result["parameters"],
                                   runs["before"][0].result["parameters"],
                                   runs["after"][0].problem.names) \
                if picks["before"] == picks["after"] else math.nan
            print(f"{name}: whole automatic fit before {runs['before'][1]:.2f} s "
                  f"({picks['before']}), after {runs['after'][1]:.2f} s ({picks['after']}, "
                  f"{runs['after'][0].result['diagnostics']['method']}); speed-up "
                  f"{runs['before'][1] / runs['after'][1]:.2f}x; after against before "
                  f"{error:.3f} sd", flush=True)
            chosen = runs["after"][0].result["parameterisation"]
            chosen_scene = runs["after"][0].scene
        else:
            from ..inference.param_choice import compare_parameterisations

            compared = compare_parameterisations(scene, peaks, seed=args.seed, fast=True)
            chosen_scene = compared.chosen_scene
            chosen = compared.chosen_candidate.parameterisation
        cases = [(chosen_scene, chosen)]
        if args.stiffness and chosen != "stiffness":
            cases.append((chosen_scene, "stiffness"))
        for case_scene, parameterisation in cases:
            for row in posterior_rows(case_scene, peaks, parameterisation, args.seed):
                evidence = ("" if row['log_evidence'] is None
                            else format(row['log_evidence'], '.2f'))
                print(f"{row['scene']:28s} {row['parameterisation']:30s} {row['method']:26s} "
                      f"{row['ran']:10s} {row['ndim']} {row['posterior_s']:8.2f} "
                      f"{row['fit_s']:7.2f} {row['n_evaluations']:7d} "
                      f"{row['error_sd']:7.3f} {row['noise_sd']:6.3f} "
                      f"{'' if row['pareto_k'] is None else format(row['pareto_k'], '.2f'):>6s} "
                      f"{evidence:>10s}",
                      flush=True)
    banana = banana_case()
    print(f"poor proposal (3-D banana): {banana.message}; accepted: {banana.accepted} "
          f"(the fallback to emcee triggers when not)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
