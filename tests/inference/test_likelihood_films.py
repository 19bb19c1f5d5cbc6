"""Peaks above the shear line on a film-coated substrate: the likelihood solves leaky there,
as on the bare half-space, and the film scene's isolated leaky lines sit on leaky branches."""
import math

import numpy as np
from numpy.testing import assert_array_equal

from helpers.paths import ROOT
from monofit import load_scene, read_peaks
from monofit.inference.likelihood import PeakLikelihood, has_leaky_branches
from monofit.inference.params import build_problem
from monofit.models import solve

DATA = ROOT / "data_synthetic"
NAME = "polystyrene-on-aluminium-glass"


def test_films_have_leaky_branches_and_the_likelihood_uses_them():
    scene = load_scene(DATA / "scenes" / f"{NAME}.toml")
    peaks = read_peaks(DATA / "peaks" / f"{NAME}.csv")
    assert scene.monolayer.layers
    assert has_leaky_branches("elastic-longwave", scene.monolayer)
    assert not has_leaky_branches("rigid-effective", scene.monolayer)
    like = PeakLikelihood(build_problem(scene, peaks, "elastic-longwave"), peaks)
    above = like.above_shear_line
    # the half-space's shear line, written out (the film's slower c_T makes no branch point)
    c_T = scene.monolayer.substrate.c_T
    expected = peaks.f_Hz > c_T * peaks.k_rad_per_m / (2 * math.pi)
    assert_array_equal(above, expected)
    assert 10 <= above.sum() < peaks.f_Hz.size   # the dataset has peaks on both sides
    k_above = np.unique(peaks.k_rad_per_m[above])
    assert_array_equal(like.leaky_k, np.isin(like.k_unique, k_above))


def test_the_isolated_leaky_lines_are_leaky_branches():
    """At the scene's true springs the lines at 60.8 MHz (80 um), 100.8 MHz (52 um) and
    101.2 MHz (44 um), more than 6 half widths from c_T k and c_L k, lie within 2 sigma of
    the real part of a leaky branch of the coated substrate, and farther than 10 sigma from
    every bound branch (all the fit had on films before: it flagged them)."""
    scene = load_scene(DATA / "scenes" / f"{NAME}.toml")
    peaks = read_peaks(DATA / "peaks" / f"{NAME}.csv")
    for wavelength, f_line in ((80e-6, 60.8e6), (52e-6, 100.8e6), (44e-6, 101.2e6)):
        i = int(np.argmin(np.abs(peaks.wavelength_m - wavelength) / wavelength
                          + np.abs(peaks.f_Hz - f_line) / f_line))
        k, f, sigma = peaks.k_rad_per_m[i], peaks.f_Hz[i], peaks.sigma_Hz[i]
        assert f > scene.monolayer.substrate.c_T * k / (2 * math.pi)
        coated = solve(scene.monolayer, [k], "elastic-longwave", leaky=True).f_Hz[0]
        coated = coated[np.isfinite(coated.real) & (coated.imag > 0)]
        assert np.min(np.abs(coated.real - f)) < 2 * sigma
        bound = solve(scene.monolayer, [k], "elastic-longwave").f_Hz[0]
        bound = bound[np.isfinite(bound)]
        assert np.min(np.abs(bound - f)) > 10 * sigma
