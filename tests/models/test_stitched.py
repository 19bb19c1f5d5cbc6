"""The stitched model: elastic effective medium below the crossover, discrete lattice on a
rigid base beyond it; elastic-discrete where no stitch exists (strongly bonded spheres)."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers.cases import SILICA, k_crossing, silica
from monofit.models import Material, Monolayer, resonances, solve
from monofit.models.elastic import dynamic_stiffness, mode_count
from monofit.models.spheres import sphere_block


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


# Strongly bonded spheres (sintered or necked particles): sphere-sphere springs from none to
# ten times the sphere-substrate ones.
RATIOS = (0.0, 0.1, 1.0, 3.0, 10.0)


def bonded(shear_ratio, normal_ratio):
    """The silica monolayer with G_S = shear_ratio K_S and G_N = normal_ratio K_N."""
    base = silica(True)
    return base.with_stiffness(G_S=shear_ratio * base.K_S, G_N=normal_ratio * base.K_N)


def crossings(mono):
    """Lowest and highest wavenumber where a contact resonance meets the Rayleigh line."""
    r = resonances(mono)
    f = [r[key] for key in ("f_N_Hz", "f_RH_Hz", "f_HR_Hz") if r[key] > 0]
    return 2 * np.pi * min(f) / r["c_R_m_per_s"], 2 * np.pi * max(f) / r["c_R_m_per_s"]


def rayleigh_like(d):
    """Per row, the elastic branch of largest substrate share (NaN where none)."""
    share = np.where(np.isfinite(d.omega), np.sum(d.modes[..., :2] ** 2, axis=-1), -1.0)
    return d.omega[np.arange(d.k.size), np.argmax(share, axis=1)]


@pytest.mark.parametrize("normal_ratio", RATIOS)
@pytest.mark.parametrize("shear_ratio", RATIOS)
def test_bonded_spheres_answer_complete_and_continuous(shear_ratio, normal_ratio):
    mono = bonded(shear_ratio, normal_ratio)
    k_edge, c_T = mono.brillouin_zone_edge, mono.substrate.c_T
    k = np.geomspace(0.01, 0.98, 200) * k_edge
    d = solve(mono, k, "stitched")
    formulation = d.info["formulation"]
    if shear_ratio <= 0.1:
        assert formulation == "stitch"
    if shear_ratio >= 3:
        assert formulation == "elastic-discrete"
        assert d.info["reason"]
    omega = d.omega
    n = np.sum(np.isfinite(omega), axis=1)
    # Real roots first, ascending, then NaN padding only.
    assert np.all(np.isnan(omega) == (np.arange(omega.shape[1])[None, :] >= n[:, None]))
    assert np.all(np.diff(omega, axis=1)[np.isfinite(omega[:, 1:])] > 0)
    # Count: branches are born on the shear line and none is lost; at short wavelengths
    # every rigid-base branch is there plus the Rayleigh-like one.
    assert np.all(np.diff(n) >= 0)
    n_rigid = np.sum(np.isfinite(solve(mono, k, "rigid-discrete").omega), axis=1)
    short = k >= 0.6 * k_edge
    assert_allclose(n[short], n_rigid[short] + 1, rtol=0)
    # Continuity away from the crossover: no branch moves faster than the shear wave
    # (measured: at most c_R / c_T = 0.906 of it, the Rayleigh-like branch).
    step = np.ones(k.size - 1, bool)
    if formulation == "stitch":
        k_c = d.info["crossover_k_rad_per_m"]
        step = ~((k[:-1] < k_c) & (k[1:] >= k_c))
    step &= n[1:] == n[:-1]
    jump = np.nan_to_num(np.abs(np.diff(omega, axis=0))[step])
    assert np.all(jump <= c_T * np.diff(k)[step][:, None])


@pytest.mark.parametrize("normal_ratio", RATIOS)
@pytest.mark.parametrize("shear_ratio", RATIOS)
def test_bonded_spheres_agree_with_each_side(shear_ratio, normal_ratio, rng):
    """Element by element: elastic-full below the crossover, rigid-discrete beyond it.

    For a stitch exactly (that is its definition). For ``elastic-discrete`` to the size of
    what each side neglects: below half the lowest crossing the long-wave expansion of the
    lattice springs, whose leading relative frequency error is (k D)^2 / 24 for a pure
    lattice branch (bound: (k D)^2 / 12); for rigid-base branches far below the Rayleigh
    line (omega <= c_R k / 2: quasi-static substrate) the substrate compliance, at most
    K / (mu k A) relative in omega^2 against the contact springs (bound: that, in omega;
    measured at most 0.48 of it).
    """
    mono = bonded(shear_ratio, normal_ratio)
    k_edge = mono.brillouin_zone_edge
    k = np.geomspace(0.001, 0.98, 150) * k_edge
    d = solve(mono, k, "stitched")
    full = solve(mono, k, "elastic-full")
    rigid = solve(mono, k, "rigid-discrete")
    if d.info["formulation"] == "stitch":
        long = k < d.info["crossover_k_rad_per_m"]
        n = full.omega.shape[1]
        assert_allclose(d.omega[long, :n], full.omega[long], rtol=0, equal_nan=True)
        expected = np.concatenate([rigid.omega, rayleigh_like(full)[:, None]], axis=1)
        expected = np.sort(expected[~long], axis=1)
        got = d.omega[~long]
        assert_allclose(got, expected[:, :got.shape[1]], rtol=0, equal_nan=True)
        return
    k_lo, _ = crossings(mono)
    low = k <= 0.5 * k_lo
    assert_allclose(np.sum(np.isfinite(d.omega[low]), axis=1),
                    np.sum(np.isfinite(full.omega[low]), axis=1), rtol=0)
    n = min(d.omega.shape[1], full.omega.shape[1])
    bound = (k[low] * mono.diameter) ** 2 / 12
    error = np.abs(d.omega[low, :n] / full.omega[low, :n] - 1)
    assert np.all(np.nan_to_num(error) <= bound[:, None])
    c_R = resonances(mono)["c_R_m_per_s"]
    compliance = max(mono.K_N, mono.K_S) / (mono.substrate.shear_modulus * k
                                            * mono.area_per_sphere)
    compared = 0
    for i in range(k.size):
        far = np.isfinite(rigid.omega[i]) & (rigid.omega[i] <= 0.5 * c_R * k[i])
        got = d.omega[i][np.isfinite(d.omega[i])]
        for f in rigid.omega[i][far]:
            assert np.min(np.abs(got / f - 1)) <= compliance[i]
            compared += 1
    assert compared >= 30
    # The count, independently of the solver: negative eigenvalues of the assembled
    # dynamic stiffness (discrete lattice) at random frequencies below c_T k.
    c_T = mono.substrate.c_T
    for i in range(0, k.size, 15):
        omegas = np.sort(rng.uniform(0, 1, 20)) * c_T * k[i]
        block = sphere_block(mono, np.full(omegas.size, k[i]), "discrete")
        counts = mode_count(dynamic_stiffness(mono, np.full(omegas.size, k[i]), omegas, block))
        below = np.sum(d.omega[i][None, :] < omegas[:, None], axis=1)
        assert np.all(counts == below)


def test_no_stitch_raises_in_crossover_and_says_why():
    from monofit.models import DispersionError
    from monofit.models.stitched import crossover, plan

    mono = bonded(3.0, 3.0)
    with pytest.raises(DispersionError, match="no crossover"):
        crossover(mono)
    p = plan(mono)
    assert p.formulation == "elastic-discrete" and np.isnan(p.crossover_k)
    d = solve(mono, [1e6], "stitched")
    assert d.info == {"formulation": "elastic-discrete", "reason": p.reason}


def test_elastic_discrete_limits(isolated):
    """Isolated spheres: no lattice, so it is elastic-full. A very stiff substrate: it is
    rigid-discrete, to the substrate's compliance K / (mu k A)."""
    k = np.geomspace(0.01, 1.0, 30) * isolated.brillouin_zone_edge
    assert_allclose(solve(isolated, k, "elastic-discrete").omega,
                    solve(isolated, k, "elastic-full").omega, rtol=1e-14, equal_nan=True)
    hard = Material(density=SILICA.density, youngs_modulus=1e8 * SILICA.youngs_modulus,
                    poisson_ratio=SILICA.poisson_ratio)
    mono = bonded(3.0, 3.0)
    mono = Monolayer(mono.sphere, hard, mono.diameter, mono.area_per_sphere,
                     mono.K_N, mono.K_S, mono.G_N, mono.G_S)
    d = solve(mono, k, "elastic-discrete")
    r = solve(mono, k, "rigid-discrete")
    share = np.sum(d.modes[..., :2] ** 2, axis=-1)
    sphere = np.sort(np.where(share < 0.5, d.omega, np.nan), axis=1)[:, :3]
    compliance = max(mono.K_N, mono.K_S) / (hard.shear_modulus * k * mono.area_per_sphere)
    assert np.all(np.abs(sphere / r.omega - 1) <= compliance[:, None])
    assert_allclose(sphere, r.omega, rtol=1e-6)


def test_batch_rows_past_their_own_crossing_keep_every_branch(interacting):
    """Rows of a batch keep the crossover of the base monolayer; a row whose own crossing
    lies past it still has every rigid-base branch plus the Rayleigh-like one there."""
    from monofit.models import solve_batch
    from monofit.models.stitched import crossover

    k_c, _ = crossover(interacting)
    k = np.geomspace(0.3, 3.0, 60) * k_crossing(interacting)
    springs = {"G_S": np.array([0.8, 1.0, 1.1, 1.25, 1.5]) * interacting.G_S}
    omega = solve_batch(interacting, k, "stitched", springs)
    n_rigid = np.sum(np.isfinite(solve_batch(interacting, k, "rigid-discrete", springs)), axis=2)
    n = np.sum(np.isfinite(omega), axis=2)
    assert_allclose(n[:, k >= k_c], n_rigid[:, k >= k_c] + 1, rtol=0)
