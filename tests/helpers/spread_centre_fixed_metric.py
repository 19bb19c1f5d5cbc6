"""The spread lines' extracted centres under a fixed noise metric, against the default
extraction's (prints numbers; no test).

    python tests/helpers/spread_centre_fixed_metric.py run W S FIRST_SEED LAST_SEED SNR OUT
    python tests/helpers/spread_centre_fixed_metric.py summary OUT [OUT ...]
    python tests/helpers/spread_centre_fixed_metric.py noiseless W S SNR
    python tests/helpers/spread_centre_fixed_metric.py ensemble W S [RECORD_LINE_MODULE]
    python tests/helpers/spread_centre_fixed_metric.py linear W S INDEX DRAWS SNR [search]

The default extraction whitens a lab trace by an AR model fitted to the fit's residual,
which on a spread-broadened sphere line holds the line-shape misfit as well as the noise
(lag-1 coefficient 0.89-0.99 where the detector's noise alone has 0.54): its centre moves
with that coefficient from draw to draw and with the SNR
(``tests/helpers/spread_centre_offsets.py``). Here each trace of the whole-chain scene
``silica-spread-five-periods`` (at truth W, S; seeds [FIRST_SEED, LAST_SEED); SNR) is
extracted four ways, on the same samples and the same detection (steps 1-2 of
:func:`monofit.extraction.extract_lines`):

``default``
    :func:`monofit.extraction.extract_peaks` as the chain calls it.
``pre``
    The noise model of the noise alone: the detector's two-pole model fitted (restricted
    likelihood, :func:`monofit.extraction._detector_noise.fit_detector`) to the trace's
    pre-trigger samples only (a constant their only column), its corner and level then
    held fixed. The samples are whitened by the AR(:data:`WHITEN_ORDER`) filter of that
    autocovariance (Levinson-Durbin), the line search and count (steps 3-4) run under it,
    and the sigmas are the sandwich of that estimator under the model's covariance
    (:func:`monofit.extraction._uncertainty.covariance_under`), with no factor for the
    model's own uncertainty.
``true``
    The same with the simulator's own noise model (corner :data:`TRUE_CUTOFF_HZ`; level
    from the pre-trigger samples at that corner): the metric identical in every draw.
``pre_n`` / ``true_n``
    The default's lines refitted under those fixed metrics from where the default put them
    (its line count kept): the metric's effect without a change of line count.

Each period's sphere line (the line nearest the likelihood's ``|<Z>|^2`` line below
:data:`~spread_centre_offsets.SPHERE_BAND_HZ`) is written as one JSON line to OUT;
``summary`` prints, per period and way, the mean offset from the likelihood's line (its
standard error), the scatter over draws, the mean stated sigma, their ratio, the mean
offset in sigmas, the correlation of the offset with the default's AR(1) coefficient and
with the default's offset, and the mean line count. About 45 s of CPU a seed.

``noiseless``: per period the noiseless record's line (SNR 1e8, seed 1) under each fixed
metric (fitted to the pre-trigger samples of seed 1's draw at SNR, or the true one), the
line count of that draw's search: what the draws' mean should be if the fixed metric makes
the centre a function of the truth alone. ``ensemble W S [RECORD_LINE_MODULE]``: the
pseudo-true line of the lognormal ensemble of the mean sphere's poles over the same window,
white and through the fixed whitening (:func:`ensemble`). ``linear``: the noiseless
record of period INDEX plus DRAWS draws of the simulator's noise refitted under the true
metric, the scatter against the Gauss-Newton sigma and the sigma with the misfit's
curvature (:func:`linear`, :func:`full_hessian_covariance`; about 0.3 s a draw).
"""
import json
import math
import sys
import warnings
from collections import defaultdict
from dataclasses import replace
from pathlib import Path

import numpy as np
from numpy.polynomial.hermite_e import hermegauss
from scipy.linalg import solve_toeplitz, toeplitz
from scipy.optimize import least_squares

from monofit import load_scene
from monofit.extraction import ExtractionWarning, _detector_noise, _lines, _model, extract_peaks
from monofit.extraction._pencil import pencil_basis
from monofit.extraction._uncertainty import covariance_under
from monofit.formats.peaks import Peaks
from monofit.inference.likelihood import PeakLikelihood
from monofit.inference.params import build_problem
from monofit.studies.calibration import prepare_scene
from monofit.studies.synth import true_parameters
from monofit.studies.synth_traces import (
    default_settings,
    settling_time,
    synthesize_traces,
    trace_at,
    trace_model,
)

