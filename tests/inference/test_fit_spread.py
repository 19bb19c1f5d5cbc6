"""A stiffness spread as a fit parameter (isolated spheres): the line widths constrain it
through the ensemble-averaged response. Peaks are made by the slow route
(`monofit.models.broadening.broadened_line`, windows of `monofit.models.response`), the
fit's lines by the fast one (`broadened_lines`)."""
import dataclasses

import numpy as np
import pytest

from helpers.fitcases import scene_file, spread_case, vertical_case
from monofit import load_scene
from monofit.errors import InputError
from monofit.inference.least_squares import least_squares
from monofit.inference.likelihood import PeakLikelihood
from monofit.inference.params import build_problem
from monofit.models.ensemble import equivalent_stiffness_factor


@pytest.mark.slow
def test_the_spread_and_the_springs_are_recovered_from_the_widths(tmp_path):
    """Spread 0.1 (sphere lines of Q about 7), loss factor 0.02: K_N, K_S and the spread
    inside 3 standard errors (their 99.7 % intervals), the spread's standard error below
    5 % of it. Fitted as a homogeneous monolayer (spread held at 0) the same peaks put K_N
    more than 3 % low and far outside its interval: the line sits below the mean sphere's."""
    scene, peaks = spread_case(tmp_path, np.random.default_rng(1))
    problem = build_problem(scene, peaks, "elastic-full")
    assert problem.names == ("K_N_N_per_m", "K_S_N_per_m", "stiffness_spread")
    like = PeakLikelihood(problem, peaks)
    result = least_squares(like, np.random.default_rng(0), n_candidates=16, n_starts=1)
    assert result.success
    for name in problem.names:
        error = result.stderr[name]
        assert error is not None and error > 0, name
        assert abs(result.values[name] - peaks.truth[name]) < 3 * error, name
    assert result.stderr["stiffness_spread"] < 0.05 * peaks.truth["stiffness_spread"]

    plain = load_scene(scene_file(tmp_path, model="elastic-full", name="plain", contact=(
        "work_of_adhesion_J_m2 = 0.063\nloss_factor = 0.02")))
    homogeneous = build_problem(plain, dataclasses.replace(peaks, fwhm_Hz=None,
                                                           fwhm_sigma_Hz=None), "elastic-full")
    like0 = PeakLikelihood(homogeneous, dataclasses.replace(peaks, fwhm_Hz=None,
                                                            fwhm_sigma_Hz=None))
    biased = least_squares(like0, np.random.default_rng(0), n_candidates=16, n_starts=1)
    bias = biased.values["K_N_N_per_m"] / peaks.truth["K_N_N_per_m"] - 1
    assert bias < -0.03
    assert abs(bias) * peaks.truth["K_N_N_per_m"] > 10 * biased.stderr["K_N_N_per_m"]


def test_a_spread_in_the_scene_is_a_free_parameter_started_there(tmp_path):
    scene, peaks = spread_case(tmp_path, np.random.default_rng(2), wavelengths=(2e-6,))
    problem = build_problem(scene, peaks, "elastic-full")
    spread = problem.free[problem.names.index("stiffness_spread")]
    assert spread.start == 0.06 and spread.log
    assert (spread.prior.kind, spread.prior.lower, spread.prior.upper) == (
        "log-uniform", 1e-3, 0.6)
    # The forward solve is the mean sphere's; the spread enters through the lines.
    assert problem.monolayer.stiffness_spread == 0.0
    like = PeakLikelihood(problem, peaks)
    u = np.tile(problem.start_u, (2, 1))
    u[1, problem.names.index("stiffness_spread")] = np.log(0.1)
    terms = like.terms(u)
    sphere = int(np.argmin(np.abs(peaks.f_Hz - 1.3e8)))
    slot = int(np.nanargmin(np.abs(terms.f_model_Hz[0, sphere] - 1.3e8)))
    width = terms.halfwidth_model_Hz[:, sphere, slot]
    # The half width grows with the spread (0.06 -> 0.1: about 0.6 -> 1 of the truth's).
    assert width[1] > 1.4 * width[0]
    assert abs(2 * width[1] - peaks.fwhm_Hz[sphere]) < 4 * peaks.fwhm_sigma_Hz[sphere]


