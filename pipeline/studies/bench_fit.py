"""Speed of the fit: `python -m monofit.studies.bench_fit`.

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

Numbers only: nothing here asserts a timing.
"""
from __future__ import annotations

import argparse
import logging
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

__all__ = ["main"]

_ROOT = Path(__file__).resolve().parent.parent
_SCENE = _ROOT / "data_synthetic" / "scenes" / "silica-interacting.toml"
_PEAKS = _ROOT / "data_synthetic" / "peaks" / "silica-interacting.csv"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m monofit.studies.bench_fit", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scene", default=str(_SCENE), help="scene file (default: %(default)s)")
    parser.add_argument("--peaks", default=None,
                        help="peaks file (default: data_synthetic/peaks/<scene name>.csv, or "
                             "the scene's synthetic peaks when there is none)")
    parser.add_argument("--model", default=None, help="fit with this model (default: the scene's)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--max-steps", type=int, default=None)
    parser.add_argument("--n-walkers", type=int, default=None)
    parser.add_argument("-v", "--verbose", action="store_true", help="log the steps")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(name)s: %(message)s")

    from ..formats.peaks import read_peaks
    from ..formats.scene import load_scene
    from ..inference.posterior import SamplerSettings
    from ..inference.workflow import run_fit
    from .synth import synthesize

    scene = load_scene(args.scene)
    peaks_path = Path(args.peaks) if args.peaks else _ROOT / "data_synthetic" / "peaks" / \
        f"{scene.name}.csv"
    peaks = read_peaks(peaks_path) if peaks_path.exists() else synthesize(scene)
    config = scene.fit
    settings = SamplerSettings(
        n_walkers=args.n_walkers or (config.n_walkers if config else 32),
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
    ratio = timing["posterior"] / (posterior.n_calls * t_batch) if posterior.n_calls else float("nan")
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


if __name__ == "__main__":
    sys.exit(main())
