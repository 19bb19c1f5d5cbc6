"""The transient-grating measurement as a lab records it: finite spots, thermal gratings seen
through a heterodyne phase, the pump's duration, the detector, the t = 0 spike, the
pre-trigger baseline and a POS/NEG pair of records.

:mod:`monofit.studies.synth_traces` simulates the ideal: an infinite plane wave, a step of
surface stress, an exponential background, white noise. A scene whose ``[measurement]``
gives ``realism = "lab"`` or any key of :data:`monofit.formats.scene.LAB_MEASUREMENT_KEYS`
is simulated here instead (:func:`lab_settings`); a scene without them keeps the ideal
trace, bit for bit. Nothing here imports the extraction (the traces made here are what it is
calibrated on). The signal model, derived term by term (docs: synthetic.md, "The lab
measurement"):

Finite spots
    Pump and probe are Gaussian spots of 1/e^2 *intensity* radii W_p and W_r (intensity
    exp(-2 r^2 / W^2); the amplitude of the heterodyne field goes with the intensity, since
    the probe and its reference share one spot). Along the grating vector the pump writes
    the source exp(-2 x^2 / W_p^2) exp(i q x), whose wavenumber spectrum is
    exp(-(k - q)^2 W_p^2 / 8); the heterodyne detection reads the grating component of the
    displacement through the probe, int exp(-2 x^2 / W_r^2) u(x, t) exp(-i q x) dx, which
    weights each wavenumber by exp(-(k - q)^2 W_r^2 / 8). The signal is therefore
    s(t) = int g(dk) s_k(q + dk, t) d(dk), g a Gaussian of variance
    sigma_k^2 = 4 / (W_p^2 + W_r^2) = 2 / w^2, w^2 = (W_p^2 + W_r^2) / 2, and s_k the plane-wave
    signal at k. A non-dispersive wave cos(c k t) gives cos(c q t) exp(-(c t / w)^2)
    exactly; a branch omega(k) gives, to first order in dk, its own envelope
    exp(-(v_g t / w)^2), v_g = d omega / d k (walk-off of the packet out of the probe).
Quadrature in dk
    A uniform grid dk_j = j h, abs(dk) <= X sigma_k, chosen over Gauss-Hermite by
    measurement: for cos(c_L k t) over the record to 1e-10 behind the lab spots, Gauss-Hermite
    needs 24 / 96 / 336 nodes at 3 / 10 / 24 um on silica, the uniform grid 35 / 61 / 107
    (Gauss-Hermite's n nodes resolve exp(i v t dk) only while 2 v t / w < ~sqrt(2 n): its cost
    grows with the square of the record, the grid's linearly). The grid is spectrally
    accurate and its error has a physical reading: a grid of spacing h is the same spot
    repeated every L = 2 pi / h along x, so the signal is exact until a replica reaches the
    probe. With L = v_max T + M w (v_max the largest longitudinal speed of the solids, a
    bound on every group velocity) the replicas' overlap is below exp(-M^2), and the
    truncation below exp(-X^2 / 2): M = 6, X = 8.5 (both ~ 2e-16), n = 2 ceil(X sigma_k / h)
    + 1 nodes. The weights are g(dk_j) normalised to sum 1, so that infinite spots give the
    plane-wave signal.
Transverse direction
    Neglected. Across the grating, the length of k is q + dk + k_y^2 / (2 q) + ...; the k_y integral
    multiplies a branch by (1 - 2 i v_g t / (q w^2))^(-1/2): at the envelope's 1/e time
    (v_g t = w) an amplitude error of 1 / (q w)^2 and a frequency shift of
    (v_g / v_p) / (q w)^2 relative (1.8e-5 at 3 um behind the lab spots). Spots with
    q w < :data:`MIN_QW` are refused (the nodes would reach k <= q / 2).
Thermal gratings
    The pump's heat, deposited at the surface (depth << grating period) in a time short
    against 1 / (alpha q^2), diffuses as T(z, t) = exp(-alpha q^2 t) exp(-z^2 / 4 alpha t) /
    sqrt(pi alpha t) (the impulsive surface source of an insulated half-space, per unit
    deposited heat; alpha the substrate's thermal diffusivity). The reflectivity
    (amplitude) grating follows the surface temperature, R(tau) = exp(-tau) / sqrt(pi tau),
    tau = alpha q^2 t; the surface displacement (phase grating) is the quasi-static
    thermal expansion, proportional to int T(z) exp(-q z) dz = erfc(sqrt(tau)) = D(tau)
    (completing the square). In the Laplace variable s: D -> (1 - sqrt(a / (s + a))) / s,
    R -> 1 / sqrt(a (s + a)), a = alpha q^2.
Heterodyne phase
    The diffracted field is i b_D u + b_R T_s (a phase grating is imaginary); mixed with
    the reference at phase phi the record is b_D u sin(phi) + b_R T_s cos(phi). Divided by
    sin(phi): s(t) = u_acoustic + A [D(tau) + rho cot(phi) R(tau)], A =
    ``thermal_displacement`` (over the strongest acoustic excursion), rho =
    ``reflectivity_ratio``. The NEG record is phi + pi: the heterodyne part changes sign,
    the rest (scattered light, the detector's offset: ``pair_offset``) does not, so
    POS - NEG is the signal (the reader combines them so: :func:`monofit.formats.traces.
    read_traces`).
Pump, spike, detector, noise
    The pump's intensity is a Gaussian of FWHM ``pump_duration_s`` centred on t = 0
    (Laplace exp(s^2 sigma^2 / 2), sigma = FWHM / sqrt(8 ln 2)) convolved with every term.
    The spike is the carrier (electronic) grating that relaxes within the pulse: a delta at
    t = 0 through the pump and the detector, scaled so that its peak is ``spike_amplitude``.
    The detector is the two-pole low pass 1 / (1 + s / (2 pi f_c))^2 of the ideal trace
    (step response 1 - (1 + 2 pi f_c t) exp(-2 pi f_c t); -6 dB at f_c), and the noise of
    each record is white noise through it (a scope's noise is band-limited), of standard
    deviation 1 / (sqrt 2 snr), so that POS - NEG has 1 / snr.
Record
    Samples from -``pretrigger_s`` (rounded to whole sampling intervals) to the record; the
    response is inverted as in the ideal trace (evaluated at omega - i epsilon, an FFT grid
    of 4 times the samples, times exp(epsilon t)), which holds at negative times too. The
    trace is scaled so that the largest excursion of the acoustic signal about its mean
    (t >= 0) is 1.

Defaults of ``realism = "lab"`` (:data:`LAB_DEFAULTS`, sources in docs: synthetic.md): pump
and probe 1/e^2 radii 150 and 50 um, pump FWHM 650 ps, detector 1 GHz, thermal displacement
1.8, reflectivity ratio -0.86 at phase pi/4, spike 2.3, pre-trigger 25 ns, pair offset
-0.25.
"""
from __future__ import annotations

