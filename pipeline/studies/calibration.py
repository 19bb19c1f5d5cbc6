"""Calibration of the posterior: simulation-based calibration (SBC) and interval coverage.

For fit i = 0, 1, ..., N - 1 of a study of one scene:

1. the fit's seed is ``SeedSequence([study_seed, i])``: fit i is the same whatever N, so a
   study extends (``--n 40`` then ``--n 100``) and resumes fit by fit;
2. true parameters are drawn from the fit's own prior (the scene's ``[fit]`` priors; by
   default log-uniform from 1/30 to 30 times the ``[contact]`` values). Drawing from the
   prior the posterior is computed with is what makes the test exact: averaged over the
   prior, a posterior's 68 % interval covers the truth in 68 % of the draws and the rank of
   the truth among posterior draws is uniform, whatever the data (Talts et al. 2018,
   arXiv:1804.06788);
3. peaks are simulated from the drawn parameters the way :func:`monofit.studies.synth.synthesize`
   does for the scene (its ``[measurement]``: wavenumbers, noise, detection, drops,
   outliers), with the fit's own noise stream;
4. the peaks are fitted (least squares, then a posterior with the study's sampler settings:
   fewer walkers and a lower cap than a report's fit) with the scene's model choice;
5. the row of the table records, per free parameter: truth, least squares and its standard
   error, posterior median and the 68 % and 95 % central intervals, whether each covers the
   truth, the rank of the truth among ``n_draws`` posterior draws taken evenly through the
   thinned chain (0 ... n_draws), and the posterior CDF at the truth (fraction of all samples
   below it; the P-P plot's abscissa); plus the fit's diagnostics.

The parameterisation is held fixed over the study (a scene's ``auto`` means the free springs
here): the prior the truth is drawn from must be the prior of every fit. Nuisance parameters
(``jitter_Hz``, ``outlier_fraction``) must be fixed: the simulation has no model for them.

The fits run as independent tasks through :mod:`monofit.studies.batch` (dask.distributed) and land,
as they finish, in ``results.csv`` of the study directory; :func:`summarise` turns the table
into coverage with binomial errors and the uniformity tests the report states.
"""
from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import socket
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from types import MappingProxyType

import numpy as np
from scipy import stats

from ..errors import FitError, InputError
from ..formats.files import json_ready
from ..formats.parameters import NUISANCE_PARAMETERS, FitConfig
from ..formats.scene import Scene, load_scene
from ..inference.params import FitProblem, build_problem
from ..inference.posterior import SamplerSettings
from ..models import DispersionError
from .batch import ResultTable, Task, dask_client, run_batch
from .synth import synthesize

__all__ = [
    "STAT_COLUMNS",
    "CalibrationSettings",
    "CalibrationSummary",
    "Coverage",
    "PEAKS_STUDY",
    "StudyKind",
    "calibration_fit",
    "draw_truth",
    "drawn_truth",
    "fit_seed",
    "no_cells",
    "prepare_scene",
    "posterior_row",
    "prior_truth",
    "run_calibration",
    "run_study",
    "study_columns",
    "study_fit",
    "study_problem",
    "summarise",
    "truth_scene",
]

logger = logging.getLogger(__name__)

#: Per-parameter columns of the table, each ``NAME.STAT``.
STAT_COLUMNS = ("truth", "lsq", "lsq_stderr", "median", "q02.5", "q16", "q84", "q97.5",
                "in68", "in95", "rank", "cdf")
#: Columns of every table, before the per-parameter ones.
BASE_COLUMNS = ("index", "seed", "status", "message", "model", "n_peaks", "converged",
                "n_steps", "tau_max", "acceptance_fraction", "r_hat_max", "ess_min",
                "n_draws", "wall_s", "worker")
#: Nominal levels of the central intervals and their quantile keys.
LEVELS = ((0.68, "q16", "q84", "in68"), (0.95, "q02.5", "q97.5", "in95"))
#: Files of a study directory.
TABLE_FILE = "results.csv"
STUDY_FILE = "study.json"


