"""``monofit demo`` before and after the fast comparison:
``python tests/helpers/bench_fit_demo.py [--seed N]``.

The timing itself is :func:`monofit._bench.demo_bench.demo_before_after` (``monofit
bench`` prints the same line); warmed up first. Numbers only: nothing here asserts a timing.
"""
from __future__ import annotations

import argparse
import sys

from monofit._bench.bench_fit import warm_up
from monofit._bench.demo_bench import demo_before_after


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    warm_up()
    print(demo_before_after(args.seed))
    return 0


if __name__ == "__main__":
    sys.exit(main())
