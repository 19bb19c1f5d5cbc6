"""Extraction benchmark on traces as a lab records them: detection, bias, RMS error, stated
sigmas and coverage of every true line, and spurious lines, for the installed extraction and
the FFT + Lorentzian baseline side by side.

The simulator (:mod:`monofit.studies.lab_traces`, reached through
:func:`monofit.studies.synth_traces.trace_at`) and the estimators
(:func:`monofit.extraction.extract_lines` with its defaults, the fit starting at
:func:`monofit.extraction.settling_start` as ``monofit extract`` starts it by default, and
:func:`monofit.extraction.baseline.fft_lorentzian` on the same samples) are called as they
are: the benchmark changes neither, so it measures whatever extraction is installed.

Cases
    A shipped isolated and an interacting scene (``silica-isolated``, ``silica-interacting``)
    at a few grating periods, each measured with one set of lab features on
    (:data:`FEATURES`): ``control`` (the lab path with every feature off: a plane wave, a
    step of stress, the 1 GHz lab detector and its band-limited noise), ``lab`` (every
    feature at the lab defaults), ``spots`` (150 / 50 um spots only), ``thermal`` (the
    thermal gratings through the heterodyne phase only), ``pump+detector`` (the 650 ps
    pump; the detector is the lab one in every case), and ``spread`` (the control with
    ``[contact] stiffness_spread = 0.1``, isolated scene only). SNR and sampling are the
    scene's defaults (:func:`monofit.studies.synth_traces.default_settings`).
Noise draws
    The noiseless trace is simulated once per case (SNR 1e12: noise below 1e-12 of the
    signal); each draw adds the simulator's own noise, two records of white normals through
    the detector's two-pole low pass, each of sd 1 / (sqrt 2 snr), their difference
    (:func:`lab_noise`, the same numbers as the simulator draws from the same generator:
    tested). Seeded: every case has its own child stream of ``seed``.
Truth per line
    Every branch of the scene's trace model at the grating's k from :func:`monofit.models.
    solve` (``leaky=True`` where the model allows it: bound lines and leaky poles, Re f the
    line's frequency, FWHM Im omega / pi; bound only otherwise), in the band 2 / T to the
    Nyquist frequency less 2 / T. A spread scene's truth is its median contact's (the
    spread's own shift of the line shows as bias). The true width is stated where the line
    is a Lorentzian: without spots. With spots a line's envelope is exp(-gamma t)
    exp(-(v_g t / w)^2) (walk-off, :mod:`monofit.studies.lab_traces`), no Lorentzian: only
    its frequency is scored and the walk-off time w / abs(v_g) is given (``walkoff_ns``,
    v_g by central differences of the branch, w the walk-off width).
Matching
    An extracted line belongs to the true line nearest it when within the window of that
    line, min(1 / T, half the gap to the neighbouring true lines), T the fitted record;
    each true line takes at most one (the nearest) extracted line. Extracted lines that
    belong to none are spurious; ``spurious_bulk`` counts those within 1 / T of the bulk
    waves' frequencies c_T k / 2 pi and c_L k / 2 pi (arrivals that are no damped sinusoid).

Columns per case, method and true line (:func:`line_table`): ``detected`` (fraction of
draws), ``bias_MHz``, ``rms_MHz``, ``rms_over_sigma`` (RMS error over the mean stated
sigma), ``cover68`` / ``cover95`` (fraction of draws with abs(error) / sigma below 1 and
1.96) with ``cover68_se`` / ``cover95_se`` (their binomial standard errors at the nominal
levels, sqrt(p (1 - p) / n)), ``fwhm_bias_MHz`` (where the true width is stated),
``spurious_per_trace`` and ``spurious_bulk_per_trace`` (per case and method).

Resolution (:func:`resolution_table`): two lines 0.5 / T apart at SNR 100 and 1000, ideal
(:func:`monofit._bench.extraction_bench.extraction_bench`'s two-line case) and lab (the same two
lines on the lab thermal background and spike at the lab defaults, through the 650 ps pump
and the 1 GHz detector, after a 25 ns pre-trigger, in the lab's band-limited noise, fitted
from :func:`~monofit.extraction.settling_start`). The lab pair has no walk-off: lines 0.5 / T
apart are the flat sphere lines (v_g ~ 0, lasting microseconds behind the lab spots); a
dispersive line behind them lives w / v_g ~ 33 ns, 10 MHz wide, and no two such lines
2.5 MHz apart are resolvable by any method.

Run ``python tests/helpers/bench_lab_extraction.py`` (prints the tables, writes them as CSV
to a folder given).
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..errors import InputError
from ..extraction import damped_sinusoids, extract_lines, fit_cramer_rao, settling_start
from ..extraction.baseline import fft_lorentzian
from ..formats.benchmarks import SCENES_DIR
from ..formats.scene import Scene, load_scene
from ..models import DispersionError, resonances, solve
from ..studies.lab_traces import (
    LAB_BANDWIDTH_HZ,
    LAB_DEFAULTS,
    detector_spectrum,
    invert_spectrum,
    pump_spectrum,
    thermal_spectra,
    walkoff_width,
)
from ..studies.synth_traces import default_settings, trace_at, trace_model

__all__ = ["FEATURES", "LabBenchResult", "PERIODS_M", "SCENES", "coverage", "lab_noise",
           "lab_noise_autocovariance", "main", "markdown_tables", "plot_lab_bench",
           "lab_extraction_bench", "line_table", "match_lines", "resolution_table",
           "speed_table", "truth_lines"]

#: The lab features of each case: ``[measurement]`` keys (the lab defaults where a key is on)
#: and ``[contact]`` keys. ``pretrigger_s = 0`` alone turns the lab path on with every feature
#: at its neutral value.
FEATURES = {
    "control": {"measurement": {"pretrigger_s": 0.0}},
    "lab": {"measurement": {"realism": "lab"}},
    "spots": {"measurement": {"pump_radius_m": LAB_DEFAULTS["pump_radius_m"],
                              "probe_radius_m": LAB_DEFAULTS["probe_radius_m"]}},
    "thermal": {"measurement": {"thermal_displacement": LAB_DEFAULTS["thermal_displacement"]}},
    "pump+detector": {"measurement": {"pump_duration_s": LAB_DEFAULTS["pump_duration_s"]}},
    "spread": {"measurement": {"pretrigger_s": 0.0}, "contact": {"stiffness_spread": 0.1}},
}
#: Shipped scenes benchmarked; the spread case is run on the isolated one only.
SCENES = ("silica-isolated", "silica-interacting")
#: Grating periods (m).
PERIODS_M = (3e-6, 10e-6)
#: Thermal diffusivity of the scenes' substrate, fused silica (m^2/s).
SILICA_DIFFUSIVITY = 8.5e-7
_Z68, _Z95 = 1.0, 1.959964
_P68, _P95 = 0.682689, 0.9500042


@dataclass(frozen=True, eq=False)
class LabBenchResult:
    """The benchmark's tables: per case, method and true line (:func:`line_table`), and the
    resolution of close lines (:func:`resolution_table`); seconds taken."""

    lines: pd.DataFrame
    resolution: pd.DataFrame
    seconds: float


def coverage(errors, sigmas, z: float) -> tuple[float, int]:
    """Fraction of ``abs(errors) / sigmas`` below `z`, and the count it is taken over.

    Raises
    ------
    ValueError
        Shapes differ, or a sigma is not positive and finite (no coverage can be stated).
    """
    errors = np.asarray(errors, dtype=float)
    sigmas = np.asarray(sigmas, dtype=float)
    if errors.shape != sigmas.shape:
        raise ValueError(f"`errors` and `sigmas` must have one shape, got {errors.shape} and "
                         f"{sigmas.shape}")
    if not np.all(np.isfinite(sigmas) & (sigmas > 0)):
        raise ValueError("every stated sigma must be positive and finite, got "
                         f"{sigmas[~(np.isfinite(sigmas) & (sigmas > 0))][:3]!r}")
    if errors.size == 0:
        return math.nan, 0
    return float(np.mean(np.abs(errors) / sigmas < z)), int(errors.size)


def lab_noise(rng: np.random.Generator, count: int, dt: float, bandwidth_Hz: float,
              snr: float) -> np.ndarray:
    """The noise of a lab trace (POS - NEG) of `count` samples: two records of standard
    normals drawn from `rng` in turn, each through the two-pole detector (circularly, scaled
    back to unit variance) and of sd 1 / (sqrt 2 `snr`), the first less the second."""
    f = np.fft.fftfreq(count, dt)
    gain = detector_spectrum(2j * math.pi * f, bandwidth_Hz)
    norm = math.sqrt(float(np.mean(np.abs(gain) ** 2)))
    sigma = 1.0 / (math.sqrt(2.0) * snr)
    records = [np.fft.ifft(np.fft.fft(rng.standard_normal(count)) * gain).real / norm
               for _ in range(2)]
    return sigma * (records[0] - records[1])


def lab_noise_autocovariance(count: int, dt: float, bandwidth_Hz: float,
                             snr: float) -> np.ndarray:
    """The autocovariance c_0 ... c_(count-1) of :func:`lab_noise` (signal units squared).

    The noise is circular: two independent records of white normals, each multiplied by
    the detector's gain G_k on the FFT's frequencies and divided by sqrt(mean abs(G)^2),
    of variance 1 / (2 snr^2) each. Its covariance is the circulant whose first column is
    the inverse FFT of the spectrum S_k = abs(G_k)^2 / (mean abs(G)^2 snr^2); c_0 =
    1 / snr^2. Any run of samples of it has the Toeplitz covariance c_abs(i-j)."""
    f = np.fft.fftfreq(count, dt)
    power = np.abs(detector_spectrum(2j * math.pi * f, bandwidth_Hz)) ** 2
    return np.fft.ifft(power / (np.mean(power) * snr**2)).real


def case_scene(scene: Scene, wavelength_m: float, feature: str) -> Scene:
    """`scene` at the single grating period `wavelength_m` with the lab features of
    ``FEATURES[feature]``."""
    keys = FEATURES[feature]
    measurement = dataclasses.replace(
        scene.measurement, wavelengths_m=np.array([wavelength_m]),
        k_rad_per_m=np.array([2 * math.pi / wavelength_m]),
        thermal_diffusivity_m2_s=SILICA_DIFFUSIVITY, **keys["measurement"])
    monolayer = dataclasses.replace(scene.monolayer, **keys.get("contact", {}))
    return dataclasses.replace(scene, measurement=measurement, monolayer=monolayer)


def truth_lines(scene: Scene, k: float, band_Hz: tuple[float, float]) -> pd.DataFrame:
    """The true lines of `scene` at `k` (rad/m) in `band_Hz` (module docstring): columns
    ``f_Hz``, ``fwhm_Hz`` (Im omega / pi), ``kind`` (bound or leaky) and ``v_g_m_s`` (bound
    lines; NaN for leaky ones)."""
    monolayer = dataclasses.replace(scene.monolayer, stiffness_spread=0.0, diameter_spread=0.0)
    model = trace_model(scene)
    c_T = resonances(monolayer)["c_T_m_per_s"]
    try:
        omega = np.asarray(solve(monolayer, [k], model=model, leaky=True).omega[0])
    except (ValueError, DispersionError):
        omega = np.asarray(solve(monolayer, [k], model=model).omega[0], dtype=complex)
    omega = omega[np.isfinite(omega)]
    f = omega.real / (2 * math.pi)
    keep = (f > band_Hz[0]) & (f < band_Hz[1])
    omega, f = omega[keep], f[keep]
    step = 1e-4 * k
    sides = [solve(monolayer, [k + sign * step], model=model).f_Hz[0] for sign in (1, -1)]
    sides = [side[np.isfinite(side)] for side in sides]
    kind, v_g = [], []
    for value, pole in zip(f, omega):
        bound = pole.real < c_T * k * (1 - 1e-9) and abs(pole.imag) <= 1e-9 * pole.real
        kind.append("bound" if bound else "leaky")
        if bound and all(side.size for side in sides):
            up, down = (side[np.argmin(np.abs(side - value))] for side in sides)
            v_g.append(2 * math.pi * (up - down) / (2 * step))
        else:
            v_g.append(math.nan)
    order = np.argsort(f)
    return pd.DataFrame({"f_Hz": f[order], "fwhm_Hz": (omega.imag / math.pi)[order],
                         "kind": np.array(kind, dtype=object)[order],
                         "v_g_m_s": np.array(v_g)[order]})


def match_lines(true_Hz, found_Hz, record_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Which extracted line belongs to each true line (module docstring, Matching).

    Returns
    -------
    owner : ndarray of int, shape (n_true,)
        Index into `found_Hz` of each true line's line, -1 where none.
    spurious : ndarray of int
        Indices of the extracted lines that belong to no true line.
    """
    true = np.asarray(true_Hz, dtype=float)
    found = np.asarray(found_Hz, dtype=float)
    gaps = np.full(true.size, np.inf)
    if true.size > 1:
        diff = np.diff(true)
        gaps[:-1] = diff
        gaps[1:] = np.minimum(gaps[1:], diff)
    window = np.minimum(1.0 / record_s, 0.5 * gaps)
    owner = np.full(true.size, -1)
    if found.size and true.size:
        distance = np.abs(found[None, :] - true[:, None])
        candidates = sorted((distance[j, i], j, i) for j in range(true.size)
                            for i in range(found.size) if distance[j, i] < window[j])
        taken = set()
        for _, j, i in candidates:
            if owner[j] < 0 and i not in taken:
                owner[j] = i
                taken.add(i)
    spurious = np.array([i for i in range(found.size) if i not in set(owner.tolist())],
                        dtype=int)
    return owner, spurious