@dataclass(frozen=True)
class CalibrationSettings:
    """How each fit of a study is made.

    Attributes
    ----------
    n_walkers : int
        Walkers of each posterior (even, >= 2 x free parameters).
    max_steps : int
        Cap on each chain (a capped fit is kept and counted as not converged).
    n_draws : int
        Posterior draws the rank of the truth is taken among (ranks 0 ... n_draws).
    n_candidates : int
        Latin-hypercube candidates of each least-squares search.
    record_draws : int
        0: each fit sees the peaks as made. M >= 2 (a whole-chain study only): each fit's
        peaks are record-corrected with M datasets simulated at its least-squares optimum
        and fitted again (:mod:`monofit.studies.record_correction`), corrected again at
        each new optimum until it moves by less than :data:`RECORD_TOLERANCE_SD` of its
        standard error; the row is the last fit's, its ``fit_s`` all fits and corrections.
    record_iterations : int
        At most this many corrections of one fit (with ``record_draws``).
    record_slopes : bool
        With ``record_draws``: each correction also measures the extraction's response to
        each free parameter (M more datasets per parameter, a step of
        :data:`RECORD_STEP_SD` standard errors; :mod:`monofit.studies.record_correction`,
        "The extraction's response") and the likelihood moves the lines with it; a fit is
        then corrected again only where its optimum left the steps' range.
    """

    n_walkers: int = 16
    max_steps: int = 4000
    n_draws: int = 99
    n_candidates: int = 256
    record_draws: int = 0
    record_iterations: int = 2
    record_slopes: bool = False

    def __post_init__(self) -> None:
        if self.n_walkers < 4 or self.n_walkers % 2:
            raise InputError(f"--walkers must be even and >= 4, got {self.n_walkers!r}")
        if self.max_steps < 1:
            raise InputError(f"--max-steps must be positive, got {self.max_steps!r}")
        if self.n_draws < 1:
            raise InputError(f"`n_draws` must be positive, got {self.n_draws!r}")
        if self.record_draws == 1 or self.record_draws < 0:
            raise InputError(f"--record-draws must be 0 (off) or at least 2, got "
                             f"{self.record_draws!r}")
        if self.record_slopes and not self.record_draws:
            raise InputError("--record-slopes needs --record-draws (the slopes are the "
                             "record correction's)")
        if self.record_iterations < 1:
            raise InputError(f"`record_iterations` must be positive, got "
                             f"{self.record_iterations!r}")


def fit_seed(study_seed: int, index: int) -> int:
    """The seed of fit `index` of a study: independent of the study's size."""
    return int(np.random.SeedSequence([int(study_seed), int(index)]).generate_state(1)[0])


def prepare_scene(scene: Scene) -> Scene:
    """The scene the study fits: its parameterisation pinned (``auto`` -> the free springs).

    Raises
    ------
    InputError
        The scene has no ``[measurement]`` (nothing to simulate), or a free nuisance
        parameter (the simulation cannot draw it).
    """
    if scene.measurement is None:
        raise InputError(scene.nothing_to_simulate(
            "a calibration study simulates the scene's measurement"))
    config = scene.fit or FitConfig()
    if config.parameterisation == "auto":
        config = replace(config, parameterisation="stiffness")
    return replace(scene, fit=config)


def study_problem(scene: Scene) -> FitProblem:
    """The fit problem the truth is drawn from (the scene's own peaks set the jitter's need)."""
    problem = build_problem(scene, synthesize(scene), "elastic-full")
    nuisance = [name for name in problem.names if name in NUISANCE_PARAMETERS]
    if nuisance:
        raise InputError(
            f"{scene.path}: {', '.join(nuisance)} is free; a calibration study draws contact "
            "parameters only (fix it in [fit], or give the peaks sigma_Hz)"
        )
    return problem


def draw_truth(problem: FitProblem, rng: np.random.Generator) -> dict[str, float]:
    """One draw of every free parameter from its prior (the parameter's unit)."""
    return {p.name: float(p.prior.ppf(rng.uniform())) for p in problem.free}


def prior_truth(scene: Scene, problem: FitProblem, rng: np.random.Generator) -> dict[str, float]:
    """The truth of one fit of a calibration study: :func:`draw_truth` from the fit's prior
    (the :class:`StudyKind` default; `scene` unused)."""
    return draw_truth(problem, rng)


def drawn_truth(drawn: Mapping[str, float]) -> tuple[dict[str, float], dict]:
    """The truth a study's row records and scores the posterior against, from its `drawn`
    truth, and the row cells that follow from the draw: the draw itself and no cells (the
    :class:`StudyKind` default)."""
    return dict(drawn), {}


def no_cells(outcome, row: Mapping) -> dict:
    """No row cells beyond :func:`posterior_row` (the :class:`StudyKind` default)."""
    return {}


def study_columns(names: Sequence[str]) -> tuple[str, ...]:
    """The columns of a study's table for free parameters `names`."""
    return BASE_COLUMNS + tuple(f"{name}.{stat}" for name in names for stat in STAT_COLUMNS)


