"""The vocabulary of fit parameters: one table of names, LaTeX labels and units, and the
validated ``[fit]`` table of a scene.

Every quantity a fit can report is a row of :data:`PARAMETER_TABLE` (bilby style): the name
is the scene's key (``K_N_N_per_m``, ``work_of_adhesion_J_m2``) and the key of
``result.json``, with a LaTeX label and a unit that plots and reports take from here and
nowhere else. What the parameterisations mean and how priors are built from these settings:
:mod:`monofit.inference.params`.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from ..models.names import MODELS
from .pickling import PicklesReadOnlyFields

__all__ = [
    "MODEL_NAMES",
    "ADHESION_PARAMETERS",
    "FILM_PARAMETERS",
    "FitConfig",
    "MAX_FIT_FILMS",
    "NUISANCE_PARAMETERS",
    "PARAMETERISATIONS",
    "PARAMETERISATION_CHOICES",
    "POSTERIOR_METHODS",
    "PARAMETER_TABLE",
    "PRIOR_KINDS",
    "ParameterConfig",
    "ParameterInfo",
    "PriorConfig",
    "SPREAD_PARAMETERS",
    "STIFFNESS_PARAMETERS",
    "SUBSTRATE_PARAMETERS",
    "contact_parameters",
    "label",
]


@dataclass(frozen=True)
class ParameterInfo:
    """One row of the parameter table.

    Attributes
    ----------
    name : str
        Key in scene files and ``result.json`` (unit in the name).
    latex : str
        LaTeX symbol, math mode included (``"$K_N$"``).
    unit : str
        Unit as plain text (``"N/m"``; ``""`` for a pure number).
    unit_latex : str
        Unit in LaTeX math (``r"\\mathrm{N/m}"``).
    description : str
        One line for reports.
    positive : bool
        The value is positive: sampled and fitted as its logarithm.
    """

    name: str
    latex: str
    unit: str
    unit_latex: str
    description: str
    positive: bool = True

    @property
    def label(self) -> str:
        """Axis label: symbol and unit (``"$K_N$ ($\\mathrm{N/m}$)"``)."""
        return f"{self.latex} (${self.unit_latex}$)" if self.unit else self.latex


#: Films (``[[substrate.layers]]``, top first) whose thickness and speeds can be fit
#: parameters (``[fit.film_N_...]``, N = 1 the top film).
MAX_FIT_FILMS = 4


def _film_rows() -> tuple[ParameterInfo, ...]:
    """The rows of each film's nuisance parameters: thickness, longitudinal and shear speed."""
    rows = []
    for n in range(1, MAX_FIT_FILMS + 1):
        rows += [
            ParameterInfo(f"film_{n}_thickness_m", f"$h_{n}$", "m", r"\mathrm{m}",
                          f"thickness of film {n} (top first)"),
            ParameterInfo(f"film_{n}_c_L_m_per_s", f"$c_{{L,{n}}}$", "m/s", r"\mathrm{m/s}",
                          f"longitudinal wave speed of film {n}"),
            ParameterInfo(f"film_{n}_c_T_m_per_s", f"$c_{{T,{n}}}$", "m/s", r"\mathrm{m/s}",
                          f"shear wave speed of film {n}"),
        ]
    return tuple(rows)


