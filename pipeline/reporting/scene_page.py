"""A scene's page of ``monofit report`` and ``monofit demo``: ``reports/<name>/index.html``
and ``README.md`` (the same content), with the figures beside them.

The page shows the dispersion (peaks over the branches at the posterior median, a 95 %
posterior-predictive band from 64 posterior draws, contact resonances dashed, c_R and c_T
lines), the branch character (mode amplitudes along each branch), the corner plot, the
residuals against k with the flagged outliers; one trace of the dataset and its spectrum
with the extracted lines marked, when the peaks were made through simulated traces
(:mod:`monofit.reporting.trace_panel`; a sentence says there is no trace for a dataset of
the direct path); tables of the parameters (truth, least squares, posterior median and
intervals, coverage of the truth), the diagnostics, timings, versions and seed; the model
choice and why.

The fit is read as a typed record (:class:`monofit.formats.record.FitRecord`, by
attribute), its chain and the forward solves at the posterior draws through
:mod:`monofit.inference.predictive`. Every number in a table carries its source file, key
and exact value (:mod:`monofit.reporting.document`), and the tests check each one.
"""
from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..formats.benchmarks import scene_description
from ..formats.files import display_path, write_json, write_text
from ..formats.parameters import PARAMETER_TABLE
from ..formats.paths import output_path
from ..formats.peaks import Peaks, read_peaks
from ..formats.record import (
    BARE_FIT_FILE,
    CHAIN_FILE,
    CORNER_FILE,
    RESULT_FILE,
    FitRecord,
    ParameterEstimate,
    load_record,
)
from ..formats.scene import Scene, load_scene
from ..inference.likelihood import has_leaky_branches, peaks_above_shear_line
from ..inference.model_choice import has_layers
from ..inference.predictive import (
    BAND_LEVEL,
    fit_problem,
    fitted_scene,
    median_springs,
    peak_residuals,
    posterior_samples,
    predictive_band,
)
from ..inference.visibility import visibility_weight
from ..models import DispersionError, resonances, solve
from ..studies.report_fits import FIT_DIR, SceneJob
from .document import (
    Code,
    Figure,
    Heading,
    Link,
    Paragraph,
    Preformatted,
    Table,
    to_html,
    to_markdown,
)
from .figure_files import FIGURE_DPI, write_figure
from .page_cells import (
    CRITERION_DECIMALS,
    PROBABILITY_DIGITS,
    R_HAT_DECIMALS,
    TIME_DIGITS,
    cell,
    number,
)
from .trace_panel import TRACE_FIGURE, TRACE_FILE, TracePanel, trace_panel

__all__ = [
    "BOUND_BRANCH",
    "BULK_LINE",
    "LEAKY_BRANCH",
    "LEAKY_PEAKS_FILE",
    "N_BAND_DRAWS",
    "N_GRID",
    "OUTLIER",
    "PAGE_HTML",
    "PAGE_MARKDOWN",
    "PAGE_VECTOR_FORMAT",
    "REPORT_COMMAND",
    "estimate_covered",
    "estimate_spread",
    "peak_status",
    "scene_page",
    "with_vector_links",
    "write_scene_report",
]

logger = logging.getLogger(__name__)

PAGE_HTML = "index.html"
PAGE_MARKDOWN = "README.md"
#: Wavenumbers of the branch figures, and posterior draws of the predictive band.
N_GRID = 300
N_BAND_DRAWS = 64
#: Where a page's tables say the fit's numbers come from.
RESULT_SOURCE = f"{FIT_DIR}/{RESULT_FILE}"


def _target(folder: Path, name: str, job: SceneJob) -> Path:
    """``folder / name``, refused unless inside `folder` (:func:`output_path`)."""
    return output_path(folder, name, what=f"{job.scene_path}: name = {job.name!r}")


def estimate_spread(estimate: ParameterEstimate) -> float | None:
    """Half the posterior's central 68 % interval (the parameter's unit), the uncertainty its
    values are rounded by; None where the interval is empty or not finite."""
    spread = estimate.sd
    return spread if math.isfinite(spread) and spread > 0 else None


def estimate_covered(estimate: ParameterEstimate, level: int) -> str:
    """``yes`` or ``no``: whether the central `level` % (68 or 95) interval covers the truth;
    a dash without a truth."""
    if estimate.truth is None:
        return "\u2014"
    low, high = ((estimate.q16, estimate.q84) if level == 68
                 else (estimate.q02_5, estimate.q97_5))
    return "yes" if low <= estimate.truth <= high else "no"


