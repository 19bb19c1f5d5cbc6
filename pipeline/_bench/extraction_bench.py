"""Extraction benchmark: errors and stated sigmas against the Cramer-Rao bound, interval
coverage, and resolution of close lines, with the FFT-Lorentzian baseline in the same run.

Signal: damped lines of FWHM 3 MHz on the thermal-grating background
``0.2 + 3 exp(-t / 300 ns)`` sampled every 0.5 ns for T = 200 ns (N = 400, 1 / T = 5 MHz),
in white Gaussian noise. SNR is the amplitude of a line at t0 over the noise standard
deviation per sample. Cases: one line at 120 MHz over SNR 10 to 1000; two lines of equal
amplitude around 200 MHz, separated by 0.3 to 3 times 1 / T, at SNR 10, 100, 1000.

For each case and method, over `reps` seeded noise draws:

``resolved``
    fraction of draws with the right number of lines, each estimate closer to its own line
    than to the other (within half the separation; one line: within 1 / (2T));
``rms_over_crb``
    root-mean-square frequency error over the resolved draws, over the Cramer-Rao bound of
    the same model (every parameter unknown);
``sigma_over_crb``
    mean stated sigma over the bound;
``cover68``, ``cover95``
    fraction of ``|error|`` / stated sigma below 1 and 1.96, with ``cover_se`` the binomial
    standard error of a 68 % coverage.

The extraction is :func:`~monofit.extraction.extract_lines` (defaults); the baseline is
:func:`~monofit.extraction.baseline.fft_lorentzian`. Run ``python -m
monofit._bench.extraction_bench`` (prints the table; ``--reps``, ``--out`` for the figure).
"""
from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..extraction import extract_lines
from ..extraction.baseline import fft_lorentzian
from ..extraction.crb import cramer_rao_bound, damped_sinusoids

__all__ = ["BenchResult", "extraction_bench", "plot_bench", "trace_read_bench"]

DT_S = 0.5e-9
N_SAMPLES = 400
FWHM_HZ = 3e6
BACKGROUND = {"offset": 0.2, "amplitude": 3.0, "rate_per_s": 1.0 / 300e-9}
SNRS = (10.0, 30.0, 100.0, 300.0, 1000.0)
SEPARATIONS = (0.3, 0.5, 0.75, 1.0, 2.0, 3.0)
PAIR_SNRS = (10.0, 100.0, 1000.0)


@dataclass(frozen=True, eq=False)
class BenchResult:
    """The benchmark table (one row per case and method) and its figure."""

    table: pd.DataFrame
    figure: object
    seconds: float


def _truth(separation_T, record):
    if separation_T is None:
        return {"f_Hz": np.array([120e6]), "fwhm_Hz": np.array([FWHM_HZ]),
                "amplitude": np.array([1.0]), "phase_rad": np.array([0.7])}
    half = 0.5 * separation_T / record
    return {"f_Hz": np.array([200e6 - half, 200e6 + half]),
            "fwhm_Hz": np.array([FWHM_HZ, FWHM_HZ]), "amplitude": np.array([1.0, 1.0]),
            "phase_rad": np.array([0.4, -1.9])}