#: name -> (LaTeX label, unit, description): the one table plots and reports use.
PARAMETER_TABLE: Mapping[str, ParameterInfo] = MappingProxyType({
    info.name: info
    for info in (
        ParameterInfo("K_N_N_per_m", "$K_N$", "N/m", r"\mathrm{N/m}",
                      "sphere-substrate normal contact stiffness"),
        ParameterInfo("K_S_N_per_m", "$K_S$", "N/m", r"\mathrm{N/m}",
                      "sphere-substrate shear contact stiffness"),
        ParameterInfo("G_N_N_per_m", "$G_N$", "N/m", r"\mathrm{N/m}",
                      "sphere-sphere normal contact stiffness"),
        ParameterInfo("G_S_N_per_m", "$G_S$", "N/m", r"\mathrm{N/m}",
                      "sphere-sphere shear contact stiffness"),
        # DMT-equivalent: the work of adhesion whose DMT/Mindlin springs are the fitted ones
        # (a measured spring is a contact radius; other loads, roughness or a non-DMT
        # contact give the same springs at another w).
        ParameterInfo("work_of_adhesion_J_m2", r"$w_\mathrm{DMT}$", "J/m^2", r"\mathrm{J/m^2}",
                      "sphere-substrate work of adhesion, DMT-equivalent"),
        ParameterInfo("sphere_work_of_adhesion_J_m2", r"$w_\mathrm{ss,DMT}$", "J/m^2",
                      r"\mathrm{J/m^2}", "sphere-sphere work of adhesion, DMT-equivalent"),
        ParameterInfo("stiffness_spread", r"$s_K$", "", "",
                      "standard deviation of ln K among the sphere-substrate contacts"),
        ParameterInfo("substrate_c_L_m_per_s", "$c_L$", "m/s", r"\mathrm{m/s}",
                      "longitudinal wave speed of the substrate half-space"),
        ParameterInfo("substrate_c_T_m_per_s", "$c_T$", "m/s", r"\mathrm{m/s}",
                      "shear wave speed of the substrate half-space"),
        ParameterInfo("jitter_Hz", "$s$", "Hz", r"\mathrm{Hz}",
                      "extra frequency scatter, added in quadrature to sigma_Hz"),
        ParameterInfo("outlier_fraction", r"$\epsilon$", "", "",
                      "prior probability that a peak lies on no branch", positive=False),
        ParameterInfo("bulk_line_fraction", r"$\lambda$", "", "",
                      "prior probability that a peak is a bulk-wave line (c_T k, c_L k)",
                      positive=False),
        *_film_rows(),
    )
})

STIFFNESS_PARAMETERS = ("K_N_N_per_m", "K_S_N_per_m", "G_N_N_per_m", "G_S_N_per_m")
ADHESION_PARAMETERS = ("work_of_adhesion_J_m2", "sphere_work_of_adhesion_J_m2")
NUISANCE_PARAMETERS = ("jitter_Hz", "outlier_fraction", "bulk_line_fraction")
#: Parameters of a disordered monolayer (isolated spheres; :mod:`monofit.inference.params`).
SPREAD_PARAMETERS = ("stiffness_spread",)
#: The substrate half-space's wave speeds as nuisance parameters (a ``[fit.NAME]`` table
#: frees one; :mod:`monofit.inference.params`).
SUBSTRATE_PARAMETERS = ("substrate_c_L_m_per_s", "substrate_c_T_m_per_s")
#: Each film's thickness and wave speeds as nuisance parameters (a ``[fit.NAME]`` table frees
#: one; :mod:`monofit.inference.params`), films 1 to MAX_FIT_FILMS, top first.
FILM_PARAMETERS = tuple(row.name for row in _film_rows())
PARAMETERISATIONS = ("stiffness", "adhesion", "single-adhesion")
#: Names a scene's ``[model] name`` (and ``monofit --model``) may take. ``auto`` is not a
#: model: it asks the pipeline to choose one.
MODEL_NAMES = ("auto", *MODELS)
#: How the posterior is computed (``monofit.fit(posterior=...)``, ``monofit fit
#: --posterior``): ``auto`` takes the grid for one or two free parameters, else importance
#: sampling from the Laplace proposal, falling back to emcee when its weights say it is poor.
POSTERIOR_METHODS = ("auto", "grid", "importance", "emcee")
#: What ``[fit] parameterisation`` may say: a parameterisation, or ``auto`` (compare them).
PARAMETERISATION_CHOICES = ("auto", *PARAMETERISATIONS)
PRIOR_KINDS = ("uniform", "log-uniform", "normal", "log-normal")


def label(name: str) -> str:
    """Axis label of a parameter of :data:`PARAMETER_TABLE` (symbol and unit)."""
    return PARAMETER_TABLE[name].label


# --------------------------------------------------------------------------- scene config