def scene_page(job: SceneJob, record: FitRecord, *, rng_seed: int = 0):
    """The figures (name -> matplotlib Figure), the blocks of a scene's page, and the JSON
    documents (name -> dict) that its tables read beyond fit/result.json."""
    from .plots import axis_length_unit
    from .report_plots import (
        plot_branch_character,
        plot_fit_dispersion,
        plot_residuals,
        resonance_window,
    )

    scene = load_scene(job.scene_path)
    peaks = read_peaks(job.peaks_path)
    problem = fit_problem(scene, peaks, record)
    samples_u = posterior_samples(job.fit_dir, record, problem.ndim)
    rng = np.random.default_rng(rng_seed)
    median_u = np.median(samples_u, axis=0)
    pick = np.unique(np.linspace(0, samples_u.shape[0] - 1, N_BAND_DRAWS).astype(int))
    draws_u = samples_u[pick]

    k_top = 1.1 * float(peaks.k_rad_per_m.max())
    k = k_top * np.arange(1, N_GRID + 1) / N_GRID
    dispersion = solve(problem.monolayer, k, problem.model,
                       springs=median_springs(problem, median_u, len(k)))
    above = peaks_above_shear_line(peaks.k_rad_per_m, peaks.f_Hz, problem.monolayer)
    leaky = None
    if above.any() and has_leaky_branches(problem.model, problem.monolayer) and not (
            problem.model == "stitched" and problem.monolayer.loss_factor > 0):
        try:
            leaky = solve(problem.monolayer, k, problem.model, leaky=True,
                          springs=median_springs(problem, median_u, len(k)))
        except DispersionError as exc:
            logger.warning("%s: the leaky branches of the figure failed: %s", scene.name, exc)
    fitted = problem.springs(problem.values(median_u[None, :]))
    monolayer = problem.monolayer.with_stiffness(**{key: float(v[0]) for key, v in fitted.items()})
    contact_resonances = resonances(monolayer)
    rule, threshold = scene.visibility
    band = predictive_band(problem, peaks, draws_u, k, rng)
    residuals = peak_residuals(problem, peaks, fitted_scene(scene, record), median_u, draws_u,
                               rng)
    flagged = [peak.index for peak in record.flagged]

    crossover_k = dispersion.info.get("crossover_k_rad_per_m")
    figures = {
        "dispersion.png": plot_fit_dispersion(
            dispersion, peaks, band=band, resonances=contact_resonances, visibility=rule,
            threshold=threshold, crossover_k=crossover_k, leaky=leaky,
            title=f"{scene.name}: peaks over the fitted {record.model} branches"),
        "modes.png": plot_branch_character(
            dispersion, visible=visibility_weight(dispersion.modes, rule) >= threshold,
            crossover_k=crossover_k,
            title=f"{scene.name}: mode amplitudes along each branch (posterior median; "
                  "grey: not seen by the probe)"),
        "residuals.png": plot_residuals(
            peaks.k_rad_per_m, residuals.z, band_low=residuals.low, band_high=residuals.high,
            flagged=flagged, title=f"{scene.name}: residuals from the most probable branch"),
    }
    inliers = np.setdiff1d(np.arange(len(peaks)), flagged)
    finite = inliers[np.isfinite(residuals.z[inliers])]
    rms = float(np.sqrt(np.mean(residuals.z[finite] ** 2))) if finite.size else math.nan
    zoomed = resonance_window(dispersion, peaks, contact_resonances) is not None
    crossover = None
    if crossover_k is not None:
        length_scale, length_unit = axis_length_unit(2.0 * math.pi / float(k.max()))
        crossover = (f"{crossover_k * length_scale:.3g} rad/{length_unit}",
                     f"{2.0 * math.pi / crossover_k / length_scale:.3g} {length_unit}")
    leaky_peaks = _leaky_document(peaks, above, residuals.halfwidth_Hz,
                                  peak_status(len(peaks), flagged, residuals.halfwidth_Hz,
                                              residuals.bulk_line))
    bare_path = job.fit_dir / BARE_FIT_FILE
    bare = (load_record(bare_path)
            if has_layers(scene.monolayer) and bare_path.is_file() else None)
    panel = trace_panel(scene, peaks)
    if panel.figure is not None:
        figures[TRACE_FIGURE] = panel.figure
    blocks = _scene_blocks(job, scene, record, rms, len(finite), zoomed=zoomed,
                           crossover=crossover, bare=bare, leaky_peaks=leaky_peaks,
                           trace=panel, leaky=leaky is not None)
    documents = {LEAKY_PEAKS_FILE: leaky_peaks} if leaky_peaks["peaks"] else {}
    if panel.figure is not None:
        documents[TRACE_FILE] = panel.document
    return figures, blocks, documents


#: The page's table of leaky peaks is read from this file, next to the page.
LEAKY_PEAKS_FILE = "leaky_peaks.json"


#: A peak's one status on the page, from the likelihood's assignment (docs/reports.md).
OUTLIER, LEAKY_BRANCH, BOUND_BRANCH = "outlier", "leaky branch", "bound branch"
#: The status of a peak the likelihood's bulk-line term explains (c_T k or c_L k).
BULK_LINE = "bulk line"


def peak_status(n_peaks: int, flagged: Sequence[int], halfwidth_Hz: np.ndarray,
                bulk_line: np.ndarray | None = None) -> list[str]:
    """Each peak's one status: :data:`OUTLIER` where the fit flags it (posterior outlier
    probability above 0.5: the likelihood's outlier term, not a branch, explains it), else
    the kind of its most probable branch at the posterior median: :data:`LEAKY_BRANCH` where
    that branch has Im f > 0, :data:`BOUND_BRANCH` where Im f = 0 (or the branch is missing).

    Parameters
    ----------
    n_peaks : int
    flagged : sequence of int
        0-based indices of the flagged peaks.
    halfwidth_Hz : ndarray, shape (n_peaks,)
        Im f (Hz) of each peak's most probable branch (NaN where there is none).
    bulk_line : ndarray of bool, shape (n_peaks,), optional
        Peaks whose most probable term is a bulk-wave line: :data:`BULK_LINE` (unless
        flagged).
    """
    halfwidth_Hz = np.asarray(halfwidth_Hz, dtype=float)
    out = {int(i) for i in flagged}
    bulk = np.zeros(n_peaks, bool) if bulk_line is None else np.asarray(bulk_line, bool)
    return [OUTLIER if i in out else
            BULK_LINE if bulk[i] else
            LEAKY_BRANCH if np.isfinite(halfwidth_Hz[i]) and halfwidth_Hz[i] > 0 else
            BOUND_BRANCH for i in range(n_peaks)]


