"""Why the stated sigma of a line on a lab trace is what it is (prints numbers; no test).

    python tests/helpers/bench_lab_sigma.py [REPS] [SEED] [CASE] [--no-inflation] [--no-detector]
    python tests/helpers/bench_lab_sigma.py 300 7 control

silica-isolated at 3 um, the lab benchmark's case CASE (``control``, ``lab``, ``spots``:
:data:`monofit._bench.lab_extraction_bench.FEATURES`), REPS draws of the simulator's own
noise (:func:`~monofit._bench.lab_extraction_bench.lab_noise`, generator seeded with SEED),
each extracted as ``monofit extract`` does (defaults, from ``settling_start``). For the
131 MHz sphere line it prints the RMS error and, against it, the mean stated sigma by every
covariance method, and the estimator's own linearised standard deviation under the TRUE
noise, per draw: with J_a the Jacobian through the draw's AR whitening filter W and Sigma
the exact Toeplitz covariance of the simulator's noise (``lab_noise_autocovariance``),

    sd^2 = [(J_a^T J_a)^-1 J_a^T W Sigma W^T J_a (J_a^T J_a)^-1]_ff,

which is what a stated sigma should be; and the spread of the stated (``white``) sigma over
that sd from draw to draw. ``--no-inflation`` states the sigmas without the noise model's own
uncertainty (:func:`monofit.extraction._lines._noise_model_inflation` set to 1), as they
were before it; ``--no-detector`` states them under the autoregressive noise model, without
the detector's (:mod:`monofit.extraction._detector_noise`). About 1 s of CPU a draw.
"""
import dataclasses
import math
import sys
import warnings

import numpy as np
from scipy.linalg import toeplitz

from monofit._bench import lab_extraction_bench as bench
from monofit.extraction import _detector_noise, _lines, _model, extract_lines, settling_start
from monofit.formats.benchmarks import SCENES_DIR
from monofit.formats.scene import load_scene
from monofit.studies.synth_traces import default_settings, trace_at

LINE_HZ = 130.93e6


def true_sd(fit, time_s, autocovariance, index):
    """The linearised sd (Hz) of the frequency of line `index` of `fit` under the noise of
    `autocovariance` (module docstring)."""
    size = int(np.count_nonzero(time_s >= fit.time_origin_s - 1e-6 * fit.sampling_interval_s))
    sigma = toeplitz(autocovariance[:size]) / fit._scale**2
    n = np.arange(size, dtype=float)
    k = len(fit.lines)
    _, jac = _model.model_jacobian(n, fit._theta, k, _model.FIT_FORM[fit.background],
                                   gauss=fit._gauss, pump=fit._pump)
    order = len(fit.noise_ar)
    taps = np.concatenate(([1.0], -np.asarray(fit.noise_ar)))
    whiten = np.zeros((size - order, size))
    for lag, tap in enumerate(taps):
        whiten[np.arange(size - order), np.arange(order, size) - lag] = tap
    columns = whiten @ jac
    bread = np.linalg.pinv(columns.T @ columns)
    covariance = bread @ columns.T @ whiten @ sigma @ whiten.T @ columns @ bread
    _, lines = _model.physical_lines(fit._theta, covariance, k, fit.sampling_interval_s,
                                     scale=fit._scale, gauss=fit._gauss)
    by_frequency = np.argsort(fit._theta[0: 4 * k: 4], kind="stable")
    return math.sqrt(lines[4 * by_frequency[index], 4 * by_frequency[index]])


def main(argv):
    flags = [a for a in argv if a.startswith("--")]
    argv = [a for a in argv if not a.startswith("--")]
    reps = int(argv[0]) if argv else 100
    seed = int(argv[1]) if len(argv) > 1 else 7
    case_name = argv[2] if len(argv) > 2 else "control"
    if "--no-inflation" in flags:
        _lines._noise_model_inflation = lambda setting, fit: np.ones(len(fit.theta))
    if "--no-detector" in flags:
        _detector_noise.choose_noise_model = lambda blocks, phi: None
    scene = load_scene(SCENES_DIR / "silica-isolated.toml")
    case = bench.case_scene(scene, 3e-6, case_name)
    settings = default_settings(case)
    clean = trace_at(case, 0, dataclasses.replace(settings, snr=1e12), seed=0)
    time_s = clean.time_s
    dt = time_s[1] - time_s[0]
    autocovariance = bench.lab_noise_autocovariance(len(time_s), dt, settings.bandwidth_Hz,
                                                    settings.snr)
    rng = np.random.default_rng(seed)
    methods = ("hac", "white", "whittle", "bootstrap")
    errors, stated, truth = [], {m: [] for m in methods}, []
    for _ in range(reps):
        signal = clean.signal + bench.lab_noise(rng, len(time_s), dt, settings.bandwidth_Hz,
                                                settings.snr)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fit = extract_lines(time_s, signal, start_s=settling_start(time_s, signal))
        i = int(np.argmin(np.abs(fit.f_Hz - LINE_HZ))) if len(fit.lines) else -1
        if i < 0 or abs(fit.f_Hz[i] - LINE_HZ) > 5e6:
            continue
        errors.append(fit.f_Hz[i] - LINE_HZ)
        for method in methods:
            stated[method].append(fit.with_uncertainty(method).lines[i].sigma_Hz)
        truth.append(true_sd(fit, time_s, autocovariance, i))
    errors, truth = np.array(errors), np.array(truth)
    rms = math.sqrt(float(np.mean(errors**2)))
    print(f"{case_name}, {len(errors)} of {reps} draws with the line; RMS {rms / 1e3:.1f} kHz, "
          f"bias {errors.mean() / 1e3:+.1f} kHz")
    for name, sigma in [*((m, np.array(stated[m])) for m in methods), ("true sd", truth)]:
        z = np.abs(errors) / sigma
        print(f"{name:10s} mean {sigma.mean() / 1e3:6.1f} kHz, / true sd "
              f"{np.mean(sigma / truth):.3f} +- {np.std(sigma / truth):.3f}, RMS / mean "
              f"{rms / sigma.mean():.3f}, coverage {np.mean(z < 1):.2f} / "
              f"{np.mean(z < 1.959964):.2f}")


if __name__ == "__main__":
    main(sys.argv[1:])