import math
import os
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..formats.files import atomic_path, check_output_file, check_output_folder
from ..formats.paths import output_path, slug
from ..formats.scene import Scene
from ..formats.traces import Trace
from ..models import response

__all__ = ["LAB_BANDWIDTH_HZ", "LAB_DEFAULTS", "MIN_QW", "LabRecord", "LabSettings",
           "detector_spectrum", "format_export", "invert_spectrum", "lab_settings",
           "pair_paths", "pretrigger_samples", "pump_spectrum", "simulate_lab_trace",
           "spot_quadrature",
           "thermal_displacement", "thermal_reflectivity", "thermal_spectra",
           "walkoff_width", "write_pairs"]

#: The detector corner frequency (Hz) of ``realism = "lab"`` where the scene gives no
#: ``trace_bandwidth_Hz``.
LAB_BANDWIDTH_HZ = 1e9
#: Every lab key at its ``realism = "lab"`` default (``thermal_diffusivity_m2_s`` has none: the
#: scene must give it).
LAB_DEFAULTS = {
    "pump_radius_m": 150e-6,
    "probe_radius_m": 50e-6,
    "pump_duration_s": 650e-12,
    "thermal_displacement": 1.8,
    "reflectivity_ratio": -0.86,
    "heterodyne_phase_rad": math.pi / 4,
    "spike_amplitude": 2.3,
    "pretrigger_s": 25e-9,
    "pair_offset": -0.25,
}
#: The smallest grating wavenumber times walk-off width q w a finite spot may have.
MIN_QW = 2 * math.sqrt(2) * 8.5
#: Truncation of the spot's wavenumber spectrum (in sigma_k) and the replica margin (in w).
_SPOT_SIGMAS = 8.5
_REPLICA_WIDTHS = 6.0
_EPSILON_T = 12.0
_GRID_OVER_RECORD = 4
#: The features, each on (with its keys) where ``realism = "lab"`` or any of its keys is given.
_FEATURES = {
    "spots": ("pump_radius_m", "probe_radius_m"),
    "thermal": ("thermal_displacement", "reflectivity_ratio", "heterodyne_phase_rad"),
    "pump": ("pump_duration_s",),
    "spike": ("spike_amplitude",),
    "pretrigger": ("pretrigger_s",),
    "pair": ("pair_offset",),
}


