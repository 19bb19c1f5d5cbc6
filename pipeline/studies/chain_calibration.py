"""Calibration through the whole chain: scene -> lab traces -> extraction -> fit.

The peaks-level study (:mod:`monofit.studies.calibration`) simulates peaks straight from the
branches; its fits see Gaussian noise of exactly the stated ``sigma_Hz`` and no width. A
measurement is not like that: the lines come out of traces through the extraction, whose
frequencies, widths and their sigmas carry everything the extraction gets wrong (a line
shape it does not model, a line it leaves out, the settling of the surface). This study asks
whether the posterior's intervals hold after that whole chain. For fit i = 0 ... N - 1:

1. the fit's seed is ``SeedSequence([study_seed, i])`` (:func:`monofit.studies.calibration.
   fit_seed`); it spawns the truth draw, the noise of the traces and the fit's seed;
2. every free parameter is drawn from the fit's own prior: the contact parameters, the
   ``stiffness_spread`` and any substrate or film nuisance parameter the scene frees
   (``[fit.NAME]`` tables). A drawn substrate or film is the one the traces are made of;
3. the scene's lab traces are simulated from the drawn truth at its grating periods and
   extracted with the default extraction from each trace's settling time on, exactly as
   ``monofit synth-all`` makes a trace-made dataset
   (:func:`monofit.studies.synth_traces.peaks_through_traces`, seeded by the fit's noise
   seed): the frequencies, widths and sigmas the fit sees are the extraction's;
4. the peaks are fitted with the scene's fit settings (its model, its priors, the
   parameterisation pinned over the study as in the peaks-level study) and the row records
   per free parameter truth, least squares, posterior median, the 68 % and 95 % central
   intervals, whether each covers the truth, the rank of the truth among the posterior draws
   and the posterior CDF at it; plus the seconds of the traces (simulation and extraction)
   and of the fit, the peaks extracted (``n_peaks``) and their median FWHM over f.

The jitter and the outlier fraction must be fixed (as in the peaks-level study: nothing in
the simulation draws them), and so is the bulk-line fraction of simulated peaks. A fit
whose extraction finds no line, or whose fit fails, is a ``failed`` row with the reason.

Cost decides a chain scene's design: the extraction's cost grows faster than the samples of
a trace, so a chain scene takes few grating periods and short records (see
``data_synthetic/calibration/``).
"""
from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ..errors import InputError
from ..formats.parameters import NUISANCE_PARAMETERS
from ..formats.peaks import Peaks
from ..formats.scene import Scene
from ..inference.params import FitProblem, build_problem
from ..models import resonances
from .calibration import (
    CalibrationSettings,
    StudyKind,
    run_study,
    study_columns,
    study_fit,
)
from .synth_traces import THROUGH_TRACES_NOTE, default_settings, peaks_through_traces

__all__ = ["CHAIN_COLUMNS", "CHAIN_STUDY", "chain_fit", "chain_problem", "chain_truth_scene",
           "run_chain_calibration"]

#: Columns of a chain study's table after the peaks-level study's: the seconds of the traces
#: (simulation and extraction, :func:`monofit.studies.synth_traces.peaks_through_traces`) and
#: of the fit, and the median measured FWHM over f of the extracted lines.
CHAIN_COLUMNS = ("traces_s", "fit_s", "median_fwhm_over_f")


def chain_columns(names: Sequence[str]) -> tuple[str, ...]:
    """The columns of a chain study's table for free parameters `names`."""
    columns = study_columns(names)
    split = columns.index("worker") + 1
    return columns[:split] + CHAIN_COLUMNS + columns[split:]


def _stand_in_peaks(scene: Scene) -> Peaks:
    """Peaks of the shape the chain gives `scene`'s fit (trace-made: sigmas, widths, the
    through-traces note, simulated), for building the problem the truths are drawn from
    before any trace is made. Only their columns matter: they decide whether the spread may
    be free (widths), the jitter's need (sigmas) and the nuisance defaults (simulated)."""
    measurement = scene.measurement
    k = np.asarray(measurement.k_rad_per_m, dtype=float)
    f_N = resonances(scene.monolayer)["f_N_Hz"]
    n = len(k)
    return Peaks(k_rad_per_m=k, f_Hz=np.full(n, f_N), sigma_Hz=np.full(n, measurement.sigma_Hz),
                 fwhm_Hz=np.full(n, 0.1 * f_N), fwhm_sigma_Hz=np.full(n, measurement.sigma_Hz),
                 scene=scene.name, notes=(f"peaks of scene file {scene.path.name} "
                                          f"{THROUGH_TRACES_NOTE} (stand-in)",),
                 origin="simulated")


