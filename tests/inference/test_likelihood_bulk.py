"""The bulk-wave lines at c_T k and c_L k as a term of the mixture likelihood: a closed form
per peak, the defaults, the substrate's speeds moving the lines, and the committed
trace-made film dataset (made from the surface response, not from this likelihood)."""
import dataclasses
import math

import numpy as np
from numpy.testing import assert_allclose
from scipy import stats

from helpers.fitcases import longwave_case
from helpers.paths import ROOT as REPO
from monofit import load_scene
from monofit.formats.peaks import Peaks, read_peaks
from monofit.inference.likelihood import BULK_LINE_OFFSET, BULK_LINE_SCATTER, PeakLikelihood
from monofit.inference.params import (
    DEFAULT_BULK_LINE_FRACTION,
    build_problem,
    made_from_a_response,
)
from monofit.studies.synth_traces import THROUGH_TRACES_NOTE

HELD = "[fit.bulk_line_fraction]\nfixed = true\nvalue = {}\n"
SIGMA = 0.5e6


def _with_bulk_peaks(peaks, substrate, rng, rows=(0, 2, 4, 6), label=None):
    """`peaks` plus one peak at c_T k (1 + delta_T) and one at c_L k (1 + delta_L) at each
    of the wavenumbers of `rows`, noise the peaks' own sigma; `label` gives the first added
    peak a branch label."""
    k = np.unique(peaks.k_rad_per_m)[list(rows)]
    lines = [c * k / (2 * math.pi) * (1 + d)
             for c, d in zip((substrate.c_T, substrate.c_L), BULK_LINE_OFFSET)]
    sigma = float(peaks.sigma_Hz[0])
    added_k = np.concatenate([k, k])
    added_f = np.concatenate(lines) + sigma * rng.standard_normal(2 * len(k))
    branch = np.full(len(peaks) + len(added_k), -1)
    if label is not None:
        branch[len(peaks)] = label
    return Peaks(k_rad_per_m=np.concatenate([peaks.k_rad_per_m, added_k]),
                 f_Hz=np.concatenate([peaks.f_Hz, added_f]),
                 sigma_Hz=np.concatenate([peaks.sigma_Hz, np.full(len(added_k), sigma)]),
                 branch=branch, truth=peaks.truth)


def _case(tmp_path, fraction, label=None):
    rng = np.random.default_rng(20)
    scene, peaks = longwave_case(tmp_path, rng, fit=HELD.format(fraction))
    peaks = _with_bulk_peaks(peaks, scene.monolayer.substrate, rng, label=label)
    problem = build_problem(scene, peaks, "elastic-longwave")
    return scene, peaks, problem, PeakLikelihood(problem, peaks, visibility=None)


def test_the_mixture_has_the_bulk_term_in_closed_form(tmp_path):
    """p_lambda = (1 - eps - lambda) / (1 - eps) * (the branch part of p_0) + eps / W
    + lambda / 2 sum_j N(f; f_j (1 + delta_j), sqrt(s^2 + (r_j f_j)^2)), peak by peak."""
    _, peaks, problem0, like0 = _case(tmp_path, 0.0)
    _, _, problem, like = _case(tmp_path, 0.1)
    assert not like0.bulk_lines and like.bulk_lines       # held at 0: no term
    none = dataclasses.replace(problem0, fixed={"outlier_fraction": 0.01})
    assert_allclose(like0.terms(problem0.start_u[None, :]).log_density,    # bit for bit
                    PeakLikelihood(none, peaks, visibility=None).terms(
                        none.start_u[None, :]).log_density, rtol=0, atol=0)
    assert problem.fixed["bulk_line_fraction"] == 0.1
    u = problem.start_u[None, :]
    base, terms = like0.terms(u), like.terms(u)
    eps, lam = problem.fixed["outlier_fraction"], 0.1
    window = like.window_Hz[1] - like.window_Hz[0]
    sub = problem.monolayer.substrate
    bulk = np.zeros(len(peaks))
    for c, d, r in zip((sub.c_T, sub.c_L), BULK_LINE_OFFSET, BULK_LINE_SCATTER):
        f_line = c * peaks.k_rad_per_m / (2 * math.pi) * (1 + d)
        bulk += 0.5 * stats.norm.pdf(peaks.f_Hz, f_line, np.hypot(SIGMA, r * f_line))
    branch_part = np.exp(base.log_density[0]) * (1 - base.outlier_probability[0])
    expected = (1 - eps - lam) / (1 - eps) * branch_part + eps / window + lam * bulk
    assert_allclose(terms.log_density[0], np.log(expected), rtol=0, atol=1e-9)
    assert_allclose(terms.bulk_line_probability[0], lam * bulk / expected, rtol=1e-9,
                    atol=1e-300)


