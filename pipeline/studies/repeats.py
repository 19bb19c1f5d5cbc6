"""Repeated simulations of one scene: the stated sds against the scatter of repeated draws.

A calibration study (:mod:`monofit.studies.calibration`, :mod:`monofit.studies.chain_calibration`)
draws a new truth for every fit and asks whether the intervals hold on average over the prior.
This study asks the frequentist question of one sample: with the truth held at the scene's own,
do the stated sds describe how far the medians move from one noise realisation to the next?
For draw i = 0 ... N - 1:

1. the draw's seed is ``SeedSequence([study_seed, i])``
   (:func:`monofit.studies.calibration.fit_seed`); it spawns the noise of the traces and the
   fit's seed (and a truth stream this study does not use);
2. the truth is the scene's: every free parameter's value in the peaks' ``# truth:`` lines
   (:func:`monofit.studies.synth.true_parameters`: the springs, the works of adhesion, the
   spread, the substrate's true speeds);
3. the scene's lab traces are simulated with the draw's trace seed and extracted with the
   default extraction, exactly as ``monofit synth-all`` makes the scene's dataset
   (:func:`monofit.studies.synth_traces.peaks_through_traces`; the seed ``[measurement]
   seed`` gives the committed dataset itself);
4. the peaks are fitted with the scene's fit (``monofit fit``:
   :func:`monofit.inference.workflow.run_fit`, its model and posterior method chosen as
   usual) with one exception: a ``parameterisation = "auto"`` is pinned to the
   parameterisation the truth is written in (``adhesion`` when the scene's ``[contact]`` gives
   a work of adhesion, else ``stiffness``), because a comparison that chose differently
   between draws would change the parameters whose scatter is measured;
5. the row records per free parameter the truth, the median, the 68 % and 95 % central
   intervals and their coverage (the columns of a calibration study), plus the extracted
   peaks themselves (``peaks``, JSON), so that the scatter of the extraction's lines can be
   set against its stated sigmas (:func:`line_scatter`).

:func:`summarise_repeats` turns the table into, per free parameter: the mean of the medians,
their scatter (sample sd over draws), the mean and median of the stated sds (the record's sd,
half the central 68 % width), the ratio scatter / mean stated sd with its chi-square interval
(:func:`sd_interval`), the bias of the mean median in units of its standard error, and the
coverage of the truth by the 68 % and 95 % intervals with binomial errors.
"""
from __future__ import annotations

import json
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy import stats

from ..errors import InputError
from ..formats.files import json_ready
from ..formats.parameters import FitConfig
from ..formats.peaks import Peaks
from ..formats.scene import Scene
from ..inference.params import FitProblem
from .calibration import (
    CalibrationSettings,
    Coverage,
    StudyKind,
    run_study,
    study_fit,
)
from .chain_calibration import chain_columns, chain_problem
from .synth import true_parameters
from .synth_traces import peaks_through_traces

__all__ = [
    "LINE_MATCH",
    "REPEAT_COLUMNS",
    "REPEAT_STUDY",
    "LineScatter",
    "ParameterScatter",
    "RepeatSummary",
    "line_scatter",
    "parameter_scatter",
    "peaks_cell",
    "pooled_line_ratio",
    "read_peaks_cell",
    "repeat_fit",
    "repeat_parameterisation",
    "repeat_problem",
    "repeat_scene",
    "run_repeats",
    "scene_truth",
    "sd_interval",
    "summarise_repeats",
]

#: Columns of a repeat study's table after a chain study's: the extracted peaks of the draw
#: (JSON: a list of [k_rad_per_m, f_Hz, sigma_Hz, fwhm_Hz, fwhm_sigma_Hz], null where a
#: column is absent).
REPEAT_COLUMNS = ("peaks",)
#: Confidence of the chi-square interval of the scatter and of the ratio.
CONFIDENCE = 0.95
#: Lines of two draws at one wavenumber are the same line when their frequencies differ by
#: less than this fraction of the frequency (:func:`line_scatter`).
LINE_MATCH = 0.03


