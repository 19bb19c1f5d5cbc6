"""The refinement's analytic Jacobian (branch derivatives): against central differences of
the residuals, the same optimum as lmfit's differences, and the cases it refuses."""
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers.fitcases import leaky_case, longwave_case, make_peaks, scene_file
from monofit import benchmark_files, load_scene, read_peaks
from monofit.inference import least_squares as lsq_module
from monofit.inference.least_squares import least_squares
from monofit.inference.likelihood import PeakLikelihood
from monofit.inference.params import build_problem
from monofit.inference.scene_fit import fit_choice

ADHESION_FIT = '[fit]\nparameterisation = "adhesion"'


def adhesion_case(tmp_path, rng):
    """Interacting silica under elastic-full, fitted by its two works of adhesion."""
    scene = load_scene(scene_file(tmp_path, interacting=True, model="elastic-full",
                                  fit=ADHESION_FIT, name="adhesion"))
    k = np.linspace(2.5e5, 1.2e6, 6)
    return scene, make_peaks(scene.monolayer, k, "elastic-full", 0.5e6, rng)


def residuals_and_jacobian(like, u):
    """The refinement's residuals (f_i - Re f_b(i)) / s_i (and, with measured widths,
    (Gamma_i - 2 Im f_b(i)) / t_i) with the assignment at `u` held, differentiated by central
    differences (step 1e-6 in u), and the analytic Jacobian."""
    terms = like.terms(u[None, :])
    slots = np.argmax(terms.branch_probability[0], axis=-1)
    rows = np.arange(like.n_peaks)
    width = terms.width_Hz[0]
    fwhm_width = None if like.fwhm is None else terms.fwhm_width_Hz[0]

    def residual(point):
        at = like.terms(point[None, :])
        r = (like.f - at.f_model_Hz[0][rows, slots]) / width
        if fwhm_width is None:
            return r
        return np.concatenate([r, (like.fwhm - 2 * at.halfwidth_model_Hz[0][rows, slots])
                               / fwhm_width])

    vary = np.ones(like.problem.ndim, bool)
    h = 1e-6
    numeric = np.column_stack([(residual(u + h * e) - residual(u - h * e)) / (2 * h)
                               for e in np.eye(len(u))])
    n_rows = like.n_peaks * (1 if fwhm_width is None else 2)
    analytic = lsq_module._residual_jacobian(like, u, rows, slots, width, vary, [], n_rows,
                                             fwhm_width)
    return numeric, analytic


@pytest.mark.parametrize("case", [longwave_case, adhesion_case, leaky_case])
def test_analytic_jacobian_matches_central_differences(case, tmp_path):
    scene, peaks = case(tmp_path, np.random.default_rng(5))
    like = PeakLikelihood(build_problem(scene, peaks, scene.model), peaks)
    if case is leaky_case:      # leaky poles and measured widths: Re and Im rows
        assert like.leaky_k.any() and like.fwhm is not None
    u = like.problem.start_u + 0.05 * np.arange(1, like.problem.ndim + 1)
    numeric, analytic = residuals_and_jacobian(like, u)
    assert analytic.shape == numeric.shape
    # Central differences in u: truncation ~ 1e-12, rounding ~ 1e-16 / 1e-6 of the
    # residual (~1e2): agreement to 1e-6 of each column's norm (each block's, with widths).
    blocks = [slice(0, like.n_peaks), slice(like.n_peaks, numeric.shape[0])]
    for j in range(numeric.shape[1]):
        for block in blocks:
            if block.start == block.stop:
                continue
            scale = np.linalg.norm(numeric[block, j])
            assert scale > 0
            assert_allclose(analytic[block, j], numeric[block, j], rtol=0, atol=1e-6 * scale)


def test_same_optimum_as_lmfit_differences(tmp_path):
    scene, peaks = longwave_case(tmp_path, np.random.default_rng(3))
    like = PeakLikelihood(build_problem(scene, peaks, scene.model), peaks)
    runs = {jac: least_squares(like, np.random.default_rng(0), n_candidates=0, n_starts=1,
                               jacobian=jac) for jac in ("numeric", "analytic")}
    a, n = runs["analytic"], runs["numeric"]
    assert_allclose(a.u, n.u, rtol=0, atol=1e-4 * n.stderr_u.min())
    assert_allclose(a.stderr_u, n.stderr_u, rtol=1e-4)
    assert abs(a.log_likelihood - n.log_likelihood) <= 1e-8