def _leaky_document(peaks: Peaks, above: np.ndarray, halfwidth_Hz: np.ndarray,
                    status: Sequence[str]) -> dict:
    """The peaks above the shear line, with their status (:func:`peak_status`), the measured
    FWHM (None where the peaks file has none) and the model's 2 Im f of the most probable
    branch at the posterior median (None for an outlier, no branch explains it, and for a
    bulk line, whose width is the record's): the source of the page's table."""
    def optional(column, i):
        return None if column is None or not math.isfinite(column[i]) else float(column[i])

    rows = []
    for i in np.flatnonzero(above):
        model = float(2.0 * halfwidth_Hz[i])
        explained = status[i] not in (OUTLIER, BULK_LINE) and math.isfinite(model)
        rows.append({"row": int(i) + 1, "k_rad_per_m": float(peaks.k_rad_per_m[i]),
                     "f_Hz": float(peaks.f_Hz[i]), "sigma_Hz": optional(peaks.sigma_Hz, i),
                     "fwhm_Hz": optional(peaks.fwhm_Hz, i),
                     "fwhm_sigma_Hz": optional(peaks.fwhm_sigma_Hz, i),
                     "status": status[i],
                     "model_fwhm_Hz": model if explained else None})
    return {"what": "peaks above the shear line c_T k, each with its status (outlier, bulk "
                    "line, leaky branch or bound branch) and the measured and model FWHM",
            "peaks": rows}


def _film_blocks(scene: Scene, record: FitRecord, bare: FitRecord) -> list:
    """The section on a fit that ignores the substrate's films: each parameter's shift of
    the median from the truth in posterior spreads, with and without the films."""
    source = f"{FIT_DIR}/{BARE_FIT_FILE}"
    layers = [layer for layer in scene.monolayer.layers if layer.thickness > 0]
    stack = ", ".join(f"{1e9 * layer.thickness:.4g} nm" for layer in layers)
    kept = record.films_in_fit
    blocks = [Heading("Ignoring the film")]
    blocks.append(Paragraph((
        f"The substrate carries {len(layers)} film{'s' if len(layers) > 1 else ''} "
        f"({stack}, top first); the fit above {'includes' if kept else 'drops'} "
        f"{'them' if len(layers) > 1 else 'it'} (see the model choice). Here the same peaks "
        "are fitted again on the bare half-space (the films taken out of the substrate's "
        "stiffness; the same model, parameterisation and contact springs), in ",
        Code(source), ". Shift: the posterior median minus the truth, in units of the "
        "posterior spread (half the central 68% width) of that fit; |shift| > 2 is a bias "
        "the intervals do not cover.")))
    rows = []
    for i, row in enumerate(bare.film_bias):
        def bias(value, *parts, i=i, **rounding):
            return cell(value, "film_bias", i, *parts, source=source, **rounding)
        with_films, without_films = row.with_films, row.without_films
        rows.append([row.name, bias(row.truth, "truth", uncertainty=with_films.spread),
                     bias(with_films.median, "with", "median", uncertainty=with_films.spread),
                     bias(with_films.shift_sd, "with", "shift_sd", decimals=1),
                     with_films.covered95,
                     bias(without_films.median, "without", "median",
                          uncertainty=without_films.spread),
                     bias(without_films.shift_sd, "without", "shift_sd", decimals=1),
                     without_films.covered95])
    blocks.append(Table(
        ["parameter", "truth", "median, with the film", "shift (sd), with",
         "truth in 95%, with", "median, without the film", "shift (sd), without",
         "truth in 95%, without"], rows, name="film_bias",
        caption="Each parameter's posterior median and its shift from the truth in "
                "posterior spreads, in the fit with the films (the page above) and in the "
                "fit on the bare half-space."))
    blocks.append(Table(
        ["fit", "model", "max ln L (least squares)"],
        [["with the film", record.model,
          cell(record.least_squares.log_likelihood, "least_squares", "log_likelihood",
               source=RESULT_SOURCE, decimals=CRITERION_DECIMALS)],
         ["without the film", bare.model,
          cell(bare.least_squares.log_likelihood, "least_squares", "log_likelihood",
               source=source, decimals=CRITERION_DECIMALS)]], name="film_likelihood",
        caption="How well each fit explains the peaks: the log-likelihood at the "
                "least-squares optimum."))
    return blocks


