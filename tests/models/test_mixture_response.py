"""A mixture of populations of isolated spheres (`monofit.models.surface_response.
mixture_response`): identical populations are the one monolayer's response; a mixture of
loss-damped homogeneous populations at Gauss-Hermite nodes of ln K is the lognormal ensemble
average of `models.ensemble` (its own contour-shifted quadrature, an independent route);
interacting spheres and bad fractions are refused."""
import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers.cases import k_crossing
from monofit.models import response
from monofit.models.surface_response import mixture_response


def _grid(monolayer):
    k = np.array([0.5, 1.0, 2.0]) * k_crossing(monolayer, "f_N_Hz")
    return k, np.linspace(5e7, 4e8, 301)


@pytest.mark.parametrize("model", ["elastic-full", "vertical"])
def test_identical_populations_are_the_monolayer(isolated, model):
    sample = dataclasses.replace(isolated, stiffness_spread=0.07, loss_factor=0.03)
    k, f = _grid(sample)
    mixed = mixture_response((sample, sample), (0.4, 0.6), k, f, model, decay_per_s=1e7)
    assert_allclose(mixed, response(sample, k, f, model, decay_per_s=1e7), rtol=1e-12, atol=0)


def test_hermite_populations_are_the_lognormal_ensemble(isolated):
    """ln K_i = ln K_0 + s t_i with the probabilists' Gauss-Hermite rule (t_i, w_i), K_0 =
    K exp(-s^2 / 2) (mean K): with a loss factor 0.1 the integrand's poles lie ~eta / s = 1.4
    off the real axis and 80 nodes converge far below the tolerance."""
    s, eta = 0.07, 0.1
    ensemble = dataclasses.replace(isolated, stiffness_spread=s, loss_factor=eta)
    t, w = np.polynomial.hermite_e.hermegauss(80)
    w = w / w.sum()
    scale = np.exp(-0.5 * s * s + s * t)
    populations = [dataclasses.replace(isolated, loss_factor=eta).with_stiffness(
        K_N=isolated.K_N * c, K_S=isolated.K_S * c) for c in scale]
    k, f = _grid(isolated)
    mixed = mixture_response(populations, w / w.sum(), k, f, "elastic-full", decay_per_s=1e7)
    expected = response(ensemble, k, f, "elastic-full", decay_per_s=1e7)
    assert_allclose(mixed, expected, rtol=1e-7, atol=1e-9 * np.abs(expected).max())


def test_two_populations_show_two_lines(isolated):
    """70 % at K, 30 % at 0.6 K, loss 0.03: the vertical response at a long wavelength peaks
    near both resonances f_N and sqrt(0.6) f_N (within their widths)."""
    base = dataclasses.replace(isolated, loss_factor=0.03)
    minor = base.with_stiffness(K_N=0.6 * base.K_N, K_S=0.6 * base.K_S)
    f_N = math.sqrt(base.K_N / base.mass) / (2 * math.pi)
    f = np.linspace(0.6 * f_N, 1.2 * f_N, 2401)
    k = np.array([0.05 * k_crossing(base, "f_N_Hz")])
    sphere = np.abs(mixture_response((base, minor), (0.7, 0.3), k, f, "vertical",
                                     decay_per_s=0.0)[0, :, 3])
    interior = np.flatnonzero((sphere[1:-1] > sphere[:-2]) & (sphere[1:-1] > sphere[2:])) + 1
    peaks = np.sort(f[interior])
    assert len(peaks) == 2
    assert_allclose(peaks, [math.sqrt(0.6) * f_N, f_N], rtol=0.03)


def test_bad_mixtures_are_refused(isolated, interacting):
    k, f = _grid(isolated)
    with pytest.raises(ValueError, match="sum to 1"):
        mixture_response((isolated, isolated), (0.5, 0.6), k, f)
    with pytest.raises(ValueError, match="one entry per population"):
        mixture_response((isolated,), (0.5, 0.5), k, f)
    with pytest.raises(ValueError, match="interacting"):
        mixture_response((isolated, interacting), (0.5, 0.5), k, f)
    with pytest.raises(ValueError, match="needs an elastic substrate"):
        mixture_response((isolated, isolated), (0.5, 0.5), k, f, "rigid-effective")
