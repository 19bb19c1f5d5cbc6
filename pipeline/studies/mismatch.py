"""The mismatch study: lab traces of a sample the fit does not model, and whether the fit
says so.

A two-population stiffness mixture. The sample is isolated spheres of which a fraction
:data:`MAJOR_FRACTION` (0.7) have springs K_A and the rest springs :data:`MINOR_FACTOR` K_A
(0.6: the four springs of a contact scale together through its radius), each population
with the lognormal spread s of the drawn truth and the scene's loss factor. The fit assumes
one lognormal population. Its frequencies f ~ K^(1/2) put the minor population's lines
sqrt(0.6) = 0.775 of the major's: two sphere lines where the fit has one, or one line
broadened and skewed where they merge.

The sample's response. For isolated spheres the mean response is exact in the dilute limit
as the number-weighted mean of the populations' dynamic stiffness seen by the substrate,
<Delta> = 0.7 <Delta>_A + 0.3 <Delta>_B (:func:`monofit.models.surface_response.
mixture_response`), each <Delta>_p the lognormal ensemble average of
:mod:`monofit.models.ensemble`: the average is linear in each sphere's stiffness. An
independent path from the fit's: the lab traces are made of that mixture, the fit's
likelihood broadens the branches of one lognormal. For interacting spheres no such sum
holds (the sphere-sphere springs couple neighbours of different populations: a coherent-
potential problem), and the study refuses them.

Truth. The fit's springs are its ensemble's mean E[K] (:mod:`monofit.models.ensemble`:
the monolayer's springs are the means), so the truth of the work of adhesion is the w that
gives the mixture's mean springs, K-bar = (0.7 + 0.3 x 0.6) K_A = 0.88 K_A, through DMT:
the draw of w from the fit's prior is that truth, and K_A = K-bar / 0.88. The other natural
definition, the w of the mixture's mean ln K (K_A 0.6^0.3 = 0.975 K-bar, w 0.927 times), is
reported beside it (``w_mean_ln_K.truth``, ``.in95``). The spread has no truth in a lognormal
family: the mixture's sd of ln K, sqrt(s^2 + 0.7 x 0.3 (ln 0.6)^2) = 0.24 to 0.28, is
recorded as the spread's truth and lies above the fit's prior (it is never covered and not
counted).

Per fit the row adds to the chain study's (:mod:`monofit.studies.chain_calibration`): the
verdict's status and warnings, ``warned`` (status not ``ok``), and ``failure``: the work of
adhesion's truth outside its 95 % interval and no warning raised. A vertical probe at few
grating periods does not see the horizontal-rotational branch, so the identifiability
warning names K_S (tied to K_N by Mindlin's ratio) on most fits of an isolated scene
whatever the sample; it says nothing of the mixture, and ``warned_beyond_ties`` and
``failure_beyond_ties`` count without it. The failure count is the
study's answer: tight intervals around a biased value, said by nothing.
"""
from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..formats.scene import Scene, load_scene
from ..models.surface_response import mixture_response
from .calibration import (
    CalibrationSettings,
    StudyKind,
    prepare_scene,
    run_study,
    study_fit,
)
from .chain_calibration import chain_columns, chain_problem, chain_truth_scene
from .synth_traces import default_settings, peaks_through_traces

__all__ = ["MAJOR_FRACTION", "MINOR_FACTOR", "MISMATCH_COLUMNS", "MISMATCH_STUDY",
           "mismatch_fit", "mismatch_summary", "mixture_populations", "mixture_sample",
           "mixture_spread",
           "run_mismatch_study"]


#: Fraction of the spheres in the major population (springs K_A).
MAJOR_FRACTION = 0.7
#: Springs of the minor population over the major's.
MINOR_FACTOR = 0.6
#: Columns a mismatch row adds to the chain study's.
MISMATCH_COLUMNS = ("w_mean_ln_K.truth", "w_mean_ln_K.in95", "verdict", "warnings", "warned",
                    "warned_beyond_ties", "failure", "failure_beyond_ties")

_W = "work_of_adhesion_J_m2"


def _mean_factor() -> float:
    """K-bar / K_A of the mixture."""
    return MAJOR_FRACTION + (1.0 - MAJOR_FRACTION) * MINOR_FACTOR


