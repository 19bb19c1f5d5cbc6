"""Scene files: one physical sample plus how it was (or will be) measured.

A scene is a TOML file (format: docs, "File formats"). :func:`load_scene` reads
it, validates every key and builds the :class:`monofit.models.Monolayer` it describes. Units are SI
throughout, and every key that carries a unit says it in its name.

Validation is strict: an unknown key or table, a missing required key, a value of the wrong
type or outside physics is an :class:`~monofit.errors.InputError` whose message names the
file, the dotted key (``sphere.poisson_ratio``) and the value. Nothing is silently ignored
or repaired.

Required: ``name``; ``[sphere]`` ``diameter_m``, ``density_kg_m3``, ``youngs_modulus_Pa``,
``poisson_ratio``; ``[substrate]`` the same without the diameter (the half-space; films
on it are ``[[substrate.layers]]`` tables, top layer first, each ``thickness_m`` and the
three material keys); ``[monolayer]``
``interacting`` and ``packing`` (``packing`` may be left out for isolated spheres,
``interacting = false``, that give ``area_per_sphere_m2``: sparse or disordered spheres,
whose dispersion depends on the area alone; the monolayer then records the densest packing,
``"hexagonal"``, so that such spheres count as touching only at its close-packed area
sqrt(3)/2 D^2); ``[contact]`` either ``work_of_adhesion_J_m2`` or the
stiffnesses directly (``K_N_N_per_m`` and ``K_S_N_per_m``, plus ``G_N_N_per_m`` and
``G_S_N_per_m`` when ``interacting = true``), and optionally ``loss_factor`` (the contacts'
loss factor eta >= 0: springs K (1 + i eta) in the response and the leaky solve), and for
isolated spheres ``stiffness_spread`` (sd of ln K among the contacts; with ``[sphere]``
``diameter_spread``, the sd of ln D, a lognormal ensemble whose means are the scene's
springs and diameter, averaged by :func:`monofit.models.response`). ``[model]`` and
``[measurement]`` are
optional. ``[measurement]`` needs ``wavelengths_m`` or ``k_rad_per_m`` and ``sigma_Hz``;
``visibility`` and ``detection_threshold`` say what the probe sees, read by the fit and the
generator alike (:attr:`Scene.probe`, a :class:`Probe`; a table of these keys only is a
measured sample's, with nothing to simulate); the other keys (``seed``,
``outlier_fraction``, ``outlier_scale_Hz``, ``drop_fraction``, ``write_branch_labels``,
``model``, the ``trace_*`` and lab keys) tell the generators (:mod:`monofit.studies.synth`,
:mod:`monofit.studies.synth_traces`) how to imitate a measurement; see
:class:`Measurement`. ``[fit]`` is optional too: how ``monofit fit`` fits the scene
(parameterisation, jitter, sampler settings, and one ``[fit.NAME]`` table per parameter to
fix it or give its bounds and prior); see :class:`monofit.formats.parameters.FitConfig`.

``name`` is a label: any one line of text (no control characters). Where it names a file
or folder (report folders, ``<name>.csv`` of ``monofit synth-all``) its
:func:`~monofit.formats.paths.slug` is used (:attr:`Scene.slug`). A file that starts with a
UTF-8 byte-order mark is read as if it had none (as the peaks reader does).

What follows from the numbers is checked where it is formed, each against the range of
physics and of floating point, with a message naming the keys and values it came from:
every material's bulk wave speeds c_T = sqrt(E / (2 (1 + nu) rho)) and c_L must lie in
:data:`~monofit.formats.peaks.SPEED_LIMITS_M_PER_S` (1 to 1e5 m/s, the phase velocities
the peaks reader accepts); the sphere's mass and moment of inertia must be finite and
positive; the contact springs (derived from the works of adhesion or given) and their
contact resonances sqrt(K / m) / 2 pi finite, and positive for K_N (no underflow to 0);
every wavenumber k (given, or 2 pi / wavelength) finite with k D within :data:`KD_LIMITS`
(the grating period between a thousandth of a diameter, below any contact radius, and a
million diameters); ``area_per_sphere_m2`` within :data:`AREA_LIMITS` (from sqrt(3)/2 D^2,
the close-packed layer, to 1e6 D^2). Seeds (``measurement.seed``, ``fit.seed``) are
integers from 0 to :data:`~monofit.formats.peaks.MAX_SEED` (what a peaks file's
``# seed:`` line holds).
"""
from __future__ import annotations

import math
import unicodedata
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from types import MappingProxyType
from typing import Any, NamedTuple

import numpy as np
import tomllib

from ..errors import InputError
from ..models import HalfSpace, Layer, Material, Monolayer, Sphere, contact_stiffness, packing_area
from ..models.layered import MAX_FILM_KH
from ..models.substrate import half_space_of
from ..models.system import PACKINGS, SPREAD_LIMITS
from .csv_text import without_bom
from .files import check_input_file
from .parameters import (
    FILM_PARAMETERS,
    MODEL_NAMES,
    NUISANCE_PARAMETERS,
    PARAMETER_TABLE,
    PARAMETERISATION_CHOICES,
    PRIOR_KINDS,
    SPREAD_PARAMETERS,
    SUBSTRATE_PARAMETERS,
    FitConfig,
    ParameterConfig,
    PriorConfig,
    contact_parameters,
)
from .paths import slug
from .peaks import MAX_SEED, SPEED_LIMITS_M_PER_S
from .pickling import PicklesReadOnlyFields
from .spreads import SPREAD_KEYS, nonzero_spreads, refuse_spreads

__all__ = [
    "AREA_LIMITS", "DATASET_PATHS", "DEFAULT_DETECTION_THRESHOLD", "DEFAULT_VISIBILITY",
    "KD_LIMITS", "LAB_MEASUREMENT_KEYS", "PROBE_KEYS", "MAX_TRACE_SAMPLES", "MIN_HETERODYNE_SINE",
    "REALISMS", "MIN_FILM_THICKNESS_M", "MIN_TRACE_SAMPLES", "SPREAD_KEYS",
    "Measurement", "Probe", "Scene",
    "VISIBILITY_RULES", "check_wavenumbers", "load_scene", "nonzero_spreads",
]