def _scene_blocks(job: SceneJob, scene: Scene, record: FitRecord, rms: float, n_inliers: int, *,
                  zoomed: bool = False, crossover: tuple[str, str] | None = None,
                  bare: FitRecord | None = None, leaky_peaks: dict | None = None,
                  trace: TracePanel | None = None, leaky: bool = False):
    """The scene page, section by section."""
    blocks = _summary_blocks(job, record)
    blocks += _verdict_blocks(record)
    blocks += _identifiability_blocks(record)
    blocks += _figure_blocks(zoomed, crossover, leaky=leaky)
    if trace is not None:
        blocks += _trace_blocks(trace)
    blocks += _parameter_blocks(record)
    blocks += _residual_blocks(record, rms, n_inliers, leaky_peaks)
    blocks += _model_choice_blocks(record)
    if bare is not None:
        blocks += _film_blocks(scene, record, bare)
    blocks += _diagnostic_blocks(record)
    blocks += _provenance_blocks(record)
    return blocks


def _summary_blocks(job: SceneJob, record: FitRecord) -> list:
    """What the page was made from, and a warning when the posterior did not converge."""
    chain = record.chain
    blocks = []
    description = scene_description(job.scene_path)
    summary = ("Scene file ", Code(display_path(job.scene_path)), ", peaks ",
               Code(display_path(job.peaks_path)),
               (f" ({record.n_peaks} peaks, {record.n_labelled} with "
                f"a branch label). Model {record.model}, {record.parameterisation} "
                f"parameterisation, seed {record.seed}. Fit files in "), Code(f"{FIT_DIR}/"),
               " (", Code(RESULT_FILE), ", ", Code(CHAIN_FILE), ", ", Code(CORNER_FILE),
               ").")
    blocks.append(Paragraph(((description + "\n\n",) if description else ()) + summary))
    if not chain.converged:
        blocks.append(Paragraph(f"WARNING: the posterior did not converge: "
                                f"{chain.message}. The intervals below are those of "
                                "a chain too short to trust."))
    return blocks


#: The held-fixed groups of result.json's ``held_fixed``, as the page names them.
_HELD_GROUPS = (("sphere", "sphere"), ("substrate", "substrate (half-space)"),
                ("monolayer", "monolayer"))


def _verdict_blocks(record: FitRecord) -> list:
    """The fit's verdict (result.json's ``verdict``: peaks explained and flagged, parameters
    constrained, the goodness of fit) and the quantities held fixed beside the intervals
    (``held_fixed``: the intervals below hold only as far as these are exact)."""
    source = RESULT_SOURCE
    verdict = record.verdict
    blocks = [Heading("Verdict"),
              Paragraph(f"The fit's verdict is {verdict.status}: "
                        f"{verdict.message.split(': ', 1)[-1]}.")]
    held = record.held_fixed
    if held:
        rows = [[f"{label}: {key}", cell(value, "held_fixed", group, key, source=source)]
                for group, label in _HELD_GROUPS
                for key, value in held.get(group, {}).items()
                if isinstance(value, (int, float)) and not isinstance(value, bool)]
        rows += [[f"film {i + 1} (from the top): {key}",
                  cell(value, "held_fixed", "films", i, key, source=source)]
                 for i, film in enumerate(held.get("films", ())) for key, value in film.items()]
        blocks.append(Table(["held fixed", "value"], rows, name="held_fixed"))
        blocks.append(Paragraph(
            "Held fixed: the sphere, substrate and film properties above are taken as exact; "
            "the intervals below do not include their uncertainty."))
    return blocks


def _identifiability_blocks(record: FitRecord) -> list:
    """What the peaks identify with every spring free (result.json's ``identifiability``,
    :mod:`monofit.inference.identifiability`): each untied parameter's posterior sd against
    its prior's, and the springs whose intervals come from the parameterisation's ties;
    nothing for a record without the check."""
    check = record.document.get("identifiability")
    if not check:
        return []
    source = RESULT_SOURCE
    document = record.document
    rows = [[name] + [number(document, "identifiability", "parameters", name, key,
                             source=source, digits=2)
                      for key in ("posterior_sd_u", "prior_sd_u", "ratio")]
            for name in check["parameters"]]
    named = check.get("not_identified") or []
    text = (f"WARNING: {check['warning']}." if named else
            "Every spring the fit states is constrained by the peaks themselves: with each "
            "spring free (no tie of the parameterisation), the data alone leave the sds "
            "below (sampling space: ln s).")
    return [Heading("What the peaks identify"), Paragraph(text),
            Table(["parameter (untied)", "posterior sd", "prior sd", "ratio"], rows,
                  name="identifiability")]