def _estimates(time_s, signal, options=None, uncertainties=()):
    """The extraction's and the baseline's (f, sigma, fwhm) on the samples from the
    settling start on, and the record they fit (s). `options` are passed to
    :func:`~monofit.extraction.extract_lines`; each of `uncertainties` adds the same lines
    with their sigmas by that method as ``"extraction:<method>"``."""
    start = settling_start(time_s, signal)
    kept = time_s >= start
    t, s = time_s[kept], signal[kept]
    record = len(t) * (t[1] - t[0])
    # The whole record with its start, as `monofit extract` fits it: the samples before the
    # start give the pump (the Gaussian envelopes' centre, the thermal background's origin).
    fit = extract_lines(time_s, signal, start_s=start, **(options or {}))
    found = {
        "extraction": [(line.f_Hz, line.sigma_Hz, line.fwhm_Hz) for line in fit.lines],
        "baseline": [(peak.f_Hz, peak.sigma_Hz, peak.fwhm_Hz) for peak in fft_lorentzian(t, s)],
    }
    for method in uncertainties:
        found[f"extraction:{method}"] = [(line.f_Hz, line.sigma_Hz, line.fwhm_Hz)
                                         for line in fit.with_uncertainty(method).lines]
    return record, found


def _summary(errors, sigmas, fwhm_errors, draws):
    errors, sigmas = np.asarray(errors), np.asarray(sigmas)
    n = errors.size
    row = {"draws": draws, "detected": n / draws}
    if n:
        c68, _ = coverage(errors, sigmas, _Z68)
        c95, _ = coverage(errors, sigmas, _Z95)
        rms = float(np.sqrt(np.mean(errors ** 2)))
        row.update(bias_MHz=float(np.mean(errors)) / 1e6, rms_MHz=rms / 1e6,
                   rms_over_sigma=rms / float(np.mean(sigmas)), cover68=c68, cover95=c95,
                   cover68_se=math.sqrt(_P68 * (1 - _P68) / n),
                   cover95_se=math.sqrt(_P95 * (1 - _P95) / n))
    else:
        row.update(bias_MHz=math.nan, rms_MHz=math.nan, rms_over_sigma=math.nan,
                   cover68=math.nan, cover95=math.nan, cover68_se=math.nan,
                   cover95_se=math.nan)
    row["fwhm_bias_MHz"] = float(np.mean(fwhm_errors)) / 1e6 if len(fwhm_errors) else math.nan
    return row


