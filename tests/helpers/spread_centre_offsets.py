"""Where the extraction puts a spread-broadened sphere line, against the likelihood's line
(prints numbers; no test).

    python tests/helpers/spread_centre_offsets.py W S FIRST_SEED LAST_SEED [SNR]
    python tests/helpers/spread_centre_offsets.py 0.063 0.07 100 120

The whole-chain calibration scene ``silica-spread-five-periods`` at the truth work of
adhesion W (J/m^2) and stiffness spread S: for every seed in [FIRST_SEED, LAST_SEED) its lab
traces are simulated and extracted as the chain does (:func:`monofit.studies.synth_traces.
peaks_through_traces`: the scene's SNR, or SNR; the default extraction from the settling
time), and each period's sphere line (the extracted line nearest the lowest branch's line)
is compared with the likelihood's line there (the peak of ``|<Z>|^2``,
:class:`monofit.inference.likelihood.PeakLikelihood` at the truth). Printed per period: the
mean offset in MHz, in the lines' stated sigmas and in sigma_s = S f / 2, each with its
standard error; the scatter of the centre over the draws against the mean stated sigma; the
mean AR(1) coefficient of the extraction's noise model (its whitening); the mean FWHM offset
from the modelled record width.

Then, on the noiseless traces (SNR 1e8, seed 1), the pseudo-true line of the record under
that metric (:func:`pseudo_true_line`): the damped sinusoid (with the extraction's
exponential background, and as many more lines as the extraction keeps at that SNR) nearest
the trace in least squares over the extraction's window, the residual whitened by the
AR(1) coefficient of the noisy draws. Its offset from the noisy draws' mean says whether the
SNR-S centre is the noiseless record's under the noisy extraction's metric. About 30 s of
CPU a seed and 60 s for the noiseless part.
"""
import math
import re
import sys
import warnings
from collections import defaultdict
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from monofit import load_scene
from monofit.extraction import ExtractionWarning
from monofit.inference.likelihood import PeakLikelihood
from monofit.inference.params import build_problem
from monofit.studies.calibration import prepare_scene
from monofit.studies.chain_calibration import chain_problem, chain_truth_scene
from monofit.studies.synth_traces import (
    default_settings,
    peaks_through_traces,
    settling_time,
    trace_at,
)

ROOT = Path(__file__).resolve().parents[2]
SCENE_FILE = ROOT / "data_synthetic" / "calibration" / "silica-spread-five-periods.toml"
#: The extraction's note of a trace's noise model (monofit.extraction.extract_peaks).
_AR1 = re.compile(r"^extraction: wavelength_m = (\S+) \(from t = \S+ s\):.*noise AR\(1\) "
                  r"\[(\S+)\]")
#: Lines above this (Hz) are no sphere line of the scene (118-149 MHz over its prior).
SPHERE_BAND_HZ = 300e6


def truth_scene(scene, work_of_adhesion, spread):
    """The chain's truth scene at (`work_of_adhesion`, `spread`)."""
    return chain_truth_scene(scene, chain_problem(scene),
                             {"work_of_adhesion_J_m2": work_of_adhesion,
                              "stiffness_spread": spread})


def model_lines(scene, peaks, work_of_adhesion, spread):
    """The likelihood's line centres and record half widths (Hz), shape (n_peaks, n_max)."""
    problem = build_problem(scene, peaks, "elastic-longwave")
    u = np.array([[problem.free[0].to_u(work_of_adhesion), problem.free[1].to_u(spread)]])
    terms = PeakLikelihood(problem, peaks, visibility=scene.visibility).terms(u)
    return terms.f_model_Hz[0], terms.halfwidth_model_Hz[0]


def offsets(scene, work_of_adhesion, spread, seeds, snr=None):
    """Per period (um): a list of one row per seed, (offset Hz, stated sigma Hz, FWHM offset
    Hz, AR(1) coefficient or 0, lines kept at that period, model centre Hz)."""
    made = truth_scene(scene, work_of_adhesion, spread)
    settings = default_settings(made, snr=snr) if snr else None
    rows = defaultdict(list)
    for seed in seeds:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ExtractionWarning)
            peaks, _ = peaks_through_traces(made, settings=settings, seed=seed)
        phis = {}
        for note in peaks.notes:
            match = _AR1.match(note)
            if match:
                phis[round(float(match.group(1)) * 1e6, 6)] = float(match.group(2))
        f_model, half = model_lines(scene, peaks, work_of_adhesion, spread)
        k = np.asarray(peaks.k_rad_per_m)
        for period_k in np.unique(k):
            here = np.flatnonzero((k == period_k) & (peaks.f_Hz < SPHERE_BAND_HZ))
            if here.size == 0:
                continue
            i = here[np.argmin(np.abs(peaks.f_Hz[here] - f_model[here, 0]))]
            um = round(2 * math.pi / period_k * 1e6, 6)
            rows[um].append((peaks.f_Hz[i] - f_model[i, 0], peaks.sigma_Hz[i],
                             peaks.fwhm_Hz[i] - 2 * half[i, 0], phis.get(um, 0.0),
                             int(np.sum(k == period_k)), f_model[i, 0]))
    return dict(rows)


