"""What the detector's noise model costs and changes on lab traces (prints numbers; no test).

    python tests/helpers/bench_detector_noise.py [REPS] [SEED] [CASE ...]
    python tests/helpers/bench_detector_noise.py 10 3 control lab

silica-isolated at 3 um, the lab benchmark's cases (``control``, ``lab``, ``spots``), REPS
draws of the simulator's noise each, every draw extracted twice in this process as
``monofit extract`` does (defaults, from ``settling_start``): as installed, and with the
detector's noise model turned off (:func:`monofit.extraction._detector_noise.
choose_noise_model` answering None: the autoregressive model states the sigmas, as before
the detector's model). Prints the CPU seconds per trace of either and their ratio, whether
every line's frequency is the same in both (it must be: the model changes sigmas only), and
the ratio of the 131 MHz line's sigmas (with over without).
"""
import dataclasses
import sys
import time
import warnings

import numpy as np

from monofit._bench import lab_extraction_bench as bench
from monofit.extraction import _detector_noise, extract_lines, settling_start
from monofit.formats.benchmarks import SCENES_DIR
from monofit.formats.scene import load_scene
from monofit.studies.synth_traces import default_settings, trace_at

LINE_HZ = 130.93e6


def _extract(time_s, signal):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        start = time.process_time()
        fit = extract_lines(time_s, signal, start_s=settling_start(time_s, signal))
        return fit, time.process_time() - start


def main(argv):
    reps = int(argv[0]) if argv else 10
    seed = int(argv[1]) if len(argv) > 1 else 3
    cases = argv[2:] or ["control", "lab"]
    scene = load_scene(SCENES_DIR / "silica-isolated.toml")
    installed = _detector_noise.choose_noise_model
    for case_name in cases:
        case = bench.case_scene(scene, 3e-6, case_name)
        settings = default_settings(case)
        clean = trace_at(case, 0, dataclasses.replace(settings, snr=1e12), seed=0)
        time_s = clean.time_s
        dt = time_s[1] - time_s[0]
        rng = np.random.default_rng(seed)
        seconds = {"with": 0.0, "without": 0.0}
        same, ratios, chosen = True, [], 0
        for _ in range(reps):
            signal = clean.signal + bench.lab_noise(rng, len(time_s), dt,
                                                    settings.bandwidth_Hz, settings.snr)
            try:
                _detector_noise.choose_noise_model = lambda blocks, phi: None
                before, spent = _extract(time_s, signal)
                seconds["without"] += spent
            finally:
                _detector_noise.choose_noise_model = installed
            after, spent = _extract(time_s, signal)
            seconds["with"] += spent
            chosen += after.noise_cutoff_Hz is not None
            same = same and np.array_equal(before.f_Hz, after.f_Hz)
            if len(after.lines):
                i = int(np.argmin(np.abs(after.f_Hz - LINE_HZ)))
                ratios.append(after.lines[i].sigma_Hz / before.lines[i].sigma_Hz)
        ratios = np.array(ratios)
        print(f"{case_name}: {reps} draws, detector model chosen in {chosen}; CPU per trace "
              f"{seconds['with'] / reps:.3f} s with, {seconds['without'] / reps:.3f} s "
              f"without, ratio {seconds['with'] / seconds['without']:.3f}; lines identical: "
              f"{same}; 131 MHz sigma with / without {ratios.mean():.3f} +- {ratios.std():.3f}")


if __name__ == "__main__":
    main(sys.argv[1:])
