"""Warm starts of the elastic solver: the warm answer is the cold one.

A warm start only changes where the refinement of each root begins (`models.elastic`,
`models._kernels.interval_roots`); which roots exist is decided as without it. So along
parameter walks, each call warm-started from the previous one must return the same branches
as a cold call: the same number at every wavenumber (compared exactly) and the same
frequencies to the refinement's tolerance (4 ulps on x = (omega / c_T k)^2: 1e-13 relative
on omega is asserted), through an avoided crossing and where a branch leaves the bound
region at the shear line c_T k. Bad guesses (anywhere below c_T k, or none) give the cold
answer too.
"""
import math
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from helpers.cases import silica
from monofit.formats.scene import load_scene
from monofit.models import resonances, solve, solve_batch

SCENES = Path(__file__).resolve().parents[2] / "data_synthetic" / "scenes"
RTOL = 1e-13


def _same(warm, cold, rtol=RTOL):
    assert_array_equal(np.isnan(warm), np.isnan(cold))
    assert_allclose(warm, cold, rtol=rtol, atol=0, equal_nan=True)


def _walk(mono, k, factors, model, name="K_N"):
    """(warm, cold) omega of `solve` along springs[name] = factor * the monolayer's, each
    warm call started from the previous warm answer, shape (n_steps, n_k, n_max)."""
    base = getattr(mono, name)
    warm, cold, previous = [], [], None
    for factor in factors:
        springs = {name: np.full(k.size, base * factor)}
        c = solve(mono, k, model, springs=springs).omega
        w = solve(mono, k, model, springs=springs, warm_start=previous).omega
        _same(w, c)
        previous = w
        warm.append(w)
        cold.append(c)
    return warm, cold


def test_walk_through_avoided_crossing_and_shear_line():
    """K_N walked from a quarter to four times its value at wavenumbers near where the
    vertical resonance meets the Rayleigh line: the resonance passes through the Rayleigh
    branch (an avoided crossing) and then above c_T k, where the upper branch leaves."""
    mono = silica(interacting=False)
    r = resonances(mono)
    k_cross = 2 * math.pi * r["f_N_Hz"] / r["c_R_m_per_s"]
    k = k_cross * np.array([0.7, 0.9, 1.0, 1.1, 1.4])
    factors = np.geomspace(0.25, 4.0, 61)
    warm, cold = _walk(mono, k, factors, "vertical")
    # The walk covers both events: a branch appears/disappears at some k ...
    counts = np.array([np.sum(np.isfinite(c), axis=1) for c in cold])   # (n_steps, n_k)
    assert np.any(np.diff(counts, axis=0) != 0)
    # ... and the uncoupled vertical resonance sqrt(K_N / m) passes the Rayleigh line (the
    # avoided crossing) and the shear line at every k of the walk.
    omega_n = 2 * math.pi * r["f_N_Hz"] * np.sqrt(factors[[0, -1]])
    assert np.all(omega_n[0] < r["c_R_m_per_s"] * k)
    assert np.all(omega_n[1] > r["c_T_m_per_s"] * k)


@pytest.mark.parametrize("model", ["elastic-full", "elastic-longwave"])
def test_walk_interacting_all_branches(model):
    """The interacting monolayer (three sphere modes, rotation included): K_S walked."""
    mono = silica(interacting=True)
    k = np.geomspace(2e5, 2e7, 9)
    _walk(mono, k, np.geomspace(0.3, 3.0, 31), model, name="K_S")


def test_walk_on_a_film():
    """A film-coated substrate (the stack's poles join the intervals): K_N walked."""
    scene = load_scene(SCENES / "polystyrene-on-aluminium-glass.toml")
    mono = scene.monolayer
    k = 2 * math.pi / np.geomspace(1e-6, 1e-5, 8)
    _walk(mono, k, np.geomspace(0.5, 2.0, 21), "elastic-full")


def test_any_guess_gives_the_cold_roots():
    """Guesses drawn anywhere below c_T k (seeded), too many or too few per row, still give
    the cold roots: a guess only says where a refinement starts."""
    rng = np.random.default_rng(7)
    mono = silica(interacting=True)
    k = np.geomspace(2e5, 2e7, 12)
    cold = solve(mono, k, "elastic-full").omega
    top = mono.substrate.c_T * k
    for m in (1, cold.shape[1], 7):
        guess = top[:, None] * rng.uniform(0.0, 1.2, size=(k.size, m))
        guess[rng.uniform(size=guess.shape) < 0.2] = np.nan
        _same(solve(mono, k, "elastic-full", warm_start=guess).omega, cold)


