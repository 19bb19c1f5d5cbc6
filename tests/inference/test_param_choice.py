"""Parameters only where the data speak: the comparison of parameterisations, its criteria
recomputed independently, the Laplace evidence against quadrature, and the choice on the
benchmark scenes (least squares only, small settings)."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers.fitcases import longwave_case, scene_file, vertical_case
from helpers.paths import ROOT
from monofit import load_scene, read_peaks
from monofit.errors import InputError
from monofit.inference.param_choice import (
    BIC_MARGIN,
    Candidate,
    candidate_scene,
    candidates,
    compare_parameterisations,
    comparison_markdown,
    comparison_table,
    grid_log_evidence,
    laplace_log_evidence,
)
from monofit.inference.params import build_problem
from monofit.inference.scene_fit import fit_least_squares
from monofit.inference.workflow import run_fit
from monofit.models import contact_stiffness

DATA = ROOT / "data_synthetic"
SMALL = {"seed": 3, "n_starts": 1, "n_candidates": 32}
#: The benchmark comparisons of the module fixture, by kind: "full", every candidate
#: searched from the scene's [contact] guess alone (no Latin-hypercube candidates; the same
#: choices and criteria, 0.69 of the CPU time); "fast", the comparison of every fit (nested
#: candidates fitted from the nested optimum first, the early stop, the second candidate
#: in a second process) with SMALL's population search. The population search over
#: candidates is the default of every fit (tests/inference/test_fit.py, test_workflow.py).
OPTIONS = {"full": {**SMALL, "n_candidates": 0}, "fast": {**SMALL, "fast": True}}
#: The comparisons the tests below check: the fast one on the isolated scene and the full
#: one on the interacting scene by default; the full one on the isolated scene (its five
#: candidates searched in full, about 20 s of CPU) on demand (`-m slow`).
CASES = [
    pytest.param("silica-isolated", "fast", id="isolated-fast"),
    pytest.param("silica-isolated", "full", id="isolated-full", marks=pytest.mark.slow),
    pytest.param("silica-interacting", "full", id="interacting-full"),
]


def benchmark(name):
    return (load_scene(DATA / "scenes" / f"{name}.toml"),
            read_peaks(DATA / "peaks" / f"{name}.csv"))


@pytest.fixture(scope="module")
def compared():
    """``compared(name, kind)``: the scene, its peaks and their comparison of `kind`
    (:data:`OPTIONS`), each made once for the module."""
    made = {}

    def comparison(name, kind):
        if (name, kind) not in made:
            scene, peaks = benchmark(name)
            made[name, kind] = (scene, peaks,
                                compare_parameterisations(scene, peaks, **OPTIONS[kind]))
        return made[name, kind]

    return comparison


@pytest.mark.parametrize("kind", [
    "fast", pytest.param("full", marks=pytest.mark.slow)])
def test_isolated_scene_is_not_fitted_with_sphere_sphere_springs(compared, kind):
    """The choice on the isolated scene, by the comparison of every fit (the full one, every
    candidate searched from the guess, on demand; it runs by default on the interacting
    scene: test_interacting_scene_keeps_them, test_criteria_recomputed,
    test_nested_fits_never_end_below_the_simpler_one)."""
    _, _, comparison = compared("silica-isolated", kind)
    assert not comparison.chosen_candidate.interacting
    assert comparison.chosen_candidate.name == "adhesion, isolated"   # the truth is DMT/Mindlin
    problem = comparison.chosen_fit.problem
    assert not problem.interacting
    assert not {"G_N_N_per_m", "G_S_N_per_m"} & set(comparison.chosen_fit.lsq.values)
    rows = comparison.rows()
    # (a candidate the least squares cannot fit is kept as a row with its error and no
    # criteria: on the trace-made peaks, sigmas of kHz, the four free springs of "stiffness,
    # interacting" end with fewer peaks on a branch than parameters)
    for row in rows:
        assert (row["bic"] is None) == bool(row["error"]), row
    best_interacting = min(r["bic"] for r in rows if r["interacting"] and r["bic"] is not None)
    assert best_interacting - comparison.fits[comparison.chosen].bic > 10 * BIC_MARGIN


def test_interacting_scene_keeps_them(compared):
    _, peaks, comparison = compared("silica-interacting", "full")
    assert comparison.chosen_candidate.interacting
    values = comparison.chosen_fit.lsq.values
    for name in ("G_N_N_per_m", "G_S_N_per_m"):
        assert_allclose(values[name], peaks.truth[name], rtol=0.02)
    best_isolated = min(r["bic"] for r in comparison.rows() if not r["interacting"])
    assert best_isolated - comparison.fits[comparison.chosen].bic > 10 * BIC_MARGIN


@pytest.mark.parametrize(("name", "kind"), CASES)
def test_criteria_recomputed(compared, name, kind):
    """AIC = 2k - 2 ln L and BIC = k ln n - 2 ln L from each fit's own likelihood and
    parameter count, and the choice is the documented rule applied to them."""
    _, peaks, comparison = compared(name, kind)
    n = len(peaks.f_Hz)
    bic = {}
    for fit, row in zip(comparison.fits, comparison.rows()):
        if not fit.ok:                     # not fitted: said why, no criteria
            assert row["error"] and row["bic"] is None and row["log_likelihood"] is None
            continue
        lsq, problem = fit.fit.lsq, fit.fit.problem
        log_like = float(fit.fit.likelihood(lsq.u[None, :])[0])   # ln L at the optimum, anew
        k = len(problem.free)
        assert row["n_free"] == k and row["n_peaks"] == n
        assert_allclose(row["log_likelihood"], log_like, rtol=1e-12)
        assert_allclose(row["aic"], 2 * k - 2 * log_like, rtol=1e-12)
        assert_allclose(row["bic"], k * math.log(n) - 2 * log_like, rtol=1e-12)
        bic[row["candidate"]] = k * math.log(n) - 2 * log_like
    best = min(bic, key=bic.get)
    if sorted(bic.values())[1] - bic[best] >= BIC_MARGIN:
        assert comparison.chosen_candidate.name == best
        assert comparison.decided_by == "BIC"
    table = comparison_table(comparison)
    assert list(table.loc[table["chosen"], "candidate"]) == [comparison.chosen_candidate.name]
    assert_allclose(table["delta_bic"], table["bic"] - table["bic"].min(), atol=1e-9)


@pytest.mark.parametrize(("name", "kind"), CASES)
def test_nested_fits_never_end_below_the_simpler_one(compared, name, kind):
    _, _, comparison = compared(name, kind)
    ln_l = {fit.candidate.name: fit.log_likelihood for fit in comparison.fits if fit.ok}
    errors = {fit.candidate.name: fit.error for fit in comparison.fits if not fit.ok}
    for rich, simple in (("stiffness, isolated", "adhesion, isolated"),
                         ("adhesion, interacting", "single-adhesion, interacting"),
                         ("stiffness, interacting", "adhesion, interacting")):
        assert simple in ln_l
        if rich in errors:
            # Not fitted (said why): the four free springs of "stiffness, interacting" on
            # the isolated scene's trace-made peaks. A limitation, not a lower optimum.
            assert (name, rich) == ("silica-isolated", "stiffness, interacting"), errors
            assert "least squares" in errors[rich]
            continue
        assert ln_l[rich] >= ln_l[simple] - 0.01


def test_candidates_follow_the_geometry():
    dense, _ = benchmark("silica-isolated")
    assert [c.name for c in candidates(dense)] == [
        "adhesion, isolated", "single-adhesion, interacting", "stiffness, isolated",
        "adhesion, interacting", "stiffness, interacting"]
    sparse, _ = benchmark("weak-coupling")          # one sphere per 1000 D^2: no contacts
    assert [c.name for c in candidates(sparse)] == ["adhesion, isolated", "stiffness, isolated"]


def test_candidate_scene_switches_the_sphere_sphere_springs():
    isolated, _ = benchmark("silica-isolated")
    interacting, _ = benchmark("silica-interacting")
    on = candidate_scene(isolated, Candidate("stiffness", True)).monolayer
    assert_allclose([on.G_N, on.G_S], [interacting.monolayer.G_N, interacting.monolayer.G_S],
                    rtol=1e-12)   # same materials and work of adhesion: the DMT/Mindlin guess
    off = candidate_scene(interacting, Candidate("adhesion", False))
    assert off.monolayer.is_isolated and off.fit.parameterisation == "adhesion"


def test_single_adhesion_ties_both_works(tmp_path, rng):
    scene = load_scene(scene_file(tmp_path, interacting=True, model="elastic-full",
                                  fit='[fit]\nparameterisation = "single-adhesion"\n'))
    _, peaks = vertical_case(tmp_path, rng)
    problem = build_problem(scene, peaks, "elastic-full")
    assert problem.names == ("work_of_adhesion_J_m2",)
    springs = problem.derived({"work_of_adhesion_J_m2": np.array([0.02, 0.063])})
    m = scene.monolayer
    for i, w in enumerate((0.02, 0.063)):
        direct = contact_stiffness(m.sphere, m.substrate, m.diameter, w, w, interacting=True)
        assert_allclose([springs[n][i] for n in ("K_N_N_per_m", "K_S_N_per_m", "G_N_N_per_m",
                                                  "G_S_N_per_m")],
                        [direct.K_N, direct.K_S, direct.G_N, direct.G_S], rtol=1e-12)
    assert problem.derived_source("G_S_N_per_m") == "work_of_adhesion_J_m2"


def test_auto_fit_table_accepts_either_parameterisation(tmp_path):
    scene = load_scene(scene_file(tmp_path, fit="[fit.work_of_adhesion_J_m2]\nmax = 1.0\n"
                                  "[fit.K_N_N_per_m]\nmax = 5000.0\n"))
    assert scene.fit.parameterisation == "auto"
    adhesion = candidate_scene(scene, Candidate("adhesion", False))
    assert set(adhesion.fit.parameters) == {"work_of_adhesion_J_m2"}
    with pytest.raises(InputError, match="fit.sphere_work_of_adhesion_J_m2"):
        load_scene(scene_file(tmp_path, interacting=True, name="single",
                              fit='[fit]\nparameterisation = "single-adhesion"\n'
                              "[fit.sphere_work_of_adhesion_J_m2]\nmax = 1.0\n"))


def _quadrature(likelihood, lower, upper, n):
    """ln of the integral of L pi over a box, by the trapezoid rule on an n^d grid."""
    problem = likelihood.problem
    axes = [np.linspace(lo, hi, n) for lo, hi in zip(lower, upper)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes))
    f = likelihood(grid) + problem.log_prior(grid)
    top = f.max()
    values = np.exp(f - top).reshape((n,) * len(axes))
    for axis in axes:
        values = np.trapezoid(values, axis, axis=0)
    return top + math.log(values)


@pytest.mark.parametrize("parameterisation", ["adhesion", "stiffness"])
def test_laplace_evidence_against_quadrature(tmp_path, rng, parameterisation):
    """Both contact springs seen (elastic-longwave): the posterior is close to Gaussian, and
    Laplace's ln Z agrees with a direct integral over +-7 sd to 0.005."""
    scene, peaks = longwave_case(tmp_path, rng, guess_factor=1.1,
                                 fit=f'[fit]\nparameterisation = "{parameterisation}"\n')
    fitted = fit_least_squares(scene, peaks, seed=1, n_starts=1, n_candidates=32)
    lsq = fitted.lsq
    evidence = laplace_log_evidence(fitted.likelihood, lsq.u, lsq.stderr_u)
    assert evidence.reliable, evidence.note
    sd = lsq.stderr_u
    assert np.all(np.isfinite(sd))
    direct = _quadrature(fitted.likelihood, lsq.u - 7 * sd, lsq.u + 7 * sd,
                         201 if len(sd) == 1 else 61)
    assert abs(evidence.log_evidence - direct) < 0.005
    assert abs(grid_log_evidence(fitted.likelihood, lsq.u, sd) - direct) < 0.005