def line_table(draws, truth: pd.DataFrame, widths_defined: bool,
               labels: dict) -> list[dict]:
    """Rows of the per-line table from the draws of one case.

    Parameters
    ----------
    draws : list of (record_s, {method: [(f_Hz, sigma_Hz, fwhm_Hz), ...]}, bulk_Hz)
        One entry per noise draw.
    truth : DataFrame
        :func:`truth_lines`.
    widths_defined : bool
        Whether the true FWHM is stated (no spots).
    labels : dict
        Columns put first in every row (scene, period, case).
    """
    rows = []
    methods = draws[0][1].keys() if draws else ()
    for method in methods:
        errors = [[] for _ in range(len(truth))]
        sigmas = [[] for _ in range(len(truth))]
        fwhm_errors = [[] for _ in range(len(truth))]
        spurious, spurious_bulk = 0, 0
        for record, estimates, bulk in draws:
            found = estimates[method]
            owner, extra = match_lines(truth["f_Hz"], [f for f, _, _ in found], record)
            for j, i in enumerate(owner):
                if i >= 0:
                    f, sigma, fwhm = found[i]
                    errors[j].append(f - truth["f_Hz"].iloc[j])
                    sigmas[j].append(sigma)
                    if widths_defined:
                        fwhm_errors[j].append(fwhm - truth["fwhm_Hz"].iloc[j])
            spurious += len(extra)
            spurious_bulk += sum(1 for i in extra if np.min(np.abs(bulk - found[i][0]))
                                 < 1.0 / record)
        for j, line in truth.reset_index(drop=True).iterrows():
            rows.append({**{key: value for key, value in labels.items()
                            if not key.startswith("_")},
                         "method": method, "line": j, "kind": line["kind"],
                         "f_true_MHz": line["f_Hz"] / 1e6,
                         "fwhm_true_MHz": line["fwhm_Hz"] / 1e6 if widths_defined else math.nan,
                         "walkoff_ns": (labels["_width_m"] / abs(line["v_g_m_s"]) * 1e9
                                        if labels.get("_width_m") and line["v_g_m_s"]
                                        and math.isfinite(line["v_g_m_s"]) else math.nan),
                         **_summary(errors[j], sigmas[j], fwhm_errors[j], len(draws)),
                         "spurious_per_trace": spurious / len(draws),
                         "spurious_bulk_per_trace": spurious_bulk / len(draws)})
    return rows


