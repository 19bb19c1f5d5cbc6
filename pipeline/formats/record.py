"""The fit record: ``result.json`` as typed, frozen dataclasses, and the fit folder's layout.

A fit folder holds :data:`RESULT_FILE` (the record), :data:`CHAIN_FILE` (the posterior
chain in emcee's HDF5 layout, group :data:`CHAIN_GROUP`), :data:`CORNER_FILE` and its vector
copy :data:`CORNER_VECTOR_FILE`; a report's fit of a scene with films adds
:data:`BARE_FIT_FILE` (the same peaks on the bare half-space, read by :func:`load_record` as
a record whose :attr:`FitRecord.film_bias` compares the two).
:class:`FitRecord` reads every ``result.json`` written so far: the keys this module adds
(``verdict``, ``held_fixed``) are derived from the older keys where a file lacks them, so a
record from before them still loads (with the goodness of fit "not computed" and the held
values taken from the scene file when it is at hand).

Only the standard library is imported here, so that ``monofit show`` answers without the
numerical stack.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, fields
from pathlib import Path

from ..errors import InputError

__all__ = [
    "BARE_FIT_FILE",
    "BiasShift",
    "CHAIN_FILE",
    "CHAIN_GROUP",
    "COMPARISON_CRITERIA",
    "CORNER_FILE",
    "CORNER_VECTOR_FILE",
    "ChainSummary",
    "ComparisonRow",
    "FLAGGED_FAILURE_FRACTION",
    "FilmBias",
    "FitRecord",
    "FlaggedPeak",
    "GOODNESS_P_LIMIT",
    "GoodnessOfFit",
    "INPUTS_FILE",
    "LeastSquaresSummary",
    "NUISANCE_PARAMETERS",
    "PackageVersion",
    "ParameterEstimate",
    "ParameterisationComparison",
    "REPORT_FIT_FOLDER",
    "RESULT_FILE",
    "STATUSES",
    "TIMING_STAGES",
    "Timing",
    "Verdict",
    "held_fixed_values",
    "load_record",
    "log_text",
]

#: The fit folder's files.
RESULT_FILE = "result.json"
CHAIN_FILE = "chain.h5"
CORNER_FILE = "corner.png"
#: The corner plot's vector copy beside the PNG (the same figure, for a paper).
CORNER_VECTOR_FILE = "corner.svg"
#: Written by ``monofit report`` beside a fit: the files and digests the fit was made from.
INPUTS_FILE = "inputs.json"
#: Written by ``monofit report`` beside the fit of a scene with films: the same peaks fitted
#: on the bare half-space (a ``result.json`` document with ``film_bias`` added).
BARE_FIT_FILE = "without-layers.json"
#: The fit's folder inside a report's scene folder (``reports/<scene>/fit``).
REPORT_FIT_FOLDER = "fit"
#: The HDF5 group of the chain (``emcee.backends.HDFBackend(path, name=CHAIN_GROUP)``):
#: ``chain`` (steps, walkers, free parameters in the sampling space) and ``log_prob``.
CHAIN_GROUP = "mcmc"
#: A fit that flags more than this fraction of its peaks (no branch explains them) fails.
FLAGGED_FAILURE_FRACTION = 0.5
#: A fit whose goodness-of-fit p value lies below this (chi^2 too large for its degrees of
#: freedom) or above one minus it (too small: the stated sigmas too large) is doubtful.
GOODNESS_P_LIMIT = 1e-3

#: Free parameters that describe the data's noise, not the sample: the verdict's
#: "constrained" counts the others (all of them when only these are free).
NUISANCE_PARAMETERS = ("jitter_Hz", "outlier_fraction", "bulk_line_fraction")
#: Verdict statuses, best first: ``failed`` exits the command line with status 1.
STATUSES = ("ok", "doubtful", "failed")


def log_text(value: float | None) -> str:
    """A log likelihood or log evidence for a console line: two decimals, or "not
    computed" for None and "-inf" where no parameter set explains the data."""
    if value is None:
        return "not computed"
    value = float(value)
    if math.isnan(value):
        return "not computed"
    if math.isinf(value):
        return "-inf" if value < 0 else "inf"
    return f"{value:.2f}"


