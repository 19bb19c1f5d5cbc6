"""The compiled ensemble average of `broadened_lines` (models/_ensemble_kernels.py) against
the NumPy route of `models.ensemble.isolated_average`, element by element: another
algebraic form of the same sums (1 / (1 - c omega^2) by one real division against
K / (K - m omega^2) by NumPy's complex division, a loop against einsum), so agreement to
rounding checks the kernel's algebra term by term; and the broadened lines of either route."""
import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from monofit.models import DispersionError, broadening, solve
from monofit.models.broadening import FAST_NODES, broadened_lines
from monofit.models.ensemble import isolated_average


@pytest.mark.parametrize("spread,diameter_spread,eta", [
    (0.07, 0.0, 0.03), (0.3, 0.0, 0.0), (0.05, 0.04, 0.01), (0.0, 0.0, 0.02)])
@pytest.mark.parametrize("vertical_only", [False, True])
def test_kernel_matches_the_numpy_average(isolated, spread, diameter_spread, eta,
                                          vertical_only):
    mono = dataclasses.replace(isolated, stiffness_spread=spread,
                               diameter_spread=diameter_spread, loss_factor=eta)
    f_N = math.sqrt(mono.K_N / mono.mass) / (2 * math.pi)
    # Across both contact resonances (f_N and the horizontal-rotational one above it).
    omega = 2 * math.pi * f_N * np.linspace(0.2, 3.0, 1201)
    if spread == 0.0 and eta == 0.0:
        omega = omega[np.abs(omega - 2 * math.pi * f_N) > 1e-3]
    reference = isolated_average(mono, omega, vertical_only, n_nodes=FAST_NODES)
    vertical, horizontal, Z = broadening._compiled_average(mono, omega, vertical_only)
    scale = np.max(np.abs(reference.vertical))
    assert_allclose(vertical, reference.vertical, rtol=1e-11, atol=1e-13 * scale)
    assert_allclose(Z, reference.Z, rtol=1e-11, atol=1e-13 * np.max(np.abs(reference.Z)))
    if vertical_only:
        assert np.array_equal(horizontal, np.zeros_like(horizontal))
    else:
        assert_allclose(horizontal, reference.horizontal, rtol=1e-11,
                        atol=1e-13 * np.max(np.abs(reference.horizontal)))


def test_kernel_without_a_shear_spring(isolated):
    mono = dataclasses.replace(isolated, K_S=0.0, stiffness_spread=0.1, loss_factor=0.02)
    omega = np.linspace(1e8, 2e9, 101)
    reference = isolated_average(mono, omega, n_nodes=FAST_NODES)
    vertical, horizontal, Z = broadening._compiled_average(mono, omega, False)
    assert np.array_equal(horizontal, np.zeros_like(horizontal))
    assert_allclose(vertical, reference.vertical, rtol=1e-11)
    assert_allclose(Z, reference.Z, rtol=1e-11)


def test_kernel_raises_on_a_resonance_of_identical_lossless_spheres(isolated):
    mono = dataclasses.replace(isolated, stiffness_spread=0.0, loss_factor=0.0)
    f_N = math.sqrt(mono.K_N / mono.mass) / (2 * math.pi)
    with pytest.raises(DispersionError, match="infinite"):
        broadening._compiled_average(mono, np.array([1e8, 2 * math.pi * f_N]), True)


def test_broadened_lines_agree_between_the_routes(isolated, monkeypatch):
    mono = dataclasses.replace(isolated, stiffness_spread=0.07, loss_factor=0.03)
    mean = dataclasses.replace(mono, stiffness_spread=0.0)
    k = 2 * math.pi / np.array([2e-6, 8e-6, 14e-6, 24e-6])
    poles = solve(mean, k, "elastic-longwave", leaky=True).f_Hz
    have = np.isfinite(poles) & (poles.real > 0)
    k_rows = np.broadcast_to(k[:, None], poles.shape)[have]
    compiled = broadened_lines(mono, k_rows, poles.real[have], "elastic-longwave",
                               width_Hz=poles.imag[have])
    monkeypatch.setattr(broadening, "COMPILED_AVERAGE", False)
    numpy_route = broadened_lines(mono, k_rows, poles.real[have], "elastic-longwave",
                                  width_Hz=poles.imag[have])
    assert np.array_equal(np.isnan(compiled), np.isnan(numpy_route))
    assert np.isfinite(compiled).sum() >= 4
    good = np.isfinite(compiled)
    # The windows are the same samples; the peak and half width agree to rounding.
    assert_allclose(compiled[good].real, numpy_route[good].real, rtol=1e-12)
    assert_allclose(compiled[good].imag, numpy_route[good].imag, rtol=1e-9)