def test_refuses_what_it_cannot_differentiate(tmp_path):
    scene, peaks = longwave_case(tmp_path, np.random.default_rng(3))
    like = PeakLikelihood(build_problem(scene, peaks, scene.model), peaks)
    with pytest.raises(ValueError, match="jacobian"):
        least_squares(like, np.random.default_rng(0), jacobian="exact")
    scene = load_scene(scene_file(tmp_path, model="stitched", name="stitched"))
    peaks = make_peaks(scene.monolayer, np.linspace(2.5e5, 1.5e6, 4), "stitched", 0.5e6,
                       np.random.default_rng(3))
    like = PeakLikelihood(build_problem(scene, peaks, "stitched"), peaks)
    with pytest.raises(ValueError, match="ladder"):
        least_squares(like, np.random.default_rng(0), jacobian="analytic")


def test_same_optimum_on_leaky_poles_with_widths(tmp_path):
    scene, peaks = leaky_case(tmp_path, np.random.default_rng(3))
    like = PeakLikelihood(build_problem(scene, peaks, scene.model), peaks)
    runs = {jac: least_squares(like, np.random.default_rng(0), n_candidates=0, n_starts=1,
                               jacobian=jac) for jac in ("numeric", "analytic")}
    a, n = runs["analytic"], runs["numeric"]
    assert_allclose(a.u, n.u, rtol=0, atol=1e-3 * np.nanmin(n.stderr_u))
    assert abs(a.log_likelihood - n.log_likelihood) <= 1e-6


def test_analytic_jacobian_on_a_film_coated_substrate():
    """The shipped film scene (200 nm of aluminium on glass): bound roots of the layered
    half-space below c_T k and its leaky poles above, the branch derivatives against central
    differences of the residuals, each column to 1e-6 of its norm (as above)."""
    scene_path, peaks_path = benchmark_files("polystyrene-on-aluminium-glass")
    scene, peaks = load_scene(scene_path), read_peaks(peaks_path)
    model, _, dropped = fit_choice(scene, peaks, None)
    assert not dropped and any(layer.thickness > 0 for layer in scene.monolayer.layers)
    like = PeakLikelihood(build_problem(scene, peaks, model), peaks,
                          visibility=scene.visibility)
    assert like.leaky_k.any() and not like.leaky_k.all()   # both kinds of root
    u = like.problem.start_u + 0.05 * np.arange(1, like.problem.ndim + 1)
    numeric, analytic = residuals_and_jacobian(like, u)
    assert analytic.shape == numeric.shape
    assert like.fwhm is not None and numeric.shape[0] == 2 * like.n_peaks
    leaky_rows = np.flatnonzero(like.leaky_k[like.k_index])
    bound_rows = np.flatnonzero(~like.leaky_k[like.k_index])
    # frequency rows of the bound roots, of the leaky poles, and the leaky poles' width rows
    # (2 Im f_b: zero at a bound root, on both sides)
    blocks = (bound_rows, leaky_rows, like.n_peaks + leaky_rows)
    assert_allclose(analytic[like.n_peaks + bound_rows], 0.0, rtol=0, atol=0)
    assert_allclose(numeric[like.n_peaks + bound_rows], 0.0, rtol=0, atol=1e-9)
    for j in range(numeric.shape[1]):
        for rows in blocks:   # each block to its own scale
            scale = np.linalg.norm(numeric[rows, j])
            assert scale > 0
            assert_allclose(analytic[rows, j], numeric[rows, j], rtol=0, atol=1e-6 * scale)


def test_refuses_parameters_that_are_no_springs(tmp_path):
    scene, peaks = longwave_case(tmp_path, np.random.default_rng(3))
    problem = build_problem(scene, peaks, scene.model)
    renamed = replace(problem.free[0], name="film1_thickness_m")
    like = PeakLikelihood(replace(problem, free=(renamed, *problem.free[1:])), peaks)
    with pytest.raises(ValueError, match=r"the free parameters \['film1_thickness_m'\] are "
                                         "none"):
        least_squares(like, np.random.default_rng(0), jacobian="analytic")