@dataclass(frozen=True)
class LabSettings:
    """The lab features of a scene's simulated measurement; a feature that is off holds its
    neutral value (no spot, no thermal grating, an instantaneous pump, no spike, no
    pre-trigger, no offset).

    Parameters
    ----------
    pump_radius_m, probe_radius_m : float or None
        1/e^2 intensity radii of the spots (m); None: infinite spots (a plane wave).
    pump_duration_s : float
        FWHM of the pump's intensity (s); 0 an impulse.
    thermal_displacement : float
        Amplitude of the displacement grating erfc(sqrt(alpha q^2 t)) at t = 0 over the
        strongest acoustic excursion.
    reflectivity_ratio : float
        b_R / b_D: the reflectivity grating exp(-tau) / sqrt(pi tau) over the displacement
        grating, before the heterodyne phase.
    heterodyne_phase_rad : float
        phi of the POS record; the reflectivity term is seen times cot(phi).
    thermal_diffusivity_m2_s : float or None
        alpha of the substrate (m^2/s); None only without a thermal background.
    spike_amplitude : float
        Peak of the t = 0 spike over the strongest acoustic excursion.
    pretrigger_s : float
        Record before the pump (s).
    pair_offset : float
        Level common to the POS and NEG records (over the strongest acoustic excursion).
    origins : tuple of (str, str)
        How a message names each field: the scene key it came from.
    """

    pump_radius_m: float | None = None
    probe_radius_m: float | None = None
    pump_duration_s: float = 0.0
    thermal_displacement: float = 0.0
    reflectivity_ratio: float = 0.0
    heterodyne_phase_rad: float = math.pi / 2
    thermal_diffusivity_m2_s: float | None = None
    spike_amplitude: float = 0.0
    pretrigger_s: float = 0.0
    pair_offset: float = 0.0
    origins: tuple[tuple[str, str], ...] = ()

    def label(self, name: str) -> str:
        return dict(self.origins).get(name, f"`{name}`")

    @property
    def walkoff_width_m(self) -> float | None:
        """w = sqrt((W_p^2 + W_r^2) / 2) (m), None for infinite spots."""
        if self.pump_radius_m is None:
            return None
        return walkoff_width(self.pump_radius_m, self.probe_radius_m or 0.0)