def _run_case(scene: Scene, wavelength_m: float, feature: str, reps: int,
              rng: np.random.Generator, options=None, uncertainties=()) -> list[dict]:
    case = case_scene(scene, wavelength_m, feature)
    k = 2 * math.pi / wavelength_m
    settings = default_settings(case)
    clean = trace_at(case, 0, dataclasses.replace(settings, snr=1e12), seed=0)
    dt = clean.time_s[1] - clean.time_s[0]
    record = clean.time_s[-1] - clean.time_s[0] + dt
    truth = truth_lines(case, k, (2.0 / record, 0.5 / dt - 2.0 / record))
    speeds = resonances(case.monolayer)
    bulk = np.array([speeds["c_T_m_per_s"], speeds["c_L_m_per_s"]]) * k / (2 * math.pi)
    bound = _bound_per_line(clean, truth, settings, options)
    draws = []
    for _ in range(reps):
        signal = clean.signal + lab_noise(rng, len(clean.signal), dt, settings.bandwidth_Hz,
                                          settings.snr)
        fitted, estimates = _estimates(clean.time_s, signal, options, uncertainties)
        draws.append((fitted, estimates, bulk))
    spots = case.measurement.pump_radius_m is not None or case.measurement.realism == "lab"
    width = walkoff_width(LAB_DEFAULTS["pump_radius_m"], LAB_DEFAULTS["probe_radius_m"])
    labels = {"scene": scene.name, "period_um": wavelength_m * 1e6, "case": feature,
              "snr": settings.snr, "_width_m": width if spots else None}
    rows = line_table(draws, truth, not spots, labels)
    for row in rows:
        row["crb_kHz"] = bound[row["line"]] / 1e3
        row["rms_over_crb"] = row["rms_MHz"] * 1e6 / bound[row["line"]]
    return rows


