"""The forward cost against its floor (monofit._bench.bench_floor): what the table's
numbers are made of, checked against independent computations (no timing is asserted)."""
from itertools import pairwise

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import brentq

from monofit._bench.bench_floor import N_SETS, floor_table
from monofit.formats.benchmarks import PEAKS_DIR, benchmark_files
from monofit.formats.peaks import read_peaks
from monofit.formats.scene import load_scene
from monofit.models import solve
from monofit.models.elastic import dynamic_stiffness
from monofit.models.spheres import sphere_block

SCENE = "silica-isolated"


@pytest.fixture(scope="module")
def table():
    return floor_table([benchmark_files(SCENE)[0]], PEAKS_DIR, models=("vertical",),
                       repeats=1)


def test_floor_is_its_parts(table):
    row = table.iloc[0]
    assert (row["scene"], row["model"], row["n_sets"]) == (SCENE, "vertical", N_SETS)
    assert row["floor_us"] == pytest.approx(
        row["roots_per_k_set"] * row["evaluations_per_root"] * row["us_per_determinant"],
        rel=1e-12)
    assert row["checked_over_floor"] == pytest.approx(
        row["us_per_k_set_checked"] / row["floor_us"], rel=1e-12)
    assert row["checked_over_target"] == pytest.approx(row["us_per_k_set_checked"] / 5.0,
                                                       rel=1e-12)


def test_roots_and_evaluations_per_root(table):
    """Roots per (k, set): the vertical model of isolated spheres has one or two branches
    below c_T k at each k (the mean of the batch, whose springs vary by 5 %, between); one
    root by brentq on det D from the midpoint brackets needs a handful of evaluations."""
    row = table.iloc[0]
    scene = load_scene(benchmark_files(SCENE)[0])
    k = np.unique(read_peaks(PEAKS_DIR / f"{SCENE}.csv").k_rad_per_m)
    counts = np.sum(np.isfinite(solve(scene.monolayer, k, "vertical").omega), axis=1)
    assert counts.min() - 0.5 <= row["roots_per_k_set"] <= counts.max() + 0.5
    assert 4 <= row["evaluations_per_root"] <= 60


def test_the_determinant_vanishes_at_the_roots():
    """The floor's root finder (brentq on det D, Eq. DRdet) finds the solver's roots: at
    each k, brentq from the midpoint brackets agrees with `solve` to 1e-10 relative."""
    scene = load_scene(benchmark_files(SCENE)[0])
    mono = scene.monolayer
    k = np.unique(read_peaks(PEAKS_DIR / f"{SCENE}.csv").k_rad_per_m)[:4]
    omega = solve(mono, k, "vertical").omega
    for i, row in enumerate(omega):
        roots = np.sort(row[np.isfinite(row)])
        block = sphere_block(mono, k[i:i + 1], "vertical")

        def det(w, i=i, block=block):
            return float(np.linalg.det(dynamic_stiffness(mono, k[i:i + 1], np.array([w]),
                                                         block))[0])

        edges = np.concatenate([[1e-6 * roots[0]], 0.5 * (roots[1:] + roots[:-1]),
                                [mono.substrate.c_T * k[i] * (1 - 1e-9)]])
        found = [brentq(det, a, b, rtol=1e-14) for a, b in pairwise(edges)
                 if det(a) * det(b) < 0]
        assert_allclose(found, roots, rtol=1e-10)