def truth_scene(scene: Scene, problem: FitProblem, truth: Mapping[str, float]) -> Scene:
    """`scene` with the springs of `truth` (its [contact] then holds them as overrides)."""
    values = {name: np.array([value]) for name, value in truth.items()}
    values.update({name: np.array([v]) for name, v in problem.fixed.items()})
    springs = {key: float(v[0]) for key, v in problem.springs(values).items()}
    monolayer = scene.monolayer.with_stiffness(**springs)
    contact = {f"{key}_N_per_m": value for key, value in springs.items()}
    return replace(scene, monolayer=monolayer, contact=MappingProxyType(contact))


def calibration_fit(scene_text: str, scene_file: str, index: int, seed: int,
                    settings: CalibrationSettings) -> dict:
    """One fit of a peaks-level study (the dask task): draw, simulate, fit; the table row.

    Runs in a temporary directory and keeps no file; a failure of the method (no visible
    branch, the forward model, the least squares) is a row with ``status = "failed"``.

    Parameters
    ----------
    scene_text : str
        The scene file's text (tasks carry their inputs: no shared file system).
    scene_file : str
        Its file name (messages).
    index, seed : int
        The fit's index in the study and its seed (:func:`fit_seed`).
    settings : CalibrationSettings
    """
    return study_fit(PEAKS_STUDY, scene_text, scene_file, index, seed, settings)


def _simulated_peaks(scene: Scene, problem: FitProblem, truth: Mapping[str, float],
                     noise_seed: np.random.SeedSequence):
    """The peaks of a peaks-level fit: :func:`monofit.studies.synth.synthesize` of the truth
    scene with the fit's noise stream; no cells of its own."""
    return synthesize(truth_scene(scene, problem, truth), np.random.default_rng(noise_seed)), {}


def study_fit(kind: StudyKind, scene_text: str, scene_file: str, index: int, seed: int,
              settings: CalibrationSettings) -> dict:
    """One fit of a study of kind `kind`: the row of its table.

    The same for every kind: the row's first cells; the seeds (``SeedSequence(seed)``
    spawns the truth draw, the noise of the data and the fit's seed); the scene file written
    into a temporary directory and loaded there, pinned (``kind.prepare``); the truth drawn
    (``kind.truth``) and the truth the row records (``kind.record_truth`` of the draw, with
    its cells); the peaks made by ``kind.make_peaks(scene, problem, drawn, noise_seed)``,
    which returns them and the row cells of their making (the peaks then carry the recorded
    truth); the fit (:func:`monofit.inference.workflow.run_fit`, its seconds in ``fit_s``
    where the kind's table has that column); the posterior's cells (:func:`posterior_row`
    against the recorded truth) and the kind's own (``kind.finish``). A failure of the
    method (no line, no visible branch, the forward model, the least squares) is a row with
    ``status = "failed"`` and the reason. Arguments as :func:`calibration_fit`.
    """
    from ..inference.workflow import run_fit

    clock = time.perf_counter()
    row: dict = {"index": int(index), "seed": int(seed), "n_draws": settings.n_draws,
                 "worker": f"{socket.gethostname()}:{os.getpid()}"}
    draw_seed, noise_seed, fitting_seed = np.random.SeedSequence(int(seed)).spawn(3)
    with tempfile.TemporaryDirectory(prefix=f"monofit-{kind.name}-") as directory:
        path = Path(directory) / Path(scene_file).name
        path.write_text(scene_text, encoding="utf-8")
        try:
            scene = kind.prepare(load_scene(path))
            problem = kind.problem(scene)
            drawn = kind.truth(scene, problem, np.random.default_rng(draw_seed))
            truth, cells = kind.record_truth(drawn)
            for name, value in truth.items():
                row[f"{name}.truth"] = value
            row.update(cells)
            peaks, cells = kind.make_peaks(scene, problem, drawn, noise_seed)
            row.update(cells)
            peaks = replace(peaks, truth=MappingProxyType(dict(truth)))
            sampler = SamplerSettings(n_walkers=settings.n_walkers,
                                      max_steps=settings.max_steps, progress=False)
            started = time.perf_counter()
            fit_seed_value = int(fitting_seed.generate_state(1)[0])
            outcome = run_fit(peaks, scene, Path(directory) / "fit", seed=fit_seed_value,
                              settings=sampler, n_candidates=settings.n_candidates)
            corrections = 0
            if settings.record_draws:
                outcome, corrections = _record_corrected_fit(
                    kind, peaks, scene, outcome, settings, sampler, fit_seed_value,
                    Path(directory))
            if kind.times_fit:
                row["fit_s"] = time.perf_counter() - started
            if outcome.problem.names != problem.names:
                raise FitError(f"the fit's free parameters {list(outcome.problem.names)} are "
                               f"not the study's {list(problem.names)}")
        except (InputError, FitError, DispersionError, ValueError, RuntimeError) as exc:
            row.update(status="failed", message=f"{type(exc).__name__}: {exc}",
                       wall_s=time.perf_counter() - clock)
            logger.warning("%s calibration fit %d failed: %s", kind.name, index, exc)
            return row
    row.update(posterior_row(outcome, truth, settings))
    if corrections:
        row["message"] = f"{row['message']}; record-corrected {corrections} times"
    row.update(kind.finish(outcome, row))
    row["wall_s"] = time.perf_counter() - clock
    return row