def test_laplace_unreliable_for_an_unseen_parameter(tmp_path, rng):
    """K_S under the vertical model: the data do not constrain it, and Laplace says so;
    the grid integrates it over its whole prior, which is normalised, so the evidence is
    that of K_S held fixed."""
    scene, peaks = vertical_case(tmp_path, rng, fit='[fit]\nparameterisation = "stiffness"\n')
    fitted = fit_least_squares(scene, peaks, seed=1, n_starts=1, n_candidates=32)
    lsq = fitted.lsq
    evidence = laplace_log_evidence(fitted.likelihood, lsq.u, lsq.stderr_u)
    assert not evidence.reliable and evidence.note
    assert not np.isfinite(lsq.stderr_u[1])
    free = grid_log_evidence(fitted.likelihood, lsq.u, lsq.stderr_u)
    held = load_scene(scene_file(tmp_path, name="held", fit=(
        '[fit]\nparameterisation = "stiffness"\n[fit.K_S_N_per_m]\nfixed = true\n'
        f"value = {lsq.values['K_S_N_per_m']!r}\n")))
    one = fit_least_squares(held, peaks, seed=1, n_starts=1, n_candidates=32)
    assert one.problem.names == ("K_N_N_per_m",)
    assert abs(free - grid_log_evidence(one.likelihood, one.lsq.u, one.lsq.stderr_u)) < 0.01