def lab_settings(scene: Scene) -> LabSettings | None:
    """The lab features of `scene`'s ``[measurement]``, or None where it gives none of
    :data:`monofit.formats.scene.LAB_MEASUREMENT_KEYS` (the ideal trace).

    ``realism = "lab"`` turns every feature on at :data:`LAB_DEFAULTS`; otherwise a feature is
    on where one of its keys is given, its other keys at their defaults. Each given key
    replaces its default.
    """
    measurement = scene.measurement
    if measurement is None or not measurement.lab_keys:
        return None
    lab = measurement.realism == "lab"
    values: dict = {}
    origins = {}
    for keys in _FEATURES.values():
        if not (lab or any(getattr(measurement, key) is not None for key in keys)):
            continue
        for key in keys:
            given = getattr(measurement, key)
            values[key] = LAB_DEFAULTS[key] if given is None else given
            origins[key] = (f"{scene.path}: measurement.{key}" if given is not None else
                            f"measurement.{key} (the lab default)")
    values["thermal_diffusivity_m2_s"] = measurement.thermal_diffusivity_m2_s
    origins["thermal_diffusivity_m2_s"] = f"{scene.path}: measurement.thermal_diffusivity_m2_s"
    return LabSettings(**values, origins=tuple(origins.items()))


def walkoff_width(pump_radius_m: float, probe_radius_m: float) -> float:
    """w (m) of the walk-off envelope exp(-(v t / w)^2): sqrt((W_p^2 + W_r^2) / 2), W the
    1/e^2 intensity radii (module docstring)."""
    return math.sqrt(0.5 * (pump_radius_m**2 + probe_radius_m**2))


