"""Time the fast route to broadened lines against the windows of the whole response, in
one process, on the lines a fit of silica-isolated meets (spread 0.1, loss factor 0.02,
every pole below 400 MHz at 2 to 30 um):

    python tests/helpers/bench_broadened_lines.py

Prints the seconds per line of `broadened_line` and `broadened_lines` and their ratio, and
the largest disagreement as a fraction of the half width.
"""
from __future__ import annotations

import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from helpers.paths import ROOT
from monofit import load_scene
from monofit.models import DispersionError, solve
from monofit.models.broadening import broadened_line, broadened_lines


def main() -> None:
    scene = load_scene(ROOT / "data_synthetic" / "scenes" / "silica-isolated.toml")
    mean = dataclasses.replace(scene.monolayer, loss_factor=0.02)
    mono = dataclasses.replace(mean, stiffness_spread=0.1)
    k, f, w = [], [], []
    for lam in (2e-6, 4e-6, 6e-6, 10e-6, 14e-6, 20e-6, 30e-6):
        poles = solve(mean, [2 * math.pi / lam], "elastic-full", leaky=True).f_Hz[0]
        for p in poles[np.isfinite(poles) & (poles.real < 4e8)]:
            k.append(2 * math.pi / lam)
            f.append(p.real)
            w.append(p.imag)
    start = time.perf_counter()
    fast = broadened_lines(mono, k, f, width_Hz=w)
    t_fast = time.perf_counter() - start
    start = time.perf_counter()
    slow = []
    for args in zip(k, f):
        try:
            slow.append(broadened_line(mono, *args))
        except DispersionError:
            slow.append(complex(np.nan, np.nan))
    t_slow = time.perf_counter() - start
    slow = np.array(slow)
    both = np.isfinite(slow) & np.isfinite(fast)
    re = np.max(np.abs(fast.real - slow.real)[both] / slow.imag[both])
    im = np.max(np.abs(fast.imag - slow.imag)[both] / slow.imag[both])
    n = len(k)
    print(f"{n} lines: broadened_line {t_slow / n:.4f} s a line, broadened_lines "
          f"{t_fast / n:.5f} s a line, ratio {t_slow / t_fast:.1f}")
    print(f"{int(both.sum())} lines found by both: |d Re f| <= {re:.4f}, |d Im f| <= {im:.4f} "
          "of the half width")


if __name__ == "__main__":
    main()