sys.path.insert(0, str(Path(__file__).resolve().parent))
from spread_centre_offsets import (
    SCENE_FILE,
    SPHERE_BAND_HZ,
    model_lines,
    truth_scene,
)

#: Order of the AR filter that whitens the fixed noise model (its autocovariance by
#: Levinson-Durbin).
WHITEN_ORDER = 8
#: The lab simulator's detector corner (Hz, :mod:`monofit.studies.lab_traces`).
TRUE_CUTOFF_HZ = 1e9
WAYS = ("default", "pre", "true", "pre_n", "true_n")


def whitening(acov: np.ndarray, order: int = WHITEN_ORDER) -> np.ndarray:
    """The AR(`order`) whitening filter [1, -phi_1, ..., -phi_p] of the autocovariance
    `acov` (c_0 first): the Yule-Walker equations of the model itself."""
    phi = solve_toeplitz(acov[:order], acov[1:order + 1])
    return np.concatenate(([1.0], -phi))


def fixed_noise(detection, cutoff=None):
    """(nu_c, s^2) of the detector model held fixed: fitted to the pre-trigger samples of
    `detection` alone (normalised as the fitted ones), or at `cutoff` (nu_c) with only its
    level from them."""
    if detection.pretrigger is None:
        raise ValueError("the trace has no pre-trigger record to fit the noise model to")
    samples = (detection.pretrigger[-_detector_noise.DETECTOR_MAX_SAMPLES:]
               - detection.offset) / detection.scale
    block = [(np.full((len(samples), 1), 1.0 / math.sqrt(len(samples))), samples)]
    if cutoff is None:
        cutoff, variance, _ = _detector_noise.fit_detector(block)
    else:
        acov = _detector_noise.detector_autocovariance(cutoff, len(samples))
        variance = _detector_noise.restricted_likelihood(acov, block)[1]
    return cutoff, variance


def fixed_metric_fit(detection, cutoff, variance, start=None, min_significance=4.0):
    """The lines of `detection` under the fixed noise model (nu_c `cutoff`, variance
    `variance` of the normalised samples): (f Hz, sigma Hz) of every line, sorted by f, and
    the fit. `start` ((kernel parameters, line count) of a fit of a trace of the same
    sampling): refit its lines from where they are instead of the search."""
    setting = replace(detection.setting, whiten=None)
    count = len(setting.n)
    acov = _detector_noise.detector_autocovariance(cutoff, count)
    setting = replace(setting, whiten=whitening(acov))
    if start is None:
        score = _lines.CRITERIA["bic"]
        k_max = min(6, max(1, 2 * len(detection.peaks)))
        basis = pencil_basis(detection.residual, 2 * k_max + 2)
        fits, scores, plain = _lines._search(setting, basis, detection.residual,
                                             detection.peaks, detection.rate0, k_max, score,
                                             8)
        chosen, _ = _lines._choose(fits, scores, setting, min_significance, score, plain)
    else:
        theta, k = start
        index = _model.background_rate_index(k, setting.kind)
        chosen = setting.refine([theta[4 * j] for j in range(k)],
                                [theta[4 * j + 1] for j in range(k)],
                                theta[index] if index is not None else None)
    k = chosen.n_lines
    covariance = variance * covariance_under(chosen.jacobian, setting.whiten, acov)
    values, line_cov = _model.physical_lines(chosen.theta, covariance, k, detection.dt,
                                             gauss=chosen.gauss)
    sigma = np.sqrt(np.maximum(np.diag(line_cov), 0.0)).reshape(k, 4)[:, 0]
    order = np.argsort(values[:, 0])
    return values[order, 0], sigma[order], chosen


def sphere_line(f, sigma, f_model):
    """(f, sigma) of the line of `f` nearest `f_model` below SPHERE_BAND_HZ, or None."""
    here = np.flatnonzero(np.asarray(f) < SPHERE_BAND_HZ)
    if here.size == 0:
        return None
    i = here[np.argmin(np.abs(np.asarray(f)[here] - f_model))]
    return float(f[i]), float(sigma[i])