def test_lines_of_sets_are_each_sets_own_lines(isolated):
    """Sets of other springs, spreads, losses and substrate speeds in one call: each line
    as `broadened_lines` finds it for its own monolayer alone (the same windows: to
    rounding), and a zero spread (one node, padded) as well."""
    from monofit.models import Material
    from monofit.models.broadening import broadened_lines_of_sets

    sub = isolated.substrate
    sets = [
        dataclasses.replace(isolated, stiffness_spread=0.07, loss_factor=0.03),
        dataclasses.replace(isolated, stiffness_spread=0.12, loss_factor=0.01,
                            K_N=1.1 * isolated.K_N, K_S=0.3 * isolated.K_S),
        dataclasses.replace(isolated, stiffness_spread=0.04, loss_factor=0.05,
                            substrate=Material(sub.density, 1.01 * sub.youngs_modulus,
                                               0.2)),
        dataclasses.replace(isolated, stiffness_spread=0.0, loss_factor=0.04),
    ]
    k_all, f_all, w_all, index, alone = [], [], [], [], []
    k = 2 * math.pi / np.array([2e-6, 6e-6, 14e-6, 24e-6])
    for j, mono in enumerate(sets):
        poles = solve(dataclasses.replace(mono, stiffness_spread=0.0), k, "elastic-longwave",
                      leaky=True).f_Hz
        have = np.isfinite(poles) & (poles.real > 0)
        rows = np.broadcast_to(k[:, None], poles.shape)[have]
        k_all.append(rows)
        f_all.append(poles.real[have])
        w_all.append(poles.imag[have])
        index.append(np.full(rows.size, j))
        alone.append(broadened_lines(mono, rows, poles.real[have], "elastic-longwave",
                                     width_Hz=poles.imag[have]))
    together = broadened_lines_of_sets(sets, np.concatenate(index), np.concatenate(k_all),
                                       np.concatenate(f_all), "elastic-longwave",
                                       width_Hz=np.concatenate(w_all))
    alone = np.concatenate(alone)
    assert np.array_equal(np.isnan(together), np.isnan(alone))
    good = np.isfinite(alone)
    assert good.sum() >= 12
    assert_allclose(together[good].real, alone[good].real, rtol=1e-12)
    assert_allclose(together[good].imag, alone[good].imag, rtol=1e-9)


def test_lines_of_sets_refuse_bad_input(isolated):
    from monofit.models.broadening import broadened_lines_of_sets

    mono = dataclasses.replace(isolated, stiffness_spread=0.07, loss_factor=0.03)
    with pytest.raises(ValueError, match="set_index"):
        broadened_lines_of_sets([mono], [1], [1e6], [1.3e8])
    with pytest.raises(ValueError, match=r"monolayers\[1\]"):
        broadened_lines_of_sets([mono, dataclasses.replace(mono, G_N=10.0)], [0], [1e6],
                                [1.3e8])


@pytest.mark.parametrize("vertical_only", [False, True])
def test_compiled_surface_system_on_every_sheet(isolated, monkeypatch, vertical_only):
    """The compiled window evaluation (average and outgoing surface stiffness) against the
    NumPy route at real frequencies below c_R k, between c_T k and c_L k (shear-leaky) and
    above c_L k (leaky), element by element."""
    from monofit.models.broadening import _isolated_Z, _SetConstants

    mono = dataclasses.replace(isolated, stiffness_spread=0.07, loss_factor=0.03)
    sub = mono.substrate
    k = 2 * math.pi / np.array([3e-6, 24e-6])
    x = np.linspace(0.01, 2.5 / (sub.c_T / sub.c_L) ** 2, 2001)
    f = np.sqrt(x)[None, :] * sub.c_T * k[:, None] / (2 * math.pi)
    monkeypatch.setattr(broadening, "COMPILED_AVERAGE", False)
    reference = _isolated_Z(mono, k, f, vertical_only)
    monkeypatch.setattr(broadening, "COMPILED_AVERAGE", True)
    compiled = _SetConstants([mono], vertical_only).Z(np.zeros(2, np.int64), k, f)
    assert_allclose(compiled, reference, rtol=1e-10, atol=1e-12 * np.max(np.abs(reference)))