def spot_quadrature(k: float, width_m: float, max_speed_m_s: float,
                    last_time_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Wavenumbers (rad/m) and weights (summing to 1) of the spot average about `k`.

    A uniform grid in dk (module docstring): abs(dk) <= 8.5 sigma_k, sigma_k = sqrt 2 / w,
    spacing h = 2 pi / L with L = v_max t_last + 6 w, so that the replicas of the spot the
    grid implies stay exp(-36) away from the probe until `last_time_s`.

    Parameters
    ----------
    k : float
        Grating wavenumber q (rad/m).
    width_m : float
        Walk-off width w (m), :func:`walkoff_width`.
    max_speed_m_s : float
        Bound on every group velocity (m/s).
    last_time_s : float
        Last time (s) of the record.
    """
    sigma = math.sqrt(2.0) / width_m
    period = max_speed_m_s * max(last_time_s, 0.0) + _REPLICA_WIDTHS * width_m
    h = 2 * math.pi / period
    half = int(math.ceil(_SPOT_SIGMAS * sigma / h))
    dk = h * np.arange(-half, half + 1)
    weights = np.exp(-0.5 * (dk / sigma) ** 2)
    return k + dk, weights / weights.sum()


def pump_spectrum(s: np.ndarray, fwhm_s: float) -> np.ndarray:
    """Bilateral Laplace transform exp(s^2 sigma^2 / 2) of a unit-area Gaussian pulse of FWHM
    `fwhm_s` centred on t = 0, sigma = FWHM / sqrt(8 ln 2); 1 for an impulse."""
    sigma = fwhm_s / math.sqrt(8 * math.log(2))
    return np.exp(0.5 * (s * sigma) ** 2)


def detector_spectrum(s: np.ndarray, bandwidth_Hz: float) -> np.ndarray:
    """The two-pole low pass 1 / (1 + s / (2 pi f_c))^2."""
    return 1.0 / (1.0 + s / (2 * math.pi * bandwidth_Hz)) ** 2


def thermal_spectra(s: np.ndarray, rate_per_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Laplace transforms of D(a t) = erfc(sqrt(a t)) and R(a t) = exp(-a t) / sqrt(pi a t),
    a = `rate_per_s` = alpha q^2 (principal roots, Re s > 0)."""
    root = np.sqrt(s + rate_per_s)
    return (1.0 - math.sqrt(rate_per_s) / root) / s, 1.0 / (math.sqrt(rate_per_s) * root)


def thermal_displacement(tau: np.ndarray) -> np.ndarray:
    """D(tau) = erfc(sqrt(tau)): the surface displacement of the impulsive surface source."""
    from scipy.special import erfc
    return erfc(np.sqrt(tau))


def thermal_reflectivity(tau: np.ndarray) -> np.ndarray:
    """R(tau) = exp(-tau) / sqrt(pi tau): its surface temperature (tau > 0)."""
    tau = np.asarray(tau, dtype=float)
    return np.exp(-tau) / np.sqrt(math.pi * tau)


def invert_spectrum(spectrum: np.ndarray, dt: float, n_grid: int, first: int,
                    count: int) -> np.ndarray:
    """Samples first .. first + count - 1 (times i dt, `first` may be negative) of the
    signal whose bilateral Laplace transform at s = epsilon + 2 pi i f (f =
    ``rfftfreq(n_grid, dt)``, epsilon = 12 / (n_grid dt)) is `spectrum`.

    The inverse FFT gives x(t) exp(-epsilon t) periodised over n_grid dt; negative times sit
    at the end of the grid. Wrap-around is below exp(-12) of the signal one grid later.
    """
    epsilon = _EPSILON_T / (n_grid * dt)
    windowed = np.fft.irfft(spectrum, n=n_grid) / dt
    index = np.arange(first, first + count)
    return windowed[index % n_grid] * np.exp(epsilon * dt * index)


def _laplace_variable(n_grid: int, dt: float) -> np.ndarray:
    epsilon = _EPSILON_T / (n_grid * dt)
    return 2j * math.pi * np.fft.rfftfreq(n_grid, dt) + epsilon


def _filtered_noise(normals: np.ndarray, dt: float, bandwidth_Hz: float) -> np.ndarray:
    """`normals` through the detector, circularly (stationary from the first sample), scaled
    back to unit variance (Parseval: the mean of abs(H)^2 over the FFT's frequencies)."""
    n = len(normals)
    f = np.fft.fftfreq(n, dt)
    gain = detector_spectrum(2j * math.pi * f, bandwidth_Hz)
    filtered = np.fft.ifft(np.fft.fft(normals) * gain).real
    return filtered / math.sqrt(float(np.mean(np.abs(gain) ** 2)))


def _max_speed(scene: Scene) -> float:
    """The largest longitudinal speed of the substrate and its films (m/s)."""
    speeds = [scene.monolayer.substrate.c_L]
    speeds += [layer.material.c_L for layer in scene.monolayer.layers if layer.thickness > 0]
    return max(speeds)


@dataclass(frozen=True, eq=False)
class LabRecord:
    """A simulated lab trace and its POS/NEG pair.

    Attributes
    ----------
    trace : Trace
        POS - NEG, times from -pretrigger (s).
    common : ndarray, shape (n,)
        The part of the two records that the heterodyne phase does not change (offset and
        the half-sum of their noises): POS = common + signal / 2, NEG = common - signal / 2.
    """

    trace: Trace
    common: np.ndarray

    @property
    def pos(self) -> np.ndarray:
        return self.common + 0.5 * self.trace.signal

    @property
    def neg(self) -> np.ndarray:
        return self.common - 0.5 * self.trace.signal


def pretrigger_samples(lab: LabSettings, dt: float) -> int:
    """Samples before t = 0: ``pretrigger_s`` / dt, rounded."""
    return int(round(lab.pretrigger_s / dt))


def simulate_lab_trace(scene: Scene, k: float, settings, lab: LabSettings,
                       rng: np.random.Generator, model: str,
                       wavelength_m: float | None = None, sample=None) -> LabRecord:
    """One lab record of `scene` at `k` (rad/m) (the module's signal model).

    Parameters
    ----------
    settings : monofit.studies.synth_traces.TraceSettings
        Sampling interval, record (``record_s``, resolved), detector, SNR, sphere weight.
    lab : LabSettings
    rng : numpy.random.Generator
        Two arrays of N standard normals are drawn (N the samples, pre-trigger included).
    model : str
        The model of the surface response.
    sample : callable, optional
        ``sample(wavenumbers, f_Hz, model, decay_per_s)`` -> the sample's surface response
        (:func:`monofit.models.response`'s shape and units) in place of
        ``response(scene.monolayer, ...)``: a sample the scene's monolayer does not
        describe (a mixture of populations, :func:`monofit.models.surface_response.
        mixture_response`).

    Raises
    ------
    InputError
        Spots too small for the grating (q w < :data:`MIN_QW`), naming the keys.
    """
    dt = settings.sampling_interval_s
    record = settings.record_s
    n_after = int(round(record / dt))
    n_before = pretrigger_samples(lab, dt)
    count = n_before + n_after
    n_grid = 1 << int(math.ceil(math.log2(_GRID_OVER_RECORD * count)))
    epsilon = _EPSILON_T / (n_grid * dt)
    s = _laplace_variable(n_grid, dt)
    f = np.fft.rfftfreq(n_grid, dt)
    width = lab.walkoff_width_m
    if width is None:
        wavenumbers, weights = np.array([k]), np.array([1.0])
    else:
        if k * width < MIN_QW:
            raise InputError(
                f"{lab.label('pump_radius_m')} = {lab.pump_radius_m!r} m and "
                f"{lab.label('probe_radius_m')} = {lab.probe_radius_m!r} m: walk-off width "
                f"w = {width:.4g} m is {k * width:.3g} / q at k = {k!r} rad/m; finite spots "
                f"need q w >= {MIN_QW:.3g} (spots of several grating periods)")
        wavenumbers, weights = spot_quadrature(k, width, _max_speed(scene), n_after * dt)
    H = (response(scene.monolayer, wavenumbers, f, model, decay_per_s=epsilon)
         if sample is None else sample(wavenumbers, f, model, epsilon))
    phi = settings.sphere_weight
    if phi is None:
        phi = min(1.0, math.pi * scene.monolayer.radius**2 / scene.monolayer.area_per_sphere)
    probe = np.tensordot(weights, (1 - phi) * H[:, :, 1] + phi * H[:, :, 3], axes=1)
    instrument = pump_spectrum(s, lab.pump_duration_s) * detector_spectrum(
        s, settings.bandwidth_Hz)
    acoustic = invert_spectrum(probe / s * instrument, dt, n_grid, -n_before, count)
    after = acoustic[n_before:]
    scale = float(np.max(np.abs(after - after.mean())))
    if not (math.isfinite(scale) and scale > 0):
        raise InputError(f"k = {k!r} rad/m: the simulated acoustic signal is flat "
                         f"(largest excursion {scale!r})")
    signal = acoustic / scale
    rate = 0.0
    if lab.thermal_displacement > 0:
        if lab.thermal_diffusivity_m2_s is None:
            raise InputError(f"{lab.label('thermal_diffusivity_m2_s')}: missing: the thermal "
                             f"background decays at the substrate's thermal diffusivity")
        rate = lab.thermal_diffusivity_m2_s * k**2
        erfc_part, reflectivity = thermal_spectra(s, rate)
        mixed = erfc_part + lab.reflectivity_ratio / math.tan(lab.heterodyne_phase_rad) * (
            reflectivity)
        signal = signal + lab.thermal_displacement * invert_spectrum(
            mixed * instrument, dt, n_grid, -n_before, count)
    if lab.spike_amplitude > 0:
        spike = invert_spectrum(instrument, dt, n_grid, -n_before, count)
        signal = signal + lab.spike_amplitude * spike / float(np.max(np.abs(spike)))
    sigma = 1.0 / (math.sqrt(2.0) * settings.snr)
    first = sigma * _filtered_noise(rng.standard_normal(count), dt, settings.bandwidth_Hz)
    second = sigma * _filtered_noise(rng.standard_normal(count), dt, settings.bandwidth_Hz)
    time = dt * np.arange(-n_before, n_after)
    notes = (f"synth-traces (lab): probe (1 - phi) w0 + phi Z with phi = {phi:.6g}, model "
             f"{model}, {len(wavenumbers)} wavenumbers over the spots (w = "
             f"{width!r} m)",
             f"synth-traces (lab): dt = {dt!r} s, pre-trigger {n_before} samples, record = "
             f"{record!r} s, bandwidth = {settings.bandwidth_Hz!r} Hz, SNR = "
             f"{settings.snr!r}, pump FWHM {lab.pump_duration_s!r} s, thermal "
             f"{lab.thermal_displacement!r} (rate {rate!r} 1/s, reflectivity "
             f"{lab.reflectivity_ratio!r}, phase {lab.heterodyne_phase_rad!r} rad), spike "
             f"{lab.spike_amplitude!r}")
    trace = Trace(time_s=time, signal=signal + first - second, k_rad_per_m=k,
                  wavelength_m=wavelength_m, scene=scene.name, notes=notes,
                  origin="simulated")
    return LabRecord(trace=trace, common=lab.pair_offset + 0.5 * (first + second))


def _grating_text(wavelength_m: float) -> str:
    """A grating period as the acquisition program writes it (``03.40um``), with more
    digits where two decimals of um would change it."""
    micrometres = wavelength_m * 1e6
    text = f"{micrometres:05.2f}"
    if abs(float(text) - micrometres) > 1e-9 * micrometres:
        text = f"{micrometres:.10g}"
    return text + "um"


def format_export(record: LabRecord, sign: str, study: str) -> str:
    """One record of `record` (``sign`` POS or NEG) as a lab export: tab-separated header
    lines (``Study Name``, ``Sign``, ``Grating Spacing``, ``dt``, ...), a line holding a
    tab, ``Time<TAB>Amplitude`` and one sample a row, both printed as ``%.6E`` (the digits
    of the acquisition program's exports; the reader accepts times so rounded)."""
    trace = record.trace
    values = record.pos if sign == "POS" else record.neg
    wavelength = trace.wavelength_m or 2 * math.pi / trace.k_rad_per_m
    header = [("Study Name", study), ("Sample Name", "monofit synth-traces"),
              ("Run Name", "simulated"), ("Sign", sign),
              ("Grating Spacing", _grating_text(wavelength)),
              ("Number Traces", "1"), ("dt", f"{trace.sampling_interval_s:.6E}")]
    lines = [f"{key}\t{value}" for key, value in header]
    lines += ["\t", "Time\tAmplitude"]
    lines += [f"{t:.6E}\t{a:.6E}" for t, a in zip(trace.time_s, values)]
    return "\r\n".join(lines) + "\r\n"


def pair_paths(folder: str | Path, count: int, name: str) -> list[tuple[Path, Path]]:
    """The POS and NEG files of `count` records of the scene `name`:
    ``folder/<slug>_<index>-POS-1.txt`` and ``-NEG-1.txt`` (the reader pairs them by name).

    Raises
    ------
    InputError
        As :func:`monofit.studies.synth_traces.trace_paths`, for ``*.txt`` files.
    """
    folder = check_output_folder(folder)
    width = max(2, len(str(count - 1)))
    pairs = [tuple(output_path(folder, f"{slug(name)}_{index:0{width}d}-{sign}-1.txt",
                               what=f"scene name = {name!r} (folder {str(folder)!r})")
                   for sign in ("POS", "NEG")) for index in range(count)]
    targets = {path.name for pair in pairs for path in pair}
    for pair in pairs:
        for path in pair:
            if os.path.lexists(path):
                check_output_file(path)
    if folder.is_dir():
        stale = sorted(path.name for path in folder.glob("*.txt") if path.name not in targets)
        if stale:
            raise InputError(
                f"--out {folder}: holds {len(stale)} other export file(s) ({stale[0]}"
                f"{' and more' if len(stale) > 1 else ''}) that this run would not replace; an "
                f"extract of the folder would mix them in: remove them or choose another folder")
    return pairs


def write_pairs(folder: str | Path, records, name: str) -> list[tuple[Path, Path]]:
    """Write each of `records` (LabRecord) as a POS/NEG pair of lab exports
    (:func:`format_export`, :func:`pair_paths`), all or none. Returns the pairs."""
    records = list(records)
    pairs = pair_paths(folder, len(records), name)
    Path(folder).mkdir(parents=True, exist_ok=True)
    with ExitStack() as stack:
        for (pos, neg), record in zip(pairs, records):
            for path, sign in ((pos, "POS"), (neg, "NEG")):
                temporary = stack.enter_context(atomic_path(path))
                with open(temporary, "x", encoding="utf-8", newline="") as stream:
                    stream.write(format_export(record, sign, name))
                    stream.flush()
                    os.fsync(stream.fileno())
    return pairs