def _figure_blocks(zoomed: bool, crossover: tuple[str, str] | None, *,
                   leaky: bool = False) -> list:
    """The dispersion and branch-character figures with their captions."""
    blocks = []
    blocks.append(Heading("Dispersion"))
    blocks.append(Figure("dispersion.png", alt="dispersion", caption=(
        ("Left: all peaks; right: the resonance region (framed in red on the left) enlarged, "
         "where the Rayleigh-like branch crosses the contact resonances and the branches "
         "repel (avoided crossings). " if zoomed else "")
        + "Peaks (1-sigma error bars) over the branches at the posterior median, coloured by "
        "the probe's visibility weight (dotted: below the detection threshold); grey: the "
        f"{BAND_LEVEL:.0%} posterior-predictive band ({N_BAND_DRAWS} posterior draws with the "
        "peaks' noise; at this scale often narrower than the lines: the residuals below show "
        "it); dashed red: the contact resonances at the posterior median; grey "
        "lines: the substrate's Rayleigh (c_R k) and shear (c_T k) lines. Top axis: the "
        "wavelength 2\u03c0/k."
        + (" Dashed vertical line: the stitched model's crossover k_c (see the branch "
           "character below)." if crossover is not None and zoomed else "")
        + (" Purple: the leaky branches, a line at Re f in a band Re f \u00b1 Im f (the "
           "half width at half maximum), drawn only between wavenumbers where the solver "
           "finds the pole; an open purple circle marks where a pole's track starts or stops "
           "inside the figure (the pole is not found beyond it: it leaves the sheet "
           "searched, or merges into a bound branch at the shear line c_T k); a band "
           "narrowing to a line is a pole turning into a bound branch." if leaky else ""))))
    blocks.append(Heading("Branch character"))
    blocks.append(Figure("modes.png", alt="branch character", caption=(
        "Mode amplitudes along each branch at the posterior median: substrate surface "
        "u0 (horizontal), w0 (vertical), sphere Q (horizontal), Z (vertical), R theta "
        "(rotation), normalised to unit sum of squares; the vertical ones are i times the "
        "value shown. A mode's overall sign is arbitrary and kept continuous along the "
        "branch; grey stretches are not seen by the probe."
        + ("" if crossover is None else
           f" Dashed vertical line: the stitched model's crossover, k_c = {crossover[0]} "
           f"(wavelength {crossover[1]}). Below k_c the branches are the elastic effective "
           "medium's (elastic-full); from k_c on, the sphere-like branches are the "
           "rigid-base discrete lattice's, which is right where the lattice's discreteness "
           "matters and the substrate hardly moves. The two descriptions agree best at k_c "
           "but not exactly, so the amplitudes step there: the step is the switch of "
           "model, not physics."))))
    return blocks


def _trace_blocks(panel: TracePanel) -> list:
    """One trace of the dataset and its spectrum, with the extracted lines marked (numbers
    read from :data:`~monofit.reporting.trace_panel.TRACE_FILE`); or the sentence why
    there is none."""
    blocks = [Heading("Trace and spectrum")]
    if panel.figure is None:
        blocks.append(Paragraph(panel.reason))
        return blocks
    document = panel.document

    def cell(*parts, **rounding):
        return number(document, *parts, source=TRACE_FILE, **rounding)

    blocks.append(Figure(TRACE_FIGURE, alt="trace and spectrum", caption=(
        "One simulated trace of the dataset, regenerated from the scene and the peaks' seed "
        "(bit for bit the dataset's; extracted again it gives the peaks file's lines), at "
        "the grating period with the most extracted lines. Top: the signal (thermal-grating "
        "background plus the acoustic lines, white noise), the extraction's fitted model "
        "(background plus damped sinusoids, dashed red) over the fitted span; the first "
        "shear-wave transits after the pump (shaded) are not fitted. Bottom: the spectrum "
        "the extraction detects lines in (the initial background removed, Hann window, "
        "zero-padded), its detection threshold dotted; broad red lines: the extracted "
        "lines; dashed blue: the true bound branches at this k (a red line without one is "
        "not on a bound branch: a leaky or bulk arrival).")))
    length = (["grating period (m)", cell("wavelength_m", digits=4)]
              if document["wavelength_m"] is not None else
              ["k (rad/m)", cell("k_rad_per_m", digits=6)])
    blocks.append(Table(["trace", "value"], [
        length, ["seed", cell("seed")], ["SNR", cell("snr", digits=3)],
        ["fitted from (s)", cell("start_s", digits=3)],
        ["record (s)", cell("record_s", digits=3)],
        ["sampling interval (s)", cell("sampling_interval_s", digits=3)],
        ["lines extracted", cell("n_lines")],
        ["candidate lines below the criterion", cell("n_rejected")]], name="trace"))
    rows = []
    for i, line in enumerate(document["lines"]):
        rounding = {"uncertainty": line["sigma_Hz"]} if line["sigma_Hz"] else {"digits": 6}
        rows.append([
            cell("lines", i, "row"), cell("lines", i, "f_Hz", **rounding),
            cell("lines", i, "sigma_Hz", digits=2),
            cell("lines", i, "nearest_branch_Hz", **rounding),
            cell("lines", i, "pull", decimals=1)])
    blocks.append(Table(
        ["data row", "f (Hz)", "sigma (Hz)", "nearest true branch (Hz)",
         "(f - branch) / sigma"], rows, name="trace_lines",
        caption="The lines of this trace: the peaks file's rows at this period, and the true "
                "bound branch nearest each (both rounded by the line's sigma; the last column "
                "the distance in sigmas)."))
    return blocks