def test_forced_parameterisation_is_one_row(tmp_path, rng):
    scene, peaks = vertical_case(tmp_path, rng, fit='[fit]\nparameterisation = "stiffness"\n')
    comparison = compare_parameterisations(scene, peaks, **SMALL)
    assert [f.candidate.name for f in comparison.fits] == ["stiffness, isolated"]
    assert comparison.decided_by == "forced: fit.parameterisation = 'stiffness'"
    override = compare_parameterisations(scene, peaks, parameterisation="adhesion", **SMALL)
    assert override.chosen_candidate.name == "adhesion, isolated"
    assert override.decided_by.startswith("forced: the parameterisation option")
    with pytest.raises(InputError, match="'springs'"):
        compare_parameterisations(scene, peaks, parameterisation="springs")


def test_run_fit_samples_the_chosen_one_and_reports_the_table(tmp_path, rng):
    """Vertical model, isolated spheres: K_S is invisible, so the tied parameterisation
    (one work of adhesion) wins; result.json carries the table."""
    scene, peaks = vertical_case(tmp_path, rng, fit="[fit]\nn_walkers = 8\nn_starts = 1\n")
    outcome = run_fit(peaks, scene, tmp_path / "out", seed=5, max_steps=200, progress=False,
                      n_candidates=32)
    result = outcome.result
    comparison = result["parameterisation_comparison"]
    assert comparison["chosen"] == "adhesion, isolated"
    assert result["parameterisation"] == "adhesion" == comparison["parameterisation"]
    assert set(result["parameters"]) == {"work_of_adhesion_J_m2", "K_N_N_per_m", "K_S_N_per_m"}
    assert outcome.problem.names == ("work_of_adhesion_J_m2",)
    table = comparison_table(result)
    assert set(table["candidate"]) == {c.name for c in candidates(scene)}
    chosen = table[table["chosen"]].iloc[0]
    assert chosen["candidate"] == "adhesion, isolated"
    assert_allclose(chosen["log_likelihood"], result["least_squares"]["log_likelihood"],
                    rtol=1e-12)
    assert "**adhesion, isolated**" in comparison_markdown(result)
    assert result["timing_s"]["parameterisation_comparison"] > 0