def repeat_parameterisation(scene: Scene) -> str:
    """The parameterisation a repeat study fits: the scene's, or for ``auto`` the one the truth
    is written in (``adhesion`` when ``[contact]`` gives a work of adhesion, else
    ``stiffness``)."""
    config = scene.fit or FitConfig()
    if config.parameterisation != "auto":
        return config.parameterisation
    return ("adhesion" if scene.contact.get("work_of_adhesion_J_m2") is not None
            else "stiffness")


def repeat_scene(scene: Scene) -> Scene:
    """The scene every draw fits: its parameterisation pinned (:func:`repeat_parameterisation`).

    Raises
    ------
    InputError
        The scene has no ``[measurement]`` (nothing to simulate).
    """
    if scene.measurement is None:
        raise InputError(scene.nothing_to_simulate(
            "a repeat study simulates the scene's measurement"))
    config = scene.fit or FitConfig()
    return replace(scene, fit=replace(config,
                                      parameterisation=repeat_parameterisation(scene)))


def repeat_problem(scene: Scene) -> FitProblem:
    """The free parameters of every draw (as :func:`monofit.studies.chain_calibration.
    chain_problem`), each with a truth in the scene.

    Raises
    ------
    InputError
        A free parameter has no true value in the scene (:func:`scene_truth`), a nuisance
        parameter the simulation does not make is free, or the scene cannot be simulated
        through traces.
    """
    problem = chain_problem(scene)
    scene_truth(scene, problem)
    return problem


def scene_truth(scene: Scene, problem: FitProblem,
                rng: np.random.Generator | None = None) -> dict[str, float]:
    """The truth of every draw: each free parameter's value in the scene
    (:func:`monofit.studies.synth.true_parameters`); `rng` unused (the :class:`StudyKind`
    hook's signature).

    Raises
    ------
    InputError
        A free parameter has no true value in the scene.
    """
    truth = true_parameters(scene)
    missing = [name for name in problem.names if truth.get(name) is None]
    if missing:
        raise InputError(f"{scene.path}: {', '.join(missing)} is free but the scene gives no "
                         "true value of it; a repeat study compares every free parameter "
                         "with the scene's truth")
    return {name: float(truth[name]) for name in problem.names}


def repeat_columns(names: Sequence[str]) -> tuple[str, ...]:
    """The columns of a repeat study's table for free parameters `names`."""
    columns = chain_columns(names)
    split = columns.index("median_fwhm_over_f") + 1
    return columns[:split] + REPEAT_COLUMNS + columns[split:]


def peaks_cell(peaks: Peaks) -> str:
    """The extracted peaks of a draw as the JSON text of the table's ``peaks`` cell."""
    columns = [peaks.k_rad_per_m, peaks.f_Hz, peaks.sigma_Hz, peaks.fwhm_Hz,
               peaks.fwhm_sigma_Hz]
    n = len(peaks.f_Hz)
    rows = [[None if column is None else float(column[i]) for column in columns]
            for i in range(n)]
    return json.dumps(rows, separators=(",", ":"))


def read_peaks_cell(text: str) -> np.ndarray:
    """The ``peaks`` cell back as an array, shape (n, 5): k, f, sigma, fwhm, fwhm_sigma
    (NaN where the column is absent)."""
    rows = json.loads(text)
    return np.array([[math.nan if v is None else v for v in row] for row in rows],
                    dtype=float).reshape(-1, 5)


def repeat_fit(scene_text: str, scene_file: str, index: int, seed: int,
               settings: CalibrationSettings) -> dict:
    """One draw of a repeat study (the dask task): simulate the scene's traces, extract, fit.

    :func:`monofit.studies.calibration.study_fit` of :data:`REPEAT_STUDY`; a failure of the
    method is a row with ``status = "failed"``. Arguments as
    :func:`monofit.studies.calibration.calibration_fit`.
    """
    return study_fit(REPEAT_STUDY, scene_text, scene_file, index, seed, settings)


