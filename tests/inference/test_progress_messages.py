"""Progress off a terminal (plain sampler lines through the `monofit` logger) and console
comparisons that hold."""
from __future__ import annotations

import logging

import numpy as np
import pytest

from helpers.fitcases import vertical_case
from monofit.inference import posterior as posterior_module
from monofit.inference.likelihood import LogPosterior, PeakLikelihood
from monofit.inference.model_choice import _cost_comparison
from monofit.inference.params import build_problem
from monofit.inference.posterior import SamplerSettings, sample_posterior


def test_the_sampler_logs_plain_progress_lines_without_a_bar(tmp_path, rng, monkeypatch,
                                                             caplog):
    scene, peaks = vertical_case(tmp_path, rng)
    problem = build_problem(scene, peaks, scene.model)
    like = PeakLikelihood(problem, peaks)
    monkeypatch.setattr(posterior_module, "PROGRESS_INTERVAL_S", 0.0)   # every step
    settings = SamplerSettings(n_walkers=8, max_steps=12, tau_factor=1e9, check_every=6,
                               progress=False)
    with caplog.at_level(logging.INFO, logger="monofit.inference.posterior"):
        sample_posterior(LogPosterior(like), problem.start_u, np.full(problem.ndim, 0.01),
                         None, settings, seed=1)
    lines = [r.getMessage() for r in caplog.records if "posterior: step" in r.getMessage()]
    assert lines[0] == "posterior: step 1 (at most 12)"
    assert len(lines) == 12 and lines[-1].startswith("posterior: step 12 (at most 12), tau_max")


@pytest.mark.parametrize(("reference", "own", "text"), [
    (0.0132, 0.0132, "the same cost within 1 %"),
    (0.0132, 0.01315, "the same cost within 1 %"),
    (0.0200, 0.0100, "saves 10 ms a call"),
    (0.0100, 0.0202, "costs 10.2 ms a call more"),
])
def test_cost_comparisons_say_what_holds(reference, own, text):
    assert _cost_comparison(reference, own) == text