#: A record-corrected fit is corrected again at its new optimum (the same simulated noise
#: streams) until no free parameter moves by more than this fraction of its least-squares
#: standard error, at most ``CalibrationSettings.record_iterations`` times.
RECORD_TOLERANCE_SD = 0.2
#: With ``record_slopes``: each free parameter's step delta_j for the extraction's
#: response, in standard errors of the fit it corrects (within the posterior's reach, and
#: large enough that the simulated lines move beyond their common-noise jitter).
RECORD_STEP_SD = 2.0


def _record_corrected_fit(kind, peaks, scene, outcome, settings, sampler, seed: int,
                          directory: Path):
    """The fit of `peaks` record-corrected at the optimum of `outcome`, iterated to its
    fixed point (returns the last outcome and the number of corrections).

    One correction at the first fit's optimum theta_0 leaves a fraction of the first fit's
    error (measured on the spread chain scene 0.16-0.32 of it in w, as large as the
    corrected sd). Each correction is made at the last fit's optimum with the same noise
    seeds (common random numbers: the simulated lines a smooth function of theta), towards
    the theta whose simulated extraction means match the data. With ``record_slopes`` the
    lines follow the parameters by the measured response, and a fit is corrected again only
    where its optimum left the range of the steps."""
    from ..inference.workflow import run_fit
    from .record_correction import record_corrected_peaks

    corrections = 0
    for corrections in range(1, settings.record_iterations + 1):
        before = _free_optimum(outcome)
        steps = _record_steps(outcome) if settings.record_slopes else None
        corrected = record_corrected_peaks(
            peaks, scene, outcome.problem, before, outcome.least_squares.assignment,
            kind.scene_at, draws=settings.record_draws, seed=seed, steps=steps)
        outcome = run_fit(corrected.peaks, scene, directory / f"fit-corrected-{corrections}",
                          seed=seed, settings=sampler, n_candidates=settings.n_candidates)
        after = _free_optimum(outcome)
        if steps is not None:
            # the slopes carry the lines to the new optimum: correct again only where it
            # left the range the slopes were measured over
            if all(abs(after[name] - before[name]) <= steps[name] for name in steps):
                break
            continue
        stderr = outcome.least_squares.stderr
        moved = [abs(after[name] - before[name]) / stderr[name] for name in before
                 if stderr.get(name) and math.isfinite(stderr[name])]
        if moved and max(moved) <= RECORD_TOLERANCE_SD:
            break
    return outcome, corrections


def _record_steps(outcome) -> dict[str, float]:
    """The steps of the extraction's response: :data:`RECORD_STEP_SD` least-squares
    standard errors of each free parameter (FitError without one)."""
    stderr = outcome.least_squares.stderr
    steps = {}
    for parameter in outcome.problem.free:
        error = stderr.get(parameter.name)
        if not (error and math.isfinite(error) and error > 0):
            raise FitError(f"the record correction's response needs the standard error of "
                           f"{parameter.name}, and the least squares gave {error!r}")
        steps[parameter.name] = RECORD_STEP_SD * float(error)
    return steps


def _free_optimum(outcome) -> dict[str, float]:
    """The least squares' optimum of a fit's free parameters (their units)."""
    return {p.name: float(outcome.least_squares.values[p.name]) for p in outcome.problem.free}


