"""Simulated transient-grating traces of a scene, from the surface response.

One trace per grating period of the scene's ``[measurement]``. The signal model, stated:

Excitation
    The pump is absorbed in a thin surface layer and heats a grating of wavenumber k that
    stays hot for much longer than an acoustic period (thermal diffusion, rate D k^2, is
    slow), so the thermal-expansion stress it applies is a *step*: a vertical surface stress
    sigma_zz(t) = p0 H(t) exp(-i k x) (force per area along +z, out of the solid), p0 = 1 Pa
    (arbitrary units). Only the vertical stress is applied (``monofit.models.response`` drives
    the surface vertically); the tangential thermoelastic stress of a shallow source is
    left out. Its spectrum in the exp(i omega t) convention is 1 / (i omega).
Probe
    The diffracted probe measures the grating component of the vertical displacement of
    what reflects it: the substrate surface and the sphere tops, weighted by the area each
    covers, s(t) = (1 - phi) w0(t) + phi Z(t), phi = pi R^2 / A the fraction of the cell
    covered by a sphere's projected disc (pi / 4 for square packing). Rotations and
    horizontal motion are not seen. Which lines appear and how strongly follows from the
    response; no visibility threshold is applied.
Time signal
    x(t) = (1 / 2 pi) int H(omega) F(omega) exp(i omega t) d omega, H the response, F the
    source and detector spectra. Causality and the outgoing radiation of the model place the
    poles in Im omega > 0 (decaying exp(i omega_p t)); the response is therefore evaluated
    at omega - i epsilon (``response(..., decay_per_s=epsilon)``, analytic there), inverse
    FFT-ed on a grid of length 4 T (the record T), and multiplied by exp(epsilon t), with
    epsilon T_grid = 12: the wrap-around of the FFT is suppressed by exp(-12) even for
    undamped (bound, loss-free) lines. Loss-free bound lines therefore need no artificial
    loss factor: the finite record handles them (the scene's ``loss_factor`` is used as it
    is, 0 by default).
Instrument
    Detector: two-pole low-pass 1 / (1 + i f / f_c)^2 (causal). Sampling interval dt,
    record T starting at the pump (t = 0). Background: the thermal grating,
    ``thermal_amplitude`` times the strongest line's amplitude, decaying as exp(-D k^2 t).
    White Gaussian noise of standard deviation a / SNR per sample, a the amplitude at t0 of
    the strongest line (the definition of :mod:`monofit._bench.extraction_bench`), a measured by
    :func:`monofit.extraction.extract_lines` on the noiseless signal (constant background;
    exponential where that finds no line). Traces are scaled so that a = 1.

Lab measurement
    A scene whose ``[measurement]`` gives ``realism = "lab"`` or any other key of
    :data:`monofit.formats.scene.LAB_MEASUREMENT_KEYS` is simulated by
    :mod:`monofit.studies.lab_traces` instead (finite spots, thermal gratings through a
    heterodyne phase, pump, spike, pre-trigger, POS/NEG records; detector 1 GHz unless
    ``trace_bandwidth_Hz`` says otherwise); a scene without them takes the path above,
    unchanged.

Defaults (adapted to the scene, resembling a real set-up): f_top = 1.1 c_L k_max / 2 pi
(above every bound line, which lies below c_T k, and the skimming longitudinal wave),
dt = 1 / (2.5 f_top) (sub-ns), f_c = f_top; T = 60 Rayleigh periods at each k, clipped to
[50, 400] ns at micrometre periods (:func:`monofit.studies.synth.record_length_s`: the clip
scales with the scene's shortest Rayleigh period where that exceeds 1 ns); SNR 100; thermal
amplitude 3; D = 8.5e-7 m^2/s (fused silica). The
``trace_*`` keys of ``[measurement]`` replace the first five (:func:`default_settings`), and
the command's options replace those.
"""
from __future__ import annotations

import logging
import math
import os
import warnings
from contextlib import ExitStack
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import FitError, InputError
from ..extraction import ExtractedPeaks, ExtractionWarning, extract_lines, extract_peaks
from ..formats.files import atomic_path, check_output_file, check_output_folder
from ..formats.paths import output_path, slug
from ..formats.peaks import Peaks
from ..formats.scene import MAX_TRACE_SAMPLES, MIN_TRACE_SAMPLES, Scene
from ..formats.traces import Trace, format_trace
from ..models import resonances, response
from .lab_traces import (
    LAB_BANDWIDTH_HZ,
    LabRecord,
    lab_settings,
    pretrigger_samples,
    simulate_lab_trace,
)
from .synth import record_length_s, synthesis_model, true_parameters