def pseudo_true_line(time_s, signal, start_s, phi, f_start_Hz, others_Hz=(),
                     fwhm_start_Hz=11e6):
    """(f, FWHM) (Hz) of the damped sinusoid nearest `signal` over t >= `start_s` in least
    squares, the residual whitened by AR(1) coefficient `phi` (r_n - phi r_(n-1)), fitted
    together with lines at `others_Hz` and the background c0 + c1 exp(-b t) (the
    extraction's model, :mod:`monofit.extraction._model`, written out again); the best of
    six starting phases."""
    kept = time_s >= start_s
    t = time_s[kept] - time_s[kept][0]
    y = signal[kept]
    scale = float(np.max(np.abs(y)))
    count = 1 + len(others_Hz)

    def model(p):
        out = p[4 * count] + p[4 * count + 1] * np.exp(-p[4 * count + 2] * t)
        for j in range(count):
            f, g, a, b = p[4 * j: 4 * j + 4]
            out = out + np.exp(-g * t) * (a * np.cos(2 * np.pi * f * t)
                                          + b * np.sin(2 * np.pi * f * t))
        return out

    best = None
    for phase in np.linspace(0.0, 2 * np.pi, 6, endpoint=False):
        p0 = [f_start_Hz, np.pi * fwhm_start_Hz, scale * np.cos(phase), scale * np.sin(phase)]
        for f_other in others_Hz:
            p0 += [f_other, np.pi * 14e6, 0.1 * scale, 0.1 * scale]
        p0 = np.array(p0 + [0.0, 0.5 * scale, 3e7])
        units = np.abs(p0) + 1e-3 * scale

        def residual(q, units=units):
            r = (y - model(q * units)) / scale
            return r[1:] - phi * r[:-1]

        fit = least_squares(residual, p0 / units, x_scale="jac", xtol=1e-14, ftol=1e-14,
                            gtol=1e-14, max_nfev=20000)
        if best is None or fit.cost < best[0]:
            best = (fit.cost, fit.x * units)
    return best[1][0], best[1][1] / np.pi


def noiseless_pseudo_true(scene, work_of_adhesion, spread, rows):
    """Per period (um): the noiseless record's pseudo-true sphere line (Hz) under the mean
    AR(1) coefficient of `rows` (:func:`offsets`), with the other lines the noisy draws
    keep below :data:`SPHERE_BAND_HZ`."""
    made = truth_scene(scene, work_of_adhesion, spread)
    settings = default_settings(made, snr=1e8)
    out = {}
    for index, k in enumerate(made.measurement.k_rad_per_m):
        um = round(2 * math.pi / k * 1e6, 6)
        if um not in rows:
            continue
        table = np.array(rows[um])
        centre = float(np.mean(table[:, 0] + table[:, 5]))
        trace = trace_at(made, index, settings, seed=1)
        others = () if np.median(table[:, 4]) < 2 else (1.33 * centre,)
        out[um] = pseudo_true_line(trace.time_s, trace.signal, settling_time(made, k),
                                   float(np.mean(table[:, 3])), centre, others)[0]
    return out


def main(argv):
    w, s = float(argv[1]), float(argv[2])
    seeds = range(int(argv[3]), int(argv[4]))
    snr = float(argv[5]) if len(argv) > 5 else None
    scene = prepare_scene(load_scene(SCENE_FILE))
    rows = offsets(scene, w, s, seeds, snr)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ExtractionWarning)
        noiseless = noiseless_pseudo_true(scene, w, s, rows)
    print(f"w {w} J/m^2, s {s}, {len(seeds)} seeds, SNR {snr or 'of the scene'}")
    print("period  offset MHz      / sigma        / sigma_s          sd MHz  sigma MHz  "
          "AR(1)  lines  FWHM/sigma_s   noiseless-pt - mean (MHz, sigma)")
    for um in sorted(rows):
        a = np.array(rows[um])
        n = len(a)
        sigma_s = 0.5 * s * a[:, 5]
        columns = [a[:, 0] / 1e6, a[:, 0] / a[:, 1], a[:, 0] / sigma_s, a[:, 2] / sigma_s]
        mean = [float(np.mean(c)) for c in columns]
        se = [float(np.std(c, ddof=1) / math.sqrt(n)) if n > 1 else 0.0 for c in columns]
        gap = (noiseless[um] - float(np.mean(a[:, 0] + a[:, 5]))) / 1e6
        print(f"{um:4.0f} um {mean[0]:+7.3f}({se[0]:.3f}) {mean[1]:+6.2f}({se[1]:.2f}) "
              f"{mean[2]:+7.3f}({se[2]:.3f})  {np.std(a[:, 0], ddof=1) / 1e6:7.3f}  "
              f"{np.mean(a[:, 1]) / 1e6:7.3f}  {np.mean(a[:, 3]):.3f}  {np.mean(a[:, 4]):4.1f}"
              f"  {mean[3]:+6.3f}({se[3]:.3f})  {gap:+7.3f} {gap * 1e6 / np.mean(a[:, 1]):+6.2f}")


if __name__ == "__main__":
    main(sys.argv)
