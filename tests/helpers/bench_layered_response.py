"""Cost of the layered surface response in a trace simulation:
``python tests/helpers/bench_layered_response.py [SCENE.toml]``.

For each grating period of the scene (default: the film scene polystyrene-on-aluminium-glass)
the response is evaluated as `monofit.studies.synth_traces.simulate_trace` evaluates it: on
the real-FFT grid of a record four times as long as the trace (a power of two of samples
dt apart), at omega - i epsilon with epsilon times the grid length = 12 (the constants of
that module), with the scene's films and on the bare half-space (the same springs), in the
same process. Prints per period the number of frequencies, of sublayers of each film and
both times (best of `--repeats`), then the totals and their ratio, and the cost of the
whole simulated trace (`simulate_trace`, which also fits the noiseless signal once) for
scale. A script of the source checkout, not part of the installed package.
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
from monofit.models.layered_outgoing import H_SUB_MAX
from monofit.studies.synth import record_length_s, synthesis_model
from monofit.studies.synth_traces import default_settings, simulate_trace

__all__ = ["main"]

DEFAULT = (Path(__file__).resolve().parents[2] / "data_synthetic" / "scenes"
           / "polystyrene-on-aluminium-glass.toml")
#: As in monofit.studies.synth_traces: epsilon T_grid and T_grid / T_record.
EPSILON_T = 12.0
GRID_OVER_RECORD = 4


def _best(fn, repeats):
    best = math.inf
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene", nargs="?", default=str(DEFAULT))
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    scene = load_scene(args.scene)
    mono = scene.monolayer
    bare = dataclasses.replace(mono, layers=())
    model = synthesis_model(scene)
    settings = default_settings(scene)
    dt = settings.sampling_interval_s
    print(f"{scene.name}: model {model}, {len(mono.layers)} film(s), dt = {dt:.3g} s")
    print(f"{'lambda_um':>9} {'n_f':>6} {'n_sub':>6} {'layered_ms':>11} {'bare_ms':>9} "
          f"{'ratio':>6}")
    total_layered = total_bare = 0.0
    for k in scene.measurement.k_rad_per_m:
        record = settings.record_s or record_length_s(scene, k)
        n = int(round(record / dt))
        n_grid = 1 << int(math.ceil(math.log2(GRID_OVER_RECORD * n)))
        epsilon = EPSILON_T / (n_grid * dt)
        f = np.fft.rfftfreq(n_grid, dt)
        x_max = abs((2 * math.pi * f[-1] - 1j * epsilon) / (mono.substrate.c_T * k)) ** 2
        n_sub = []
        for layer in mono.layers:
            m = layer.material.shear_modulus / mono.substrate.shear_modulus
            d = layer.material.density / mono.substrate.density
            w = math.sqrt(max(1.0, 1.0 + x_max * d / m))     # an upper bound of |b|
            n_sub.append(max(1, math.ceil(k * layer.thickness * w / H_SUB_MAX)))
        t_layered = _best(lambda: response(mono, [k], f, model, decay_per_s=epsilon),
                          args.repeats)
        t_bare = _best(lambda: response(bare, [k], f, model, decay_per_s=epsilon),
                       args.repeats)
        total_layered += t_layered
        total_bare += t_bare
        print(f"{2 * math.pi / k * 1e6:9.1f} {f.size:6d} {'/'.join(map(str, n_sub)):>6} "
              f"{1e3 * t_layered:11.2f} {1e3 * t_bare:9.2f} {t_layered / t_bare:6.2f}")
    print(f"total: layered {total_layered:.3f} s, bare {total_bare:.3f} s, "
          f"ratio {total_layered / total_bare:.2f}")
    rng = np.random.default_rng(0)
    k = float(scene.measurement.k_rad_per_m[0])
    t_trace = _best(lambda: simulate_trace(scene, k, settings, rng), 1)
    print(f"for scale: one whole simulate_trace at lambda = {2 * math.pi / k * 1e6:.1f} um "
          f"takes {t_trace:.3f} s")


if __name__ == "__main__":
    main()