def _bound_per_line(clean, truth, settings, options) -> np.ndarray:
    """The frequency Cramer-Rao bound (Hz) of each true line: that of the extraction's
    own signal model fitted to the noiseless trace (its lines, envelopes and background,
    from the settling start), in the lab noise (:func:`lab_noise_autocovariance`,
    :func:`monofit.extraction.fit_cramer_rao`); NaN where the noiseless fit has no line of
    that true line (:func:`match_lines`)."""
    time_s = clean.time_s
    dt = time_s[1] - time_s[0]
    start = settling_start(time_s, clean.signal)
    fit = extract_lines(time_s, clean.signal, start_s=start, **(options or {}))
    acov = lab_noise_autocovariance(len(time_s), dt, settings.bandwidth_Hz, settings.snr)
    crb = fit_cramer_rao(fit, time_s, acov)
    record = float(np.count_nonzero(time_s >= start)) * dt
    owner, _ = match_lines(truth["f_Hz"], fit.f_Hz, record)
    return np.array([crb.sigma_Hz[i] if i >= 0 else math.nan for i in owner])


def _lab_pair(rng, time_s, truth, snr):
    """Two lines (no walk-off: flat branches) on the lab thermal background and spike,
    through the lab pump and detector, in lab noise; samples at `time_s` (t >= 0) after the
    lab pre-trigger."""
    dt = time_s[1] - time_s[0]
    n_before = int(round(LAB_DEFAULTS["pretrigger_s"] / dt))
    n_after = len(time_s)
    count = n_before + n_after
    n_grid = 1 << int(math.ceil(math.log2(4 * count)))
    epsilon = 12.0 / (n_grid * dt)
    s = 2j * math.pi * np.fft.rfftfreq(n_grid, dt) + epsilon
    grid_t = dt * np.arange(n_grid)
    lines = damped_sinusoids(grid_t, **truth, background="none")
    # The lines' Laplace transform on the grid (times exp(-epsilon t), negligible at its end).
    lines_s = np.fft.rfft(lines * np.exp(-epsilon * grid_t)) * dt
    instrument = pump_spectrum(s, LAB_DEFAULTS["pump_duration_s"]) * detector_spectrum(
        s, LAB_BANDWIDTH_HZ)
    rate = SILICA_DIFFUSIVITY * (2 * math.pi / 3e-6) ** 2
    erfc_part, reflectivity = thermal_spectra(s, rate)
    thermal = LAB_DEFAULTS["thermal_displacement"] * (erfc_part + LAB_DEFAULTS[
        "reflectivity_ratio"] / math.tan(LAB_DEFAULTS["heterodyne_phase_rad"]) * reflectivity)
    signal = invert_spectrum((lines_s + thermal) * instrument, dt, n_grid, -n_before, count)
    spike = invert_spectrum(instrument, dt, n_grid, -n_before, count)
    signal = signal + LAB_DEFAULTS["spike_amplitude"] * spike / float(np.max(np.abs(spike)))
    signal = signal + lab_noise(rng, count, dt, LAB_BANDWIDTH_HZ, snr)
    return dt * np.arange(-n_before, n_after), signal


