"""Peak memory and time of `extract_lines` on long traces (prints, no test).

    python tests/helpers/bench_extraction_memory.py [--ar1] [N ...]   (default 1e5 1e6 1e7)

Each size runs in its own process (its peak resident memory, ``ru_maxrss``, is its own):
one line of 20 / T FWHM at 0.1 cycles per sample on an exponential background, white noise
(SNR 20), or with ``--ar1`` AR(1) noise of lag-1 correlation 0.9 (the whitened path),
sampled at 1 ns. Printed: samples, lines found, wall time, the time of one
``numpy.fft.rfft`` of the same length in the same process (the baseline) and their ratio,
peak RSS (MB); or the refusal's message when the trace is beyond the bound.
"""
import resource
import subprocess
import sys
import time

import numpy as np


def one(n: int, ar1: bool = False) -> None:
    from monofit.extraction import damped_sinusoids, extract_lines

    dt = 1e-9
    time_s = np.arange(n) * dt
    record = n * dt
    signal = damped_sinusoids(time_s, [0.1 / dt], [20.0 / record], [1.0], [0.3],
                              background="exponential",
                              background_parameters={"offset": 0.1, "amplitude": 2.0,
                                                     "rate_per_s": 3.0 / record})
    noise = np.random.default_rng(1).normal(0.0, 0.05, n)
    if ar1:
        from scipy.signal import lfilter

        noise = lfilter([1.0], [1.0, -0.9], noise * np.sqrt(1 - 0.81))
    signal += noise
    start = time.perf_counter()
    np.fft.rfft(signal)
    baseline = time.perf_counter() - start
    start = time.perf_counter()
    try:
        fit = extract_lines(time_s, signal)
        outcome = f"{len(fit.lines)} lines"
    except ValueError as exc:
        outcome = f"refused: {exc}"
    elapsed = time.perf_counter() - start
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(f"N = {n:>9d}: {elapsed:8.2f} s (rfft {baseline:.4f} s, ratio {elapsed / baseline:8.0f})"
          f", peak RSS {peak_mb:7.0f} MB; {outcome}", flush=True)


if __name__ == "__main__":
    arguments = sys.argv[1:]
    correlated = "--ar1" in arguments
    arguments = [a for a in arguments if a != "--ar1"]
    if arguments and arguments[0] == "--one":
        one(int(float(arguments[1])), correlated)
    else:
        for size in arguments or ["1e5", "1e6", "1e7"]:
            subprocess.run([sys.executable, __file__, "--one", size]
                           + (["--ar1"] if correlated else []), check=False)
