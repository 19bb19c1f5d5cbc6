"""Peaks above the shear line and measured widths in the likelihood: against a brute-force
mixture, today's likelihood where nothing is leaky, and the physics of which branch a leaky
peak belongs to."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import monofit.models
from helpers.fitcases import leaky_case, longwave_case
from monofit.formats.peaks import Peaks
from monofit.inference.likelihood import PeakLikelihood
from monofit.inference.params import build_problem


def brute_force(problem, peaks, u, *, window, threshold=0.1, min_quality=3.0):
    """ln L of one parameter set by loops over peaks and branches, each peak's branches from
    its own solve (leaky where any peak at its k lies above c_T k): detectability
    (1 + t^2) v^2 / (v^2 + t^2) / (1 + (2 Q_min Im f / Re f)^4), v = sqrt(|w0|^2 + |Z|^2);
    with widths the factor N(Gamma; 2 Im f, t) (t = fwhm_sigma, or 2 s without it) and an
    outlier width density 1 / f."""
    values = {name: float(v[0]) for name, v in problem.values(np.atleast_2d(u)).items()}
    springs = {name: values[key] for key, name in (
        ("K_N_N_per_m", "K_N"), ("K_S_N_per_m", "K_S")) if key in values}
    monolayer = problem.monolayer.with_stiffness(**springs)
    c_T = monolayer.substrate.c_T
    eps = values["outlier_fraction"]
    jitter = values.get("jitter_Hz", 0.0)
    total = 0.0
    for i in range(len(peaks)):
        k = peaks.k_rad_per_m[i]
        same_k = peaks.k_rad_per_m == k
        leaky = bool(np.any(peaks.f_Hz[same_k] > c_T * k / (2 * math.pi)))
        solved = monofit.models.solve(monolayer, [k], problem.model, leaky=leaky)
        f_model, modes = solved.f_Hz[0], solved.modes[0]
        s = math.hypot(0.0 if peaks.sigma_Hz is None else peaks.sigma_Hz[i], jitter)
        weights, normals = [], []
        for f_b, m in zip(f_model, modes):
            if np.isnan(f_b):
                continue
            f_b = complex(f_b)
            v2 = abs(m[1]) ** 2 + abs(m[3]) ** 2
            w = (1 + threshold**2) * v2 / (v2 + threshold**2)
            w /= 1.0 + (2.0 * min_quality * f_b.imag / f_b.real) ** 4
            normal = math.exp(-0.5 * ((peaks.f_Hz[i] - f_b.real) / s) ** 2) / (
                math.sqrt(2 * math.pi) * s)
            if peaks.fwhm_Hz is not None:
                t = 2 * s if peaks.fwhm_sigma_Hz is None else peaks.fwhm_sigma_Hz[i]
                normal *= math.exp(-0.5 * ((peaks.fwhm_Hz[i] - 2 * f_b.imag) / t) ** 2) / (
                    math.sqrt(2 * math.pi) * t)
            weights.append(w)
            normals.append(normal)
        density = sum(w * n for w, n in zip(weights, normals)) / sum(weights)
        outlier = 1.0 / (window[1] - window[0])
        if peaks.fwhm_Hz is not None:
            outlier /= peaks.f_Hz[i]
        total += math.log((1 - eps) * density + eps * outlier)
    return total


@pytest.mark.parametrize("widths", ["none", "sigma", "cramer-rao"])
def test_leaky_mixture_equals_brute_force(tmp_path, rng, widths):
    scene, peaks = leaky_case(tmp_path, rng, with_fwhm=widths != "none",
                              with_fwhm_sigma=widths == "sigma")
    problem = build_problem(scene, peaks, scene.model)
    like = PeakLikelihood(problem, peaks)
    assert like.above_shear_line.any() and like.leaky_k.all()
    u = problem.start_u[None, :] + np.array([[0.0, 0.0], [0.05, -0.1], [-0.08, 0.12]])
    got = like(u)
    assert np.all(np.isfinite(got))
    for row, value in zip(u, got):
        assert_allclose(value, brute_force(problem, peaks, row, window=like.window_Hz),
                        rtol=1e-10)


def test_leaky_only_where_a_peak_is_above_the_line(tmp_path, rng):
    """At 20 um no peak is kept above c_T k: that wavenumber keeps the bound solve, and the
    mixture still equals the brute force (which decides per wavenumber itself)."""
    scene, peaks = leaky_case(tmp_path, rng, wavelengths=(5e-6, 70e-6))
    problem = build_problem(scene, peaks, scene.model)
    like = PeakLikelihood(problem, peaks)
    assert_array_equal(like.leaky_k, [True, False])  # k ascending: 70 um first
    u = problem.start_u[None, :]
    assert_allclose(like(u)[0], brute_force(problem, peaks, u[0], window=like.window_Hz),
                    rtol=1e-10)


def test_without_leaky_peaks_or_widths_nothing_changes(tmp_path, rng):
    """Bound peaks only, no widths: the automatic choice solves nothing leaky, and ln L and
    every term are bit for bit those of leaky=False (today's likelihood, which
    tests/inference/test_likelihood.py checks against its own brute force)."""
    scene, peaks = longwave_case(tmp_path, rng)
    problem = build_problem(scene, peaks, scene.model)
    auto, bound = PeakLikelihood(problem, peaks), PeakLikelihood(problem, peaks, leaky=False)
    assert not auto.leaky_k.any() and not auto.above_shear_line.any()
    u = problem.start_u[None, :] + np.array([[0.0, 0.0], [0.02, -0.03]])
    a, b = auto.terms(u), bound.terms(u)
    for name in ("log_likelihood", "log_density", "outlier_probability",
                 "branch_probability", "f_model_Hz", "width_Hz"):
        assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert not np.iscomplexobj(a.f_model_Hz)
    assert a.fwhm_width_Hz is None
    assert np.all(a.halfwidth_model_Hz[np.isfinite(a.f_model_Hz)] == 0.0)


def test_a_leaky_peak_is_explained_by_its_leaky_branch(tmp_path, rng):
    """The vertical resonance above c_T k lies far from every bound branch: with leaky
    branches it sits on the leaky branch (outlier probability ~0), without them (leaky=False)
    it is an outlier."""
    scene, peaks = leaky_case(tmp_path, rng, wavelengths=(70e-6,))
    problem = build_problem(scene, peaks, scene.model)
    u = problem.start_u[None, :]
    leaky = PeakLikelihood(problem, peaks).terms(u)
    bound = PeakLikelihood(problem, peaks, leaky=False).terms(u)
    above = PeakLikelihood(problem, peaks).above_shear_line
    assert above.sum() >= 2
    assert np.all(leaky.outlier_probability[0, above] < 1e-3)
    assert np.all(bound.outlier_probability[0, above] > 0.999)
    # Each leaky peak's most probable branch is the one nearest in frequency, a leaky one.
    best = np.argmax(leaky.branch_probability[0], axis=-1)
    nearest = np.nanargmin(np.abs(leaky.f_model_Hz[0] - peaks.f_Hz[:, None]), axis=-1)
    assert_array_equal(best, nearest)
    assert np.all(leaky.halfwidth_model_Hz[0, above, :][np.arange(above.sum()),
                                                         best[above]] > 0)
    assert leaky.log_likelihood[0] > bound.log_likelihood[0] + 10


def test_widths_move_the_likelihood_the_right_way(tmp_path, rng):
    """The measured widths are twice the leaky poles' Im f: doubling them all (a wrong
    width, same frequencies) lowers ln L by the brute force's amount, and is less likely."""
    scene, peaks = leaky_case(tmp_path, rng, fwhm_sigma=0.3e6)
    problem = build_problem(scene, peaks, scene.model)
    u = problem.start_u[None, :]
    good = PeakLikelihood(problem, peaks)(u)[0]
    wrong = Peaks(peaks.k_rad_per_m, peaks.f_Hz, peaks.sigma_Hz, fwhm_Hz=2 * peaks.fwhm_Hz,
                  fwhm_sigma_Hz=peaks.fwhm_sigma_Hz)
    like = PeakLikelihood(problem, wrong)
    bad = like(u)[0]
    assert bad < good - 10
    assert_allclose(bad, brute_force(problem, wrong, u[0], window=like.window_Hz), rtol=1e-10)


def test_leaky_true_needs_leaky_branches(tmp_path, rng):
    scene, peaks = leaky_case(tmp_path, rng, wavelengths=(70e-6,))
    problem = build_problem(scene, peaks, "rigid-effective")
    like = PeakLikelihood(problem, peaks)  # automatic: the rigid base has none, nothing leaky
    assert not like.leaky_k.any() and like.above_shear_line.any()
    with pytest.raises(ValueError, match="no leaky branches"):
        PeakLikelihood(problem, peaks, leaky=True)
    with pytest.raises(ValueError, match="`leaky` must be"):
        PeakLikelihood(build_problem(scene, peaks, scene.model), peaks, leaky="yes")