@pytest.mark.parametrize("bad", [
    dict(k=[1e6], f_Hz=[-1e8]), dict(k=[1e6, 2e6], f_Hz=[1e8]), dict(k=[np.inf], f_Hz=[1e8]),
    dict(model="nope"), dict(n=64), dict(n=7), dict(interacting=True), dict(film=True)])
def test_one_monolayer_and_many_refuse_alike(isolated, interacting, bad):
    """`broadened_lines` and `broadened_lines_of_sets` share their argument checks: the same
    refusal, in the same words but for the function's name and the monolayer's."""
    from monofit.models import Layer, Material
    from monofit.models.broadening import broadened_lines_of_sets

    bad = dict(bad)
    mono = dataclasses.replace(isolated, stiffness_spread=0.07, loss_factor=0.03)
    if bad.pop("interacting", False):
        mono = dataclasses.replace(interacting, stiffness_spread=0.07)
    if bad.pop("film", False):
        mono = dataclasses.replace(mono, layers=(Layer(2e-7, Material(2700.0, 70e9, 0.33)),))
    arguments = dict(k=[1e6], f_Hz=[1.3e8], model="elastic-full", n=41) | bad
    with pytest.raises(ValueError) as one:
        broadened_lines(mono, arguments["k"], arguments["f_Hz"], arguments["model"],
                        n=arguments["n"])
    set_index = np.zeros(len(arguments["k"]), int)
    if len(arguments["k"]) != len(arguments["f_Hz"]):
        set_index = np.zeros(len(arguments["f_Hz"]), int)
    with pytest.raises(ValueError) as many:
        broadened_lines_of_sets([mono], set_index, arguments["k"], arguments["f_Hz"],
                                arguments["model"], n=arguments["n"])
    one_words = str(one.value).replace("`broadened_lines`", "`F`").replace(
        "monolayer has", "M has")
    many_words = str(many.value).replace("`broadened_lines_of_sets`", "`F`").replace(
        "monolayers[0] has", "M has").replace(", `f_Hz` and `set_index`", " and `f_Hz`")
    if "shape" in one_words:   # the sets' shape message names set_index and its shape too
        assert "`k` and `f_Hz` must be one-dimensional of one shape" in many_words
    else:
        assert one_words == many_words


def test_every_route_to_the_average_raises_one_infinite_stiffness(isolated, monkeypatch):
    """At the contact resonance of identical loss-free spheres every route to <Delta> (the
    NumPy average, the compiled average, the compiled rows of many sets, with and without
    the compiled kernels) raises the one DispersionError of `models.ensemble`, at the same
    omega."""
    from monofit.models.broadening import broadened_lines_of_sets
    from monofit.models.ensemble import infinite_stiffness_error

    mono = dataclasses.replace(isolated, stiffness_spread=0.0, loss_factor=0.0)
    f_N = math.sqrt(mono.K_N / mono.mass) / (2 * math.pi)
    omega = 2 * math.pi * f_N
    expected = str(infinite_stiffness_error(omega))
    assert f"{omega!r} rad/s" in expected and "np." not in expected
    calls = [lambda: isolated_average(mono, np.array([1e8, omega])),
             lambda: broadening._compiled_average(mono, np.array([1e8, omega]), False),
             lambda: broadened_lines(mono, [1e5], [f_N], "vertical", n=9, max_passes=1),
             lambda: broadened_lines_of_sets([mono], [0], [1e5], [f_N], "vertical", n=9,
                                             max_passes=1)]
    for compiled in (True, False):
        monkeypatch.setattr(broadening, "COMPILED_AVERAGE", compiled)
        for call in calls:
            with pytest.raises(DispersionError) as error:
                call()
            assert str(error.value) == expected