def test_bulk_peaks_are_lines_not_outliers(tmp_path):
    _, peaks, _, like0 = _case(tmp_path, 0.0)
    _, _, problem, like = _case(tmp_path, 0.1)
    u = problem.start_u[None, :]
    added = np.arange(len(peaks)) >= len(peaks) - 8
    q0 = like0.terms(u).outlier_probability[0]
    terms = like.terms(u)
    assert np.all(q0[added] > 0.99)                        # without the term: flagged
    assert np.all(terms.outlier_probability[0][added] < 1e-3)
    assert np.all(terms.bulk_line_probability[0][added] > 0.99)
    assert np.all(terms.bulk_line_probability[0][~added] < 1e-3)
    assert np.all(terms.outlier_probability[0][~added] < 1e-3)
    # the two lines are the last two columns, at c_j k (1 + delta_j)
    sub = problem.monolayer.substrate
    for j, (c, d) in enumerate(zip((sub.c_T, sub.c_L), BULK_LINE_OFFSET)):
        assert_allclose(terms.f_model_Hz[0, :, -2 + j],
                        c * peaks.k_rad_per_m / (2 * math.pi) * (1 + d), rtol=1e-14)
    best = np.argmax(terms.branch_probability[0], axis=-1)
    assert np.all(best[added] >= terms.f_model_Hz.shape[-1] - 2)


def test_a_labelled_peak_is_on_its_branch_not_on_a_bulk_line(tmp_path):
    _, peaks, problem, like = _case(tmp_path, 0.1, label=0)
    i = len(peaks) - 8                                       # the labelled c_T k peak
    terms = like.terms(problem.start_u[None, :])
    assert terms.bulk_line_probability[0][i] == 0.0
    assert terms.outlier_probability[0][i] > 0.99


def test_the_substrate_speeds_move_the_lines(tmp_path):
    rng = np.random.default_rng(21)
    fit = HELD.format(0.1) + "[fit.substrate_c_T_m_per_s]\n[fit.substrate_c_L_m_per_s]\n"
    scene, peaks = longwave_case(tmp_path, rng, fit=fit)
    problem = build_problem(scene, peaks, "elastic-longwave")
    like = PeakLikelihood(problem, peaks, visibility=None)
    u = problem.start_u.copy()
    u[problem.names.index("substrate_c_T_m_per_s")] += math.log(1.01)
    u[problem.names.index("substrate_c_L_m_per_s")] -= math.log(1.02)
    f_model = like.terms(u[None, :]).f_model_Hz[0]
    sub = scene.monolayer.substrate
    k = peaks.k_rad_per_m / (2 * math.pi)
    assert_allclose(f_model[:, -2], 1.01 * sub.c_T * k * (1 + BULK_LINE_OFFSET[0]), rtol=1e-12)
    assert_allclose(f_model[:, -1], sub.c_L / 1.02 * k * (1 + BULK_LINE_OFFSET[1]), rtol=1e-12)