def test_a_free_spread_needs_measured_widths(tmp_path):
    scene, peaks = spread_case(tmp_path, np.random.default_rng(2), wavelengths=(2e-6,))
    bare = dataclasses.replace(peaks, fwhm_Hz=None, fwhm_sigma_Hz=None)
    with pytest.raises(InputError, match="no fwhm_Hz column: only the line widths"):
        build_problem(scene, bare, "elastic-full")


def test_without_a_spread_nothing_changes(tmp_path):
    scene, peaks = vertical_case(tmp_path, np.random.default_rng(3))
    problem = build_problem(scene, peaks, "vertical")
    assert "stiffness_spread" not in problem.names and "stiffness_spread" not in problem.fixed


@pytest.mark.parametrize("contact,extra,match", [
    ("work_of_adhesion_J_m2 = 0.063\nstiffness_spread = 0.1", "interacting",
     "isolated spheres only"),
    ("work_of_adhesion_J_m2 = 0.063", "diameter", "sphere.diameter_spread = 0.03"),
])
def test_spreads_the_fit_cannot_model_are_refused(tmp_path, contact, extra, match):
    path = scene_file(tmp_path, model="elastic-full", contact=contact,
                      interacting=extra == "interacting")
    if extra == "diameter":
        text = path.read_text().replace("poisson_ratio = 0.17\n",
                                        "poisson_ratio = 0.17\ndiameter_spread = 0.03\n", 1)
        path.write_text(text)
    try:
        scene = load_scene(path)
    except InputError as exc:       # the loader may refuse it first, naming the key
        assert "spread" in str(exc)
        return
    _, peaks = vertical_case(tmp_path, np.random.default_rng(3))
    with pytest.raises(InputError, match=match):
        build_problem(scene, peaks, "elastic-full")


def _diameter_case(tmp_path, rng, diameter_spread, wavelengths=(2e-6, 3e-6, 4e-6, 6e-6, 8e-6)):
    """Isolated silica with a lognormal *diameter* spread (no contact disorder), loss 0.02,
    `elastic-full`: the lines of `monofit.models.response` found by the slow route
    (`broadened_line`) at the mean sphere's poles, noise 0.2 MHz on Re f and 0.4 MHz on the
    FWHM a record shows (as `spread_case`). The scene states the diameter spread."""
    from monofit.models import DispersionError, solve
    from monofit.models.broadening import broadened_line

    path = scene_file(tmp_path, model="elastic-full", name="diameters",
                      contact="work_of_adhesion_J_m2 = 0.063\nloss_factor = 0.02")
    path.write_text(path.read_text().replace(
        "poisson_ratio = 0.17\n", f"poisson_ratio = 0.17\ndiameter_spread = {diameter_spread!r}\n",
        1))
    scene = load_scene(path)
    mean = dataclasses.replace(scene.monolayer, diameter_spread=0.0)
    from monofit.inference.spread_widths import spread_gaussian_fwhm
    from monofit.inference.walkoff import voigt_fwhm

    k_rows, lines, pole_half = [], [], []
    for k in 2.0 * np.pi / np.asarray(wavelengths):
        poles = solve(mean, [k], "elastic-full", leaky=True).f_Hz[0]
        for pole in poles[np.isfinite(poles)]:
            try:
                lines.append(broadened_line(scene.monolayer, k, pole.real, "elastic-full"))
            except DispersionError:
                continue
            k_rows.append(k)
            pole_half.append(pole.imag)
    lines, pole_half = np.array(lines), np.array(pole_half)
    # the record's width: the Voigt of the pole's Lorentzian and the line's Gaussian part
    gauss = spread_gaussian_fwhm(lines.imag, pole_half)
    record = np.where(gauss > 0, voigt_fwhm(2.0 * pole_half, gauss), 2.0 * lines.imag)
    n = len(lines)
    from monofit.formats.peaks import Peaks

    peaks = Peaks(k_rad_per_m=np.array(k_rows), f_Hz=lines.real + 0.2e6 * rng.standard_normal(n),
                  sigma_Hz=np.full(n, 0.2e6),
                  fwhm_Hz=record + 0.4e6 * rng.standard_normal(n),
                  fwhm_sigma_Hz=np.full(n, 0.4e6),
                  truth={"K_N_N_per_m": mean.K_N, "K_S_N_per_m": mean.K_S})
    return scene, peaks