def _case(rng, time_s, truth, snr, separation_T, reps, record):
    sigma = 1.0 / snr
    clean = damped_sinusoids(time_s, **truth, background="exponential",
                             background_parameters=BACKGROUND)
    crb = cramer_rao_bound(time_s, **truth, noise_sigma=sigma, background="exponential",
                           background_parameters=BACKGROUND)
    k = len(truth["f_Hz"])
    window = 0.5 * (separation_T if separation_T is not None else 1.0) / record
    collected = {"extraction": [], "baseline": []}
    fwhm_errors = []
    for _ in range(reps):
        signal = clean + rng.normal(0.0, sigma, len(time_s))
        fit = extract_lines(time_s, signal)
        estimates = {
            "extraction": [(line.f_Hz, line.sigma_Hz) for line in fit.lines],
            "baseline": [(peak.f_Hz, peak.sigma_Hz) for peak in fft_lorentzian(time_s, signal)],
        }
        for method, found in estimates.items():
            found = sorted(found)
            ok = len(found) == k and all(
                abs(f - true) < window for (f, _), true in zip(found, truth["f_Hz"]))
            collected[method].append((ok, [(f - true, s) for (f, s), true
                                           in zip(found, truth["f_Hz"])] if ok else []))
        if len(fit.lines) == k and collected["extraction"][-1][0]:
            fwhm_errors += [(line.fwhm_Hz - true) / bound for line, true, bound
                            in zip(fit.lines, truth["fwhm_Hz"], crb.fwhm_sigma_Hz)]
    rows = []
    bound = float(np.mean(crb.sigma_Hz))
    for method, draws in collected.items():
        resolved = np.mean([ok for ok, _ in draws])
        pairs = np.array([pair for ok, items in draws if ok for pair in items]).reshape(-1, 2)
        error, stated = pairs[:, 0], pairs[:, 1]
        z = np.abs(error) / stated if len(error) else np.array([])
        rows.append({
            "case": "one line" if separation_T is None else "two lines",
            "snr": snr,
            "separation_T": np.nan if separation_T is None else separation_T,
            "method": method,
            "crb_Hz": bound,
            "resolved": resolved,
            "rms_over_crb": float(np.sqrt(np.mean(error ** 2)) / bound) if len(error) else np.nan,
            "sigma_over_crb": float(np.mean(stated) / bound) if len(error) else np.nan,
            "cover68": float(np.mean(z < 1.0)) if len(z) else np.nan,
            "cover95": float(np.mean(z < 1.959964)) if len(z) else np.nan,
            "cover_se": float(np.sqrt(0.6827 * 0.3173 / len(z))) if len(z) else np.nan,
            "fwhm_rms_over_crb": (float(np.sqrt(np.mean(np.square(fwhm_errors))))
                                  if method == "extraction" and fwhm_errors else np.nan),
        })
    return rows


def extraction_bench(*, reps: int = 100, seed: int = 20261216, snrs=SNRS,
                     separations=SEPARATIONS, pair_snrs=PAIR_SNRS, verbose: bool = True,
                     figure=None) -> BenchResult:
    """Run the extraction benchmark (module docstring) and return its table and figure.

    Parameters
    ----------
    reps : int
        Noise draws per case.
    seed : int
        Seed of the ``numpy.random.Generator``; each case gets its own child stream.
    snrs, separations, pair_snrs : sequence of float
        SNRs of the one-line cases; separations (units of 1 / T) and SNRs of the two-line
        cases.
    verbose : bool
        Print the table (and the time taken).
    figure : matplotlib.figure.Figure, optional
        Drawn into; a new one by default.

    Returns
    -------
    BenchResult
    """
    start = time.perf_counter()
    time_s = np.arange(N_SAMPLES) * DT_S
    record = N_SAMPLES * DT_S
    cases = [(snr, None) for snr in snrs] + [(snr, sep) for snr in pair_snrs for sep in separations]
    streams = np.random.default_rng(seed).spawn(len(cases))
    rows = []
    for rng, (snr, separation) in zip(streams, cases):
        rows += _case(rng, time_s, _truth(separation, record), snr, separation, reps, record)
    table = pd.DataFrame(rows)
    seconds = time.perf_counter() - start
    if verbose:
        with pd.option_context("display.width", 200, "display.max_columns", 20,
                               "display.float_format", "{:.3g}".format):
            print(table.to_string(index=False))
        print(f"extraction benchmark: {len(cases)} cases x {reps} draws in {seconds:.0f} s")
    return BenchResult(table=table, figure=plot_bench(table, figure), seconds=seconds)