def _parameter_blocks(record: FitRecord) -> list:
    """The parameter table (rounded by uncertainty), priors, held values and the corner plot."""
    source = RESULT_SOURCE
    blocks = []
    blocks.append(Heading("Parameters"))
    rows = []
    for estimate in record.parameters:
        name = estimate.name
        info = PARAMETER_TABLE[name]
        spread = estimate_spread(estimate)
        lsq_rounding = ({"uncertainty": estimate.lsq_stderr} if estimate.lsq_stderr
                        else {"uncertainty": spread})

        def value(key, attribute, name=name, **rounding):
            return cell(attribute, "parameters", name, key, source=source, **rounding)

        cells = [name + (" (derived)" if estimate.derived else ""), info.description,
                 _unit_text(info.unit)]
        cells.append(value("truth", estimate.truth, uncertainty=spread)
                     if estimate.truth is not None else "\u2014")
        cells += [value("lsq", estimate.lsq, **lsq_rounding),
                  value("lsq_stderr", estimate.lsq_stderr, digits=2)]
        cells += [value(key, attribute, uncertainty=spread) for key, attribute in (
            ("median", estimate.median), ("q16", estimate.q16), ("q84", estimate.q84),
            ("q02.5", estimate.q02_5), ("q97.5", estimate.q97_5))]
        cells += [estimate_covered(estimate, 68), estimate_covered(estimate, 95),
                  value("constrained", estimate.constrained)]
        rows.append(cells)
    blocks.append(Table(
        ["parameter", "what", "unit", "truth", "least squares", "lsq std. error",
         "posterior median", "16%", "84%", "2.5%", "97.5%", "truth in 68%", "truth in 95%",
         "constrained"], rows, name="parameters",
        caption="Values in the unit of each row, rounded by their uncertainty: the least "
                "squares to the second significant digit of its standard error, the truth "
                "and the posterior columns to that of half the posterior's 68% width. 68% "
                "and 95% are the posterior's central intervals [16%, 84%] and [2.5%, 97.5%]; "
                "constrained: the posterior's 68% width is below half the prior's. Derived "
                "parameters follow from the free ones and are not counted in the index's "
                "coverage."))
    priors = [[estimate.name, estimate.prior] for estimate in record.parameters
              if estimate.prior is not None]
    if priors:
        blocks.append(Table(["parameter", "prior"], priors, name="priors"))
    if record.fixed:
        blocks.append(Table(["held parameter", "value"],
                            [[name, cell(value, "fixed", name, source=source)]
                             for name, value in record.fixed.items()], name="fixed"))
    has_truth = any(estimate.truth is not None for estimate in record.parameters)
    blocks.append(Figure(f"{FIT_DIR}/{CORNER_FILE}", alt="corner plot", caption=(
        "Posterior (corner plot): 2.5%, 50% and 97.5% quantiles dashed, "
        + ("the truth in blue, " if has_truth else "")
        + "the least-squares optimum in orange. Tick labels are the values themselves (no "
          "offset); panel titles: median and the distances to the 16% and 84% quantiles.")))
    return blocks


def _residual_blocks(record: FitRecord, rms: float, n_inliers: int,
                     leaky_peaks: dict | None) -> list:
    """The residual figure, the flagged peaks and the leaky peaks."""
    source = RESULT_SOURCE
    blocks = []
    blocks.append(Heading("Residuals"))
    blocks.append(Figure("residuals.png", alt="residuals", caption=(
        "Residual of each peak from its most probable branch at the posterior median, in "
        "units of its width (sigma and jitter), against k; grey bars: the 95% "
        "posterior-predictive range of each residual; red crosses: peaks flagged as "
        f"outliers (posterior outlier probability > 0.5). RMS over the {n_inliers} other "
        f"peaks: {rms:.3g}.")))
    flagged = record.flagged
    if flagged:
        blocks.append(Table(
            ["data row", "k (rad/m)", "f (Hz)", "outlier probability"],
            [[cell(peak.row, "peaks", "flagged", i, "row", source=source),
              cell(peak.k_rad_per_m, "peaks", "flagged", i, "k_rad_per_m", source=source),
              cell(peak.f_Hz, "peaks", "flagged", i, "f_Hz", source=source),
              cell(peak.outlier_probability, "peaks", "flagged", i, "outlier_probability",
                   source=source, digits=PROBABILITY_DIGITS)]
             for i, peak in enumerate(flagged)], name="flagged",
            caption="Peaks no branch explains; none is dropped from the fit."))
    else:
        blocks.append(Paragraph("No peak is flagged as an outlier."))
    if leaky_peaks and leaky_peaks["peaks"]:
        blocks.append(_leaky_table(leaky_peaks))
    return blocks


def _model_choice_blocks(record: FitRecord) -> list:
    """Why this model and this parameterisation (the comparison table)."""
    source = RESULT_SOURCE
    blocks = []
    blocks.append(Heading("Model choice"))
    blocks.append(Paragraph(f"Model: {record.model}. Why: {record.model_choice}"))
    comparison = record.comparison
    text = f"Parameterisation: {record.parameterisation}."
    if comparison is not None:
        text += (f" Chosen among {len(comparison.rows)} candidates: "
                 f"{comparison.chosen}, by {comparison.decided_by}: "
                 f"{comparison.reason}. Criterion: {comparison.criterion}.")
    blocks.append(Paragraph(text))
    if comparison is not None and comparison.rows:
        columns = [("n_free", "free parameters"), ("log_likelihood", "ln L"), ("aic", "AIC"),
                   ("bic", "BIC"), ("delta_bic", "dBIC"),
                   ("log_evidence_laplace", "ln Z (Laplace)")]
        if any(row.log_evidence_grid is not None for row in comparison.rows):
            columns.append(("log_evidence_grid", "ln Z (grid)"))
        rows = []
        for i, row in enumerate(comparison.rows):
            cells = [row.candidate, row.model or "\u2014"]
            for key, _ in columns:
                cells.append(cell(getattr(row, key), "parameterisation_comparison", "rows", i,
                                  key, source=source, decimals=CRITERION_DECIMALS)
                             if key in row.recorded else "\u2014")
            cells.append("chosen" if row.chosen else (row.error or row.evidence_note or ""))
            rows.append(cells)
        blocks.append(Table(["candidate", "model"] + [label for _, label in columns] + [""],
                            rows, name="parameterisations",
                            caption="The least-squares comparison of the parameterisations "
                                    "(monofit.inference.param_choice); ln L, AIC, BIC and ln Z "
                                    "to 0.1 (a difference of 2 in BIC decides)."))
    return blocks


