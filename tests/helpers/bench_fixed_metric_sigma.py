"""Whether the sigmas of a fixed noise metric are calibrated on the lab benchmark's 3 um
control traces (prints numbers; no test).

    python tests/helpers/bench_fixed_metric_sigma.py REPS SEED CASE [white]
    python tests/helpers/bench_fixed_metric_sigma.py 40 20261217 lab

silica-isolated at 3 um, the lab benchmark's case CASE (``control``: no pre-trigger
record; ``lab``: 137 pre-trigger samples), REPS draws of the simulator's own noise
(:func:`monofit._bench.lab_extraction_bench.lab_noise`, generator seeded with SEED; with
``white`` white noise of the same variance instead), each fitted from ``settling_start``
under the fixed noise metrics of ``tests/helpers/spread_centre_fixed_metric.py`` (``pre``:
the detector model fitted to the pre-trigger samples alone, where the trace has them;
``true``: the simulator's corner, its level from the pre-trigger samples, or the true
level without them) and by the default extraction. For the 131 MHz line: the bias, the
sd of the errors, the mean stated sigma, RMS / mean sigma and the 68 / 95 % coverage.
"""
import dataclasses
import math
import sys
import warnings
from pathlib import Path

import numpy as np

from monofit._bench import lab_extraction_bench as bench
from monofit.extraction import _lines, extract_lines, settling_start
from monofit.formats.benchmarks import SCENES_DIR
from monofit.formats.scene import load_scene
from monofit.studies.synth_traces import default_settings, trace_at

sys.path.insert(0, str(Path(__file__).resolve().parent))
from spread_centre_fixed_metric import TRUE_CUTOFF_HZ, fixed_metric_fit, fixed_noise

LINE_HZ = 130.93e6


def main(argv):
    reps, seed, case_name = int(argv[0]), int(argv[1]), argv[2]
    white = len(argv) > 3 and argv[3] == "white"
    scene = load_scene(SCENES_DIR / "silica-isolated.toml")
    case = bench.case_scene(scene, 3e-6, case_name)
    settings = default_settings(case)
    clean = trace_at(case, 0, dataclasses.replace(settings, snr=1e12), seed=0)
    time_s = clean.time_s
    dt = time_s[1] - time_s[0]
    level = 1.0 / settings.snr  # sd of lab_noise (its c_0 = 1 / snr^2)
    rng = np.random.default_rng(seed)
    found = {"default": [], "pre": [], "true": []}
    for _ in range(reps):
        noise = (level * rng.standard_normal(len(time_s)) if white else
                 bench.lab_noise(rng, len(time_s), dt, settings.bandwidth_Hz, settings.snr))
        signal = clean.signal + noise
        start = settling_start(time_s, signal)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fit = extract_lines(time_s, signal, start_s=start)
            detection = _lines._detect(time_s, signal, "exponential", start, None, None, 8,
                                       0.01)
            ways = {"default": (fit.f_Hz, fit.sigma_Hz)}
            cutoff_true = 4.0 if white else TRUE_CUTOFF_HZ * dt  # 4: flat to 6 %, white
            if detection.pretrigger is not None:
                nu, variance = fixed_noise(detection, None)
                ways["pre"] = fixed_metric_fit(detection, nu, variance)[:2]
                nu, variance = fixed_noise(detection, cutoff_true)
            else:
                nu, variance = cutoff_true, (level / detection.scale) ** 2
            ways["true"] = fixed_metric_fit(detection, nu, variance)[:2]
        for name, (f, sigma) in ways.items():
            i = int(np.argmin(np.abs(f - LINE_HZ))) if len(f) else -1
            if i >= 0 and abs(f[i] - LINE_HZ) < 5e6:
                found[name].append((f[i] - LINE_HZ, sigma[i]))
    print(f"{case_name}{' (white noise)' if white else ''}, {reps} draws, seed {seed}")
    for name, rows in found.items():
        if not rows:
            continue
        errors, sigma = np.array(rows).T
        z = np.abs(errors) / sigma
        rms = math.sqrt(float(np.mean(errors**2)))
        print(f"{name:8s} {len(errors):3d} lines  bias {errors.mean() / 1e3:+6.1f} kHz  sd "
              f"{errors.std(ddof=1) / 1e3:5.1f}  mean sigma {sigma.mean() / 1e3:5.1f}  "
              f"RMS / sigma {rms / sigma.mean():.2f}  coverage {np.mean(z < 1):.2f} / "
              f"{np.mean(z < 1.959964):.2f}")


if __name__ == "__main__":
    main(sys.argv[1:])
