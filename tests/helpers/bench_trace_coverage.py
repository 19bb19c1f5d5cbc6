"""Coverage of the extraction's stated sigmas on simulated benchmark traces (prints, no test).

    python tests/helpers/bench_trace_coverage.py SCENE REPS PERIODS_UM
    python tests/helpers/bench_trace_coverage.py silica-isolated 100 3,10,24

For each grating period: one noiseless trace of the scene (``simulate_trace`` at SNR 1e12),
then REPS noise draws at SNR 100, each extracted from ``settling_time`` on as the benchmark
datasets are; for every true bound branch (the scene's trace model) the nearest extracted
line's pull (f - f_branch) / sigma: mean, sd and the coverage of the stated 68 % and 95 %
intervals, and the distribution of the line count.

Measured 2026-12-16 on silica-isolated, 100 draws each (binomial se 0.047 / 0.022):
3 um: 130.9 MHz 0.66 / 0.97, 1141.6 MHz 0.70 / 0.93 (mean +0.31); 10 um: 129.1 MHz
0.68 / 0.97, 347.1 MHz 0.59 / 0.96 (mean +0.37; 19 of 100 draws fit a third line);
24 um: 119.6 MHz 0.69 / 0.97, 150.8 MHz (f / c_T k = 0.961) 0.50 / 0.87 (mean -0.80): a
line close to the shear line is biased by the bulk wave arriving at c_T k, which is no
damped sinusoid.
"""
import math
import sys
import time
from pathlib import Path

import numpy as np

from monofit.extraction import extract_lines
from monofit.formats.scene import load_scene
from monofit.models import resonances, solve
from monofit.studies.synth_traces import (
    default_settings,
    settling_time,
    simulate_trace,
    trace_model,
)

if __package__ in (None, ""):  # run as a script (python tests/helpers/NAME.py)
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from helpers.paths import ROOT


def noise_draws(scene, wavelength: float, reps: int, snr: float = 100.0):
    """Pulls of the extracted lines against the true bound branches over `reps` noise draws.

    One noiseless trace of `scene` at `wavelength` (m) (``simulate_trace`` at SNR 1e12,
    generator seed 0), then white noise of sd 1 / `snr` (generator seed 12345), each draw
    extracted from ``settling_time`` on.

    Returns
    -------
    true : ndarray, shape (n_b,)
        The bound branches (Hz) of the scene's trace model at that k.
    pulls : ndarray, shape (reps, n_b)
        (f - f_branch) / sigma of the extracted line nearest each branch (NaN where a draw
        has no line).
    counts : ndarray of int, shape (reps,)
        The number of lines of each draw.
    """
    k = 2 * math.pi / wavelength
    clean = simulate_trace(scene, k, default_settings(scene, snr=1e12), np.random.default_rng(0))
    true = solve(scene.monolayer, [k], model=trace_model(scene)).f_Hz[0]
    true = true[~np.isnan(true)]
    start = settling_time(scene, k)
    rng = np.random.default_rng(12345)
    pulls = np.full((reps, true.size), np.nan)
    counts = np.zeros(reps, dtype=int)
    for draw in range(reps):
        signal = clean.signal + rng.standard_normal(len(clean.signal)) / snr
        fit = extract_lines(clean.time_s, signal, start_s=start)
        counts[draw] = len(fit.lines)
        for j, f_branch in enumerate(true):
            if fit.lines:
                line = fit.lines[int(np.argmin(np.abs(fit.f_Hz - f_branch)))]
                pulls[draw, j] = (line.f_Hz - f_branch) / line.sigma_Hz
    return true, pulls, counts


def main(name: str, reps: int, periods_m: list[float]) -> None:
    scene = load_scene(ROOT / "data_synthetic" / "scenes" / f"{name}.toml")
    c_T = resonances(scene.monolayer)["c_T_m_per_s"]
    for wavelength in periods_m:
        started = time.perf_counter()
        k = 2 * math.pi / wavelength
        true, pulls, counts = noise_draws(scene, wavelength, reps)
        for j, f_branch in enumerate(true):
            z = pulls[:, j]
            z = z[np.abs(z) < 20]                 # the line of this branch, not a neighbour's
            if z.size < reps // 2:                # a branch the probe does not see
                continue
            print(f"{name} {wavelength * 1e6:.0f} um, branch {j} at {f_branch / 1e6:.2f} MHz "
                  f"(f / c_T k = {f_branch / (c_T * k / (2 * math.pi)):.3f}): n {z.size}, "
                  f"mean {z.mean():+.2f}, sd {z.std(ddof=1):.2f}, 68 % covered "
                  f"{np.mean(abs(z) < 1):.3f}, 95 % covered {np.mean(abs(z) < 1.959964):.3f}")
        print(f"   line counts {np.bincount(counts).tolist()}, "
              f"{time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), [float(x) * 1e-6 for x in sys.argv[3].split(",")])