def posterior_row(outcome, truth: Mapping[str, float], settings: CalibrationSettings) -> dict:
    """The cells of a study's row that a finished fit gives: per free parameter the least
    squares, the posterior's quantiles, coverage, rank and CDF at the truth; the fit's
    diagnostics (``status = "ok"``).

    Parameters
    ----------
    outcome : monofit.inference.workflow.FitOutcome
    truth : mapping of str to float
        The true value of every free parameter (its unit).
    settings : CalibrationSettings
    """
    row: dict = {}
    record = outcome.record
    chain = record.chain
    posterior = outcome.posterior
    samples_u = posterior.samples_u
    pick = np.unique(np.linspace(0, samples_u.shape[0] - 1, settings.n_draws).astype(int))
    for j, parameter in enumerate(outcome.problem.free):
        name = parameter.name
        estimate = record.parameter(name)
        truth_u = float(parameter.to_u(truth[name]))
        for stat in ("lsq", "lsq_stderr", "median", "q02.5", "q16", "q84", "q97.5"):
            row[f"{name}.{stat}"] = estimate.value(stat)
        for _, low, high, key in LEVELS:
            row[f"{name}.{key}"] = bool(estimate.value(low) <= truth[name]
                                        <= estimate.value(high))
        row[f"{name}.rank"] = int(np.count_nonzero(samples_u[pick, j] < truth_u))
        row[f"{name}.cdf"] = float(np.mean(samples_u[:, j] < truth_u))
    row.update(
        status="ok", message=chain.message, model=record.model,
        n_peaks=record.n_peaks, converged=chain.converged,
        n_steps=chain.n_steps,
        tau_max=float(max(chain.autocorr_time.values())),
        # None for the grid posterior (no proposals): NaN in the table
        acceptance_fraction=_float(chain.sampler.get("acceptance_fraction")),
        r_hat_max=float(max(chain.r_hat.values())),
        ess_min=float(min(chain.ess.values())),
        n_draws=len(pick),
    )
    return row


def _float(value) -> float:
    """`value` as a float; None (a diagnostic the posterior method has not) as NaN."""
    return math.nan if value is None else float(value)


# --------------------------------------------------------------------------- the summary


@dataclass(frozen=True)
class Coverage:
    """Coverage of one central interval of one parameter.

    Attributes
    ----------
    name : str
    level : float
        Nominal coverage (0.68, 0.95).
    n : int
        Fits.
    k : int
        Fits whose interval covers the truth.
    """

    name: str
    level: float
    n: int
    k: int

    @property
    def fraction(self) -> float:
        return self.k / self.n if self.n else math.nan

    @property
    def stderr(self) -> float:
        """Binomial standard error of the observed fraction, sqrt(c (1 - c) / n)."""
        c = self.fraction
        return math.sqrt(c * (1.0 - c) / self.n) if self.n else math.nan

    @property
    def nominal_sd(self) -> float:
        """Binomial standard deviation of the fraction for a calibrated posterior,
        sqrt(p (1 - p) / n) with p the nominal level."""
        return math.sqrt(self.level * (1.0 - self.level) / self.n) if self.n else math.nan

    @property
    def interval(self) -> tuple[float, float]:
        """95 % Clopper-Pearson interval of the coverage."""
        ci = stats.binomtest(self.k, self.n, self.level).proportion_ci(0.95, "exact")
        return float(ci.low), float(ci.high)

    @property
    def p_value(self) -> float:
        """Two-sided exact binomial test of coverage = nominal."""
        return float(stats.binomtest(self.k, self.n, self.level).pvalue)

    @property
    def nominal(self) -> bool:
        """Within binomial error: ``|c - p| <= 2 sqrt(p (1 - p) / n)``."""
        return abs(self.fraction - self.level) <= 2.0 * self.nominal_sd