def _model_centres(scene, made, extracted, w, s):
    """{k: the likelihood's sphere line (Hz)} at the truth, from the periods of `extracted`."""
    peaks = Peaks(**extracted.peak_columns(), truth=true_parameters(made), scene=made.name,
                  model=trace_model(made), seed=1, origin="simulated")
    f_model, _ = model_lines(scene, peaks, w, s)
    return {float(k): float(f) for k, f in zip(peaks.k_rad_per_m, f_model[:, 0])}


def run(w, s, seeds, snr, out_path):
    scene = prepare_scene(load_scene(SCENE_FILE))
    made = truth_scene(scene, w, s)
    settings = default_settings(made, snr=snr)
    centres = None
    with open(out_path, "a") as out:
        for seed in seeds:
            traces = synthesize_traces(made, settings, seed=seed)
            starts = [settling_time(made, t.k_rad_per_m) for t in traces]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ExtractionWarning)
                extracted = extract_peaks(traces, start_s=starts)
                if centres is None:
                    centres = _model_centres(scene, made, extracted, w, s)
                for trace, start_s, fit in zip(traces, starts, extracted.fits):
                    k = float(trace.k_rad_per_m)
                    row = {"w": w, "s": s, "snr": snr, "seed": seed,
                           "um": round(2 * math.pi / k * 1e6, 3), "model_Hz": centres[k],
                           "phi": list(fit.noise_ar)}
                    line = sphere_line(fit.f_Hz, fit.sigma_Hz, centres[k])
                    row["default"] = line + (len(fit.lines),) if line else None
                    detection = _lines._detect(trace.time_s, trace.signal, "exponential",
                                               start_s, None, None, 8, 0.01)
                    for name, cutoff in (("pre", None),
                                         ("true", TRUE_CUTOFF_HZ * detection.dt)):
                        nu, variance = fixed_noise(detection, cutoff)
                        row[f"{name}_cutoff_Hz"] = nu / detection.dt
                        for suffix, begin in (("", None), ("_n", (fit._theta, len(fit.lines)))):
                            f, sigma, chosen = fixed_metric_fit(detection, nu, variance,
                                                                begin)
                            line = sphere_line(f, sigma, centres[k])
                            row[name + suffix] = line + (len(f),) if line else None
                    out.write(json.dumps(row) + "\n")
                    out.flush()
            print(f"seed {seed} done", flush=True)


def noiseless(w, s, snr):
    """Per period: the noiseless record's line under each fixed metric (the noise model of
    seed 1's draw at `snr`, its level scaled to the SNR-1e8 trace) and the default's."""
    scene = prepare_scene(load_scene(SCENE_FILE))
    made = truth_scene(scene, w, s)
    noisy = synthesize_traces(made, default_settings(made, snr=snr), seed=1)
    clean = synthesize_traces(made, default_settings(made, snr=1e8), seed=1)
    rows = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExtractionWarning)
        for a, b in zip(noisy, clean):
            start_s = settling_time(made, a.k_rad_per_m)
            um = round(2 * math.pi / a.k_rad_per_m * 1e6, 3)
            d_noisy = _lines._detect(a.time_s, a.signal, "exponential", start_s, None, None,
                                     8, 0.01)
            d_clean = _lines._detect(b.time_s, b.signal, "exponential", start_s, None, None,
                                     8, 0.01)
            rows[um] = {}
            for name, cutoff in (("pre", None), ("true", TRUE_CUTOFF_HZ * d_noisy.dt)):
                nu, _ = fixed_noise(d_noisy, cutoff)
                # the noisy draw's search and count: the noiseless record refitted from its
                # lines (the detection of the noiseless trace finds every line, at any SNR)
                _, _, chosen = fixed_metric_fit(d_noisy, nu, 1.0)
                f, _, _ = fixed_metric_fit(d_clean, nu, 1.0, start=(chosen.theta, chosen.n_lines))
                rows[um][name] = [float(x) for x in f if x < SPHERE_BAND_HZ]
            print(um, rows[um], flush=True)
    return rows


