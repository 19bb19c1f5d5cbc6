"""The parameterisation comparison, fast against full, on every benchmark scene:
``python tests/helpers/bench_comparison.py [--scenes a,b]``.

For each scene (its committed peaks),
:func:`monofit.inference.param_choice.compare_parameterisations`
with ``fast=False`` (every candidate searched in full: the path before the fast comparison) and
``fast=True`` (nested optima reused, fewer Latin-hypercube points for one and two free
parameters, decided candidates not searched globally), in the same process, same seed.
Prints each one's chosen candidate, how it was decided, its wall time and the ratio, and
whether both chose the same. Numbers only: nothing here asserts.
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from monofit._bench.bench_fit import warm_up
from monofit.formats.benchmarks import benchmark_files, scene_files
from monofit.formats.peaks import read_peaks
from monofit.formats.scene import load_scene
from monofit.inference.param_choice import compare_parameterisations


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", default=None)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    names = (args.scenes.split(",") if args.scenes
             else [path.stem for path in scene_files()])
    warm_up()
    same_everywhere, ratios = True, []
    for name in names:
        scene_path, peaks_path = benchmark_files(name)
        scene, peaks = load_scene(scene_path), read_peaks(peaks_path)
        runs = {}
        for fast in (False, True):
            clock = time.perf_counter()
            compared = compare_parameterisations(
                scene, peaks, seed=np.random.SeedSequence(args.seed).spawn(2)[0], fast=fast)
            runs[fast] = (compared, time.perf_counter() - clock)
        (full, full_s), (fast, fast_s) = runs[False], runs[True]
        chosen = [c.fits[c.chosen].candidate.name for c in (full, fast)]
        same = chosen[0] == chosen[1]
        same_everywhere &= same
        ratios.append(full_s / fast_s)
        print(f"{name}: full {full_s:6.1f} s -> {chosen[0]!r} ({full.decided_by}); fast "
              f"{fast_s:6.1f} s -> {chosen[1]!r} ({fast.decided_by}); ratio "
              f"{full_s / fast_s:.2f}x; same: {same}", flush=True)
    print(f"same parameterisation on every scene: {same_everywhere}; ratio full / fast "
          f"median {np.median(ratios):.2f}x (min {min(ratios):.2f}, max {max(ratios):.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
