"""Cost of the ensemble-averaged surface response against the homogeneous one:
``python tests/helpers/bench_ensemble_response.py [--spread S] [--repeats N]``.

The scene silica-isolated at each of its grating periods, on the real-FFT grid a trace
simulation uses (`monofit.studies.synth_traces`: record four times the default trace, dt of
the default settings, omega - i epsilon with epsilon times the grid length = 12), with
``stiffness_spread = S`` (default 0.1) and ``diameter_spread = S / 3``, and without, in the
same process. Prints per period the number of frequencies and both times (best of
`--repeats`), then the totals and their ratio. A script of the source checkout, not part of
the installed package.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import time
from pathlib import Path

import numpy as np

from monofit.formats.scene import load_scene
from monofit.models import response
from monofit.studies.synth import record_length_s
from monofit.studies.synth_traces import default_settings

__all__ = ["main"]

SCENE = (Path(__file__).resolve().parents[2] / "data_synthetic" / "scenes"
         / "silica-isolated.toml")


def _best(fn, repeats):
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spread", type=float, default=0.1)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    scene = load_scene(SCENE)
    plain = scene.monolayer
    spread = dataclasses.replace(plain, stiffness_spread=args.spread,
                                 diameter_spread=args.spread / 3)
    dt = default_settings(scene).sampling_interval_s
    total_plain = total_spread = 0.0
    print(f"{'period_um':>10} {'n_f':>7} {'homogeneous_s':>14} {'ensemble_s':>11}")
    for wavelength in scene.measurement.wavelengths_m:
        k = 2 * math.pi / wavelength
        n = int(round(record_length_s(scene, k) / dt))
        n_grid = 1 << int(math.ceil(math.log2(4 * n)))
        f = np.fft.rfftfreq(n_grid, dt)
        epsilon = 12.0 / (n_grid * dt)
        t_plain = _best(lambda: response(plain, [k], f, decay_per_s=epsilon), args.repeats)
        t_spread = _best(lambda: response(spread, [k], f, decay_per_s=epsilon), args.repeats)
        total_plain += t_plain
        total_spread += t_spread
        print(f"{wavelength * 1e6:10.1f} {f.size:7d} {t_plain:14.4f} {t_spread:11.4f}")
    print(f"total: homogeneous {total_plain:.3f} s, ensemble {total_spread:.3f} s, "
          f"ratio {total_spread / total_plain:.2f}")


if __name__ == "__main__":
    main()