#: Names ``measurement.visibility`` may take (what each means:
#: :mod:`monofit.inference.visibility`).
VISIBILITY_RULES = ("vertical", "substrate", "all")
#: The probe's visibility rule and detection threshold where a scene gives none.
DEFAULT_VISIBILITY = "vertical"
DEFAULT_DETECTION_THRESHOLD = 0.1
#: Range of k D (wavenumber times sphere diameter) a scene may ask for: grating periods
#: 2 pi / k from D / 1000 (below any contact radius) to 1e6 D.
KD_LIMITS = (2.0 * math.pi * 1e-6, 2.0 * math.pi * 1e3)
#: Range of ``area_per_sphere_m2`` in units of D^2: from the densest packing of touching
#: spheres, sqrt(3)/2 D^2 (hexagonal; less would make them overlap), to 1e6 D^2 (spheres
#: some 1000 diameters apart, a load the substrate barely feels).
AREA_LIMITS = (0.5 * math.sqrt(3.0) * (1.0 - 1e-12), 1e6)
#: Packing a monolayer records when the scene gives none (isolated spheres with an area).
_PACKING_WITHOUT_LATTICE = "hexagonal"


#: How a benchmark dataset is made (``[measurement] dataset``): through simulated traces and
#: the extraction (the default), or directly from the branches.
DATASET_PATHS = ("traces", "direct")
_MATERIAL_KEYS = ("density_kg_m3", "youngs_modulus_Pa", "poisson_ratio")
#: Scene key of each contact stiffness -> field of :class:`monofit.models.Monolayer`.
_STIFFNESS_KEYS = {
    "K_N_N_per_m": "K_N",
    "K_S_N_per_m": "K_S",
    "G_N_N_per_m": "G_N",
    "G_S_N_per_m": "G_S",
}
_ADHESION_KEYS = ("work_of_adhesion_J_m2", "sphere_work_of_adhesion_J_m2")
#: Names ``measurement.realism`` may take: ``"ideal"`` (the plane-wave trace of
#: :mod:`monofit.studies.synth_traces`, each lab feature off unless its own key is given) or
#: ``"lab"`` (every feature of :mod:`monofit.studies.lab_traces` on at its default).
REALISMS = ("ideal", "lab")
#: The ``[measurement]`` keys of the simulated lab measurement (:mod:`monofit.studies.
#: lab_traces`); a scene without any of them simulates the ideal trace, unchanged.
LAB_MEASUREMENT_KEYS = (
    "realism", "pump_radius_m", "probe_radius_m", "pump_duration_s", "thermal_displacement",
    "reflectivity_ratio", "heterodyne_phase_rad", "thermal_diffusivity_m2_s",
    "spike_amplitude", "pretrigger_s", "pair_offset",
)
_MEASUREMENT_KEYS = (
    "wavelengths_m", "k_rad_per_m", "sigma_Hz", "seed", "detection_threshold", "visibility",
    "outlier_fraction", "outlier_scale_Hz", "drop_fraction", "write_branch_labels", "model",
    "leaky_lines", "dataset",
    *(f"trace_{name}" for name in ("snr", "sampling_interval_s", "record_s", "bandwidth_Hz",
                                    "sphere_weight")),
    *LAB_MEASUREMENT_KEYS,
)
#: Fewest and most samples a simulated trace may have (record over sampling interval, at
#: every grating period): below the minimum no line can be fitted; the maximum bounds the
#: memory of the simulation and of the extraction (:mod:`monofit.studies.synth_traces`
#: checks the settings it forms against the same bounds).
MIN_TRACE_SAMPLES = 64
MAX_TRACE_SAMPLES = 2**17
#: Thinnest film a scene takes (m): one atomic layer.
MIN_FILM_THICKNESS_M = 1e-10
_FIT_KEYS = ("parameterisation", "jitter", "n_walkers", "max_steps", "seed", "n_starts", "data")
#: ``[fit] data``: where the peaks come from (:class:`monofit.formats.parameters.FitConfig`).
DATA_KINDS = ("auto", "measured", "simulated")
_FIT_PARAMETER_KEYS = ("fixed", "value", "min", "max", "prior")


class Probe(NamedTuple):
    """What the probe sees: the ``[measurement]`` keys a fit reads (:data:`PROBE_KEYS`).

    A tuple ``(visibility, detection_threshold)``, as :attr:`Scene.visibility` has always
    been, with the two names as attributes.

    Parameters
    ----------
    visibility : str
        Visibility rule, one of :data:`VISIBILITY_RULES` (default ``"vertical"``: weight
        sqrt(w0^2 + Z^2) of the normalised amplitudes; :mod:`monofit.inference.visibility`).
    detection_threshold : float
        A branch is detected at a wavenumber when its visibility weight is at least this,
        in [0, 1] (default 0.1).
    """

    visibility: str = DEFAULT_VISIBILITY
    detection_threshold: float = DEFAULT_DETECTION_THRESHOLD