def plot_bench(table: pd.DataFrame, figure=None):
    """Figure of the benchmark table: RMS error and stated sigma over the bound against SNR
    (one line), resolved fraction against separation (two lines), coverage."""
    from matplotlib.figure import Figure

    figure = figure if figure is not None else Figure(figsize=(13, 4), layout="constrained")
    axes = figure.subplots(1, 3)
    styles = {"extraction": ("C0", "o"), "baseline": ("C3", "s")}
    single = table[table["case"] == "one line"]
    for method, (color, marker) in styles.items():
        rows = single[single["method"] == method]
        axes[0].plot(rows["snr"], rows["rms_over_crb"], marker=marker, color=color,
                     label=f"{method}: RMS error")
        axes[0].plot(rows["snr"], rows["sigma_over_crb"], marker=marker, color=color,
                     linestyle="--", mfc="none", label=f"{method}: stated sigma")
    axes[0].axhline(1.0, color="k", lw=0.8)
    axes[0].axhline(1.2, color="k", lw=0.8, ls=":", label="target 1.2")
    axes[0].set(xscale="log", yscale="log", xlabel="SNR (amplitude / noise sigma)",
                ylabel="frequency error / Cramer-Rao bound", title="one line")
    axes[0].legend(fontsize=7)
    pairs = table[table["case"] == "two lines"]
    for (snr, method), rows in pairs.groupby(["snr", "method"]):
        color, marker = styles[method]
        alpha = 0.4 + 0.6 * np.log10(snr) / 3.0
        axes[1].plot(rows["separation_T"], rows["resolved"], marker=marker, color=color,
                     alpha=min(alpha, 1.0), label=f"{method}, SNR {snr:g}")
    axes[1].axvline(0.5, color="k", lw=0.8, ls=":")
    axes[1].set(xscale="log", xlabel="separation x T (units of the FFT resolution 1 / T)",
                ylabel="fraction resolved", title="two lines")
    separations = sorted(pairs["separation_T"].unique())
    axes[1].set_xticks(separations, [f"{value:g}" for value in separations])
    axes[1].minorticks_off()
    axes[1].legend(fontsize=7)
    for method, (color, marker) in styles.items():
        rows = table[table["method"] == method]
        axes[2].errorbar(np.arange(len(rows)), rows["cover68"], yerr=rows["cover_se"],
                         fmt=marker, color=color, ms=3, label=f"{method} 68 %")
        axes[2].plot(np.arange(len(rows)), rows["cover95"], marker, color=color, mfc="none",
                     ms=3, label=f"{method} 95 %")
    axes[2].axhline(0.6827, color="k", lw=0.8)
    axes[2].axhline(0.9545, color="k", lw=0.8)
    axes[2].set(xlabel="case", ylabel="coverage of stated intervals", ylim=(0, 1.02),
                title="coverage")
    axes[2].legend(fontsize=7)
    return figure


def trace_read_bench(folder, *, n_traces: int = 100, n_samples: int = 100_000,
                     seed: int = 1, verbose: bool = True) -> dict:
    """Time writing and reading `n_traces` trace files of `n_samples` samples in `folder`.

    Returns
    -------
    dict
        ``write_s`` and ``read_s`` (s, wall clock) and ``samples_per_s`` of the reading.
    """
    from pathlib import Path

    from ..formats.traces import Trace, read_traces, write_trace

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    time_s = np.arange(n_samples) * DT_S
    start = time.perf_counter()
    for index in range(n_traces):
        trace = Trace.from_wavelength(time_s, rng.normal(size=n_samples), 1e-6 * (index + 1))
        write_trace(folder / f"trace_{index:04d}.csv", trace)
    written = time.perf_counter()
    count = len(read_traces(folder))
    read = time.perf_counter()
    result = {"write_s": written - start, "read_s": read - written, "traces": count,
              "samples_per_s": n_traces * n_samples / (read - written)}
    if verbose:
        print(f"trace files: wrote {n_traces} x {n_samples} samples in {result['write_s']:.1f} s, "
              f"read them in {result['read_s']:.1f} s ({result['samples_per_s']:.3g} samples/s)")
    return result


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(
        description="extraction benchmark: errors and sigmas against the Cramer-Rao bound")
    parser.add_argument("--reps", type=int, default=100)
    parser.add_argument("--seed", type=int, default=20261216)
    parser.add_argument("--out", help="figure file (PNG, SVG, ...)")
    parser.add_argument("--table", help="CSV of the table")
    parser.add_argument("--read-speed", metavar="FOLDER",
                        help="also time writing and reading 100 traces of 1e5 samples there")
    args = parser.parse_args(argv)
    if args.read_speed:
        trace_read_bench(args.read_speed)
    result = extraction_bench(reps=args.reps, seed=args.seed)
    if args.out:
        from ..formats.files import save_figure
        save_figure(result.figure, args.out)
    if args.table:
        from ..formats.files import write_text
        write_text(args.table, result.table.to_csv(index=False))


if __name__ == "__main__":
    main()
