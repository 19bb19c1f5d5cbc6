"""The stitched model: elastic effective medium below the crossover, discrete lattice on a
rigid base beyond it."""
import numpy as np
from cases import k_crossing
from numpy.testing import assert_allclose

from monofit.models import solve


def test_crossover_is_where_the_models_agree_best(interacting):
    k = np.geomspace(0.1, 4.0, 40) * k_crossing(interacting)
    d = solve(interacting, k, "stitched")
    k_c, mismatch = d.info["crossover_k_rad_per_m"], d.info["crossover_mismatch"]
    assert k_crossing(interacting) <= k_c <= interacting.brillouin_zone_edge
    # Recompute the mismatch at k_c independently of the model's bookkeeping.
    e = solve(interacting, [k_c], "elastic-full")
    r = solve(interacting, [k_c], "rigid-discrete")
    share = np.sum(e.modes[0, :, :2] ** 2, axis=1)
    fe = np.sort(e.omega[0][np.isfinite(e.omega[0]) & (share < 0.5)])
    fr = np.sort(r.omega[0][np.isfinite(r.omega[0])])
    assert_allclose(mismatch, np.max(np.abs(fe / fr - 1)), rtol=1e-12)
    assert mismatch < 0.1
    # Nowhere on a finer grid past the highest crossing do they agree much better.
    grid = np.geomspace(k_crossing(interacting), interacting.brillouin_zone_edge, 200)
    e, r = solve(interacting, grid, "elastic-full"), solve(interacting, grid, "rigid-discrete")
    best = np.inf
    for i in range(grid.size):
        share = np.sum(e.modes[i, :, :2] ** 2, axis=1)
        fe = np.sort(e.omega[i][np.isfinite(e.omega[i]) & (share < 0.5)])
        fr = np.sort(r.omega[i][np.isfinite(r.omega[i])])
        if fe.size == fr.size:
            best = min(best, np.max(np.abs(fe / fr - 1)))
    assert mismatch < 1.2 * best


def test_branches_on_either_side_of_the_crossover(interacting):
    k = np.geomspace(0.1, 4.0, 40) * k_crossing(interacting)
    d = solve(interacting, k, "stitched")
    k_c = d.info["crossover_k_rad_per_m"]
    e = solve(interacting, k, "elastic-full")
    r = solve(interacting, k, "rigid-discrete")
    long = k < k_c
    n = e.omega.shape[1]
    assert_allclose(d.omega[long, :n], e.omega[long], rtol=0, equal_nan=True)
    for i in np.flatnonzero(~long):
        got = d.omega[i][np.isfinite(d.omega[i])]
        share = np.sum(e.modes[i, :, :2] ** 2, axis=1)
        saw = e.omega[i][np.isfinite(e.omega[i]) & (share >= 0.5)]
        expected = np.sort(np.concatenate([r.omega[i][np.isfinite(r.omega[i])], saw]))
        assert_allclose(got, expected, rtol=0)
        assert saw.size == 1            # the Rayleigh-like branch survives


def test_isolated_spheres_need_no_stitch(isolated):
    d = solve(isolated, [1e6], "stitched")
    assert d.info["crossover_mismatch"] < 1e-2


def test_batch_keeps_the_crossover_of_the_base_monolayer(interacting):
    from monofit.models import solve_batch
    from monofit.models.stitched import crossover, stitch

    k = np.geomspace(0.3, 3.0, 12) * k_crossing(interacting)
    springs = {"K_N": np.array([0.8, 1.0, 1.25]) * interacting.K_N}
    batch = solve_batch(interacting, k, "stitched", springs)
    k_c, _ = crossover(interacting)
    for j, K_N in enumerate(springs["K_N"]):
        one, _, _ = stitch(interacting.with_stiffness(K_N=K_N), k, crossover_k=k_c)
        assert_allclose(batch[j, :, : one.shape[1]], one, rtol=1e-13, equal_nan=True)