def mixture_spread(spread: float) -> float:
    """The mixture's sd of ln K for a within-population spread `spread`."""
    c = MAJOR_FRACTION
    return math.sqrt(spread**2 + c * (1.0 - c) * math.log(MINOR_FACTOR) ** 2)


def mixture_populations(monolayer) -> tuple[tuple, tuple[float, float]]:
    """The populations and fractions of a mixture whose mean springs are `monolayer`'s
    (isolated, with its spread and loss): K_A = K / 0.88 and 0.6 K_A in fractions 0.7 and
    0.3 (module docstring)."""
    if not monolayer.is_isolated:
        raise InputError("the mismatch study's mixture needs isolated spheres: a mixture of "
                         "interacting spheres has no exact mean response")
    major = 1.0 / _mean_factor()
    populations = tuple(monolayer.with_stiffness(K_N=monolayer.K_N * factor,
                                                 K_S=monolayer.K_S * factor)
                        for factor in (major, major * MINOR_FACTOR))
    return populations, (MAJOR_FRACTION, 1.0 - MAJOR_FRACTION)


def mixture_sample(monolayer):
    """The sample's response ``sample(k, f_Hz, model, decay_per_s)`` of the mixture of
    :func:`mixture_populations` (:func:`monofit.models.surface_response.mixture_response`)."""
    populations, fractions = mixture_populations(monolayer)

    def sample(k, f_Hz, model, decay_per_s):
        return mixture_response(populations, fractions, k, f_Hz, model,
                                decay_per_s=decay_per_s)

    return sample


def mismatch_columns(names: Sequence[str]) -> tuple[str, ...]:
    """The columns of a mismatch study's table for free parameters `names`."""
    return chain_columns(names) + MISMATCH_COLUMNS


def _mismatch_problem(scene: Scene):
    problem = chain_problem(scene)
    if _W not in problem.names or not scene.monolayer.is_isolated:
        raise InputError(f"{scene.path}: the mismatch study fits a work of adhesion of isolated "
                         f"spheres (parameterisation 'adhesion', interacting = false); the "
                         f"scene frees {list(problem.names)}")
    return problem


def mismatch_fit(scene_text: str, scene_file: str, index: int, seed: int,
                 settings: CalibrationSettings) -> dict:
    """One fit of a mismatch study (the dask task): draw, simulate the mixture's lab
    traces, extract, fit; :func:`monofit.studies.calibration.study_fit` of
    :data:`MISMATCH_STUDY`, arguments as :func:`monofit.studies.calibration.calibration_fit`.
    A failure of the method is a row with ``status = "failed"``."""
    return study_fit(MISMATCH_STUDY, scene_text, scene_file, index, seed, settings)


def _mixture_truth(drawn: Mapping[str, float]) -> tuple[dict[str, float], dict]:
    """The truth a mismatch row records, from the drawn one (the mixture's mean springs):
    the spread replaced by the mixture's sd of ln K (:func:`mixture_spread`), and the cell
    ``w_mean_ln_K.truth``, the work of adhesion of the mixture's mean ln K (module
    docstring)."""
    truth = dict(drawn)
    if "stiffness_spread" in truth:
        truth["stiffness_spread"] = mixture_spread(drawn["stiffness_spread"])
    w_ln = drawn[_W] * (MINOR_FACTOR ** (1.0 - MAJOR_FRACTION) / _mean_factor()) ** 3
    return truth, {"w_mean_ln_K.truth": w_ln}


def _verdict_cells(outcome, row: Mapping) -> dict:
    """A mismatch row's cells of the finished fit: ``w_mean_ln_K.in95``, the verdict, its
    warnings, and the failures with and without the identifiability warning (module
    docstring)."""
    estimate = outcome.record.parameter(_W)
    w_ln = row["w_mean_ln_K.truth"]
    verdict = outcome.record.verdict
    tie = outcome.record.document.get("identifiability") or {}
    others = [w for w in verdict.warnings if w != tie.get("warning")]
    warned = verdict.status != "ok"
    warned_beyond_ties = verdict.status == "failed" or bool(others)
    return {
        "w_mean_ln_K.in95": bool(estimate.value("q02.5") <= w_ln <= estimate.value("q97.5")),
        "verdict": verdict.status,
        "warnings": " | ".join(verdict.warnings),
        "warned": warned,
        "warned_beyond_ties": warned_beyond_ties,
        "failure": bool(not row[f"{_W}.in95"] and not warned),
        "failure_beyond_ties": bool(not row[f"{_W}.in95"] and not warned_beyond_ties),
    }


