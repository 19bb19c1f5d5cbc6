"""Synthetic dispersion peaks that look like a transient-grating measurement.

:func:`synthesize` turns a scene into :class:`~monofit.formats.peaks.Peaks` the way a measurement
does, from the scene's true parameters and its ``[measurement]`` table:

1. solve the forward model (``measurement.model``, else the scene's ``[model] name``;
   ``"auto"`` means the most complete model that applies,
   `monofit.inference.model_choice.most_complete_model`: ``elastic-discrete`` for interacting
   spheres, ``elastic-full`` for isolated ones) at the wavenumbers of the grating periods;
2. keep, at each wavenumber, the branches a probe of vertical motion sees: those whose
   visibility weight (:mod:`monofit.inference.visibility`; default rule ``"vertical"``, weight
   sqrt(w0^2 + Z^2) of the normalised amplitudes) is at least
   ``measurement.detection_threshold`` (default 0.1). Nearly horizontal and rotational
   modes are missing, as in real data;
3. add Gaussian noise N(0, ``sigma_Hz``) to each frequency;
4. drop ``round(drop_fraction * n)`` of the n detected peaks at random (at least one peak
   is kept);
5. replace ``round(outlier_fraction * n_kept)`` of the kept peaks by outliers
   ``|f_true + N(0, outlier_scale_Hz)|`` (default scale 10 ``sigma_Hz``); an outlier's
   branch label is -1 (it lies on no branch);
6. round every frequency to a resolution of the largest power of ten not above
   ``sigma_Hz / 1000`` (a thousandth of the noise: statistically nothing, but it keeps the
   committed datasets independent of the last bits of the root finder), and sort the peaks
   by grating period (scene order) and frequency.

Leaky lines (``measurement.leaky_lines = true``; default false)
---------------------------------------------------------------
Step 1 is then the leaky solve (`monofit.models.solve(..., leaky=True)`): complex branch
frequencies f_b, Re f_b the line frequency, Im f_b >= 0 its half width (Hz), the leaky lines
above c_T k included (the model must have leaky branches: elastic models and ``stitched``,
bare or with films). Step 2 keeps a branch when its visibility weight (moduli of the complex
amplitudes) reaches the threshold *and* its quality factor Q = Re f / FWHM = Re f / (2 Im f)
is at least :data:`monofit.inference.visibility.MIN_QUALITY_FACTOR` = 3 (a broader line is no
peak). Step 3's noise grows with the width, by the Cramer-Rao bound of a damped sinusoid
A exp((i omega - gamma) t) in white noise over the record [0, T]: with the amplitude and
phase unknown,

    var(omega) = var(gamma) = (N0 / 2 A^2) / (T^3 mu(gamma T)),
    mu(x) = m2 - m1^2 / m0,   m_n = int_0^1 tau^n exp(-2 x tau) d tau,

(the Fisher information splits into the blocks (phase, omega) and (log amplitude, gamma),
equal by the analyticity of the signal in omega + i gamma, so the two bounds are equal and
uncorrelated). mu(0) = 1/12, mu(x) -> 1/(8 x^3) for x >> 1. ``sigma_Hz`` is read as the
uncertainty of an undamped line over the record, so a line of decay rate gamma = 2 pi Im f
gets

    sigma_f = sigma_Hz * sqrt(mu(0) / mu(gamma T))       (:func:`frequency_noise_factor`),

1 for a bound line, sqrt(2/3) (gamma T)^(3/2) for gamma T >> 1; T the record length of
simulated traces (``measurement.trace_record_s``, else :func:`record_length_s`: 60 Rayleigh
periods at that k, in [50, 400] ns at micrometre periods). Each peak's ``sigma_Hz`` column is
its own sigma_f, the measured width ``fwhm_Hz`` = 2 Im f + N(0, 2 sigma_f) (FWHM = gamma /
pi, so its sigma is twice that of the frequency), ``fwhm_sigma_Hz`` = 2 sigma_f; widths are
rounded like the frequencies. These noise draws come after all the others.

The key is opt-in so that the committed benchmark datasets, made without it, stay
reproducible bit for bit from their scenes and seeds: with it the detected branches, the
noise widths and the random draws all change.

Branch labels (the model's branch index, 0 = lowest at that k) are written only when
``measurement.write_branch_labels`` is true. The peaks carry the scene name, the model, the
seed and the true stiffnesses ``K_N_N_per_m``, ``K_S_N_per_m``, ``G_N_N_per_m``,
``G_S_N_per_m`` (N/m), plus ``work_of_adhesion_J_m2`` and ``sphere_work_of_adhesion_J_m2``
(J/m^2) when the scene gives them, ``stiffness_spread`` when it has a spread, and the
substrate's (and films') speeds and thicknesses when its ``[fit]`` makes any of them a
nuisance parameter, so a fit can report truth beside its estimate.

The only randomness is a :class:`numpy.random.Generator` (``default_rng(seed)``); the same
scene and seed give the same peaks, bit for bit. ``monofit synth-all`` (or
``python -m monofit synth-all``) regenerates every benchmark dataset.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..formats.parameters import FILM_PARAMETERS, SUBSTRATE_PARAMETERS
from ..formats.peaks import UNKNOWN_BRANCH, Peaks
from ..formats.scene import Scene
from ..formats.spreads import refuse_spreads
from ..inference.likelihood import has_leaky_branches
from ..inference.model_choice import most_complete_model
from ..inference.visibility import MIN_QUALITY_FACTOR, visibility_weight
from ..models import MODELS, Dispersion, resonances, solve
from ..models.ensemble import equivalent_stiffness_spread

__all__ = [
    "Synthesis",
    "frequency_noise_factor",
    "record_length_s",
    "synthesis_model",
    "synthesize",
    "spread_truth",
    "substrate_truth",
    "synthesize_detail",
    "true_branches",
    "true_parameters",
]

logger = logging.getLogger(__name__)

#: Default outlier spread, in units of ``sigma_Hz``.
DEFAULT_OUTLIER_SCALE_SIGMAS = 10.0
#: Gauss-Legendre nodes of the moments m_n (exact to rounding for gamma T below the switch).
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(64)
#: Above this gamma T the moments take their large-x form (error ~ exp(-2 x)).
_LARGE_DECAY = 20.0


def frequency_noise_factor(decay_times_record) -> np.ndarray:
    """sqrt(mu(0) / mu(x)): how much the Cramer-Rao frequency uncertainty of a damped
    sinusoid grows over that of an undamped one, x = gamma T (module docstring).

    Parameters
    ----------
    decay_times_record : array_like
        x = gamma T >= 0: amplitude decay rate (1/s) times record length (s).

    Returns
    -------
    ndarray, same shape
        >= 1; 1 at x = 0, sqrt(2/3) x^(3/2) for x >> 1.
    """
    x = np.asarray(decay_times_record, dtype=float)
    if not np.all(np.isfinite(x) & (x >= 0)):
        raise ValueError(f"`decay_times_record` must be finite and >= 0, got {x!r}")
    tau = 0.5 * (_NODES + 1.0)
    small = np.minimum(x, _LARGE_DECAY)[..., None]
    kernel = 0.5 * _WEIGHTS * np.exp(-2.0 * small * tau)
    m0, m1, m2 = (np.sum(kernel * tau ** n, axis=-1) for n in range(3))
    mu = np.where(x > _LARGE_DECAY, 1.0 / (8.0 * np.maximum(x, 1.0) ** 3),
                  m2 - m1 * m1 / m0)
    return np.sqrt((1.0 / 12.0) / mu)


def record_length_s(scene: Scene, k: float) -> float:
    """Record length T (s) of a measurement of `scene` at wavenumber `k` (rad/m):
    ``measurement.trace_record_s``, else 60 Rayleigh periods, clipped to [50, 400] tau (the
    simulated traces' default, `monofit.studies.synth_traces`).

    tau = max(1 ns, the Rayleigh period at the scene's largest wavenumber): 1 ns for the
    micrometre periods of a transient-grating set-up (records of 50 to 400 ns), and the
    clip follows the scene's frequencies where they are far lower (the kHz lines of
    millimetre beads at centimetre periods: tau = 6.5 us, records of 0.3 to 2.6 ms, where a
    clip in ns would hold no sample).
    """
    measurement = scene.measurement
    if measurement is not None and measurement.trace_record_s is not None:
        return float(measurement.trace_record_s)
    c_R = resonances(scene.monolayer)["c_R_m_per_s"]
    k_top = k if measurement is None else max(k, float(np.max(measurement.k_rad_per_m)))
    tau = max(1e-9, 2 * math.pi / (c_R * k_top))
    return float(np.clip(60.0 * 2 * math.pi / (c_R * k), 50 * tau, 400 * tau))


@dataclass(frozen=True, eq=False)
class Synthesis:
    """Synthetic peaks and how each came about (for tests and diagnostics).

    Attributes
    ----------
    peaks : Peaks
        What :func:`synthesize` returns.
    f_true_Hz : ndarray, shape (n,)
        The true branch frequency under each peak (Hz), in the order of `peaks`.
    branch : ndarray of int, shape (n,)
        The model branch index of each peak (0 = lowest at that k), whether or not the
        labels are written.
    outlier : ndarray of bool, shape (n,)
        True where the peak was replaced by an outlier.
    n_detected : int
        Peaks detected before any was dropped.
    n_dropped : int
        Peaks dropped.
    """

    peaks: Peaks
    f_true_Hz: np.ndarray
    branch: np.ndarray
    outlier: np.ndarray
    n_detected: int
    n_dropped: int


def synthesis_model(scene: Scene) -> str:
    """The model synthetic peaks of `scene` are computed with (``auto`` resolved).

    Raises
    ------
    InputError
        The scene names a model that :func:`monofit.models.solve` cannot run (yet).
    """
    measurement = scene.measurement
    requested = (measurement.model if measurement is not None else None) or scene.model
    if requested == "auto":
        # The truth is the most complete model (what an automatic fit compares against).
        model = most_complete_model(scene.monolayer)
        logger.debug("model 'auto' -> %r for synthesis", model)
        return model
    if requested not in MODELS:
        raise InputError(
            f"{scene.path}: model {requested!r} is not available yet for synthesis "
            f"(available: {', '.join(MODELS)})"
        )
    return requested


def true_parameters(scene: Scene) -> dict[str, float]:
    """The true parameters of `scene` recorded with synthetic peaks.

    Returns
    -------
    dict
        ``K_N_N_per_m``, ``K_S_N_per_m``, ``G_N_N_per_m``, ``G_S_N_per_m`` (N/m), and
        ``work_of_adhesion_J_m2``, ``sphere_work_of_adhesion_J_m2`` (J/m^2) where given;
        ``stiffness_spread`` when the scene has a spread (:func:`spread_truth`); the
        substrate's and films' speeds and thicknesses when the scene's ``[fit]`` frees any of
        them (:func:`substrate_truth`). Each key is the name of the fit parameter it is the
        truth of, so a fit reports it beside its estimate.
    """
    monolayer = scene.monolayer
    truth = {
        "K_N_N_per_m": monolayer.K_N,
        "K_S_N_per_m": monolayer.K_S,
        "G_N_N_per_m": monolayer.G_N,
        "G_S_N_per_m": monolayer.G_S,
    }
    for key in ("work_of_adhesion_J_m2", "sphere_work_of_adhesion_J_m2"):
        value = scene.contact.get(key)
        if value is not None:
            truth[key] = value
    truth.update(spread_truth(scene))
    truth.update(substrate_truth(scene))
    return truth


def spread_truth(scene: Scene) -> dict[str, float]:
    """``stiffness_spread``: the sd of ln K the fit reads, when the scene has a spread.

    A diameter spread s_D makes, to first order, the lines of a stiffness spread
    (7/3) s_D (:func:`monofit.models.ensemble.equivalent_stiffness_spread`), so the truth of
    the fit's one spread parameter is the equivalent sqrt(s_K^2 + (7/3)^2 s_D^2). Empty
    without a spread (the ideal scenes' truth lines stay as they were).
    """
    monolayer = scene.monolayer
    spread = equivalent_stiffness_spread(monolayer.stiffness_spread, monolayer.diameter_spread)
    return {"stiffness_spread": float(spread)} if spread > 0 else {}


def substrate_truth(scene: Scene) -> dict[str, float]:
    """The substrate's and the films' true values, under the names of their fit parameters.

    ``substrate_c_L_m_per_s``, ``substrate_c_T_m_per_s`` (m/s) of the half-space and, per
    film N of ``[[substrate.layers]]`` (1 the top one), ``film_N_thickness_m`` (m),
    ``film_N_c_L_m_per_s``, ``film_N_c_T_m_per_s`` (m/s): the scene's ``[substrate]``, of
    which the traces are made. Recorded when the scene's ``[fit]`` makes any of them a
    nuisance parameter (then the fit's priors carry the nominal values and the scene the
    truth); empty otherwise, so that the datasets of scenes without such tables keep their
    truth lines.
    """
    config = scene.fit
    names = set(config.parameters) if config is not None else set()
    if not names & set(SUBSTRATE_PARAMETERS + FILM_PARAMETERS):
        return {}
    monolayer = scene.monolayer
    truth = {"substrate_c_L_m_per_s": float(monolayer.substrate.c_L),
             "substrate_c_T_m_per_s": float(monolayer.substrate.c_T)}
    for n, layer in enumerate(monolayer.layers, start=1):
        truth[f"film_{n}_thickness_m"] = float(layer.thickness)
        truth[f"film_{n}_c_L_m_per_s"] = float(layer.material.c_L)
        truth[f"film_{n}_c_T_m_per_s"] = float(layer.material.c_T)
    return truth


def synthesize(
    scene: Scene, rng: np.random.Generator | None = None, *, seed: int | None = None
) -> Peaks:
    """Synthetic peaks of `scene`, as a measurement would give them (module docstring).

    Parameters
    ----------
    scene : Scene
        Must have a ``[measurement]`` table.
    rng : numpy.random.Generator, optional
        Source of the noise. Default: ``numpy.random.default_rng(seed)``.
    seed : int, optional
        Seed replacing ``measurement.seed`` (not with `rng`). With neither a seed nor
        `rng` the noise is not reproducible.

    Returns
    -------
    Peaks
        ``k_rad_per_m`` (and ``wavelength_m`` when the scene gives grating periods),
        ``f_Hz``, ``sigma_Hz`` (the scene's sigma), ``branch`` (labels, or all unknown),
        ``truth``, ``scene``, ``model``, ``seed`` (None when `rng` is given) and notes on
        how the peaks were made.

    Raises
    ------
    InputError
        The scene has no ``[measurement]``, names an unavailable model, or no branch is
        visible at any of its wavenumbers.
    monofit.models.DispersionError
        The forward model failed.
    """
    return synthesize_detail(scene, rng, seed=seed).peaks


def synthesize_detail(
    scene: Scene, rng: np.random.Generator | None = None, *, seed: int | None = None
) -> Synthesis:
    """Like :func:`synthesize`, with the true frequency, branch and outlier flag of each peak."""
    measurement = scene.measurement
    if measurement is None:
        raise InputError(scene.nothing_to_simulate("nothing to synthesize"))
    if rng is not None and seed is not None:
        raise ValueError("give `rng` or `seed`, not both")
    if seed is not None and (not isinstance(seed, (int, np.integer)) or seed < 0):
        raise ValueError(f"`seed` must be a non-negative integer, got {seed!r}")
    _refuse_spread(scene)
    model = synthesis_model(scene)
    leaky = measurement.leaky_lines
    if leaky and not has_leaky_branches(model, scene.monolayer):
        raise InputError(f"{scene.path}: measurement.leaky_lines = true needs a model with "
                         f"leaky branches (elastic or stitched); {model!r} "
                         "has none here")
    dispersion = solve(scene.monolayer, measurement.k_rad_per_m, model=model, leaky=leaky)

    probe = scene.probe
    weight = visibility_weight(dispersion.modes, probe.visibility)
    with np.errstate(invalid="ignore"):
        visible = weight >= probe.detection_threshold  # NaN (no root): False
        if leaky:
            f_line = dispersion.f_Hz
            visible &= f_line.real >= MIN_QUALITY_FACTOR * 2.0 * f_line.imag
    rows, branches = np.nonzero(visible)  # by wavenumber (scene order), then branch
    n = len(rows)
    if n == 0:
        raise InputError(
            f"{scene.path}: no branch has {probe.visibility!r} visibility weight >= "
            f"measurement.detection_threshold = {probe.detection_threshold!r} at any "
            "measured wavenumber: no peaks"
        )
    f_true = dispersion.f_Hz[rows, branches]
    half_true = f_true.imag if leaky else np.zeros(n)
    f_true = f_true.real if leaky else f_true

    if rng is None:
        used_seed = measurement.seed if seed is None else int(seed)
        rng = np.random.default_rng(used_seed)
    else:
        used_seed = None
    sigma = measurement.sigma_Hz
    sigma_line = np.full(n, sigma)
    if leaky:
        record = np.array([record_length_s(scene, k) for k in dispersion.k[rows]])
        sigma_line = sigma * frequency_noise_factor(2.0 * math.pi * half_true * record)
        noise = rng.normal(0.0, sigma_line, n)
    else:
        noise = rng.normal(0.0, sigma, n)
    n_dropped = min(_round_half_up(measurement.drop_fraction * n), n - 1)
    kept = np.sort(rng.choice(n, size=n - n_dropped, replace=False))
    n_kept = len(kept)
    n_outliers = _round_half_up(measurement.outlier_fraction * n_kept)
    outlier_positions = rng.choice(n_kept, size=n_outliers, replace=False)
    scale = measurement.outlier_scale_Hz
    if scale is None:
        scale = DEFAULT_OUTLIER_SCALE_SIGMAS * sigma
    offsets = rng.normal(0.0, scale, n_outliers)

    fwhm = None
    if leaky:  # after every other draw (module docstring)
        fwhm = 2.0 * half_true + rng.normal(0.0, 2.0 * sigma_line, n)
        fwhm, half_true, sigma_line = fwhm[kept], half_true[kept], sigma_line[kept]
    rows, branches, f_true = rows[kept], branches[kept], f_true[kept]
    f = f_true + noise[kept]
    f[outlier_positions] = np.abs(f_true[outlier_positions] + offsets)
    outlier = np.zeros(n_kept, dtype=bool)
    outlier[outlier_positions] = True
    decimals = -math.floor(math.log10(sigma / 1000.0))
    f = np.array([round(float(value), decimals) for value in f])

    order = np.lexsort((f, rows))
    rows, branches, f_true, f, outlier = (
        rows[order], branches[order], f_true[order], f[order], outlier[order])
    if leaky:
        fwhm = np.array([round(float(value), decimals) for value in fwhm[order]])
        sigma_line = np.array([round(float(value), decimals) for value in sigma_line[order]])
    labels = np.where(outlier, UNKNOWN_BRANCH, branches)
    wavelengths = measurement.wavelengths_m
    notes = (
        f"synthetic peaks of scene file {scene.path.name} (monofit synth)",
        f"detected: {probe.visibility!r} visibility weight >= "
        f"{probe.detection_threshold!r}: {n} of the "
        f"{int(np.count_nonzero(~np.isnan(dispersion.omega)))} branch frequencies at "
        f"{len(dispersion.k)} wavenumbers",
        f"noise: Gaussian, sigma_Hz = {sigma!r}; f_Hz rounded to {10.0 ** -decimals:g} Hz",
        f"dropped: {n_dropped} of {n}; outliers: {n_outliers} of {n_kept}"
        + (f" (outlier_scale_Hz = {scale!r})" if n_outliers else ""),
    )
    if leaky:
        notes += (
            f"leaky lines: leaky solve, lines with Re f / FWHM >= {MIN_QUALITY_FACTOR:g}; "
            f"{int(np.count_nonzero(half_true > 0))} of {n_kept} peaks have a width; "
            "sigma_Hz per peak = sigma * sqrt(mu(0) / mu(gamma T)) (Cramer-Rao, damped "
            "sinusoid); fwhm_Hz = 2 Im f + N(0, 2 sigma_Hz), fwhm_sigma_Hz = 2 sigma_Hz",
        )
    peaks = Peaks(
        k_rad_per_m=dispersion.k[rows],
        f_Hz=f,
        sigma_Hz=sigma_line if leaky else np.full(n_kept, sigma),
        fwhm_Hz=fwhm,
        fwhm_sigma_Hz=2.0 * sigma_line if leaky else None,
        branch=labels if measurement.write_branch_labels else None,
        wavelength_m=None if wavelengths is None else wavelengths[rows],
        truth=true_parameters(scene),
        scene=scene.name,
        model=model,
        seed=used_seed,
        notes=notes,
        origin="simulated",
    )
    return Synthesis(
        peaks=peaks,
        f_true_Hz=f_true,
        branch=branches,
        outlier=outlier,
        n_detected=n,
        n_dropped=n_dropped,
    )


def _refuse_spread(scene: Scene) -> None:
    """Synthetic peaks are the branches of identical spheres: a scene with a spread is
    simulated by its traces instead (``monofit synth-traces``, the averaged response; the
    ``"synth"`` row of :data:`monofit.formats.spreads.SPREAD_SUPPORT`)."""
    refuse_spreads("synth", scene.monolayer, str(scene.path))


def true_branches(scene: Scene, k_max: float, n: int = 600, *, leaky: bool = False) -> Dispersion:
    """The true branches of `scene` on an even grid, for plots.

    Parameters
    ----------
    scene : Scene
    k_max : float
        Largest wavenumber (rad/m); the grid is k_max / n, 2 k_max / n, ..., k_max.
    n : int
        Number of wavenumbers.
    leaky : bool
        The leaky solve (complex frequencies, `monofit.models.solve`).

    Returns
    -------
    monofit.models.Dispersion
        Of the synthesis model (:func:`synthesis_model`), the model the peaks come from.
    """
    if not (math.isfinite(k_max) and k_max > 0):
        raise ValueError(f"`k_max` must be positive and finite (rad/m), got {k_max!r}")
    if n < 2:
        raise ValueError(f"`n` must be at least 2, got {n!r}")
    k = k_max * np.arange(1, n + 1) / n
    return solve(scene.monolayer, k, model=synthesis_model(scene), leaky=leaky)


def _round_half_up(value: float) -> int:
    return int(math.floor(value + 0.5))


# --------------------------------------------------------------------------- datasets