@dataclass(frozen=True, eq=False)
class CalibrationSummary:
    """The study's outcome (what the report shows).

    Attributes
    ----------
    scene : str
    names : tuple of str
        Free parameters.
    n_fits : int
        Fits with status ``ok`` among the first N of the study (the summary's sample).
    n_failed : int
    n_unconverged : int
        Of the ``ok`` fits, chains stopped by the cap.
    coverage : tuple of Coverage
    rank_p_value : dict
        name -> chi-square test p-value of the rank histogram's uniformity.
    ks_p_value : dict
        name -> Kolmogorov-Smirnov p-value of the posterior CDF at the truth against
        uniform (the P-P plot).
    ranks, cdf, truth, median, q16, q84 : dict of name -> ndarray
    n_draws : int
    n_bins : int
        Bins of the rank histogram.
    wall_s : float
        Sum of the fits' wall times.
    failures : tuple of (int, str)
        (index, message) of the failed fits.
    """

    scene: str
    names: tuple[str, ...]
    n_fits: int
    n_failed: int
    n_unconverged: int
    coverage: tuple[Coverage, ...]
    rank_p_value: dict
    ks_p_value: dict
    ranks: dict
    cdf: dict
    truth: dict
    median: dict
    q16: dict
    q84: dict
    n_draws: int
    n_bins: int
    wall_s: float
    failures: tuple

    @property
    def all_nominal(self) -> bool:
        return all(c.nominal for c in self.coverage)

    def verdict(self) -> str:
        """One sentence: is the posterior calibrated within binomial error?"""
        if not self.n_fits:
            return "No fit finished: nothing to judge."
        parts = [f"{c.name} {c.level:.0%}: {c.fraction:.3f} +- {c.stderr:.3f}"
                 for c in self.coverage]
        off = [f"{c.name} at {c.level:.0%}" for c in self.coverage if not c.nominal]
        if not off:
            return (f"Calibrated within binomial error: over {self.n_fits} fits every "
                    f"coverage is within 2 binomial standard deviations of nominal "
                    f"({'; '.join(parts)}).")
        return (f"Not calibrated within binomial error: {', '.join(off)} differ from nominal "
                f"by more than 2 binomial standard deviations ({'; '.join(parts)}).")

    def as_dict(self) -> dict:
        """JSON-ready numbers of the summary (``summary.json`` of the report; NaN -> None)."""
        coverage: dict = {}
        for c in self.coverage:
            low, high = c.interval if c.n else (math.nan, math.nan)
            coverage.setdefault(c.name, {})[f"{c.level:.2f}"] = {
                "nominal": c.level, "n": c.n, "k": c.k, "fraction": c.fraction,
                "stderr": c.stderr, "nominal_sd": c.nominal_sd, "ci95_low": low,
                "ci95_high": high, "p_value": c.p_value if c.n else math.nan,
                "within_binomial_error": bool(c.nominal) if c.n else False,
            }
        return json_ready({
            "scene": self.scene,
            "n_fits": self.n_fits,
            "n_failed": self.n_failed,
            "n_unconverged": self.n_unconverged,
            "n_draws": self.n_draws,
            "n_bins": self.n_bins,
            "fit_wall_s_total": self.wall_s,
            "verdict": self.verdict(),
            "calibrated": bool(self.n_fits and self.all_nominal),
            "criterion": "within binomial error: |coverage - nominal| <= 2 sqrt(nominal "
                         "(1 - nominal) / n_fits)",
            "coverage": coverage,
            "rank_chi2_p_value": dict(self.rank_p_value),
            "pp_ks_p_value": dict(self.ks_p_value),
            "failures": [{"index": i, "message": m} for i, m in self.failures],
        }, nonfinite_as_null=True)


def summarise(rows: Sequence[Mapping[str, str]], names: Sequence[str], scene: str, n: int,
              n_draws: int, n_bins: int = 10) -> CalibrationSummary:
    """Coverage, rank and P-P statistics of the first `n` fits of a study table.

    Parameters
    ----------
    rows : sequence of mapping
        Rows of the table (CSV text, :attr:`monofit.studies.batch.ResultTable.rows`).
    names : sequence of str
        Free parameters.
    scene : str
    n : int
        Fits 0 ... n - 1 are summarised (a table may hold more).
    n_draws : int
        Draws the ranks are taken among (ranks 0 ... n_draws).
    n_bins : int
        Bins of the rank histogram (for its chi-square test).
    """
    chosen = sorted((r for r in rows if int(r["index"]) < n), key=lambda r: int(r["index"]))
    ok = [r for r in chosen if r["status"] == "ok"]
    failures = tuple((int(r["index"]), r["message"]) for r in chosen if r["status"] != "ok")

    def column(name, stat, kind=float):
        if kind is bool:
            return np.array([r[f"{name}.{stat}"] == "true" for r in ok], dtype=bool)
        return np.array([float(r[f"{name}.{stat}"]) for r in ok], dtype=kind)

    coverage = []
    rank_p, ks_p, ranks, cdf, truth, median, q16, q84 = {}, {}, {}, {}, {}, {}, {}, {}
    for name in names:
        for level, _, _, key in LEVELS:
            coverage.append(Coverage(name, level, len(ok), int(column(name, key, bool).sum())))
        ranks[name] = column(name, "rank", int) if ok else np.zeros(0, int)
        cdf[name] = column(name, "cdf")
        truth[name], median[name] = column(name, "truth"), column(name, "median")
        q16[name], q84[name] = column(name, "q16"), column(name, "q84")
        if ok:
            counts = rank_histogram(ranks[name], n_draws, n_bins)[0]
            expected = rank_bin_probability(n_draws, n_bins) * len(ok)
            rank_p[name] = float(stats.chisquare(counts, expected).pvalue)
            ks_p[name] = float(stats.kstest(cdf[name], "uniform").pvalue)
        else:
            rank_p[name] = ks_p[name] = math.nan
    return CalibrationSummary(
        scene=scene, names=tuple(names), n_fits=len(ok), n_failed=len(failures),
        n_unconverged=sum(r["converged"] != "true" for r in ok), coverage=tuple(coverage),
        rank_p_value=rank_p, ks_p_value=ks_p, ranks=ranks, cdf=cdf, truth=truth,
        median=median, q16=q16, q84=q84, n_draws=n_draws, n_bins=n_bins,
        wall_s=float(sum(float(r["wall_s"]) for r in chosen if r["wall_s"])),
        failures=failures,
    )