def resolution_table(reps: int, rng: np.random.Generator, snrs=(100.0, 1000.0),
                     options=None, ideal: bool = True) -> pd.DataFrame:
    """Fraction of draws resolving two lines 0.5 / T apart (module docstring), ideal and lab,
    extraction and baseline: the right number of lines, each within a quarter of the
    separation of its own. `options` are the lab traces' extraction keywords
    (:func:`~monofit.extraction.extract_lines`); without `ideal` the ideal rows are left
    out."""
    from .extraction_bench import DT_S, FWHM_HZ, N_SAMPLES, extraction_bench

    seed = int(rng.integers(2**31))
    rows = []
    if ideal:
        table = extraction_bench(reps=reps, seed=seed, snrs=(), separations=(0.5,),
                                 pair_snrs=tuple(snrs), verbose=False).table
        rows = [{"trace": "ideal", "snr": row.snr, "method": row.method,
                 "resolved": row.resolved} for row in table.itertuples()]
    time_s = np.arange(N_SAMPLES) * DT_S
    record = N_SAMPLES * DT_S
    half = 0.25 / record
    truth = {"f_Hz": np.array([200e6 - half, 200e6 + half]),
             "fwhm_Hz": np.array([FWHM_HZ, FWHM_HZ]), "amplitude": np.array([1.0, 1.0]),
             "phase_rad": np.array([0.4, -1.9])}
    for snr in snrs:
        hits = {"extraction": 0, "baseline": 0}
        for _ in range(reps):
            t, signal = _lab_pair(rng, time_s, truth, snr)
            _, estimates = _estimates(t, signal, options)
            for method, found in estimates.items():
                found = sorted(f for f, _, _ in found)
                near = [f for f in found if abs(f - 200e6) < 2.0 / record]
                hits[method] += len(near) == 2 and all(
                    abs(f - true) < 0.5 * half for f, true in zip(near, truth["f_Hz"]))
        rows += [{"trace": "lab", "snr": snr, "method": method, "resolved": count / reps}
                 for method, count in hits.items()]
    return pd.DataFrame(rows)


def lab_extraction_bench(*, reps: int = 50, seed: int = 20261217, scenes=SCENES,
                         periods_m=PERIODS_M, features=tuple(FEATURES),
                         resolution_reps: int | None = None,
                         verbose: bool = True, options=None,
                         uncertainties=()) -> LabBenchResult:
    """Run the benchmark (module docstring).

    Parameters
    ----------
    reps : int
        Noise draws per case (at least 1).
    seed : int
        Seed of the ``numpy.random.Generator``; each case has its own child stream.
    scenes : sequence of str
        Shipped scene names; ``spread`` runs on the non-interacting ones only.
    periods_m : sequence of float
        Grating periods (m).
    features : sequence of str
        Keys of :data:`FEATURES`.
    resolution_reps : int, optional
        Draws of the resolution table (default `reps`; 0 skips it).
    verbose : bool
        Print the tables and the time taken.
    options : dict, optional
        Keywords of :func:`~monofit.extraction.extract_lines` (``background``,
        ``envelope``, ``uncertainty``, ...): the extraction measured (default: its
        defaults).
    uncertainties : sequence of str
        Covariance methods (:data:`monofit.extraction.UNCERTAINTIES`) whose sigmas of the
        same lines are scored beside, as methods ``"extraction:<method>"`` (no refit).

    Raises
    ------
    InputError
        A feature or scene that is not one of the benchmark's.
    """
    start = time.perf_counter()
    if isinstance(reps, bool) or not isinstance(reps, (int, np.integer)) or reps < 1:
        raise InputError(f"`reps` = {reps!r}: must be an integer >= 1")
    unknown = [name for name in features if name not in FEATURES]
    if unknown:
        raise InputError(f"`features` = {unknown!r}: not among {sorted(FEATURES)}")
    loaded = [load_scene(SCENES_DIR / f"{name}.toml") for name in scenes]
    cases = [(scene, wavelength, feature) for scene in loaded for wavelength in periods_m
             for feature in features
             if not (feature == "spread" and _interacting(scene))]
    streams = np.random.default_rng(seed).spawn(len(cases) + 1)
    rows = []
    for rng, (scene, wavelength, feature) in zip(streams, cases):
        rows += _run_case(scene, wavelength, feature, reps, rng, options, uncertainties)
    lines = pd.DataFrame(rows)
    n_resolution = reps if resolution_reps is None else resolution_reps
    resolution = (resolution_table(n_resolution, streams[-1], options=options) if n_resolution
                  else pd.DataFrame(columns=["trace", "snr", "method", "resolved"]))
    seconds = time.perf_counter() - start
    if verbose:
        with pd.option_context("display.width", 250, "display.max_columns", 30,
                               "display.max_rows", 1000,
                               "display.float_format", "{:.4g}".format):
            print(lines.to_string(index=False))
            print(resolution.to_string(index=False))
        print(f"lab extraction benchmark: {len(cases)} cases x {reps} draws in {seconds:.0f} s")
    return LabBenchResult(lines=lines, resolution=resolution, seconds=seconds)