@dataclass(frozen=True, eq=False)
class Measurement(PicklesReadOnlyFields):
    """How a scene's measurement is simulated: the generator's knobs of ``[measurement]``
    (``monofit synth``, ``synth-traces``, ``synth-all``, ``calibrate``).

    What the probe sees (``visibility``, ``detection_threshold``), which the fit reads as
    well as the generator, is not here but in :attr:`Scene.probe` (a :class:`Probe`).

    Parameters
    ----------
    k_rad_per_m : ndarray, shape (n,)
        Wavenumbers (rad/m), in the order of the file; k = 2 pi / wavelength when the file
        gives ``wavelengths_m``. Read-only.
    sigma_Hz : float
        1-sigma uncertainty of every peak frequency (Hz).
    seed : int or None
        Seed of the noise generator; None when the file gives none.
    wavelengths_m : ndarray, shape (n,), or None
        The grating periods (m) when the file gives ``wavelengths_m``, None when it gives
        ``k_rad_per_m``. Read-only.
    outlier_fraction : float
        Fraction of the kept peaks replaced by outliers, in [0, 1] (default 0).
    outlier_scale_Hz : float or None
        Standard deviation (Hz) of an outlier about its branch; None (not given) means
        10 ``sigma_Hz``.
    drop_fraction : float
        Fraction of the detected peaks dropped at random, in [0, 1) (default 0).
    write_branch_labels : bool
        Write the ``branch`` column (default False: branches unknown, as in real data).
    model : str or None
        Model the synthetic peaks are computed with, one of :data:`MODEL_NAMES`; None (not
        given) means the scene's ``[model] name``.
    trace_snr, trace_sampling_interval_s, trace_record_s, trace_bandwidth_Hz : float or None
        Settings of simulated traces (``monofit synth-traces``, :mod:`monofit.studies.
        synth_traces`): SNR, sampling interval (s), record length (s), detector corner
        frequency (Hz), each positive; None (not given): the defaults there.
    trace_sphere_weight : float or None
        Probe weight of the sphere tops in [0, 1]; None: the covered area fraction.
    leaky_lines : bool
        Synthetic peaks include the leaky lines above c_T k (quality factor >= 3), with
        frequency noise growing with the width and the ``fwhm_Hz`` / ``fwhm_sigma_Hz``
        columns (:mod:`monofit.studies.synth`); default False, which keeps the existing
        datasets bit for bit.
    dataset : str
        How ``monofit synth-all`` makes the scene's benchmark dataset, one of
        :data:`DATASET_PATHS`: ``"traces"`` (default: simulated traces, then the extraction,
        :func:`monofit.studies.synth_traces.peaks_through_traces`) or ``"direct"`` (the
        branches plus Gaussian noise, :func:`monofit.studies.synth.synthesize`).
    realism : str or None
        One of :data:`REALISMS`; None where the file does not give it.
    pump_radius_m, probe_radius_m, pump_duration_s, thermal_displacement : float or None
    reflectivity_ratio, heterodyne_phase_rad, thermal_diffusivity_m2_s : float or None
    spike_amplitude, pretrigger_s, pair_offset : float or None
        The simulated lab measurement (:data:`LAB_MEASUREMENT_KEYS`,
        :mod:`monofit.studies.lab_traces`): None where the file does not give the key. A
        scene with none of them (and no ``realism``) simulates the ideal trace.
    """

    k_rad_per_m: np.ndarray
    sigma_Hz: float
    seed: int | None = None
    wavelengths_m: np.ndarray | None = None
    outlier_fraction: float = 0.0
    outlier_scale_Hz: float | None = None
    drop_fraction: float = 0.0
    write_branch_labels: bool = False
    model: str | None = None
    trace_snr: float | None = None
    trace_sampling_interval_s: float | None = None
    trace_record_s: float | None = None
    trace_bandwidth_Hz: float | None = None
    trace_sphere_weight: float | None = None
    leaky_lines: bool = False
    dataset: str = "traces"
    realism: str | None = None
    pump_radius_m: float | None = None
    probe_radius_m: float | None = None
    pump_duration_s: float | None = None
    thermal_displacement: float | None = None
    reflectivity_ratio: float | None = None
    heterodyne_phase_rad: float | None = None
    thermal_diffusivity_m2_s: float | None = None
    spike_amplitude: float | None = None
    pretrigger_s: float | None = None
    pair_offset: float | None = None

    def __eq__(self, other: object) -> bool:
        """Field by field, the arrays element by element (a pickled copy equals its
        original)."""
        if not isinstance(other, Measurement):
            return NotImplemented
        for item in fields(self):
            a, b = getattr(self, item.name), getattr(other, item.name)
            if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
                if a is None or b is None or not np.array_equal(a, b):
                    return False
            elif a != b:
                return False
        return True

    __hash__ = None  # arrays inside: not hashable

    @property
    def lab_keys(self) -> tuple[str, ...]:
        """The keys of :data:`LAB_MEASUREMENT_KEYS` the scene gives (none: the ideal trace)."""
        return tuple(key for key in LAB_MEASUREMENT_KEYS if getattr(self, key) is not None)

    def __getattr__(self, name: str):
        if name in PROBE_KEYS:  # read before the probe's settings moved to Scene.probe
            raise AttributeError(
                f"`Measurement.{name}` is the probe's setting: read `Scene.probe.{name}` "
                "(the generator's knobs and what the probe sees are apart)")
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")