def test_the_defaults_follow_where_the_peaks_come_from(tmp_path):
    rng = np.random.default_rng(22)
    scene, direct = longwave_case(tmp_path, rng)
    assert "bulk_line_fraction" not in build_problem(scene, direct, "elastic-longwave").fixed
    note = f"peaks of scene file test-scene.toml {THROUGH_TRACES_NOTE} (monofit synth-all)"
    traced = dataclasses.replace(direct, notes=(note,))
    assert made_from_a_response(traced) and not made_from_a_response(direct)
    problem = build_problem(scene, traced, "elastic-longwave")
    assert problem.fixed["bulk_line_fraction"] == DEFAULT_BULK_LINE_FRACTION
    measured = dataclasses.replace(direct, truth={})
    free = build_problem(scene, measured, "elastic-longwave").free
    prior = {p.name: p.prior for p in free}["bulk_line_fraction"]
    assert (prior.kind, prior.lower, prior.upper) == ("uniform", 0.0, 0.5)
    # the lines are the sample's: a rigid-base model's fit of the same peaks has them too
    rigid = build_problem(scene, traced, "rigid-effective")
    assert rigid.fixed["bulk_line_fraction"] == DEFAULT_BULK_LINE_FRACTION
    path = tmp_path / "held.toml"
    path.write_text((tmp_path / "test-scene.toml").read_text() + HELD.format(0.2))
    assert build_problem(load_scene(path), direct, "elastic-longwave").fixed[
        "bulk_line_fraction"] == 0.2


def test_the_committed_film_dataset_has_its_bulk_lines_explained():
    """The film benchmark's peaks were extracted from traces simulated from the surface
    response: at the true springs, each peak within 0.7 % of c_T k or c_L k and far (5
    sigma) from every branch is a bulk line with the term, an outlier without it."""
    name = "polystyrene-on-aluminium-glass"
    scene = load_scene(REPO / "data_synthetic" / "scenes" / f"{name}.toml")
    peaks = read_peaks(REPO / "data_synthetic" / "peaks" / f"{name}.csv")
    assert made_from_a_response(peaks)
    contact = {key: peaks.truth[key] for key in ("K_N_N_per_m", "K_S_N_per_m")}
    scene = dataclasses.replace(scene, monolayer=scene.monolayer.with_stiffness(
        K_N=contact["K_N_N_per_m"], K_S=contact["K_S_N_per_m"]))
    problem = build_problem(scene, peaks, "elastic-longwave")
    assert problem.fixed["bulk_line_fraction"] == DEFAULT_BULK_LINE_FRACTION
    like = PeakLikelihood(problem, peaks, visibility=scene.visibility)
    held = dataclasses.replace(problem, fixed={**problem.fixed, "bulk_line_fraction": 0.0})
    like0 = PeakLikelihood(held, peaks, visibility=scene.visibility)
    u = np.array([[float(p.to_u(contact[p.name])) for p in problem.free]])
    terms, base = like.terms(u), like0.terms(u)
    sub = scene.monolayer.substrate
    speed = 2 * math.pi * peaks.f_Hz / peaks.k_rad_per_m
    near = (np.abs(speed / sub.c_T - 1) < 0.007) | (np.abs(speed / sub.c_L - 1) < 0.007)
    n_branches = base.f_model_Hz.shape[-1]
    gap = np.nanmin(np.abs(peaks.f_Hz[:, None] - base.f_model_Hz[0]), axis=-1)
    lines = near & (gap > 5 * base.width_Hz[0])
    assert n_branches >= 3 and lines.sum() >= 8
    flagged = base.outlier_probability[0] > 0.5
    assert (flagged & lines).sum() >= lines.sum() - 1     # one sits 4 sigma off a branch
    assert np.all(terms.outlier_probability[0][lines] < 0.5)
    assert np.all(terms.bulk_line_probability[0][lines] > 0.5)
    # the term takes no peak far from both lines
    far = (np.abs(speed / sub.c_T - 1) > 0.03) & (np.abs(speed / sub.c_L - 1) > 0.03)
    assert np.all(terms.bulk_line_probability[0][far] < 0.01)
    flagged_after = terms.outlier_probability[0] > 0.5
    assert flagged_after.sum() <= flagged.sum() - (flagged & lines).sum()