#: The sampler table's rows, in this order, where the record has them.
_SAMPLER_KEYS = ("converged", "n_walkers", "n_steps", "n_burn", "thin", "n_samples",
                 "acceptance_fraction", "max_steps", "tau_factor", "tau_rtol", "check_every",
                 "resumed_from_step", "n_likelihood_calls", "n_solver_failures")
#: The least-squares table's rows, in this order, where the record has them.
_LSQ_KEYS = ("log_likelihood", "success", "n_starts", "n_agreeing", "n_calls")


def _diagnostic_blocks(record: FitRecord) -> list:
    """How the posterior was computed, its convergence, the sampler and the least squares."""
    source = RESULT_SOURCE
    chain = record.chain
    blocks = []
    blocks.append(Heading("Diagnostics"))
    if chain.method is not None:
        # how the posterior was computed (grid or emcee) and why, as result.json says
        blocks.append(Paragraph(f"Posterior: {chain.method} "
                                f"({chain.method_reason or 'no reason given'})."))
    blocks.append(Paragraph(f"Sampler: {chain.message}; moves: {chain.moves}."))
    blocks.append(Table(
        ["parameter", "autocorrelation time (steps)", "ESS (bulk)", "split R-hat"],
        [[name, cell(chain.autocorr_time[name], "diagnostics", "autocorr_time", name,
                     source=source, digits=3),
          cell(chain.ess[name], "diagnostics", "ess", name, source=source, decimals=0),
          cell(chain.r_hat[name], "diagnostics", "r_hat", name, source=source,
               decimals=R_HAT_DECIMALS)]
         for name in chain.names], name="convergence"))
    blocks.append(Table(["sampler", "value"],
                        [[key, cell(chain.sampler[key], "diagnostics", key, source=source,
                                    digits=PROBABILITY_DIGITS
                                    if key == "acceptance_fraction" else None)]
                         for key in _SAMPLER_KEYS if key in chain.sampler], name="sampler"))
    least = record.least_squares
    blocks.append(Table(["least squares", "value"],
                        [[key, cell(getattr(least, key), "least_squares", key, source=source,
                                    decimals=CRITERION_DECIMALS)]
                         for key in _LSQ_KEYS if getattr(least, key) is not None],
                        name="least_squares", caption=f"Least squares: {least.message}"))
    blocks.append(Preformatted(least.fit_report))
    return blocks


def _provenance_blocks(record: FitRecord) -> list:
    """Timings, versions and seed."""
    source = RESULT_SOURCE
    blocks = []
    blocks.append(Heading("Timings, versions and seed"))
    timing = record.timing

    def seconds(key, value):
        return cell(value, "timing_s", key, source=source, digits=TIME_DIGITS)

    rows = [[_TIMING_NAMES.get(key, key), seconds(key, value)] for key, value in timing.stages]
    if timing.total is not None:
        rows.append(["total (wall clock of the whole fit)", seconds("total", timing.total)])
    blocks.append(Table(["timing", "seconds"], rows, name="timing", caption=(
        "The stages of the fit. The least squares (lsq) is the chosen parameterisation's, "
        "one of the fits the parameterisation comparison makes, so it is part of that "
        "stage, not added to it; posterior: sampling (resumed steps excluded). The total "
        "is the comparison plus the posterior plus what neither holds (reading and "
        "checking the inputs, the model choice, building the result).")))
    if timing.calls:
        blocks.append(Table(["one call", "seconds"],
                            [[_TIMING_NAMES.get(key, key), seconds(key, value)]
                             for key, value in timing.calls.items()],
                            name="call_timing", caption=(
            "Single-call times, not parts of the total: forward_call, one likelihood call "
            "of one parameter set; likelihood_batch_call, of half the walkers.")))
    blocks.append(Table(["", "value"],
                        [["seed", cell(record.seed, "seed", source=source)]]
                        + [[package.name, cell(package.version, "versions", package.name,
                                                source=source)]
                           for package in record.versions],
                        name="versions"))
    return blocks


#: The names the timing tables give the keys of result.json ``timing_s``
#: (:class:`~monofit.formats.record.Timing`).
_TIMING_NAMES = {"parameterisation_comparison": "parameterisation comparison",
                 "lsq": "of which: least squares (lsq) of the chosen parameterisation",
                 "posterior": "posterior",
                 "forward_call": "forward_call", "likelihood_batch_call": "likelihood_batch_call"}