def _interacting(scene: Scene) -> bool:
    """Whether the spheres are coupled to each other (sphere-sphere springs)."""
    return scene.monolayer.G_N > 0 or scene.monolayer.G_S > 0


def speed_table(traces, options=None, settings=(None, 1)) -> pd.DataFrame:
    """CPU and wall seconds of :func:`~monofit.extraction.extract_lines` per trace under each
    BLAS thread setting (:data:`monofit.extraction._lines.BLAS_THREADS`: None leaves the
    library's own threads, an integer limits them), in one process, from each trace's
    settling start; the least squares' calls and function evaluations, and the lines found.

    Parameters
    ----------
    traces : sequence of (str, ndarray, ndarray)
        (label, time_s, signal) of each trace.
    options : dict, optional
        Keywords of :func:`~monofit.extraction.extract_lines`.
    settings : sequence of int or None
        The thread settings compared, in turn for each trace.
    """
    from ..extraction import _lines

    rows = []
    saved = _lines.BLAS_THREADS, _lines.least_squares
    counts = []

    def counted(*args, **kwargs):
        result = saved[1](*args, **kwargs)
        counts.append(result.nfev)
        return result

    try:
        _lines.least_squares = counted
        for label, time_s, signal in traces:
            start = settling_start(time_s, signal)
            for threads in settings:
                _lines.BLAS_THREADS = threads
                counts.clear()
                cpu, wall = time.process_time(), time.perf_counter()
                fit = extract_lines(time_s, signal, start_s=start, **(options or {}))
                rows.append({"trace": label, "blas_threads": threads or "library",
                             "cpu_s": time.process_time() - cpu,
                             "wall_s": time.perf_counter() - wall,
                             "least_squares_calls": len(counts),
                             "evaluations": int(sum(counts)),
                             "lines_MHz": " ".join(f"{f / 1e6:.3f}" for f in fit.f_Hz)})
    finally:
        _lines.BLAS_THREADS, _lines.least_squares = saved
    return pd.DataFrame(rows)


#: Columns of the Markdown table, per case, true line and method.
_MARKDOWN_COLUMNS = ("detected", "bias_MHz", "rms_MHz", "crb_kHz", "rms_over_crb",
                     "rms_over_sigma", "cover68", "cover95", "spurious_per_trace")


def markdown_tables(result: LabBenchResult) -> str:
    """The benchmark's tables as Markdown: per case and true line, the extraction and the
    baseline in turn (the columns of :data:`_MARKDOWN_COLUMNS`, coverages with their
    binomial standard errors), then the resolution of two lines 0.5 / T apart."""
    lines = result.lines
    if not len(lines):
        lines = pd.DataFrame(columns=["scene", "period_um", "case", "line", "method"])
    head = ["scene", "period (um)", "case", "f true (MHz)", "method", *(
        name.replace("_", " ") for name in _MARKDOWN_COLUMNS)]
    out = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for row in lines.sort_values(["scene", "period_um", "case", "line", "method"],
                                 ascending=[True, True, True, True, False]).itertuples():
        cells = [row.scene, f"{row.period_um:g}", row.case, f"{row.f_true_MHz:.2f}",
                 row.method]
        for name in _MARKDOWN_COLUMNS:
            value = getattr(row, name)
            if name in ("cover68", "cover95") and np.isfinite(value):
                error = getattr(row, f"{name}_se")
                cells.append(f"{value:.2f} ± {error:.2f}")
            elif isinstance(value, float) and not np.isfinite(value):
                cells.append("—")
            else:
                cells.append(f"{value:.3g}")
        out.append("| " + " | ".join(cells) + " |")
    out += ["", "| trace | SNR | method | resolved |", "| --- | --- | --- | --- |"]
    out += [f"| {row.trace} | {row.snr:g} | {row.method} | {row.resolved:.2f} |"
            for row in result.resolution.itertuples()]
    return "\n".join(out) + "\n"