def rank_bin_edges(n_draws: int, n_bins: int) -> np.ndarray:
    """Edges of `n_bins` bins over the ranks 0 ... n_draws (as equal as integers allow)."""
    return np.unique(np.round(np.linspace(0, n_draws + 1, n_bins + 1)).astype(int))


def rank_bin_probability(n_draws: int, n_bins: int) -> np.ndarray:
    """Probability of each rank bin under calibration (ranks uniform on 0 ... n_draws)."""
    return np.diff(rank_bin_edges(n_draws, n_bins)) / (n_draws + 1)


def rank_histogram(ranks: np.ndarray, n_draws: int, n_bins: int):
    """(counts, edges) of the ranks in the bins of :func:`rank_bin_edges`."""
    edges = rank_bin_edges(n_draws, n_bins)
    counts = np.histogram(np.asarray(ranks), bins=edges - 0.5)[0]
    return counts, edges


# --------------------------------------------------------------------------- the study


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def study_description(scene_path: Path, scene_text: str, scene: Scene, problem: FitProblem,
                      study_seed: int, settings: CalibrationSettings) -> dict:
    """What defines a study (``study.json``): a table is resumed only by the same study."""
    return {
        "scene": scene.name,
        "scene_file": str(scene_path),
        "scene_sha256": _digest(scene_text),
        "study_seed": int(study_seed),
        "parameterisation": problem.parameterisation,
        "parameters": {p.name: p.prior.describe() for p in problem.free},
        "fixed": dict(problem.fixed),
        "truth_drawn_from": "the fit prior (simulation-based calibration)",
        "settings": {"n_walkers": settings.n_walkers, "max_steps": settings.max_steps,
                     "n_draws": settings.n_draws, "n_candidates": settings.n_candidates,
                     # (only when on: a study.json of uncorrected fits stays as it was)
                     **({"record_draws": settings.record_draws,
                         "record_iterations": settings.record_iterations}
                        if settings.record_draws else {}),
                     **({"record_slopes": True} if settings.record_slopes else {})},
        "fit_seed": "numpy SeedSequence([study_seed, index]); it spawns the truth draw, the "
                    "noise and the fit's seed",
    }


def run_calibration(scene_path: str | Path, n: int, out_dir: str | Path, **options):
    """Run (or resume, or extend) the peaks-level study of a scene; returns (summary, batch,
    study). Options as :func:`run_study`."""
    return run_study(PEAKS_STUDY, scene_path, n, out_dir, **options)


@dataclass(frozen=True)
class StudyKind:
    """What makes the data of a study's fits: the rest (seeds, the table, dask, the
    summary) is the same for every kind.

    Attributes
    ----------
    name : str
        ``"peaks"`` or ``"chain"`` (``study.json``'s ``kind``; dask task names).
    task : callable
        The dask task ``task(scene_text, scene_file, index, seed, settings) -> row``, a
        module-level function: :func:`study_fit` of this kind.
    problem : callable
        ``problem(scene) -> FitProblem``: the prior the truths are drawn from (the scene
        pinned by :func:`prepare_scene`).
    make_peaks : callable
        ``make_peaks(scene, problem, truth, noise_seed) -> (peaks, cells)``: the data of
        one fit from its drawn `truth` (mapping of the free parameters) and its noise
        stream (a ``numpy.random.SeedSequence``), and the row cells of their making (a
        dict of the kind's own columns).
    columns : callable
        ``columns(names) -> tuple of str``: the table's columns.
    describe : callable
        ``describe(scene) -> dict``: what ``study.json`` says of how the data are made.
    times_fit : bool
        The table has a ``fit_s`` column: the seconds of each fit.
    prepare : callable
        ``prepare(scene) -> Scene``: the scene every fit of the study fits (default
        :func:`prepare_scene`: the parameterisation pinned to the free springs).
    truth : callable
        ``truth(scene, problem, rng) -> dict``: the true value of every free parameter of
        one fit (default :func:`prior_truth`: a draw from the fit's prior), from which
        ``make_peaks`` makes its data.
    record_truth : callable
        ``record_truth(drawn) -> (truth, cells)``: the truth the row records
        (``NAME.truth``), attaches to the peaks and scores the posterior against, from the
        drawn one, and the row cells that follow from the draw (default
        :func:`drawn_truth`: the draw itself, no cells). A sample the fit does not model
        may have no truth in the fit's family but a stand-in for it.
    finish : callable
        ``finish(outcome, row) -> dict``: the kind's own cells of a finished fit, from its
        :class:`monofit.inference.workflow.FitOutcome` and the row so far (default
        :func:`no_cells`).
    scene_at : callable or None
        ``scene_at(scene, problem, values) -> Scene``: the scene whose data the parameter
        values make, for the record correction (``CalibrationSettings.record_draws``);
        None: the kind's data cannot be record-corrected.
    """

    name: str
    task: Callable[..., dict]
    problem: Callable[[Scene], FitProblem]
    make_peaks: Callable[..., tuple]
    columns: Callable[[Sequence[str]], tuple[str, ...]]
    describe: Callable[[Scene], dict]
    times_fit: bool = False
    prepare: Callable[[Scene], Scene] = prepare_scene
    truth: Callable[..., dict] = prior_truth
    record_truth: Callable[[Mapping[str, float]], tuple[dict, dict]] = drawn_truth
    finish: Callable[..., dict] = no_cells
    scene_at: Callable[..., Scene] | None = None