def test_a_diameter_spread_is_fitted_as_its_equivalent_stiffness_spread(tmp_path):
    """sphere.diameter_spread s_D of isolated spheres: the fit's one spread, started at
    (7/3) s_D (the equivalent stiffness spread), on the mean sphere; interacting spheres
    with it are refused."""
    scene, peaks = spread_case(tmp_path, np.random.default_rng(2), wavelengths=(2e-6,))
    path = scene_file(tmp_path, model="elastic-full", name="d",
                      contact="work_of_adhesion_J_m2 = 0.063\nloss_factor = 0.02")
    path.write_text(path.read_text().replace(
        "poisson_ratio = 0.17\n", "poisson_ratio = 0.17\ndiameter_spread = 0.03\n", 1))
    problem = build_problem(load_scene(path), peaks, "elastic-full")
    spread = problem.free[problem.names.index("stiffness_spread")]
    assert abs(spread.start - 0.07) < 1e-12
    assert problem.monolayer.diameter_spread == 0.0 == problem.monolayer.stiffness_spread
    interacting = scene_file(tmp_path, model="elastic-full", name="di", interacting=True)
    interacting.write_text(interacting.read_text().replace(
        "poisson_ratio = 0.17\n", "poisson_ratio = 0.17\ndiameter_spread = 0.03\n", 1))
    try:
        refused = load_scene(interacting)
    except InputError as exc:       # the loader may refuse it first, naming the key
        assert "spread" in str(exc)
        return
    with pytest.raises(InputError, match="isolated spheres only"):
        build_problem(refused, peaks, "elastic-full")


@pytest.mark.slow
def test_lines_of_a_diameter_spread_give_the_equivalent_stiffness_spread(tmp_path):
    """Lines of a diameter spread 0.043 (made through models.response, no contact
    disorder), fitted with the one spread free: it comes out at (7/3) 0.043 = 0.1 within
    3 standard errors plus the second-order difference of the two ensembles (3 %), and the
    springs at exp(4 s_D^2) = 1.0074 times the ensemble's mean springs (the equivalent
    stiffness ensemble's) inside 3 standard errors; not at the mean springs themselves."""
    scene, peaks = _diameter_case(tmp_path, np.random.default_rng(5), 0.043)
    problem = build_problem(scene, peaks, "elastic-full")
    assert problem.names == ("K_N_N_per_m", "K_S_N_per_m", "stiffness_spread")
    result = least_squares(PeakLikelihood(problem, peaks), np.random.default_rng(0),
                           n_candidates=16, n_starts=1)
    assert result.success
    s = result.values["stiffness_spread"]
    assert abs(s - 7 / 3 * 0.043) < 3 * result.stderr["stiffness_spread"] + 0.03 * s
    factor = equivalent_stiffness_factor(0.043)
    for name in ("K_N_N_per_m", "K_S_N_per_m"):
        expected = factor * peaks.truth[name]
        assert abs(result.values[name] - expected) < 3 * result.stderr[name], name
    assert result.values["K_N_N_per_m"] - peaks.truth["K_N_N_per_m"] > \
        2 * result.stderr["K_N_N_per_m"]