def plot_lab_bench(result: LabBenchResult, figure=None):
    """Figure of the per-line table: RMS error over the Cramer-Rao bound, RMS error over
    the mean stated sigma, and the 95 % coverage (with 2 binomial standard errors about
    0.95), extraction and baseline side by side, one mark per case and detected line."""
    from matplotlib.figure import Figure

    figure = figure if figure is not None else Figure(figsize=(13, 4.5), layout="constrained")
    axes = figure.subplots(1, 3)
    table = result.lines[result.lines["detected"] > 0]
    keys = table[["scene", "period_um", "case", "line"]].drop_duplicates()
    labels = [f"{row.case} {row.period_um:g} um {row.line}" for row in keys.itertuples()]
    styles = {"extraction": ("C0", "o", -0.15), "baseline": ("C3", "s", 0.15)}
    for method, (color, marker, shift) in styles.items():
        rows = keys.merge(table[table["method"] == method], how="left")
        x = np.arange(len(rows)) + shift
        axes[0].plot(x, rows["rms_over_crb"], marker, color=color, label=method)
        axes[1].plot(x, rows["rms_over_sigma"], marker, color=color, label=method)
        axes[2].errorbar(x, rows["cover95"], yerr=2 * rows["cover95_se"], fmt=marker,
                         color=color, ms=4, label=method)
    for ax, level, title in ((axes[0], 1.2, "RMS error / Cramer-Rao bound"),
                             (axes[1], 1.0, "RMS error / mean stated sigma"),
                             (axes[2], 0.95, "95 % coverage")):
        ax.axhline(level, color="k", lw=0.8, ls=":")
        ax.set_xticks(np.arange(len(labels)), labels, rotation=70, fontsize=6)
        ax.set_title(title)
        ax.legend(fontsize=7)
    axes[0].set_yscale("log")
    axes[1].set_yscale("log")
    return figure


def main(argv=None) -> None:
    """``python -m monofit._bench.lab_extraction_bench --out FOLDER --name NAME ...``: run
    the benchmark and write NAME_lines.csv, NAME_resolution.csv, NAME.md and NAME.png."""
    import argparse
    from pathlib import Path

    from ..formats.files import save_figure, write_text

    parser = argparse.ArgumentParser(description="extraction benchmark on lab traces")
    parser.add_argument("--reps", type=int, default=100)
    parser.add_argument("--seed", type=int, default=20261217)
    parser.add_argument("--scenes", default=",".join(SCENES))
    parser.add_argument("--periods-um", default=",".join(f"{p * 1e6:g}" for p in PERIODS_M))
    parser.add_argument("--features", default=",".join(FEATURES))
    parser.add_argument("--resolution-reps", type=int, default=None)
    parser.add_argument("--envelope", default=None)
    parser.add_argument("--background", default=None)
    parser.add_argument("--out", required=True, help="folder of the tables and the figure")
    parser.add_argument("--name", default="lab_extraction")
    args = parser.parse_args(argv)
    options = {key: value for key, value in (("envelope", args.envelope),
                                             ("background", args.background)) if value}
    result = lab_extraction_bench(
        reps=args.reps, seed=args.seed, scenes=tuple(args.scenes.split(",")),
        periods_m=tuple(float(p) * 1e-6 for p in args.periods_um.split(",")),
        features=tuple(name for name in args.features.split(",") if name),
        resolution_reps=args.resolution_reps,
        options=options or None)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / f"{args.name}_lines.csv", result.lines.to_csv(index=False))
    write_text(out / f"{args.name}_resolution.csv", result.resolution.to_csv(index=False))
    write_text(out / f"{args.name}.md", markdown_tables(result))
    if len(result.lines):
        save_figure(plot_lab_bench(result), out / f"{args.name}.png")


if __name__ == "__main__":
    main()