@dataclass(frozen=True)
class PriorConfig:
    """A prior as a scene gives it (``prior = "log-uniform"`` or an inline table).

    Attributes
    ----------
    kind : str
        One of :data:`PRIOR_KINDS`.
    loc, scale : float or None
        ``normal``: mean and standard deviation (the parameter's unit); ``log-normal``:
        median (the parameter's unit) and standard deviation of its natural logarithm.
        None for the uniform kinds.
    """

    kind: str
    loc: float | None = None
    scale: float | None = None


@dataclass(frozen=True)
class ParameterConfig:
    """One ``[fit.NAME]`` table: what a scene says about one parameter.

    Attributes
    ----------
    name : str
    fixed : bool or None
        None: the default (free, except ``outlier_fraction``).
    value : float or None
        Start value of a free parameter, or the value a fixed one is held at; None: the
        scene's ``[contact]`` value (or the default of a nuisance parameter).
    min, max : float or None
        Bounds of a free parameter (its unit); None: the default.
    prior : PriorConfig or None
        None: log-uniform (uniform for ``outlier_fraction``).
    """

    name: str
    fixed: bool | None = None
    value: float | None = None
    min: float | None = None
    max: float | None = None
    prior: PriorConfig | None = None


@dataclass(frozen=True)
class FitConfig(PicklesReadOnlyFields):
    """The validated ``[fit]`` table of a scene (all keys optional).

    Attributes
    ----------
    parameterisation : str
        ``"auto"`` (default: compared, :mod:`monofit.inference.param_choice`), ``"stiffness"``,
        ``"adhesion"`` or ``"single-adhesion"``.
    jitter : bool or None
        Fit an extra scatter ``jitter_Hz``; None (``"auto"``, default): when the peaks have
        no ``sigma_Hz``.
    n_walkers : int or None
        emcee walkers; None (the key left out, default): chosen from the dimension at fit
        time (:func:`monofit.inference.posterior.settings_for_dimension`), 32 where a
        fixed number is needed. A given value, 32 included, is kept.
    max_steps : int
        Cap on the posterior chain length (default 20000); a chain stopped by it is
        reported ``converged: false``.
    seed : int or None
        Seed of the fit (least-squares starts and sampler); None: drawn and reported.
    n_starts : int
        Least-squares starts (default 4).
    parameters : Mapping of str to ParameterConfig
        The ``[fit.NAME]`` tables.
    data : str
        Where the peaks come from: ``"measured"``, ``"simulated"`` or ``"auto"`` (default:
        the peaks file's ``# origin:`` line; without one, simulated when the file names its
        true parameters, ``# truth:`` lines, else measured). Measured peaks get the jitter and a
        free outlier fraction by default (:mod:`monofit.inference.params`).
    """

    parameterisation: str = "auto"
    jitter: bool | None = None
    n_walkers: int | None = None
    max_steps: int = 20000
    seed: int | None = None
    n_starts: int = 4
    parameters: Mapping[str, ParameterConfig] = field(
        default_factory=lambda: MappingProxyType({})
    )
    data: str = "auto"


def contact_parameters(parameterisation: str, interacting: bool) -> tuple[str, ...]:
    """The contact parameters a parameterisation frees: the one rule the scene loader, the
    priors and the parameterisation comparison all read.

    ``stiffness``: K_N, K_S (and G_N, G_S between interacting spheres); ``adhesion``: the
    sphere-substrate work of adhesion (and the sphere-sphere one between interacting
    spheres); ``single-adhesion``: one work of adhesion for both contacts; ``auto``: the
    parameters of either a stiffness or an adhesion fit (the comparison picks one).
    """
    stiffness = STIFFNESS_PARAMETERS if interacting else STIFFNESS_PARAMETERS[:2]
    adhesion = ADHESION_PARAMETERS if interacting else ADHESION_PARAMETERS[:1]
    if parameterisation == "stiffness":
        return stiffness
    if parameterisation == "adhesion":
        return adhesion
    if parameterisation == "single-adhesion":
        return ADHESION_PARAMETERS[:1]
    if parameterisation == "auto":
        return (*stiffness, *adhesion)
    raise ValueError(f"unknown parameterisation {parameterisation!r} (one of "
                     f"{', '.join(PARAMETERISATION_CHOICES)})")