def _peaks_description(scene: Scene) -> dict:
    return {"data": "peaks simulated from the drawn parameters as monofit synth does "
                    "(monofit.studies.synth.synthesize)"}


#: The peaks-level study: peaks simulated directly from the branches.
PEAKS_STUDY = StudyKind("peaks", calibration_fit, study_problem, _simulated_peaks,
                        study_columns, _peaks_description)


def run_study(
    kind: StudyKind,
    scene_path: str | Path,
    n: int,
    out_dir: str | Path,
    *,
    study_seed: int = 1,
    settings: CalibrationSettings | None = None,
    scheduler: str | None = None,
    n_workers: int = 2,
    processes: bool = True,
    client=None,
    progress: Callable[[int, int, dict], None] | None = None,
):
    """Run (or resume, or extend) the study of kind `kind` (:class:`StudyKind`) of a scene;
    returns (summary, batch, study).

    The fits not yet in ``out_dir/results.csv`` run through dask (a LocalCluster of
    `n_workers` processes, the cluster at `scheduler`, or the given `client`), each row
    appended as its fit finishes. Writes ``study.json`` and ``results.csv``; the report is
    :func:`monofit.reporting.calibration_page.write_calibration_report`'s.

    Raises
    ------
    InputError
        Bad scene or options, or ``out_dir`` holds another study.
    """
    from ..formats.files import write_json

    if n < 1:
        raise InputError(f"--n must be positive, got {n!r}")
    settings = settings or CalibrationSettings()
    if settings.record_draws and kind.scene_at is None:
        raise InputError(f"--record-draws: the {kind.name} study's data cannot be "
                         "record-corrected (a whole-chain study's can: --chain)")
    scene_path = Path(scene_path)
    scene_text = scene_path.read_text(encoding="utf-8")
    scene = kind.prepare(load_scene(scene_path))
    problem = kind.problem(scene)
    if settings.n_walkers < 2 * problem.ndim:
        raise InputError(f"--walkers {settings.n_walkers} must be at least twice the "
                         f"{problem.ndim} free parameters")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    study = study_description(scene_path, scene_text, scene, problem, study_seed, settings)
    if kind is not PEAKS_STUDY:  # (a peaks-level study.json stays as it was)
        study["kind"] = kind.name
        study.update(kind.describe(scene))
    study_file = out_dir / STUDY_FILE
    if study_file.exists():
        stored = json.loads(study_file.read_text(encoding="utf-8"))
        keys = ("kind", "scene_sha256", "study_seed", "parameters", "fixed", "settings")
        differ = [key for key in keys if stored.get(key) != study.get(key)]
        if differ:
            raise InputError(
                f"{out_dir}: holds a study with other {', '.join(differ)} "
                f"(see {study_file}); choose another --out, or remove the directory"
            )
    else:
        write_json(study_file, study)
    table = ResultTable(out_dir / TABLE_FILE, kind.columns(problem.names))
    tasks = [Task({"index": i, "seed": fit_seed(study_seed, i)},
                  (scene_text, scene_path.name, i, fit_seed(study_seed, i), settings))
             for i in range(n)]
    name = f"calibrate-{kind.name}-{scene.slug}"
    if client is not None:
        batch = run_batch(kind.task, tasks, table, client=client, name=name,
                          progress=progress)
    elif all(table.key(t.key) in table.done() for t in tasks):
        batch = run_batch(kind.task, tasks, table, client=None, progress=progress)
    else:
        with dask_client(scheduler, n_workers=n_workers, processes=processes) as own:
            batch = run_batch(kind.task, tasks, table, client=own, name=name,
                              progress=progress)
    summary = summarise(table.rows, problem.names, scene.name, n, settings.n_draws)
    return summary, batch, study