def _coated_close_packed(tmp_path, interacting: bool, fit: str = ""):
    """Silica spheres, square close packing, on 2 um of polystyrene-like film on silica: the
    film, not the half-space, is what the spheres touch."""
    text = scene_file(tmp_path, interacting=interacting, model="elastic-longwave",
                      name="coated", fit=fit).read_text(encoding="utf-8")
    film = ("[[substrate.layers]]\nthickness_m = 2e-6\ndensity_kg_m3 = 1050.0\n"
            "youngs_modulus_Pa = 3.4e9\npoisson_ratio = 0.34\n\n[monolayer]")
    path = tmp_path / "coated.toml"
    path.write_text(text.replace("[monolayer]", film, 1), encoding="utf-8")
    return load_scene(path)


def test_interacting_candidate_on_a_coated_substrate_uses_the_films_springs(tmp_path):
    """The interacting candidate of an isolated close-packed scene guesses G_N, G_S from K_N,
    K_S with the DMT/Mindlin ratios against the contact material (the top film), as the
    priors do; against the bare half-space the guess would be 4.7 times too small here."""
    (tmp_path / "a").mkdir()
    isolated = _coated_close_packed(tmp_path / "a", False)
    m = isolated.monolayer
    film, half_space = m.contact_material, m.substrate
    assert film.youngs_modulus == 3.4e9 and half_space.youngs_modulus == 73e9
    on = candidate_scene(isolated, Candidate("adhesion", True)).monolayer
    w = 0.063   # the scene's work of adhesion: K_N, K_S are those of w against the film
    direct = contact_stiffness(m.sphere, film, m.diameter, w, w, interacting=True)
    assert_allclose([m.K_N, m.K_S], [direct.K_N, direct.K_S], rtol=1e-12)
    assert_allclose([on.G_N, on.G_S], [direct.G_N, direct.G_S], rtol=1e-12)
    wrong = contact_stiffness(m.sphere, half_space, m.diameter, w, w, interacting=True)
    assert abs(on.G_N / (m.K_N * wrong.G_N / wrong.K_N) - 1) > 0.5   # the drift this prevents
    # and the priors of the interacting scene's adhesion fit use the same unit springs
    (tmp_path / "b").mkdir()
    interacting = _coated_close_packed(tmp_path / "b", True,
                                       '[fit]\nparameterisation = "adhesion"\n')
    _, peaks = vertical_case(tmp_path, np.random.default_rng(3))
    problem = build_problem(interacting, peaks, "elastic-longwave")
    springs = problem.derived({"work_of_adhesion_J_m2": np.array([w]),
                               "sphere_work_of_adhesion_J_m2": np.array([w])})
    assert_allclose([springs[n][0] for n in ("K_N_N_per_m", "K_S_N_per_m", "G_N_N_per_m",
                                               "G_S_N_per_m")],
                    [direct.K_N, direct.K_S, direct.G_N, direct.G_S], rtol=1e-12)