def pseudo_true_filtered(time_s, signal, start_s, whiten, f_start_Hz, fwhm_start_Hz=11e6):
    """(f, FWHM) (Hz) of the damped sinusoid (with the extraction's background c0 + c1
    exp(-r t)) nearest `signal` over t >= `start_s` in least squares, the residual through
    the FIR filter `whiten` ([w_0, ..., w_p], out_i = sum_l w_l x_(i+p-l)); the best of six
    starting phases. The extraction's model written out again
    (:mod:`monofit.extraction._model`)."""
    kept = time_s >= start_s
    t = time_s[kept] - time_s[kept][0]
    y = signal[kept]
    scale = float(np.max(np.abs(y)))
    order = len(whiten) - 1

    def model(p):
        f, g, a, b, c0, c1, r = p
        return (np.exp(-g * t) * (a * np.cos(2 * np.pi * f * t) + b * np.sin(2 * np.pi * f * t))
                + c0 + c1 * np.exp(-r * t))

    best = None
    for phase in np.linspace(0.0, 2 * np.pi, 6, endpoint=False):
        p0 = np.array([f_start_Hz, np.pi * fwhm_start_Hz, scale * np.cos(phase),
                       scale * np.sin(phase), 0.0, 0.1 * scale, 3e7])
        units = np.abs(p0) + 1e-3 * scale

        def residual(q, units=units):
            r = (y - model(q * units)) / scale
            out = whiten[0] * r[order:]
            for lag in range(1, order + 1):
                out = out + whiten[lag] * r[order - lag: len(r) - lag]
            return out

        fit = least_squares(residual, p0 / units, x_scale="jac", xtol=1e-14, ftol=1e-14,
                            gtol=1e-14, max_nfev=20000)
        if best is None or fit.cost < best[0]:
            best = (fit.cost, fit.x * units)
    return best[1][0], best[1][1] / np.pi


def ensemble_signal(time_s, pole_Hz, spread, nodes=40):
    """Re of the lognormal ensemble of poles F exp(b xi - b^2), b = spread / 2, xi ~ N(0, 1)
    (probabilists' Gauss-Hermite, `nodes`), each exp(2 pi i F_j t), equal weights."""
    xi, weights = hermegauss(nodes)
    weights = weights / weights.sum()
    b = 0.5 * spread
    poles = pole_Hz * np.exp(b * xi - b * b)
    return (np.exp(2j * np.pi * np.outer(time_s, poles)) @ weights).real


def ensemble(w, s, record_line_path=None):
    """Per period: the likelihood's |<Z>|^2 line, the mean sphere's pole, and the
    pseudo-true line of the lognormal ensemble of poles over the extraction's window, in
    least squares (white) and through the fixed whitening of the simulator's noise (the
    :data:`TRUE_CUTOFF_HZ` detector, AR(:data:`WHITEN_ORDER`)); with a record_line module
    path (`record_line_path`: a copy of a spread_widths module with ``record_line``, the
closed form of the white case) also that."""
    scene = prepare_scene(load_scene(SCENE_FILE))
    made = truth_scene(scene, w, s)
    settings = default_settings(made)
    k_all = np.asarray(made.measurement.k_rad_per_m, dtype=float)
    dt = settings.sampling_interval_s
    peaks = Peaks(k_rad_per_m=k_all, f_Hz=np.full(len(k_all), 130e6),
                  sigma_Hz=np.full(len(k_all), 1e6), fwhm_Hz=np.full(len(k_all), 10e6),
                  fwhm_sigma_Hz=np.full(len(k_all), 1e6), truth=true_parameters(made),
                  scene=made.name, model=trace_model(made), seed=1, origin="simulated")
    f_model, _ = model_lines(scene, peaks, w, s)
    problem = build_problem(scene, peaks, "elastic-longwave")
    u = np.array([[problem.free[0].to_u(w), problem.free[1].to_u(s)]])
    likelihood = PeakLikelihood(problem, peaks, visibility=scene.visibility)
    omega, _ = likelihood._solve(u)
    acov = _detector_noise.detector_autocovariance(TRUE_CUTOFF_HZ * dt, 64)
    whiten = whitening(acov)
    record_line = None
    if record_line_path:
        sys.path.insert(0, str(Path(record_line_path).parent))
        record_line = __import__(Path(record_line_path).stem).record_line
    out = {}
    for i, k in enumerate(k_all):
        um = round(2 * math.pi / k * 1e6, 3)
        pole = omega[0, likelihood.k_index[i], 0] / (2 * math.pi)
        start = settling_time(made, k)
        end = settings.record_s if getattr(settings, "record_s", None) else 100e-9
        time = np.arange(0.0, end, dt)
        signal = ensemble_signal(time, complex(pole), s)
        white = pseudo_true_filtered(time, signal, start, np.array([1.0]), pole.real)[0]
        whitened = pseudo_true_filtered(time, signal, start, whiten, pole.real)[0]
        closed = (float(record_line(pole.real, pole.imag, s, start, time[-1])[0])
                  if record_line else math.nan)
        out[um] = (float(f_model[i, 0]), complex(pole), white, whitened, closed)
        print(f"{um:4.0f} um  |<Z>|^2 {f_model[i, 0] / 1e6:.3f} MHz  pole {pole.real / 1e6:.3f}"
              f" + {pole.imag / 1e6:.3f}i  ensemble - |<Z>|^2: white "
              f"{(white - f_model[i, 0]) / 1e6:+.3f}, whitened "
              f"{(whitened - f_model[i, 0]) / 1e6:+.3f}"
              f", record_line {(closed - f_model[i, 0]) / 1e6:+.3f} MHz  (window "
              f"{start * 1e9:.1f}-{time[-1] * 1e9:.1f} ns)", flush=True)
    return out


