"""Parameter sets on different substrates solved together (`models.solve_batch_substrates`):
each row on its own half-space gives, to the last bit, the branches of its set solved alone
(`models.leaky.RowSubstrates`), and the k -> 0 pole of each substrate's closed form."""
import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from helpers.cases import SILICA, silica
from monofit.inference.params import material_from_speeds
from monofit.models import solve, solve_batch, solve_batch_substrates

#: Speeds 0.5 % below, at and 0.7 % above silica's, and a softer shear speed alone (another
#: Poisson ratio): four substrates, four kappas.
FACTORS = ((0.995, 0.995), (1.0, 1.0), (1.007, 1.007), (1.0, 0.97))


def _monolayers(loss=0.03, interacting=False):
    base = dataclasses.replace(silica(interacting), loss_factor=loss)
    return [dataclasses.replace(base, substrate=material_from_speeds(
        SILICA.density, SILICA.c_L * a, SILICA.c_T * b)) for a, b in FACTORS]


@pytest.mark.parametrize("model", ["elastic-longwave", "elastic-full"])
def test_every_set_gets_the_branches_of_its_own_solve(model):
    monolayers = _monolayers(interacting=model == "elastic-full")
    k = 2 * np.pi / np.array([2e-6, 5e-6, 12e-6, 24e-6])
    springs = {"K_N": np.array([990.0, 1000.0, 1010.0, 995.0]),
               "K_S": np.array([900.0, 880.0, 910.0, 905.0])}
    omega, modes = solve_batch_substrates(monolayers, k, model, springs, return_modes=True,
                                          leaky=True)
    for i, mono in enumerate(monolayers):
        alone, alone_modes = solve_batch(mono, k, model,
                                         {n: v[i:i + 1] for n, v in springs.items()},
                                         return_modes=True, leaky=True)
        n = alone.shape[-1]
        assert_array_equal(omega[i, :, :n], alone[0])
        assert_array_equal(modes[i, :, :n], alone_modes[0])
        assert np.all(np.isnan(omega[i, :, n:]))


def test_the_normal_incidence_pole_follows_each_substrate():
    # k -> 0: the vertical resonance radiates a P wave at normal incidence,
    # omega^2 - i Gamma omega - omega_N^2 = 0 with Gamma = m omega_N^2 / (A rho c_L), so the
    # pole's width follows each set's own c_L (lossless contacts: solved with their bound
    # branches, one set at a time, and against the closed form).
    monolayers = _monolayers(loss=0.0)
    mono = monolayers[0]
    k = np.array([1e-4 * math.sqrt(mono.K_N / mono.mass) / SILICA.c_T])
    omega = solve_batch_substrates(monolayers, k, "vertical", {"K_N": np.full(4, mono.K_N)},
                                   leaky=True)
    for i, m in enumerate(monolayers):
        w_n = math.sqrt(m.K_N / m.mass)
        gamma = m.mass * w_n**2 / (m.area_per_sphere * m.substrate.density * m.substrate.c_L)
        expected = 0.5j * gamma + math.sqrt(w_n**2 - 0.25 * gamma**2)
        row = omega[i, 0][np.isfinite(omega[i, 0])]
        nearest = row[np.argmin(np.abs(row - expected))]
        assert_allclose(nearest, expected, rtol=1e-6)
        assert_allclose(row, solve(m, k, "vertical", leaky=True).omega[0][
            np.isfinite(solve(m, k, "vertical", leaky=True).omega[0])], rtol=0, atol=0)


def test_monolayers_that_differ_in_more_than_the_substrate_are_refused():
    monolayers = _monolayers()
    monolayers[1] = dataclasses.replace(monolayers[1], diameter=1.1 * monolayers[1].diameter)
    with pytest.raises(ValueError, match="substrate's material only"):
        solve_batch_substrates(monolayers, [1e6], "elastic-longwave", {}, leaky=True)


def test_followed_poles_are_the_solved_poles_one_step_on():
    # The group velocity's step, k (1 + 1e-5): each pole followed from its root at k is the
    # root the contour solve finds there (both polished to 1e-14).
    from monofit.models import follow_batch

    monolayers = _monolayers()
    k = 2 * np.pi / np.array([2e-6, 7e-6, 14e-6, 24e-6])
    springs = {"K_N": np.array([990.0, 1000.0, 1010.0, 995.0]),
               "K_S": np.array([900.0, 880.0, 910.0, 905.0])}
    here = solve_batch_substrates(monolayers, k, "elastic-longwave", springs, leaky=True)
    there = solve_batch_substrates(monolayers, k * (1 + 1e-5), "elastic-longwave", springs,
                                   leaky=True)
    followed = follow_batch(monolayers, k * (1 + 1e-5), "elastic-longwave", springs, here)
    assert followed is not None and followed.shape == here.shape
    assert_allclose(followed, there[..., :here.shape[-1]], rtol=1e-12, equal_nan=True)
    # the same with one substrate for every set
    same = [monolayers[0]] * 4
    followed_same = follow_batch(same, k * (1 + 1e-5), "elastic-longwave", springs,
                                 solve_batch_substrates(same, k, "elastic-longwave", springs,
                                                        leaky=True))
    assert_allclose(followed_same, solve_batch_substrates(
        same, k * (1 + 1e-5), "elastic-longwave", springs, leaky=True)[..., :here.shape[-1]],
        rtol=1e-12, equal_nan=True)


def test_a_continuation_in_doubt_is_refused():
    from monofit.models import follow_batch

    monolayers = _monolayers()[:1]
    k = 2 * np.pi / np.array([5e-6])
    springs = {"K_N": np.array([1000.0]), "K_S": np.array([900.0])}
    here = solve_batch_substrates(monolayers, k, "elastic-longwave", springs, leaky=True)
    # two guesses of the same pole: they meet
    twice = np.concatenate([here[..., :1], here[..., :1]], axis=-1)
    assert follow_batch(monolayers, k, "elastic-longwave", springs, twice) is None
    # a guess far from every pole: it moves by more than the step allows, or never lands
    assert follow_batch(monolayers, k, "elastic-longwave", springs, 1.3 * here) is None
    # lossless contacts: the bound branches are not poles of the leaky solve
    lossless = [dataclasses.replace(monolayers[0], loss_factor=0.0)]
    assert follow_batch(lossless, k, "elastic-longwave", springs, here) is None