def test_batch_warm_start_per_set_and_shared():
    """`solve_batch`: one warm start per parameter set, or one shared by all."""
    rng = np.random.default_rng(3)
    mono = silica(interacting=True)
    k = np.geomspace(3e5, 1e7, 7)
    springs = {"K_N": mono.K_N * np.exp(0.1 * rng.standard_normal(5)),
               "K_S": mono.K_S * np.exp(0.1 * rng.standard_normal(5))}
    cold, modes = solve_batch(mono, k, "elastic-full", springs, return_modes=True)
    moved = {name: v * np.exp(1e-3 * rng.standard_normal(5)) for name, v in springs.items()}
    cold_moved, modes_moved = solve_batch(mono, k, "elastic-full", moved, return_modes=True)
    warm, warm_modes = solve_batch(mono, k, "elastic-full", moved, return_modes=True,
                                   warm_start=cold)
    _same(warm, cold_moved)
    assert_allclose(warm_modes, modes_moved, atol=1e-9, equal_nan=True)
    _same(solve_batch(mono, k, "elastic-full", moved, warm_start=cold[0]), cold_moved)


def test_leaky_mask_keeps_the_cold_answer():
    """With a leaky mask the bound solve is warm-started, the leaky poles are not."""
    mono = silica(interacting=False)
    k = np.geomspace(1e6, 1e7, 5)
    springs = {"K_N": np.array([mono.K_N, 1.01 * mono.K_N])}
    mask = np.array([False, True, False, True, False])
    cold = solve_batch(mono, k, "elastic-full", springs, leaky=mask)
    warm = solve_batch(mono, k, "elastic-full", springs, leaky=mask, warm_start=cold[::-1])
    _same(warm, cold, rtol=1e-10)


def test_bad_warm_start_shape():
    mono = silica(interacting=False)
    k = np.array([1e6, 2e6])
    with pytest.raises(ValueError, match="warm_start"):
        solve(mono, k, "elastic-full", warm_start=np.ones(2))
    with pytest.raises(ValueError, match="warm_start"):
        solve_batch(mono, k, "elastic-full", {"K_N": np.ones(3)},
                    warm_start=np.ones((2, 2, 1)))


def test_warm_refinement_needs_fewer_evaluations(monkeypatch):
    """The guesses are used: a small parameter step (1e-6 relative) costs fewer evaluations
    of the secular function per root than the cold refinement (counted, not timed)."""
    from monofit.models import elastic

    counts = []
    kernel = elastic.interval_roots

    def spy(*args):
        out = kernel(*args)
        counts.append(out[4])
        return out

    monkeypatch.setattr(elastic, "interval_roots", spy)
    mono = silica(interacting=True)
    k = np.geomspace(2e5, 2e7, 12)
    cold = solve(mono, k, "elastic-full").omega
    springs = {"K_N": np.full(k.size, mono.K_N * (1 + 1e-6))}
    counts.clear()
    solve(mono, k, "elastic-full", springs=springs)
    solve(mono, k, "elastic-full", springs=springs, warm_start=cold)
    n_cold, n_warm = (float(np.mean(c)) for c in counts)
    assert n_warm < 0.7 * n_cold


def test_stitched_walk():
    """The stitched model warm-starts its elastic solve: K_N walked on the interacting
    monolayer, across its crossover wavenumber."""
    mono = silica(interacting=True)
    k = np.geomspace(2e5, 3e7, 10)
    crossover = solve(mono, k, "stitched").info["crossover_k_rad_per_m"]
    assert k[0] < crossover < k[-1]
    _walk(mono, k, np.geomspace(0.5, 2.0, 9), "stitched")


@pytest.mark.parametrize("model", ["elastic-full", "vertical", "rigid-discrete"])
def test_batch_without_modes_has_the_same_branches(model):
    """`solve_batch` without `return_modes` skips the mode shapes of a rung: the same
    branches, bit for bit, as with them."""
    rng = np.random.default_rng(5)
    mono = silica(interacting=True)
    k = np.geomspace(3e5, 1e7, 6)
    springs = {"K_N": mono.K_N * np.exp(0.1 * rng.standard_normal(4))}
    with_modes, _ = solve_batch(mono, k, model, springs, return_modes=True)
    assert_array_equal(solve_batch(mono, k, model, springs), with_modes)
