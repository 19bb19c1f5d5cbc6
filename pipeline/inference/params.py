"""Fit parameters: one table of names, labels and units, their priors, and the two
parameterisations of the contact springs.

Every quantity a fit can report is a row of :data:`PARAMETER_TABLE` (bilby style): the name
is the scene's key (``K_N_N_per_m``, ``work_of_adhesion_J_m2``), with a LaTeX label and a
unit that plots and reports take from here and nowhere else.

Parameterisations (``[fit] parameterisation``):

``"stiffness"``
    the springs themselves: ``K_N_N_per_m``, ``K_S_N_per_m`` and, for interacting spheres,
    ``G_N_N_per_m``, ``G_S_N_per_m`` (N/m).
``"adhesion"``
    the works of adhesion ``work_of_adhesion_J_m2`` (sphere-substrate) and, for interacting
    spheres, ``sphere_work_of_adhesion_J_m2`` (J/m^2), mapped to the springs through DMT and
    Mindlin (:func:`monofit.models.contact_stiffness`): K_N, K_S ~ w^(1/3), G_N, G_S ~ w_ss^(1/3).
    The four springs are reported as derived quantities. This is the same family as the
    free springs with the ratios K_S/K_N and G_S/G_N tied at their Mindlin values
    (4 G*/E* for either contact, whatever the load).
``"single-adhesion"``
    one work of adhesion ``work_of_adhesion_J_m2`` for both contacts (w_ss = w): all four
    springs follow from one number. For isolated spheres the same as ``"adhesion"``.
``"auto"`` (default)
    ``monofit fit`` compares the parameterisations by an information criterion from the
    least squares and fits the chosen one (:mod:`monofit.inference.param_choice`). Without that
    comparison (:func:`build_problem` called directly), the free springs, ``"stiffness"``.

Two nuisance parameters belong to the likelihood (:mod:`monofit.inference.likelihood`):
``jitter_Hz``, an unknown extra scatter added in quadrature to the peaks' ``sigma_Hz`` (present
when the peaks have no ``sigma_Hz``, or when ``[fit] jitter = true``), and
``outlier_fraction``, the prior probability that a peak lies on no branch. A third,
``bulk_line_fraction``, is the prior probability that a peak is one of the
bulk-wave lines at c_T k and c_L k (:mod:`monofit.models.bulk_lines`), for peaks that can
hold them (measured, or extracted from simulated traces; peaks on the solver's branches have
none): fixed at :data:`DEFAULT_BULK_LINE_FRACTION` for simulated peaks, free (uniform on
[0, 0.5]) for measured ones, as the outlier fraction;
``[fit.bulk_line_fraction] fixed = true, value = 0`` takes the term out (the likelihood
without it, bit for bit).

For isolated spheres on a bare half-space the contact stiffness spread ``stiffness_spread``
(sd of ln K, :mod:`monofit.models.ensemble`) is a parameter when the scene has one
(``[contact] stiffness_spread``, or ``[sphere] diameter_spread``: the lines of a diameter
spread s_D are those of a stiffness spread (7/3) s_D to first order, so the one fitted
spread is the equivalent sqrt(s_K^2 + (7/3)^2 s_D^2)) or a ``[fit.stiffness_spread]``
table asks for it: free by
default, started at the scene's value, log-uniform on :data:`SPREAD_RANGE`, and constrained
by the measured line widths only, so that a free spread needs the peaks' ``fwhm_Hz``. The
problem's monolayer is then the mean sphere's (spread 0); the likelihood broadens its lines.

The half-space's wave speeds ``substrate_c_L_m_per_s``, ``substrate_c_T_m_per_s`` (under any
films, which keep the scene's properties) are
nuisance parameters only where a ``[fit.NAME]`` table asks for them (off by default), with a
normal prior about the scene's value of relative sd :data:`SUBSTRATE_RELATIVE_SD` unless the
table gives one; :meth:`FitProblem.monolayer_at` is each parameter set's monolayer.

Each parameter is free or fixed; a free one has bounds and a prior. A positive parameter is
sampled in log space (u = ln x), ``outlier_fraction`` in linear space; the prior density in
the sampling space carries the Jacobian, ``log p_u(u) = log p_x(x(u)) + log |dx/du|``.

Defaults, without a ``[fit]`` table (or for whatever it leaves out): every contact parameter
of the parameterisation is free, started from the scene's ``[contact]`` values (a guess,
not the answer), with a log-uniform prior from 1/30 to 30 times that guess for a stiffness
and 1e-4 to 1e4 times for a work of adhesion (the same factor ~21.5 in stiffness);
``jitter_Hz`` free with a log-uniform prior from 1e-6 to 0.1 times the median peak
frequency; ``outlier_fraction`` fixed at 0.01 (see :data:`DEFAULT_OUTLIER_FRACTION`). For
measured peaks (:func:`is_measured`) the jitter is on and the outlier fraction free.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING

import numpy as np
from scipy import stats

from ..errors import InputError
from ..formats.parameters import (
    ADHESION_PARAMETERS,
    FILM_PARAMETERS,
    NUISANCE_PARAMETERS,
    PARAMETER_TABLE,
    SPREAD_PARAMETERS,
    STIFFNESS_PARAMETERS,
    SUBSTRATE_PARAMETERS,
    FitConfig,
    ParameterConfig,
    ParameterInfo,
    PriorConfig,
    contact_parameters,
)
from ..formats.spreads import refuse_spreads
from ..models import Layer, Material, Monolayer, contact_stiffness
from ..models.ensemble import equivalent_stiffness_spread

if TYPE_CHECKING:  # pragma: no cover
    from ..formats.peaks import Peaks
    from ..formats.scene import Scene

__all__ = [
    "DEFAULT_BULK_LINE_FRACTION",
    "DEFAULT_OUTLIER_FRACTION",
    "FitParameter",
    "FitProblem",
    "Prior",
    "adhesion_unit_springs",
    "contact_varies",
    "build_problem",
    "made_from_a_response",
    "is_measured",
    "RECORD_CORRECTED_NOTE",
    "record_corrected",
]


#: The mixture fractions: sampled in linear space, bounds inside [0, 1).
_FRACTIONS = ("outlier_fraction", "bulk_line_fraction")
#: Default ``outlier_fraction``, held fixed: a peak further than about 5 sigma from every
#: branch is then more likely an outlier than a member of a branch.
DEFAULT_OUTLIER_FRACTION = 0.01
#: Default prior range of a stiffness: guess / 30 to guess * 30 (log-uniform).
STIFFNESS_RANGE_FACTOR = 30.0
#: Default prior range of a work of adhesion: guess / 1e4 to guess * 1e4 (K ~ w^(1/3)).
ADHESION_RANGE_FACTOR = 1e4
#: Default jitter prior: log-uniform over these multiples of the median peak frequency.
JITTER_RANGE = (1e-6, 0.1)
#: Spring of monofit.models.Monolayer behind each stiffness parameter.
_SPRING = dict(zip(STIFFNESS_PARAMETERS, ("K_N", "K_S", "G_N", "G_S")))
#: A normal (log-normal) prior's default bounds: this many sd about its mean (median).
_PRIOR_SPAN_SD = 8.0


# --------------------------------------------------------------------------- priors


@dataclass(frozen=True)
class Prior:
    """A proper prior on [lower, upper] in the parameter's own unit.

    Attributes
    ----------
    kind : str
        ``"uniform"``, ``"log-uniform"``, ``"normal"`` or ``"log-normal"`` (both truncated
        to the bounds).
    lower, upper : float
        Support (lower < upper; lower > 0 for the log kinds).
    loc, scale : float or None
        See :class:`PriorConfig`.
    """

    kind: str
    lower: float
    upper: float
    loc: float | None = None
    scale: float | None = None

    def _truncnorm(self):
        if self.kind == "normal":
            a, b = (self.lower - self.loc) / self.scale, (self.upper - self.loc) / self.scale
            return stats.truncnorm(a, b, loc=self.loc, scale=self.scale)
        centre = math.log(self.loc)
        a = (math.log(self.lower) - centre) / self.scale
        b = (math.log(self.upper) - centre) / self.scale
        return stats.truncnorm(a, b, loc=centre, scale=self.scale)

    def logpdf(self, x) -> np.ndarray:
        """Log density (per unit of x) at `x`; -inf outside the support."""
        x = np.asarray(x, dtype=float)
        inside = (x >= self.lower) & (x <= self.upper)
        with np.errstate(divide="ignore", invalid="ignore"):
            if self.kind == "uniform":
                value = np.full(x.shape, -math.log(self.upper - self.lower))
            elif self.kind == "log-uniform":
                value = -np.log(x) - math.log(math.log(self.upper / self.lower))
            elif self.kind == "normal":
                value = self._truncnorm().logpdf(x)
            else:
                value = self._truncnorm().logpdf(np.log(x)) - np.log(x)
        return np.where(inside, value, -np.inf)

    def ppf(self, q) -> np.ndarray:
        """Quantile function: the x below which a fraction `q` of the prior lies."""
        q = np.asarray(q, dtype=float)
        if self.kind == "uniform":
            return self.lower + q * (self.upper - self.lower)
        if self.kind == "log-uniform":
            return self.lower * (self.upper / self.lower) ** q
        if self.kind == "normal":
            return self._truncnorm().ppf(q)
        return np.exp(self._truncnorm().ppf(q))

    def describe(self) -> str:
        """One line: kind, parameters and support."""
        if self.kind == "normal":
            shape = f"normal(mean={self.loc:.6g}, sd={self.scale:.6g}) "
        elif self.kind == "log-normal":
            shape = f"log-normal(median={self.loc:.6g}, sd_ln={self.scale:.6g}) "
        else:
            shape = f"{self.kind} "
        return f"{shape}on [{self.lower:.6g}, {self.upper:.6g}]"


# --------------------------------------------------------------------------- the problem


@dataclass(frozen=True)
class FitParameter:
    """A free parameter: prior, start value, and the space it is fitted in.

    Attributes
    ----------
    name : str
        Key of :data:`PARAMETER_TABLE`.
    prior : Prior
    start : float
        Start value of the least-squares search (the parameter's unit).
    log : bool
        Fitted and sampled as u = ln x (else u = x).
    """

    name: str
    prior: Prior
    start: float
    log: bool

    @property
    def info(self) -> ParameterInfo:
        return PARAMETER_TABLE[self.name]

    def to_u(self, x):
        """Sampling-space value(s) of physical value(s) `x`."""
        return np.log(x) if self.log else np.asarray(x, dtype=float)

    def to_x(self, u):
        """Physical value(s) of sampling-space value(s) `u`."""
        return np.exp(u) if self.log else np.asarray(u, dtype=float)

    @property
    def u_bounds(self) -> tuple[float, float]:
        """Bounds in the sampling space."""
        return float(self.to_u(self.prior.lower)), float(self.to_u(self.prior.upper))

    @property
    def u_name(self) -> str:
        """Name of the sampling-space variable (``log_K_N_N_per_m``)."""
        return f"log_{self.name}" if self.log else self.name

    def log_prior_u(self, u) -> np.ndarray:
        """Log prior density per unit of u (Jacobian included); -inf outside the bounds."""
        u = np.asarray(u, dtype=float)
        low, high = self.u_bounds
        inside = (u >= low) & (u <= high)
        x = self.to_x(np.where(inside, u, 0.5 * (low + high)))
        value = self.prior.logpdf(x) + (u if self.log else 0.0)
        return np.where(inside, value, -np.inf)

    def prior_quantiles_u(self, q) -> np.ndarray:
        """Prior quantiles mapped to the sampling space."""
        return self.to_u(self.prior.ppf(q))

    def informative_log_prior(self, x) -> np.ndarray:
        """The prior's penalty for least squares: log density of a normal or log-normal
        prior (per unit of x), zero for the uniform kinds (which act as bounds only)."""
        if self.prior.kind in ("uniform", "log-uniform"):
            return np.zeros(np.shape(x))
        return self.prior.logpdf(x)


@dataclass(frozen=True, eq=False)
class FitProblem:
    """What is fitted: free parameters, held values, and how they make the springs.

    Attributes
    ----------
    parameterisation : str
        ``"stiffness"``, ``"adhesion"`` or ``"single-adhesion"``.
    free : tuple of FitParameter
        In sampling order.
    fixed : Mapping of str to float
        Held parameters (their units).
    monolayer : monofit.models.Monolayer
        Materials and geometry; its springs are replaced by the fitted ones.
    model : str
        Forward model name (``monofit.models.MODELS``).
    interacting : bool
    unit_springs : Mapping of str to float
        Adhesion parameterisation: the springs at w = w_ss = 1 J/m^2 (N/m) against the
        problem's monolayer's contact material; the springs at w are these times w^(1/3)
        (exact for DMT/Mindlin). Where that material's properties are parameters (the
        half-space's speeds without films, the top film's speeds), each parameter set's
        own unit springs are used instead (:meth:`unit_springs_at`). Empty otherwise.
    contact_from_parameters : bool
        Whether the contact material's properties are parameters (:func:`contact_varies`),
        so that :meth:`unit_springs_at` follows them; False where the layers are dropped
        (the contact stays the top layer's, whose properties are then the scene's).
    """

    parameterisation: str
    free: tuple[FitParameter, ...]
    fixed: Mapping[str, float]
    monolayer: Monolayer
    model: str
    interacting: bool
    unit_springs: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    contact_from_parameters: bool = False

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the free parameters, in sampling order."""
        return tuple(parameter.name for parameter in self.free)

    @property
    def ndim(self) -> int:
        return len(self.free)

    @property
    def is_adhesion(self) -> bool:
        """The springs follow from works of adhesion (``adhesion``, ``single-adhesion``)."""
        return self.parameterisation in ("adhesion", "single-adhesion")

    @property
    def contact_names(self) -> tuple[str, ...]:
        """Names of the parameterisation's contact parameters (free or fixed)."""
        names = ADHESION_PARAMETERS if self.is_adhesion else STIFFNESS_PARAMETERS
        return tuple(n for n in names if n in self.names or n in self.fixed)

    @property
    def derived_names(self) -> tuple[str, ...]:
        """Stiffnesses derived from the works of adhesion (adhesion parameterisations)."""
        if not self.is_adhesion:
            return ()
        return STIFFNESS_PARAMETERS if self.interacting else STIFFNESS_PARAMETERS[:2]

    def derived_source(self, name: str) -> str:
        """The work of adhesion a derived stiffness `name` follows from: ``w`` for K_N and
        K_S; ``w_ss`` for G_N and G_S, or ``w`` when the parameterisation ties them."""
        if name.startswith("K") or self.parameterisation == "single-adhesion":
            return "work_of_adhesion_J_m2"
        return "sphere_work_of_adhesion_J_m2"

    @property
    def start_u(self) -> np.ndarray:
        """Start values in the sampling space, shape (ndim,)."""
        return np.array([float(p.to_u(p.start)) for p in self.free])

    @property
    def u_lower(self) -> np.ndarray:
        return np.array([p.u_bounds[0] for p in self.free])

    @property
    def u_upper(self) -> np.ndarray:
        return np.array([p.u_bounds[1] for p in self.free])

    def values(self, u) -> dict[str, np.ndarray]:
        """Every parameter (free and fixed) at sampling-space points `u`.

        Parameters
        ----------
        u : array_like, shape (n_sets, ndim)

        Returns
        -------
        dict
            name -> ndarray, shape (n_sets,), in the parameter's unit.
        """
        u = np.atleast_2d(np.asarray(u, dtype=float))
        n_sets = u.shape[0]
        out = {p.name: p.to_x(u[:, i]) for i, p in enumerate(self.free)}
        for name, value in self.fixed.items():
            out[name] = np.full(n_sets, value)
        return out

    @property
    def substrate_names(self) -> tuple[str, ...]:
        """The substrate's wave speeds among the parameters (free or fixed)."""
        return tuple(n for n in SUBSTRATE_PARAMETERS if n in self.names or n in self.fixed)

    @property
    def film_names(self) -> tuple[str, ...]:
        """The films' thicknesses and wave speeds among the parameters (free or fixed)."""
        return tuple(n for n in FILM_PARAMETERS if n in self.names or n in self.fixed)

    @property
    def per_set_monolayer(self) -> bool:
        """Each parameter set has its own substrate (speeds or films among the parameters)."""
        return bool(self.substrate_names or self.film_names)

    def monolayer_at(self, values: Mapping[str, np.ndarray], i: int) -> Monolayer:
        """The monolayer of parameter set `i`: :attr:`monolayer` with the substrate's wave
        speeds of `values` (at its density) and each film's thickness and wave speeds (at
        its density), where they are parameters."""
        if not self.per_set_monolayer:
            return self.monolayer
        monolayer = self.monolayer

        def value(name, default):
            return float(values[name][i]) if name in values else float(default)

        if self.substrate_names:
            sub = monolayer.substrate
            monolayer = dataclasses.replace(monolayer, substrate=material_from_speeds(
                sub.density, value("substrate_c_L_m_per_s", sub.c_L),
                value("substrate_c_T_m_per_s", sub.c_T)))
        if self.film_names:
            layers = []
            for n, layer in enumerate(monolayer.layers, start=1):
                film = layer.material
                layers.append(Layer(
                    value(f"film_{n}_thickness_m", layer.thickness),
                    material_from_speeds(film.density, value(f"film_{n}_c_L_m_per_s", film.c_L),
                                         value(f"film_{n}_c_T_m_per_s", film.c_T))))
            monolayer = dataclasses.replace(monolayer, layers=tuple(layers))
        return monolayer

    def springs(self, values: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Contact springs (N/m) for :func:`monofit.models.solve_batch`, keyed ``K_N`` ...
        ``G_S``."""
        if not self.is_adhesion:
            return {_SPRING[name]: np.asarray(values[name], float)
                    for name in STIFFNESS_PARAMETERS if name in values}
        return {_SPRING[name]: value for name, value in self.derived(values).items()}

    def unit_springs_at(self, values: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The springs of unit works of adhesion (N/m), each shape (n_sets,): those of each
        parameter set's contact material (DMT and Mindlin against E*, G* of the sphere and
        the material it touches, :func:`adhesion_unit_springs`) where that material's
        speeds are parameters, else :attr:`unit_springs` for every set.

        The springs scale as K_N = 2 E* a, K_S = 8 G* a with the DMT contact radius
        a = (2 pi w R^2 / E*)^(1/3): a substrate 0.5 % faster in both speeds (E up 1 %, nu
        the same) makes K_N, K_S about 0.33 % stiffer at the same w on silica (E* ~ E^(2/3)
        for equal sphere and substrate), a shift of w by 1 % if the nominal were used."""
        n_sets = len(next(iter(values.values())))
        if not self.contact_from_parameters:
            return {name: np.full(n_sets, value) for name, value in self.unit_springs.items()}
        rows = [adhesion_unit_springs(self.monolayer_at(values, i), self.interacting)
                for i in range(n_sets)]
        return {name: np.array([row[name] for row in rows]) for name in self.unit_springs}

    def derived(self, values: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Adhesion parameterisations: the four (two) stiffnesses (N/m) at `values`, from
        each set's unit springs (:meth:`unit_springs_at`)."""
        if not self.is_adhesion:
            return {}
        unit = self.unit_springs_at(values)
        cube_w = np.cbrt(np.asarray(values["work_of_adhesion_J_m2"], float))
        out = {"K_N_N_per_m": unit["K_N"] * cube_w,
               "K_S_N_per_m": unit["K_S"] * cube_w}
        if self.interacting:
            cube_ss = np.cbrt(np.asarray(values[self.derived_source("G_N_N_per_m")], float))
            out["G_N_N_per_m"] = unit["G_N"] * cube_ss
            out["G_S_N_per_m"] = unit["G_S"] * cube_ss
        return out

    def log_prior(self, u) -> np.ndarray:
        """Log prior density in the sampling space, shape (n_sets,); -inf out of bounds."""
        u = np.atleast_2d(np.asarray(u, dtype=float))
        total = np.zeros(u.shape[0])
        for i, parameter in enumerate(self.free):
            total = total + parameter.log_prior_u(u[:, i])
        return total

    def in_bounds(self, u) -> np.ndarray:
        """True for each point inside every bound, shape (n_sets,)."""
        u = np.atleast_2d(np.asarray(u, dtype=float))
        return np.all((u >= self.u_lower) & (u <= self.u_upper), axis=1)


# --------------------------------------------------------------------------- building


def build_problem(scene: Scene, peaks: Peaks, model: str) -> FitProblem:
    """The fit problem of a scene and its peaks (defaults: module docstring).

    Parameters
    ----------
    scene : Scene
        Its ``fit`` (a :class:`FitConfig`, or None for the defaults) and ``[contact]``.
        ``parameterisation = "auto"`` is the free springs here (the comparison,
        :mod:`monofit.inference.param_choice`, builds each candidate with its own); the
        ``[fit.NAME]`` tables of the other parameterisations are then left to it.
    peaks : Peaks
        For the jitter's default range and whether it is needed.
    model : str
        The forward model (``auto`` already resolved).

    Raises
    ------
    InputError
        A start value outside its bounds, jitter switched off for peaks without
        ``sigma_Hz``, or an adhesion parameterisation of a scene whose stiffness overrides
        contradict its works of adhesion.
    """
    config = scene.fit if getattr(scene, "fit", None) is not None else FitConfig()
    source = str(scene.path)
    _refuse_spread(scene, config, source)
    interacting = not _isolated(scene)
    parameterisation = config.parameterisation
    table_names = config.parameters
    if parameterisation == "auto":
        parameterisation = "stiffness"
        table_names = {name: spec for name, spec in config.parameters.items()
                       if name not in ADHESION_PARAMETERS}
    defaults, unit_springs = _contact_defaults(scene, parameterisation, interacting, source)
    defaults.update(_spread_defaults(scene, config, peaks, source))
    substrate, config = _substrate_defaults(scene, config, source)
    defaults.update(substrate)
    films, config = _film_defaults(scene, config, source)
    defaults.update(films)
    defaults.update(_nuisance_defaults(config, peaks, source))
    defaults.update(_bulk_line_defaults(config, peaks))
    for name in table_names:
        if name not in defaults:
            why = ("jitter is off (fit.jitter, or the peaks have sigma_Hz)"
                   if name == "jitter_Hz" else
                   f"not a parameter of the {parameterisation!r} parameterisation"
                   + ("" if interacting else " of isolated spheres"))
            raise InputError(f"{source}: [fit.{name}]: {why}")
    free, fixed = _free_and_fixed(config, defaults, source)
    if not any(p.name in defaults and p.name not in (*NUISANCE_PARAMETERS, *SPREAD_PARAMETERS,
                                                     *SUBSTRATE_PARAMETERS, *FILM_PARAMETERS)
               for p in free):
        raise InputError(f"{source}: [fit]: every contact parameter is fixed: nothing to fit")
    return FitProblem(
        parameterisation=parameterisation,
        free=tuple(free),
        fixed=MappingProxyType(fixed),
        # The mean sphere: a spread is a parameter of the problem (``stiffness_spread``).
        monolayer=dataclasses.replace(scene.monolayer, stiffness_spread=0.0,
                                      diameter_spread=0.0),
        model=model,
        interacting=interacting,
        unit_springs=MappingProxyType(unit_springs),
        contact_from_parameters=bool(unit_springs) and contact_varies(
            scene.monolayer, (*(p.name for p in free), *fixed)),
    )


#: Parameter name -> (start, lower, upper, fixed by default), before the [fit] tables.
_Defaults = dict[str, tuple[float, float, float, bool]]


def _contact_defaults(scene: Scene, parameterisation: str, interacting: bool,
                      source: str) -> tuple[_Defaults, dict[str, float]]:
    """Start and range of each contact parameter of `parameterisation` (the scene's own
    springs, or works of adhesion, times and over the range factor), and the springs of a
    unit work of adhesion (empty for the stiffness parameterisation)."""
    monolayer = scene.monolayer
    names = contact_parameters(parameterisation, interacting)
    springs: dict[str, float] = {}
    if parameterisation == "stiffness":
        guesses = {name: float(getattr(monolayer, _SPRING[name])) for name in names}
        range_factor = STIFFNESS_RANGE_FACTOR
    else:
        springs = adhesion_unit_springs(monolayer, interacting)
        guesses = _adhesion_guesses(scene, springs, interacting, source)
        range_factor = ADHESION_RANGE_FACTOR
    defaults = {name: (guesses[name], guesses[name] / range_factor,
                       guesses[name] * range_factor, False) for name in names}
    return defaults, springs


def contact_varies(monolayer, names) -> bool:
    """Whether parameters `names` (free or fixed) change the material the spheres of
    `monolayer` touch: the half-space's speeds on a bare half-space, or the top film's
    speeds (``film_N_c_L_m_per_s``, ``film_N_c_T_m_per_s``, N that film's number; a film's
    thickness does not change it)."""
    names = set(names)
    films = [n for n, layer in enumerate(monolayer.layers, start=1) if layer.thickness > 0]
    if not films:
        return bool(names & set(SUBSTRATE_PARAMETERS))
    return bool(names & {f"film_{films[0]}_c_L_m_per_s", f"film_{films[0]}_c_T_m_per_s"})


def adhesion_unit_springs(monolayer, interacting: bool = True) -> dict[str, float]:
    """Springs K_N, K_S, G_N, G_S (N/m) of unit works of adhesion (1 J/m^2), DMT and Mindlin
    (:func:`monofit.models.contact_stiffness`), against the material the spheres touch: the
    top film of a coated substrate, else the half-space (``Monolayer.contact_material``).
    The springs of works w, w_ss are these times w^(1/3), w_ss^(1/3)."""
    unit = contact_stiffness(monolayer.sphere, monolayer.contact_material, monolayer.diameter,
                             1.0, 1.0, interacting=interacting)
    return {"K_N": unit.K_N, "K_S": unit.K_S, "G_N": unit.G_N, "G_S": unit.G_S}


def _nuisance_defaults(config: FitConfig, peaks: Peaks, source: str) -> _Defaults:
    """The jitter (free, when on) and the outlier fraction (fixed unless a table frees it)."""
    f_scale = float(np.median(peaks.f_Hz))
    measured = is_measured(config, peaks)
    jitter = config.jitter
    if jitter is None:
        jitter = peaks.sigma_Hz is None or measured
    if not jitter and peaks.sigma_Hz is None:
        raise InputError(
            f"{source}: fit.jitter = false, but the peaks file {peaks.source} has no sigma_Hz "
            "column: with neither, the frequency scatter is unknown (set fit.jitter = true "
            "or \"auto\", or give sigma_Hz)"
        )
    defaults: _Defaults = {}
    if jitter:
        low, high = JITTER_RANGE
        start = float(np.median(peaks.sigma_Hz)) if peaks.sigma_Hz is not None else 1e-3 * f_scale
        defaults["jitter_Hz"] = (start, low * f_scale, high * f_scale, False)
    defaults["outlier_fraction"] = (DEFAULT_OUTLIER_FRACTION, 0.0, 0.5, not measured)
    return defaults


def is_measured(config: FitConfig, peaks: Peaks) -> bool:
    """Whether the peaks are measured (``[fit] data``; ``"auto"``: what the peaks file's
    ``# origin:`` line says, and for a file without one, which monofit wrote before it had
    the line, whether it names no true parameter, no ``# truth:`` line).

    Why it matters. Simulated peaks made by monofit's own forward model have no model error:
    their ``sigma_Hz`` is all their scatter, and the committed calibrations show calibrated
    intervals with the jitter off and the outlier fraction held at 0.01. The ``sigma_Hz`` of
    measured peaks is the extraction's Cramer-Rao bound of the line fit to the trace's noise;
    it knows nothing of what the dispersion model leaves out (a spread, a substrate known to
    0.3 %, anisotropy, the line's shape), which is systematic and, at the extraction's
    precision of 1e-5 to 1e-3 of f, usually larger. So measured peaks get the jitter (its
    scale learned from the data; log-uniform, it costs nothing when the sigmas are complete)
    and a free outlier fraction (uniform on [0, 0.5]: nothing fixes a value of it in advance,
    and fits of trace-made peaks flag 7 to 37 % of them)."""
    if config.data != "auto":
        return config.data == "measured"
    if peaks.origin is not None:
        return peaks.origin == "measured"
    return not peaks.truth


def _free_and_fixed(config: FitConfig, defaults: _Defaults,
                    source: str) -> tuple[list[FitParameter], dict[str, float]]:
    """Each parameter with its [fit.NAME] table applied: free (with its prior and a start
    strictly inside it) or fixed (at its value)."""
    free: list[FitParameter] = []
    fixed: dict[str, float] = {}
    for name, (start, lower, upper, default_fixed) in defaults.items():
        spec = config.parameters.get(name, ParameterConfig(name))
        info = PARAMETER_TABLE[name]
        is_fixed = default_fixed if spec.fixed is None else spec.fixed
        value = start if spec.value is None else spec.value
        where = f"{source}: fit.{name}"
        if is_fixed:
            if info.positive and not value > 0:
                raise InputError(f"{where}.value = {value!r}: must be positive")
            fixed[name] = float(value)
            continue
        prior = _prior(spec, info, value, lower, upper, where)
        if not prior.lower <= value <= prior.upper:
            origin = "fit.%s.value" % name if spec.value is not None else "the default start"
            raise InputError(
                f"{where}: start value {value!r} ({origin}) lies outside the bounds "
                f"[{prior.lower!r}, {prior.upper!r}]; give fit.{name}.value inside them"
            )
        if name in _FRACTIONS and value == 0.0 and prior.lower == 0.0:
            value = min(0.01, 0.5 * prior.upper)  # a start strictly inside: never at a bound
        free.append(FitParameter(name, prior, float(value), log=info.positive))
    return free, fixed


#: Default prior of a freed substrate wave speed: normal about the scene's value with this
#: relative standard deviation (a few tenths of a percent: speeds from the literature or
#: from a separate measurement).
SUBSTRATE_RELATIVE_SD = 0.003


def material_from_speeds(density: float, c_L: float, c_T: float) -> Material:
    """The isotropic material of density `density` (kg/m^3) and wave speeds `c_L`, `c_T`
    (m/s): mu = rho c_T^2, nu = (c_L^2 - 2 c_T^2) / (2 (c_L^2 - c_T^2)), E = 2 mu (1 + nu).
    ValueError (from :class:`monofit.models.Material`) unless c_L > c_T sqrt(4/3), where
    the Poisson ratio leaves (-1, 0.5)."""
    ratio2 = (c_L / c_T) ** 2
    nu = (ratio2 - 2.0) / (2.0 * (ratio2 - 1.0))
    return Material(density, 2.0 * density * c_T * c_T * (1.0 + nu), nu)


def _substrate_defaults(scene: Scene, config: FitConfig,
                        source: str) -> tuple[_Defaults, FitConfig]:
    """The substrate's wave speeds: parameters only where a ``[fit.NAME]`` table asks for
    them (off by default), centred on the scene's value with a normal prior of relative sd
    :data:`SUBSTRATE_RELATIVE_SD` unless the table gives its own prior; the config returned
    carries that default prior."""
    names = [name for name in SUBSTRATE_PARAMETERS if name in config.parameters]
    if not names:
        return {}, config
    monolayer = scene.monolayer
    defaults: _Defaults = {}
    tables = dict(config.parameters)
    for name in names:
        centre = float(monolayer.substrate.c_L if "c_L" in name else monolayer.substrate.c_T)
        spec = tables[name]
        if spec.prior is None:
            tables[name] = dataclasses.replace(
                spec, prior=PriorConfig("normal", centre, SUBSTRATE_RELATIVE_SD * centre))
        defaults[name] = (centre, 0.5 * centre, 2.0 * centre, False)
    return defaults, dataclasses.replace(config, parameters=MappingProxyType(tables))


#: Default priors of a freed film parameter: normal about the scene's value with these
#: relative standard deviations (a film's thickness is known to a few percent, its moduli,
#: unlike a bulk material's, to about a percent).
FILM_THICKNESS_RELATIVE_SD = 0.05
FILM_SPEED_RELATIVE_SD = 0.01


def _film_defaults(scene: Scene, config: FitConfig,
                   source: str) -> tuple[_Defaults, FitConfig]:
    """Each film's thickness and wave speeds (``film_N_thickness_m``, ``film_N_c_L_m_per_s``,
    ``film_N_c_T_m_per_s``, N = 1 the top film of ``[[substrate.layers]]``): parameters only
    where a ``[fit.NAME]`` table asks for them, centred on the scene's value with a normal
    prior of relative sd :data:`FILM_THICKNESS_RELATIVE_SD` or
    :data:`FILM_SPEED_RELATIVE_SD` unless the table gives its own; a film the scene does
    not have is refused."""
    names = [name for name in FILM_PARAMETERS if name in config.parameters]
    if not names:
        return {}, config
    layers = scene.monolayer.layers
    defaults: _Defaults = {}
    tables = dict(config.parameters)
    for name in names:
        n = int(name.split("_")[1])
        if n > len(layers):
            raise InputError(
                f"{source}: [fit.{name}]: the scene has {len(layers)} film(s) in "
                f"[[substrate.layers]], no film {n}")
        layer = layers[n - 1]
        if name.endswith("thickness_m"):
            centre, sd = float(layer.thickness), FILM_THICKNESS_RELATIVE_SD
        else:
            speed = layer.material.c_L if "_c_L_" in name else layer.material.c_T
            centre, sd = float(speed), FILM_SPEED_RELATIVE_SD
        spec = tables[name]
        if spec.prior is None:
            tables[name] = dataclasses.replace(spec, prior=PriorConfig("normal", centre,
                                                                       sd * centre))
        defaults[name] = (centre, 0.5 * centre, 2.0 * centre, False)
    return defaults, dataclasses.replace(config, parameters=MappingProxyType(tables))


def _refuse_spread(scene: Scene, config: FitConfig, source: str) -> None:
    """A spread the fit cannot model (the ``"fit"`` row of
    :data:`monofit.formats.spreads.SPREAD_SUPPORT`: a stiffness spread of isolated spheres
    on a bare half-space, whose broadened lines are
    :func:`monofit.models.broadening.broadened_lines`), in the scene or asked for by a
    ``[fit.stiffness_spread]`` table; the fit would otherwise ignore it silently. A diameter
    spread of isolated spheres is fitted as the stiffness spread that makes the same lines
    (:func:`_spread_defaults`)."""
    asked = ({"stiffness_spread": "[fit.stiffness_spread]"}
             if "stiffness_spread" in config.parameters else None)
    refuse_spreads("fit", scene.monolayer, source, asked=asked)


#: Default prior of a free ``stiffness_spread``: log-uniform on this range, started at the
#: scene's value or at DEFAULT_SPREAD_START.
SPREAD_RANGE = (1e-3, 0.6)
DEFAULT_SPREAD_START = 0.05


def _spread_defaults(scene: Scene, config: FitConfig, peaks: Peaks,
                     source: str) -> _Defaults:
    """``stiffness_spread``: a parameter when the scene has a stiffness or a diameter spread
    (started at the equivalent stiffness spread sqrt(s_K^2 + (7/3)^2 s_D^2)) or a
    [fit.stiffness_spread] table asks for it; free by default, constrained by the measured widths
    only (a spread moves the lines by a fraction of their width but broadens them by all of it),
    so a free spread needs the peaks' ``fwhm_Hz``."""
    monolayer = scene.monolayer
    # One spread: a diameter spread s_D makes the lines of a stiffness spread (7/3) s_D
    # (degenerate to first order, :func:`monofit.models.ensemble.equivalent_stiffness_spread`).
    spread = equivalent_stiffness_spread(monolayer.stiffness_spread, monolayer.diameter_spread)
    spec = config.parameters.get("stiffness_spread")
    if spread == 0 and spec is None:
        return {}
    start = spread if spread > 0 else DEFAULT_SPREAD_START
    fixed = spec is not None and spec.fixed is True
    if not fixed and peaks.fwhm_Hz is None:
        key = (f"contact.stiffness_spread = {monolayer.stiffness_spread!r}"
               if monolayer.stiffness_spread > 0 else
               f"sphere.diameter_spread = {monolayer.diameter_spread!r}" if spread > 0
               else "[fit.stiffness_spread]")
        raise InputError(
            f"{source}: {key}: the stiffness spread is a free parameter, but the peaks file "
            f"{peaks.source} has no fwhm_Hz column: only the line widths constrain it (give "
            "fwhm_Hz, or hold it with [fit.stiffness_spread] fixed = true)")
    return {"stiffness_spread": (start, SPREAD_RANGE[0], SPREAD_RANGE[1], False)}


def _isolated(scene: Scene) -> bool:
    """Isolated spheres: G_N = G_S = 0 (``interacting = false``)."""
    return scene.monolayer.is_isolated


def _adhesion_guesses(scene, unit_springs, interacting, source) -> dict[str, float]:
    contact = scene.contact
    work = contact.get("work_of_adhesion_J_m2")
    overrides = [key for key in STIFFNESS_PARAMETERS if key in contact]
    if work is not None and overrides:
        raise InputError(
            f"{source}: contact.{overrides[0]} overrides the spring that "
            "contact.work_of_adhesion_J_m2 implies; with fit.parameterisation = \"adhesion\" "
            "every spring follows from the works of adhesion (remove the override, or fit "
            "the stiffnesses)"
        )
    monolayer = scene.monolayer
    if work is not None:
        guesses = {"work_of_adhesion_J_m2": float(work)}
        if interacting:
            guesses["sphere_work_of_adhesion_J_m2"] = float(
                contact.get("sphere_work_of_adhesion_J_m2") or work)
        return guesses
    # Stiffnesses only: invert K ~ w^(1/3) from the normal springs.
    guesses = {"work_of_adhesion_J_m2": (monolayer.K_N / unit_springs["K_N"]) ** 3}
    if interacting:
        guesses["sphere_work_of_adhesion_J_m2"] = (monolayer.G_N / unit_springs["G_N"]) ** 3
    return guesses


def _prior(spec: ParameterConfig, info: ParameterInfo, value: float, lower: float,
           upper: float, where: str) -> Prior:
    """The prior of a free parameter: the scene's choice, bounds defaulted."""
    config = spec.prior or PriorConfig("log-uniform" if info.positive else "uniform")
    if config.kind == "normal":
        lower = config.loc - _PRIOR_SPAN_SD * config.scale
        upper = config.loc + _PRIOR_SPAN_SD * config.scale
        if info.positive:
            lower = max(lower, 1e-6 * abs(config.loc))
    elif config.kind == "log-normal":
        lower = config.loc * math.exp(-_PRIOR_SPAN_SD * config.scale)
        upper = config.loc * math.exp(_PRIOR_SPAN_SD * config.scale)
    if spec.min is not None:
        lower = spec.min
    if spec.max is not None:
        upper = spec.max
    if not lower < upper:
        raise InputError(f"{where}: min = {lower!r} must be below max = {upper!r}")
    if (info.positive or config.kind in ("log-uniform", "log-normal")) and not lower > 0:
        raise InputError(
            f"{where}.min = {lower!r}: must be positive ({info.name} is fitted as its "
            "logarithm" + (")" if info.positive else f"; a {config.kind} prior needs x > 0)")
        )
    if info.name in _FRACTIONS and not (0.0 <= lower and upper < 1.0):
        raise InputError(f"{where}: bounds [{lower!r}, {upper!r}] must lie in [0, 1)")
    return Prior(config.kind, float(lower), float(upper), config.loc, config.scale)


#: Default ``bulk_line_fraction``: held at this value for simulated peaks. The committed
#: datasets made through traces carry 6 to 33 % of their peaks on c_T k or c_L k; any value
#: of that order assigns a peak within a few widths of a bulk line to it (the outlier term's
#: density eps / W is far below lambda N(f; f_b, s) there) while it costs a peak on a branch
#: only ln(1 - eps - lambda) - ln(1 - eps) ~ -0.1, the same for every parameter set.
DEFAULT_BULK_LINE_FRACTION = 0.1


def _bulk_line_defaults(config: FitConfig, peaks: Peaks) -> _Defaults:
    """``bulk_line_fraction``: a parameter for peaks that can hold bulk-wave lines (measured
    ones, :func:`is_measured`, and those extracted from simulated traces,
    :func:`made_from_a_response`) or when a ``[fit.bulk_line_fraction]`` table asks for it;
    held at :data:`DEFAULT_BULK_LINE_FRACTION` unless measured, then free on [0, 0.5]. The
    lines are the sample's (its substrate is elastic, whatever model approximates its
    branches): a rigid-base model's fit has the term as well, so that models compared on
    the same peaks explain the same lines."""
    asked = "bulk_line_fraction" in config.parameters
    measured = is_measured(config, peaks)
    if not (asked or measured or made_from_a_response(peaks)):
        return {}
    return {"bulk_line_fraction": (DEFAULT_BULK_LINE_FRACTION, 0.0, 0.5, not measured)}


#: The note :func:`monofit.studies.synth_traces.peaks_through_traces` writes into a peaks
#: file (its ``THROUGH_TRACES_NOTE``; a test keeps the two the same).
_THROUGH_TRACES = " through simulated traces ("


#: The note a record-corrected dataset carries (its first words; the rest says how):
#: :func:`monofit.studies.record_correction.record_corrected_peaks`.
RECORD_CORRECTED_NOTE = "record-corrected:"


def record_corrected(peaks: Peaks) -> bool:
    """Whether `peaks` were moved to the likelihood's lines by a record correction
    (:func:`monofit.studies.record_correction.record_corrected_peaks`; a note says so)."""
    return any(note.startswith(RECORD_CORRECTED_NOTE) for note in peaks.notes)


def made_from_a_response(peaks: Peaks) -> bool:
    """Whether `peaks` were extracted from traces simulated from the surface response (a
    note ``peaks of scene file X through simulated traces (...)``), which carry the
    bulk-wave lines as a measurement does; peaks made on the solver's branches (the direct
    path) have none."""
    return any(note.startswith("peaks of scene file ") and _THROUGH_TRACES in note
               for note in peaks.notes)