def _mixture_peaks(scene: Scene, problem, drawn: Mapping[str, float],
                   noise_seed: np.random.SeedSequence):
    """The peaks of a mismatch fit: lab traces of the mixture whose mean springs are the
    drawn truth's, seeded by the fit's noise stream, extracted; the cells ``traces_s`` and
    ``median_fwhm_over_f`` (as the chain study's)."""
    mean_scene = chain_truth_scene(scene, problem, drawn)
    started = time.perf_counter()
    peaks, _ = peaks_through_traces(mean_scene, seed=int(noise_seed.generate_state(1)[0]),
                                    sample=mixture_sample(mean_scene.monolayer))
    cells = {"traces_s": time.perf_counter() - started}
    if peaks.fwhm_Hz is not None:
        cells["median_fwhm_over_f"] = float(np.median(peaks.fwhm_Hz / peaks.f_Hz))
    return peaks, cells


def _mismatch_description(scene: Scene) -> dict:
    measurement = scene.measurement
    return {
        "data": "lab traces of a two-population stiffness mixture (isolated spheres: "
                f"{MAJOR_FRACTION:g} at K_A, {1 - MAJOR_FRACTION:g} at {MINOR_FACTOR:g} K_A, "
                "each with the drawn lognormal spread; mean springs those of the drawn w), "
                "simulated at the scene's grating periods and extracted as monofit synth-all "
                "makes a trace-made dataset; the fit assumes one lognormal population",
        "truth": "work_of_adhesion_J_m2: the w of the mixture's mean springs (the fit's "
                 "springs are its ensemble's mean); w_mean_ln_K: that of the mean ln K; "
                 "stiffness_spread: the mixture's sd of ln K",
        "grating_periods_m": [float(2 * np.pi / k) for k in measurement.k_rad_per_m],
    }


#: The mismatch study.
MISMATCH_STUDY = StudyKind("mismatch", mismatch_fit, _mismatch_problem, _mixture_peaks,
                           mismatch_columns, _mismatch_description, times_fit=True,
                           record_truth=_mixture_truth, finish=_verdict_cells)


def run_mismatch_study(scene_path: str | Path, n: int, out_dir: str | Path, **options):
    """Run (or resume, or extend) the mismatch study of a scene; returns (summary, batch,
    study). Options as :func:`monofit.studies.calibration.run_calibration`."""
    default_settings(prepare_scene(load_scene(scene_path)))
    return run_study(MISMATCH_STUDY, scene_path, n, out_dir, **options)


def mismatch_summary(rows: Sequence[Mapping[str, str]]) -> dict:
    """The study's answer from its table's rows (CSV text): fits, failed fits, and among
    the finished ones the w truth inside its 95 % interval (either definition), the fits
    warned and the failures (neither covered nor warned)."""
    done = [r for r in rows if r.get("status") == "ok"]

    def true(row, key):
        return str(row.get(key)).lower() == "true"

    covered = sum(true(r, f"{_W}.in95") for r in done)
    covered_ln = sum(true(r, "w_mean_ln_K.in95") for r in done)
    warned = sum(true(r, "warned") for r in done)
    failures = sum(true(r, "failure") for r in done)
    warned_beyond = sum(true(r, "warned_beyond_ties") for r in done)
    failures_beyond = sum(true(r, "failure_beyond_ties") for r in done)
    widths = [float(r[f"{_W}.q97.5"]) / float(r[f"{_W}.q02.5"]) - 1.0 for r in done]
    bias = [float(r[f"{_W}.median"]) / float(r[f"{_W}.truth"]) - 1.0 for r in done]
    return {"n_rows": len(rows), "n_ok": len(done), "n_failed": len(rows) - len(done),
            "w_in95": covered, "w_mean_ln_K_in95": covered_ln, "warned": warned,
            "failures": failures, "warned_beyond_ties": warned_beyond,
            "failures_beyond_ties": failures_beyond,
            "median_relative_bias_w": float(np.median(bias)) if bias else None,
            "median_relative_width95_w": float(np.median(widths)) if widths else None}