def full_hessian_covariance(setting, fit, acov, variance):
    """Covariance of the parameters of `fit` (through the filter of `setting`) under noise
    of autocovariance `variance` * `acov`, to first order in the noise with the misfit's
    curvature kept: H^-1 J^T W Sigma W^T J H^-1, H the derivative of the gradient
    -J(theta)^T r(theta) (central differences of the analytic Jacobian), where the
    Gauss-Newton sandwich puts J^T J for H."""
    def gradient(theta):
        model, jac = _model.model_jacobian(setting.n, theta, fit.n_lines, setting.kind,
                                           gauss=fit.gauss, pump=setting.pump)
        return -setting.filtered(jac).T @ setting.filtered(setting.y - model)

    theta = fit.theta
    size = len(theta)
    hessian = np.empty((size, size))
    for i in range(size):
        step = np.zeros(size)
        step[i] = 1e-5 * max(abs(theta[i]), 1e-3)
        hessian[:, i] = (gradient(theta + step) - gradient(theta - step)) / (2 * step[i])
    hessian = 0.5 * (hessian + hessian.T)
    jac = fit.jacobian
    whiten = setting.whiten
    order = len(whiten) - 1
    count = jac.shape[0] + order
    adjoint = np.zeros((count, size))
    for lag, tap in enumerate(whiten):
        adjoint[order - lag: count - lag] += tap * jac
    middle = adjoint.T @ (variance * toeplitz(acov[:count])) @ adjoint
    inverse = np.linalg.inv(hessian)
    return inverse @ middle @ inverse


def linear(w, s, index, draws, snr, seed=7, search=False):
    """The fixed (`true`) metric's sphere line on the noiseless record (SNR 1e8, seed 1) of
    period `index` plus `draws` draws of the simulator's noise at `snr`
    (:func:`monofit._bench.lab_extraction_bench.lab_noise`, generator seeded with `seed`),
    each refitted from the noiseless record's optimum (its line count; with `search` by the
    line search and count instead, the line nearest the noiseless one taken): the sd
    of the centre over the draws against the mean Gauss-Newton sigma and the sigma with the
    misfit's curvature (:func:`full_hessian_covariance`) at the noiseless optimum."""
    from monofit._bench.lab_extraction_bench import lab_noise

    scene = prepare_scene(load_scene(SCENE_FILE))
    made = truth_scene(scene, w, s)
    settings = default_settings(made, snr=1e8)
    clean = trace_at(made, index, settings, seed=1)
    start_s = settling_time(made, clean.k_rad_per_m)
    detection = _lines._detect(clean.time_s, clean.signal, "exponential", start_s, None,
                               None, 8, 0.01)
    dt = detection.dt
    nu = TRUE_CUTOFF_HZ * dt
    sigma_noise = 1.0 / snr  # lab_noise's sd (c_0 = 1 / snr^2)
    variance = (sigma_noise / detection.scale) ** 2
    f0, _, fit0 = fixed_metric_fit(detection, nu, variance)
    j = int(np.argmin(np.abs(f0 - 1.3e8)))
    setting = replace(detection.setting,
                      whiten=whitening(_detector_noise.detector_autocovariance(
                          nu, len(detection.setting.n))))
    acov = _detector_noise.detector_autocovariance(nu, len(setting.n))
    full = full_hessian_covariance(setting, fit0, acov, variance)
    _, lines = _model.physical_lines(fit0.theta, full, fit0.n_lines, dt, gauss=fit0.gauss)
    order = np.argsort(fit0.theta[0: 4 * fit0.n_lines: 4])
    sigma_full = math.sqrt(lines[4 * order[j], 4 * order[j]])
    rng = np.random.default_rng(seed)
    found = []
    for _ in range(draws):
        signal = clean.signal + lab_noise(rng, len(clean.time_s), dt, TRUE_CUTOFF_HZ, snr)
        noisy = _lines._detect(clean.time_s, signal, "exponential", start_s, None, None, 8,
                               0.01)
        f, sigma, _ = fixed_metric_fit(noisy, nu, (sigma_noise / noisy.scale) ** 2,
                                       start=None if search else (fit0.theta, fit0.n_lines))
        i = int(np.argmin(np.abs(f - f0[j])))
        found.append((f[i], sigma[i]))
    f, sigma = np.array(found).T
    print(f"w {w} s {s} index {index} SNR {snr:g}: {draws} draws, {fit0.n_lines} lines; "
          f"centre {np.mean(f) / 1e6:.3f} MHz (noiseless {f0[j] / 1e6:.3f}), sd "
          f"{np.std(f, ddof=1) / 1e6:.4f}, Gauss-Newton sigma {np.mean(sigma) / 1e6:.4f} "
          f"(sd / sigma {np.std(f, ddof=1) / np.mean(sigma):.2f}), with the misfit's "
          f"curvature {sigma_full / 1e6:.4f} (sd / sigma {np.std(f, ddof=1) / sigma_full:.2f})",
          flush=True)