def _unit_text(unit: str) -> str:
    """A unit of the parameter table as a page shows it: powers as superscripts (J/m²),
    ``1`` for a dimensionless parameter."""
    return (unit or "1").replace("^2", "\u00b2").replace("^3", "\u00b3")


def _leaky_table(document: dict) -> Table:
    """The peaks above the shear line c_T k, each with its one status (:func:`peak_status`)
    and the measured and the model's line widths (read from :data:`LEAKY_PEAKS_FILE`)."""
    def cell(i, key, **rounding):
        return number(document, "peaks", i, key, source=LEAKY_PEAKS_FILE, **rounding)

    rows = []
    for i, peak in enumerate(document["peaks"]):
        fwhm_rounding = ({"uncertainty": peak["fwhm_sigma_Hz"]} if peak["fwhm_sigma_Hz"]
                         else {"digits": 3})
        rows.append([cell(i, "row"), cell(i, "k_rad_per_m", digits=6),
                     cell(i, "f_Hz", **({"uncertainty": peak["sigma_Hz"]} if peak["sigma_Hz"]
                                        else {"digits": 6})),
                     peak.get("status", "\u2014"),
                     cell(i, "fwhm_Hz", **fwhm_rounding), cell(i, "model_fwhm_Hz", digits=3)])
    counts = {name: sum(peak.get("status") == name for peak in document["peaks"])
              for name in (LEAKY_BRANCH, BOUND_BRANCH, OUTLIER, BULK_LINE)}
    bulk = (f"{counts[BULK_LINE]} bulk-wave lines (at c_T k or c_L k, the half-space's "
            "arrivals; their width is the record's, so no model FWHM), "
            if counts[BULK_LINE] else "")
    return Table(
        ["data row", "k (rad/m)", "f (Hz)", "status", "measured FWHM (Hz)",
         "model FWHM 2 Im f (Hz)"],
        rows, name="leaky",
        caption=(f"Peaks above the shear line: {len(rows)} peaks lie above c_T k, where the "
                 "modes radiate into the substrate. Each has one status, the likelihood's "
                 f"assignment at the posterior median: {counts[LEAKY_BRANCH]} on a leaky "
                 "branch (purple bands in the dispersion figure: Re f \u00b1 Im f), "
                 f"{counts[BOUND_BRANCH]} on a bound branch (model FWHM 0 on loss-free "
                 f"contacts), {bulk}{counts[OUTLIER]} outliers (flagged above: no branch explains "
                 "them, so no model FWHM). Frequencies rounded by their sigma, measured "
                 "widths by theirs; model FWHM of each peak's most probable branch."))


#: The command a page says made it, unless told otherwise.
REPORT_COMMAND = "monofit report"
#: The vector copy written beside each PNG of a page (and linked under the figure).
PAGE_VECTOR_FORMAT = "svg"


def with_vector_links(blocks: list, figures, vector: str) -> list:
    """`blocks` with, after each figure whose path is in `figures` (names, or a mapping by
    name), a line linking its vector copy (the same path, suffix `vector`)."""
    out = []
    for block in blocks:
        out.append(block)
        if isinstance(block, Figure) and block.path in figures:
            copy = str(Path(block.path).with_suffix(f".{vector}"))
            out.append(Paragraph((f"Vector graphics ({vector.upper()}): ",
                                  Link(copy, copy), ".")))
    return out


def write_scene_report(job: SceneJob, *, command: str = REPORT_COMMAND,
                       dpi: int = FIGURE_DPI, vector: str | None = PAGE_VECTOR_FORMAT) -> dict:
    """Write ``job.out_dir``'s page (HTML, Markdown, figures) from the fit in ``job.fit_dir``
    (read as a :class:`~monofit.formats.record.FitRecord`); returns its result.json.
    `command`: the command the page says made it; `dpi`: the PNGs' resolution; `vector`:
    the format of the vector copy beside each PNG (``svg``, ``pdf``; None for none)."""
    record = load_record(job.fit_dir)
    figures, blocks, documents = scene_page(job, record)
    if vector is not None:
        linked = set(figures)
        corner = job.fit_dir / CORNER_FILE
        if corner.with_suffix(f".{vector}").is_file():  # the fit's corner plot has its copy
            linked.add(f"{FIT_DIR}/{CORNER_FILE}")
        blocks = with_vector_links(blocks, linked, vector)
    blocks.append(Paragraph(("Made by ", Code(command), ".")))
    for name, figure in figures.items():
        write_figure(figure, _target(job.out_dir, name, job), dpi=dpi,
                     formats=("png", vector) if vector else None)
    for name, document in documents.items():
        write_json(_target(job.out_dir, name, job), document)
    for name in (TRACE_FIGURE, TRACE_FILE):  # a trace panel the page no longer shows
        if name not in figures and name not in documents:
            _target(job.out_dir, name, job).unlink(missing_ok=True)
    title = f"monofit report: {job.name}"
    write_text(_target(job.out_dir, PAGE_HTML, job), to_html(title, blocks))
    write_text(_target(job.out_dir, PAGE_MARKDOWN, job), to_markdown(title, blocks))
    return record.document

