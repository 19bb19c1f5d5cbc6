"""What the fast comparison shares between candidates: the local look as the global
search's local route (its optimum kept where it ends higher, the Nelder-Mead starts stopped
at the first that reaches it), and the model choices and forward-call times made once."""
from dataclasses import replace
from types import MappingProxyType, SimpleNamespace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers.fitcases import longwave_case
from monofit.errors import FitError
from monofit.inference import model_choice, param_choice, scene_fit
from monofit.inference.least_squares import _SAME_OPTIMUM_SD, _same_optimum, least_squares
from monofit.inference.likelihood import PeakLikelihood
from monofit.inference.param_choice import Candidate, _global_fit
from monofit.inference.params import build_problem


@pytest.fixture(scope="module")
def longwave(tmp_path_factory):
    scene, peaks = longwave_case(tmp_path_factory.mktemp("lw"), np.random.default_rng(3))
    problem = build_problem(scene, peaks, scene.model)
    likelihood = PeakLikelihood(problem, peaks)
    truth_u = np.log([peaks.truth[name] for name in problem.names])
    optimum = least_squares(likelihood, np.random.default_rng(0), n_starts=1, n_candidates=0,
                            schedule=(0.0, 0.0), start_u=truth_u,
                            local="levenberg-marquardt")
    return scene, peaks, likelihood, optimum


def test_same_optimum_within_a_tenth_of_a_standard_error(longwave):
    """Inside 0.1 standard errors in every parameter it is the optimum, beyond not; a
    parameter without a standard error is judged on 1e-3 of its span."""
    _, _, likelihood, optimum = longwave
    problem = likelihood.problem
    sd = optimum.stderr_u
    assert np.all(np.isfinite(sd) & (sd > 0))
    assert _same_optimum(problem, optimum.u + 0.9 * _SAME_OPTIMUM_SD * sd * np.array([1, -1]),
                         optimum)
    assert not _same_optimum(problem, optimum.u + np.array([1.1 * _SAME_OPTIMUM_SD * sd[0], 0]),
                             optimum)
    assert not _same_optimum(problem, optimum.u[:1], optimum)   # another dimension
    span = problem.u_upper - problem.u_lower
    unknown = SimpleNamespace(u=optimum.u, stderr_u=np.array([np.nan, sd[1]]))
    assert _same_optimum(problem, optimum.u + np.array([0.9e-3 * span[0], 0]), unknown)
    assert not _same_optimum(problem, optimum.u + np.array([1.1e-3 * span[0], 0]), unknown)


def test_known_optimum_stops_the_starts_and_keeps_the_optimum(longwave):
    """A global search of two starts, with and without the optimum known: with it, one
    Nelder-Mead start (the first ends there), fewer likelihood calls, and the same optimum
    to 0.01 standard errors and ln L to 1e-4; with a known point 5 standard errors off
    (no start ends there) both starts run, as without one."""
    _, _, likelihood, optimum = longwave

    def search(known):
        return least_squares(likelihood, np.random.default_rng(7), n_starts=2, n_candidates=8,
                             population=4, rounds=4, known_optimum=known)

    plain, shared = search(None), search(optimum)
    assert len(plain.starts) == 2 and len(shared.starts) == 1
    assert shared.n_calls < plain.n_calls
    assert_allclose(shared.u, plain.u, rtol=0, atol=0.01 * plain.stderr_u.min())
    assert shared.log_likelihood == pytest.approx(plain.log_likelihood, abs=1e-4)
    far = SimpleNamespace(u=optimum.u + 5.0 * optimum.stderr_u, stderr_u=optimum.stderr_u)
    assert len(search(far).starts) == 2


def _fit(model, log_likelihood, dropped=False):
    return SimpleNamespace(model=model, layers_dropped=dropped,
                           lsq=SimpleNamespace(log_likelihood=log_likelihood))


@pytest.mark.parametrize("look_ln_l, expect", [(-10.0, "look"), (-10.5, "global")])
def test_global_fit_keeps_the_higher_of_the_look_and_the_search(monkeypatch, look_ln_l,
                                                                 expect):
    """The look replaces the global optimum only where it ends higher; the search is given
    the look as its known optimum and no Nelder-Mead start from the nested optimum."""
    calls = []
    searched = _fit("elastic-longwave", -10.2)
    look = _fit("elastic-longwave", look_ln_l)

    def fake(scene, peaks, **options):
        calls.append(options)
        return searched

    monkeypatch.setattr(param_choice, "fit_least_squares", fake)
    chosen = _global_fit(None, None, Candidate("stiffness", False), {"K_N": 1.0}, look, seed=0)
    assert chosen is (look if expect == "look" else searched)
    assert calls == [{"known_optimum": look, "seed": 0}]


def test_global_fit_takes_the_nested_route_when_the_models_differ(monkeypatch):
    """A global search that settles on another model than the look's is made again with
    the Nelder-Mead route from the nested optimum, as without a look; without a look that
    route is the only one."""
    calls = []
    other = _fit("elastic-discrete", -9.0)

    def fake(scene, peaks, **options):
        calls.append(options)
        return other

    monkeypatch.setattr(param_choice, "fit_least_squares", fake)
    nested = {"K_N": 1.0}
    assert _global_fit(None, None, Candidate("stiffness", True), nested,
                       _fit("elastic-full", -8.0)) is other
    assert [set(c) for c in calls] == [{"known_optimum"}, {"start"}]
    assert calls[1]["start"] is nested
    calls.clear()
    assert _global_fit(None, None, Candidate("stiffness", True), nested, None) is other
    assert calls == [{"start": nested}]