def _scene_through_traces(scene: Scene, problem: FitProblem, truth: Mapping[str, float],
                          noise_seed: np.random.SeedSequence):
    """The peaks of one draw: the scene's own lab traces with the draw's trace seed,
    extracted; the cells ``traces_s``, ``median_fwhm_over_f`` and ``peaks``."""
    started = time.perf_counter()
    peaks, _ = peaks_through_traces(scene, seed=int(noise_seed.generate_state(1)[0]))
    cells = {"traces_s": time.perf_counter() - started, "peaks": peaks_cell(peaks)}
    if peaks.fwhm_Hz is not None:
        cells["median_fwhm_over_f"] = float(np.median(peaks.fwhm_Hz / peaks.f_Hz))
    return peaks, cells


def _repeat_description(scene: Scene) -> dict:
    measurement = scene.measurement
    return {
        "data": "the scene's own lab traces, a new trace seed per draw, extracted with the "
                "default extraction as monofit synth-all makes its dataset "
                "(monofit.studies.synth_traces.peaks_through_traces)",
        "truth_drawn_from": "none: every draw's truth is the scene's (repeated simulations)",
        "parameterisation_rule": "the scene's; auto pinned to the one the truth is written "
                                 "in (adhesion with a work of adhesion, else stiffness)",
        "grating_periods_m": [float(2 * np.pi / k) for k in measurement.k_rad_per_m],
    }


#: The repeated-simulation study.
REPEAT_STUDY = StudyKind("repeat", repeat_fit, repeat_problem, _scene_through_traces,
                         repeat_columns, _repeat_description, times_fit=True,
                         prepare=repeat_scene, truth=scene_truth)


def run_repeats(scene_path: str | Path, n: int, out_dir: str | Path, **options):
    """Run (or resume, or extend) the repeat study of a scene; returns (summary, batch, study)
    with the summary a :class:`RepeatSummary`. Options as
    :func:`monofit.studies.calibration.run_study`."""
    _, batch, study = run_study(REPEAT_STUDY, scene_path, n, out_dir, **options)
    return summarise_repeats(batch_rows(out_dir), study, n), batch, study


def batch_rows(out_dir: str | Path) -> list[dict[str, str]]:
    """The rows of a study directory's ``results.csv`` (as CSV text)."""
    import csv

    with open(Path(out_dir) / "results.csv", encoding="utf-8", newline="") as handle:
        return list(csv.DictReader(handle))


# --------------------------------------------------------------------------- the statistics