__all__ = ["MAX_TRACE_SAMPLES", "MIN_DETECTOR_GAIN", "MIN_TRACE_SAMPLES",
           "MIN_BANDWIDTH_RECORDS", "SETTLING_TRANSITS", "THROUGH_TRACES_NOTE", "TraceSettings",
           "check_settings", "default_settings",
           "made_through_traces", "peaks_through_traces", "settling_time", "simulate_trace",
           "synthesize_lab_records", "synthesize_traces", "trace_at", "trace_model",
           "trace_paths", "write_traces"]

logger = logging.getLogger(__name__)

#: The extraction of a benchmark dataset starts this many shear-wave transits of the grating
#: period, SETTLING_TRANSITS * 2 pi / (c_T k), after the pump (:func:`settling_time`).
SETTLING_TRANSITS = 4.0
#: epsilon times the length of the FFT grid (the wrap-around is suppressed by exp(-this)).
_EPSILON_T = 12.0
#: The note of a peaks file made by :func:`peaks_through_traces` holds this text
#: (:func:`made_through_traces` reads it).
THROUGH_TRACES_NOTE = "through simulated traces"
_GRID_OVER_RECORD = 4
# A trace has MIN_TRACE_SAMPLES to MAX_TRACE_SAMPLES samples (monofit.formats.scene: the
# maximum, 40 times the longest trace of the benchmark scenes' defaults, bounds the memory
# of the simulation, an FFT grid of 4 times the record, and of the extraction).
#: The detector's corner frequency times the record must be at least this: the detector's
#: time constant 1 / (2 pi f_c) is then at most T / (2 pi), its step response settled to
#: exp(-2 pi) ~ 0.2 % by the end of the record; a slower detector is still rising there and
#: the trace shows its own step response instead of the lines.
MIN_BANDWIDTH_RECORDS = 1.0
#: Smallest detector gain 1 / (1 + (f / f_c)^2) at the strongest line of a trace: below it
#: the "line" is what is left of the signal after a detector that removed it.
MIN_DETECTOR_GAIN = 1e-3