def test_timings_are_measured_once_and_the_choice_is_unchanged(longwave, monkeypatch):
    """Two choices sharing `timings`: the second times no model (every key already
    there), and both choose as a choice without it, with the same discrepancies."""
    scene, peaks, _, _ = longwave
    timed = []
    original = model_choice.best_time

    def counting(fn, repeats=3):
        timed.append(fn)
        return original(fn, 1)

    monkeypatch.setattr(model_choice, "best_time", counting)
    sigma = np.full(len(peaks.f_Hz), 0.5e6)
    args = (scene.monolayer, peaks.k_rad_per_m, peaks.f_Hz, sigma)
    alone = model_choice.choose_model(*args)
    n_alone = len(timed)
    timed.clear()
    shared = {}
    first = model_choice.choose_model(*args, timings=shared)
    assert len(timed) == n_alone == len(shared) > 0
    timed.clear()
    second = model_choice.choose_model(*args, timings=shared)
    assert timed == []
    for choice in (first, second):
        assert choice.model == alone.model
        assert choice.discrepancy_sigma == alone.discrepancy_sigma
    assert second.forward_call_s == first.forward_call_s


def test_fits_sharing_a_memo_choose_the_model_before_the_fit_once(longwave, monkeypatch):
    """Two fits of one scene with one memo: the model choice before the fit is made once
    (the re-check at each optimum is made for each), and the fit is the one without the
    memo (the same optimum, bit for bit)."""
    scene, peaks, _, _ = longwave
    scene = replace(scene, model="auto")
    made = []
    original = scene_fit.fit_choice

    def counting(*args, **kwargs):
        made.append(args[3] if len(args) > 3 else kwargs.get("parameters"))
        return original(*args, **kwargs)

    monkeypatch.setattr(scene_fit, "fit_choice", counting)
    options = {"seed": 1, "n_starts": 1, "n_candidates": 4, "population": 2, "rounds": 2}
    alone = scene_fit.fit_least_squares(scene, peaks, **options)
    made.clear()
    memo = {}
    fits = [scene_fit.fit_least_squares(scene, peaks, choices=memo, **options)
            for _ in range(2)]
    before_fit = [p for p in made if p is None]
    assert len(before_fit) == 1 and len(made) == 3
    for fit in fits:
        assert fit.model == alone.model
        assert_allclose(fit.lsq.u, alone.lsq.u, rtol=0, atol=0)


def _proxied(value):
    return SimpleNamespace(values=MappingProxyType({"K_N": value}), u=np.array([value]))


def _raise(error):
    raise error


def test_second_process_returns_what_this_one_would():
    """A function run in the forked process gives its value (read-only mappings
    included), its FitError raised here, and None, logged, for any other failure."""
    handle = param_choice._in_child(lambda: _proxied(2.5))
    if handle is None:
        pytest.skip("no fork on this platform")
    value = handle.result()
    assert dict(value.values) == {"K_N": 2.5} and isinstance(value.values, MappingProxyType)
    assert_allclose(value.u, [2.5], rtol=0, atol=0)
    with pytest.raises(FitError, match="no optimum"):
        param_choice._in_child(lambda: _raise(FitError("no optimum"))).result()
    assert param_choice._in_child(lambda: _raise(RuntimeError("broken"))).result() is None


def test_merged_choices_keep_this_process_s():
    """The second process's model choices and timings fill in what this one lacks and
    never replace what it has."""
    ours = {"timings": {"a": 1.0}, "x": "ours"}
    fitted = object()
    theirs = {"timings": {"a": 2.0, "b": 3.0}, "x": "theirs", "y": "theirs"}
    assert param_choice._merged((fitted, theirs, 4.5), ours) == (fitted, 4.5)
    assert ours == {"timings": {"a": 1.0, "b": 3.0}, "x": "ours", "y": "theirs"}
    assert param_choice._merged(None, ours) == (None, 0.0)


@pytest.mark.long
def test_parallel_comparison_is_the_sequential_one():
    """On the interacting silica benchmark scene, the comparison with the second candidate
    searched in a second process is the one without, row by row: the same choice and
    searches, ln L to 1e-6 and the optima to 1e-3 standard errors (another process's
    memory layout can round an ulp otherwise, and a search carries that on)."""
    from helpers.paths import ROOT
    from monofit import load_scene, read_peaks

    data = ROOT / "data_synthetic"
    scene = load_scene(data / "scenes" / "silica-interacting.toml")
    peaks = read_peaks(data / "peaks" / "silica-interacting.csv")
    runs = [param_choice.compare_parameterisations(scene, peaks, seed=3, fast=True,
                                                   n_candidates=16, parallel=parallel)
            for parallel in (True, False)]
    assert runs[0].chosen == runs[1].chosen
    # the second candidate's row: its own search time, not the wait for it
    assert runs[0].fits[1].wall_s > 0.2 * runs[1].fits[1].wall_s
    for a, b in zip(runs[0].fits, runs[1].fits):
        assert a.ok == b.ok and a.search == b.search
        if a.ok:
            assert a.log_likelihood == pytest.approx(b.log_likelihood, abs=1e-6)
            assert_allclose(a.fit.lsq.u, b.fit.lsq.u, rtol=0,
                            atol=1e-3 * np.nanmin(b.fit.lsq.stderr_u))


def test_no_second_process_while_other_threads_run():
    """A fork copies only the calling thread: with another thread running, no child."""
    import threading

    stop = threading.Event()
    other = threading.Thread(target=stop.wait)
    other.start()
    try:
        assert param_choice._in_child(lambda: 1) is None
    finally:
        stop.set()
        other.join()
