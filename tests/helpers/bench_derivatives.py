"""Cost of the branch derivatives against the forward solve, in one process:
``python tests/helpers/bench_derivatives.py [--n-k N] [--repeat N]``.

For the interacting silica example at `n_k` wavenumbers (0.05 to 1.5 times that of its
highest avoided crossing), `elastic-full`, bound and with the leaky poles: the time of
`monofit.models.solve`, of `monofit.models.branch_derivatives` (all four springs) and of
central differences of the branches (8 solves), each the best of `repeat`, their ratios,
and the largest difference between the derivatives and the differences (relative step
1e-5, in units of omega / (2 K)). Numbers only: nothing here asserts a timing.
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from helpers.cases import k_crossing, silica
from monofit.models import branch_derivatives, solve
from monofit.models.derivatives import SPRINGS


def _best(call, repeat):
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        out = call()
        best = min(best, time.perf_counter() - start)
    return best, out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n-k", type=int, default=200)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    mono = silica(True)
    k = k_crossing(mono) * np.linspace(0.05, 1.5, args.n_k)
    for leaky in (False, True):
        solve(mono, k, "elastic-full", leaky=leaky)            # warm up the kernels
        branch_derivatives(mono, k, "elastic-full", leaky=leaky)
        t_solve, _ = _best(lambda: solve(mono, k, "elastic-full", leaky=leaky), args.repeat)
        t_deriv, d = _best(lambda: branch_derivatives(mono, k, "elastic-full", leaky=leaky),
                           args.repeat)

        def differences():
            out = []
            for name in SPRINGS:
                theta = getattr(mono, name)
                h = 1e-5 * theta
                plus = solve(mono.with_stiffness(**{name: theta + h}), k, "elastic-full",
                             leaky=leaky).omega
                minus = solve(mono.with_stiffness(**{name: theta - h}), k, "elastic-full",
                              leaky=leaky).omega
                out.append((plus - minus) / (2 * h))
            return np.stack(out, axis=-1)

        t_diff, fd = _best(differences, max(1, args.repeat // 2))
        springs = np.array([getattr(mono, name) for name in SPRINGS])
        scale = np.abs(d.omega)[..., None] / (2 * springs)
        worst = np.nanmax(np.abs(d.d_omega - fd) / scale)
        print(f"elastic-full {'with leaky poles' if leaky else 'bound'}, {k.size} wavenumbers: "
              f"solve {t_solve * 1e3:.1f} ms, derivatives {t_deriv * 1e3:.1f} ms "
              f"({t_deriv / t_solve:.2f} solves), central differences {t_diff * 1e3:.1f} ms "
              f"({t_diff / t_solve:.2f} solves); derivatives against differences "
              f"{worst:.2g} of omega / (2 K)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