@dataclass(frozen=True)
class TraceSettings:
    """Instrument and signal settings of simulated traces.

    Parameters
    ----------
    sampling_interval_s : float
        Sampling interval dt (s).
    bandwidth_Hz : float
        Corner frequency f_c of the two-pole detector (Hz).
    record_s : float or None
        Record length T (s); None: :func:`monofit.studies.synth.record_length_s` (60
        Rayleigh periods at each k).
    snr : float
        Amplitude of the strongest line at t0 over the noise standard deviation per sample.
    sphere_weight : float or None
        Weight phi of the sphere tops' vertical motion Z (the substrate's w0 has 1 - phi);
        None: the area fraction pi R^2 / A.
    thermal_amplitude : float
        Thermal-grating background at t = 0 over the strongest line's amplitude.
    thermal_diffusivity_m2_s : float
        D (m^2/s); the background decays at D k^2 (1/s).
    """

    sampling_interval_s: float
    bandwidth_Hz: float
    record_s: float | None = None
    snr: float = 100.0
    sphere_weight: float | None = None
    thermal_amplitude: float = 3.0
    thermal_diffusivity_m2_s: float = 8.5e-7
    #: Where each value came from, for messages: (field, label) pairs such as
    #: ``("record_s", "--record")`` or ``("snr", "scene.toml: measurement.trace_snr")``.
    #: A field not listed is named as the field (``record_s``).
    origins: tuple[tuple[str, str], ...] = field(default=(), compare=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("sampling_interval_s", "bandwidth_Hz", "snr", "thermal_diffusivity_m2_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InputError(f"{self.label(name)} = {value!r}: must be positive and finite")
        if not math.isfinite(1.0 / self.snr):
            raise InputError(f"{self.label('snr')} = {self.snr!r}: too small (the noise "
                             f"standard deviation 1 / snr overflows)")
        if self.record_s is not None and not (math.isfinite(self.record_s)
                                              and self.record_s > 16 * self.sampling_interval_s):
            raise InputError(f"{self.label('record_s')} = {self.record_s!r} s: must be "
                             f"finite and longer than 16 sampling intervals "
                             f"({self.label('sampling_interval_s')} = "
                             f"{_shown(self.sampling_interval_s)} s)")
        if self.sphere_weight is not None and not 0 <= self.sphere_weight <= 1:
            raise InputError(f"{self.label('sphere_weight')} = {self.sphere_weight!r}: must "
                             f"be in [0, 1]")
        if not (math.isfinite(self.thermal_amplitude) and self.thermal_amplitude >= 0):
            raise InputError(f"{self.label('thermal_amplitude')} = "
                             f"{self.thermal_amplitude!r}: must be finite and >= 0")

    def label(self, name: str) -> str:
        """How a message names the setting `name`: the option or scene key it came from,
        else the field's name in backquotes."""
        return dict(self.origins).get(name, f"`{name}`")


def default_settings(scene: Scene, *, option_names: dict[str, str] | None = None,
                     **overrides) -> TraceSettings:
    """The settings of `scene`: the defaults (module docstring), then the ``trace_*`` keys of
    its ``[measurement]``, then `overrides` (None ignored), checked against the scene's
    grating periods (:func:`check_settings`).

    Parameters
    ----------
    scene : Scene
    option_names : dict of str to str, optional
        How a message names an override (``{"record_s": "--record"}``); default the
        field's name.
    **overrides
        Fields of :class:`TraceSettings`.

    Raises
    ------
    InputError
        A value out of its range; the message names the option or the scene key it came
        from, and the value.
    """
    measurement = scene.measurement
    if measurement is None:
        raise InputError(scene.nothing_to_simulate("no grating periods to simulate"))
    c_L = resonances(scene.monolayer)["c_L_m_per_s"]
    f_top = 1.1 * c_L * float(np.max(measurement.k_rad_per_m)) / (2 * math.pi)
    values = {"sampling_interval_s": 1.0 / (2.5 * f_top), "bandwidth_Hz": f_top}
    origins = {"sampling_interval_s": "the default sampling interval",
               "bandwidth_Hz": "the default bandwidth", "record_s": "the default record"}
    for name in ("snr", "sampling_interval_s", "record_s", "bandwidth_Hz", "sphere_weight"):
        value = getattr(measurement, f"trace_{name}", None)
        if value is not None:
            values[name] = value
            origins[name] = f"{scene.path}: measurement.trace_{name}"
    if _lab(scene) is not None and measurement.trace_bandwidth_Hz is None:
        values["bandwidth_Hz"] = LAB_BANDWIDTH_HZ
        origins["bandwidth_Hz"] = "the lab detector's default bandwidth"
    for key, value in overrides.items():
        if value is not None:
            values[key] = value
            origins[key] = (option_names or {}).get(key, f"`{key}`")
    settings = TraceSettings(**values, origins=tuple(origins.items()))
    check_settings(scene, settings)
    return settings


def _shown(value: float) -> str:
    """`value` in a message: the shortest repr of it to 12 digits (``5e-08``, not
    ``5.0000000000000004e-08``; ``5e-324`` stays)."""
    return repr(float(f"{value:.12g}"))


def check_settings(scene: Scene, settings: TraceSettings) -> None:
    """Refuse settings that would make a trace of `scene` that is no measurement.

    At every grating period of ``scene.measurement``: the record holds
    :data:`MIN_TRACE_SAMPLES` to :data:`MAX_TRACE_SAMPLES` samples, and the detector's
    corner frequency f_c is at least :data:`MIN_BANDWIDTH_RECORDS` / T (a detector still
    rising at the end of the record shows its own step response).

    Raises
    ------
    InputError
        Naming the option or scene key, its value and the bound.
    """
    dt = settings.sampling_interval_s
    for index in range(len(scene.measurement.k_rad_per_m)):
        k, wavelength = _period(scene.measurement, index)
        at = (f"at the grating period {wavelength!r} m" if wavelength is not None
              else f"at k = {k!r} rad/m")
        record, n = _n_samples(scene, k, settings)
        if not MIN_TRACE_SAMPLES <= n <= MAX_TRACE_SAMPLES:
            raise InputError(
                f"{settings.label('record_s')} = {_shown(record)} s over "
                f"{settings.label('sampling_interval_s')} = {_shown(dt)} s gives {n} samples "
                f"{at}: a simulated trace has from {MIN_TRACE_SAMPLES} to "
                f"{MAX_TRACE_SAMPLES} samples")
        if settings.bandwidth_Hz * record < MIN_BANDWIDTH_RECORDS:
            raise InputError(
                f"{settings.label('bandwidth_Hz')} = {settings.bandwidth_Hz!r} Hz: the "
                f"detector is still rising at the end of the record "
                f"({settings.label('record_s')} = {_shown(record)} s) {at}; it must be at least "
                f"{MIN_BANDWIDTH_RECORDS:g} / record = {MIN_BANDWIDTH_RECORDS / record:.3g} Hz")


def trace_model(scene: Scene) -> str:
    """The model whose surface response makes the traces of `scene`: its synthesis model
    (:func:`monofit.studies.synth.synthesis_model`; ``elastic-discrete`` for interacting
    spheres under ``auto``), except ``elastic-discrete`` where a scene asks for ``stitched``.

    The stitched model has no response of its own: past its crossover it is the discrete
    lattice on a rigid base, and the response of its elastic part, ``elastic-full``, is the
    effective medium, wrong there (its lowest branch falls and turns unstable inside the
    Brillouin zone: at 4 um on silica-hexagonal it is gone, and the traces made of it showed
    a broad line at 30 MHz where the discrete lattice has its lowest branch at 137 MHz).
    ``elastic-discrete``, the discrete lattice on the elastic half-space, contains both sides
    of the stitch as limits (:mod:`monofit.models.stitched`).
    """
    model = synthesis_model(scene)
    return "elastic-discrete" if model == "stitched" else model


def _record(scene: Scene, k: float, settings: TraceSettings) -> float:
    if settings.record_s is not None:
        return settings.record_s
    return record_length_s(scene, k)


def _n_samples(scene: Scene, k: float, settings: TraceSettings) -> tuple[float, int]:
    """The record length (s) of the trace at `k` and its number of samples (also the
    number of standard normals :func:`simulate_trace` draws for each of its two noises)."""
    record = _record(scene, k, settings)
    ratio = record / settings.sampling_interval_s  # inf for a subnormal interval
    return record, int(round(ratio)) if ratio < 2.0**62 else 2**62


def _period(measurement, index: int) -> tuple[float, float | None]:
    """The wavenumber (rad/m) of the `index`-th grating period of `measurement`, and the
    period (m) where the scene gives wavelengths (None where it gives wavenumbers)."""
    if measurement.wavelengths_m is None:
        return float(measurement.k_rad_per_m[index]), None
    wavelength = float(measurement.wavelengths_m[index])
    return 2 * math.pi / wavelength, wavelength


def simulate_trace(scene: Scene, k: float, settings: TraceSettings, rng: np.random.Generator,
                   wavelength_m: float | None = None) -> Trace:
    """One noisy trace of `scene` at wavenumber `k` (rad/m) (the module's signal model).

    Returns
    -------
    Trace
        Times (s) from 0, the signal scaled so that the strongest line has amplitude 1.
    """
    dt = settings.sampling_interval_s
    record, n = _n_samples(scene, k, settings)
    if not MIN_TRACE_SAMPLES <= n <= MAX_TRACE_SAMPLES:
        raise InputError(f"{settings.label('record_s')} = {record!r} s over "
                         f"{settings.label('sampling_interval_s')} = {dt!r} s gives {n} "
                         f"samples at k = {k!r} rad/m: a simulated trace has from "
                         f"{MIN_TRACE_SAMPLES} to {MAX_TRACE_SAMPLES} samples")
    n_grid = 1 << int(math.ceil(math.log2(_GRID_OVER_RECORD * n)))
    epsilon = _EPSILON_T / (n_grid * dt)
    f = np.fft.rfftfreq(n_grid, dt)
    omega = 2 * math.pi * f - 1j * epsilon
    H = response(scene.monolayer, [k], f, trace_model(scene), decay_per_s=epsilon)[0]
    phi = settings.sphere_weight
    if phi is None:
        phi = min(1.0, math.pi * scene.monolayer.radius**2 / scene.monolayer.area_per_sphere)
    probe = (1 - phi) * H[:, 1] + phi * H[:, 3]
    step = 1.0 / (1j * omega)
    detector = 1.0 / (1 + 1j * omega / (2 * math.pi * settings.bandwidth_Hz)) ** 2
    windowed = np.fft.irfft(probe * step * detector, n=n_grid) / dt
    time = dt * np.arange(n)
    acoustic = windowed[:n] * np.exp(epsilon * time)
    # The strongest line's amplitude at t0 (as the extraction benchmark defines SNR).
    scale = float(np.max(np.abs(acoustic - acoustic.mean())))
    quiet = acoustic / scale + 1e-7 * rng.standard_normal(n)
    with warnings.catch_warnings():
        # This extraction only sets the scale (the strongest line's amplitude): its remarks
        # on lines of a nearly noiseless record (a width 3 sigma below zero) are not the
        # dataset's, whose own extraction reports them.
        warnings.simplefilter("ignore", ExtractionWarning)
        lines = extract_lines(time, quiet, max_lines=6, background="constant").lines
        if not lines:
            # The quasi-static settling of the surface after the step (a drop over the first
            # few ns, the bulk and surface arrivals) is no constant: where it hides every
            # line from the constant background (silica-hexagonal at 4 um), fit it as
            # exponential.
            lines = extract_lines(time, quiet, max_lines=6, background="exponential").lines
    if not lines:
        raise InputError(f"k = {k!r} rad/m: the simulated signal shows no line")
    strongest = max(lines, key=lambda line: line.amplitude)
    _check_detector(settings, strongest.f_Hz, k)
    amplitude = scale * strongest.amplitude
    rate = settings.thermal_diffusivity_m2_s * k**2
    signal = (acoustic / amplitude + settings.thermal_amplitude * np.exp(-rate * time)
              + rng.standard_normal(n) / settings.snr)
    notes = (f"synth-traces: step vertical stress, probe (1 - phi) w0 + phi Z with phi = "
             f"{phi:.6g}, model {trace_model(scene)}",
             f"synth-traces: dt = {dt!r} s, record = {record!r} s, bandwidth = "
             f"{settings.bandwidth_Hz!r} Hz, SNR = {settings.snr!r}, thermal amplitude "
             f"{settings.thermal_amplitude!r}, rate {rate!r} 1/s")
    return Trace(time_s=time, signal=signal, k_rad_per_m=k, wavelength_m=wavelength_m,
                 scene=scene.name, notes=notes, origin="simulated")


def _check_detector(settings: TraceSettings, f_Hz: float, k: float) -> None:
    """Refuse a trace whose strongest line the detector passes with a gain below
    :data:`MIN_DETECTOR_GAIN`: the rest is numerical residue of the detector's cut."""
    gain = 1.0 / (1.0 + (f_Hz / settings.bandwidth_Hz) ** 2)
    if gain < MIN_DETECTOR_GAIN:
        raise InputError(
            f"{settings.label('bandwidth_Hz')} = {settings.bandwidth_Hz!r} Hz: the detector "
            f"passes {gain:.3g} of the strongest line left at k = {k!r} rad/m "
            f"({f_Hz:.4g} Hz; at least {MIN_DETECTOR_GAIN:g} is needed): the trace would "
            f"show what is left after the detector, not the lines; give at least "
            f"{f_Hz / math.sqrt(1 / MIN_DETECTOR_GAIN - 1):.3g} Hz")


def _warn_above_nyquist(scene: Scene, k: float, settings: TraceSettings) -> None:
    """Warn where a line the vertical probe sees lies above the Nyquist frequency 1 / (2 dt)
    at `k`: the simulated trace has no such line (its spectrum stops there), where a
    measurement would alias it; or where the detector passes less than
    :data:`MIN_DETECTOR_GAIN` of it (the strongest line left is checked, and refused, by
    :func:`_check_detector`).

    The lines are located by the closed forms of :func:`monofit.models.resonances` (no
    dispersion solve): the vertical contact resonance f_N, near which the sphere-dominated
    branch lies, and the substrate's Rayleigh wave c_R k / 2 pi, near which the
    substrate-dominated one lies (a film moves it; the warning is about the scale).
    """
    nyquist = 0.5 / settings.sampling_interval_s
    values = resonances(scene.monolayer)
    lines = {"the vertical contact resonance f_N": values["f_N_Hz"],
             "the Rayleigh wave c_R k / 2 pi": values["c_R_m_per_s"] * k / (2 * math.pi)}
    above = {name: f for name, f in lines.items() if f > nyquist}
    if above:
        highest = max(above.values())
        warnings.warn(
            f"{settings.label('sampling_interval_s')} = {settings.sampling_interval_s!r} s: "
            f"the Nyquist frequency {nyquist:.4g} Hz lies below "
            + " and ".join(f"{name} ({f:.4g} Hz)" for name, f in above.items())
            + f" at k = {k!r} rad/m: the trace shows no line there; give a sampling "
            f"interval below {0.5 / highest:.3g} s to see it", stacklevel=3)
    cut = {name: f for name, f in lines.items() if f <= nyquist
           and 1.0 / (1.0 + (f / settings.bandwidth_Hz) ** 2) < MIN_DETECTOR_GAIN}
    if cut:
        warnings.warn(
            f"{settings.label('bandwidth_Hz')} = {settings.bandwidth_Hz!r} Hz: the detector "
            f"passes less than {MIN_DETECTOR_GAIN:g} of "
            + " and ".join(f"{name} ({f:.4g} Hz)" for name, f in cut.items())
            + f" at k = {k!r} rad/m: the trace shows hardly a trace of it; give a bandwidth "
            f"of at least {max(cut.values()) / math.sqrt(1 / MIN_DETECTOR_GAIN - 1):.3g} Hz",
            stacklevel=3)


def synthesize_traces(scene: Scene, settings: TraceSettings | None = None,
                      seed: int | None = None, sample=None) -> list[Trace]:
    """A trace per grating period of ``scene.measurement``.

    Parameters
    ----------
    scene : Scene
    settings : TraceSettings, optional
        Default: :func:`default_settings`.
    seed : int, optional
        Seed of the noise; default the scene's ``measurement.seed``.
    sample : callable, optional
        Lab traces only: the sample's surface response in place of the scene's monolayer's
        (:func:`monofit.studies.lab_traces.simulate_lab_trace`).
    """
    settings = settings or default_settings(scene)
    measurement = scene.measurement
    if sample is not None and _lab(scene) is None:
        raise InputError(f"{scene.path}: a sample other than the scene's monolayer needs lab "
                         "traces (measurement.realism = \"lab\")")
    if measurement is None:
        raise InputError(scene.nothing_to_simulate("no grating periods to simulate"))
    check_settings(scene, settings)
    rng = np.random.default_rng(measurement.seed if seed is None else seed)
    traces = []
    for index in range(len(measurement.k_rad_per_m)):
        k, wavelength = _period(measurement, index)
        _warn_above_nyquist(scene, k, settings)
        traces.append(_simulate(scene, k, settings, rng, wavelength, sample))
        logger.info("synth-traces: %s: trace %d/%d", scene.name, index + 1,
                    len(measurement.k_rad_per_m))
    return [trace.trace if isinstance(trace, LabRecord) else trace for trace in traces]


def synthesize_lab_records(scene: Scene, settings: TraceSettings | None = None,
                           seed: int | None = None) -> list[LabRecord]:
    """The lab records (trace and POS/NEG pair) of a scene with lab keys
    (:mod:`monofit.studies.lab_traces`); the traces are :func:`synthesize_traces`'.

    Raises
    ------
    InputError
        The scene's ``[measurement]`` has no lab key (an ideal trace has no POS/NEG pair).
    """
    if _lab(scene) is None:
        raise InputError(f"{scene.path}: its [measurement] simulates the ideal trace, which has "
                         f"no POS/NEG pair: set measurement.realism = \"lab\" (or a lab key)")
    settings = settings or default_settings(scene)
    measurement = scene.measurement
    check_settings(scene, settings)
    rng = np.random.default_rng(measurement.seed if seed is None else seed)
    records = []
    for index in range(len(measurement.k_rad_per_m)):
        k, wavelength = _period(measurement, index)
        _warn_above_nyquist(scene, k, settings)
        records.append(_simulate(scene, k, settings, rng, wavelength))
    return records


def _lab(scene: Scene):
    """The scene's lab settings (:func:`monofit.studies.lab_traces.lab_settings`), None for
    the ideal trace."""
    return lab_settings(scene)


def _simulate(scene: Scene, k: float, settings: TraceSettings, rng: np.random.Generator,
              wavelength_m: float | None, sample=None):
    """:func:`simulate_trace` for a scene without lab keys (the ideal trace, as it always
    was), else the LabRecord of :func:`monofit.studies.lab_traces.simulate_lab_trace`."""
    lab = _lab(scene)
    if lab is None:
        return simulate_trace(scene, k, settings, rng, wavelength_m)
    resolved = replace(settings, record_s=_record(scene, k, settings))
    return simulate_lab_trace(scene, k, resolved, lab, rng, trace_model(scene), wavelength_m,
                              sample)


def _draws(scene: Scene, k: float, settings: TraceSettings) -> int:
    """The standard normals each of the two noises of the trace at `k` draws."""
    n = _n_samples(scene, k, settings)[1]
    lab = _lab(scene)
    return n if lab is None else n + pretrigger_samples(lab, settings.sampling_interval_s)


def trace_paths(folder: str | Path, count: int, name: str) -> list[Path]:
    """The files :func:`write_traces` writes for `count` traces of the scene `name`:
    ``folder/<slug>_<index>.csv`` (the slug of `name`,
    :func:`monofit.formats.paths.slug`; index zero-padded to at least two digits, so that
    the files sort in the scene's order), checked before any trace is simulated.

    Raises
    ------
    InputError
        `folder` is empty or not a folder; a target lies outside it
        (:func:`monofit.formats.paths.output_path`), is a link or not a regular file; or
        the folder holds other ``*.csv`` files, which a later ``monofit extract`` of the
        folder would read as traces of this run (stale traces of an earlier run with more
        periods, or another scene's): they are named, never deleted.
    """
    folder = check_output_folder(folder)
    width = max(2, len(str(count - 1)))
    paths = [output_path(folder, f"{slug(name)}_{index:0{width}d}.csv",
                         what=f"scene name = {name!r} (folder {str(folder)!r})")
             for index in range(count)]
    for path in paths:
        if os.path.lexists(path):  # (the folder is made when missing)
            check_output_file(path)
    if folder.is_dir():
        targets = {path.name for path in paths}
        stale = sorted(path.name for path in folder.glob("*.csv") if path.name not in targets)
        if stale:
            listed = ", ".join(stale[:3]) + (f" and {len(stale) - 3} more" if len(stale) > 3
                                             else "")
            raise InputError(
                f"--out {folder}: holds {len(stale)} other trace file(s) ({listed}) that "
                f"this run would not replace; an extract of the folder would mix them in: "
                f"remove them or choose another folder")
    return paths


def write_traces(folder: str | Path, traces, name: str) -> list[Path]:
    """Write `traces` as the files of :func:`trace_paths`, all or none: each is written to
    a temporary file first, and only when every one is written are they renamed in place
    (a failed write leaves the folder as it was). Returns the paths.

    Raises
    ------
    InputError
        See :func:`trace_paths`.
    OSError
        A write failed (the message names the trace file).
    """
    traces = list(traces)
    paths = trace_paths(folder, len(traces), name)
    Path(folder).mkdir(parents=True, exist_ok=True)
    with ExitStack() as stack:
        for path, trace in zip(paths, traces):
            temporary = stack.enter_context(atomic_path(path))
            with open(temporary, "x", encoding="utf-8", newline="") as stream:
                stream.write(format_trace(trace))
                stream.flush()
                os.fsync(stream.fileno())
    return paths


def settling_time(scene: Scene, k: float) -> float:
    """The time (s) after which a benchmark trace at wavenumber `k` (rad/m) is fitted:
    :data:`SETTLING_TRANSITS` shear-wave transits of the grating period, 4 * 2 pi / (c_T k).

    The step stress leaves the surface settling for the first few transits (bulk and leaky
    arrivals, the quasi-static deformation: a drop over ~3 ns at 3 um on the silica
    scenes), which is neither a damped sinusoid nor the exponential background. Fitted from
    t = 0, the line count toggled between draws (a broad line absorbing the settling, or
    not) and the Rayleigh-like line of silica-isolated at 3 um came out biased by -1.5
    sigma in the draws without it: over 200 noise draws its stated 68 / 95 % intervals
    covered 0.575 / 0.920 (std of the pull 1.16). From t = 3 ns (3.75 transits): 0.685 /
    0.950, std 0.99, the line count fixed.
    """
    c_T = resonances(scene.monolayer)["c_T_m_per_s"]
    return SETTLING_TRANSITS * 2 * math.pi / (c_T * k)


def peaks_through_traces(scene: Scene, settings: TraceSettings | None = None,
                         seed: int | None = None, sample=None) -> tuple[Peaks, ExtractedPeaks]:
    """A benchmark dataset made as a lab makes it: scene -> traces -> extraction -> peaks.

    The traces are :func:`synthesize_traces` (seeded, so the peaks are deterministic), the
    peaks :func:`monofit.extraction.extract_peaks` with its defaults, each trace fitted from
    :func:`settling_time` on: the fit never sees a
    number of the root finder it uses. The peaks carry, as the direct path's
    (:func:`monofit.studies.synth.synthesize`) do, the scene, the model
    (:func:`trace_model`), the seed and the true parameters, plus the widths (``fwhm_Hz``,
    ``fwhm_sigma_Hz``) and the notes
    of both steps. No branch labels (an extracted line is on no known branch).
    `sample` (lab traces only) replaces the scene's monolayer as the sample the traces are
    made of (:func:`synthesize_traces`); the peaks' truth lines are then the scene's.

    Returns
    -------
    peaks : Peaks
    extracted : ExtractedPeaks
        The extraction itself (the fit of every trace).

    Raises
    ------
    InputError
        No ``[measurement]``, or no line in any trace.
    FitError
        The least squares of a trace failed (the message names the scene and the trace's
        index in its ``[measurement]``).
    """
    measurement = scene.measurement
    if measurement is None:
        raise InputError(scene.nothing_to_simulate("no grating periods to simulate"))
    used_seed = measurement.seed if seed is None else int(seed)
    settings = settings or default_settings(scene)
    traces = synthesize_traces(scene, settings, seed=used_seed, sample=sample)
    try:
        extracted = extract_peaks(traces, start_s=[settling_time(scene, trace.k_rad_per_m)
                                                   for trace in traces])
    except FitError as exc:
        raise FitError(f"{scene.path}: {exc}") from None
    if extracted.table.empty:
        raise InputError(f"{scene.path}: no line was extracted from its simulated traces")
    notes = (f"peaks of scene file {scene.path.name} {THROUGH_TRACES_NOTE} (monofit "
             f"synth-all: synth-traces, then extract)", *traces[0].notes[:1],
             *extracted.notes)
    try:
        peaks = Peaks(**extracted.peak_columns(), truth=true_parameters(scene),
                      scene=scene.name, model=trace_model(scene), seed=used_seed, notes=notes,
                      origin="simulated")
    except ValueError as exc:  # a line no peaks file may hold (a width beyond its bounds)
        raise FitError(f"{scene.path}: the extraction of its simulated traces gave a line "
                       f"that is no peak: {exc}") from None
    return peaks, extracted


def made_through_traces(peaks: Peaks) -> bool:
    """Whether `peaks` were made by :func:`peaks_through_traces` (a note of the peaks file
    says so: ``peaks of scene file X through simulated traces (...)``), not on the direct
    path (:func:`monofit.studies.synth.synthesize`) or measured."""
    return any(note.startswith("peaks of scene file ") and f" {THROUGH_TRACES_NOTE} (" in note
               for note in peaks.notes)


def trace_at(scene: Scene, index: int, settings: TraceSettings | None = None,
             seed: int | None = None) -> Trace:
    """``synthesize_traces(scene, settings, seed)[index]``, the same bits, simulating only it.

    :func:`synthesize_traces` draws the noise of its traces in turn from one generator, and
    :func:`simulate_trace` draws two arrays of N standard normals per trace (N its number
    of samples: the jitter of the noiseless signal whose lines set the scale, then the
    noise). Those of the traces before `index` are drawn and dropped here (microseconds),
    not simulated (seconds each).

    Raises
    ------
    InputError
        No ``[measurement]``, or `index` is not one of its grating periods.
    """
    settings = settings or default_settings(scene)
    measurement = scene.measurement
    if measurement is None:
        raise InputError(scene.nothing_to_simulate("no grating periods to simulate"))
    count = len(measurement.k_rad_per_m)
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not (
            0 <= index < count):
        raise InputError(f"`index` must be an integer from 0 to {count - 1} (the grating "
                         f"periods of {scene.path}), got {index!r}")
    rng = np.random.default_rng(measurement.seed if seed is None else seed)
    for before in range(index):
        n = _draws(scene, _period(measurement, before)[0], settings)
        rng.standard_normal(n)
        rng.standard_normal(n)
    k, wavelength = _period(measurement, index)
    trace = _simulate(scene, k, settings, rng, wavelength)
    return trace.trace if isinstance(trace, LabRecord) else trace