def _number(value) -> float | None:
    """A JSON number as float, None for null (a value the fit could not determine)."""
    return None if value is None else float(value)


@dataclass(frozen=True)
class ParameterEstimate:
    """One parameter's estimate (``result.json`` ``parameters.<name>``), in its unit.

    Attributes
    ----------
    name, unit : str
    median, q02_5, q16, q84, q97_5 : float
        Posterior median and quantiles.
    lsq : float
        Least-squares optimum.
    lsq_stderr, truth, prior_width_ratio : float or None
    prior : str or None
        The prior in one line (None for a derived parameter).
    constrained : bool
        The data narrow it: the posterior's 68 % width below half the prior's.
    derived : bool
        A function of the free parameters (the stiffnesses of the adhesion parameterisation).
    """

    name: str
    unit: str
    median: float
    q02_5: float
    q16: float
    q84: float
    q97_5: float
    lsq: float | None = None
    lsq_stderr: float | None = None
    truth: float | None = None
    prior: str | None = None
    prior_width_ratio: float | None = None
    constrained: bool = True
    derived: bool = False

    @property
    def sd(self) -> float:
        """Posterior standard deviation as half the central 68 % width, (q84 - q16) / 2."""
        return 0.5 * (self.q84 - self.q16)

    def value(self, key: str):
        """The entry under its ``result.json`` key (``"q02.5"``, ``"median"``, ``"lsq"``,
        ...; also ``"sd"``): the attribute of that name, the dot of a quantile's key
        written as an underscore."""
        attribute = key.replace(".", "_")
        if attribute not in _ESTIMATE_VIEWS:
            raise KeyError(f"{key!r} is no entry of a parameter estimate (the entries are "
                           f"{', '.join(sorted(_ESTIMATE_VIEWS))})")
        return getattr(self, attribute)

    @classmethod
    def from_json(cls, name: str, entry: dict) -> ParameterEstimate:
        try:
            return cls(
                name=name, unit=str(entry.get("unit", "")),
                median=float(entry["median"]), q02_5=float(entry["q02.5"]),
                q16=float(entry["q16"]), q84=float(entry["q84"]),
                q97_5=float(entry["q97.5"]), lsq=_number(entry.get("lsq")),
                lsq_stderr=_number(entry.get("lsq_stderr")),
                truth=_number(entry.get("truth")), prior=entry.get("prior"),
                prior_width_ratio=_number(entry.get("prior_width_ratio")),
                constrained=bool(entry.get("constrained", True)),
                derived=bool(entry.get("derived", False)),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(f"parameters.{name}: {exc!r} is not a parameter estimate "
                             "(median, q02.5, q16, q84, q97.5)") from exc


#: The attributes :meth:`ParameterEstimate.value` answers by key.
_ESTIMATE_VIEWS = frozenset(
    {f.name for f in fields(ParameterEstimate) if f.name != "name"} | {"sd"})


@dataclass(frozen=True)
class GoodnessOfFit:
    """chi^2 of the explained peaks at the least-squares optimum against its expectation.

    Each explained peak (outlier probability at most 1/2) adds z^2 = ((f - f_b) / s)^2 on
    its most probable branch b (and the same of its width where the peaks carry
    ``fwhm_Hz``); with n terms and p free parameters chi^2 follows the chi^2 law of
    n - p degrees of freedom, mean n - p and standard deviation sqrt(2 (n - p)), when the
    model is right and the stated sigmas are the noise.

    Attributes
    ----------
    chi2 : float
    n_terms, dof : int
    p_value : float or None
        P(chi^2_dof >= chi2); None without degrees of freedom.
    informative : bool
        False where the noise width is itself fitted (``jitter_Hz``): chi^2 is then near
        its expectation by construction and says nothing.
    """

    chi2: float
    n_terms: int
    dof: int
    p_value: float | None
    informative: bool = True

    @property
    def expected(self) -> float:
        return float(self.dof)

    @property
    def expected_sd(self) -> float:
        return math.sqrt(2.0 * self.dof) if self.dof > 0 else 0.0

    def describe(self) -> str:
        """One line: chi^2 against its expectation, with the p value."""
        if self.dof <= 0:
            return (f"chi^2 = {self.chi2:.1f} over {self.n_terms} terms and no degree of "
                    "freedom: not tested")
        text = (f"chi^2 = {self.chi2:.1f} for {self.dof} degrees of freedom (expected "
                f"{self.expected:.0f} +- {self.expected_sd:.1f}, p = {self.p_value:.2g})")
        if not self.informative:
            text += "; the noise width is fitted (jitter_Hz), so chi^2 tests nothing"
        return text

    def to_json(self) -> dict:
        return {"chi2": self.chi2, "n_terms": self.n_terms, "dof": self.dof,
                "expected": self.expected, "expected_sd": self.expected_sd,
                "p_value": self.p_value, "informative": self.informative,
                "description": self.describe()}

    @classmethod
    def from_json(cls, entry: dict | None) -> GoodnessOfFit | None:
        if entry is None:
            return None
        return cls(chi2=float(entry["chi2"]), n_terms=int(entry["n_terms"]),
                   dof=int(entry["dof"]), p_value=_number(entry.get("p_value")),
                   informative=bool(entry.get("informative", True)))


@dataclass(frozen=True)
class Verdict:
    """Whether a fit answers: peaks explained and flagged, parameters constrained,
    goodness of fit.

    ``status`` is ``failed`` when no free parameter is constrained or more than
    :data:`FLAGGED_FAILURE_FRACTION` of the peaks are flagged (the command line exits 1);
    ``doubtful`` when some free parameter is unconstrained, some peak is flagged beyond a
    quarter of them, or chi^2 lies outside its central 1 - 2 x 1e-3; else ``ok``.
    ``problems`` say why it failed, ``warnings`` why it is doubtful.
    """

    status: str
    n_peaks: int
    n_flagged: int
    constrained: tuple[str, ...]
    unconstrained: tuple[str, ...]
    goodness: GoodnessOfFit | None = None
    problems: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        """False for a failed fit (one that says nothing about its parameters)."""
        return self.status != "failed"

    @property
    def n_explained(self) -> int:
        return self.n_peaks - self.n_flagged

    @property
    def message(self) -> str:
        """The verdict in one line."""
        head = (f"{self.n_explained} of {self.n_peaks} peaks explained, {self.n_flagged} "
                f"flagged; constrained: {', '.join(self.constrained) or 'none'}")
        head += "; " + ("goodness of fit not computed" if self.goodness is None
                        else self.goodness.describe())
        notes = self.problems if self.status == "failed" else self.warnings
        return f"{self.status}: {head}" + "".join(f"; {note}" for note in notes)

    @classmethod
    def judge(cls, n_peaks: int, n_flagged: int, constrained, unconstrained,
              goodness: GoodnessOfFit | None = None) -> Verdict:
        """The verdict of these counts (class docstring)."""
        constrained, unconstrained = tuple(constrained), tuple(unconstrained)
        problems, warnings = [], []
        if not constrained:
            problems.append(
                "the data constrain none of the free parameters (each posterior is as "
                "wide as its prior): check the scene's units and the peaks' columns")
        if n_peaks and n_flagged > FLAGGED_FAILURE_FRACTION * n_peaks:
            problems.append(
                f"no branch explains {n_flagged} of the {n_peaks} peaks: the model does not "
                "describe these peaks (a unit typed wrong in the scene or the peaks file?)")
        if unconstrained and constrained:
            warnings.append(f"the data do not constrain {', '.join(unconstrained)}")
        if n_flagged and 4 * n_flagged > n_peaks and not problems:
            warnings.append("more than a quarter of the peaks flagged")
        if goodness is not None and goodness.informative and goodness.p_value is not None:
            if goodness.p_value < GOODNESS_P_LIMIT:
                warnings.append("chi^2 far above its expectation: the model misses the "
                                "explained peaks by more than their sigmas")
            elif goodness.p_value > 1.0 - GOODNESS_P_LIMIT:
                warnings.append("chi^2 far below its expectation: the stated sigmas are "
                                "larger than the scatter")
        status = "failed" if problems else "doubtful" if warnings else "ok"
        return cls(status=status, n_peaks=int(n_peaks), n_flagged=int(n_flagged),
                   constrained=constrained, unconstrained=unconstrained, goodness=goodness,
                   problems=tuple(problems), warnings=tuple(warnings))

    def to_json(self) -> dict:
        return {
            "status": self.status, "message": self.message, "n_peaks": self.n_peaks,
            "n_explained": self.n_explained, "n_flagged": self.n_flagged,
            "constrained": list(self.constrained), "unconstrained": list(self.unconstrained),
            "goodness_of_fit": None if self.goodness is None else self.goodness.to_json(),
            "problems": list(self.problems), "warnings": list(self.warnings),
        }

    @classmethod
    def from_json(cls, entry: dict) -> Verdict:
        return cls(status=str(entry["status"]), n_peaks=int(entry["n_peaks"]),
                   n_flagged=int(entry["n_flagged"]),
                   constrained=tuple(entry["constrained"]),
                   unconstrained=tuple(entry["unconstrained"]),
                   goodness=GoodnessOfFit.from_json(entry.get("goodness_of_fit")),
                   problems=tuple(entry.get("problems", ())),
                   warnings=tuple(entry.get("warnings", ())))

    @classmethod
    def of_document(cls, document: dict) -> Verdict:
        """The verdict a ``result.json`` carries, or the one its older keys imply (the
        flagged peaks and the constrained parameters; goodness of fit not computed)."""
        if document.get("verdict") is not None:
            return cls.from_json(document["verdict"])
        parameters = document.get("parameters", {})
        free = [name for name, entry in parameters.items() if not entry.get("derived")]
        free = [name for name in free if name not in NUISANCE_PARAMETERS] or free
        peaks = document.get("peaks", {})
        return cls.judge(
            int(peaks.get("n_peaks", 0)), len(peaks.get("flagged", ())),
            [name for name in free if parameters[name].get("constrained", True)],
            [name for name in free if not parameters[name].get("constrained", True)])


@dataclass(frozen=True)
class ChainSummary:
    """How the posterior was computed and summarised (``result.json`` ``diagnostics``).

    Attributes
    ----------
    names : tuple of str
        The free parameters of the chain, in its column order (the keys of
        ``autocorr_time``).
    n_steps, n_burn, thin, n_samples : int
        Steps stored, discarded as burn-in, the thinning, and the samples kept:
        ``chain[n_burn::thin]`` over every walker.
    converged : bool
    message : str
    method, method_reason : str or None
        ``grid`` or ``emcee``, and why.
    autocorr_time, ess, r_hat : dict of str to float
    """

    names: tuple[str, ...]
    n_steps: int
    n_burn: int
    thin: int
    n_samples: int
    converged: bool
    message: str
    method: str | None = None
    method_reason: str | None = None
    autocorr_time: dict = field(default_factory=dict)
    ess: dict = field(default_factory=dict)
    r_hat: dict = field(default_factory=dict)
    moves: str = ""
    #: The sampler's settings and counts, in the file's order (``n_walkers``,
    #: ``acceptance_fraction``, ``max_steps``, ...): every number of ``diagnostics``.
    sampler: dict = field(default_factory=dict)

    @classmethod
    def from_json(cls, entry: dict) -> ChainSummary:
        sampler = {key: value for key, value in entry.items()
                   if isinstance(value, (bool, int, float)) or value is None}
        return cls(moves=str(entry.get("moves", "")), sampler=sampler,
                   names=tuple(entry["autocorr_time"]), n_steps=int(entry["n_steps"]),
                   n_burn=int(entry["n_burn"]), thin=int(entry["thin"]),
                   n_samples=int(entry["n_samples"]), converged=bool(entry["converged"]),
                   message=str(entry.get("message", "")), method=entry.get("method"),
                   method_reason=entry.get("method_reason"),
                   autocorr_time=dict(entry["autocorr_time"]), ess=dict(entry.get("ess", {})),
                   r_hat=dict(entry.get("r_hat", {})))


@dataclass(frozen=True)
class FlaggedPeak:
    """A peak no branch explains (``result.json`` ``peaks.flagged``): its 1-based data row,
    k (rad/m), f (Hz) and posterior outlier probability."""

    row: int
    k_rad_per_m: float
    f_Hz: float
    outlier_probability: float

    @property
    def index(self) -> int:
        """The 0-based index of the peak."""
        return self.row - 1

    @classmethod
    def from_json(cls, entry: dict) -> FlaggedPeak:
        return cls(row=int(entry["row"]), k_rad_per_m=float(entry["k_rad_per_m"]),
                   f_Hz=float(entry["f_Hz"]),
                   outlier_probability=float(entry["outlier_probability"]))

def _integer(value) -> int | None:
    """A JSON integer as int, None for null or absent."""
    return None if value is None else int(value)


@dataclass(frozen=True)
class LeastSquaresSummary:
    """The least-squares optimum (``result.json`` ``least_squares``).

    Attributes
    ----------
    log_likelihood : float or None
        ln L at the optimum.
    success : bool or None
        Whether the optimiser reported convergence.
    n_starts, n_agreeing, n_calls : int or None
        Starts made, starts that reached the optimum, likelihood calls.
    message, fit_report : str
        The optimiser's message and lmfit's report.
    refined_from : dict or None
        Where the search's optimum was left for a better one (``start``,
        ``start_log_likelihood``, ``search_log_likelihood``:
        :func:`monofit.inference.verdict.best_least_squares`); None when it was kept.

    None marks a key the file does not carry.
    """

    log_likelihood: float | None = None
    success: bool | None = None
    n_starts: int | None = None
    n_agreeing: int | None = None
    n_calls: int | None = None
    message: str = ""
    fit_report: str = ""
    refined_from: dict | None = None

    @classmethod
    def from_json(cls, entry: dict | None) -> LeastSquaresSummary:
        entry = entry or {}
        success = entry.get("success")
        return cls(log_likelihood=_number(entry.get("log_likelihood")),
                   success=None if success is None else bool(success),
                   n_starts=_integer(entry.get("n_starts")),
                   n_agreeing=_integer(entry.get("n_agreeing")),
                   n_calls=_integer(entry.get("n_calls")),
                   message=str(entry.get("message", "")),
                   fit_report=str(entry.get("fit_report", "")),
                   refined_from=entry.get("refined_from"))


#: The stages of a fit in ``result.json`` ``timing_s`` (besides ``total``); its other keys
#: are single-call times.
TIMING_STAGES = ("parameterisation_comparison", "lsq", "posterior")


@dataclass(frozen=True)
class Timing:
    """Wall-clock seconds of a fit (``result.json`` ``timing_s``).

    Attributes
    ----------
    parameterisation_comparison, lsq, posterior : float or None
        The stages (the least squares of the chosen parameterisation is one of the fits
        the comparison makes, so part of that stage); None where the fit did not record it.
    total : float or None
        The whole fit.
    calls : dict of str to float
        Single-call times (``forward_call``, ``likelihood_batch_call``, ...), not parts of
        the total, in the file's order.
    """

    parameterisation_comparison: float | None = None
    lsq: float | None = None
    posterior: float | None = None
    total: float | None = None
    calls: dict = field(default_factory=dict)

    @property
    def stages(self) -> tuple[tuple[str, float], ...]:
        """The recorded stages as (``timing_s`` key, seconds), in :data:`TIMING_STAGES`
        order."""
        return tuple((name, getattr(self, name)) for name in TIMING_STAGES
                     if getattr(self, name) is not None)

    @classmethod
    def from_json(cls, entry: dict | None) -> Timing:
        entry = entry or {}
        return cls(**{name: _number(entry.get(name)) for name in TIMING_STAGES},
                   total=_number(entry.get("total")),
                   calls={name: _number(value) for name, value in entry.items()
                          if name not in TIMING_STAGES and name != "total"})


@dataclass(frozen=True)
class PackageVersion:
    """A package the fit ran with (``result.json`` ``versions.<name>``)."""

    name: str
    version: str

    @classmethod
    def all_from_json(cls, entry: dict | None) -> tuple[PackageVersion, ...]:
        return tuple(cls(name=str(name), version=str(version))
                     for name, version in (entry or {}).items())


#: The criteria of a parameterisation candidate (``parameterisation_comparison.rows[i]``).
COMPARISON_CRITERIA = ("n_free", "log_likelihood", "aic", "bic", "delta_bic",
                       "log_evidence_laplace", "log_evidence_grid")


@dataclass(frozen=True)
class ComparisonRow:
    """One candidate of the parameterisation comparison
    (``result.json`` ``parameterisation_comparison.rows[i]``).

    Attributes
    ----------
    candidate : str
    model : str or None
        The model its least squares solved (None where the candidate failed).
    n_free : int or None
    log_likelihood, aic, bic, delta_bic, log_evidence_laplace, log_evidence_grid : float or None
        None where the row holds null (the candidate failed, or no grid evidence).
    chosen : bool
    error, evidence_note : str or None
        Why the candidate failed; a remark on its evidence.
    recorded : tuple of str
        The criteria (:data:`COMPARISON_CRITERIA`) the row carries, null or not: a file
        written before a criterion existed lacks it.
    """

    candidate: str
    model: str | None = None
    n_free: int | None = None
    log_likelihood: float | None = None
    aic: float | None = None
    bic: float | None = None
    delta_bic: float | None = None
    log_evidence_laplace: float | None = None
    log_evidence_grid: float | None = None
    chosen: bool = False
    error: str | None = None
    evidence_note: str | None = None
    recorded: tuple[str, ...] = ()

    @classmethod
    def from_json(cls, entry: dict) -> ComparisonRow:
        criteria = {name: _number(entry.get(name)) for name in COMPARISON_CRITERIA}
        criteria["n_free"] = _integer(entry.get("n_free"))
        return cls(candidate=str(entry.get("candidate", "")), model=entry.get("model"),
                   chosen=bool(entry.get("chosen", False)), error=entry.get("error"),
                   evidence_note=entry.get("evidence_note"),
                   recorded=tuple(name for name in COMPARISON_CRITERIA if name in entry),
                   **criteria)


@dataclass(frozen=True)
class ParameterisationComparison:
    """The least-squares comparison of parameterisations
    (``result.json`` ``parameterisation_comparison``).

    Attributes
    ----------
    rows : tuple of ComparisonRow
    chosen, decided_by, reason, criterion : str
        The candidate chosen, the criterion that decided, why, and the rule in one line.
    interacting : bool or None
        The interaction the comparison chose (None where it did not say).
    """

    rows: tuple[ComparisonRow, ...] = ()
    chosen: str = ""
    decided_by: str = ""
    reason: str = ""
    criterion: str = ""
    interacting: bool | None = None

    @classmethod
    def from_json(cls, entry: dict) -> ParameterisationComparison:
        interacting = entry.get("interacting")
        return cls(rows=tuple(ComparisonRow.from_json(row) for row in entry.get("rows", ())),
                   chosen=str(entry.get("chosen", "")),
                   decided_by=str(entry.get("decided_by", "")),
                   reason=str(entry.get("reason", "")),
                   criterion=str(entry.get("criterion", "")),
                   interacting=None if interacting is None else bool(interacting))


@dataclass(frozen=True)
class BiasShift:
    """A posterior median against the truth (``film_bias[i].with`` or ``.without``):
    ``shift_sd`` = (median - truth) / spread, the spread being half the central 68 % width
    (None where it is zero); ``covered95``: whether the central 95 % holds the truth."""

    median: float
    spread: float | None
    shift_sd: float | None
    covered95: str

    @classmethod
    def from_json(cls, entry: dict) -> BiasShift:
        return cls(median=float(entry["median"]), spread=_number(entry.get("spread")),
                   shift_sd=_number(entry.get("shift_sd")),
                   covered95=str(entry["covered95"]))


@dataclass(frozen=True)
class FilmBias:
    """One parameter of the fit with and without the substrate's films
    (:data:`BARE_FIT_FILE` ``film_bias[i]``)."""

    name: str
    truth: float
    with_films: BiasShift
    without_films: BiasShift

    @classmethod
    def from_json(cls, entry: dict) -> FilmBias:
        return cls(name=str(entry["name"]), truth=float(entry["truth"]),
                   with_films=BiasShift.from_json(entry["with"]),
                   without_films=BiasShift.from_json(entry["without"]))


@dataclass(frozen=True)
class FitRecord:
    """A fit's ``result.json``, typed.

    Attributes
    ----------
    scene, model, parameterisation : str
    parameters : tuple of ParameterEstimate
        Free parameters first, then derived ones (the file's order).
    fixed : dict of str to float
        Fit parameters held at their values (``outlier_fraction``, ...).
    held_fixed : dict or None
        The scene's properties the fit takes as exact: ``sphere`` and ``substrate``
        (material constants, the sphere's ``diameter_m``), ``monolayer``
        (``area_per_sphere_m2``, ``packing``) and ``films`` (one entry a layer); None where
        the record does not carry them (older files).
    verdict : Verdict
    seed : int or None
    document : dict
        The whole ``result.json`` (every key, also those not typed here).
    """

    scene: str
    model: str
    parameterisation: str | None
    parameters: tuple[ParameterEstimate, ...]
    fixed: dict
    verdict: Verdict
    held_fixed: dict | None = None
    seed: int | None = None
    document: dict = field(default_factory=dict, repr=False)

    def parameter(self, name: str) -> ParameterEstimate:
        for estimate in self.parameters:
            if estimate.name == name:
                return estimate
        raise KeyError(f"no parameter {name!r} in the fit of {self.scene!r} "
                       f"(it has {', '.join(p.name for p in self.parameters)})")

    @property
    def posterior_message(self) -> str:
        """How the posterior ended (``diagnostics.message``)."""
        return str(self.document.get("diagnostics", {}).get("message", "not recorded"))

    @property
    def converged(self) -> bool:
        return bool(self.document.get("diagnostics", {}).get("converged", False))

    @property
    def chain(self) -> ChainSummary:
        """The posterior's diagnostics: the chain's layout, burn-in and thinning."""
        try:
            return ChainSummary.from_json(self.document["diagnostics"])
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(f"{RESULT_FILE} of {self.scene!r}: diagnostics: {exc!r} missing "
                             "or malformed") from exc

    @property
    def flagged(self) -> tuple[FlaggedPeak, ...]:
        """The peaks the fit flags as outliers, in row order."""
        return tuple(FlaggedPeak.from_json(entry)
                     for entry in self.document.get("peaks", {}).get("flagged", ()))

    @property
    def interacting(self) -> bool | None:
        """The interaction a comparison of parameterisations chose
        (``parameterisation_comparison.interacting``); None where no comparison chose it."""
        comparison = self.document.get("parameterisation_comparison")
        if isinstance(comparison, dict) and "interacting" in comparison:
            return bool(comparison["interacting"])
        return None

    @property
    def n_peaks(self) -> int:
        """Peaks of the fitted file."""
        return int(self.document.get("peaks", {}).get("n_peaks", self.verdict.n_peaks))

    @property
    def peaks_file(self) -> str | None:
        """The fitted peaks file as the record names it (``peaks.file``); None where the
        peaks came from memory."""
        return self.document.get("peaks", {}).get("file")

    @property
    def n_labelled(self) -> int:
        """Peaks of the fitted file that carry a branch label."""
        return int(self.document.get("peaks", {}).get("n_labelled", 0))

    @property
    def model_choice(self) -> str:
        """Why this model (one sentence of the model choice)."""
        return str(self.document.get("model_choice", ""))

    @property
    def comparison(self) -> ParameterisationComparison | None:
        """The comparison of parameterisations (``parameterisation_comparison``), None
        where none ran."""
        comparison = self.document.get("parameterisation_comparison")
        return (ParameterisationComparison.from_json(comparison)
                if isinstance(comparison, dict) else None)

    @property
    def least_squares(self) -> LeastSquaresSummary:
        """The least-squares optimum (``least_squares``)."""
        return LeastSquaresSummary.from_json(self.document.get("least_squares"))

    @property
    def timing(self) -> Timing:
        """Seconds by stage and single-call times (``timing_s``)."""
        return Timing.from_json(self.document.get("timing_s"))

    @property
    def versions(self) -> tuple[PackageVersion, ...]:
        """Package versions the fit ran with (``versions``), in the file's order."""
        return PackageVersion.all_from_json(self.document.get("versions"))

    @property
    def film_bias(self) -> tuple[FilmBias, ...]:
        """Of a fit without the films (:data:`BARE_FIT_FILE`): each parameter's shift from
        the truth with and without them (``film_bias``); empty in a ``result.json``."""
        return tuple(FilmBias.from_json(entry) for entry in self.document.get("film_bias", ()))

    @property
    def films_in_fit(self) -> bool:
        """False where the model choice dropped the substrate's films from the fit
        (``substrate_layers.in_fit``)."""
        return self.document.get("substrate_layers", {}).get("in_fit") is not False

    def to_json(self) -> dict:
        """The ``result.json`` document, with ``verdict`` and ``held_fixed`` set."""
        document = dict(self.document)
        document["verdict"] = self.verdict.to_json()
        if self.held_fixed is not None:
            document["held_fixed"] = self.held_fixed
        return document

    @classmethod
    def from_json(cls, document: dict, *, held_fixed: dict | None = None,
                  source: str = "result.json") -> FitRecord:
        """The record of a ``result.json`` document (module docstring: older files too);
        `held_fixed` where the document lacks it."""
        try:
            parameters = tuple(ParameterEstimate.from_json(name, entry)
                               for name, entry in document["parameters"].items())
            return cls(scene=str(document["scene"]), model=str(document["model"]),
                       parameterisation=document.get("parameterisation"),
                       parameters=parameters, fixed=dict(document.get("fixed") or {}),
                       verdict=Verdict.of_document(document),
                       held_fixed=document.get("held_fixed", held_fixed),
                       seed=document.get("seed"), document=document)
        except InputError as exc:
            raise InputError(f"{source}: {exc}") from exc
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise InputError(f"{source}: not a fit result ({exc!r} missing or malformed)"
                             ) from exc


def load_record(directory: str | Path) -> FitRecord:
    """Read a fit folder's ``result.json`` (or the file itself, or a report's scene folder
    with its fit in ``fit/``) into a :class:`FitRecord`.

    Where the file does not carry ``held_fixed`` (written before it), the values are taken
    from the scene file named in the folder's ``inputs.json`` when that file is at hand.

    Raises
    ------
    InputError
        No such folder or file, not JSON, or not a fit result.
    """
    path = Path(directory)
    if path.is_dir():
        # a report's scene folder holds its fit in fit/
        nested = path / REPORT_FIT_FOLDER / RESULT_FILE
        path = nested if not (path / RESULT_FILE).is_file() and nested.is_file() \
            else path / RESULT_FILE
    if not path.is_file():
        raise InputError(f"{directory}: no fit result here (expected {path})")
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"{path}: cannot read the fit result: {exc}") from exc
    if not isinstance(document, dict):
        raise InputError(f"{path}: not a fit result (a JSON object is expected)")
    held = None
    if "held_fixed" not in document:
        held = _held_from_inputs(path.parent / INPUTS_FILE)
    return FitRecord.from_json(document, held_fixed=held, source=str(path))


