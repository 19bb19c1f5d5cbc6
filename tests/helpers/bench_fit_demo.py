"""``monofit demo`` before and after issue 14: ``python tests/bench_fit_demo.py [--seed N]``.

What the demo does (the interacting silica fit from its committed peaks and its report
page, into a temporary folder), timed twice in the same process: *before* with the fit's
options of the path before issue 14 (:data:`monofit.studies.bench_fit.BEFORE`, 32 walkers)
patched in, *after* with the defaults. A script of the source checkout (it needs
monofit.reporting, which monofit.studies may not import), not part of the installed package.
Numbers only: nothing here asserts a timing.
"""
from __future__ import annotations

import argparse
import functools
import sys
import tempfile
import time

from monofit.formats.benchmarks import benchmark_files
from monofit.inference import workflow
from monofit.inference.posterior import SamplerSettings
from monofit.reporting.report import generate_reports
from monofit.studies.bench_fit import BEFORE, TARGET_DEMO_S, warm_up


def demo_time(seed: int, before: bool) -> float:
    """Wall time (s) of the demo's fit and report page; `before`: the old fit options."""
    scene, peaks = benchmark_files("silica-interacting")
    original = workflow.fit
    if before:
        workflow.fit = functools.partial(original, settings=SamplerSettings(progress=False),
                                         **BEFORE)
    try:
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            failures = generate_reports([scene], reports_dir=out, seed=seed, refit=True,
                                        echo=lambda message: None, peaks_dir=peaks.parent)
            wall = time.perf_counter() - start
    finally:
        workflow.fit = original
    if failures:
        print(f"demo failed: {failures}")
    return wall


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    warm_up()
    old, new = demo_time(args.seed, True), demo_time(args.seed, False)
    print(f"(c) monofit demo (silica-interacting fit and its report page): before {old:.2f} s, "
          f"after {new:.2f} s, speed-up {old / new:.2f}x; after / target "
          f"{new / TARGET_DEMO_S:.2f} ({'met' if new <= TARGET_DEMO_S else 'missed'} by "
          f"{abs(TARGET_DEMO_S - new):.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
