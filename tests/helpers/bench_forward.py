"""Speed against error of the forward model: ``python tests/helpers/bench_forward.py``.

All branches of ``elastic-full`` for the interacting silica monolayer of the paper at 200
wavenumbers from 0.05 to 1.5 times the wavenumber of its highest avoided crossing (the
omega_RH resonance meeting the Rayleigh line), against the straightforward baseline of the
issue, run in the same process: for each k, the paper's determinant (Eq. DRdet) at 400
frequencies evenly spaced in (0, c_T k], then ``scipy.optimize.brentq`` on every sign change.
Prints both times and their ratio, the roots each finds and the largest error of each against
a converged reference (a dense scan with bracketing refinement of the printed determinant,
tests/helpers/reference.py), and the cost of monofit in units of one batched evaluation of the
determinant at all 200 wavenumbers.

A script of the source checkout, beside the baseline and the reference it runs
(tests/helpers/reference.py), not part of the installed package.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

if __package__ in (None, ""):  # run as a script (python tests/helpers/NAME.py)
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from helpers import reference
from monofit.inference.timing import call_times
from monofit.models import Layer, Material, Monolayer, resonances, solve
from monofit.models.elastic import dynamic_stiffness
from monofit.models.spheres import sphere_block

__all__ = ["main"]


def _best_of(fn, repeats):
    """(shortest, median) wall time of `repeats` calls of `fn`, and its result."""
    times = call_times(fn, repeats, warm_up=False)
    return float(times.min()), float(np.median(times)), fn()


def _match(found, reference):
    """Largest relative error of `found` against `reference` (nearest root) and how many of
    the reference roots `found` misses (no root within 1e-6 relative)."""
    if reference.size == 0:
        return 0.0, 0, found.size
    if found.size == 0:
        return 0.0, reference.size, 0
    rel = np.abs(found[:, None] / reference[None, :] - 1)
    err = float(rel.min(axis=1).max())
    missed = int(np.sum(rel.min(axis=0) > 1e-6))
    spurious = int(np.sum(rel.min(axis=1) > 1e-6))
    return err, missed, spurious


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python tests/helpers/bench_forward.py",
                                     description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n-k", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=20, help="repeats of the fast solve")
    parser.add_argument("--reference-every", type=int, default=1,
                        help="compare with the converged reference at every n-th k (slow: "
                             "about 0.3 s per k)")
    args = parser.parse_args(argv)
    ref = reference

    silica = Material(2200.0, 73e9, 0.17)
    mono = Monolayer.from_adhesion(silica, silica, 1.08e-6, 0.063)
    r = resonances(mono)
    k_rh = 2 * math.pi * r["f_RH_Hz"] / r["c_R_m_per_s"]
    k = np.linspace(0.05, 1.5, args.n_k) * k_rh
    c_T = mono.substrate.c_T

    solve(mono, k)                                            # warm up
    fast_best, fast_median, disp = _best_of(lambda: solve(mono, k), args.repeats)
    unverified_best, _, _ = _best_of(lambda: solve(mono, k, verify=False), args.repeats)
    base_best, _, base = _best_of(lambda: ref.baseline_roots(mono, k), 1)
    vec_best, _, _ = _best_of(lambda: ref.baseline_roots_vectorized(mono, k), 3)

    # One batched determinant of the 5x5 dynamic stiffness at all n_k wavenumbers.
    block = sphere_block(mono, k, "effective")
    omega_probe = 0.5 * c_T * k
    unit, _, _ = _best_of(lambda: np.linalg.det(dynamic_stiffness(mono, k, omega_probe, block)),
                          max(args.repeats, 50))

    ours = [row[np.isfinite(row)] for row in disp.omega]
    n_ours = sum(r.size for r in ours)
    n_base = sum(r.size for r in base)
    print(f"elastic-full, interacting silica, {args.n_k} k in [0.05, 1.5] k_RH "
          f"(k_RH = {k_rh:.4g} rad/m)")
    print(f"  monofit             {1e3 * fast_best:9.3f} ms (median {1e3 * fast_median:.3f}), "
          f"{n_ours} roots, with the Wittrick-Williams count check")
    print(f"  monofit, no check   {1e3 * unverified_best:9.3f} ms")
    print(f"  baseline (loop)     {1e3 * base_best:9.1f} ms, {n_base} roots   "
          f"ratio {base_best / fast_best:7.1f}x")
    print(f"  baseline (batched)  {1e3 * vec_best:9.1f} ms                 "
          f"ratio {vec_best / fast_best:7.1f}x")
    print(f"  cost of monofit = {fast_best / unit:.1f} batched determinant evaluations at all "
          f"{args.n_k} k ({1e6 * unit:.1f} us each)")
    # The same solve on a substrate coated with 100 nm of aluminium, same springs.
    coated = dataclasses.replace(mono, layers=(Layer(100e-9, Material(2700.0, 70e9, 0.35)),))
    solve(coated, k)
    layered_best, _, _ = _best_of(lambda: solve(coated, k), args.repeats)
    print(f"  monofit, 100 nm Al film {1e3 * layered_best:9.3f} ms, layered / bare "
          f"{layered_best / fast_best:.2f}")
    leaky_best, _, leaky_disp = _best_of(lambda: solve(mono, k, leaky=True), args.repeats)
    n_leaky = int(np.sum(np.isfinite(leaky_disp.omega.real) & (leaky_disp.omega.imag > 0)))
    print(f"  leaky solve         {1e3 * leaky_best:9.3f} ms, {n_leaky} leaky poles (argument-"
          f"principle count), {leaky_best / fast_best:.2f}x the bound solve")

    # Roots against each other and against the converged reference.
    missed_by_base = sum(_match(b, o)[1] for b, o in zip(base, ours))
    missed_by_ours = sum(_match(o, b)[1] for b, o in zip(base, ours))
    print(f"  roots the baseline misses: {missed_by_base}; roots monofit misses that the "
          f"baseline finds: {missed_by_ours}")
    idx = range(0, args.n_k, args.reference_every)
    worst_ours = worst_base = 0.0
    missed = spurious = 0
    near_line = 0
    for i in idx:
        expected = np.asarray(ref.reference_roots_elastic(mono, float(k[i])))
        e, m, s = _match(ours[i], expected)
        worst_ours, missed, spurious = max(worst_ours, e), missed + m, spurious + s
        worst_base = max(worst_base, _match(base[i], expected)[0])
        near_line += int(np.sum(expected > (1 - 1e-3) * c_T * k[i]))
    print(f"  against the converged reference at {len(idx)} k: largest relative error "
          f"monofit {worst_ours:.2e}, baseline {worst_base:.2e}; monofit missed {missed}, "
          f"spurious {spurious}; reference roots within 1e-3 of c_T k: {near_line}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