def _held_from_inputs(inputs: Path) -> dict | None:
    """The held-fixed values of the scene an ``inputs.json`` names, if it can be read."""
    try:
        scene_file = json.loads(inputs.read_text(encoding="utf-8"))["scene_file"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    candidates = [Path(scene_file), inputs.parent / scene_file]
    candidates += [parent / scene_file for parent in inputs.resolve().parents]
    for candidate in candidates:
        if candidate.is_file():
            from .scene import load_scene

            try:
                return held_fixed_values(load_scene(candidate).monolayer)
            except InputError:
                return None
    return None


def held_fixed_values(monolayer) -> dict:
    """The properties of a :class:`monofit.models.Monolayer` a fit holds exact (SI units):
    the :attr:`FitRecord.held_fixed` layout."""
    def material(m) -> dict:
        return {"density_kg_m3": float(m.density), "youngs_modulus_Pa": float(m.youngs_modulus),
                "poisson_ratio": float(m.poisson_ratio)}

    return {
        "sphere": {"diameter_m": float(monolayer.diameter), **material(monolayer.sphere)},
        "substrate": material(monolayer.substrate),
        "monolayer": {"area_per_sphere_m2": float(monolayer.area_per_sphere),
                      "packing": str(monolayer.packing)},
        "films": [{"thickness_m": float(layer.thickness), **material(layer.material)}
                  for layer in getattr(monolayer, "layers", ()) if layer.thickness > 0],
    }