def _laplace_sd(problem, like, u, step=1e-4):
    """Relative sds of the Laplace approximation at `u` (central differences of ln prior +
    ln L, step smaller than every sd)."""
    def value(x):
        return float((like(x[None, :]) + problem.log_prior(x[None, :]))[0])

    n = len(u)
    hessian = np.zeros((n, n))
    for a in range(n):
        for b in range(a, n):
            da, db = step * np.eye(n)[a], step * np.eye(n)[b]
            hessian[a, b] = hessian[b, a] = (
                value(u + da + db) - value(u + da - db) - value(u - da + db)
                + value(u - da - db)) / (4 * step * step)
    return dict(zip(problem.names, np.sqrt(np.diag(np.linalg.inv(-hessian)))))


def test_the_bulk_lines_constrain_the_substrate_speeds(tmp_path):
    """Peaks on the branches of a substrate 0.5 % faster than the scene's, plus bulk lines
    at its c_T k and c_L k (2-5 um): c_L, otherwise its prior's (0.3 %), is fixed by the
    lines to under 0.1 %, c_T improves threefold, the springs do not move."""
    from helpers.fitcases import substrate_case

    fit = ('[fit]\nparameterisation = "stiffness"\n[fit.substrate_c_L_m_per_s]\n'
           "[fit.substrate_c_T_m_per_s]\n" + HELD.format(0.1))
    rng = np.random.default_rng(23)
    scene, peaks = substrate_case(tmp_path, rng, fit=fit)
    true = dataclasses.make_dataclass("Speeds", ["c_T", "c_L"])(
        peaks.truth["substrate_c_T_m_per_s"], peaks.truth["substrate_c_L_m_per_s"])
    sds = []
    for data in (peaks, _with_bulk_peaks(peaks, true, rng, rows=(4, 5, 6, 7))):
        problem = build_problem(scene, data, "elastic-longwave")
        like = PeakLikelihood(problem, data, visibility=None)
        u = np.array([math.log(peaks.truth[p.name]) for p in problem.free])
        sds.append(_laplace_sd(problem, like, u))
    without, with_lines = sds
    assert_allclose(without["substrate_c_L_m_per_s"], 0.003, rtol=0.05)    # the prior
    assert with_lines["substrate_c_L_m_per_s"] < 0.001
    assert with_lines["substrate_c_T_m_per_s"] < 0.4 * without["substrate_c_T_m_per_s"]
    for name in ("K_N_N_per_m", "K_S_N_per_m"):
        assert_allclose(with_lines[name], without[name], rtol=0.05)


def test_a_peak_on_a_bulk_line_is_compared_with_the_line_s_width(tmp_path):
    """assigned_width_Hz: the noise width s_i on a branch, sqrt(s_i^2 + (r_j f_j)^2) on a
    bulk line (what the verdict's chi^2 and the residuals use)."""
    _, peaks, problem, like = _case(tmp_path, 0.1)
    terms = like.terms(problem.start_u[None, :])
    best = np.argmax(terms.branch_probability[0], axis=-1)
    width = terms.assigned_width_Hz(best)
    added = np.arange(len(peaks)) >= len(peaks) - 8
    assert_allclose(width[~added], SIGMA, rtol=1e-14)
    sub = problem.monolayer.substrate
    for j, (c, d, r) in enumerate(zip((sub.c_T, sub.c_L), BULK_LINE_OFFSET, BULK_LINE_SCATTER)):
        rows = np.flatnonzero(added)[4 * j:4 * j + 4]
        f_line = c * peaks.k_rad_per_m[rows] / (2 * math.pi) * (1 + d)
        assert_allclose(width[rows], np.hypot(SIGMA, r * f_line), rtol=1e-12)