def summary(paths):
    rows = []
    for path in paths:
        with open(path) as lines:
            rows += [json.loads(line) for line in lines]
    groups = defaultdict(list)
    for row in rows:
        groups[(row["w"], row["s"], row["snr"], row["um"])].append(row)
    for key in sorted(groups):
        group = groups[key]
        print(f"w {key[0]} s {key[1]} SNR {key[2]:g} {key[3]:4.0f} um: {len(group)} draws, "
              f"model line {group[0]['model_Hz'] / 1e6:.3f} MHz, default AR(1) "
              f"{np.mean([r['phi'][0] if r['phi'] else 0 for r in group]):.3f}, pre f_c "
              f"{np.mean([r['pre_cutoff_Hz'] for r in group]) / 1e6:.0f} MHz")
        phi = np.array([r["phi"][0] if r["phi"] else 0.0 for r in group])
        default = np.array([r["default"][0] - r["model_Hz"] if r["default"] else math.nan
                            for r in group])
        for way in WAYS:
            table = np.array([r[way] for r in group if r[way] is not None])
            used = np.array([r[way] is not None for r in group])
            off = (table[:, 0] - np.array([r["model_Hz"] for r in group])[used]) / 1e6
            sd = float(np.std(off, ddof=1))
            sig = float(np.mean(table[:, 1])) / 1e6
            corr = (float(np.corrcoef(off, phi[used])[0, 1])
                    if np.std(phi[used]) > 0 else math.nan)
            both = used & np.isfinite(default)
            with_default = float(np.corrcoef(off[both[used]], default[both])[0, 1])
            print(f"   {way:8s} offset {np.mean(off):+7.3f}({sd / math.sqrt(len(off)):.3f}) "
                  f"MHz  sd {sd:6.3f}  sigma {sig:6.3f}  sd/sigma {sd / sig:5.2f}  "
                  f"offset/sigma {np.mean(off) / sig:+6.2f}  corr(phi) {corr:+5.2f}  corr(default) "
                  f"{with_default:+5.2f}  "
                  f"lines {np.mean(table[:, 2]):.1f}")


if __name__ == "__main__":
    if sys.argv[1] == "run":
        run(float(sys.argv[2]), float(sys.argv[3]), range(int(sys.argv[4]), int(sys.argv[5])),
            float(sys.argv[6]), sys.argv[7])
    elif sys.argv[1] == "ensemble":
        ensemble(float(sys.argv[2]), float(sys.argv[3]),
                 sys.argv[4] if len(sys.argv) > 4 else None)
    elif sys.argv[1] == "linear":
        linear(float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5]),
               float(sys.argv[6]), search="search" in sys.argv[7:])
    elif sys.argv[1] == "noiseless":
        noiseless(float(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]))
    else:
        summary(sys.argv[2:])