@dataclass(frozen=True)
class Scene(PicklesReadOnlyFields):
    """One physical sample plus how it is measured, as read from a scene file.

    Parameters
    ----------
    name : str
        Scene name: a label, one line of any text (its file name is :attr:`slug`).
    path : Path
        File the scene was read from.
    monolayer : monofit.models.Monolayer
        The physical system, contact stiffnesses included (N/m).
    model : str
        Model name from ``[model]``, one of :data:`MODEL_NAMES`; ``"auto"`` by default.
    measurement : Measurement or None
        The generator's keys of the ``[measurement]`` table (how to simulate it); None when
        the file has no such table, or one of the probe's settings only.
    contact : Mapping
        The validated ``[contact]`` table: ``work_of_adhesion_J_m2`` and
        ``sphere_work_of_adhesion_J_m2`` (J/m^2, None when not given; the sphere-sphere
        value defaults to the sphere-substrate one for interacting spheres) and each
        stiffness override the file gives (``K_N_N_per_m`` ..., N/m). Read-only.
    fit : monofit.formats.parameters.FitConfig or None
        The ``[fit]`` table; None when the file has none (every default applies).
    probe : Probe
        What the probe sees, as the fit (and the generator) read it: the ``[measurement]``
        table's visibility rule and detection threshold (:data:`PROBE_KEYS`), their defaults
        where it gives none or there is no table.
    probe_only : bool
        The ``[measurement]`` table gives only the probe's settings (a measured sample's
        scene: nothing to simulate, `measurement` is None).
    """

    name: str
    path: Path
    monolayer: Monolayer
    model: str = "auto"
    measurement: Measurement | None = None
    contact: Mapping[str, float | None] = field(
        default_factory=lambda: MappingProxyType({})
    )
    fit: FitConfig | None = None
    probe: Probe = field(default_factory=Probe)
    probe_only: bool = False

    def nothing_to_simulate(self, what: str) -> str:
        """The message (naming the file) of a command that needs ``[measurement]``'s grating
        periods on a scene without them; `what` ends it ("nothing to synthesize")."""
        if self.probe_only:
            return (f"{self.path}: its [measurement] gives only the probe's settings "
                    f"({', '.join(PROBE_KEYS)}), no measurement.wavelengths_m (or "
                    f"k_rad_per_m) and sigma_Hz: {what}")
        return f"{self.path}: no [measurement] table: {what}"

    @property
    def slug(self) -> str:
        """The file and folder name of the scene (:func:`monofit.formats.paths.slug` of
        its name): report folders, ``<slug>.csv`` of ``monofit synth-all``."""
        return slug(self.name)

    @property
    def visibility(self) -> Probe:
        """The probe's visibility rule and detection threshold (:attr:`probe`, a tuple)."""
        return self.probe


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene file.

    Parameters
    ----------
    path : str or Path
        The TOML scene file.

    Returns
    -------
    Scene

    Raises
    ------
    InputError
        The file is not valid TOML, or a key is unknown, missing, of the wrong type or
        outside physics. The message names the file, the dotted key and the value.
    OSError
        The file cannot be read.
    """
    path = check_input_file(path)  # a FIFO or a device would block read_bytes
    source = str(path)
    raw = path.read_bytes()
    raw = without_bom(raw)  # as the CSV readers do (monofit.formats.csv_text)
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise InputError(f"{source}: not valid TOML: not UTF-8 text ({exc})") from exc
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{source}: not valid TOML: {exc}") from exc
    except ValueError as exc:  # tomllib lets some through, e.g. a 5000-digit integer
        raise InputError(f"{source}: not valid TOML: {exc}") from exc

    top = _Table(source, "", data)
    top.require_known(
        ("name", "sphere", "substrate", "monolayer", "contact", "model", "measurement", "fit")
    )
    name = top.string("name")
    if any(unicodedata.category(c) in ("Cc", "Zl", "Zp") for c in name):
        raise top.error("name", name, "must be one line of text (no control characters)")

    sphere_table = top.table("sphere")
    sphere_table.require_known(("diameter_m", *_MATERIAL_KEYS, "diameter_spread"))
    diameter = sphere_table.real("diameter_m", _positive, "must be positive")
    sphere = _material(sphere_table)
    substrate_table = top.table("substrate")
    substrate_table.require_known((*_MATERIAL_KEYS, "layers"))
    substrate = _material(substrate_table)
    layers = _layers(substrate_table)
    particle = _particle(sphere_table, sphere, diameter)

    layer_table = top.table("monolayer")
    layer_table.require_known(("packing", "interacting", "area_per_sphere_m2"))
    interacting = layer_table.boolean("interacting")
    area = layer_table.real(
        "area_per_sphere_m2", _positive, "must be positive", required=False
    )
    if area is None or interacting:
        if "packing" not in layer_table.data:
            why = ("the sphere-sphere springs of interacting spheres act along the lattice's "
                   "neighbour directions" if interacting else
                   f"or give {layer_table.dotted('area_per_sphere_m2')}: isolated spheres need "
                   "only the area per sphere")
            raise InputError(f"{source}: {layer_table.dotted('packing')}: missing required "
                             f"key ({why})")
        packing = layer_table.choice("packing", tuple(PACKINGS))
    else:
        packing = (layer_table.choice("packing", tuple(PACKINGS), required=False)
                   or _PACKING_WITHOUT_LATTICE)
    if area is None:
        area = packing_area(packing, diameter)
    else:
        low, high = (limit * diameter * diameter for limit in AREA_LIMITS)
        if not low <= area <= high:
            raise InputError(
                f"{source}: {layer_table.dotted('area_per_sphere_m2')} = "
                f"{layer_table.data['area_per_sphere_m2']!r}: is {area / diameter**2:.3g} D^2 "
                f"with {sphere_table.dotted('diameter_m')} = {diameter!r}, outside "
                f"[{AREA_LIMITS[0]:.4g}, {AREA_LIMITS[1]:g}] D^2 (from the close-packed "
                "hexagonal layer to spheres 1000 diameters apart)")

    contact_table = top.table("contact")
    contact = _contact(contact_table, interacting)
    loss_factor = contact_table.real(
        "loss_factor", _non_negative, "must be non-negative", required=False) or 0.0
    monolayer = _monolayer(contact_table, contact, particle, half_space_of(substrate, layers),
                           area, packing, interacting, loss_factor=loss_factor,
                           **_spreads(sphere_table, contact_table))
    refuse_spreads("scene", monolayer, source, isolated=not interacting)

    model_table = top.table("model", required=False)
    model = "auto"
    if model_table is not None:
        model_table.require_known(("name",))
        model = model_table.choice("name", MODEL_NAMES, required=False) or "auto"

    measurement_table = top.table("measurement", required=False)
    probe_only = (measurement_table is not None
                  and set(measurement_table.data) <= set(PROBE_KEYS))
    measurement, probe = None, Probe()
    if probe_only:
        probe = _probe(measurement_table)
    elif measurement_table is not None:
        measurement, probe = _measurement(measurement_table, diameter)
        _check_film_thickness(substrate_table, layers, measurement)

    fit_table = top.table("fit", required=False)
    fit = None if fit_table is None else _fit(fit_table, interacting)

    return Scene(
        name=name,
        path=path,
        monolayer=monolayer,
        model=model,
        measurement=measurement,
        contact=MappingProxyType(contact),
        fit=fit,
        probe=probe,
        probe_only=probe_only,
    )


# --------------------------------------------------------------------------- the tables


def _material(table: _Table) -> Material:
    """The table's :class:`~monofit.models.Material`, whose bulk wave speeds (its ``c_T``
    and ``c_L``) lie within SPEED_LIMITS_M_PER_S."""
    density = table.real("density_kg_m3", _positive, "must be positive")
    youngs_modulus = table.real("youngs_modulus_Pa", _positive, "must be positive")
    nu = table.real("poisson_ratio", lambda nu: -1.0 < nu < 0.5, "must lie in (-1, 0.5)")
    try:
        material = Material(density=density, youngs_modulus=youngs_modulus, poisson_ratio=nu)
    except ValueError as exc:  # a derived modulus or speed out of the float range
        raise InputError(f"{table.source}: {_values(table, _MATERIAL_KEYS)}: {exc}") from exc
    low, high = SPEED_LIMITS_M_PER_S
    for speed, formula in ((material.c_T, "c_T = sqrt(E / (2 (1 + nu) rho))"),
                           (material.c_L, "c_L = c_T sqrt(2 (1 - nu) / (1 - 2 nu))")):
        if not low <= speed <= high:
            raise InputError(
                f"{table.source}: {_values(table, _MATERIAL_KEYS)}: the bulk wave speed "
                f"{formula} = {speed:.3g} m/s lies outside the [{low:g}, {high:g}] m/s of "
                "any solid (a unit mistake?)"
            )
    return material


def _values(table: _Table, keys) -> str:
    """``sphere.density_kg_m3 = 2200.0, ...`` for the `keys` of `table` it has."""
    return ", ".join(f"{table.dotted(key)} = {table.data[key]!r}" for key in keys
                     if key in table.data)


def _particle(table: _Table, sphere: Material, diameter: float) -> Sphere:
    """The :class:`~monofit.models.Sphere` of the ``[sphere]`` table: its mass and moment of
    inertia finite and positive (no underflow), else an InputError naming the diameter and
    density."""
    try:
        return Sphere(sphere, diameter)
    except ValueError as exc:
        raise InputError(f"{table.source}: {_values(table, ('diameter_m', 'density_kg_m3'))}: "
                         f"the sphere's {exc}") from exc


def _layers(table: _Table) -> tuple[Layer, ...]:
    """The validated ``[[substrate.layers]]`` films, top layer first (none: a bare
    half-space)."""
    value = table.data.get("layers", [])
    if not isinstance(value, list) or not all(isinstance(item, dict) for item in value):
        raise table.error("layers", value, "must be an array of tables ([[substrate.layers]])")
    layers = []
    for i, item in enumerate(value):
        layer = _Table(table.source, f"{table.dotted('layers')}[{i}]", item)
        layer.require_known(("thickness_m", *_MATERIAL_KEYS))
        thickness = layer.real("thickness_m", lambda h: h >= MIN_FILM_THICKNESS_M,
                               f"must be at least {MIN_FILM_THICKNESS_M:g} m (one atomic layer: "
                               "continuum elasticity describes nothing thinner; leave the "
                               "layer out for the bare substrate)")
        layers.append(Layer(thickness, _material(layer)))
    return tuple(layers)


def _spreads(sphere_table: _Table, contact_table: _Table) -> dict[str, float]:
    """``contact.stiffness_spread`` and ``sphere.diameter_spread`` (default 0): the
    monolayer's lognormal ensemble (:mod:`monofit.models.ensemble`); which spreads a scene
    takes is the ``"scene"`` row of :data:`monofit.formats.spreads.SPREAD_SUPPORT`."""
    spreads = {}
    for table, key in ((contact_table, "stiffness_spread"), (sphere_table, "diameter_spread")):
        limit = SPREAD_LIMITS[key]
        value = table.real(key, lambda v, limit=limit: 0.0 <= v < limit,
                           f"must lie in [0, {limit:g}) (a standard deviation of a logarithm)",
                           required=False)
        if value:
            spreads[key] = value
    return spreads


def _check_film_thickness(table: _Table, layers: tuple[Layer, ...],
                          measurement: Measurement) -> None:
    """Refuse a film thicker than :data:`monofit.models.layered.MAX_FILM_KH` / k at the
    scene's largest wavenumber (about 160 wavelengths): to the waves it is a half-space of
    its own material, and its guided modes and sublayers (of order k h) would make every
    solve hang."""
    k_max = float(np.max(measurement.k_rad_per_m))
    for index, layer in enumerate(layers):
        if k_max * layer.thickness > MAX_FILM_KH:
            raise table.error(
                f"layers[{index}].thickness_m", layer.thickness,
                f"the film is {k_max * layer.thickness / (2 * math.pi):.3g} wavelengths "
                f"thick at the shortest grating period ({2 * math.pi / k_max:.3g} m); at "
                f"most {MAX_FILM_KH:g} / k = {MAX_FILM_KH / k_max:.3g} m: a film this much "
                "thicker than the wavelength is a half-space of its own material to the "
                "waves; give its material as [substrate] instead")


def _contact(table: _Table, interacting: bool) -> dict[str, float | None]:
    """The validated ``[contact]`` table (see :attr:`Scene.contact`; its ``loss_factor`` is
    the monolayer's)."""
    table.require_known((*_ADHESION_KEYS, *_STIFFNESS_KEYS, "loss_factor", "stiffness_spread"))
    work = table.real(
        "work_of_adhesion_J_m2",
        _positive,
        "must be positive (zero adhesion gives K_N = 0: the spheres have no normal contact)",
        required=False,
    )
    sphere_work = table.real(
        "sphere_work_of_adhesion_J_m2", _non_negative, "must be non-negative", required=False
    )
    if sphere_work is not None and work is None:
        raise table.error(
            "sphere_work_of_adhesion_J_m2",
            sphere_work,
            f"needs {table.dotted('work_of_adhesion_J_m2')} as well "
            "(give the sphere-substrate stiffnesses as overrides if they are known)",
        )
    stiffness = {}
    for key in _STIFFNESS_KEYS:
        if key == "K_N_N_per_m":
            value = table.real(
                key, _positive, "must be positive (spheres with no normal contact float away)",
                required=False,
            )
        else:
            value = table.real(key, _non_negative, "must be non-negative", required=False)
        if value is not None:
            stiffness[key] = value

    if not interacting:
        for key in ("sphere_work_of_adhesion_J_m2", "G_N_N_per_m", "G_S_N_per_m"):
            if key in table.data:
                raise table.error(
                    key,
                    table.data[key],
                    "contradicts monolayer.interacting = false (isolated spheres have "
                    "G_N = G_S = 0)",
                )
    elif work is not None and sphere_work is None:
        sphere_work = work

    if work is None:
        needed = ["K_N_N_per_m", "K_S_N_per_m"]
        if interacting:
            needed += ["G_N_N_per_m", "G_S_N_per_m"]
        for key in needed:
            if key not in stiffness:
                raise InputError(
                    f"{table.source}: {table.dotted(key)}: missing required key (give it, or "
                    f"{table.dotted('work_of_adhesion_J_m2')} to derive the stiffnesses)"
                )
    return {"work_of_adhesion_J_m2": work, "sphere_work_of_adhesion_J_m2": sphere_work,
            **stiffness}


def _monolayer(
    table: _Table,
    contact: dict[str, float | None],
    particle: Sphere,
    half_space: HalfSpace,
    area: float,
    packing: str,
    interacting: bool,
    **ensemble: float,
) -> Monolayer:
    """The monolayer of a validated scene: springs from adhesion (against the substrate
    type's contact material, the top film where the substrate is coated), then the
    overrides; each spring finite (K_N positive) and each contact resonance sqrt(K / m) / 2 pi
    of the sphere (:meth:`~monofit.models.Sphere.spring_frequency`) finite and positive,
    else an InputError naming the ``[contact]`` values it came from. `ensemble`: the
    monolayer's ``loss_factor`` and spreads."""
    overrides = {
        attribute: contact[key] for key, attribute in _STIFFNESS_KEYS.items() if key in contact
    }
    work = contact["work_of_adhesion_J_m2"]
    springs = {"G_N": 0.0, "G_S": 0.0}  # _contact made sure the others are given
    if work is not None:
        try:
            derived = contact_stiffness(particle.material, half_space.contact_material,
                                        particle.diameter, work,
                                        contact["sphere_work_of_adhesion_J_m2"],
                                        interacting=interacting)
        except (ArithmeticError, ValueError) as exc:  # overflow or underflow in DMT/Mindlin
            raise InputError(f"{table.source}: {_values(table, _ADHESION_KEYS)}: the contact "
                             f"springs cannot be derived ({exc})") from exc
        springs = {name: getattr(derived, name) for name in ("K_N", "K_S", "G_N", "G_S")}
    springs.update(overrides)
    for name, value in springs.items():
        key = next(k for k, attribute in _STIFFNESS_KEYS.items() if attribute == name)
        if name in overrides:
            origin = f"{table.dotted(key)} = {table.data[key]!r}"
        else:
            keys = ("work_of_adhesion_J_m2" if name in ("K_N", "K_S")
                    else "sphere_work_of_adhesion_J_m2",)
            origin = (_values(table, keys) or _values(table, _ADHESION_KEYS)) + \
                " (with the materials and the diameter)"
        resonance = particle.spring_frequency(value)
        positive = value > 0 if name == "K_N" else value >= 0
        if not (positive and math.isfinite(value) and math.isfinite(resonance)
                and (resonance > 0 or value == 0)):
            raise InputError(
                f"{table.source}: {origin}: gives {name} = {value:.3g} N/m and the contact "
                f"resonance sqrt({name} / m) / 2 pi = {resonance:.3g} Hz, which must be "
                f"{'positive' if name == 'K_N' else 'non-negative'} and finite"
            )
    try:
        return Monolayer(particle.material, half_space, particle.diameter, area,
                         packing=packing, **springs, **ensemble)
    except ValueError as exc:  # a quantity the forward model derives, out of range
        raise InputError(f"{table.source}: {_values(table, (*_ADHESION_KEYS, *_STIFFNESS_KEYS))}"
                         f": {exc}") from exc


def check_wavenumbers(k: np.ndarray, diameter: float, what: str) -> None:
    """Refuse wavenumbers (rad/m) that are not finite or whose k D lies outside KD_LIMITS.

    Parameters
    ----------
    k : ndarray, shape (n,)
        Wavenumbers (rad/m).
    diameter : float
        Sphere diameter D (m).
    what : callable or str
        Names entry i for the message: ``what(i)`` (a callable) or ``f"{what}[{i}]"``.

    Raises
    ------
    InputError
        Naming the first offending entry, its value and k.
    """
    low, high = KD_LIMITS
    for index, value in enumerate(np.asarray(k, dtype=float)):
        kd = value * diameter
        if not (math.isfinite(value) and low <= kd <= high):
            label = what(index) if callable(what) else f"{what}[{index}] = {value!r}"
            raise InputError(
                f"{label}: gives k = {value:.3g} rad/m and k D = {kd:.3g} with the sphere "
                f"diameter D = {diameter!r} m, outside [{low:.3g}, {high:.3g}] (grating "
                "periods from D / 1000 to 1e6 D)"
            )


#: The keys of ``[measurement]`` that a fit reads (what the probe sees). A table with these
#: only is a measured sample's: nothing to simulate, no grating periods or sigma needed.
PROBE_KEYS = ("visibility", "detection_threshold")


def _probe(table: _Table) -> Probe:
    """The probe's visibility rule and detection threshold of a ``[measurement]`` table
    (:data:`PROBE_KEYS`), checked, with their defaults where not given: all of a table that
    gives nothing else, and a part of :func:`_measurement`."""
    threshold = table.real(
        "detection_threshold", _fraction,
        "must lie in [0, 1] (visibility weights of normalised amplitudes do)", required=False,
    )
    visibility = table.choice("visibility", VISIBILITY_RULES, required=False)
    return Probe(visibility or DEFAULT_VISIBILITY,
                 DEFAULT_DETECTION_THRESHOLD if threshold is None else threshold)


def _measurement(table: _Table, diameter: float) -> tuple[Measurement, Probe]:
    """A full ``[measurement]`` table: the generator's knobs and the probe's settings, each
    key checked in the order of the file format's table (docs: scene-file.md)."""
    table.require_known(_MEASUREMENT_KEYS)
    given = [key for key in ("wavelengths_m", "k_rad_per_m") if key in table.data]
    if len(given) == 2:
        raise InputError(
            f"{table.source}: {table.dotted('wavelengths_m')} = {table.data['wavelengths_m']!r} "
            f"and {table.dotted('k_rad_per_m')} = {table.data['k_rad_per_m']!r}: "
            "give one of them, not both"
        )
    if not given:
        raise InputError(
            f"{table.source}: {table.dotted('wavelengths_m')}: missing required key "
            f"(or {table.dotted('k_rad_per_m')})"
        )
    values = table.positive_array(given[0])
    wavelengths = None
    if given[0] == "wavelengths_m":
        wavelengths = values
        with np.errstate(over="ignore"):
            k = 2.0 * np.pi / values
        wavelengths.setflags(write=False)
    else:
        k = values
    check_wavenumbers(k, diameter, lambda i: (
        f"{table.source}: {table.dotted(given[0])}[{i}] = {table.data[given[0]][i]!r}"))
    k.setflags(write=False)

    outlier_fraction = table.real(
        "outlier_fraction", _fraction, "must lie in [0, 1]", required=False
    )
    outlier_scale = table.real("outlier_scale_Hz", _positive, "must be positive", required=False)
    if outlier_scale is not None and not outlier_fraction:
        raise table.error(
            "outlier_scale_Hz",
            outlier_scale,
            f"has no effect unless {table.dotted('outlier_fraction')} > 0",
        )
    probe = _probe(table)
    drop_fraction = table.real(
        "drop_fraction", lambda value: 0.0 <= value < 1.0,
        "must lie in [0, 1) (1 would drop every peak)", required=False,
    )
    trace = {f"trace_{name}": table.real(f"trace_{name}", _positive, "must be positive",
                                         required=False)
             for name in ("snr", "sampling_interval_s", "record_s", "bandwidth_Hz")}
    _check_trace_keys(table, trace)
    return Measurement(
        k_rad_per_m=k,
        sigma_Hz=table.real("sigma_Hz", _positive, "must be positive"),
        seed=table.integer("seed", _seed_range, _SEED_REASON, required=False),
        wavelengths_m=wavelengths,
        outlier_fraction=outlier_fraction or 0.0,
        outlier_scale_Hz=outlier_scale,
        drop_fraction=drop_fraction or 0.0,
        write_branch_labels=bool(table.boolean("write_branch_labels", required=False)),
        model=table.choice("model", MODEL_NAMES, required=False),
        **trace,
        trace_sphere_weight=table.real("trace_sphere_weight", _fraction, "must lie in [0, 1]",
                                       required=False),
        leaky_lines=bool(table.boolean("leaky_lines", required=False)),
        dataset=table.choice("dataset", DATASET_PATHS, required=False) or DATASET_PATHS[0],
        **_lab_measurement(table),
    ), probe


#: Smallest sine of ``measurement.heterodyne_phase_rad``: the acoustic (displacement) grating
#: is seen times sin(phase), and a trace without it has no line to scale by.
MIN_HETERODYNE_SINE = 0.05


def _lab_measurement(table: _Table) -> dict[str, Any]:
    """The keys of the simulated lab measurement (:data:`LAB_MEASUREMENT_KEYS`), each
    checked on its own; a thermal background (``realism = "lab"`` or any thermal key) needs
    the substrate's ``thermal_diffusivity_m2_s`` (a scene names no material to take it from).
    Their defaults are :mod:`monofit.studies.lab_traces`' (docs: synthetic.md)."""
    values: dict[str, Any] = {
        "realism": table.choice("realism", REALISMS, required=False),
        "pump_radius_m": table.real("pump_radius_m", _positive, "must be positive",
                                    required=False),
        "probe_radius_m": table.real("probe_radius_m", _non_negative, "must be >= 0",
                                     required=False),
        "pump_duration_s": table.real("pump_duration_s", _non_negative, "must be >= 0",
                                      required=False),
        "thermal_displacement": table.real("thermal_displacement", _non_negative,
                                           "must be >= 0", required=False),
        "reflectivity_ratio": table.real("reflectivity_ratio", lambda value: True, "",
                                         required=False),
        "heterodyne_phase_rad": table.real(
            "heterodyne_phase_rad", lambda value: math.sin(value) >= MIN_HETERODYNE_SINE,
            f"its sine must be at least {MIN_HETERODYNE_SINE} (the displacement grating, "
            f"the acoustic signal, is seen times sin(phase); the NEG record is the phase "
            f"plus pi)", required=False),
        "thermal_diffusivity_m2_s": table.real("thermal_diffusivity_m2_s", _positive,
                                               "must be positive", required=False),
        "spike_amplitude": table.real("spike_amplitude", _non_negative, "must be >= 0",
                                      required=False),
        "pretrigger_s": table.real("pretrigger_s", _non_negative, "must be >= 0",
                                   required=False),
        "pair_offset": table.real("pair_offset", lambda value: True, "", required=False),
    }
    thermal = values["realism"] == "lab" or any(
        values[key] is not None for key in ("thermal_displacement", "reflectivity_ratio",
                                            "heterodyne_phase_rad"))
    if thermal and values["thermal_diffusivity_m2_s"] is None:
        given = (f'{table.dotted("realism")} = "lab"' if values["realism"] == "lab" else
                 "a thermal key")
        raise InputError(
            f"{table.source}: {table.dotted('thermal_diffusivity_m2_s')}: missing required "
            f"key ({given} turns the thermal background on, which decays at the "
            f"substrate's thermal diffusivity, m^2/s; fused silica 8.5e-7)")
    return values


def _check_trace_keys(table: _Table, trace: dict[str, float | None]) -> None:
    """The ``trace_*`` keys that bound each other: a record of :data:`MIN_TRACE_SAMPLES` to
    :data:`MAX_TRACE_SAMPLES` sampling intervals, a finite noise level 1 / snr, and a
    detector (corner frequency f_c) that settles within the record, f_c T >= 1. Keys left
    out take defaults that depend on the grating period; ``monofit synth-traces`` checks
    those combinations when it forms its settings."""
    snr = trace["trace_snr"]
    if snr is not None and not math.isfinite(1.0 / snr):
        raise table.error("trace_snr", snr, "too small (the noise level 1 / snr overflows)")
    record, dt = trace["trace_record_s"], trace["trace_sampling_interval_s"]
    bandwidth = trace["trace_bandwidth_Hz"]
    if record is not None and dt is not None:
        n = record / dt
        if not MIN_TRACE_SAMPLES <= n <= MAX_TRACE_SAMPLES:
            raise InputError(
                f"{table.source}: {table.dotted('trace_record_s')} = {record!r} over "
                f"{table.dotted('trace_sampling_interval_s')} = {dt!r} gives {n:.4g} samples: "
                f"a simulated trace has from {MIN_TRACE_SAMPLES} to {MAX_TRACE_SAMPLES}")
    if record is not None and bandwidth is not None and bandwidth * record < 1.0:
        raise table.error("trace_bandwidth_Hz", bandwidth,
                          f"the detector is still rising at the end of the record "
                          f"({table.dotted('trace_record_s')} = {record!r}): it must be at "
                          f"least 1 / record = {1.0 / record:.3g} Hz")


def _fit(table: _Table, interacting: bool) -> FitConfig:
    """The validated ``[fit]`` table (see :class:`monofit.formats.parameters.FitConfig`)."""
    parameterisation = (
        table.choice("parameterisation", PARAMETERISATION_CHOICES, required=False) or "auto"
    )
    # "auto" compares the parameterisations: the tables of either may be given
    names = (*contact_parameters(parameterisation, interacting), *NUISANCE_PARAMETERS,
             *_fit_spread_names(interacting), *SUBSTRATE_PARAMETERS, *FILM_PARAMETERS)
    for key, value in table.data.items():
        if key in _FIT_KEYS or key in names:
            continue
        if key in PARAMETER_TABLE:
            reason = (
                f"not a parameter of fit.parameterisation = {parameterisation!r}"
                + ("" if interacting else " for isolated spheres (monolayer.interacting = false)")
                + f" (parameters: {', '.join(names)})"
            )
        else:
            reason = (f"unknown key (allowed here: {', '.join(_FIT_KEYS)}, or a table "
                      f"[fit.NAME] for NAME one of {', '.join(names)})")
        raise table.error(key, value, reason)

    jitter = table.data.get("jitter", "auto")
    if not (isinstance(jitter, bool) or jitter == "auto"):
        raise table.error("jitter", jitter, 'must be true, false or "auto"')
    n_walkers = table.integer("n_walkers", lambda n: n >= 4 and n % 2 == 0,
                              "must be an even integer >= 4", required=False)
    max_steps = table.integer("max_steps", lambda n: n >= 1, "must be positive", required=False)
    n_starts = table.integer("n_starts", lambda n: n >= 1, "must be positive", required=False)
    seed = table.integer("seed", _seed_range, _SEED_REASON, required=False)
    data = table.choice("data", DATA_KINDS, required=False) or "auto"
    parameters = {}
    for name in names:
        sub = table.table(name, required=False)
        if sub is not None:
            parameters[name] = _fit_parameter(sub, name)
    defaults = FitConfig()
    return FitConfig(
        parameterisation=parameterisation,
        jitter=None if jitter == "auto" else jitter,
        n_walkers=n_walkers,
        max_steps=defaults.max_steps if max_steps is None else max_steps,
        seed=seed,
        n_starts=defaults.n_starts if n_starts is None else n_starts,
        parameters=MappingProxyType(parameters),
        data=data,
    )


def _fit_spread_names(interacting: bool) -> tuple[str, ...]:
    """``[fit.stiffness_spread]``: the contact stiffness spread as a fit parameter, for
    isolated spheres (:mod:`monofit.inference.params`)."""
    return () if interacting else SPREAD_PARAMETERS


def _fit_parameter(table: _Table, name: str) -> ParameterConfig:
    """One ``[fit.NAME]`` table; numbers are in the parameter's unit."""
    table.require_known(_FIT_PARAMETER_KEYS)
    positive = PARAMETER_TABLE[name].positive
    check, reason = ((_positive, "must be positive") if positive else
                     (lambda v: 0.0 <= v < 1.0, "must lie in [0, 1)"))
    fixed = table.boolean("fixed", required=False)
    value = table.real("value", check, reason, required=False)
    low = table.real("min", check if positive else _non_negative, reason, required=False)
    high = table.real("max", check, reason, required=False)
    prior = _prior_config(table) if "prior" in table.data else None
    if fixed:
        for key in ("min", "max", "prior"):
            if key in table.data:
                raise table.error(key, table.data[key], "has no effect when fixed = true")
    if low is not None and high is not None and not low < high:
        raise table.error("max", high, f"must be above {table.dotted('min')} = {low!r}")
    if value is not None and not fixed and (
            (low is not None and value < low) or (high is not None and value > high)):
        raise table.error("value", value,
                          f"start value outside [min, max] = [{low!r}, {high!r}]")
    return ParameterConfig(name=name, fixed=fixed, value=value, min=low, max=high, prior=prior)


def _prior_config(table: _Table) -> PriorConfig:
    """``prior = "uniform" | "log-uniform"`` or ``{distribution = "normal", mean, sd}`` or
    ``{distribution = "log-normal", median, sd_ln}``."""
    value = table.data["prior"]
    if isinstance(value, str):
        if value not in ("uniform", "log-uniform"):
            raise table.error(
                "prior", value,
                'must be "uniform", "log-uniform", or an inline table '
                '{distribution = "normal", mean = ..., sd = ...} or '
                '{distribution = "log-normal", median = ..., sd_ln = ...}',
            )
        if (value == "log-uniform" and not PARAMETER_TABLE[table.prefix.split(".")[-1]].positive
                and "min" not in table.data):
            raise table.error("prior", value,
                              "needs a positive min (log-uniform from 0 is improper)")
        return PriorConfig(value)
    sub = table.table("prior")
    kind = sub.choice("distribution", tuple(k for k in PRIOR_KINDS if "normal" in k))
    if kind == "normal":
        sub.require_known(("distribution", "mean", "sd"))
        return PriorConfig(kind, sub.real("mean", math.isfinite, "must be finite"),
                           sub.real("sd", _positive, "must be positive"))
    sub.require_known(("distribution", "median", "sd_ln"))
    return PriorConfig(kind, sub.real("median", _positive, "must be positive"),
                       sub.real("sd_ln", _positive, "must be positive"))


# --------------------------------------------------------------------------- validation


def _positive(value: float) -> bool:
    return value > 0


def _non_negative(value: float) -> bool:
    return value >= 0


_SEED_REASON = f"must be an integer from 0 to {MAX_SEED} (what a peaks file's seed holds)"


def _seed_range(value: int) -> bool:
    return 0 <= value <= MAX_SEED


def _fraction(value: float) -> bool:
    return 0.0 <= value <= 1.0


def _is_real(value: Any) -> bool:
    """True for a TOML integer or float (a TOML boolean is not a number)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


_MISSING = object()


@dataclass(frozen=True)
class _Table:
    """One table of a scene file, with the file name and dotted prefix its errors need."""

    source: str
    prefix: str
    data: Mapping[str, Any]

    def dotted(self, key: str) -> str:
        return f"{self.prefix}.{key}" if self.prefix else key

    def error(self, key: str, value: Any, reason: str) -> InputError:
        return InputError(f"{self.source}: {self.dotted(key)} = {value!r}: {reason}")

    def require_known(self, allowed: tuple[str, ...]) -> None:
        for key, value in self.data.items():
            if key not in allowed:
                raise self.error(
                    key, value, f"unknown key (allowed here: {', '.join(allowed)})"
                )

    def _get(self, key: str, required: bool) -> Any:
        if key in self.data:
            return self.data[key]
        if required:
            raise InputError(f"{self.source}: {self.dotted(key)}: missing required key")
        return _MISSING

    def table(self, key: str, *, required: bool = True) -> _Table | None:
        value = self._get(key, required)
        if value is _MISSING:
            return None
        if not isinstance(value, dict):
            raise self.error(key, value, "must be a table")
        return _Table(self.source, self.dotted(key), value)

    def string(self, key: str, *, required: bool = True) -> str | None:
        value = self._get(key, required)
        if value is _MISSING:
            return None
        if not isinstance(value, str):
            raise self.error(key, value, "must be a string")
        if not value.strip():
            raise self.error(key, value, "must not be empty")
        return value

    def choice(self, key: str, allowed: tuple[str, ...], *, required: bool = True) -> str | None:
        value = self._get(key, required)
        if value is _MISSING:
            return None
        if not isinstance(value, str):
            raise self.error(key, value, "must be a string")
        if value not in allowed:
            raise self.error(key, value, f"must be one of {', '.join(allowed)}")
        return value

    def boolean(self, key: str, *, required: bool = True) -> bool | None:
        value = self._get(key, required)
        if value is _MISSING:
            return None
        if not isinstance(value, bool):
            raise self.error(key, value, "must be true or false")
        return value

    def real(
        self,
        key: str,
        check: Callable[[float], bool],
        reason: str,
        *,
        required: bool = True,
    ) -> float | None:
        """A finite number that passes `check` (an integer is accepted as a float)."""
        value = self._get(key, required)
        if value is _MISSING:
            return None
        return self._checked_real(key, value, check, reason)

    def _checked_real(
        self, key: str, value: Any, check: Callable[[float], bool], reason: str
    ) -> float:
        if not _is_real(value):
            raise self.error(key, value, "must be a number")
        try:
            finite = math.isfinite(value)
        except OverflowError:  # a TOML integer beyond the float range
            finite = False
        if not finite:
            raise self.error(key, value, "must be finite")
        if not check(value):
            raise self.error(key, value, reason)
        return float(value)

    def integer(
        self,
        key: str,
        check: Callable[[int], bool],
        reason: str,
        *,
        required: bool = True,
    ) -> int | None:
        value = self._get(key, required)
        if value is _MISSING:
            return None
        if not isinstance(value, int) or isinstance(value, bool):
            raise self.error(key, value, "must be an integer")
        if not check(value):
            raise self.error(key, value, reason)
        return value

    def positive_array(self, key: str) -> np.ndarray:
        """A non-empty array of finite positive numbers, shape (n,)."""
        value = self._get(key, True)
        if not isinstance(value, list) or not value:
            raise self.error(key, value, "must be a non-empty array of positive numbers")
        for index, item in enumerate(value):
            self._checked_real(f"{key}[{index}]", item, _positive, "must be positive")
        return np.array(value, dtype=float)