def chain_problem(scene: Scene) -> FitProblem:
    """The fit problem the truths of a chain study are drawn from.

    Raises
    ------
    InputError
        The scene has a free jitter, outlier or bulk-line fraction (the simulation draws
        none), or it cannot be simulated through traces (no ``[measurement]``, settings out
        of range: :func:`monofit.studies.synth_traces.default_settings`).
    """
    default_settings(scene)  # the traces can be made (checked once, before any task)
    problem = build_problem(scene, _stand_in_peaks(scene), "elastic-full")
    nuisance = [name for name in problem.names if name in NUISANCE_PARAMETERS]
    if nuisance:
        raise InputError(
            f"{scene.path}: {', '.join(nuisance)} is free; a chain calibration draws the "
            "contact, spread, substrate and film parameters only (fix it in [fit])")
    return problem


def chain_truth_scene(scene: Scene, problem: FitProblem, truth: Mapping[str, float]) -> Scene:
    """`scene` as the truth `truth` makes it: the springs (from the works of adhesion in an
    adhesion parameterisation), the stiffness spread, and the substrate's and films' speeds
    and thicknesses where they are parameters; its ``[contact]`` then holds the springs as
    overrides, plus the drawn work of adhesion (the peaks' truth lines)."""
    values = {name: np.array([value]) for name, value in truth.items()}
    values.update({name: np.array([v]) for name, v in problem.fixed.items()})
    springs = {key: float(v[0]) for key, v in problem.springs(values).items()}
    monolayer = problem.monolayer_at(values, 0).with_stiffness(**springs)
    spread = truth.get("stiffness_spread", problem.fixed.get("stiffness_spread"))
    if spread is not None:
        monolayer = replace(monolayer, stiffness_spread=float(spread))
    else:  # (a spread the fit does not know is the scene's)
        monolayer = replace(monolayer, stiffness_spread=scene.monolayer.stiffness_spread,
                            diameter_spread=scene.monolayer.diameter_spread)
    contact = {f"{key}_N_per_m": value for key, value in springs.items()}
    for key in ("work_of_adhesion_J_m2", "sphere_work_of_adhesion_J_m2"):
        if key in truth:
            contact[key] = float(truth[key])
    return replace(scene, monolayer=monolayer, contact=MappingProxyType(contact))


def _noise_seed(seed: np.random.SeedSequence) -> int:
    return int(seed.generate_state(1)[0])


def chain_fit(scene_text: str, scene_file: str, index: int, seed: int,
              settings: CalibrationSettings) -> dict:
    """One fit of a chain study (the dask task): draw, simulate traces, extract, fit.

    :func:`monofit.studies.calibration.study_fit` of :data:`CHAIN_STUDY`: a failure of the
    method (no line extracted, the forward model, the least squares) is a row with
    ``status = "failed"``. Arguments as :func:`monofit.studies.calibration.calibration_fit`.
    """
    return study_fit(CHAIN_STUDY, scene_text, scene_file, index, seed, settings)


def _peaks_through_traces(scene: Scene, problem: FitProblem, truth: Mapping[str, float],
                          noise_seed: np.random.SeedSequence):
    """The peaks of a chain fit: the truth scene's lab traces, seeded by the fit's noise
    stream, extracted (:func:`monofit.studies.synth_traces.peaks_through_traces`); the
    cells ``traces_s`` and ``median_fwhm_over_f``."""
    started = time.perf_counter()
    peaks, _ = peaks_through_traces(chain_truth_scene(scene, problem, truth),
                                    seed=_noise_seed(noise_seed))
    cells = {"traces_s": time.perf_counter() - started}
    if peaks.fwhm_Hz is not None:
        cells["median_fwhm_over_f"] = float(np.median(peaks.fwhm_Hz / peaks.f_Hz))
    return peaks, cells


def _chain_description(scene: Scene) -> dict:
    measurement = scene.measurement
    return {
        "data": "lab traces simulated from the drawn parameters at the scene's grating "
                "periods, extracted with the default extraction from each trace's settling "
                "time on, as monofit synth-all makes a trace-made dataset "
                "(monofit.studies.synth_traces.peaks_through_traces)",
        "grating_periods_m": [float(2 * np.pi / k) for k in measurement.k_rad_per_m],
    }


#: The whole-chain study.
CHAIN_STUDY = StudyKind("chain", chain_fit, chain_problem, _peaks_through_traces,
                        chain_columns, _chain_description, times_fit=True,
                        scene_at=chain_truth_scene)


def run_chain_calibration(scene_path: str | Path, n: int, out_dir: str | Path, **options):
    """Run (or resume, or extend) the chain study of a scene; returns (summary, batch,
    study). Options as :func:`monofit.studies.calibration.run_study`."""
    return run_study(CHAIN_STUDY, scene_path, n, out_dir, **options)