def sd_interval(sd: float, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """Central `confidence` interval of a normal population's sd from the sample sd `sd` of
    `n` draws: ``(n - 1) s^2 / sigma^2`` is chi-square with n - 1 degrees of freedom, so
    ``sigma`` lies in ``[s sqrt((n-1) / chi2_hi), s sqrt((n-1) / chi2_lo)]``.

    Raises
    ------
    ValueError
        Fewer than 2 draws (no sample sd), or a confidence outside (0, 1).
    """
    if n < 2:
        raise ValueError(f"an sd needs at least 2 draws, got {n!r}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"`confidence` must lie in (0, 1), got {confidence!r}")
    dof = n - 1
    tail = 0.5 * (1.0 - confidence)
    low = sd * math.sqrt(dof / stats.chi2.ppf(1.0 - tail, dof))
    high = sd * math.sqrt(dof / stats.chi2.ppf(tail, dof))
    return float(low), float(high)


@dataclass(frozen=True)
class ParameterScatter:
    """One free parameter over the draws of a repeat study.

    Attributes
    ----------
    name : str
    n : int
        Draws summarised.
    truth : float
        The scene's value (every draw's truth).
    mean_median : float
        Mean of the draws' posterior medians.
    scatter : float
        Sample sd (ddof 1) of the medians over the draws.
    scatter_interval : (float, float)
        Its chi-square interval (:func:`sd_interval`).
    mean_stated, median_stated : float
        Mean and median over the draws of the stated sd (half the central 68 % width).
    coverage : tuple of Coverage
        Of the truth by the 68 % and 95 % central intervals.
    """

    name: str
    n: int
    truth: float
    mean_median: float
    scatter: float
    scatter_interval: tuple[float, float]
    mean_stated: float
    median_stated: float
    coverage: tuple[Coverage, ...]

    @property
    def ratio(self) -> float:
        """Scatter / mean stated sd (1 for stated sds that describe the scatter)."""
        return self.scatter / self.mean_stated

    @property
    def ratio_interval(self) -> tuple[float, float]:
        """The chi-square interval of the scatter over the mean stated sd (the stated sds'
        own sampling error, far smaller, is not included)."""
        low, high = self.scatter_interval
        return low / self.mean_stated, high / self.mean_stated

    @property
    def bias(self) -> float:
        """Mean median minus the truth."""
        return self.mean_median - self.truth

    @property
    def bias_in_se(self) -> float:
        """The bias in units of the mean median's standard error, scatter / sqrt(n)."""
        return self.bias / (self.scatter / math.sqrt(self.n))

    @property
    def bias_in_stated(self) -> float:
        """The bias in units of the mean stated sd."""
        return self.bias / self.mean_stated

    @property
    def holds(self) -> bool:
        """Whether the stated sd is no smaller than the scatter within the sampling
        uncertainty: the ratio's interval reaches down to 1 or below."""
        return self.ratio_interval[0] <= 1.0

    def verdict(self) -> str:
        """One phrase: does the stated sd cover the scatter?"""
        low, high = self.ratio_interval
        numbers = f"scatter/stated {self.ratio:.2f} [{low:.2f}, {high:.2f}]"
        if not self.holds:
            return f"stated sd smaller than the scatter ({numbers})"
        if high < 1.0:
            return f"stated sd larger than the scatter: conservative ({numbers})"
        return f"stated sd consistent with the scatter ({numbers})"

    def as_dict(self) -> dict:
        low, high = self.ratio_interval
        return {
            "n": self.n, "truth": self.truth, "mean_median": self.mean_median,
            "bias": self.bias, "bias_in_se": self.bias_in_se,
            "bias_in_stated_sd": self.bias_in_stated,
            "scatter": self.scatter, "scatter_ci95": list(self.scatter_interval),
            "mean_stated_sd": self.mean_stated, "median_stated_sd": self.median_stated,
            "ratio": self.ratio, "ratio_ci95": [low, high],
            "stated_no_smaller_than_scatter": bool(self.holds),
            "verdict": self.verdict(),
            "coverage": {f"{c.level:.2f}": {"k": c.k, "n": c.n, "fraction": c.fraction,
                                            "stderr": c.stderr, "nominal_sd": c.nominal_sd,
                                            "within_binomial_error": bool(c.nominal)}
                         for c in self.coverage},
        }


def parameter_scatter(name: str, truth: float, median: np.ndarray, q16: np.ndarray,
                      q84: np.ndarray, in68: np.ndarray, in95: np.ndarray) -> ParameterScatter:
    """The :class:`ParameterScatter` of one parameter from its draws' medians, 68 % bounds
    (the stated sd is (q84 - q16) / 2) and coverage flags, each shape (n,).

    Raises
    ------
    ValueError
        Fewer than 2 draws, arrays of different lengths, non-finite values, or a stated sd
        that is not positive.
    """
    median, q16, q84 = (np.asarray(a, dtype=float) for a in (median, q16, q84))
    in68, in95 = np.asarray(in68, dtype=bool), np.asarray(in95, dtype=bool)
    n = median.size
    if not all(a.shape == (n,) for a in (q16, q84, in68, in95)):
        raise ValueError(f"{name}: the draws' columns differ in length")
    if n < 2:
        raise ValueError(f"{name}: a scatter needs at least 2 draws, got {n}")
    if not (np.isfinite(median).all() and np.isfinite(q16).all() and np.isfinite(q84).all()):
        raise ValueError(f"{name}: a median or a 68 % bound is not finite")
    stated = 0.5 * (q84 - q16)
    if not (stated > 0).all():
        raise ValueError(f"{name}: a stated sd is not positive (q84 <= q16 in a draw)")
    scatter = float(np.std(median, ddof=1))
    return ParameterScatter(
        name=name, n=n, truth=float(truth), mean_median=float(np.mean(median)),
        scatter=scatter, scatter_interval=sd_interval(scatter, n),
        mean_stated=float(np.mean(stated)), median_stated=float(np.median(stated)),
        coverage=(Coverage(name, 0.68, n, int(in68.sum())),
                  Coverage(name, 0.95, n, int(in95.sum()))),
    )


@dataclass(frozen=True)
class LineScatter:
    """One extracted line followed over the draws (:func:`line_scatter`).

    Attributes
    ----------
    k_rad_per_m : float
    f_Hz : float
        Mean frequency over the draws that found it.
    n : int
        Draws that found it.
    scatter_Hz : float
        Sample sd of its frequency over those draws.
    mean_sigma_Hz : float
        Mean of the extraction's stated sigma of it.
    fwhm_scatter_Hz, mean_fwhm_sigma_Hz : float
        The same of its FWHM (NaN without widths).
    """

    k_rad_per_m: float
    f_Hz: float
    n: int
    scatter_Hz: float
    mean_sigma_Hz: float
    fwhm_scatter_Hz: float
    mean_fwhm_sigma_Hz: float

    @property
    def ratio(self) -> float:
        """Scatter of the frequency / mean stated sigma."""
        return self.scatter_Hz / self.mean_sigma_Hz

    @property
    def fwhm_ratio(self) -> float:
        """Scatter of the FWHM / mean stated sigma of it."""
        return self.fwhm_scatter_Hz / self.mean_fwhm_sigma_Hz

    @property
    def ratio_interval(self) -> tuple[float, float]:
        low, high = sd_interval(self.scatter_Hz, self.n)
        return low / self.mean_sigma_Hz, high / self.mean_sigma_Hz


def line_scatter(draws: Sequence[np.ndarray], min_draws: int = 3,
                 match: float = LINE_MATCH) -> list[LineScatter]:
    """The extraction's lines followed over the draws: per wavenumber, the lines of all draws
    grouped by frequency (sorted, a new group where the gap exceeds `match` times the
    frequency), each group found in at least `min_draws` draws (at most one line a draw: a
    group holding two lines of one draw is left out, its lines being unresolved).

    Parameters
    ----------
    draws : sequence of ndarray, shape (n_i, 5)
        Each draw's peaks (:func:`read_peaks_cell`).
    """
    by_k: dict[float, list[tuple[int, np.ndarray]]] = {}
    for index, table in enumerate(draws):
        for row in np.asarray(table, dtype=float).reshape(-1, 5):
            by_k.setdefault(float(row[0]), []).append((index, row))
    lines = []
    for k in sorted(by_k):
        entries = sorted(by_k[k], key=lambda entry: entry[1][1])
        groups: list[list[tuple[int, np.ndarray]]] = []
        for entry in entries:
            if groups and entry[1][1] - groups[-1][-1][1][1] <= match * entry[1][1]:
                groups[-1].append(entry)
            else:
                groups.append([entry])
        for group in groups:
            owners = [index for index, _ in group]
            if len(group) < max(2, min_draws) or len(set(owners)) != len(owners):
                continue
            rows = np.array([row for _, row in group])
            widths = rows[:, 3]
            has_width = bool(np.isfinite(widths).all())
            lines.append(LineScatter(
                k_rad_per_m=k, f_Hz=float(rows[:, 1].mean()), n=len(group),
                scatter_Hz=float(np.std(rows[:, 1], ddof=1)),
                mean_sigma_Hz=float(rows[:, 2].mean()),
                fwhm_scatter_Hz=float(np.std(widths, ddof=1)) if has_width else math.nan,
                mean_fwhm_sigma_Hz=float(rows[:, 4].mean()) if has_width else math.nan,
            ))
    return lines


def pooled_line_ratio(lines: Sequence[LineScatter], width: bool = False
                      ) -> tuple[float, float, float, int]:
    """The extraction's scatter / stated sigma pooled over `lines` (of the FWHM with `width`):
    ``sqrt(sum (n_i - 1) s_i^2 / sigma_i^2 / sum (n_i - 1))``, the ratio a sigma that is
    right on every line gives 1 for, and its chi-square interval with ``sum (n_i - 1)``
    degrees of freedom (each s_i^2 / sigma_i^2 (n_i - 1) is chi-square with n_i - 1 when the
    sigma is right; their sum with the sum of those).

    Returns
    -------
    ratio, low, high : float
    dof : int

    Raises
    ------
    ValueError
        No line (with widths, for `width`) to pool.
    """
    pairs = [((line.fwhm_scatter_Hz, line.mean_fwhm_sigma_Hz) if width
              else (line.scatter_Hz, line.mean_sigma_Hz), line.n - 1) for line in lines]
    pairs = [((scatter, sigma), dof) for (scatter, sigma), dof in pairs
             if math.isfinite(scatter) and math.isfinite(sigma) and sigma > 0 and dof > 0]
    if not pairs:
        raise ValueError("no line to pool" + (" with widths" if width else ""))
    dof = sum(d for _, d in pairs)
    ratio = math.sqrt(sum(d * (scatter / sigma) ** 2 for (scatter, sigma), d in pairs) / dof)
    low, high = sd_interval(ratio, dof + 1)
    return ratio, low, high, dof


@dataclass(frozen=True, eq=False)
class RepeatSummary:
    """A repeat study's outcome (what its page shows).

    Attributes
    ----------
    scene : str
    names : tuple of str
        Free parameters.
    n_draws : int
        Draws with status ``ok`` among the first N (the summary's sample).
    n_failed : int
    n_unconverged : int
    parameters : tuple of ParameterScatter
        Empty when fewer than 2 draws finished.
    lines : tuple of LineScatter
        The extraction's lines over the draws.
    truth, median, q02_5, q16, q84, q97_5 : dict of name -> ndarray
        Per draw (the figure).
    index : ndarray
        The summarised draws' indices.
    wall_s, fit_s, traces_s : float
        Sums over the draws.
    failures : tuple of (int, str)
    """

    scene: str
    names: tuple[str, ...]
    n_draws: int
    n_failed: int
    n_unconverged: int
    parameters: tuple[ParameterScatter, ...]
    lines: tuple[LineScatter, ...]
    truth: dict
    median: dict
    q02_5: dict
    q16: dict
    q84: dict
    q97_5: dict
    index: np.ndarray
    wall_s: float
    fit_s: float
    traces_s: float
    failures: tuple

    def verdict(self) -> str:
        """One sentence: are the stated sds no smaller than the scatter, per parameter?"""
        if not self.parameters:
            return (f"{self.n_draws} draw{'s' if self.n_draws != 1 else ''} finished: a "
                    "scatter needs at least 2.")
        short = [p.name for p in self.parameters if not p.holds]
        parts = "; ".join(f"{p.name} {p.ratio:.2f} [{p.ratio_interval[0]:.2f}, "
                          f"{p.ratio_interval[1]:.2f}]" for p in self.parameters)
        if not short:
            return (f"Over {self.n_draws} draws every stated sd is no smaller than the "
                    f"scatter of the medians within its {CONFIDENCE:.0%} chi-square "
                    f"interval (scatter/stated: {parts}).")
        return (f"Over {self.n_draws} draws the stated sd is smaller than the scatter of the "
                f"medians for {', '.join(short)} (scatter/stated with its {CONFIDENCE:.0%} "
                f"chi-square interval: {parts}).")

    def pooled_lines(self) -> dict:
        """The extraction's scatter / sigma pooled over the followed lines
        (:func:`pooled_line_ratio`), of the frequencies and of the FWHMs (absent: no line)."""
        pooled = {}
        for key, width in (("f", False), ("fwhm", True)):
            try:
                ratio, low, high, dof = pooled_line_ratio(self.lines, width)
            except ValueError:
                continue
            pooled[key] = {"ratio": ratio, "ratio_ci95": [low, high], "dof": dof}
        return pooled

    def as_dict(self) -> dict:
        """JSON-ready numbers (``summary.json``; NaN -> None)."""
        return json_ready({
            "scene": self.scene,
            "n_draws": self.n_draws,
            "n_failed": self.n_failed,
            "n_unconverged": self.n_unconverged,
            "verdict": self.verdict(),
            "criterion": "stated sd no smaller than the scatter: the 95 % chi-square "
                         "interval of scatter / mean stated sd reaches 1 or below",
            "stated_sd": "half the central 68 % interval, (q84 - q16) / 2, of each draw",
            "parameters": {p.name: p.as_dict() for p in self.parameters},
            "lines": [{"k_rad_per_m": line.k_rad_per_m, "f_Hz": line.f_Hz, "n": line.n,
                       "scatter_Hz": line.scatter_Hz, "mean_sigma_Hz": line.mean_sigma_Hz,
                       "ratio": line.ratio, "ratio_ci95": list(line.ratio_interval),
                       "fwhm_scatter_Hz": line.fwhm_scatter_Hz,
                       "mean_fwhm_sigma_Hz": line.mean_fwhm_sigma_Hz,
                       "fwhm_ratio": line.fwhm_ratio} for line in self.lines],
            "lines_pooled": self.pooled_lines(),
            "draw_wall_s_total": self.wall_s,
            "fit_s_total": self.fit_s,
            "traces_s_total": self.traces_s,
            "failures": [{"index": i, "message": m} for i, m in self.failures],
        }, nonfinite_as_null=True)


def summarise_repeats(rows: Sequence[Mapping[str, str]], study: Mapping, n: int) -> RepeatSummary:
    """The summary of draws 0 ... n - 1 of a repeat study's table.

    Parameters
    ----------
    rows : sequence of mapping
        The table's rows (CSV text).
    study : mapping
        ``study.json`` (its ``scene`` and ``parameters``: the free parameters, in order).
    n : int
    """
    names = tuple(study["parameters"])
    chosen = sorted((r for r in rows if int(r["index"]) < n), key=lambda r: int(r["index"]))
    ok = [r for r in chosen if r["status"] == "ok"]
    failures = tuple((int(r["index"]), r["message"]) for r in chosen if r["status"] != "ok")

    def column(name, stat):
        return np.array([float(r[f"{name}.{stat}"]) for r in ok], dtype=float)

    def flags(name, key):
        return np.array([r[f"{name}.{key}"] == "true" for r in ok], dtype=bool)

    columns = {stat: {name: column(name, stat) for name in names}
               for stat in ("truth", "median", "q02.5", "q16", "q84", "q97.5")}
    parameters = ()
    if len(ok) >= 2:
        parameters = tuple(
            parameter_scatter(name, columns["truth"][name][0], columns["median"][name],
                              columns["q16"][name], columns["q84"][name],
                              flags(name, "in68"), flags(name, "in95"))
            for name in names)
    draws = [read_peaks_cell(r["peaks"]) for r in chosen if r.get("peaks")]

    def total(key):
        return float(sum(float(r[key]) for r in chosen if r.get(key)))

    return RepeatSummary(
        scene=str(study["scene"]), names=names, n_draws=len(ok), n_failed=len(failures),
        n_unconverged=sum(r["converged"] != "true" for r in ok), parameters=parameters,
        lines=tuple(line_scatter(draws)) if len(draws) >= 2 else (),
        truth=columns["truth"], median=columns["median"], q02_5=columns["q02.5"],
        q16=columns["q16"], q84=columns["q84"], q97_5=columns["q97.5"],
        index=np.array([int(r["index"]) for r in ok], dtype=int),
        wall_s=total("wall_s"), fit_s=total("fit_s"), traces_s=total("traces_s"),
        failures=failures,
    )
